//! From agent files to a flat program: includes read, composites expanded, overrides applied.
//!
//! The result names every module by its full instance path (`walker/learner` for module
//! `learner` inside composite instance `walker`) and every connection by such paths, so the
//! graph builder never sees includes or composites.

use super::ast::*;
use super::parse::{Override, parse_file, parse_override};
use crate::diag::{Diagnostic, SourceMap, Span, suggestion_hint};
use std::collections::{HashMap, HashSet};
use std::path::{Path, PathBuf};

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

/// Where `include` looks, after the including file's own folder.
#[derive(Clone, Debug, Default)]
pub struct SearchPath {
    pub dirs: Vec<PathBuf>,
}

/// Reads `path` and everything it includes, expands composites and applies `overrides`
/// (`module.key=value` texts, from `--set`).
pub fn resolve_agent(
    sources: &mut SourceMap,
    path: &Path,
    search: &SearchPath,
    overrides: &[String],
) -> Result<Program, Diagnostic> {
    let text = std::fs::read_to_string(path).map_err(|e| {
        Diagnostic::new(format!("cannot read agent file `{}`: {e}", path.display()))
            .hint("check the path; agent files usually live under agents/")
    })?;
    resolve_text(sources, path, text, search, overrides)
}

/// As [`resolve_agent`], with the file's text given.
pub fn resolve_text(
    sources: &mut SourceMap,
    path: &Path,
    text: String,
    search: &SearchPath,
    overrides: &[String],
) -> Result<Program, Diagnostic> {
    let file = sources.add_path(path, text);
    let stmts = parse_file(file, &sources.file(file).text.clone())?;
    let mut includer = Includer {
        sources,
        search,
        once: HashSet::new(),
        stack: vec![canonical(path)],
    };
    let dir = path.parent().map(Path::to_path_buf);
    let stmts = includer.expand(stmts, dir.as_deref())?;
    let mut program = Program::default();
    let mut elab = Elaborator {
        program: &mut program,
        composite_stack: Vec::new(),
        instantiated: HashSet::new(),
    };
    let scope = elab.scope(&stmts, "", &HashMap::new(), false)?;
    if program.modules.is_empty() {
        // Most likely a wrong file or an include that was meant to be an agent; running
        // nothing and exiting 0 would hide that.
        return Err(Diagnostic::at(
            Span {
                file,
                start: 0,
                end: 0,
            },
            "the agent declares no modules",
        )
        .hint(
            "an agent needs at least one `module TYPE NAME` (its own or from an included file)",
        ));
    }
    for text in overrides {
        let id = sources.add("--set".into(), None, text.clone());
        let o = parse_override(id, &sources.file(id).text.clone())?;
        apply_override(&mut program, &scope, o)?;
    }
    Ok(program)
}

fn canonical(path: &Path) -> PathBuf {
    path.canonicalize().unwrap_or_else(|_| path.to_path_buf())
}

/// Statements after include expansion carry the folder of the file they came from, so that
/// `load` can search next to it.
#[derive(Clone, Debug)]
struct Located {
    stmt: Stmt,
    dir: Option<PathBuf>,
}

struct Includer<'a> {
    sources: &'a mut SourceMap,
    search: &'a SearchPath,
    once: HashSet<PathBuf>,
    stack: Vec<PathBuf>,
}

