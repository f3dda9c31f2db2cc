//! Every piece of agent text in the documentation (docs/*.md and README.md) is checked, so an
//! example cannot drift from the language or name a file that does not exist:
//!
//! - a block marked ```agent is a whole agent: `skyrs check` accepts it and `skyrs run` runs
//!   two episodes of it;
//! - a block marked ```agent fragment is parsed (syntax only: it names modules it leaves out);
//! - a block that names an agent file (```text scaled-maze.agent, run by tests/plugin_docs.rs
//!   with its plugin) is parsed;
//! - any other block whose lines read like agent statements fails, so none escapes the check.

use skyrs_framework::SourceMap;
use skyrs_framework::script::parse::parse_file;
use std::path::{Path, PathBuf};
use std::process::Command;

struct Block {
    file: PathBuf,
    line: usize,
    info: String,
    text: String,
}

fn blocks(file: &Path) -> Vec<Block> {
    let text = std::fs::read_to_string(file).unwrap();
    let mut out = Vec::new();
    let mut open: Option<Block> = None;
    for (i, l) in text.lines().enumerate() {
        match (&mut open, l.strip_prefix("```")) {
            (None, Some(info)) => {
                open = Some(Block {
                    file: file.to_path_buf(),
                    line: i + 1,
                    info: info.trim().to_string(),
                    text: String::new(),
                })
            }
            (Some(_), Some(_)) => out.push(open.take().expect("open")),
            (Some(b), None) => {
                b.text.push_str(l);
                b.text.push('\n');
            }
            (None, None) => {}
        }
    }
    assert!(open.is_none(), "{}: unclosed code block", file.display());
    out
}

fn doc_files() -> Vec<PathBuf> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut files: Vec<PathBuf> = std::fs::read_dir(root.join("docs"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "md"))
        .collect();
    files.sort();
    files.push(root.join("README.md"));
    files
}

/// Lines that only agent text has: a statement keyword followed by a name.
fn reads_like_agent(text: &str) -> bool {
    text.lines().any(|l| {
        let l = l.trim_start();
        [
            "module ",
            "connect ",
            "include ",
            "include_once ",
            "composite ",
        ]
        .iter()
        .any(|k| l.starts_with(k))
    })
}

fn parse(b: &Block) {
    let mut sources = SourceMap::default();
    let id = sources.add(
        format!("{}:{}", b.file.display(), b.line),
        None,
        b.text.clone(),
    );
    if let Err(d) = parse_file(id, &b.text) {
        panic!(
            "the agent block at {}:{} does not parse:\n{}",
            b.file.display(),
            b.line,
            d.render(&sources)
        );
    }
}

fn run_whole(b: &Block, n: usize) {
    let dir = std::env::temp_dir().join(format!("skyrs-docs-{}-{n}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let agent = dir.join("snippet.agent");
    std::fs::write(&agent, &b.text).unwrap();
    for args in [
        vec!["check".to_string()],
        vec![
            "run".into(),
            "--quiet".into(),
            "--episodes".into(),
            "2".into(),
            "--out".into(),
            dir.join("run").display().to_string(),
        ],
    ] {
        let out = Command::new(env!("CARGO_BIN_EXE_skyrs"))
            .args(&args[..1])
            .arg(&agent)
            .args(&args[1..])
            .current_dir(env!("CARGO_MANIFEST_DIR"))
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "`skyrs {}` of the agent block at {}:{} failed:\n{}",
            args[0],
            b.file.display(),
            b.line,
            String::from_utf8_lossy(&out.stderr)
        );
    }
    assert!(dir.join("run/episodes.csv").is_file());
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn every_agent_snippet_in_the_docs_parses_and_whole_ones_run() {
    let (mut whole, mut fragments) = (0, 0);
    for file in doc_files() {
        for b in blocks(&file) {
            let names_agent_file = b
                .info
                .split_whitespace()
                .nth(1)
                .is_some_and(|n| n.ends_with(".agent"));
            match b.info.as_str() {
                "agent" => {
                    parse(&b);
                    run_whole(&b, whole);
                    whole += 1;
                }
                "agent fragment" => {
                    parse(&b);
                    fragments += 1;
                }
                _ if names_agent_file => {
                    parse(&b);
                    fragments += 1;
                }
                _ => assert!(
                    !reads_like_agent(&b.text),
                    "{}:{}: a block of agent text is marked `{}`; mark it ```agent (a whole agent, run) or ```agent fragment (parsed)",
                    b.file.display(),
                    b.line,
                    b.info
                ),
            }
        }
    }
    // docs/language.md's first example is whole; its composite and modules-learning.md's
    // wiring are fragments; plugins.md's scaled-maze.agent is named.
    assert!(whole >= 1, "no whole agent found in the docs");
    assert!(
        fragments >= 3,
        "only {fragments} fragments found in the docs"
    );
}

#[test]
fn a_block_that_does_not_parse_is_caught() {
    let b = Block {
        file: "x.md".into(),
        line: 3,
        info: "agent".into(),
        text: "include_once \"include/logging.inc\"\nmodule X\n".into(),
    };
    let e = std::panic::catch_unwind(|| parse(&b)).unwrap_err();
    let msg = e.downcast_ref::<String>().unwrap();
    assert!(msg.contains("x.md:3"), "{msg}");
    assert!(reads_like_agent(&b.text));
    assert!(!reads_like_agent(
        "cargo build\nskyrs run agents/manual.agent\n"
    ));
}
