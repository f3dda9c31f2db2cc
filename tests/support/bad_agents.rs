//! A generated corpus of hostile agent scripts, one class of attack per function: nesting far
//! past the limits (in the file and through `--set`), composites that chain or multiply,
//! include chains and folders, bytes that are not UTF-8, unterminated comments, outputs aimed
//! outside the run directory, faults in composites nobody uses, and agents of hundreds of
//! thousands of modules. Generated rather than committed: the largest are megabytes.

/// One generated case: files to write (the first is checked), extra arguments, what stderr
/// must contain, and where the diagnostic must point (`FILE:LINE:COL` with FILE relative to
/// the case folder, or `--set:1:COL`); `None`: anywhere in the case's files.
pub struct Case {
    pub name: String,
    pub files: Vec<(String, Vec<u8>)>,
    pub args: Vec<String>,
    pub expect: String,
    pub at: Option<String>,
}

fn case(name: impl Into<String>, text: impl Into<Vec<u8>>, expect: &str) -> Case {
    Case {
        name: name.into(),
        files: vec![("main.agent".into(), text.into())],
        args: Vec::new(),
        expect: expect.into(),
        at: None,
    }
}

impl Case {
    fn at(mut self, at: impl Into<String>) -> Self {
        self.at = Some(at.into());
        self
    }

    fn arg(mut self, a: impl Into<String>) -> Self {
        self.args.push(a.into());
        self
    }

    fn file(mut self, path: &str, text: impl Into<Vec<u8>>) -> Self {
        self.files.push((path.into(), text.into()));
        self
    }
}

/// A valid little agent the cases build on (a counter ticked by a ring of one).
const BASE: &str = "module Counter n\nconnect n.reached, n.tick\n";

const DEPTHS: [usize; 10] = [
    65, 66, 100, 200, 1_000, 5_000, 10_000, 20_000, 50_000, 100_000,
];

fn nesting() -> Vec<Case> {
    let mut out = Vec::new();
    for d in DEPTHS {
        // `n.config = { limit = ` puts the first `(` at column 22 and level 2: the 64th is
        // the first too deep.
        let lists = format!(
            "{BASE}n.config = {{ limit = {}1{} }}\n",
            "(".repeat(d),
            ")".repeat(d)
        );
        out.push(
            case(
                format!("nested-lists-{d}"),
                lists,
                "nested more than 64 levels",
            )
            .at("main.agent:3:85"),
        );
        let blocks = format!(
            "{BASE}n.config = {}{}\n",
            "{ limit = ".repeat(d),
            "}".repeat(d)
        );
        out.push(case(
            format!("nested-blocks-{d}"),
            blocks,
            "`{` is nested more than 64",
        ));
        let composites = format!("{}{}{BASE}", "composite C { ".repeat(d), "}\n".repeat(d));
        out.push(
            case(
                format!("nested-composites-{d}"),
                composites,
                "nested more than",
            )
            .at("main.agent:1:909"),
        );
        // Never closed, and mixed.
        out.push(case(
            format!("nested-unclosed-{d}"),
            format!("{BASE}n.config = {{ limit = {}", "(".repeat(d)),
            "nested more than",
        ));
        out.push(case(
            format!("nested-mixed-{d}"),
            format!(
                "{BASE}n.config = {{ k = {}1{} }}",
                "({ a = ".repeat(d / 2 + 33),
                "})".repeat(d / 2 + 33)
            ),
            "nested more than",
        ));
        out.push(case(
            format!("nested-mismatched-{d}"),
            format!("{BASE}n.config = {{ limit = {}", "{)".repeat(d)),
            "nested more than",
        ));
        // The same through `--set` (a command-line error, located in the --set text), as deep
        // as one argument may be (Linux takes at most 128 KiB per argument; the engine's unit
        // tests give `--set` texts nested 100,000 deep directly).
        let depth = d;
        let d = d.min(50_000);
        out.push(
            case(
                format!("set-nested-{depth}"),
                BASE,
                "nested more than 64 levels",
            )
            .arg("--set")
            .arg(format!("n.limit={}1{}", "(".repeat(d), ")".repeat(d)))
            .at("--set:1:73"),
        );
        let d = d.min(20_000);
        out.push(
            case(format!("set-key-path-{depth}"), BASE, "key path has")
                .arg("--set")
                .arg(format!("n{}=1", ".limit".repeat(d)))
                .at(format!("--set:1:{}", 3 + 6 * 64)),
        );
    }
    out
}

