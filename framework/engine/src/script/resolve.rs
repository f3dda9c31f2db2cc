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

/// How deeply composites may instantiate one another (each level recurses once).
pub const MAX_COMPOSITE_DEPTH: usize = 64;
/// How deeply files may include one another.
pub const MAX_INCLUDE_DEPTH: usize = 64;
/// How many files an agent may read through `include` in all (a file included twice counts
/// twice): includes repeated at each level would otherwise multiply without bound.
pub const MAX_INCLUDES: usize = 10_000;
/// How many statements the expanded agent may hold (modules, connections, configs and
/// exports of every composite instance). Composites instantiated inside one another multiply;
/// this bounds time and memory whatever the script.
pub const MAX_EXPANDED: usize = 1_000_000;

/// Reads a source file into `sources`. Text that is not UTF-8 is refused at its first bad
/// byte (kept with that byte replaced, so the diagnostic can show the line).
pub fn add_source(
    sources: &mut SourceMap,
    path: &Path,
    bytes: Vec<u8>,
) -> Result<crate::diag::FileId, Diagnostic> {
    match String::from_utf8(bytes) {
        Ok(text) => Ok(sources.add_path(path, text)),
        Err(e) => {
            let at = e.utf8_error().valid_up_to();
            let byte = e.as_bytes()[at];
            let text = String::from_utf8_lossy(e.as_bytes()).into_owned();
            let file = sources.add_path(path, text);
            Err(Diagnostic::at(
                Span {
                    file,
                    start: at,
                    end: at + char::REPLACEMENT_CHARACTER.len_utf8(),
                },
                format!("`{}` is not UTF-8 text: byte 0x{byte:02x} here", path.display()),
            )
            .hint("agent files are UTF-8 text; convert it (e.g. `iconv -f LATIN1 -t UTF-8`) or remove the byte"))
        }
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
    if path.is_dir() {
        return Err(Diagnostic::new(format!(
            "`{}` is a folder, not an agent file",
            path.display()
        ))
        .hint("give the path of a .agent file; agent files usually live under agents/"));
    }
    let bytes = std::fs::read(path).map_err(|e| {
        Diagnostic::new(format!("cannot read agent file `{}`: {e}", path.display()))
            .hint("check the path; agent files usually live under agents/")
    })?;
    let file = add_source(sources, path, bytes)?;
    resolve_file(sources, path, file, search, overrides, MAX_EXPANDED)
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
    resolve_file(sources, path, file, search, overrides, MAX_EXPANDED)
}

fn resolve_file(
    sources: &mut SourceMap,
    path: &Path,
    file: crate::diag::FileId,
    search: &SearchPath,
    overrides: &[String],
    max_expanded: usize,
) -> Result<Program, Diagnostic> {
    let stmts = parse_file(file, &sources.file(file).text)?;
    let mut includer = Includer {
        sources,
        search,
        once: HashSet::new(),
        stack: vec![canonical(path)],
        reads: 0,
    };
    let dir = path.parent().map(Path::to_path_buf);
    let stmts = includer.expand(stmts, dir.as_deref())?;
    let mut program = Program::default();
    let mut elab = Elaborator {
        program: &mut program,
        index: HashMap::new(),
        composite_stack: Vec::new(),
        instantiated: HashSet::new(),
        composites: Vec::new(),
        composite_spans: HashSet::new(),
        expanded: 0,
        max_expanded,
    };
    let top: Vec<LocRef<'_>> = stmts
        .iter()
        .map(|l| LocRef {
            stmt: &l.stmt,
            dir: l.dir.as_deref(),
        })
        .collect();
    let scope = elab.scope(&top, "", None, false)?;
    let index = std::mem::take(&mut elab.index);
    program.composites = std::mem::take(&mut elab.composites);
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
        let o = parse_override(id, &sources.file(id).text)?;
        apply_override(&mut program, &index, &scope, o)?;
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
    /// Files read through `include` so far.
    reads: usize,
}

/// Where an included name was looked for and what was found.
enum Found {
    File(PathBuf),
    /// No file, but a folder of that name.
    Folder(PathBuf),
    Nothing,
}

impl Includer<'_> {
    fn expand(&mut self, stmts: Vec<Stmt>, dir: Option<&Path>) -> Result<Vec<Located>, Diagnostic> {
        let mut out = Vec::new();
        for stmt in stmts {
            match stmt {
                Stmt::Include { path, once, span } => {
                    let found = match self.find(&path, dir) {
                        Found::File(f) => f,
                        Found::Folder(f) => {
                            return Err(Diagnostic::at(
                                span,
                                format!(
                                    "`{path}` is a folder (`{}`), not a file to include",
                                    f.display()
                                ),
                            )
                            .hint(
                                "include names one agent file, e.g. `include \"parts/task.agent\"`",
                            ));
                        }
                        Found::Nothing => {
                            return Err(Diagnostic::at(
                                span,
                                format!("included file `{path}` not found"),
                            )
                            .hint(format!(
                                "looked in: {}; add a folder with --path DIR",
                                self.looked_in(dir)
                            )));
                        }
                    };
                    if self.stack.len() >= MAX_INCLUDE_DEPTH {
                        return Err(Diagnostic::at(
                            span,
                            format!("includes are nested more than {MAX_INCLUDE_DEPTH} files deep"),
                        )
                        .hint("include the shared parts from one file instead of a chain"));
                    }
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
                    self.reads += 1;
                    if self.reads > MAX_INCLUDES {
                        return Err(Diagnostic::at(
                            span,
                            format!("the agent includes more than {MAX_INCLUDES} files in all"),
                        )
                        .hint("files that include others several times multiply; use include_once for shared parts"));
                    }
                    let bytes = std::fs::read(&found).map_err(|e| {
                        Diagnostic::at(span, format!("cannot read `{}`: {e}", found.display()))
                            .hint("an included file must be a readable UTF-8 text file")
                    })?;
                    let file = add_source(self.sources, &found, bytes)?;
                    let parsed = parse_file(file, &self.sources.file(file).text)?;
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

    fn find(&self, path: &str, dir: Option<&Path>) -> Found {
        let p = Path::new(path);
        let candidates: Vec<PathBuf> = if p.is_absolute() {
            vec![p.to_path_buf()]
        } else {
            dir.into_iter()
                .chain(self.search.dirs.iter().map(PathBuf::as_path))
                .map(|d| d.join(p))
                .collect()
        };
        if let Some(f) = candidates.iter().find(|c| c.is_file()) {
            return Found::File(f.clone());
        }
        match candidates.into_iter().find(|c| c.is_dir()) {
            Some(d) => Found::Folder(d),
            None => Found::Nothing,
        }
    }
}

/// A statement of one scope with the folder of the file it came from (`load` searches there).
#[derive(Clone, Copy)]
struct LocRef<'p> {
    stmt: &'p Stmt,
    dir: Option<&'p Path>,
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
    port_at: HashMap<String, usize>,
    config_at: HashMap<String, usize>,
}

impl Exports {
    fn port(&self, alias: &str) -> Option<&(String, String, String)> {
        self.port_at.get(alias).map(|&i| &self.ports[i])
    }

    fn config(&self, alias: &str) -> Option<&(String, String, String)> {
        self.config_at.get(alias).map(|&i| &self.config[i])
    }

    fn add_port(&mut self, alias: String, module: String, port: String) {
        self.port_at.insert(alias.clone(), self.ports.len());
        self.ports.push((alias, module, port));
    }

    fn add_config(&mut self, alias: String, module: String, key: String) {
        self.config_at.insert(alias.clone(), self.config.len());
        self.config.push((alias, module, key));
    }
}

/// The names of one scope, in declaration order and hashed (an agent may declare hundreds of
/// thousands of modules in one scope).
#[derive(Default)]
struct Scope {
    entities: Vec<(String, Span, Entity)>,
    by_name: HashMap<String, usize>,
}

impl Scope {
    fn get(&self, name: &str) -> Option<&Entity> {
        self.by_name.get(name).map(|&i| &self.entities[i].2)
    }

    fn first_span(&self, name: &str) -> Option<Span> {
        self.by_name.get(name).map(|&i| self.entities[i].1)
    }

    fn insert(&mut self, name: String, span: Span, entity: Entity) {
        self.by_name.insert(name.clone(), self.entities.len());
        self.entities.push((name, span, entity));
    }

    fn names(&self) -> impl Iterator<Item = &str> {
        self.entities.iter().map(|(n, _, _)| n.as_str())
    }
}

/// The composite definitions visible in a scope: its own, then those of the scopes around it.
/// A chain rather than one merged map, so that entering a scope copies nothing.
struct Composites<'p, 'a> {
    defs: HashMap<&'p str, (&'p Ident, &'p [Stmt])>,
    outer: Option<&'a Composites<'p, 'a>>,
}

impl<'p> Composites<'p, '_> {
    fn get(&self, name: &str) -> Option<(&'p Ident, &'p [Stmt])> {
        let mut level = Some(self);
        while let Some(c) = level {
            if let Some(&d) = c.defs.get(name) {
                return Some(d);
            }
            level = c.outer;
        }
        None
    }
}

struct Elaborator<'a> {
    program: &'a mut Program,
    /// Position in `program.modules` of each module, by full instance path.
    index: HashMap<String, usize>,
    composite_stack: Vec<String>,
    /// Definitions (by span) instantiated at least once.
    instantiated: HashSet<Span>,
    /// Every composite definition met, once each.
    composites: Vec<Ident>,
    composite_spans: HashSet<Span>,
    /// Statements expanded so far, against `max_expanded` ([`MAX_EXPANDED`]).
    expanded: usize,
    max_expanded: usize,
}

impl Elaborator<'_> {
    /// Counts one expanded statement; refuses (at `span`) an agent that expands past the limit.
    fn count(&mut self, span: Span) -> Result<(), Diagnostic> {
        self.expanded += 1;
        if self.expanded > self.max_expanded {
            return Err(Diagnostic::at(
                span,
                format!(
                    "the agent expands to more than {} statements",
                    self.max_expanded
                ),
            )
            .hint("composites instantiated inside one another multiply: each level repeats everything below it"));
        }
        Ok(())
    }

    /// Elaborates one scope (the file, or a composite body under `prefix`); returns its names.
    fn scope<'p>(
        &mut self,
        stmts: &[LocRef<'p>],
        prefix: &str,
        outer: Option<&Composites<'p, '_>>,
        in_composite: bool,
    ) -> Result<Scope, Diagnostic> {
        let mut composites = Composites {
            defs: HashMap::new(),
            outer,
        };
        let mut defined_here: Vec<(&'p Ident, &'p [Stmt])> = Vec::new();
        for l in stmts {
            if let Stmt::Composite { name, body } = l.stmt {
                // A second definition would silently replace the first (a composite of an
                // outer scope may be shadowed, though).
                if let Some((first, _)) = composites.defs.get(name.text.as_str()) {
                    return Err(Diagnostic::at(
                        name.span,
                        format!("composite `{}` is defined twice", name.text),
                    )
                    .note(first.span, "first defined here")
                    .hint("rename one of them, or remove the one not wanted (check included files too)"));
                }
                defined_here.push((name, body));
                if self.composite_spans.insert(name.span) {
                    self.composites.push(name.clone());
                }
                composites.defs.insert(&name.text, (name, body));
            }
        }
        let mut scope = Scope::default();
        // Declarations first, so configs and connections may appear in any order after them.
        for l in stmts {
            match l.stmt {
                Stmt::Module { ty, name } => {
                    self.count(name.span)?;
                    if let Some(first) = scope.first_span(&name.text) {
                        return Err(Diagnostic::at(
                            name.span,
                            format!("duplicate module name `{}`", name.text),
                        )
                        .note(first, "first declared here")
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
                            self.index.insert(full.clone(), self.program.modules.len());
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
                    scope.insert(name.text.clone(), name.span, entity);
                }
                Stmt::Load { name, span } => self.program.loads.push(LoadDecl {
                    name: name.clone(),
                    span: *span,
                    dir: l.dir.map(Path::to_path_buf),
                }),
                _ => {}
            }
        }
        for l in stmts {
            match l.stmt {
                Stmt::Config { target, block } => {
                    self.count(target.span)?;
                    self.configure(&scope, target, block)?
                }
                Stmt::Connect { from, to, span } => {
                    self.count(*span)?;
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
        for (def, body) in defined_here {
            if !self.instantiated.contains(&def.span) {
                self.check_unused(def, body, &composites)?;
            }
        }
        Ok(scope)
    }

    /// Expands a composite that is never instantiated into a scratch program, so that errors in
    /// its body (unknown inner modules, bad exports) are reported all the same; its modules,
    /// connections and exports are kept for the loader to check against the registry.
    fn check_unused<'p>(
        &mut self,
        def: &'p Ident,
        body: &'p [Stmt],
        composites: &Composites<'p, '_>,
    ) -> Result<(), Diagnostic> {
        let kept = std::mem::take(self.program);
        let kept_index = std::mem::take(&mut self.index);
        let result = self.instantiate(
            def,
            body,
            &format!("<unused {}>", def.text),
            def,
            composites,
        );
        let scratch = std::mem::replace(self.program, kept);
        self.index = kept_index;
        result?;
        for (modules, connections) in [
            (scratch.modules, scratch.connections),
            (scratch.unused_modules, scratch.unused_connections),
        ] {
            self.program.unused_modules.extend(modules);
            self.program.unused_connections.extend(connections);
        }
        self.program.unused_exports.extend(scratch.exports);
        self.program.unused_exports.extend(scratch.unused_exports);
        Ok(())
    }

    fn instantiate<'p>(
        &mut self,
        def: &'p Ident,
        body: &'p [Stmt],
        full: &str,
        use_site: &Ident,
        composites: &Composites<'p, '_>,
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
        if self.composite_stack.len() >= MAX_COMPOSITE_DEPTH {
            let first = &self.composite_stack[..3];
            let last = &self.composite_stack[self.composite_stack.len() - 2..];
            return Err(Diagnostic::at(
                use_site.span,
                format!(
                    "composites are instantiated inside one another more than {MAX_COMPOSITE_DEPTH} levels deep ({} -> ... -> {} -> {})",
                    first.join(" -> "),
                    last.join(" -> "),
                    def.text
                ),
            )
            .note(def.span, "defined here")
            .hint("flatten the composites: each level instantiates the next"));
        }
        self.composite_stack.push(def.text.clone());
        self.instantiated.insert(def.span);
        let located: Vec<LocRef<'p>> = body.iter().map(|stmt| LocRef { stmt, dir: None }).collect();
        let inner = self.scope(&located, &format!("{full}/"), Some(composites), true)?;
        let mut exports = Exports {
            type_name: def.text.clone(),
            ..Exports::default()
        };
        // Alias → where it was exported, per namespace, to reject an alias used twice.
        let mut port_aliases: HashMap<&str, &Ident> = HashMap::new();
        let mut config_aliases: HashMap<&str, &Ident> = HashMap::new();
        for stmt in body {
            let Stmt::Export {
                target,
                alias,
                span,
            } = stmt
            else {
                continue;
            };
            self.count(*span)?;
            let (seen, what) = match target {
                ExportTarget::Port(_) => (&mut port_aliases, "ports"),
                ExportTarget::Config { .. } => (&mut config_aliases, "config keys"),
            };
            if let Some(first) = seen.insert(&alias.text, alias) {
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
                    exports.add_port(alias.text.clone(), end.module, end.port);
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
                        exports.add_config(alias.text.clone(), path.clone(), key.text.clone())
                    }
                    Some(Entity::Composite(ex)) => {
                        let (_, m, k) = ex.config(&key.text).ok_or_else(|| {
                            unknown_export(
                                key,
                                &ex.type_name,
                                ex.config.iter().map(|e| e.0.as_str()),
                                "config key",
                            )
                        })?;
                        exports.add_config(alias.text.clone(), m.clone(), k.clone());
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
                    let (_, module, key) = ex.config(&entry.key.text).ok_or_else(|| {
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
        let i = self.index[path];
        &mut self.program.modules[i]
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
            let (_, m, port) = ex.port(&p.port.text).ok_or_else(|| {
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
    // A scope may hold thousands of modules: list the first few.
    const LISTED: usize = 20;
    let listing = match names.len() {
        0 => "no modules are declared yet in this scope".to_string(),
        n if n <= LISTED => format!("declared modules: {}", names.join(", ")),
        n => format!(
            "declared modules: {}, ... ({n} in all)",
            names[..LISTED].join(", ")
        ),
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

fn apply_override(
    program: &mut Program,
    index: &HashMap<String, usize>,
    scope: &Scope,
    o: Override,
) -> Result<(), Diagnostic> {
    let (module, key_path) = match scope.get(&o.module.text) {
        Some(Entity::Leaf(path)) => (path.clone(), o.key_path),
        Some(Entity::Composite(ex)) => {
            let first = &o.key_path[0];
            let (_, m, k) = ex.config(&first.text).ok_or_else(|| {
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
    program.modules[index[&module]].config.merge(&block);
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
    fn composites_instantiated_too_deep_are_refused_at_the_use() {
        // C0 uses C1 uses ... C(n-1), each its own top-level definition (no textual nesting).
        let n = 10_000;
        let mut text = String::new();
        for i in 0..n - 1 {
            text.push_str(&format!("composite C{i} {{ module C{} x }}\n", i + 1));
        }
        text.push_str(&format!(
            "composite C{} {{ module A a }}\nmodule C0 top\n",
            n - 1
        ));
        let e = resolve(&text).unwrap_err();
        assert!(
            e.contains("more than 64 levels deep (C0 -> C1 -> C2 -> ... -> C62 -> C63 -> C64)"),
            "{e}"
        );
    }

    #[test]
    fn composites_that_multiply_are_refused_before_they_fill_memory() {
        // Each level instantiates the next twice: 2^40 modules if expanded.
        let mut text = String::new();
        for i in 0..40 {
            text.push_str(&format!(
                "composite C{i} {{ module C{} x\n module C{} y }}\n",
                i + 1,
                i + 1
            ));
        }
        text.push_str("composite C40 { module A a }\nmodule C0 top\n");
        // With a small limit: the real one takes seconds to reach in a debug build.
        let mut sources = SourceMap::default();
        let file = sources.add("t.agent".into(), None, text);
        let d = resolve_file(
            &mut sources,
            Path::new("t.agent"),
            file,
            &SearchPath::default(),
            &[],
            10_000,
        )
        .unwrap_err();
        let e = d.render(&sources);
        assert!(e.contains("expands to more than 10000 statements"), "{e}");
        assert!(e.contains("t.agent:"), "{e}");
    }

    #[test]
    fn many_modules_resolve_in_linear_time() {
        // Quadratic lookups would take minutes here (and the test would time out); hashed ones
        // take a second or so in a debug build.
        let n = 50_000;
        let mut text = String::new();
        for i in 0..n {
            text.push_str(&format!("module A m{i}\nm{i}.config = {{ k = {i} }}\n"));
        }
        for i in 1..n {
            text.push_str(&format!("connect m{}.out, m{i}.in\n", i - 1));
        }
        let p = resolve(&text).unwrap();
        assert_eq!(p.modules.len(), n);
        assert_eq!(p.connections.len(), n - 1);
        assert_eq!(
            p.modules[n - 1].config.to_config().to_string(),
            format!("{{ k = {} }}", n - 1)
        );
    }

    #[test]
    fn non_utf8_text_is_refused_at_its_first_bad_byte() {
        let dir = std::env::temp_dir().join(format!("skyrs-utf8-{}", std::process::id()));
        std::fs::create_dir_all(dir.join("folder")).unwrap();
        let path = dir.join("bad.agent");
        std::fs::write(&path, b"module T a\nmodule T caf\xe9\n").unwrap();
        let mut sources = SourceMap::default();
        let d = resolve_agent(&mut sources, &path, &SearchPath::default(), &[]).unwrap_err();
        let e = d.render(&sources);
        assert!(e.contains("is not UTF-8 text: byte 0xe9 here"), "{e}");
        assert!(e.contains("bad.agent:2:13"), "{e}");
        // An include of a folder says so.
        let main = dir.join("main.agent");
        std::fs::write(&main, "include \"folder\"\nmodule T a\n").unwrap();
        let mut sources = SourceMap::default();
        let d = resolve_agent(&mut sources, &main, &SearchPath::default(), &[]).unwrap_err();
        let e = d.render(&sources);
        assert!(e.contains("`folder` is a folder"), "{e}");
        assert!(e.contains("main.agent:1:1"), "{e}");
        std::fs::remove_dir_all(&dir).unwrap();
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
