//! `skyrs sweep`: every (agent, run) pair as its own run directory, in parallel.
//!
//! The sweep is first written as a manifest (`manifest.tsv`), then each line is executed as a
//! `skyrs run` child process. Run `r` uses seed `--seed + r`, the same for every agent, so methods
//! are compared on the same random streams. A run whose directory holds `done` is skipped, unless
//! it was started with fewer episodes than `--episodes` now asks for: then it is extended from
//! its checkpoint to the new count (byte-identical to a run started with that count). A run
//! that holds a checkpoint is resumed; anything else is started afresh. At the end
//! `aggregate.csv` (every episode of every run) and `summary.csv` (per agent and episode: runs,
//! mean return, 95% confidence interval) are written and the figures are drawn (`skyrs plot`).
//!
//! The manifest is self-contained, so that any array scheduler can run one line of it with
//! `skyrs sweep --manifest FILE --index I` and nothing else (docs/cluster.md):
//!
//! ```text
//! # skyrs-sweep {"version":1,"episodes":40,"set":["learner.gamma=0.9"],"path":["/abs/inc"]}
//! index  agent  run  seed  dir  name
//! 0  /abs/agents/tutorial/maze-ql.agent  0  1  /abs/runs/sweep/maze-ql/run-0  maze-ql
//! ```
//!
//! The columns are separated by tabs; every path is absolute. `--backend slurm` writes the
//! manifest and `sweep.sbatch` (a job array over the manifest's indices) and submits it;
//! `--collect DIR` aggregates what finished.

use crate::children;
use crate::cli::{SweepArgs, SweepBackend};
use crate::results::{EpisodeTable, mean_ci95};
use crate::{ExitCode, plot_cmd, run_cmd};
use skyrs_framework::output::write_atomic;
use skyrs_framework::runtime::Checkpoint;
use std::collections::VecDeque;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::Mutex;
use std::time::Instant;

/// One line of the manifest.
#[derive(Clone, Debug)]
pub struct Entry {
    pub index: usize,
    pub agent: PathBuf,
    pub name: String,
    pub run: usize,
    pub seed: u64,
    pub dir: PathBuf,
}

/// What every run of a sweep is started with besides its agent, seed and directory (the
/// manifest's header).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct RunSettings {
    pub episodes: Option<u64>,
    pub set: Vec<String>,
    pub path: Vec<PathBuf>,
}

/// A whole manifest: the shared settings and one entry per (agent, run).
#[derive(Clone, Debug)]
pub struct Manifest {
    pub settings: RunSettings,
    pub entries: Vec<Entry>,
}

const HEADER_TAG: &str = "# skyrs-sweep ";
const COLUMNS: &str = "index\tagent\trun\tseed\tdir\tname";

fn absolute(p: &Path) -> PathBuf {
    std::path::absolute(p).unwrap_or_else(|_| p.to_path_buf())
}

/// An agent's name in the sweep: its file name without the extension.
fn agent_name(agent: &Path) -> String {
    agent
        .file_stem()
        .map_or("agent".into(), |s| s.to_string_lossy().into_owned())
}

/// Each agent's name is its runs' folder and a field of the sweep's CSV files, so two agents
/// may not share one (their runs would be one agent's), and a name may not hold what would
/// split a field.
fn check_names(agents: &[PathBuf]) -> Result<(), String> {
    let mut seen: Vec<(String, &Path)> = Vec::new();
    for agent in agents {
        let name = agent_name(agent);
        if let Some(c) = name
            .chars()
            .find(|c| matches!(c, ',' | '"' | '\t' | '\n' | '\r'))
        {
            return Err(format!(
                "error: the agent name `{name}` (from `{}`) contains {c:?}, which would split a field of aggregate.csv\n  = hint: rename the agent file",
                agent.display()
            ));
        }
        if let Some((_, first)) = seen.iter().find(|(n, _)| *n == name) {
            return Err(format!(
                "error: `{}` and `{}` are both named `{name}` in the sweep, so their runs would share one folder\n  = hint: give one of them another file name (copy it, e.g. `{name}-b.agent`)",
                first.display(),
                agent.display()
            ));
        }
        seen.push((name, agent));
    }
    Ok(())
}