impl Includer<'_> {
    fn expand(&mut self, stmts: Vec<Stmt>, dir: Option<&Path>) -> Result<Vec<Located>, Diagnostic> {
        let mut out = Vec::new();
        for stmt in stmts {
            match stmt {
                Stmt::Include { path, once, span } => {
                    let found = self.find(&path, dir).ok_or_else(|| {
                        Diagnostic::at(span, format!("included file `{path}` not found")).hint(
                            format!(
                                "looked in: {}; add a folder with --path DIR",
                                self.looked_in(dir)
                            ),
                        )
                    })?;
                    let key = canonical(&found);
                    if self.stack.contains(&key) {
                        let chain: Vec<String> = self
                            .stack
                            .iter()
                            .chain(std::iter::once(&key))
                            .map(|p| {
                                p.file_name().map_or(p.display().to_string(), |n| {
                                    n.to_string_lossy().into_owned()
                                })
                            })
                            .collect();
                        return Err(Diagnostic::at(
                            span,
                            format!("include cycle: {}", chain.join(" -> ")),
                        )
                        .hint("use include_once for shared parts, or remove one of the includes"));
                    }
                    if once && !self.once.insert(key.clone()) {
                        continue;
                    }
                    if !once {
                        self.once.insert(key.clone());
                    }
                    let text = std::fs::read_to_string(&found).map_err(|e| {
                        Diagnostic::at(span, format!("cannot read `{}`: {e}", found.display()))
                            .hint("an included file must be a readable UTF-8 text file")
                    })?;
                    let file = self.sources.add_path(&found, text);
                    let parsed = parse_file(file, &self.sources.file(file).text.clone())?;
                    self.stack.push(key);
                    let inner_dir = found.parent().map(Path::to_path_buf);
                    let expanded = self.expand(parsed, inner_dir.as_deref())?;
                    self.stack.pop();
                    out.extend(expanded);
                }
                Stmt::Composite { name, body } => {
                    // Includes inside a composite body expand in place too.
                    let body = self
                        .expand(body, dir)?
                        .into_iter()
                        .map(|l| l.stmt)
                        .collect();
                    out.push(Located {
                        stmt: Stmt::Composite { name, body },
                        dir: dir.map(Path::to_path_buf),
                    });
                }
                other => out.push(Located {
                    stmt: other,
                    dir: dir.map(Path::to_path_buf),
                }),
            }
        }
        Ok(out)
    }

    /// The folders `find` searches, for a hint: a file in the current folder has the folder
    /// `""`, shown as `.`; a folder named twice is shown once, one that does not exist says so.
    fn looked_in(&self, dir: Option<&Path>) -> String {
        let mut shown: Vec<String> = Vec::new();
        for d in dir
            .into_iter()
            .chain(self.search.dirs.iter().map(PathBuf::as_path))
        {
            let d = if d.as_os_str().is_empty() {
                Path::new(".")
            } else {
                d
            };
            let mut text = d.display().to_string();
            if !d.is_dir() {
                text.push_str(" (no such folder)");
            }
            if !shown.contains(&text) {
                shown.push(text);
            }
        }
        shown.join(", ")
    }

    fn find(&self, path: &str, dir: Option<&Path>) -> Option<PathBuf> {
        let p = Path::new(path);
        if p.is_absolute() {
            return p.is_file().then(|| p.to_path_buf());
        }
        dir.into_iter()
            .chain(self.search.dirs.iter().map(PathBuf::as_path))
            .map(|d| d.join(p))
            .find(|c| c.is_file())
    }
}

/// What a name in a scope stands for.
#[derive(Clone, Debug)]
enum Entity {
    /// A module; its full instance path.
    Leaf(String),
    /// A composite instance and what it exports.
    Composite(Exports),
}

#[derive(Clone, Debug, Default)]
struct Exports {
    /// alias → (inner module path, inner port)
    ports: Vec<(String, String, String)>,
    /// alias → (inner module path, inner key)
    config: Vec<(String, String, String)>,
    type_name: String,
}

struct Scope {
    entities: Vec<(String, Span, Entity)>,
}

impl Scope {
    fn get(&self, name: &str) -> Option<&Entity> {
        self.entities
            .iter()
            .find(|(n, _, _)| n == name)
            .map(|(_, _, e)| e)
    }

    fn names(&self) -> impl Iterator<Item = &str> {
        self.entities.iter().map(|(n, _, _)| n.as_str())
    }
}

struct Elaborator<'a> {
    program: &'a mut Program,
    composite_stack: Vec<String>,
    /// Definitions (by span) instantiated at least once.
    instantiated: HashSet<Span>,
}

type Composites = HashMap<String, (Ident, Vec<Stmt>)>;

