//! Combining finished runs: `aggregate.csv`, `summary.csv` and the figures; `--collect DIR`.

use super::entry::{RunState, run_state};
use super::manifest::{Entry, Manifest};
use crate::results::{EpisodeTable, mean_ci95};
use crate::{ExitCode, plot_cmd};
use skyrs_framework::output::write_atomic;
use std::fmt::Write as _;
use std::path::Path;

/// `--collect DIR`: aggregate the finished runs, report the others, plot.
pub(super) fn collect(dir: &Path) -> ExitCode {
    let manifest = match Manifest::read(&dir.join("manifest.tsv")) {
        Ok(m) => m,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::BadInput;
        }
    };
    let mut finished = Vec::new();
    let mut unfinished = Vec::new();
    for e in &manifest.entries {
        match run_state(e) {
            RunState::Done => finished.push(e.clone()),
            state => {
                let what = match &state {
                    RunState::Failed(why) => format!("failed: {why}"),
                    RunState::Incomplete => {
                        "incomplete (checkpointed; rerun its index to resume)".into()
                    }
                    _ => "missing".into(),
                };
                eprintln!(
                    "index {}: {} run {} ({}): {what}",
                    e.index,
                    e.name,
                    e.run,
                    e.dir.display()
                );
                unfinished.push(e.index);
            }
        }
    }
    if let Err(e) = aggregate(&finished, dir) {
        eprintln!("error: cannot aggregate: {e}");
        return ExitCode::RunFailed;
    }
    let _ = plot_cmd::plot_dir(dir, None);
    eprintln!(
        "collect: {} of {} runs finished; aggregate in {}",
        finished.len(),
        manifest.entries.len(),
        dir.join("aggregate.csv").display()
    );
    if unfinished.is_empty() {
        ExitCode::Ok
    } else {
        let list: Vec<String> = unfinished.iter().map(usize::to_string).collect();
        eprintln!("collect: not finished: indices {}", list.join(","));
        ExitCode::RunFailed
    }
}

/// `aggregate.csv` and `summary.csv` from the finished runs.
///
/// Runs need not log the same columns (agents of different tasks, or runs made by builds that
/// logged different columns): `aggregate.csv` has every column any run logged, in the order
/// first seen, and a run's row leaves the columns it did not log empty.
pub fn aggregate(entries: &[Entry], out: &Path) -> Result<(), String> {
    let tables: Vec<(&Entry, EpisodeTable)> = entries
        .iter()
        .filter_map(|e| Some((e, EpisodeTable::read(&e.dir.join("episodes.csv")).ok()?)))
        .collect();
    let mut columns: Vec<&str> = Vec::new();
    for (_, table) in &tables {
        for c in &table.columns {
            if !columns.contains(&c.as_str()) {
                columns.push(c);
            }
        }
    }
    let mut all = String::new();
    if !tables.is_empty() {
        let _ = writeln!(all, "agent,run,seed,{}", columns.join(","));
    }
    let mut per_agent: Vec<(String, Vec<Vec<f64>>)> = Vec::new();
    for (e, table) in &tables {
        let at: Vec<Option<usize>> = columns
            .iter()
            .map(|c| table.columns.iter().position(|t| t == c))
            .collect();
        for row in &table.rows {
            let fields: Vec<String> = at
                .iter()
                .map(|i| {
                    i.and_then(|i| row.get(i))
                        .map_or(String::new(), f64::to_string)
                })
                .collect();
            let _ = writeln!(all, "{},{},{},{}", e.name, e.run, e.seed, fields.join(","));
        }
        let returns = table.column("return").unwrap_or_default();
        match per_agent.iter_mut().find(|(n, _)| *n == e.name) {
            Some((_, runs)) => runs.push(returns),
            None => per_agent.push((e.name.clone(), vec![returns])),
        }
    }
    write_atomic(&out.join("aggregate.csv"), all.as_bytes()).map_err(|e| e.to_string())?;
    let mut summary = String::from("agent,episode,runs,mean_return,ci95_low,ci95_high\n");
    for (name, runs) in &per_agent {
        let longest = runs.iter().map(Vec::len).max().unwrap_or(0);
        for ep in 0..longest {
            let xs: Vec<f64> = runs.iter().filter_map(|r| r.get(ep).copied()).collect();
            let (m, lo, hi) = mean_ci95(&xs);
            let _ = writeln!(summary, "{name},{ep},{},{m},{lo},{hi}", xs.len());
        }
    }
    write_atomic(&out.join("summary.csv"), summary.as_bytes()).map_err(|e| e.to_string())
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::PathBuf;

    #[test]
    fn aggregate_aligns_runs_that_logged_different_columns() {
        let out = std::env::temp_dir().join(format!("skyrs-aggregate-{}", std::process::id()));
        let run = |name: &str, csv: &str| {
            let dir = out.join(name);
            std::fs::create_dir_all(&dir).unwrap();
            std::fs::write(dir.join("episodes.csv"), csv).unwrap();
            Entry {
                index: 0,
                agent: PathBuf::from(format!("/agents/{name}.agent")),
                name: name.into(),
                run: 0,
                seed: 1,
                dir,
            }
        };
        let entries = [
            run("old", "episode,return,fell,time\n0,-1.5,1,4\n"),
            run("new", "episode,return,fell,blowup,time\n0,2,0,0,75\n"),
            run("maze", "episode,return,steps\n0,0.5,17\n"),
        ];
        aggregate(&entries, &out).unwrap();
        let text = std::fs::read_to_string(out.join("aggregate.csv")).unwrap();
        std::fs::remove_dir_all(&out).unwrap();
        assert_eq!(
            text,
            "agent,run,seed,episode,return,fell,time,blowup,steps\n\
             old,0,1,0,-1.5,1,4,,\n\
             new,0,1,0,2,0,75,0,\n\
             maze,0,1,0,0.5,,,,17\n"
        );
    }
}