pub fn manifest(args: &SweepArgs, out: &Path) -> Vec<Entry> {
    let mut entries = Vec::new();
    for agent in &args.agents {
        let name = agent_name(agent);
        for run in 0..args.runs {
            entries.push(Entry {
                index: entries.len(),
                agent: absolute(agent),
                name: name.clone(),
                run,
                seed: args.seed + run as u64,
                dir: out.join(&name).join(format!("run-{run}")),
            });
        }
    }
    entries
}

impl Manifest {
    pub fn to_text(&self) -> String {
        let header = serde_json::json!({
            "version": 1,
            "episodes": self.settings.episodes,
            "set": self.settings.set,
            "path": self.settings.path.iter().map(|p| p.display().to_string()).collect::<Vec<_>>(),
        });
        let mut text = format!("{HEADER_TAG}{header}\n{COLUMNS}\n");
        for e in &self.entries {
            let _ = writeln!(
                text,
                "{}\t{}\t{}\t{}\t{}\t{}",
                e.index,
                e.agent.display(),
                e.run,
                e.seed,
                e.dir.display(),
                e.name
            );
        }
        text
    }

    pub fn parse(text: &str) -> Result<Self, String> {
        let mut settings = None;
        let mut entries = Vec::new();
        for (n, line) in text.lines().enumerate() {
            let at = || format!("line {}", n + 1);
            if let Some(json) = line.strip_prefix(HEADER_TAG) {
                let v: serde_json::Value =
                    serde_json::from_str(json).map_err(|e| format!("{}: {e}", at()))?;
                let strings = |key: &str| -> Vec<String> {
                    v[key]
                        .as_array()
                        .map(|a| {
                            a.iter()
                                .filter_map(|s| s.as_str().map(str::to_string))
                                .collect()
                        })
                        .unwrap_or_default()
                };
                settings = Some(RunSettings {
                    episodes: v["episodes"].as_u64(),
                    set: strings("set"),
                    path: strings("path").into_iter().map(PathBuf::from).collect(),
                });
                continue;
            }
            if line.starts_with('#') || line.trim().is_empty() || line.starts_with("index\t") {
                continue;
            }
            let f: Vec<&str> = line.split('\t').collect();
            if f.len() < 5 {
                return Err(format!("{}: expected the columns {COLUMNS:?}", at()));
            }
            let num = |s: &str, what: &str| {
                s.parse::<u64>()
                    .map_err(|_| format!("{}: bad {what} `{s}`", at()))
            };
            let agent = PathBuf::from(f[1]);
            let name = match f.get(5) {
                Some(n) if !n.is_empty() => n.to_string(),
                _ => agent_name(&agent),
            };
            entries.push(Entry {
                index: num(f[0], "index")? as usize,
                agent,
                name,
                run: num(f[2], "run")? as usize,
                seed: num(f[3], "seed")?,
                dir: PathBuf::from(f[4]),
            });
        }
        let settings =
            settings.ok_or("no `# skyrs-sweep {...}` header line (written by skyrs sweep)")?;
        Ok(Self { settings, entries })
    }

    pub fn read(path: &Path) -> Result<Self, String> {
        let text = std::fs::read_to_string(path)
            .map_err(|e| format!("cannot read `{}`: {e}", path.display()))?;
        Self::parse(&text).map_err(|e| format!("`{}`: {e}", path.display()))
    }
}

