//! `skyrs run`: load, run with a progress bar, leave a run directory; checkpoints at episode
//! boundaries, `--resume`, `--load`, `--greedy`, Ctrl-C (docs/reliability.md).

use crate::cli::{LoadArgs, RunArgs};
use crate::progress::{AgentFacts, Display, MANAGER_TYPE};
use crate::{ExitCode, host};
use skyrs_api::{ErrorKind, ModuleError, RunInfo};
use skyrs_framework::output::write_atomic;
use skyrs_framework::runtime::{Boundary, Checkpoint, Params};
use skyrs_framework::{Outcome, Runtime, RuntimeError};
use std::cell::RefCell;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::rc::Rc;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

const BOUNDARY_SIGNAL: &str = "episode_start";

/// A run's options, kept in `run.json` so that `--resume` can continue with the same ones.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
struct Settings {
    agent: PathBuf,
    seed: u64,
    episodes: Option<u64>,
    overrides: Vec<String>,
    path: Vec<PathBuf>,
    #[serde(default)]
    greedy: bool,
    #[serde(default)]
    load: Option<PathBuf>,
    #[serde(default = "one")]
    checkpoint_every: u64,
}

fn one() -> u64 {
    1
}

impl Settings {
    fn load_args(&self) -> LoadArgs {
        LoadArgs {
            file: self.agent.clone(),
            set: self.overrides.clone(),
            path: self.path.clone(),
            seed: self.seed,
        }
    }
}

/// A failure before the run starts, reported as bad input (exit 2).
struct Refused(String);

pub fn run(args: &RunArgs) -> ExitCode {
    let prepared = match &args.resume {
        Some(dir) => prepare_resume(args, dir),
        None => prepare_fresh(args),
    };
    match prepared {
        Ok(p) => execute(p, args.quiet),
        Err(Refused(message)) => {
            eprint!("{message}");
            if !message.ends_with('\n') {
                eprintln!();
            }
            ExitCode::BadInput
        }
    }
}

/// Everything `execute` needs: a loaded agent with its state restored.
struct Prepared {
    runtime: Runtime,
    manager: Option<String>,
    facts: AgentFacts,
    settings: Settings,
    out_dir: PathBuf,
    /// The episode the run starts with (0, or the checkpoint's).
    first_episode: u64,
}

fn prepare_fresh(args: &RunArgs) -> Result<Prepared, Refused> {
    let load = args
        .load_args()
        .expect("clap requires FILE without --resume");
    let params = match &args.load {
        Some(p) => Some(read_params(p)?),
        None => None,
    };
    let agent = host::load(&load).map_err(|f| Refused(f.render()))?;
    let settings = Settings {
        agent: load.file.clone(),
        seed: load.seed,
        episodes: args.episodes,
        overrides: load.set.clone(),
        path: load.path.clone(),
        greedy: args.greedy,
        load: args.load.clone(),
        checkpoint_every: args.checkpoint_every.unwrap_or(1),
    };
    let out_dir = prepare_run_dir(args.out.as_deref(), &load)?;
    write_run_info(&out_dir, &settings, &agent.program.to_script()).map_err(|e| {
        Refused(format!(
            "error: cannot write the run directory `{}`: {e}",
            out_dir.display()
        ))
    })?;
    // A stale checkpoint in a reused `--out` folder must not be resumed with this run's logs.
    let _ = std::fs::remove_file(out_dir.join("checkpoint.json"));
    let facts = AgentFacts::of(&agent);
    let manager = facts.managers.first().cloned();
    let mut runtime = agent.into_runtime(run_info(&settings, &out_dir));
    if let (Some(params), Some(file)) = (params, &args.load) {
        let missing = params
            .restore(&mut runtime)
            .map_err(|e| Refused(format!("error: `{}`: {e}", file.display())))?;
        for m in missing {
            eprintln!(
                "note: `{}` has no parameters for module `{m}`; it starts from its configuration",
                file.display()
            );
        }
    }
    Ok(Prepared {
        runtime,
        manager,
        facts,
        settings,
        out_dir,
        first_episode: 0,
    })
}

