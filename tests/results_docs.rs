//! The published results are regenerated, never typed: `skyrs plot` remakes the committed
//! sweep's report and figures from its `aggregate.csv` (and the reference runs kept beside it)
//! byte for byte, and every figure docs/results.md quotes is what a report gives.
//!
//! docs/results.md quotes a report in two ways, both checked here:
//! - a block between `<!-- report: PATH#SECTION -->` and `<!-- /report -->` is the body of
//!   the section `## SECTION` of the report at PATH (relative to docs/), verbatim;
//!   `SKYRS_BLESS=1 cargo test --test results_docs` rewrites the blocks from the reports;
//! - a number in prose is written as a link to its report, `[501.9](results/X/report.md)`,
//!   and the link text must be found in one table cell of that report.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// The committed sweep whose report and figures docs/results.md shows.
const SWEEP: &str = "docs/results/sweep-6x10x100";

/// The files `skyrs plot` writes that are compared byte for byte (the PNGs are checked to be
/// PNGs: their pixels depend on the rasteriser's floating point, the SVGs' text does not).
const REGENERATED: [&str; 3] = [
    "report.md",
    "fig4-learning-curves.svg",
    "fig-profile-episodes-91-100.svg",
];

#[test]
fn the_committed_sweep_regenerates_from_its_aggregate_byte_for_byte() {
    let committed = repo().join(SWEEP);
    let dir = std::env::temp_dir().join(format!("skyrs-regenerate-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    // Only the inputs: the aggregate, the reference runs and their labels.
    for entry in std::fs::read_dir(&committed).unwrap() {
        let path = entry.unwrap().path();
        let name = path.file_name().unwrap().to_string_lossy().into_owned();
        if name == "aggregate.csv"
            || (name.starts_with("manual") && name.ends_with("-episodes.csv"))
            || name.ends_with(".label")
        {
            std::fs::copy(&path, dir.join(&name)).unwrap();
        }
    }
    let out = Command::new(env!("CARGO_BIN_EXE_skyrs"))
        .arg("plot")
        .arg(&dir)
        .stdin(Stdio::null())
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "skyrs plot failed:\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    for name in REGENERATED {
        let made = std::fs::read(dir.join(name)).unwrap();
        let kept =
            std::fs::read(committed.join(name)).unwrap_or_else(|e| panic!("{SWEEP}/{name}: {e}"));
        assert!(
            made == kept,
            "{SWEEP}/{name} is not what `skyrs plot` makes from aggregate.csv; regenerate it \
             with `skyrs plot {SWEEP}`"
        );
    }
    for name in [
        "fig4-learning-curves.png",
        "fig-profile-episodes-91-100.png",
    ] {
        let png = std::fs::read(dir.join(name)).unwrap();
        assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n", "{name}");
        assert!(committed.join(name).is_file(), "{SWEEP}/{name} is missing");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

/// The body of `## SECTION` in `report`: the lines after the heading up to the next `## `
/// heading, trimmed.
fn section<'a>(report: &'a str, name: &str) -> Option<&'a str> {
    let heading = format!("## {name}\n");
    let start = report.find(&heading)? + heading.len();
    let end = report[start..]
        .find("\n## ")
        .map_or(report.len(), |e| start + e);
    Some(report[start..end].trim())
}

fn read(path: &Path) -> String {
    std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// The table cells of `report` (the text between pipes, trimmed).
fn cells(report: &str) -> Vec<&str> {
    report
        .lines()
        .filter(|l| l.starts_with('|'))
        .flat_map(|l| l.split('|').map(str::trim))
        .filter(|c| !c.is_empty())
        .collect()
}

/// Whether `quote` occurs in `cell` not as part of a longer number.
fn occurs_in(cell: &str, quote: &str) -> bool {
    let numeric = |c: char| c.is_ascii_digit() || c == '.';
    cell.match_indices(quote).any(|(i, _)| {
        let before = cell[..i].chars().next_back();
        let after = cell[i + quote.len()..].chars().next();
        !before.is_some_and(|c| numeric(c) || c == '-') && !after.is_some_and(numeric)
    })
}

/// The text of the link whose `]` ends `head`: from its matching `[`, as brackets nest in a
/// link's text (`[0.60 [0.33, 0.86]](…)`).
fn link_text(head: &str) -> &str {
    let mut depth = 0;
    for (i, c) in head.char_indices().rev() {
        match c {
            ']' => depth += 1,
            '[' if depth == 0 => return &head[i + 1..],
            '[' => depth -= 1,
            _ => {}
        }
    }
    panic!("docs/results.md: a `](` without its `[`");
}

const CLOSE: &str = "<!-- /report -->";

#[test]
fn every_figure_quoted_in_results_md_is_what_the_report_gives() {
    let docs = repo().join("docs");
    let path = docs.join("results.md");
    let text = read(&path);
    let bless = std::env::var_os("SKYRS_BLESS").is_some();
    let mut problems = Vec::new();
    let mut blessed = String::new();
    let mut rest = text.as_str();
    let mut blocks = 0;
    while let Some(open) = rest.find("<!-- report: ") {
        let after = &rest[open..];
        let tag_end = after.find(" -->").expect("an unclosed `<!-- report:` tag") + 4;
        let target = &after["<!-- report: ".len()..tag_end - 4];
        let close = after
            .find(CLOSE)
            .unwrap_or_else(|| panic!("`<!-- report: {target} -->` has no `<!-- /report -->`"));
        let (file, name) = target
            .split_once('#')
            .unwrap_or_else(|| panic!("`{target}` is not PATH#SECTION"));
        let report = read(&docs.join(file));
        let body =
            section(&report, name).unwrap_or_else(|| panic!("{file} has no section `## {name}`"));
        if after[tag_end..close].trim() != body {
            problems.push(format!(
                "the block from {target} differs from the report (SKYRS_BLESS=1 rewrites it)"
            ));
        }
        blessed.push_str(&rest[..open + tag_end]);
        blessed.push_str(&format!("\n{body}\n"));
        blessed.push_str(CLOSE);
        rest = &after[close + CLOSE.len()..];
        blocks += 1;
    }
    blessed.push_str(rest);
    assert!(blocks > 0, "docs/results.md quotes no report block");
    // Links to a report: [TEXT](results/…/report.md) or (…/report.md#anchor).
    let mut links = 0;
    let mut search = text.as_str();
    while let Some(i) = search.find("](results/") {
        let quote = link_text(&search[..i]);
        let tail = &search[i + 2..];
        let target_end = tail.find(')').expect("an unclosed link");
        let target = tail[..target_end].split('#').next().unwrap();
        search = &tail[target_end..];
        // A link to a report whose text is a name (`report.md`, a folder) quotes nothing.
        if !target.ends_with("report.md")
            || quote.starts_with('`')
            || !quote.chars().any(|c| c.is_ascii_digit())
        {
            continue;
        }
        links += 1;
        let report = read(&docs.join(target));
        if !cells(&report).iter().any(|c| occurs_in(c, quote)) {
            problems.push(format!("`{quote}` is in no table cell of {target}"));
        }
    }
    assert!(
        links > 0,
        "docs/results.md links no quoted figure to a report"
    );
    if bless && blessed != text {
        std::fs::write(&path, &blessed).unwrap();
        problems.retain(|p| !p.contains("SKYRS_BLESS"));
    }
    assert!(
        problems.is_empty(),
        "docs/results.md:\n{}",
        problems.join("\n")
    );
}

#[test]
fn a_quote_matches_a_whole_number_only() {
    assert!(occurs_in("501.9 [480.2, 520.0]", "501.9"));
    assert!(occurs_in("0.45 [0.20, 0.70]", "0.45 [0.20, 0.70]"));
    assert!(!occurs_in("1501.9", "501.9"));
    assert!(!occurs_in("501.95", "501.9"));
    assert!(!occurs_in("-501.9", "501.9"));
    assert!(occurs_in("19/1000", "19"));
    let report = "# R\n\n## A\n\n| x |\n|---|\n| 1 |\n\n## B\n\ntext\n";
    assert_eq!(section(report, "A"), Some("| x |\n|---|\n| 1 |"));
    assert_eq!(section(report, "B"), Some("text"));
    assert_eq!(cells(report), vec!["x", "---", "1"]);
    assert_eq!(link_text("a [0.60 [0.33, 0.86]"), "0.60 [0.33, 0.86]");
    assert_eq!(link_text("[a] and [17"), "17");
}