pub fn sweep(args: &SweepArgs) -> ExitCode {
    if let Some(file) = &args.manifest {
        return run_index(args, file);
    }
    if let Some(dir) = &args.collect {
        return collect(dir);
    }
    if args.agents.is_empty() || args.runs == 0 {
        eprintln!("error: a sweep needs at least one agent and --runs ≥ 1");
        return ExitCode::BadInput;
    }
    if args.backend == SweepBackend::Local
        && (args.partition.is_some()
            || args.max_parallel.is_some()
            || args.time.is_some()
            || args.dry_run)
    {
        eprintln!("error: --partition, --max-parallel, --time and --dry-run need --backend slurm");
        return ExitCode::BadInput;
    }
    // Before the output folder is made: a refused sweep leaves nothing behind.
    if let Err(e) = check_names(&args.agents) {
        eprintln!("{e}");
        return ExitCode::BadInput;
    }
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("runs/sweep"));
    if let Err(e) = std::fs::create_dir_all(&out) {
        eprintln!("error: cannot create `{}`: {e}", out.display());
        return ExitCode::BadInput;
    }
    let out = absolute(&out);
    // Check every agent once before starting dozens of runs.
    for agent in &args.agents {
        let load = crate::cli::LoadArgs {
            file: agent.clone(),
            set: args.set.clone(),
            path: args.path.clone(),
            seed: args.seed,
        };
        if let Err(f) = crate::host::load(&load) {
            eprint!("{}", f.render());
            return ExitCode::BadInput;
        }
    }
    let manifest = Manifest {
        settings: RunSettings {
            episodes: args.episodes,
            set: args.set.clone(),
            path: args.path.iter().map(|p| absolute(p)).collect(),
        },
        entries: manifest(args, &out),
    };
    if let Err(e) = write_atomic(&out.join("manifest.tsv"), manifest.to_text().as_bytes()) {
        eprintln!("error: cannot write the manifest: {e}");
        return ExitCode::BadInput;
    }
    match args.backend {
        SweepBackend::Local => sweep_local(args, &manifest, &out),
        SweepBackend::Slurm => submit_slurm(args, &manifest, &out),
    }
}

fn sweep_local(args: &SweepArgs, manifest: &Manifest, out: &Path) -> ExitCode {
    let entries = &manifest.entries;
    let started = Instant::now();
    // Run-major order (run 0 of every agent, then run 1, ...): a sweep stopped part-way
    // leaves every agent with about the same number of finished runs.
    let mut order: Vec<Entry> = entries.to_vec();
    order.sort_by_key(|e| (e.run, e.index));
    let queue = Mutex::new(order.into_iter().collect::<VecDeque<_>>());
    let failures = Mutex::new(Vec::new());
    let finished = Mutex::new(0usize);
    let jobs = args.jobs.max(1);
    children::forward_interrupts();
    std::thread::scope(|scope| {
        for _ in 0..jobs {
            scope.spawn(|| {
                loop {
                    // Take the entry in its own statement: a guard in a `while let` scrutinee
                    // would stay locked for the whole run and serialise the workers.
                    if children::interrupted() {
                        break;
                    }
                    let next = queue.lock().unwrap().pop_front();
                    let Some(entry) = next else {
                        break;
                    };
                    let result = run_entry(&entry, &manifest.settings);
                    let mut done = finished.lock().unwrap();
                    *done += 1;
                    match result {
                        Ok(Ran::Interrupted) => eprintln!(
                            "[{}/{}] {} run {}: interrupted (checkpointed)",
                            *done,
                            entries.len(),
                            entry.name,
                            entry.run
                        ),
                        Ok(Ran::Finished(note)) => eprintln!(
                            "[{}/{}] {} run {}: {note}",
                            *done,
                            entries.len(),
                            entry.name,
                            entry.run
                        ),
                        Err(e) => {
                            eprintln!(
                                "[{}/{}] {} run {}: FAILED: {e}",
                                *done,
                                entries.len(),
                                entry.name,
                                entry.run
                            );
                            failures
                                .lock()
                                .unwrap()
                                .push(format!("{} run {}: {e}", entry.name, entry.run));
                        }
                    }
                }
            });
        }
    });
    let wall = started.elapsed().as_secs_f64();
    if children::interrupted() {
        let done = entries
            .iter()
            .filter(|e| run_state(e) == RunState::Done)
            .count();
        eprintln!(
            "sweep interrupted after {wall:.1} s: {done} of {} runs done, the others kept at their last checkpoint\n  = hint: run the same command again to continue",
            entries.len()
        );
        std::process::exit(children::INTERRUPTED);
    }
    if let Err(e) = aggregate(entries, out) {
        eprintln!("error: cannot aggregate: {e}");
        return ExitCode::RunFailed;
    }
    let _ = plot_cmd::plot_dir(out, None);
    let failures = failures.into_inner().unwrap();
    eprintln!(
        "sweep: {} runs ({} failed) in {wall:.1} s with {jobs} jobs ({:.1} CPU s in the runs); aggregate in {}",
        entries.len(),
        failures.len(),
        children::cpu_seconds(),
        out.join("aggregate.csv").display()
    );
    if failures.is_empty() {
        ExitCode::Ok
    } else {
        ExitCode::RunFailed
    }
}

