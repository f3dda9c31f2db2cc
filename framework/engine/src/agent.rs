//! The pipeline in one call: script text → program → (plugins) → checked graph → runtime.

use crate::diag::{Diagnostic, SourceMap, suggestion_hint};
use crate::graph::Graph;
use crate::graph::build::{
    build_graph, check_connection, check_exports, check_given_keys, exports_by_module, no_such_port,
};
use crate::runtime::{Plan, Runtime};
use crate::script::resolve::{LoadDecl, Program, SearchPath, resolve_agent, resolve_text};
use skyrs_api::{Module, ModuleSpec, Registry, RunInfo};
use std::collections::HashMap;
use std::path::Path;

/// Turns `load "name"` statements into registered module types.
pub trait PluginLoader {
    fn load(
        &mut self,
        decl: &LoadDecl,
        search: &SearchPath,
        registry: &mut Registry,
    ) -> Result<(), Diagnostic>;
}

/// A host without plugin support: every `load` is an error.
pub struct NoPlugins;

impl PluginLoader for NoPlugins {
    fn load(
        &mut self,
        decl: &LoadDecl,
        _: &SearchPath,
        _: &mut Registry,
    ) -> Result<(), Diagnostic> {
        Err(Diagnostic::at(
            decl.span,
            format!(
                "cannot load plugin `{}`: this host has no plugin loader",
                decl.name
            ),
        ))
    }
}

/// How to load an agent.
#[derive(Clone, Debug, Default)]
pub struct LoadOptions {
    pub search: SearchPath,
    /// `--set` texts, `module.key=value`.
    pub overrides: Vec<String>,
    pub seed: u64,
}

/// A loaded, checked agent, ready to run.
pub struct Agent {
    pub sources: SourceMap,
    pub program: Program,
    pub graph: Graph,
    pub instances: Vec<Box<dyn Module>>,
}

/// A load that failed, with the sources needed to render its diagnostic.
pub struct LoadFailure {
    pub sources: SourceMap,
    /// Boxed: a `Result<Agent, LoadFailure>` stays small.
    pub diagnostic: Box<Diagnostic>,
}

impl LoadFailure {
    pub fn render(&self) -> String {
        self.diagnostic.render(&self.sources)
    }
}

impl std::fmt::Debug for LoadFailure {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.render())
    }
}

/// Reads, resolves, loads plugins, builds and checks the agent at `path`.
pub fn load_agent(
    path: &Path,
    registry: &mut Registry,
    plugins: &mut dyn PluginLoader,
    options: &LoadOptions,
) -> Result<Agent, LoadFailure> {
    load(path, None, registry, plugins, options)
}

/// As [`load_agent`], for a script given as text (`path` names it in diagnostics and is the
/// base for relative includes).
pub fn load_agent_text(
    path: &Path,
    text: &str,
    registry: &mut Registry,
    plugins: &mut dyn PluginLoader,
    options: &LoadOptions,
) -> Result<Agent, LoadFailure> {
    load(path, Some(text), registry, plugins, options)
}

fn load(
    path: &Path,
    text: Option<&str>,
    registry: &mut Registry,
    plugins: &mut dyn PluginLoader,
    options: &LoadOptions,
) -> Result<Agent, LoadFailure> {
    let mut sources = SourceMap::default();
    let result = (|| {
        let program = match text {
            Some(t) => resolve_text(
                &mut sources,
                path,
                t.to_string(),
                &options.search,
                &options.overrides,
            )?,
            None => resolve_agent(&mut sources, path, &options.search, &options.overrides)?,
        };
        for decl in &program.loads {
            plugins.load(decl, &options.search, registry)?;
        }
        check_unused(&program, registry)?;
        // Inside its scope a composite wins over a module type of the same name, so such a
        // name would silently replace the type for every `module NAME ...` there.
        if let Some(c) = program
            .composites
            .iter()
            .find(|c| registry.get(&c.text).is_some())
        {
            return Err(Diagnostic::at(
                c.span,
                format!("composite `{}` has the name of a module type", c.text),
            )
            .hint(format!(
                "rename the composite; `skyrs modules {}` shows the module type it would hide",
                c.text
            )));
        }
        let (graph, instances) = build_graph(&program, &sources, registry, options.seed)?;
        Ok((program, graph, instances))
    })();
    match result {
        Ok((program, graph, instances)) => Ok(Agent {
            sources,
            program,
            graph,
            instances,
        }),
        Err(diagnostic) => Err(LoadFailure {
            sources,
            diagnostic: Box::new(diagnostic),
        }),
    }
}

/// The modules, connections and exports of never-instantiated composites, checked as fully as
/// those of used ones except for what only a use decides (required config keys and ports,
/// arity): every type registered, every given config key known and of its type, every export
/// and every connected port declared by its type, every connection of matching kinds and types.
fn check_unused(program: &Program, registry: &Registry) -> Result<(), Diagnostic> {
    let exports = exports_by_module(&program.unused_exports);
    let mut specs: HashMap<&str, &ModuleSpec> =
        HashMap::with_capacity(program.unused_modules.len());
    for m in &program.unused_modules {
        let Some(ty) = registry.get(&m.ty.text) else {
            return Err(Diagnostic::at(
                m.ty.span,
                format!(
                    "unknown module type `{}` (in a composite that is never used)",
                    m.ty.text
                ),
            )
            .hint(suggestion_hint(
                &m.ty.text,
                registry.names(),
                "`skyrs modules` lists every module type (a plugin's types need `load \"PLUGIN\"` first)",
            )));
        };
        check_exports(
            exports.get(m.name.as_str()).map_or(&[], Vec::as_slice),
            m,
            &ty.spec,
        )?;
        check_given_keys(m, &ty.spec)?;
        specs.insert(&m.name, &ty.spec);
    }
    for c in &program.unused_connections {
        let mut ends: Vec<Vec<&skyrs_api::PortSpec>> = Vec::with_capacity(2);
        for end in [&c.from, &c.to] {
            let Some(spec) = specs.get(end.module.as_str()) else {
                continue;
            };
            // A module may declare a signal and an out of one name: all of them, as the graph
            // builder chooses between them.
            let named: Vec<_> = spec.ports.iter().filter(|p| p.name == end.port).collect();
            if named.is_empty() {
                let ty = program
                    .unused_modules
                    .iter()
                    .find(|m| m.name == end.module)
                    .map_or("", |m| m.ty.text.as_str());
                return Err(no_such_port(end, ty, spec));
            }
            ends.push(named);
        }
        if let [from, to] = &ends[..] {
            let pair = from
                .iter()
                .flat_map(|f| to.iter().map(move |t| (*f, *t)))
                .find(|(f, t)| f.kind.sink_kind() == Some(t.kind));
            let (f, t) = pair.unwrap_or((from[0], to[0]));
            check_connection(f, t, c)?;
        }
    }
    Ok(())
}

impl Agent {
    /// The runtime for this agent.
    pub fn into_runtime(self, info: RunInfo) -> Runtime {
        Runtime::new(Plan::new(&self.graph), self.instances, info)
    }
}
