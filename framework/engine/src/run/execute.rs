//! Executing a run: checkpoints at the manager's episode boundaries, the stop of a diverged
//! run, `params.json` at the end.

use super::start::PARAMS_FILE;
use super::{BOUNDARY_SIGNAL, Run, RunLock};
use crate::output::write_atomic;
use crate::runtime::{
    CHECKPOINT_FILE, Cadence, Checkpointer, Outcome, Params, Runtime, RuntimeError,
};
use std::cell::{Cell, RefCell};
use std::path::{Path, PathBuf};
use std::rc::Rc;

/// How a run ended and what it left.
#[derive(Debug)]
pub struct RunReport {
    /// The run directory.
    pub dir: PathBuf,
    /// How the run ended, or why it failed.
    pub result: Result<Outcome, RuntimeError>,
    /// The episode in progress at the end (the last boundary's).
    pub episode: u64,
    /// Episodes finished as of the checkpoint on disk, if there is one.
    pub checkpoint: Option<u64>,
    /// Making the last checkpoint durable.
    pub flushed: Result<(), RuntimeError>,
    /// Writing `params.json`. Not done (and `Ok`) after a divergence: diverged parameters are
    /// worthless and hold NaN, so the last good ones are kept.
    pub params: std::io::Result<()>,
    /// The return of the last episode that ended, if any did.
    pub last_return: Option<f64>,
    /// Held while the report lives, for what is done with the directory after the run.
    _lock: Option<RunLock>,
}

impl RunReport {
    /// The run stopped because a module's numbers became NaN or infinite.
    pub fn diverged(&self) -> bool {
        matches!(self.result, Err(RuntimeError::Diverged { .. }))
    }

    /// Where the checkpoint is.
    pub fn checkpoint_file(&self) -> PathBuf {
        self.dir.join(CHECKPOINT_FILE)
    }
}

impl Run {
    /// Runs to the end: all episodes, a module's stop, a failure, or the interrupt flag.
    pub fn execute(self) -> RunReport {
        let Run {
            mut runtime,
            settings,
            dir,
            lock,
            first_episode,
            episodes_total,
            managers,
            checkpoints,
            on_progress,
            ..
        } = self;
        let checkpointer = Rc::new(RefCell::new(
            Checkpointer::new(
                dir.clone(),
                Cadence::from_count(settings.checkpoint_every),
                first_episode,
                episodes_total,
            )
            .with_managers(managers.clone()),
        ));
        if checkpoints && let Some(manager) = managers.first() {
            let hook = checkpointer.clone();
            runtime
                .on_boundary(manager, BOUNDARY_SIGNAL, move |b| {
                    hook.borrow_mut().at_boundary(b)
                })
                .expect("a LearningManager has an episode_start signal");
            // An interrupt then ends the episode in progress and checkpoints there.
            runtime.finish_episode_on_interrupt();
        }
        let last = Rc::new(Cell::new(None::<f64>));
        let seen = last.clone();
        let mut on_progress = on_progress;
        runtime.on_progress(move |p| {
            seen.set(Some(p.last_return));
            if let Some(f) = &mut on_progress {
                f(p);
            }
        });
        let result = runtime.run();
        let mut checkpointer = checkpointer.borrow_mut();
        let flushed = checkpointer.flush();
        let diverged = matches!(result, Err(RuntimeError::Diverged { .. }));
        let params = if diverged {
            Ok(())
        } else {
            save_params(&runtime, &dir)
        };
        RunReport {
            dir,
            result,
            episode: checkpointer.episode,
            checkpoint: checkpointer.written,
            flushed,
            params,
            last_return: last.get(),
            _lock: lock,
        }
    }
}

/// `params.json`: every learning module's parameters, in the versioned format `--load` reads.
fn save_params(runtime: &Runtime, dir: &Path) -> std::io::Result<()> {
    let params = Params::capture(runtime.modules());
    if params.modules.is_empty() {
        return Ok(());
    }
    write_atomic(&dir.join(PARAMS_FILE), params.to_json().as_bytes())
}