impl Elaborator<'_> {
    /// Elaborates one scope (the file, or a composite body under `prefix`); returns its names.
    fn scope(
        &mut self,
        stmts: &[Located],
        prefix: &str,
        outer: &Composites,
        in_composite: bool,
    ) -> Result<Scope, Diagnostic> {
        let mut composites = outer.clone();
        let mut defined_here: Vec<&Ident> = Vec::new();
        for l in stmts {
            if let Stmt::Composite { name, body } = &l.stmt {
                // A second definition would silently replace the first (a composite of an
                // outer scope may be shadowed, though).
                if let Some(first) = defined_here.iter().find(|d| d.text == name.text) {
                    return Err(Diagnostic::at(
                        name.span,
                        format!("composite `{}` is defined twice", name.text),
                    )
                    .note(first.span, "first defined here")
                    .hint("rename one of them, or remove the one not wanted (check included files too)"));
                }
                defined_here.push(name);
                if !self.program.composites.iter().any(|c| c.span == name.span) {
                    self.program.composites.push(name.clone());
                }
                composites.insert(name.text.clone(), (name.clone(), body.clone()));
            }
        }
        let mut scope = Scope {
            entities: Vec::new(),
        };
        // Declarations first, so configs and connections may appear in any order after them.
        for l in stmts {
            match &l.stmt {
                Stmt::Module { ty, name } => {
                    if let Some((_, first, _)) =
                        scope.entities.iter().find(|(n, _, _)| *n == name.text)
                    {
                        return Err(Diagnostic::at(
                            name.span,
                            format!("duplicate module name `{}`", name.text),
                        )
                        .note(*first, "first declared here")
                        .hint("give each module a unique name"));
                    }
                    let full = format!("{prefix}{}", name.text);
                    let entity = match composites.get(&ty.text) {
                        Some((def, body)) => Entity::Composite(self.instantiate(
                            def,
                            body,
                            &full,
                            ty,
                            &composites,
                        )?),
                        None => {
                            self.program.modules.push(ModuleDecl {
                                name: full.clone(),
                                name_span: name.span,
                                ty: ty.clone(),
                                config: Block {
                                    entries: Vec::new(),
                                    span: name.span,
                                },
                            });
                            Entity::Leaf(full)
                        }
                    };
                    scope.entities.push((name.text.clone(), name.span, entity));
                }
                Stmt::Load { name, span } => self.program.loads.push(LoadDecl {
                    name: name.clone(),
                    span: *span,
                    dir: l.dir.clone(),
                }),
                _ => {}
            }
        }
        for l in stmts {
            match &l.stmt {
                Stmt::Config { target, block } => self.configure(&scope, target, block)?,
                Stmt::Connect { from, to, span } => {
                    let from = resolve_port(&scope, from)?;
                    let to = resolve_port(&scope, to)?;
                    self.program.connections.push(Connection {
                        from,
                        to,
                        span: *span,
                    });
                }
                Stmt::Export { span, .. } if !in_composite => {
                    return Err(Diagnostic::at(*span, "`export` outside a composite")
                        .hint("exports name the ports of a composite; put it inside `composite NAME { ... }`"));
                }
                _ => {}
            }
        }
        for def in defined_here {
            if !self.instantiated.contains(&def.span) {
                self.check_unused(def, &composites)?;
            }
        }
        Ok(scope)
    }

    /// Expands a composite that is never instantiated into a scratch program, so that errors in
    /// its body (unknown inner modules, bad exports) are reported all the same; its modules and
    /// connections are kept for the loader to check types and ports.
    fn check_unused(&mut self, def: &Ident, composites: &Composites) -> Result<(), Diagnostic> {
        let Some((_, body)) = composites.get(&def.text) else {
            return Ok(());
        };
        let kept = std::mem::take(self.program);
        let result = self.instantiate(
            def,
            body,
            &format!("<unused {}>", def.text),
            def,
            composites,
        );
        let scratch = std::mem::replace(self.program, kept);
        result?;
        for (modules, connections) in [
            (scratch.modules, scratch.connections),
            (scratch.unused_modules, scratch.unused_connections),
        ] {
            self.program.unused_modules.extend(modules);
            self.program.unused_connections.extend(connections);
        }
        for c in scratch.composites {
            if !self.program.composites.iter().any(|k| k.span == c.span) {
                self.program.composites.push(c);
            }
        }
        Ok(())
    }

    fn instantiate(
        &mut self,
        def: &Ident,
        body: &[Stmt],
        full: &str,
        use_site: &Ident,
        composites: &Composites,
    ) -> Result<Exports, Diagnostic> {
        if self.composite_stack.contains(&def.text) {
            return Err(Diagnostic::at(
                use_site.span,
                format!(
                    "composite `{}` instantiates itself ({} -> {})",
                    def.text,
                    self.composite_stack.join(" -> "),
                    def.text
                ),
            )
            .note(def.span, "defined here")
            .hint("a composite may contain other composites, but not itself, directly or through others"));
        }
        self.composite_stack.push(def.text.clone());
        self.instantiated.insert(def.span);
        let located: Vec<Located> = body
            .iter()
            .map(|s| Located {
                stmt: s.clone(),
                dir: None,
            })
            .collect();
        let inner = self.scope(&located, &format!("{full}/"), composites, true)?;
        let mut exports = Exports {
            type_name: def.text.clone(),
            ..Exports::default()
        };
        // Alias → where it was exported, per namespace, to reject an alias used twice.
        let mut port_aliases: Vec<&Ident> = Vec::new();
        let mut config_aliases: Vec<&Ident> = Vec::new();
        for stmt in body {
            let Stmt::Export { target, alias, .. } = stmt else {
                continue;
            };
            let (seen, what) = match target {
                ExportTarget::Port(_) => (&mut port_aliases, "ports"),
                ExportTarget::Config { .. } => (&mut config_aliases, "config keys"),
            };
            if let Some(first) = seen.iter().find(|a| a.text == alias.text) {
                return Err(Diagnostic::at(
                    alias.span,
                    format!(
                        "composite `{}` exports two {what} as `{}`",
                        def.text, alias.text
                    ),
                )
                .note(first.span, "first exported here")
                .hint("give each export its own name"));
            }
            seen.push(alias);
            match target {
                ExportTarget::Port(p) => {
                    let end = resolve_port(&inner, p)?;
                    if let Some(Entity::Leaf(_)) = inner.get(&p.module.text) {
                        self.program.exports.push(ExportRef {
                            composite: def.text.clone(),
                            module: end.module.clone(),
                            item: ExportItem::Port(end.port.clone()),
                            written: format!("{}.{}", p.module.text, p.port.text),
                            span: p.port.span,
                        });
                    }
                    exports
                        .ports
                        .push((alias.text.clone(), end.module, end.port));
                }
                ExportTarget::Config { module, key } => match inner.get(&module.text) {
                    Some(Entity::Leaf(path)) => {
                        self.program.exports.push(ExportRef {
                            composite: def.text.clone(),
                            module: path.clone(),
                            item: ExportItem::ConfigKey(key.text.clone()),
                            written: format!("{}.config.{}", module.text, key.text),
                            span: key.span,
                        });
                        exports
                            .config
                            .push((alias.text.clone(), path.clone(), key.text.clone()))
                    }
                    Some(Entity::Composite(ex)) => {
                        let (_, m, k) = ex
                            .config
                            .iter()
                            .find(|(a, _, _)| *a == key.text)
                            .ok_or_else(|| {
                                unknown_export(
                                    key,
                                    &ex.type_name,
                                    ex.config.iter().map(|e| e.0.as_str()),
                                    "config key",
                                )
                            })?;
                        exports
                            .config
                            .push((alias.text.clone(), m.clone(), k.clone()));
                    }
                    None => return Err(unknown_module(&inner, module)),
                },
            }
        }
        self.composite_stack.pop();
        Ok(exports)
    }

    fn configure(
        &mut self,
        scope: &Scope,
        target: &Ident,
        block: &Block,
    ) -> Result<(), Diagnostic> {
        match scope.get(&target.text) {
            Some(Entity::Leaf(path)) => {
                let decl = self.decl_mut(path);
                decl.config.merge(block);
                Ok(())
            }
            Some(Entity::Composite(ex)) => {
                for entry in &block.entries {
                    let (_, module, key) = ex
                        .config
                        .iter()
                        .find(|(a, _, _)| *a == entry.key.text)
                        .ok_or_else(|| {
                            unknown_export(
                                &entry.key,
                                &ex.type_name,
                                ex.config.iter().map(|e| e.0.as_str()),
                                "config key",
                            )
                        })?;
                    let renamed = Block {
                        entries: vec![Entry {
                            key: Ident {
                                text: key.clone(),
                                span: entry.key.span,
                            },
                            value: entry.value.clone(),
                        }],
                        span: block.span,
                    };
                    let module = module.clone();
                    self.decl_mut(&module).config.merge(&renamed);
                }
                Ok(())
            }
            None => Err(unknown_module(scope, target)),
        }
    }

    fn decl_mut(&mut self, path: &str) -> &mut ModuleDecl {
        self.program
            .modules
            .iter_mut()
            .find(|m| m.name == path)
            .expect("leaf entities are declared modules")
    }
}