fn prepare_resume(args: &RunArgs, dir: &Path) -> Result<Prepared, Refused> {
    let read = |name: &str| {
        std::fs::read_to_string(dir.join(name)).map_err(|e| {
            Refused(format!(
                "error: cannot read `{}`: {e}\n  = hint: --resume takes a run directory written by `skyrs run`",
                dir.join(name).display()
            ))
        })
    };
    let mut settings: Settings = serde_json::from_str(&read("run.json")?).map_err(|e| {
        Refused(format!(
            "error: `{}` is not a run description: {e}",
            dir.join("run.json").display()
        ))
    })?;
    if let Some(n) = args.checkpoint_every {
        settings.checkpoint_every = n;
    }
    let resolved = read("agent.resolved")?;
    let checkpoint_text = std::fs::read_to_string(dir.join("checkpoint.json")).map_err(|e| {
        Refused(format!(
            "error: no checkpoint in `{}` ({e})\n  = note: a run writes its first checkpoint when its first episode ends; start it again instead",
            dir.display()
        ))
    })?;
    let checkpoint = Checkpoint::from_json(&checkpoint_text).map_err(|e| {
        Refused(format!(
            "error: `{}`: {e}",
            dir.join("checkpoint.json").display()
        ))
    })?;
    if let Some(total) = args.episodes {
        extend_to(&mut settings, total, checkpoint.episode, dir)?;
    }
    remove_stale_temporaries(dir);
    // The resolved text is the agent the run really ran (includes, composites and overrides
    // applied), whatever happened to the original file since.
    let mut load = settings.load_args();
    load.set.clear();
    let agent = host::load_text(&load, &resolved).map_err(|f| Refused(f.render()))?;
    let facts = AgentFacts::of(&agent);
    let manager = facts.managers.first().cloned();
    let mut runtime = agent.into_runtime(run_info(&settings, dir));
    checkpoint.restore(&mut runtime).map_err(|e| {
        Refused(format!(
            "error: cannot resume from `{}`: {e}",
            dir.join("checkpoint.json").display()
        ))
    })?;
    Ok(Prepared {
        runtime,
        manager,
        facts,
        settings,
        out_dir: dir.to_path_buf(),
        first_episode: checkpoint.episode,
    })
}

/// `--resume DIR --episodes TOTAL`: the resumed run goes on to `TOTAL` episodes, also past the
/// count it was started with (a finished run is extended). Nothing in a run depends on its
/// episode count but the point where it stops, so the extended run is byte for byte the run
/// that was started with `TOTAL`. `run.json` records the new count first, so that a resume of
/// an interrupted extension keeps it.
fn extend_to(settings: &mut Settings, total: u64, done: u64, dir: &Path) -> Result<(), Refused> {
    if total <= done {
        return Err(Refused(format!(
            "error: `--episodes {total}`: the checkpoint in `{}` is already after {done} episode(s)\n  = hint: give more than {done} episodes to continue the run",
            dir.display()
        )));
    }
    if settings.episodes == Some(total) {
        return Ok(());
    }
    settings.episodes = Some(total);
    write_settings(dir, settings).map_err(|e| {
        Refused(format!(
            "error: cannot update `{}`: {e}",
            dir.join("run.json").display()
        ))
    })
}

/// The episode count a run directory's `run.json` records, if it has one and records a count.
pub fn recorded_episodes(dir: &Path) -> Option<u64> {
    let text = std::fs::read_to_string(dir.join("run.json")).ok()?;
    serde_json::from_str::<Settings>(&text).ok()?.episodes
}

fn read_params(path: &Path) -> Result<Params, Refused> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| Refused(format!("error: cannot read `{}`: {e}", path.display())))?;
    Params::from_json(&text).map_err(|e| {
        Refused(format!(
            "error: `{}`: {e}\n  = hint: --load takes the params.json of a run directory",
            path.display()
        ))
    })
}

fn run_info(settings: &Settings, out_dir: &Path) -> RunInfo {
    RunInfo {
        seed: settings.seed,
        episodes: settings.episodes,
        out_dir: Some(out_dir.to_path_buf()),
        greedy: settings.greedy,
    }
}

