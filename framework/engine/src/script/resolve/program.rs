//! What resolution produces: a flat program of modules, connections, loads and exports.

use crate::diag::Span;
use crate::script::ast::{Block, Ident};
use std::path::PathBuf;

/// A module instance of the flat program.
#[derive(Clone, Debug)]
pub struct ModuleDecl {
    pub name: String,
    pub name_span: Span,
    pub ty: Ident,
    /// All config statements for the instance, merged in order (later keys win).
    pub config: Block,
}

/// One end of a connection, resolved through composite exports.
#[derive(Clone, Debug)]
pub struct Endpoint {
    pub module: String,
    pub port: String,
    /// Where the user wrote this end (the outer reference when reached through an export).
    pub span: Span,
}

#[derive(Clone, Debug)]
pub struct Connection {
    pub from: Endpoint,
    pub to: Endpoint,
    pub span: Span,
}

#[derive(Clone, Debug)]
pub struct LoadDecl {
    pub name: String,
    pub span: Span,
    /// The folder of the file that said `load`, searched first.
    pub dir: Option<PathBuf>,
}

/// What a composite exports of one of its (leaf) modules.
#[derive(Clone, Debug, PartialEq)]
pub enum ExportItem {
    Port(String),
    ConfigKey(String),
}

/// An export of a module's port or config key. The resolver does not know module types, so
/// the graph builder checks that the port or key exists, at the export statement, whether
/// or not anything uses the export.
#[derive(Clone, Debug)]
pub struct ExportRef {
    /// The composite type that exports.
    pub composite: String,
    /// Full instance path of the exported module.
    pub module: String,
    pub item: ExportItem,
    /// The target as written, e.g. `c.count` or `c.config.limit`.
    pub written: String,
    /// The port or key name in the export statement.
    pub span: Span,
}

/// An agent after resolution.
#[derive(Clone, Debug, Default)]
pub struct Program {
    pub modules: Vec<ModuleDecl>,
    pub connections: Vec<Connection>,
    pub loads: Vec<LoadDecl>,
    /// Exports of leaf modules by every composite instance, in script order.
    pub exports: Vec<ExportRef>,
    /// Every composite definition met (each once, also those never instantiated), so the
    /// loader can refuse one named like a registered module type.
    pub composites: Vec<Ident>,
    /// The modules and connections of composites that are never instantiated, from a scratch
    /// expansion that checked their names (inner modules, exports); the loader checks their
    /// types and ports against the registry, so a typo in an unused composite is not kept.
    pub unused_modules: Vec<ModuleDecl>,
    pub unused_connections: Vec<Connection>,
    /// Exports of the never-instantiated composites, checked like the others.
    pub unused_exports: Vec<ExportRef>,
}

impl Program {
    pub fn module(&self, name: &str) -> Option<&ModuleDecl> {
        self.modules.iter().find(|m| m.name == name)
    }

    /// The program as script text: what `agent.resolved` in a run directory holds.
    pub fn to_script(&self) -> String {
        let mut out =
            String::from("// resolved by skyrs: includes, composites and overrides applied\n");
        for l in &self.loads {
            out.push_str(&format!("load {:?}\n", l.name));
        }
        for m in &self.modules {
            out.push_str(&format!("module {} {}\n", m.ty.text, m.name));
        }
        for m in &self.modules {
            if !m.config.entries.is_empty() {
                out.push_str(&format!("{}.config = {}\n", m.name, m.config.to_config()));
            }
        }
        for c in &self.connections {
            out.push_str(&format!(
                "connect {}.{}, {}.{}\n",
                c.from.module, c.from.port, c.to.module, c.to.port
            ));
        }
        out
    }
}