/// The sbatch script of a sweep: one array task per manifest entry.
pub fn sbatch_script(args: &SweepArgs, manifest: &Manifest, out: &Path, exe: &Path) -> String {
    let n = manifest.entries.len();
    let mut array = format!("0-{}", n.saturating_sub(1));
    if let Some(k) = args.max_parallel {
        let _ = write!(array, "%{k}");
    }
    let name = out
        .file_name()
        .map_or("sweep".into(), |s| s.to_string_lossy().into_owned());
    let mut s = String::from("#!/bin/bash\n");
    let _ = writeln!(
        s,
        "# skyrs sweep: {n} runs, one array task each; collect with"
    );
    let _ = writeln!(s, "#   {} sweep --collect {}", exe.display(), out.display());
    let _ = writeln!(s, "#SBATCH --job-name=skyrs-{name}");
    let _ = writeln!(s, "#SBATCH --array={array}");
    let _ = writeln!(s, "#SBATCH --ntasks=1");
    let _ = writeln!(s, "#SBATCH --cpus-per-task=1");
    let _ = writeln!(s, "#SBATCH --output={}/slurm/%A_%a.out", out.display());
    if let Some(p) = &args.partition {
        let _ = writeln!(s, "#SBATCH --partition={p}");
    }
    if let Some(t) = &args.time {
        let _ = writeln!(s, "#SBATCH --time={t}");
    }
    // A task that is requeued (preemption, node failure) resumes its run from its checkpoint.
    let _ = writeln!(s, "#SBATCH --requeue");
    s.push_str("set -euo pipefail\n");
    let _ = writeln!(
        s,
        "exec {} sweep --manifest {} --index \"$SLURM_ARRAY_TASK_ID\"",
        shell_quote(&exe.display().to_string()),
        shell_quote(&out.join("manifest.tsv").display().to_string())
    );
    s
}

fn shell_quote(s: &str) -> String {
    if s.chars()
        .all(|c| c.is_ascii_alphanumeric() || "/._-+=:,@".contains(c))
    {
        s.to_string()
    } else {
        format!("'{}'", s.replace('\'', "'\\''"))
    }
}

fn submit_slurm(args: &SweepArgs, manifest: &Manifest, out: &Path) -> ExitCode {
    let exe = match std::env::current_exe() {
        Ok(e) => e,
        Err(e) => {
            eprintln!("error: cannot find the skyrs executable: {e}");
            return ExitCode::BadInput;
        }
    };
    let script = sbatch_script(args, manifest, out, &exe);
    let path = out.join("sweep.sbatch");
    if let Err(e) = std::fs::create_dir_all(out.join("slurm"))
        .and_then(|_| write_atomic(&path, script.as_bytes()))
    {
        eprintln!("error: cannot write `{}`: {e}", path.display());
        return ExitCode::BadInput;
    }
    if args.dry_run {
        print!("{script}");
        eprintln!(
            "dry run: wrote {} and {}; submit with `sbatch {}`",
            out.join("manifest.tsv").display(),
            path.display(),
            path.display()
        );
        return ExitCode::Ok;
    }
    let output = match Command::new("sbatch").arg("--parsable").arg(&path).output() {
        Ok(o) => o,
        Err(e) => {
            eprintln!(
                "error: cannot run sbatch: {e} (is Slurm installed? --dry-run prints the script)"
            );
            return ExitCode::RunFailed;
        }
    };
    if !output.status.success() {
        eprintln!(
            "error: sbatch failed: {}",
            String::from_utf8_lossy(&output.stderr).trim()
        );
        return ExitCode::RunFailed;
    }
    // `--parsable` prints `JOBID` or `JOBID;CLUSTER`.
    let stdout = String::from_utf8_lossy(&output.stdout);
    let job = stdout.trim().split(';').next().unwrap_or("").to_string();
    let _ = write_atomic(&out.join("slurm-job"), format!("{job}\n").as_bytes());
    println!("{job}");
    eprintln!(
        "submitted job array {job} ({} tasks); when `squeue -j {job}` is empty: skyrs sweep --collect {}",
        manifest.entries.len(),
        out.display()
    );
    ExitCode::Ok
}