/// Temporary files of atomic writes a killed run left behind.
fn remove_stale_temporaries(dir: &Path) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for e in entries.flatten() {
        let name = e.file_name().to_string_lossy().into_owned();
        if name.starts_with('.') && name.contains(".tmp") {
            let _ = std::fs::remove_file(e.path());
        }
    }
}

/// What the boundary hook keeps track of.
struct Checkpoints {
    dir: PathBuf,
    every: u64,
    first_episode: u64,
    /// The episode in progress (the last boundary's).
    episode: u64,
    /// Episodes finished as of the checkpoint on disk, if any was written.
    written: Option<u64>,
    /// The last boundary's state when it was not written (`--checkpoint-every` > 1), for an
    /// interrupt or a failure to write.
    pending: Option<Checkpoint>,
    warned_unclean: bool,
    /// The agent's learning managers, for the warning about unclean boundaries.
    managers: Vec<String>,
    last_sync: Option<Instant>,
    /// The checkpoint on disk was written without syncing.
    unsynced: bool,
}

/// How often a checkpoint is synced to disk (see `Checkpoints::write`).
const SYNC_INTERVAL: Duration = Duration::from_secs(2);

/// Replaces `path` by `contents` through a temporary file and a rename, so that a reader (or a
/// resumed run) sees the old file or the new one, never a mix; `sync` also makes it durable.
fn replace_file(path: &Path, contents: &[u8], sync: bool) -> std::io::Result<()> {
    use std::io::Write;
    let dir = path.parent().unwrap_or(Path::new("."));
    let name = path
        .file_name()
        .map_or("out".into(), |n| n.to_string_lossy());
    let tmp = dir.join(format!(".{name}.tmp{}", std::process::id()));
    {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(contents)?;
        if sync {
            f.sync_all()?;
        }
    }
    std::fs::rename(&tmp, path)
}

impl Checkpoints {
    fn at_boundary(&mut self, b: &Boundary<'_>) -> Result<(), RuntimeError> {
        let episode = b.value.as_int().map_or(0, |e| e.max(0) as u64);
        if episode == self.first_episode {
            return Ok(()); // the state the run started from
        }
        // A learner that did not notice its own NaN: its parameters tell.
        let params = Params::capture(b.modules());
        if let Some(m) = params.first_non_finite() {
            return Err(RuntimeError {
                module: m.to_string(),
                port: "parameters".into(),
                error: ModuleError::diverged(format!(
                    "its learned parameters hold NaN or infinity after episode {}",
                    episode - 1
                )),
            });
        }
        self.episode = episode;
        if !b.clean {
            if !self.warned_unclean {
                eprintln!("{}", unclean_warning(episode, &self.managers));
                self.warned_unclean = true;
            }
            return Ok(());
        }
        let checkpoint = Checkpoint::capture(episode, b.modules());
        if episode.is_multiple_of(self.every) {
            self.write(&checkpoint).map_err(|e| RuntimeError {
                module: "checkpoint".into(),
                port: "write".into(),
                error: ModuleError::new(e),
            })?;
            self.pending = None;
        } else {
            self.pending = Some(checkpoint);
        }
        Ok(())
    }

    fn write(&mut self, checkpoint: &Checkpoint) -> Result<(), String> {
        let path = self.dir.join("checkpoint.json");
        // Write-then-rename survives a killed process either way; syncing (which takes
        // milliseconds, longer than a maze episode) is what survives a power cut, so it is
        // done at most every SYNC_INTERVAL and for the last checkpoint of a run.
        let sync = self.last_sync.is_none_or(|t| t.elapsed() >= SYNC_INTERVAL);
        replace_file(&path, checkpoint.to_json().as_bytes(), sync)
            .map_err(|e| format!("cannot write `{}`: {e}", path.display()))?;
        if sync {
            self.last_sync = Some(Instant::now());
        }
        self.written = Some(checkpoint.episode);
        self.unsynced = !sync;
        Ok(())
    }

    /// At the end of a run: writes the last boundary's state if it is newer than the file (on
    /// an interrupt or a failure), and makes the file durable.
    fn flush(&mut self) -> Result<(), String> {
        self.last_sync = None;
        match self.pending.take() {
            Some(c) => self.write(&c),
            None if self.unsynced => {
                let path = self.dir.join("checkpoint.json");
                std::fs::File::open(&path)
                    .and_then(|f| f.sync_all())
                    .map_err(|e| format!("cannot sync `{}`: {e}", path.display()))?;
                self.unsynced = false;
                Ok(())
            }
            None => Ok(()),
        }
    }
}

