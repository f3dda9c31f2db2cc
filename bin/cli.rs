//! The command line, declared with clap.

use clap::{Args, Parser, Subcommand};
use std::path::PathBuf;

#[derive(Parser, Debug)]
#[command(
    name = "skyrs",
    version,
    about = "Declarative module-graph reinforcement learning",
    long_about = "Runs agents written as scripts that declare modules and wire their ports.\n\
                  Exit codes: 0 ok, 1 the run failed, 2 bad input (script, options, files)."
)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Subcommand, Debug)]
pub enum Command {
    /// Run an agent: learn for the configured episodes, writing a run directory.
    Run(RunArgs),
    /// Parse, build and validate an agent without running it; print a summary.
    Check(LoadArgs),
    /// Print the agent's module graph in DOT (render with `dot -Tsvg`).
    Graph(LoadArgs),
    /// List every module type with its ports and config keys, or one type in detail.
    Modules(ModulesArgs),
    /// Run every (agent, run) pair as its own run directory, in parallel; aggregate and plot.
    Sweep(SweepArgs),
    /// Draw figures: a run directory's learning curve, or a sweep's Fig. 4 (and Figs. 5, 6).
    Plot(PlotArgs),
    /// Summarise a run's decision log (decisions.jsonl): what the policy chose, among which
    /// alternatives, with which values and probabilities.
    Decisions(DecisionsArgs),
}

#[derive(Args, Debug)]
pub struct DecisionsArgs {
    /// A run directory holding decisions.jsonl (or the file itself).
    pub run_dir: PathBuf,
    /// List every decision of this episode (numbered from 1) instead of the per-episode summary.
    #[arg(long)]
    pub episode: Option<i64>,
}

/// What every command that reads an agent takes.
#[derive(Args, Debug, Clone)]
pub struct LoadArgs {
    /// The agent script.
    pub file: PathBuf,
    /// Override a config value: MODULE.KEY=VALUE (repeatable), e.g. --set learner.gamma=0.9
    #[arg(long = "set", value_name = "MODULE.KEY=VALUE")]
    pub set: Vec<String>,
    /// Another folder to search for included files (repeatable).
    #[arg(long = "path", value_name = "DIR")]
    pub path: Vec<PathBuf>,
    /// The root seed every module's random stream derives from.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
}

#[derive(Args, Debug)]
pub struct RunArgs {
    /// The agent script (not with --resume, which reads it from the run directory).
    #[arg(required_unless_present = "resume", conflicts_with = "resume")]
    pub file: Option<PathBuf>,
    /// Override a config value: MODULE.KEY=VALUE (repeatable), e.g. --set learner.gamma=0.9
    #[arg(
        long = "set",
        value_name = "MODULE.KEY=VALUE",
        conflicts_with = "resume"
    )]
    pub set: Vec<String>,
    /// Another folder to search for included files (repeatable).
    #[arg(long = "path", value_name = "DIR", conflicts_with = "resume")]
    pub path: Vec<PathBuf>,
    /// The root seed every module's random stream derives from.
    #[arg(long, default_value_t = 1, conflicts_with = "resume")]
    pub seed: u64,
    /// Number of episodes (overrides the learning manager's `episodes`); with --resume, the
    /// count to continue to: more than the run was started with extends a finished run.
    #[arg(long)]
    pub episodes: Option<u64>,
    /// The run directory (default: runs/AGENT-seedN, numbered if it exists).
    #[arg(long, value_name = "DIR", conflicts_with = "resume")]
    pub out: Option<PathBuf>,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
    /// Continue the interrupted run in RUN_DIR from its last checkpoint, with its options.
    #[arg(long, value_name = "RUN_DIR")]
    pub resume: Option<PathBuf>,
    /// Start from the learned parameters in PARAMS (a run's params.json).
    #[arg(long, value_name = "PARAMS", conflicts_with = "resume")]
    pub load: Option<PathBuf>,
    /// Run the learned policy: no exploration, no learning.
    #[arg(long, conflicts_with = "resume")]
    pub greedy: bool,
    /// Write the checkpoint after every N episodes [default: at most every 5 s of wall time,
    /// after the first and before the last episode, and on Ctrl-C; or the resumed run's].
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u64).range(1..))]
    pub checkpoint_every: Option<u64>,
}

