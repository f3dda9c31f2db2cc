//! Golden outputs: every runnable agent under `agents/` (every `*.agent` file; shared parts
//! use other extensions, e.g. `.inc`) is run with seed 1 for a few episodes, and its outputs
//! are compared byte for byte with `tests/golden/<same path without .agent>/`.
//!
//! An agent without golden files fails, so none can be forgotten; golden folders without an
//! agent fail too. A line `// golden-args: ...` in an agent replaces the default arguments
//! (`--episodes 3`). After an intended change, re-bless with:
//!
//!     SKYRS_BLESS=1 cargo test --test golden
//!
//! and say in the commit why the outputs changed. `SKYRS_GOLDEN_ONLY=TEXT` limits a run (or a
//! bless) to the agents whose path contains TEXT, e.g. `SKYRS_GOLDEN_ONLY=tutorial/`.

use std::path::{Path, PathBuf};
use std::process::Command;

/// Files of a run directory that are compared (run.json holds machine-specific paths).
const COMPARED_EXTENSIONS: [&str; 5] = ["csv", "resolved", "json", "svg", "html"];
/// `checkpoint.bin` repeats the learned state that `params.json` and the logs already show
/// (and is written at wall-time moments); `run.lock` holds a process id; `learning-curve.svg`
/// is drawn from `episodes.csv`.
const NOT_COMPARED: [&str; 4] = [
    "run.json",
    "run.lock",
    "checkpoint.bin",
    "learning-curve.svg",
];

fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn agents(dir: &Path, out: &mut Vec<PathBuf>) {
    let mut entries: Vec<_> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    entries.sort();
    for p in entries {
        if p.is_dir() {
            agents(&p, out);
        } else if p.extension().is_some_and(|e| e == "agent") {
            out.push(p);
        }
    }
}

fn golden_args(agent: &Path) -> Vec<String> {
    let text = std::fs::read_to_string(agent).unwrap();
    text.lines()
        .find_map(|l| l.trim().strip_prefix("// golden-args:"))
        .map_or_else(
            || vec!["--episodes".into(), "3".into()],
            |a| a.split_whitespace().map(String::from).collect(),
        )
}

fn outputs(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let mut files: Vec<(String, Vec<u8>)> = std::fs::read_dir(dir)
        .map(|rd| {
            rd.map(|e| e.unwrap().path())
                .filter(|p| {
                    let name = p.file_name().unwrap().to_string_lossy().into_owned();
                    p.is_file()
                        && !NOT_COMPARED.contains(&name.as_str())
                        && p.extension()
                            .is_some_and(|e| COMPARED_EXTENSIONS.iter().any(|c| e == *c))
                })
                .map(|p| {
                    (
                        p.file_name().unwrap().to_string_lossy().into_owned(),
                        std::fs::read(&p).unwrap(),
                    )
                })
                .collect()
        })
        .unwrap_or_default();
    files.sort();
    files
}

/// The first differing line, side by side; a long line (a JSON file is one) is shown only
/// around its first differing character.
fn first_difference(expected: &[u8], actual: &[u8]) -> String {
    let e = String::from_utf8_lossy(expected);
    let a = String::from_utf8_lossy(actual);
    for (i, (le, la)) in e.lines().zip(a.lines()).enumerate() {
        if le != la {
            let (le, la): (Vec<char>, Vec<char>) = (le.chars().collect(), la.chars().collect());
            let col = le.iter().zip(&la).take_while(|(x, y)| x == y).count();
            return format!(
                "line {}, column {}:\n  expected: {}\n  actual:   {}",
                i + 1,
                col + 1,
                around(&le, col),
                around(&la, col)
            );
        }
    }
    format!(
        "lengths differ: expected {} lines, actual {} lines",
        e.lines().count(),
        a.lines().count()
    )
}

/// `line` whole if short, else the characters within `WINDOW` of `col`, with `…` for the rest.
fn around(line: &[char], col: usize) -> String {
    const WINDOW: usize = 80;
    if line.len() <= 2 * WINDOW {
        return line.iter().collect();
    }
    let start = col.saturating_sub(WINDOW);
    let end = (col + WINDOW).min(line.len());
    let mut out = String::new();
    if start > 0 {
        out.push('…');
    }
    out.extend(&line[start..end]);
    if end < line.len() {
        out.push('…');
    }
    out
}

/// Agents may `load` the example plugins of `modules/plugins/`: build them (a no-op when up
/// to date) next to the binary under test, where `load` looks.
fn build_example_plugins(root: &Path) {
    let bin_dir = Path::new(env!("CARGO_BIN_EXE_skyrs")).parent().unwrap();
    let profile = match bin_dir.file_name().unwrap().to_str().unwrap() {
        "debug" => "dev",
        other => other,
    };
    let mut cmd = Command::new(std::env::var("CARGO").unwrap_or_else(|_| "cargo".into()));
    cmd.current_dir(root)
        .args(["build", "--quiet", "--profile", profile, "--target-dir"])
        .arg(bin_dir.parent().unwrap());
    let mut dirs: Vec<_> = std::fs::read_dir(root.join("modules/plugins"))
        .map(|rd| rd.map(|e| e.unwrap().path()).collect())
        .unwrap_or_default();
    dirs.sort();
    for dir in dirs {
        let Ok(manifest) = std::fs::read_to_string(dir.join("Cargo.toml")) else {
            continue;
        };
        let name = manifest
            .lines()
            .find_map(|l| l.trim().strip_prefix("name = "))
            .expect("a package name")
            .trim_matches('"');
        cmd.args(["-p", name]);
    }
    assert!(
        cmd.status().unwrap().success(),
        "building modules/plugins/* failed"
    );
}

