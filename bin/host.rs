//! The host: every built-in module type, and loading agents with the command line's options.

use crate::cli::LoadArgs;
use skyrs_api::Registry;
use skyrs_framework::run::{Host, RunSettings};
use skyrs_framework::{Agent, DylibLoader, LoadFailure};
use std::path::PathBuf;

/// Every module type built into skyrs.
pub fn builtin_registry() -> Registry {
    let mut registry = Registry::new();
    skyrs_modules_core::register(&mut registry);
    skyrs_learning::register(&mut registry);
    skyrs_walking::register(&mut registry);
    registry
}

/// The built-in module types, plugins from `SKYRS_PLUGIN_PATH` and the executable's folder,
/// and includes searched (after the agent's own folder) in `agents/` under the current folder,
/// then in every `--path`.
pub fn run_host() -> Host {
    Host::new(builtin_registry())
        .with_plugins(DylibLoader::from_env())
        .with_search(vec![PathBuf::from("agents")])
}

/// The agent of `skyrs check`, `graph` and `sweep`'s up-front check.
pub fn load(args: &LoadArgs) -> Result<Agent, LoadFailure> {
    let settings = RunSettings {
        overrides: args.set.clone(),
        path: args.path.clone(),
        ..RunSettings::new(&args.file, args.seed)
    };
    run_host().load(&settings, None)
}
