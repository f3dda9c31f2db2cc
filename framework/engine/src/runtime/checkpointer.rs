//! Checkpoints of a run as it goes: when to write one, and writing it safely.

use super::checkpoint::{CHECKPOINT_FILE, Cadence, Checkpoint, Params};
use super::error::RuntimeError;
use super::executor::Boundary;
use crate::output::replace_file;
use std::path::PathBuf;
use std::time::{Duration, Instant};

/// The boundary hook of `skyrs run`: checks learned parameters for NaN at every episode
/// boundary and writes the checkpoint when its [`Cadence`] says so (docs/reliability.md).
pub struct Checkpointer {
    dir: PathBuf,
    cadence: Cadence,
    first_episode: u64,
    /// The episodes the run ends after, if known (the last boundary always writes).
    total: Option<u64>,
    /// The episode in progress (the last boundary's).
    pub episode: u64,
    /// Episodes finished as of the checkpoint on disk, if any was written.
    pub written: Option<u64>,
    /// When the checkpoint on disk was written, or the run started.
    last_write: Instant,
    started: Instant,
    warned_unclean: bool,
    /// The agent's learning managers, for the warning about unclean boundaries.
    managers: Vec<String>,
    last_sync: Option<Instant>,
    /// The checkpoint on disk was written without syncing.
    unsynced: bool,
}

/// How often a checkpoint is synced to disk (see `Checkpointer::write`).
const SYNC_INTERVAL: Duration = Duration::from_secs(2);
/// How long a run must have lasted for its last checkpoint to be synced at the end.
const SYNC_AT_END_AFTER: Duration = Duration::from_secs(10);

impl Checkpointer {
    /// For a run in `dir` that starts at `first_episode` and ends after `total` episodes.
    pub fn new(dir: PathBuf, cadence: Cadence, first_episode: u64, total: Option<u64>) -> Self {
        Self {
            dir,
            cadence,
            first_episode,
            total,
            episode: first_episode,
            written: (first_episode > 0).then_some(first_episode),
            last_write: Instant::now(),
            started: Instant::now(),
            warned_unclean: false,
            managers: Vec::new(),
            // The first checkpoint of a short run is not synced at once either.
            last_sync: Some(Instant::now()),
            unsynced: false,
        }
    }

    /// Names the agent's learning managers (the first marks the episodes), so that the
    /// warning about boundaries that cannot be checkpointed can say why.
    pub fn with_managers(mut self, managers: Vec<String>) -> Self {
        self.managers = managers;
        self
    }

    /// The hook: call it from [`Runtime::on_boundary`](super::Runtime::on_boundary) for the
    /// learning manager's `episode_start`.
    pub fn at_boundary(&mut self, b: &Boundary<'_>) -> Result<(), RuntimeError> {
        let episode = b.value.as_int().map_or(0, |e| e.max(0) as u64);
        if episode == self.first_episode {
            return Ok(()); // the state the run started from
        }
        self.episode = episode;
        if !b.clean {
            if !self.warned_unclean {
                eprintln!("{}", unclean_warning(episode, &self.managers));
                self.warned_unclean = true;
            }
            return Ok(());
        }
        let due = b.interrupted
            || self.cadence.due(
                episode,
                self.first_episode,
                self.total,
                self.last_write.elapsed(),
            );
        if due {
            // A learner that did not notice its own NaN: its parameters tell. Checked before
            // each checkpoint (not at every boundary: asking every learner for its parameters
            // costs as much as an episode of a fast task), so no checkpoint holds NaN.
            let params = Params::capture(b.modules());
            if let Some(m) = params.first_non_finite() {
                return Err(RuntimeError::Diverged {
                    module: m.to_string(),
                    port: "parameters".into(),
                    message: format!(
                        "its learned parameters hold NaN or infinity after episode {}",
                        episode - 1
                    ),
                });
            }
            let checkpoint = Checkpoint::capture(episode, b.modules());
            self.write(&checkpoint)?;
        }
        Ok(())
    }

    fn write(&mut self, checkpoint: &Checkpoint) -> Result<(), RuntimeError> {
        let path = self.dir.join(CHECKPOINT_FILE);
        // Write-then-rename survives a killed process either way; syncing (which takes
        // milliseconds, longer than a maze episode) is what survives a power cut, so it is
        // done at most every SYNC_INTERVAL and at the end of a long run (`flush`).
        let sync = self.last_sync.is_none_or(|t| t.elapsed() >= SYNC_INTERVAL);
        replace_file(&path, &checkpoint.to_bytes(), sync)
            .map_err(|error| RuntimeError::CheckpointWrite { path, error })?;
        if sync {
            self.last_sync = Some(Instant::now());
        }
        self.written = Some(checkpoint.episode);
        self.last_write = Instant::now();
        self.unsynced = !sync;
        Ok(())
    }

    /// At the end of a run: makes the checkpoint on disk durable, if the run was long enough
    /// for that to matter. A sync waits for the disk (milliseconds, tens of them for a large
    /// state), which would double the time of a run of a fraction of a second; such a run's last
    /// checkpoint is left to the system's write-back. A process that is killed loses nothing
    /// either way; a power cut within seconds of the end may leave the previous checkpoint or a
    /// damaged one, which the checksum tells from a good one.
    pub fn flush(&mut self) -> Result<(), RuntimeError> {
        if !self.unsynced || self.started.elapsed() < SYNC_AT_END_AFTER {
            return Ok(());
        }
        let path = self.dir.join(CHECKPOINT_FILE);
        std::fs::File::open(&path)
            .and_then(|f| f.sync_all())
            .map_err(|error| RuntimeError::CheckpointWrite { path, error })?;
        self.unsynced = false;
        Ok(())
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
