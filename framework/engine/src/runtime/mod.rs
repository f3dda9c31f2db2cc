//! Running a built graph.

pub mod checkpoint;
pub mod checkpointer;
pub mod error;
pub mod executor;
pub mod plan;
mod queue;

pub use checkpoint::{
    CHECKPOINT_FILE, CHECKPOINT_INTERVAL, CHECKPOINT_JSON_FILE, Cadence, Checkpoint,
    CheckpointError, Params,
};
pub use checkpointer::Checkpointer;
pub use error::RuntimeError;
pub use executor::{Boundary, Outcome, Runtime};
pub use plan::Plan;