/// `--manifest FILE --index I`: run exactly entry I (an array task).
fn run_index(args: &SweepArgs, file: &Path) -> ExitCode {
    let index = match (&args.index, &args.index_from_env) {
        (Some(i), _) => *i,
        (None, Some(var)) => match std::env::var(var).ok().and_then(|v| v.trim().parse().ok()) {
            Some(i) => i,
            None => {
                eprintln!("error: the environment variable {var} does not hold an index");
                return ExitCode::BadInput;
            }
        },
        (None, None) => {
            eprintln!("error: --manifest needs --index I or --index-from-env VAR");
            return ExitCode::BadInput;
        }
    };
    let manifest = match Manifest::read(file) {
        Ok(m) => m,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::BadInput;
        }
    };
    let Some(entry) = manifest.entries.iter().find(|e| e.index == index) else {
        eprintln!(
            "error: `{}` has no entry {index} ({} entries)",
            file.display(),
            manifest.entries.len()
        );
        return ExitCode::BadInput;
    };
    children::forward_interrupts();
    match run_entry(entry, &manifest.settings) {
        Ok(Ran::Finished(note)) => {
            eprintln!("[{index}] {} run {}: {note}", entry.name, entry.run);
            ExitCode::Ok
        }
        Ok(Ran::Interrupted) => {
            eprintln!(
                "[{index}] {} run {}: interrupted (checkpointed; run this index again to resume)",
                entry.name, entry.run
            );
            std::process::exit(children::INTERRUPTED);
        }
        Err(e) => {
            eprintln!("[{index}] {} run {}: FAILED: {e}", entry.name, entry.run);
            ExitCode::RunFailed
        }
    }
}

/// The state of one entry's run directory.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum RunState {
    Done,
    Failed(String),
    /// Started and checkpointed, not finished (running, or interrupted: rerun its index).
    Incomplete,
    Missing,
}

pub fn run_state(entry: &Entry) -> RunState {
    if entry.dir.join("done").exists() {
        RunState::Done
    } else if let Ok(why) = std::fs::read_to_string(entry.dir.join("failed")) {
        RunState::Failed(why.trim().to_string())
    } else if Checkpoint::exists_in(&entry.dir) {
        RunState::Incomplete
    } else {
        RunState::Missing
    }
}

/// `--collect DIR`: aggregate the finished runs, report the others, plot.
fn collect(dir: &Path) -> ExitCode {
    let manifest = match Manifest::read(&dir.join("manifest.tsv")) {
        Ok(m) => m,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::BadInput;
        }
    };
    let mut finished = Vec::new();
    let mut unfinished = Vec::new();
    for e in &manifest.entries {
        match run_state(e) {
            RunState::Done => finished.push(e.clone()),
            state => {
                let what = match &state {
                    RunState::Failed(why) => format!("failed: {why}"),
                    RunState::Incomplete => {
                        "incomplete (checkpointed; rerun its index to resume)".into()
                    }
                    _ => "missing".into(),
                };
                eprintln!(
                    "index {}: {} run {} ({}): {what}",
                    e.index,
                    e.name,
                    e.run,
                    e.dir.display()
                );
                unfinished.push(e.index);
            }
        }
    }
    if let Err(e) = aggregate(&finished, dir) {
        eprintln!("error: cannot aggregate: {e}");
        return ExitCode::RunFailed;
    }
    let _ = plot_cmd::plot_dir(dir, None);
    eprintln!(
        "collect: {} of {} runs finished; aggregate in {}",
        finished.len(),
        manifest.entries.len(),
        dir.join("aggregate.csv").display()
    );
    if unfinished.is_empty() {
        ExitCode::Ok
    } else {
        let list: Vec<String> = unfinished.iter().map(usize::to_string).collect();
        eprintln!("collect: not finished: indices {}", list.join(","));
        ExitCode::RunFailed
    }
}

/// How `run_entry` ended, when the run did not fail.
pub enum Ran {
    /// Finished (or already done): what happened, for the log.
    Finished(String),
    /// Stopped by an interrupt after writing its checkpoint; the next sweep resumes it.
    Interrupted,
}