fn execute(p: Prepared, quiet: bool) -> ExitCode {
    let Prepared {
        mut runtime,
        manager,
        facts,
        settings,
        out_dir,
        first_episode,
    } = p;
    let checkpoints = Rc::new(RefCell::new(Checkpoints {
        dir: out_dir.clone(),
        every: settings.checkpoint_every,
        first_episode,
        episode: first_episode,
        written: (first_episode > 0).then_some(first_episode),
        pending: None,
        warned_unclean: false,
        managers: facts.managers.clone(),
        last_sync: None,
        unsynced: false,
    }));
    match &manager {
        Some(m) => {
            let hook = checkpoints.clone();
            runtime
                .on_boundary(m, BOUNDARY_SIGNAL, move |b| {
                    hook.borrow_mut().at_boundary(b)
                })
                .expect("a LearningManager has an episode_start signal");
        }
        None => eprintln!(
            "note: the agent has no {MANAGER_TYPE}, so the run has no episode boundaries and writes no checkpoints"
        ),
    }
    install_interrupt_handler(runtime.interrupt_flag());

    let live_keys = facts.keyboard_on_terminal && std::io::stdin().is_terminal();
    let mut display = Display::new(quiet || live_keys, facts.episodes, first_episode);
    let bar = display.bar();
    let last = Rc::new(std::cell::Cell::new(None::<f64>));
    let last_seen = last.clone();
    runtime.on_progress(move |p| {
        display.update(p);
        last_seen.set(Some(p.last_return));
    });
    let result = runtime.run();
    bar.finish_and_clear();
    let mut checkpoints = checkpoints.borrow_mut();
    let flushed = checkpoints.flush();
    let kept = || match checkpoints.written {
        Some(n) => format!(
            "the checkpoint after {n} episode(s) is in {}",
            out_dir.join("checkpoint.json").display()
        ),
        None => "no checkpoint was written".to_string(),
    };
    let diverged = matches!(&result, Err(e) if e.error.kind == ErrorKind::Diverged);
    // Diverged parameters are worthless (and hold NaN): keep the last good ones.
    let saved = if diverged {
        Ok(())
    } else {
        save_params(&runtime, &out_dir)
    };
    if let Err(e) = &flushed {
        eprintln!("error: cannot write the checkpoint: {e}");
    }
    match result {
        Ok(Outcome::Interrupted) => {
            if let Err(e) = saved {
                eprintln!("error: cannot save learned parameters: {e}");
            }
            eprintln!(
                "interrupted in episode {}; {}\n  = hint: continue with `skyrs run --resume {}`",
                checkpoints.episode,
                kept(),
                out_dir.display()
            );
            std::process::exit(crate::children::INTERRUPTED);
        }
        Ok(outcome) => {
            if let Err(e) = saved {
                eprintln!("error: cannot save learned parameters: {e}");
                return ExitCode::RunFailed;
            }
            if flushed.is_err() {
                return ExitCode::RunFailed;
            }
            // The learning curve is derived from episodes.csv; a failure to draw it is no
            // reason to fail the run. A run of zero episodes has nothing to draw.
            let ended_an_episode = last.get().is_some();
            if ended_an_episode
                && let Some(log) = facts.log_files.first()
                && let Err(e) = crate::plot_cmd::learning_curve_of(&out_dir, log)
            {
                eprintln!(
                    "warning: no learning-curve.svg: {e}\n  = note: the run itself is complete; `{log}` holds every episode"
                );
            }
            if !quiet {
                let how = match outcome {
                    Outcome::Completed => "finished",
                    Outcome::Stopped => "stopped by a module",
                    Outcome::Interrupted => unreachable!("handled above"),
                };
                let last = match last.get() {
                    Some(r) => format!("last return {r:.4}"),
                    None => "no episode ended".to_string(),
                };
                eprintln!("{how}: {last}; run directory {}", out_dir.display());
            }
            ExitCode::Ok
        }
        Err(e) if diverged => {
            eprintln!(
                "error: module `{}` diverged in episode {} (in `{}`): {}\n  = note: {}; learned parameters of the diverged run were not saved\n  = hint: lower the step size (alpha) or check the rewards, then resume with `skyrs run --resume {}` or start again",
                e.module,
                checkpoints.episode,
                e.port,
                e.error.message,
                kept(),
                out_dir.display()
            );
            ExitCode::RunFailed
        }
        Err(e) => {
            if let Err(s) = saved {
                eprintln!("error: cannot save learned parameters: {s}");
            }
            eprintln!(
                "error: in episode {}: {e}\n  = note: what was written so far is kept in {}; {}",
                checkpoints.episode,
                out_dir.display(),
                kept()
            );
            ExitCode::RunFailed
        }
    }
}