#[derive(Args, Debug)]
pub struct ModulesArgs {
    /// Show only this module type.
    pub type_name: Option<String>,
    /// List this plugin's module types instead of the built-in ones: a library path, or a
    /// name searched as `load "name"` is (repeatable).
    #[arg(long = "plugin", value_name = "PATH")]
    pub plugin: Vec<PathBuf>,
}

#[derive(Args, Debug)]
pub struct SweepArgs {
    /// The agents to compare.
    #[arg(required_unless_present_any = ["manifest", "collect"])]
    pub agents: Vec<PathBuf>,
    /// Runs per agent; run r uses seed `--seed + r`.
    #[arg(long, default_value_t = 10)]
    pub runs: usize,
    /// Episodes per run (overrides each agent's learning manager).
    #[arg(long)]
    pub episodes: Option<u64>,
    /// Runs executed at once (local backend).
    #[arg(short = 'j', long = "jobs", default_value_t = 1)]
    pub jobs: usize,
    /// The sweep directory (default runs/sweep): AGENT/run-R per run, manifest, aggregate.
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// The seed of run 0.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Config overrides applied to every run (repeatable).
    #[arg(long = "set", value_name = "MODULE.KEY=VALUE")]
    pub set: Vec<String>,
    /// Include search folders (repeatable).
    #[arg(long = "path", value_name = "DIR")]
    pub path: Vec<PathBuf>,
    /// Where the runs execute: child processes here, or a Slurm job array (docs/cluster.md).
    #[arg(long, value_enum, default_value_t = SweepBackend::Local)]
    pub backend: SweepBackend,
    /// Slurm: the partition to submit to (default: the cluster's default partition).
    #[arg(long, value_name = "P")]
    pub partition: Option<String>,
    /// Slurm: at most K array tasks run at once (`--array=0-(N-1)%K`).
    #[arg(long, value_name = "K", value_parser = clap::value_parser!(u64).range(1..))]
    pub max_parallel: Option<u64>,
    /// Slurm: the time limit of each array task, e.g. 30, 2:00:00 or 1-00:00:00.
    #[arg(long, value_name = "T")]
    pub time: Option<String>,
    /// Slurm: write the manifest and the sbatch script and print the script; submit nothing.
    #[arg(long)]
    pub dry_run: bool,
    /// Run one entry of this manifest (with --index or --index-from-env): an array task.
    #[arg(long, value_name = "FILE", conflicts_with_all = ["agents", "collect"], requires = "task_index")]
    pub manifest: Option<PathBuf>,
    /// The manifest entry to run, e.g. $SLURM_ARRAY_TASK_ID.
    #[arg(long, value_name = "I", group = "task_index", requires = "manifest")]
    pub index: Option<usize>,
    /// Read the entry to run from this environment variable, e.g. JOB_COMPLETION_INDEX.
    #[arg(long, value_name = "VAR", group = "task_index", requires = "manifest")]
    pub index_from_env: Option<String>,
    /// Aggregate the finished runs of the sweep in DIR, report missing or failed ones, plot.
    #[arg(long, value_name = "DIR", conflicts_with = "agents")]
    pub collect: Option<PathBuf>,
}

/// Where `skyrs sweep` executes its runs.
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum SweepBackend {
    /// `-j` child processes on this machine.
    Local,
    /// A Slurm job array submitted with sbatch; `--collect` aggregates when it is done.
    Slurm,
}

#[derive(Args, Debug)]
pub struct PlotArgs {
    /// A run directory or a sweep directory.
    pub dir: PathBuf,
    /// A sweep directory of the MANUAL agent's runs (run-*/episodes.csv), drawn as the `manual`
    /// line. Without it, reference lines are the sweep's agents named manual* and the
    /// manual*-episodes.csv files beside its aggregate.csv.
    #[arg(long, value_name = "DIR")]
    pub manual: Option<PathBuf>,
}
