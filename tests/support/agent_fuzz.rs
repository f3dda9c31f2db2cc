//! The body of the agent-script fuzzer, shared by `fuzz/fuzz_targets/agent.rs` (cargo-fuzz,
//! nightly) and the mutation tests in `tests/reliability/fuzz.rs` (stable): load a text as an agent
//! with every built-in module type and check that it neither panics nor fails without saying
//! where.

use skyrs_api::Registry;
use skyrs_framework::{LoadOptions, NoPlugins, SearchPath, load_agent_text};
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::Path;

/// The module types of the `skyrs` binary, except plugins.
pub fn registry() -> Registry {
    let mut registry = Registry::new();
    skyrs_modules_core::register(&mut registry);
    skyrs_learning::register(&mut registry);
    skyrs_walking::register(&mut registry);
    registry
}

/// What loading one text did.
#[derive(Debug, PartialEq, Eq)]
pub enum Verdict {
    /// It is a valid agent.
    Loaded,
    /// It was rejected with a diagnostic that points into a source.
    Rejected,
}

/// Loads `text` as if it were the file `path` (includes resolve from its folder, then from
/// `search`). `Err` explains a panic or a diagnostic without a span.
pub fn check_agent_text(path: &Path, text: &str, search: &Path) -> Result<Verdict, String> {
    check_agent_text_with(path, text, search, &[])
}

/// As [`check_agent_text`], with `--set` texts.
pub fn check_agent_text_with(
    path: &Path,
    text: &str,
    search: &Path,
    overrides: &[String],
) -> Result<Verdict, String> {
    let options = LoadOptions {
        search: SearchPath {
            dirs: vec![search.to_path_buf()],
        },
        overrides: overrides.to_vec(),
        seed: 1,
    };
    let outcome = catch_unwind(AssertUnwindSafe(|| {
        let mut registry = registry();
        match load_agent_text(path, text, &mut registry, &mut NoPlugins, &options) {
            Ok(_) => Ok(Verdict::Loaded),
            Err(failure) => {
                // Rendering indexes the sources by the spans: it must not panic either.
                let rendered = failure.render();
                if failure.diagnostic.span.is_some() {
                    Ok(Verdict::Rejected)
                } else {
                    Err(format!("a diagnostic without a span:\n{rendered}"))
                }
            }
        }
    }));
    match outcome {
        Ok(result) => result,
        Err(panic) => {
            let message = panic
                .downcast_ref::<String>()
                .cloned()
                .or_else(|| panic.downcast_ref::<&str>().map(|s| s.to_string()))
                .unwrap_or_else(|| "(no message)".into());
            Err(format!("panicked: {message}"))
        }
    }
}

/// A small, fast, seeded generator (SplitMix64), so that every run mutates alike.
pub struct Mutator(u64);

/// Pieces of the language worth splicing in: tokens, keywords, edge-case numbers and strings.
const TOKENS: &[&str] = &[
    "{",
    "}",
    "(",
    ")",
    "[",
    "]",
    "\"",
    ",",
    "=",
    ".",
    ";",
    ":",
    "\n",
    " ",
    "//",
    "/*",
    "*/",
    "module ",
    "connect ",
    "include ",
    "composite ",
    "export ",
    "load ",
    "config",
    ".config = ",
    "as ",
    "true",
    "false",
    "0",
    "-1",
    "1e999",
    "-0.0",
    "NaN",
    "inf",
    "99999999999999999999",
    "0x1f",
    "1.5.2",
    "\"\\u{0}\"",
    "\"\\q\"",
    "é",
    "\u{202e}",
    "\t",
    "episodes = -5",
    "manager.episode_start",
    "learner.state",
    "LearningManager",
    "TabularQ",
    "MazeTask",
];

impl Mutator {
    pub fn new(seed: u64) -> Self {
        Self(seed)
    }

