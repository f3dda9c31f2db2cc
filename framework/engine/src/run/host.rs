//! Where a run's modules come from, and loading its agent with them.

use super::settings::RunSettings;
use crate::agent::{Agent, LoadFailure, LoadOptions, NoPlugins, PluginLoader};
use crate::agent::{load_agent, load_agent_text};
use crate::script::resolve::SearchPath;
use skyrs_api::Registry;
use std::path::PathBuf;

/// The program a run lives in: its module types, its plugin loader, and the folders it
/// searches for includes (after the agent's own folder, before the run's `path`).
pub struct Host {
    pub registry: Registry,
    pub plugins: Box<dyn PluginLoader>,
    pub search: Vec<PathBuf>,
}

impl Host {
    /// The module types of `registry`; no plugins, no search folders of its own.
    pub fn new(registry: Registry) -> Self {
        Self {
            registry,
            plugins: Box::new(NoPlugins),
            search: Vec::new(),
        }
    }

    pub fn with_plugins(mut self, plugins: impl PluginLoader + 'static) -> Self {
        self.plugins = Box::new(plugins);
        self
    }

    pub fn with_search(mut self, dirs: Vec<PathBuf>) -> Self {
        self.search = dirs;
        self
    }

    /// The agent of `settings`: its file with its overrides; or, given `resolved` (a run
    /// directory's `agent.resolved`, overrides already applied), that text in the file's place.
    pub fn load(
        &mut self,
        settings: &RunSettings,
        resolved: Option<&str>,
    ) -> Result<Agent, LoadFailure> {
        let mut dirs = self.search.clone();
        dirs.extend(settings.path.iter().cloned());
        let options = LoadOptions {
            search: SearchPath { dirs },
            overrides: match resolved {
                Some(_) => Vec::new(),
                None => settings.overrides.clone(),
            },
            seed: settings.seed,
        };
        let (registry, plugins) = (&mut self.registry, self.plugins.as_mut());
        match resolved {
            Some(text) => load_agent_text(&settings.agent, text, registry, plugins, &options),
            None => load_agent(&settings.agent, registry, plugins, &options),
        }
    }
}