fn composites() -> Vec<Case> {
    let mut out = Vec::new();
    // A chain of composites each using the next, as deep as the limit and past it.
    for n in [66, 100, 1_000, 5_000, 20_000] {
        let mut text = String::new();
        for i in 0..n - 1 {
            text.push_str(&format!("composite C{i} {{ module C{} x }}\n", i + 1));
        }
        text.push_str(&format!(
            "composite C{} {{ {BASE} }}\nmodule C0 top\n",
            n - 1
        ));
        // Line 64 holds the use of C64 inside C63, the 65th level.
        out.push(case(format!("composite-chain-{n}"), text, "levels deep").at("main.agent:64:24"));
    }
    // Composites that instantiate the next several times: expansion without bound.
    for (levels, fan) in [(20, 2), (7, 8)] {
        let mut text = String::new();
        for i in 0..levels {
            text.push_str(&format!("composite C{i} {{\n"));
            for k in 0..fan {
                text.push_str(&format!("  module C{} x{k}\n", i + 1));
            }
            text.push_str("}\n");
        }
        text.push_str(&format!(
            "composite C{levels} {{ {BASE} }}\nmodule C0 top\n"
        ));
        out.push(case(
            format!("composite-multiply-{levels}x{fan}"),
            text,
            "expands to more than 1000000 statements",
        ));
    }
    // Self-use through a chain of every length.
    for n in [1, 2, 3, 10, 60] {
        let mut text = String::new();
        for i in 0..n {
            text.push_str(&format!("composite C{i} {{ module C{} x }}\n", (i + 1) % n));
        }
        text.push_str("module C0 top\n");
        out.push(case(
            format!("composite-cycle-{n}"),
            text,
            "instantiates itself",
        ));
    }
    out
}

/// Faults inside composites that are never instantiated.
fn unused_composites() -> Vec<Case> {
    let bodies = [
        (
            "export-missing-port",
            "module Counter c\n  export c.cont as count",
            "has no port `cont`",
        ),
        (
            "export-missing-config",
            "module Counter c\n  export c.config.limt as limit",
            "has no config key `limt`",
        ),
        (
            "unknown-config-key",
            "module Counter c\n  c.config = { limt = 3 }",
            "unknown config key `limt`",
        ),
        (
            "wrong-config-type",
            "module Counter c\n  c.config = { limit = \"three\" }",
            "expects int, found a string",
        ),
        (
            "kind-mismatch",
            "module Counter a\n  module Counter b\n  connect a.count, b.tick",
            "can only connect to",
        ),
        (
            "type-mismatch",
            "module Constant k\n  module Counter b\n  module EpisodeLogger l\n  connect k.real, l.steps",
            "type mismatch",
        ),
        (
            "unknown-port",
            "module Counter a\n  connect a.reachd, a.tick",
            "has no port `reachd`",
        ),
        (
            "unknown-type",
            "module Countr a",
            "unknown module type `Countr`",
        ),
        (
            "unknown-inner-module",
            "module Counter a\n  connect a.reached, b.tick",
            "unknown module `b`",
        ),
    ];
    let mut out = Vec::new();
    for (name, body, expect) in bodies {
        out.push(case(
            format!("unused-composite-{name}"),
            format!("composite Spare {{\n  {body}\n}}\n{BASE}"),
            expect,
        ));
        // The same nested in another unused composite.
        out.push(case(
            format!("unused-nested-composite-{name}"),
            format!("composite Outer {{\n composite Spare {{\n  {body}\n }}\n}}\n{BASE}"),
            expect,
        ));
    }
    out
}

