//! A run's lifecycle, as `skyrs run` lives it: a run directory (created or resumed, locked,
//! checked to hold no other run), the files that describe the run (`run.json`,
//! `agent.resolved`), checkpoints at episode boundaries and resuming from them, the stop of a
//! diverged run, the interrupt flag, and `params.json` at the end (docs/reliability.md).
//!
//! ```no_run
//! # use skyrs_framework::run::{Host, Run, RunSettings};
//! # let registry = skyrs_api::Registry::new();
//! let mut host = Host::new(registry);
//! let settings = RunSettings { episodes: Some(10), ..RunSettings::new("agents/tutorial/maze-ql.agent", 1) };
//! let mut run = Run::fresh(settings, Some("runs/maze".as_ref()), &mut host).map_err(|e| e.render())?;
//! run.on_progress(|p| eprintln!("episode {}: {}", p.episodes_done, p.last_return));
//! let report = run.execute();
//! report.result.map_err(|e| e.to_string())?;
//! # Ok::<(), String>(())
//! ```

mod dir;
mod error;
mod execute;
mod host;
mod settings;
mod start;

pub use dir::{LOCK_FILE, RunLock};
pub use error::StartError;
pub use execute::RunReport;
pub use host::Host;
pub use settings::{RUN_FILE, RunSettings};
pub use start::{PARAMS_FILE, RESOLVED_FILE, ResumeOptions};

use crate::graph::Graph;
use crate::runtime::Runtime;
use skyrs_api::{ConfigValue, Progress};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::AtomicBool;

/// The module type whose `episode_start` marks the episode boundaries (the first one's, if
/// an agent has several).
pub const MANAGER_TYPE: &str = "LearningManager";
/// The manager's signal a checkpoint is taken just before.
pub const BOUNDARY_SIGNAL: &str = "episode_start";

/// A run ready to execute: its agent loaded, its state restored (from `--load` parameters or
/// a checkpoint), its directory prepared and locked.
pub struct Run {
    runtime: Runtime,
    graph: Graph,
    settings: RunSettings,
    dir: PathBuf,
    lock: Option<RunLock>,
    first_episode: u64,
    episodes_total: Option<u64>,
    managers: Vec<String>,
    without_params: Vec<String>,
    checkpoints: bool,
    on_progress: Option<Box<dyn FnMut(Progress)>>,
}

impl Run {
    fn new(
        agent: crate::Agent,
        settings: RunSettings,
        dir: PathBuf,
        lock: Option<RunLock>,
        first_episode: u64,
    ) -> Self {
        let runtime = Runtime::new(
            crate::runtime::Plan::new(&agent.graph),
            agent.instances,
            settings.run_info(&dir),
        );
        let g = &agent.graph.graph;
        let managers: Vec<_> = g
            .node_indices()
            .map(|i| &g[i])
            .filter(|n| n.spec.type_name == MANAGER_TYPE)
            .collect();
        let configured = managers
            .first()
            .and_then(|n| match n.config.get("episodes") {
                Some(ConfigValue::Int(e)) => u64::try_from(*e).ok(),
                _ => None,
            });
        let managers = managers.iter().map(|n| n.name.clone()).collect();
        Self {
            runtime,
            episodes_total: settings.episodes.or(configured),
            graph: agent.graph,
            settings,
            dir,
            lock,
            first_episode,
            managers,
            without_params: Vec::new(),
            checkpoints: true,
            on_progress: None,
        }
    }

    pub fn settings(&self) -> &RunSettings {
        &self.settings
    }

    /// The run directory.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// The agent's checked graph (its modules' types and configs).
    pub fn graph(&self) -> &Graph {
        &self.graph
    }

    /// The episode the run starts with: 0, or the checkpoint's.
    pub fn first_episode(&self) -> u64 {
        self.first_episode
    }

    /// The episodes the run ends after, if known: the settings' count, or the learning
    /// manager's configured one.
    pub fn episodes_total(&self) -> Option<u64> {
        self.episodes_total
    }

    /// The agent's learning managers in declaration order. Without one a run has no episode
    /// boundaries, so it writes no checkpoints and cannot be resumed.
    pub fn managers(&self) -> &[String] {
        &self.managers
    }

    /// The modules the `load` parameters had nothing for: they start from their configuration.
    pub fn modules_without_params(&self) -> &[String] {
        &self.without_params
    }

    /// A flag that, when raised (by a signal handler), stops the run at a safe point: the end
    /// of the episode in progress, checkpointed there; at once if the agent has no manager.
    pub fn interrupt_flag(&self) -> Arc<AtomicBool> {
        self.runtime.interrupt_flag()
    }

    /// Calls `f` whenever an episode ends.
    pub fn on_progress(&mut self, f: impl FnMut(Progress) + 'static) {
        self.on_progress = Some(Box::new(f));
    }

    /// No checkpoints, nor the check for NaN parameters that comes with each: to measure
    /// what they cost. Such a run cannot be resumed.
    pub fn without_checkpoints(mut self) -> Self {
        self.checkpoints = false;
        self
    }
}
