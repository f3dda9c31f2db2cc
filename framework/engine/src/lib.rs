#![doc = include_str!("../README.md")]

pub mod agent;
pub mod diag;
pub mod graph;
pub mod output;
pub mod plugin;
pub mod run;
pub mod runtime;
pub mod script;

pub use agent::{
    Agent, LoadFailure, LoadOptions, NoPlugins, PluginLoader, load_agent, load_agent_text,
};
pub use diag::{Diagnostic, SourceMap, Span};
pub use graph::Graph;
pub use plugin::{DylibLoader, PluginError};
pub use run::{Host, Run, RunReport, RunSettings, StartError};
pub use runtime::{Outcome, Runtime, RuntimeError};
pub use script::resolve::{Program, SearchPath};