    pub fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }

    pub fn below(&mut self, n: usize) -> usize {
        (self.next() % n.max(1) as u64) as usize
    }

    /// `text` with one to four random edits (on characters, so the result stays UTF-8): delete,
    /// duplicate or move a range, insert a token or a random character, splice a range of
    /// `donor`, swap two lines.
    pub fn mutate(&mut self, text: &str, donor: &str) -> String {
        let mut chars: Vec<char> = text.chars().collect();
        let donor: Vec<char> = donor.chars().collect();
        for _ in 0..1 + self.below(4) {
            let len = chars.len();
            let at = self.below(len + 1);
            let span = 1 + self.below(12.min(len.max(1)));
            let end = (at + span).min(len);
            match self.below(7) {
                0 => {
                    chars.drain(at..end);
                }
                1 => {
                    let piece: Vec<char> = chars[at..end].to_vec();
                    let to = self.below(chars.len() + 1);
                    chars.splice(to..to, piece);
                }
                2 | 3 => {
                    let token = TOKENS[self.below(TOKENS.len())];
                    chars.splice(at..at, token.chars());
                }
                4 => {
                    let c = char::from_u32(0x20 + self.below(0x5f) as u32).unwrap_or('?');
                    if at < len {
                        chars[at] = c;
                    } else {
                        chars.push(c);
                    }
                }
                5 if !donor.is_empty() => {
                    let from = self.below(donor.len());
                    let to = (from + 1 + self.below(40)).min(donor.len());
                    chars.splice(at..at, donor[from..to].iter().copied());
                }
                _ => {
                    let text: String = chars.iter().collect();
                    let mut lines: Vec<&str> = text.split('\n').collect();
                    let (a, b) = (self.below(lines.len()), self.below(lines.len()));
                    lines.swap(a, b);
                    chars = lines.join("\n").chars().collect();
                }
            }
        }
        chars.into_iter().collect()
    }
}

/// Module types and port names the generator draws from: real ones mostly, so that generated
/// agents get past name resolution into type, port and config checks.
const TYPES: &[&str] = &[
    "Counter",
    "Constant",
    "Printer",
    "LearningManager",
    "EpisodeLogger",
    "ActionLogger",
    "RewardAccumulator",
    "TabularQ",
    "MazeTask",
    "Countr",
];
const PORTS: &[&str] = &[
    "reached",
    "tick",
    "reset",
    "count",
    "real",
    "int",
    "in",
    "episode_start",
    "episode_end",
    "end_of_episode",
    "return",
    "row",
    "columns",
    "state",
    "action",
    "reward",
    "sum",
    "nope",
];
const KEYS: &[&str] = &[
    "limit", "value", "label", "episodes", "file", "names", "states", "actions", "gamma", "alpha",
    "init", "decay", "map", "start", "bogus",
];

/// A structure-aware generator: agents written from the grammar (modules, configs, connections,
/// composites with exports, `--set` texts), with nesting depths and sizes drawn on both sides
/// of the loader's limits, so that deep values, long composite chains and large scopes are
/// produced often instead of by luck.
pub struct Generator {
    rng: Mutator,
}

impl Generator {
    pub fn new(seed: u64) -> Self {
        Self {
            rng: Mutator::new(seed),
        }
    }