fn resolve_port(scope: &Scope, p: &PortRef) -> Result<Endpoint, Diagnostic> {
    match scope.get(&p.module.text) {
        Some(Entity::Leaf(path)) => Ok(Endpoint {
            module: path.clone(),
            port: p.port.text.clone(),
            span: p.span,
        }),
        Some(Entity::Composite(ex)) => {
            let (_, m, port) = ex
                .ports
                .iter()
                .find(|(a, _, _)| *a == p.port.text)
                .ok_or_else(|| {
                    unknown_export(
                        &p.port,
                        &ex.type_name,
                        ex.ports.iter().map(|e| e.0.as_str()),
                        "port",
                    )
                })?;
            Ok(Endpoint {
                module: m.clone(),
                port: port.clone(),
                span: p.span,
            })
        }
        None => Err(unknown_module(scope, &p.module)),
    }
}

fn unknown_module(scope: &Scope, name: &Ident) -> Diagnostic {
    let names: Vec<&str> = scope.names().collect();
    let listing = if names.is_empty() {
        "no modules are declared yet in this scope".to_string()
    } else {
        format!("declared modules: {}", names.join(", "))
    };
    Diagnostic::at(name.span, format!("unknown module `{}`", name.text)).hint(suggestion_hint(
        &name.text,
        names.iter().copied(),
        &listing,
    ))
}