/// Runs one manifest entry as a child process unless it is already done. A run started with
/// fewer episodes than the sweep now asks for is continued from its checkpoint to the new
/// count (`skyrs run --resume DIR --episodes E`), finished or not.
pub fn run_entry(entry: &Entry, settings: &RunSettings) -> Result<Ran, String> {
    let done_marker = entry.dir.join("done");
    let checkpointed = Checkpoint::exists_in(&entry.dir);
    // Only a sweep that asks for a count compares it with the run's. A run started without
    // `--episodes` ran its agent's own count: the episodes it logged.
    let recorded = settings.episodes.and_then(|_| {
        run_cmd::recorded_episodes(&entry.dir).or_else(|| logged_episodes(&entry.dir))
    });
    let extend_to = match (settings.episodes, recorded) {
        (Some(wanted), Some(had)) if wanted > had && checkpointed => Some(wanted),
        _ => None,
    };
    if done_marker.exists() {
        if extend_to.is_none() {
            return Ok(Ran::Finished("already done, skipped".into()));
        }
        std::fs::remove_file(&done_marker).map_err(|e| e.to_string())?;
    }
    std::fs::create_dir_all(&entry.dir).map_err(|e| e.to_string())?;
    let failed_marker = entry.dir.join("failed");
    let _ = std::fs::remove_file(&failed_marker);
    let exe = std::env::current_exe().map_err(|e| e.to_string())?;
    let mut cmd = Command::new(exe);
    if checkpointed {
        cmd.args(["run", "--quiet", "--resume"]).arg(&entry.dir);
        if let Some(e) = extend_to {
            cmd.args(["--episodes", &e.to_string()]);
        }
    } else {
        cmd.arg("run")
            .arg(&entry.agent)
            .args(["--quiet", "--seed", &entry.seed.to_string(), "--out"])
            .arg(&entry.dir);
        if let Some(e) = settings.episodes {
            cmd.args(["--episodes", &e.to_string()]);
        }
        for s in &settings.set {
            cmd.args(["--set", s]);
        }
        for p in &settings.path {
            cmd.arg("--path").arg(p);
        }
    }
    let t = Instant::now();
    let output = children::output(&mut cmd).map_err(|e| format!("cannot start skyrs: {e}"))?;
    let _ = std::fs::write(entry.dir.join("stderr.log"), &output.stderr);
    // Killed by the signal itself (before its handler was installed) counts as interrupted too:
    // its last checkpoint, if any, is intact.
    let signalled = output
        .status
        .code()
        .is_none_or(|c| c == children::INTERRUPTED);
    if !output.status.success() && signalled && children::interrupted() {
        return Ok(Ran::Interrupted);
    }
    if !output.status.success() {
        let last = String::from_utf8_lossy(&output.stderr)
            .lines()
            .find(|l| l.starts_with("error"))
            .unwrap_or("")
            .to_string();
        let why = format!("exit {:?} {last}", output.status.code());
        let _ = std::fs::write(&failed_marker, format!("{why}\n"));
        return Err(why);
    }
    std::fs::write(&done_marker, b"").map_err(|e| e.to_string())?;
    let took = t.elapsed().as_secs_f64();
    Ok(Ran::Finished(match (extend_to, recorded) {
        (Some(e), Some(had)) => format!("extended from {had} to {e} episodes in {took:.1} s"),
        _ => format!("done in {took:.1} s"),
    }))
}

/// How many episodes a run directory's `episodes.csv` holds, if it has one.
fn logged_episodes(dir: &Path) -> Option<u64> {
    let table = EpisodeTable::read(&dir.join("episodes.csv")).ok()?;
    Some(table.rows.len() as u64)
}