/// Output file names that would leave the run directory or replace the run's own files.
fn outputs() -> Vec<Case> {
    let names = [
        ("parent", "../x.csv", "is a path"),
        ("deep-parent", "../../../../etc/x.csv", "is a path"),
        ("absolute", "/tmp/x.csv", "is a path"),
        ("subfolder", "logs/x.csv", "is a path"),
        ("backslash", "..\\\\x.csv", "is a path"),
        ("dot-dot", "..", "starts with `.`"),
        ("hidden", ".x.csv", "starts with `.`"),
        ("run-json", "run.json", "a file the run itself writes"),
        ("params", "params.json", "a file the run itself writes"),
        (
            "checkpoint",
            "checkpoint.bin",
            "a file the run itself writes",
        ),
        ("lock", "run.lock", "a file the run itself writes"),
        ("resolved", "agent.resolved", "a file the run itself writes"),
        ("empty", "", "must be a non-empty file name"),
        ("drive", "C:x.csv", "not allowed in a file name"),
    ];
    let mut out = Vec::new();
    for (name, file, expect) in names {
        // Refused when the module is built, before its ports are looked at.
        let logger =
            format!("{BASE}module EpisodeLogger log\nlog.config = {{ file = \"{file}\" }}\n");
        out.push(case(format!("episode-logger-{name}"), logger, expect));
        let actions = format!(
            "{BASE}module ActionLogger a\na.config = {{ file = \"{file}\" }}\nconnect n.reached, a.row\n"
        );
        out.push(case(format!("action-logger-{name}"), actions, expect));
        // Given with --set instead: the value's location is in the --set text.
        out.push(
            case(
                format!("set-action-logger-{name}"),
                format!("{BASE}module ActionLogger a\nconnect n.reached, a.row\n"),
                expect,
            )
            .arg("--set")
            .arg(format!("a.file=\"{file}\"")),
        );
    }
    for (prefix, expect) in [
        ("../", "is a path"),
        ("/tmp/", "is a path"),
        ("sub/", "is a path"),
        (".", "starts with `.`"),
    ] {
        out.push(
            case(
                format!("recorder-prefix-{}", prefix.replace(['/', '.'], "_")),
                format!(
                    "{BASE}module TrajectoryRecorder r\nr.config = {{ prefix = \"{prefix}\" }}\n"
                ),
                expect,
            )
            .at("main.agent:4:23"),
        );
    }
    out
}

/// Bytes that are not UTF-8, at different places of an otherwise valid agent.
fn encodings() -> Vec<Case> {
    let bad: [(&str, &[u8]); 6] = [
        ("latin1", b"\xe9"),
        ("ff", b"\xff"),
        ("lone-lead", b"\xc3"),
        ("overlong", b"\xc0\x80"),
        ("surrogate", b"\xed\xa0\x80"),
        ("cut-4-byte", b"\xf0\x9f\x98"),
    ];
    let mut out = Vec::new();
    for (name, bytes) in bad {
        let places: [(&str, &[u8], &[u8], &str); 4] = [
            ("comment", b"// caf", b"\n", "1:7"),
            (
                "string",
                b"module Printer p\np.config = { prefix = \"a",
                b"\" }\n",
                "2:25",
            ),
            ("name", b"module Counter c", b"\n", "1:17"),
            ("line-start", b"", b"module Counter c\n", "1:1"),
        ];
        for (place, before, after, at) in places {
            let mut text = Vec::new();
            text.extend_from_slice(before);
            text.extend_from_slice(bytes);
            text.extend_from_slice(after);
            text.extend_from_slice(BASE.as_bytes());
            out.push(
                case(
                    format!("non-utf8-{name}-in-{place}"),
                    text,
                    "is not UTF-8 text",
                )
                .at(format!("main.agent:{at}")),
            );
        }
        // In an included file: located there.
        let mut inc = b"module Counter k\n// ".to_vec();
        inc.extend_from_slice(bytes);
        out.push(
            case(
                format!("non-utf8-{name}-included"),
                format!("include \"part.agent\"\n{BASE}"),
                "is not UTF-8 text",
            )
            .file("part.agent", inc)
            .at("part.agent:2:4"),
        );
    }
    out
}

fn includes() -> Vec<Case> {
    let mut out = Vec::new();
    for depth in [65, 100, 500] {
        let mut c = case(
            format!("include-chain-{depth}"),
            format!("include \"i0.agent\"\n{BASE}"),
            "nested more than 64 files deep",
        );
        for i in 0..depth {
            c = c.file(
                &format!("i{i}.agent"),
                format!("include \"i{}.agent\"\n", i + 1),
            );
        }
        c = c.file(&format!("i{depth}.agent"), "module Counter end\n");
        out.push(c);
    }
    // Each file includes the next twice: 2^30 reads if followed.
    let mut c = case(
        "include-multiply",
        format!("include \"m0.agent\"\n{BASE}"),
        "includes more than 10000 files",
    );
    for i in 0..30 {
        c = c.file(
            &format!("m{i}.agent"),
            format!("include \"m{0}.agent\"\ninclude \"m{0}.agent\"\n", i + 1),
        );
    }
    out.push(c.file("m30.agent", "// the end\n"));
    out.push(
        case(
            "include-folder",
            format!("include \"parts\"\n{BASE}"),
            "is a folder",
        )
        .file("parts/a.agent", BASE)
        .at("main.agent:1:1"),
    );
    out.push(
        case(
            "include-folder-dot",
            format!("{BASE}include \".\"\n"),
            "is a folder",
        )
        .at("main.agent:3:1"),
    );
    out.push(case(
        "include-missing",
        format!("include \"nowhere.agent\"\n{BASE}"),
        "not found",
    ));
    out
}