/// SIGINT and SIGTERM raise the runtime's interrupt flag: the run stops before the next event,
/// writes its checkpoint and logs, and exits 130. A second signal exits at once.
fn install_interrupt_handler(flag: Arc<AtomicBool>) {
    let result = ctrlc::set_handler(move || {
        if flag.swap(true, Ordering::SeqCst) {
            eprintln!("interrupted again: exiting without waiting");
            std::process::exit(crate::children::INTERRUPTED);
        }
    });
    if let Err(e) = result {
        eprintln!(
            "warning: cannot catch Ctrl-C ({e}); an interrupt will lose the episode in progress"
        );
    }
}

/// Said once, when an episode starts while other events are still queued: a checkpoint then
/// could not re-create them, so none is written at such a boundary.
fn unclean_warning(episode: u64, managers: &[String]) -> String {
    let why = match managers {
        [first, others @ ..] if !others.is_empty() => format!(
            "the agent has {} LearningManagers ({}) and `{first}` marks the episodes",
            managers.len(),
            managers.join(", ")
        ),
        _ => "a module emitted them together with episode_start".to_string(),
    };
    format!(
        "warning: episode {episode} starts while other events are pending ({why}), so no checkpoint is written there, nor at later such starts\n  = note: the run itself goes on normally; only `--resume` after an interrupt is affected: it continues from the last checkpoint written, if any\n  = hint: for a resumable run, let a single LearningManager start the episodes"
    )
}

/// `--out`, or `runs/AGENT-seedN` numbered `-2`, `-3`, ... when it already exists.
fn prepare_run_dir(out: Option<&Path>, load: &LoadArgs) -> Result<PathBuf, Refused> {
    let dir = match out {
        Some(d) => d.to_path_buf(),
        None => {
            let stem = load
                .file
                .file_stem()
                .map_or("agent".into(), |s| s.to_string_lossy().into_owned());
            let base = PathBuf::from("runs").join(format!("{stem}-seed{}", load.seed));
            let mut candidate = base.clone();
            let mut n = 2;
            while candidate.exists() {
                candidate = PathBuf::from(format!("{}-{n}", base.display()));
                n += 1;
            }
            candidate
        }
    };
    std::fs::create_dir_all(&dir).map_err(|e| {
        Refused(format!(
            "error: cannot create run directory `{}`: {e}",
            dir.display()
        ))
    })?;
    Ok(dir)
}

fn write_run_info(dir: &Path, settings: &Settings, resolved: &str) -> std::io::Result<()> {
    write_atomic(&dir.join("agent.resolved"), resolved.as_bytes())?;
    write_settings(dir, settings)
}

/// `run.json`: the options a `--resume` continues with.
fn write_settings(dir: &Path, settings: &Settings) -> std::io::Result<()> {
    let mut info = serde_json::to_value(settings).expect("json");
    info["skyrs_version"] = env!("CARGO_PKG_VERSION").into();
    let text = serde_json::to_string_pretty(&info).expect("json") + "\n";
    write_atomic(&dir.join("run.json"), text.as_bytes())
}

/// `params.json`: every learning module's parameters, in the versioned format `--load` reads.
fn save_params(runtime: &Runtime, dir: &Path) -> std::io::Result<()> {
    let params = Params::capture(runtime.modules());
    if params.modules.is_empty() {
        return Ok(());
    }
    write_atomic(&dir.join("params.json"), params.to_json().as_bytes())
}