/// `aggregate.csv` and `summary.csv` from the finished runs.
///
/// Runs need not log the same columns (agents of different tasks, or runs made by builds that
/// logged different columns): `aggregate.csv` has every column any run logged, in the order
/// first seen, and a run's row leaves the columns it did not log empty.
pub fn aggregate(entries: &[Entry], out: &Path) -> Result<(), String> {
    let tables: Vec<(&Entry, EpisodeTable)> = entries
        .iter()
        .filter_map(|e| Some((e, EpisodeTable::read(&e.dir.join("episodes.csv")).ok()?)))
        .collect();
    let mut columns: Vec<&str> = Vec::new();
    for (_, table) in &tables {
        for c in &table.columns {
            if !columns.contains(&c.as_str()) {
                columns.push(c);
            }
        }
    }
    let mut all = String::new();
    if !tables.is_empty() {
        let _ = writeln!(all, "agent,run,seed,{}", columns.join(","));
    }
    let mut per_agent: Vec<(String, Vec<Vec<f64>>)> = Vec::new();
    for (e, table) in &tables {
        let at: Vec<Option<usize>> = columns
            .iter()
            .map(|c| table.columns.iter().position(|t| t == c))
            .collect();
        for row in &table.rows {
            let fields: Vec<String> = at
                .iter()
                .map(|i| {
                    i.and_then(|i| row.get(i))
                        .map_or(String::new(), f64::to_string)
                })
                .collect();
            let _ = writeln!(all, "{},{},{},{}", e.name, e.run, e.seed, fields.join(","));
        }
        let returns = table.column("return").unwrap_or_default();
        match per_agent.iter_mut().find(|(n, _)| *n == e.name) {
            Some((_, runs)) => runs.push(returns),
            None => per_agent.push((e.name.clone(), vec![returns])),
        }
    }
    write_atomic(&out.join("aggregate.csv"), all.as_bytes()).map_err(|e| e.to_string())?;
    let mut summary = String::from("agent,episode,runs,mean_return,ci95_low,ci95_high\n");
    for (name, runs) in &per_agent {
        let longest = runs.iter().map(Vec::len).max().unwrap_or(0);
        for ep in 0..longest {
            let xs: Vec<f64> = runs.iter().filter_map(|r| r.get(ep).copied()).collect();
            let (m, lo, hi) = mean_ci95(&xs);
            let _ = writeln!(summary, "{name},{ep},{},{m},{lo},{hi}", xs.len());
        }
    }
    write_atomic(&out.join("summary.csv"), summary.as_bytes()).map_err(|e| e.to_string())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn manifest_round_trips() {
        let m = Manifest {
            settings: RunSettings {
                episodes: Some(40),
                set: vec!["learner.gamma=0.8".into(), "maze.max_steps=50".into()],
                path: vec![PathBuf::from("/inc/a b")],
            },
            entries: vec![Entry {
                index: 0,
                agent: PathBuf::from("/agents/maze-ql.agent"),
                name: "maze-ql".into(),
                run: 0,
                seed: 7,
                dir: PathBuf::from("/out/maze-ql/run-0"),
            }],
        };
        let back = Manifest::parse(&m.to_text()).unwrap();
        assert_eq!(back.settings, m.settings);
        assert_eq!(back.entries.len(), 1);
        let (a, b) = (&back.entries[0], &m.entries[0]);
        assert_eq!(
            (a.index, &a.agent, &a.name, a.run, a.seed, &a.dir),
            (b.index, &b.agent, &b.name, b.run, b.seed, &b.dir)
        );
        assert!(
            Manifest::parse("index\tagent\trun\tseed\tdir\n").is_err(),
            "the header line is required"
        );
    }

    #[test]
    fn aggregate_aligns_runs_that_logged_different_columns() {
        let out = std::env::temp_dir().join(format!("skyrs-aggregate-{}", std::process::id()));
        let run = |name: &str, csv: &str| {
            let dir = out.join(name);
            std::fs::create_dir_all(&dir).unwrap();
            std::fs::write(dir.join("episodes.csv"), csv).unwrap();
            Entry {
                index: 0,
                agent: PathBuf::from(format!("/agents/{name}.agent")),
                name: name.into(),
                run: 0,
                seed: 1,
                dir,
            }
        };
        let entries = [
            run("old", "episode,return,fell,time\n0,-1.5,1,4\n"),
            run("new", "episode,return,fell,blowup,time\n0,2,0,0,75\n"),
            run("maze", "episode,return,steps\n0,0.5,17\n"),
        ];
        aggregate(&entries, &out).unwrap();
        let text = std::fs::read_to_string(out.join("aggregate.csv")).unwrap();
        std::fs::remove_dir_all(&out).unwrap();
        assert_eq!(
            text,
            "agent,run,seed,episode,return,fell,time,blowup,steps\n\
             old,0,1,0,-1.5,1,4,,\n\
             new,0,1,0,2,0,75,0,\n\
             maze,0,1,0,0.5,,,,17\n"
        );
    }

    #[test]
    fn shell_quoting() {
        assert_eq!(shell_quote("/a/b-c_d.tsv"), "/a/b-c_d.tsv");
        assert_eq!(shell_quote("/a b/it's"), "'/a b/it'\\''s'");
    }
}