/// `--set a/b.key=...` where no module is named `a/b`: lists the modules under `a/`.
fn unknown_inner_module(program: &Program, name: &Ident) -> Diagnostic {
    let outer = name.text.rsplit_once('/').map_or("", |(o, _)| o);
    let prefix = format!("{outer}/");
    let inner: Vec<&str> = program
        .modules
        .iter()
        .map(|m| m.name.as_str())
        .filter(|n| n.starts_with(&prefix))
        .collect();
    let listing = if inner.is_empty() {
        format!("no module is named `{prefix}...`; `{outer}` is not a composite instance")
    } else {
        format!("modules inside `{outer}`: {}", inner.join(", "))
    };
    Diagnostic::at(name.span, format!("unknown module `{}`", name.text)).hint(suggestion_hint(
        &name.text,
        inner.iter().copied(),
        &listing,
    ))
}

fn unknown_export<'a>(
    name: &Ident,
    composite: &str,
    aliases: impl Iterator<Item = &'a str> + Clone,
    what: &str,
) -> Diagnostic {
    let list: Vec<&str> = aliases.clone().collect();
    Diagnostic::at(
        name.span,
        format!("composite `{composite}` exports no {what} `{}`", name.text),
    )
    .hint(suggestion_hint(
        &name.text,
        aliases,
        &format!(
            "its exported {what}s: {}",
            if list.is_empty() {
                "none".to_string()
            } else {
                list.join(", ")
            }
        ),
    ))
}