#[test]
fn every_agent_matches_its_golden_outputs() {
    let root = repo();
    build_example_plugins(&root);
    let bless = std::env::var_os("SKYRS_BLESS").is_some();
    let mut files = Vec::new();
    agents(&root.join("agents"), &mut files);
    let only = std::env::var("SKYRS_GOLDEN_ONLY").ok();
    if let Some(only) = &only {
        files.retain(|f| f.to_string_lossy().contains(only.as_str()));
    }
    assert!(!files.is_empty(), "no agents found");
    let scratch = std::env::temp_dir().join(format!("skyrs-golden-{}", std::process::id()));
    let mut failures = Vec::new();
    let mut expected_dirs = Vec::new();
    for agent in &files {
        let rel = agent
            .strip_prefix(root.join("agents"))
            .unwrap()
            .with_extension("");
        let golden = root.join("tests/golden").join(&rel);
        expected_dirs.push(golden.clone());
        let out = scratch.join(&rel);
        let _ = std::fs::remove_dir_all(&out);
        let result = Command::new(env!("CARGO_BIN_EXE_skyrs"))
            .current_dir(&root)
            .arg("run")
            .arg(agent)
            .args(["--seed", "1", "--quiet", "--out"])
            .arg(&out)
            .args(golden_args(agent))
            .output()
            .unwrap();
        if !result.status.success() {
            failures.push(format!(
                "{}: exit {:?}\n{}",
                rel.display(),
                result.status.code(),
                String::from_utf8_lossy(&result.stderr)
            ));
            continue;
        }
        let actual = outputs(&out);
        if bless {
            let _ = std::fs::remove_dir_all(&golden);
            std::fs::create_dir_all(&golden).unwrap();
            for (name, bytes) in &actual {
                std::fs::write(golden.join(name), bytes).unwrap();
            }
            continue;
        }
        let expected = outputs(&golden);
        if expected.is_empty() {
            failures.push(format!(
                "{}: no golden outputs in {} (bless with SKYRS_BLESS=1 cargo test --test golden)",
                rel.display(),
                golden.display()
            ));
            continue;
        }
        let names = |v: &[(String, Vec<u8>)]| v.iter().map(|(n, _)| n.clone()).collect::<Vec<_>>();
        if names(&expected) != names(&actual) {
            failures.push(format!(
                "{}: output files differ: expected {:?}, actual {:?}",
                rel.display(),
                names(&expected),
                names(&actual)
            ));
            continue;
        }
        for ((name, e), (_, a)) in expected.iter().zip(&actual) {
            if e != a {
                failures.push(format!(
                    "{}/{name}: {}",
                    rel.display(),
                    first_difference(e, a)
                ));
            }
        }
    }
    let _ = std::fs::remove_dir_all(&scratch);
    // Golden folders whose agent is gone (checked only when every agent ran).
    let mut stale = Vec::new();
    if only.is_none() {
        find_golden_leaves(&root.join("tests/golden"), &mut stale);
    }
    for dir in stale {
        if !expected_dirs.contains(&dir) {
            failures.push(format!(
                "{}: golden outputs without an agent file",
                dir.display()
            ));
        }
    }
    assert!(
        failures.is_empty(),
        "{} golden failure(s):\n\n{}",
        failures.len(),
        failures.join("\n\n")
    );
}

/// Folders under tests/golden that hold files.
fn find_golden_leaves(dir: &Path, out: &mut Vec<PathBuf>) {
    let Ok(rd) = std::fs::read_dir(dir) else {
        return;
    };
    let mut has_files = false;
    for e in rd {
        let p = e.unwrap().path();
        if p.is_dir() {
            find_golden_leaves(&p, out);
        } else {
            has_files = true;
        }
    }
    if has_files {
        out.push(dir.to_path_buf());
    }
}

/// A difference deep in a long line is shown with its column and the text around it, not the
/// whole line.
#[test]
fn long_lines_are_shown_around_their_first_difference() {
    let expected = format!("head\n{}1{}\n", "a".repeat(500), "b".repeat(500));
    let actual = format!("head\n{}2{}\n", "a".repeat(500), "b".repeat(500));
    let shown = first_difference(expected.as_bytes(), actual.as_bytes());
    let window = format!("…{}1{}…", "a".repeat(80), "b".repeat(79));
    assert_eq!(
        shown,
        format!(
            "line 2, column 501:\n  expected: {window}\n  actual:   {}",
            window.replace('1', "2")
        )
    );
    assert_eq!(
        first_difference(b"x\ny\n", b"x\nz\n"),
        "line 2, column 1:\n  expected: y\n  actual:   z"
    );
}

/// No CSV file any agent writes names a column twice (a reader keyed by name would silently
/// keep one of them); the golden files are every agent's outputs.
#[test]
fn no_golden_csv_repeats_a_column() {
    fn csvs(dir: &Path, out: &mut Vec<PathBuf>) {
        for e in std::fs::read_dir(dir).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                csvs(&p, out);
            } else if p.extension().is_some_and(|e| e == "csv") {
                out.push(p);
            }
        }
    }
    let mut files = Vec::new();
    csvs(&repo().join("tests/golden"), &mut files);
    assert!(files.len() > 10, "only {} CSV files", files.len());
    for f in files {
        let text = std::fs::read_to_string(&f).unwrap();
        let header: Vec<&str> = text.lines().next().unwrap_or("").split(',').collect();
        for (i, name) in header.iter().enumerate() {
            assert!(
                !header[..i].contains(name),
                "{}: column `{name}` repeats in `{}`",
                f.display(),
                header.join(",")
            );
        }
    }
}
