//! `skyrs run`: load, run with a progress bar, leave a run directory; checkpoints at episode
//! boundaries, `--resume`, `--load`, `--greedy`, Ctrl-C (docs/reliability.md).

use crate::cli::{LoadArgs, RunArgs};
use crate::progress::{AgentFacts, Display, MANAGER_TYPE};
use crate::{ExitCode, host};
use skyrs_api::{ErrorKind, RunInfo};
use skyrs_framework::output::write_atomic;
use skyrs_framework::runtime::{
    CHECKPOINT_FILE, CHECKPOINT_JSON_FILE, Cadence, Checkpoint, CheckpointError, Checkpointer,
    Params,
};
use skyrs_framework::{Agent, Outcome, Runtime};
use std::cell::RefCell;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::rc::Rc;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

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
    /// `--checkpoint-every`; none: by wall time ([`Cadence`]). A `run.json` of an earlier
    /// skyrs records 1 (its default).
    #[serde(default)]
    checkpoint_every: Option<u64>,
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
    facts: AgentFacts,
    runtime: Runtime,
    manager: Option<String>,
    settings: Settings,
    out_dir: PathBuf,
    /// The episode the run starts with (0, or the checkpoint's).
    first_episode: u64,
    /// The episodes the run ends after, if known.
    episodes_total: Option<u64>,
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
        checkpoint_every: args.checkpoint_every,
    };
    let out_dir = prepare_run_dir(args.out.as_deref(), &load)?;
    crate::run_dir::lock(&out_dir).map_err(Refused)?;
    crate::run_dir::check_reuse(&out_dir, &serde_json::to_value(&settings).expect("json"))
        .map_err(Refused)?;
    write_run_info(&out_dir, &settings, &agent.program.to_script()).map_err(|e| {
        Refused(format!(
            "error: cannot write the run directory `{}`: {e}",
            out_dir.display()
        ))
    })?;
    // A stale checkpoint in a reused `--out` folder must not be resumed with this run's logs.
    let _ = std::fs::remove_file(out_dir.join(CHECKPOINT_FILE));
    let _ = std::fs::remove_file(out_dir.join(CHECKPOINT_JSON_FILE));
    let facts = AgentFacts::of(&agent);
    let manager = facts.managers.first().cloned();
    let episodes_total = episodes_total(&agent, &settings);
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
        settings,
        out_dir,
        first_episode: 0,
        episodes_total,
        facts,
    })
}

fn prepare_resume(args: &RunArgs, dir: &Path) -> Result<Prepared, Refused> {
    if dir.join("run.json").exists() {
        crate::run_dir::lock(dir).map_err(Refused)?;
    }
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
        settings.checkpoint_every = Some(n);
    }
    let resolved = read("agent.resolved")?;
    let checkpoint = Checkpoint::read_dir(dir).map_err(|e| match e {
        CheckpointError::Missing(m) => Refused(format!(
            "error: {m}\n  = note: a run writes its first checkpoint after 5 s, before its last episode or on Ctrl-C (or per --checkpoint-every); start it again instead"
        )),
        CheckpointError::Corrupt(m) => Refused(format!(
            "error: the checkpoint is unusable: {m}\n  = hint: the run cannot be resumed from it; start it again (with another --out to keep this directory)"
        )),
    })?;
    if let Some(total) = args.episodes
        && total <= checkpoint.episode
    {
        return Err(Refused(format!(
            "error: `--episodes {total}`: the checkpoint in `{}` is already after {} episode(s)\n  = hint: give more than {} episodes to continue the run",
            dir.display(),
            checkpoint.episode,
            checkpoint.episode
        )));
    }
    // `--resume DIR --episodes TOTAL`: the resumed run goes on to `TOTAL` episodes, also past
    // the count it was started with (a finished run is extended). Nothing in a run depends on
    // its episode count but the point where it stops, so the extended run is byte for byte the
    // run that was started with `TOTAL`. `run.json` records the new count before the run
    // starts (once the checkpoint is accepted), so that a resume of an interrupted extension
    // keeps it.
    let extended = args
        .episodes
        .filter(|&total| settings.episodes != Some(total));
    if let Some(total) = extended {
        settings.episodes = Some(total);
    }
    // The resolved text is the agent the run really ran (includes, composites and overrides
    // applied), whatever happened to the original file since.
    let mut load = settings.load_args();
    load.set.clear();
    let agent = host::load_text(&load, &resolved).map_err(|f| Refused(f.render()))?;
    let facts = AgentFacts::of(&agent);
    let manager = facts.managers.first().cloned();
    let episodes_total = episodes_total(&agent, &settings);
    // Restored (and so checked whole, module by module) before anything in the directory
    // changes: a refused checkpoint leaves the run as it was.
    let mut runtime = agent.into_runtime(run_info(&settings, dir));
    checkpoint.restore(&mut runtime).map_err(|e| {
        Refused(format!(
            "error: cannot resume from the checkpoint in `{}`: {e}",
            dir.display()
        ))
    })?;
    if extended.is_some() {
        write_settings(dir, &settings).map_err(|e| {
            Refused(format!(
                "error: cannot update `{}`: {e}",
                dir.join("run.json").display()
            ))
        })?;
    }
    remove_stale_temporaries(dir);
    Ok(Prepared {
        runtime,
        manager,
        settings,
        out_dir: dir.to_path_buf(),
        first_episode: checkpoint.episode,
        episodes_total,
        facts,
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

/// The episodes a run ends after: `--episodes`, or its learning manager's configured count.
fn episodes_total(agent: &Agent, settings: &Settings) -> Option<u64> {
    settings.episodes.or_else(|| {
        let g = &agent.graph.graph;
        g.node_indices()
            .map(|i| &g[i])
            .find(|n| n.spec.type_name == MANAGER_TYPE)
            .and_then(|n| match n.config.get("episodes") {
                Some(skyrs_api::ConfigValue::Int(e)) => u64::try_from(*e).ok(),
                _ => None,
            })
    })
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

fn execute(p: Prepared, quiet: bool) -> ExitCode {
    let Prepared {
        mut runtime,
        manager,
        settings,
        out_dir,
        first_episode,
        episodes_total,
        facts,
    } = p;
    let checkpoints = Rc::new(RefCell::new(
        Checkpointer::new(
            out_dir.clone(),
            Cadence::from_count(settings.checkpoint_every),
            first_episode,
            episodes_total,
        )
        .with_managers(facts.managers.clone()),
    ));
    match &manager {
        Some(m) => {
            let hook = checkpoints.clone();
            runtime
                .on_boundary(m, BOUNDARY_SIGNAL, move |b| {
                    hook.borrow_mut().at_boundary(b)
                })
                .expect("a LearningManager has an episode_start signal");
            // Ctrl-C then ends the episode in progress and checkpoints there.
            runtime.finish_episode_on_interrupt();
        }
        None => eprintln!(
            "note: the agent has no {MANAGER_TYPE}, so the run has no episode boundaries and writes no checkpoints"
        ),
    }
    install_interrupt_handler(runtime.interrupt_flag());

    // The live keyboard view draws the terminal itself: no bar beside it.
    let live_keys = facts.keyboard_on_terminal && std::io::stdin().is_terminal();
    let mut display = Display::new(quiet || live_keys, episodes_total, first_episode);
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
            out_dir.join(CHECKPOINT_FILE).display()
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
                    "warning: no learning-curve plot: {e}\n  = note: the run itself is complete; `{log}` holds every episode"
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
                if let Some(summary) = crate::run_summary::last_episodes(&out_dir) {
                    eprint!("{summary}");
                }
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