    fn pick<'a>(&mut self, xs: &[&'a str]) -> &'a str {
        xs[self.rng.below(xs.len())]
    }

    /// A nesting depth: usually small, sometimes around the limit (64), now and then far past.
    fn depth(&mut self) -> usize {
        match self.rng.below(10) {
            0..=5 => self.rng.below(4),
            6..=8 => 60 + self.rng.below(10),
            _ => 100 + self.rng.below(3000),
        }
    }

    fn scalar(&mut self) -> String {
        match self.rng.below(12) {
            0 => "true".into(),
            1 => "-1".into(),
            2 => "9223372036854775807".into(),
            3 => "-9223372036854775808".into(),
            4 => "1e308".into(),
            5 => "0.5".into(),
            6 => "\"../x.csv\"".into(),
            7 => "\"run.json\"".into(),
            8 => "\"a\\\"b\"".into(),
            9 => format!("{}", self.rng.below(100)),
            10 => "\"\"".into(),
            _ => format!("\"{}\"", self.pick(KEYS)),
        }
    }

    /// A value nested `depth` levels (lists and blocks mixed).
    fn value(&mut self, depth: usize) -> String {
        let mut open = String::new();
        let mut close = String::new();
        for _ in 0..depth {
            if self.rng.below(2) == 0 {
                open.push('(');
                close.insert(0, ')');
            } else {
                open.push_str(&format!("{{ {} = ", self.pick(KEYS)));
                close.insert_str(0, " }");
            }
        }
        let mut inner = self.scalar();
        if self.rng.below(3) == 0 {
            inner = format!("{inner}, {}", self.scalar());
            if !open.ends_with('(') {
                inner = format!("({inner})");
            }
        }
        format!("{open}{inner}{close}")
    }

    fn config(&mut self, target: &str) -> String {
        let n = 1 + self.rng.below(3);
        let entries: Vec<String> = (0..n)
            .map(|_| {
                let d = self.depth();
                format!("{} = {}", self.pick(KEYS), self.value(d))
            })
            .collect();
        format!("{target}.config = {{ {} }}\n", entries.join(", "))
    }

    /// Statements of one scope naming modules `prefix0`.. (`names` of them).
    fn scope(&mut self, out: &mut String, names: usize, composites: &[String], prefix: &str) {
        for i in 0..names {
            let ty = if !composites.is_empty() && self.rng.below(4) == 0 {
                composites[self.rng.below(composites.len())].clone()
            } else {
                self.pick(TYPES).to_string()
            };
            out.push_str(&format!("module {ty} {prefix}{i}\n"));
        }
        let statements = names + self.rng.below(names + 2);
        for _ in 0..statements {
            let a = format!("{prefix}{}", self.rng.below(names + 1));
            let b = format!("{prefix}{}", self.rng.below(names + 1));
            match self.rng.below(3) {
                0 => out.push_str(&self.config(&a)),
                _ => out.push_str(&format!(
                    "connect {a}.{}, {b}.{}\n",
                    self.pick(PORTS),
                    self.pick(PORTS)
                )),
            }
        }
    }

    /// A valid agent of `n` counters in a ring, in composites nested `depth` instances deep
    /// (each exporting its counter's ports and `limit`), with configs and `--set` texts that
    /// mostly fit: so that generated agents also load, build and pass every check, and the
    /// limits are met from the valid side too.
    fn tame(&mut self) -> (String, Vec<String>) {
        let depth = match self.rng.below(4) {
            0 => 60 + self.rng.below(8),
            _ => self.rng.below(4),
        };
        let mut out = String::new();
        for c in (0..depth).rev() {
            let inner = if c + 1 == depth {
                "Counter".to_string()
            } else {
                format!("K{}", c + 1)
            };
            out.push_str(&format!(
                "composite K{c} {{\n module {inner} k\n export k.reached as reached\n export k.tick as tick\n export k.config.limit as limit\n}}\n"
            ));
        }
        let ty = if depth > 0 { "K0" } else { "Counter" };
        let n = match self.rng.below(10) {
            0 => 1000 + self.rng.below(9000),
            _ => 1 + self.rng.below(20),
        };
        for i in 0..n {
            out.push_str(&format!("module {ty} x{i}\n"));
        }
        for i in 0..n {
            out.push_str(&format!("connect x{i}.reached, x{}.tick\n", (i + 1) % n));
            if self.rng.below(3) == 0 {
                let limit = if self.rng.below(10) == 0 {
                    self.scalar()
                } else {
                    self.rng.below(10).to_string()
                };
                out.push_str(&format!("x{i}.config = {{ limit = {limit} }}\n"));
            }
        }
        let sets = (0..self.rng.below(3))
            .map(|_| format!("x{}.limit={}", self.rng.below(n + 1), self.rng.below(5)))
            .collect();
        (out, sets)
    }

    /// One generated agent and the `--set` texts to load it with.
    pub fn agent(&mut self) -> (String, Vec<String>) {
        if self.rng.below(3) == 0 {
            return self.tame();
        }
        let mut out = String::new();
        // Composites: a chain (each using the next) of a length around the depth limit or
        // short, some textually nested, with exports.
        let chain = match self.rng.below(6) {
            0 => 60 + self.rng.below(10),
            1 => self.rng.below(200),
            _ => self.rng.below(4),
        };
        let mut composites = Vec::new();
        for c in (0..chain).rev() {
            let name = format!("C{c}");
            let nest = if self.rng.below(5) == 0 {
                self.depth()
            } else {
                0
            };
            out.push_str(&"composite Wrap { ".repeat(nest));
            out.push_str(&format!("composite {name} {{\n"));
            let inner: Vec<String> = composites.last().cloned().into_iter().collect();
            let n = 1 + self.rng.below(3);
            self.scope(&mut out, n, &inner, "m");
            for _ in 0..self.rng.below(3) {
                let m = self.rng.below(n + 1);
                if self.rng.below(2) == 0 {
                    out.push_str(&format!(
                        "export m{m}.{} as p{}\n",
                        self.pick(PORTS),
                        self.rng.below(3)
                    ));
                } else {
                    out.push_str(&format!(
                        "export m{m}.config.{} as k{}\n",
                        self.pick(KEYS),
                        self.rng.below(3)
                    ));
                }
            }
            out.push_str("}\n");
            out.push_str(&"}\n".repeat(nest));
            if nest == 0 {
                composites.push(name);
            }
        }
        let names = match self.rng.below(20) {
            0 => 1000 + self.rng.below(4000),
            _ => 1 + self.rng.below(12),
        };
        self.scope(&mut out, names, &composites, "x");
        let mut sets = Vec::new();
        for _ in 0..self.rng.below(3) {
            let path_len = if self.rng.below(8) == 0 {
                60 + self.rng.below(100)
            } else {
                1 + self.rng.below(2)
            };
            let path: Vec<&str> = (0..path_len).map(|_| self.pick(KEYS)).collect();
            let d = self.depth();
            sets.push(format!(
                "x{}.{}={}",
                self.rng.below(names + 1),
                path.join("."),
                self.value(d)
            ));
        }
        (out, sets)
    }
}