fn apply_override(program: &mut Program, scope: &Scope, o: Override) -> Result<(), Diagnostic> {
    let (module, key_path) = match scope.get(&o.module.text) {
        Some(Entity::Leaf(path)) => (path.clone(), o.key_path),
        Some(Entity::Composite(ex)) => {
            let first = &o.key_path[0];
            let (_, m, k) = ex
                .config
                .iter()
                .find(|(a, _, _)| *a == first.text)
                .ok_or_else(|| {
                    unknown_export(
                        first,
                        &ex.type_name,
                        ex.config.iter().map(|e| e.0.as_str()),
                        "config key",
                    )
                })?;
            let mut path = o.key_path.clone();
            path[0] = Ident {
                text: k.clone(),
                span: first.span,
            };
            (m.clone(), path)
        }
        // An inner module of a composite instance by its `/`-joined name (`walker/learner`),
        // as `agent.resolved`, errors and logs name it: any of its keys, not only exports.
        None if o.module.text.contains('/') => {
            if program.module(&o.module.text).is_none() {
                return Err(unknown_inner_module(program, &o.module));
            }
            (o.module.text.clone(), o.key_path)
        }
        None => return Err(unknown_module(scope, &o.module)),
    };
    // Build `{ k1 = { k2 = value } }` and merge it like a config statement.
    let mut value = o.value;
    for key in key_path.iter().skip(1).rev() {
        value = SValue {
            span: value.span,
            kind: ValueKind::Block(Block {
                entries: vec![Entry {
                    key: key.clone(),
                    value,
                }],
                span: key.span,
            }),
        };
    }
    let block = Block {
        entries: vec![Entry {
            key: key_path[0].clone(),
            value,
        }],
        span: key_path[0].span,
    };
    let decl = program
        .modules
        .iter_mut()
        .find(|m| m.name == module)
        .expect("resolved module exists");
    decl.config.merge(&block);
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn resolve(text: &str) -> Result<Program, String> {
        let mut sources = SourceMap::default();
        resolve_text(
            &mut sources,
            Path::new("t.agent"),
            text.to_string(),
            &SearchPath::default(),
            &[],
        )
        .map_err(|d| d.render(&sources))
    }

    #[test]
    fn a_composite_defined_twice_in_one_scope_is_an_error() {
        let e = resolve("composite P { module A a }\ncomposite P { module B b }\n").unwrap_err();
        assert!(e.contains("composite `P` is defined twice"), "{e}");
        assert!(e.contains("t.agent:2:11"), "{e}");
        assert!(e.contains("first defined here"), "{e}");
        // Shadowing a composite of an outer scope is allowed.
        resolve("composite P { module A a }\ncomposite Q { composite P { module B b } module P p }\nmodule Q q\n")
            .unwrap();
    }

    #[test]
    fn an_alias_exported_twice_is_an_error_per_namespace() {
        let e = resolve(
            "composite P {\n module A a\n export a.x as x\n export a.y as x\n}\nmodule P p\n",
        )
        .unwrap_err();
        assert!(e.contains("composite `P` exports two ports as `x`"), "{e}");
        assert!(e.contains("t.agent:4:16"), "{e}");
        // A port and a config key may share an alias.
        resolve("composite P {\n module A a\n export a.x as x\n export a.config.x as x\n}\nmodule P p\n")
            .unwrap();
    }

    #[test]
    fn exports_of_leaf_modules_are_recorded_for_the_graph_builder() {
        let p = resolve(
            "composite P {\n module A a\n export a.x as x\n export a.config.k as k\n}\nmodule P p\n",
        )
        .unwrap();
        let items: Vec<_> = p
            .exports
            .iter()
            .map(|e| (e.module.as_str(), e.item.clone(), e.written.as_str()))
            .collect();
        assert_eq!(
            items,
            [
                ("p/a", ExportItem::Port("x".into()), "a.x"),
                ("p/a", ExportItem::ConfigKey("k".into()), "a.config.k"),
            ]
        );
    }

    fn resolve_with(text: &str, overrides: &[&str]) -> Result<Program, String> {
        let mut sources = SourceMap::default();
        let overrides: Vec<String> = overrides.iter().map(|s| s.to_string()).collect();
        resolve_text(
            &mut sources,
            Path::new("t.agent"),
            text.to_string(),
            &SearchPath::default(),
            &overrides,
        )
        .map_err(|d| d.render(&sources))
    }

    #[test]
    fn set_reaches_an_inner_module_of_a_composite_by_its_slash_name() {
        let agent =
            "composite P {\n module A learner\n export learner.config.gamma as g\n}\nmodule P b\n";
        let p = resolve_with(agent, &["b/learner.gamma=0.95", "b/learner.alpha.init=0.5"]).unwrap();
        assert_eq!(
            p.module("b/learner")
                .unwrap()
                .config
                .to_config()
                .to_string(),
            "{ gamma = 0.95 alpha = { init = 0.5 } }"
        );
        // The exported alias still works, and both name the same key.
        let p = resolve_with(agent, &["b.g=0.9"]).unwrap();
        assert_eq!(
            p.module("b/learner")
                .unwrap()
                .config
                .to_config()
                .to_string(),
            "{ gamma = 0.9 }"
        );
        let e = resolve_with(agent, &["b/lerner.gamma=0.95"]).unwrap_err();
        assert!(e.contains("unknown module `b/lerner`"), "{e}");
        assert!(e.contains("did you mean `b/learner`"), "{e}");
        assert!(e.contains("--set:1:1"), "{e}");
        let e = resolve_with(agent, &["c/learner.gamma=0.95"]).unwrap_err();
        assert!(e.contains("`c` is not a composite instance"), "{e}");
    }

    #[test]
    fn the_include_hint_names_the_current_folder_and_real_folders() {
        let mut sources = SourceMap::default();
        let search = SearchPath {
            dirs: vec!["agents".into(), "no-such-folder-here".into(), "".into()],
        };
        let e = resolve_text(
            &mut sources,
            Path::new("t.agent"),
            "include \"missing.inc\"\nmodule A a\n".to_string(),
            &search,
            &[],
        )
        .map_err(|d| d.render(&sources))
        .unwrap_err();
        // The engine's tests run in framework/engine, which has no agents/ folder.
        assert!(
            e.contains(
                "looked in: ., agents (no such folder), no-such-folder-here (no such folder); add a folder with --path DIR"
            ),
            "{e}"
        );
    }

    #[test]
    fn self_instantiation_names_the_chain_and_hints() {
        let e = resolve("composite A { module B b }\ncomposite B { module A a }\nmodule A x\n")
            .unwrap_err();
        assert!(
            e.contains("composite `A` instantiates itself (A -> B -> A)"),
            "{e}"
        );
        assert!(e.contains("hint:"), "{e}");
    }
}
