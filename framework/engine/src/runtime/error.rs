//! Why a run stopped with an error.

use skyrs_api::{ErrorKind, ModuleError};
use std::path::PathBuf;

/// A run that failed: which module at which port, or which file, and why.
#[derive(Debug)]
#[non_exhaustive]
pub enum RuntimeError {
    /// A module's handler (a slot, `start`, `finish`, or a function it called) failed.
    Module {
        module: String,
        port: String,
        error: ModuleError,
    },
    /// A module's numbers became NaN or infinite: its handler said so
    /// ([`ModuleError::diverged`]), or its learned parameters hold them at an episode boundary
    /// (port `parameters`).
    Diverged {
        module: String,
        port: String,
        message: String,
    },
    /// A function call reached a module that was running. The graph builder rejects cycles of
    /// calls, so this is a second line of defence; the call fails and the run ends here,
    /// whatever the caller does with the failure.
    ReEntrant {
        module: String,
        port: String,
        /// The called function, `module.port`.
        callee: String,
    },
    /// The checkpoint could not be written or made durable.
    CheckpointWrite {
        path: PathBuf,
        error: std::io::Error,
    },
}

impl RuntimeError {
    /// The failure of `module`'s handler at `port`; a divergence if `error` says so.
    pub fn handler(module: &str, port: &str, error: ModuleError) -> Self {
        let (module, port) = (module.to_string(), port.to_string());
        match error.kind {
            ErrorKind::Diverged => RuntimeError::Diverged {
                module,
                port,
                message: error.message,
            },
            _ => RuntimeError::Module {
                module,
                port,
                error,
            },
        }
    }

    /// The module the error is about, if it is about one.
    pub fn module(&self) -> Option<&str> {
        match self {
            RuntimeError::Module { module, .. }
            | RuntimeError::Diverged { module, .. }
            | RuntimeError::ReEntrant { module, .. } => Some(module),
            RuntimeError::CheckpointWrite { .. } => None,
        }
    }
}

impl std::fmt::Display for RuntimeError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            RuntimeError::Module {
                module,
                port,
                error,
            } => write!(f, "module `{module}` failed in `{port}`: {error}"),
            RuntimeError::Diverged {
                module,
                port,
                message,
            } => write!(f, "module `{module}` diverged (in `{port}`): {message}"),
            RuntimeError::ReEntrant {
                module,
                port,
                callee,
            } => write!(
                f,
                "module `{module}` failed in `{port}`: re-entrant call into `{callee}` while it is running"
            ),
            RuntimeError::CheckpointWrite { path, error } => {
                write!(
                    f,
                    "cannot write the checkpoint `{}`: {error}",
                    path.display()
                )
            }
        }
    }
}

impl std::error::Error for RuntimeError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            RuntimeError::Module { error, .. } => Some(error),
            RuntimeError::CheckpointWrite { error, .. } => Some(error),
            _ => None,
        }
    }
}