fn comments_and_syntax() -> Vec<Case> {
    let mut out = Vec::new();
    let openers = [
        ("at-start", "/* never closed\n", "1:1"),
        ("after-module", "module Counter c /* oops\n", "1:18"),
        ("in-block", "c.config = { /* limit = 3 }\n", "1:14"),
        ("at-end", "/*", "1:1"),
        ("after-line-comment", "// fine\n/* not fine", "2:1"),
    ];
    for (name, text, at) in openers {
        out.push(
            case(
                format!("unterminated-comment-{name}"),
                format!("{text}{BASE}"),
                "unterminated comment: this `/*` has no closing `*/`",
            )
            .at(format!("main.agent:{at}")),
        );
    }
    out
}

/// Agents of many modules: errors found late, and in linear time.
fn large() -> Vec<Case> {
    let n = 200_000;
    let mut modules = String::with_capacity(n * 60);
    for i in 0..n {
        modules.push_str(&format!("module Counter c{i}\n"));
    }
    for i in (0..n).step_by(2) {
        modules.push_str(&format!("c{i}.config = {{ limit = 3 }}\n"));
    }
    for i in 0..n {
        modules.push_str(&format!("connect c{i}.reached, c{}.tick\n", (i + 1) % n));
    }
    let lines = n + n / 2 + n;
    let mut out = vec![
        case(
            "large-unknown-module-last",
            format!("{modules}connect c0.reached, c{n}.tick\n"),
            &format!("unknown module `c{n}`"),
        )
        .at(format!("main.agent:{}:21", lines + 1)),
        case(
            "large-duplicate-last",
            format!("{modules}module Counter c7\n"),
            "duplicate module name `c7`",
        )
        .at(format!("main.agent:{}:16", lines + 1)),
        case(
            "large-unknown-port-last",
            format!("{modules}connect c1.reachd, c2.tick\n"),
            "has no port `reachd`",
        ),
        case(
            "large-bad-config-last",
            format!("{modules}c9.config = {{ limit = -1 }}\n"),
            "must be 0 or more",
        ),
    ];
    out.push(
        case(
            "large-unterminated-string-last",
            format!("{modules}include \"never closed\n"),
            "unterminated string",
        )
        .at(format!("main.agent:{}:9", lines + 1)),
    );
    out.push(
        case(
            "large-misspelt-keyword-last",
            format!("{modules}conect c1.reached, c2.tick\n"),
            "unknown statement `conect`",
        )
        .at(format!("main.agent:{}:1", lines + 1)),
    );
    // One block of many keys, the last repeating the first.
    let mut keys = String::from("n.config = {\n");
    for i in 0..100_000 {
        keys.push_str(&format!("  k{i} = {i}\n"));
    }
    keys.push_str("  k0 = 1\n}\n");
    out.push(
        case(
            "large-block-duplicate-key",
            format!("{BASE}{keys}"),
            "given twice",
        )
        .at("main.agent:100004:3"),
    );
    out
}

/// Every generated case.
pub fn all() -> Vec<Case> {
    let mut out = Vec::new();
    out.extend(nesting());
    out.extend(composites());
    out.extend(unused_composites());
    out.extend(outputs());
    out.extend(encodings());
    out.extend(includes());
    out.extend(comments_and_syntax());
    out.extend(large());
    out
}

/// The valid agent of `n` modules (counters in a ring), for the scale test.
pub fn ring_of_counters(n: usize) -> String {
    let mut text = String::with_capacity(n * 60);
    for i in 0..n {
        text.push_str(&format!("module Counter c{i}\n"));
    }
    for i in (0..n).step_by(2) {
        text.push_str(&format!("c{i}.config = {{ limit = 3 }}\n"));
    }
    for i in 0..n {
        text.push_str(&format!("connect c{i}.reached, c{}.tick\n", (i + 1) % n));
    }
    text
}
