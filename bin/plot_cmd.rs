//! `skyrs plot DIR`: figures from a run directory or a sweep directory.
//!
//! - A run directory (it holds `episodes.csv`): `learning-curve.svg`, return per episode.
//! - A sweep directory (it holds `summary.csv`): `fig4-learning-curves.svg` — mean return per
//!   episode over runs with its 95% confidence band for every agent (drawn where all of the
//!   agent's runs reached the episode), logarithmic x axis, and the
//!   MANUAL line: the best return of the runs of an agent named `manual` in the sweep (the
//!   paper plots the best of 30 keyboard trials), or of `--manual DIR`. Figures 5 and 6 (CoM
//!   trajectory, snapshots) of the best learned episode are copied from the run directory that
//!   holds them, if the agent recorded them. `report.md`: the tables docs/results.md quotes —
//!   per agent the window means, best episode, falls, the first episodes whose mean is above 0,
//!   half of MANUAL and MANUAL, and each run's first five falls-free episodes in a row; per
//!   run the mean of its last ten episodes and how many distinct returns they had.

use crate::chart::{Chart, Series};
use crate::report;
use crate::results::EpisodeTable;
use skyrs_framework::output::write_atomic;
use std::collections::HashMap;
use std::path::{Path, PathBuf};

/// Writes the figures for `dir`; returns the files written.
pub fn plot_dir(dir: &Path, manual: Option<&Path>) -> Result<Vec<PathBuf>, String> {
    if dir.join("episodes.csv").is_file() {
        return learning_curve(dir).map(|p| vec![p]);
    }
    if dir.join("summary.csv").is_file() {
        return sweep_figures(dir, manual);
    }
    Err(format!(
        "`{}` is neither a run directory (episodes.csv) nor a sweep directory (summary.csv)",
        dir.display()
    ))
}

/// `learning-curve.svg` of one run.
pub fn learning_curve(dir: &Path) -> Result<PathBuf, String> {
    learning_curve_of(dir, "episodes.csv")
}

/// `learning-curve.svg` from the run's episode log `log` (an `EpisodeLogger`'s `file`).
pub fn learning_curve_of(dir: &Path, log: &str) -> Result<PathBuf, String> {
    let table = EpisodeTable::read(&dir.join(log))?;
    let returns = table
        .column("return")
        .ok_or_else(|| format!("{log} has no `return` column"))?;
    let chart = Chart {
        title: format!("learning curve — {}", dir.display()),
        x_label: "episode".into(),
        y_label: "return".into(),
        log_x: returns.len() >= 20,
        series: vec![Series {
            label: "return".into(),
            points: returns
                .iter()
                .enumerate()
                .map(|(i, r)| ((i + 1) as f64, *r))
                .collect(),
            band: None,
        }],
        lines: vec![],
    };
    let path = dir.join("learning-curve.svg");
    write_atomic(&path, chart.to_svg().as_bytes()).map_err(|e| e.to_string())?;
    Ok(path)
}

fn sweep_figures(dir: &Path, manual: Option<&Path>) -> Result<Vec<PathBuf>, String> {
    let text = std::fs::read_to_string(dir.join("summary.csv")).map_err(|e| e.to_string())?;
    // An episode's mean is drawn only where every run of the agent reached it: a tail that
    // fewer runs reached (e.g. one run extended past the others) would jump to another mean.
    let rows: Vec<Vec<&str>> = text
        .lines()
        .skip(1)
        .map(|l| l.split(',').collect::<Vec<_>>())
        .filter(|f| f.len() >= 6)
        .collect();
    // Each agent's largest run count: its curve is drawn over the episodes all its runs reached.
    let mut most_runs: HashMap<&str, usize> = HashMap::new();
    for f in &rows {
        if let Ok(runs) = f[2].parse::<usize>() {
            let most = most_runs.entry(f[0]).or_default();
            *most = (*most).max(runs);
        }
    }
    let mut series: Vec<Series> = Vec::new();
    for f in &rows {
        if f[2].parse::<usize>().ok() != Some(most_runs.get(f[0]).copied().unwrap_or(0)) {
            continue;
        }
        let name = f[0].to_string();
        let ep: f64 = f[1].parse().unwrap_or(0.0);
        let [m, lo, hi] = [f[3], f[4], f[5]].map(|v| v.parse::<f64>().unwrap_or(f64::NAN));
        if name == "manual" {
            continue;
        }
        let s = match series.iter_mut().position(|s| s.label == name) {
            Some(i) => &mut series[i],
            None => {
                series.push(Series {
                    label: name,
                    points: Vec::new(),
                    band: Some(Vec::new()),
                });
                series.last_mut().expect("just pushed")
            }
        };
        s.points.push((ep + 1.0, m));
        s.band.as_mut().expect("bands").push((lo, hi));
    }
    let manual_dir = manual
        .map(Path::to_path_buf)
        .unwrap_or_else(|| dir.join("manual"));
    let manual_best = best_return(&manual_dir);
    let lines = manual_best
        .map(|b| vec![(format!("MANUAL (best {b:.1})"), b)])
        .unwrap_or_default();
    let chart = Chart {
        title: "Fig. 4 — mean return over runs (95% CI)".into(),
        x_label: "episode".into(),
        y_label: "return".into(),
        log_x: true,
        series,
        lines,
    };
    let fig4 = dir.join("fig4-learning-curves.svg");
    write_atomic(&fig4, chart.to_svg().as_bytes()).map_err(|e| e.to_string())?;
    let report = dir.join("report.md");
    write_atomic(&report, report::sweep_report(dir, manual_best).as_bytes())
        .map_err(|e| e.to_string())?;
    let mut written = vec![fig4, report];
    written.extend(copy_best_gait_figures(dir)?);
    Ok(written)
}

/// The best episode return among all runs under `dir` (`dir/run-*/episodes.csv`).
fn best_return(dir: &Path) -> Option<f64> {
    run_dirs(dir)
        .iter()
        .filter_map(|d| EpisodeTable::read(&d.join("episodes.csv")).ok())
        .filter_map(|t| t.column("return"))
        .flatten()
        .filter(|r| r.is_finite())
        .reduce(f64::max)
}

fn run_dirs(dir: &Path) -> Vec<PathBuf> {
    let mut out: Vec<PathBuf> = std::fs::read_dir(dir)
        .map(|rd| {
            rd.filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|p| p.join("episodes.csv").is_file())
                .collect()
        })
        .unwrap_or_default();
    out.sort();
    out
}

/// Copies the trajectory and snapshot pictures of the run with the best final return (of the
/// agents other than `manual`) as `fig5-*.svg` and `fig6-*.svg`.
fn copy_best_gait_figures(dir: &Path) -> Result<Vec<PathBuf>, String> {
    let mut best: Option<(f64, PathBuf)> = None;
    let agents = std::fs::read_dir(dir).map_err(|e| e.to_string())?;
    for agent in agents
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.is_dir())
    {
        if agent.file_name().is_some_and(|n| n == "manual") {
            continue;
        }
        for run in run_dirs(&agent) {
            let last = EpisodeTable::read(&run.join("episodes.csv"))
                .ok()
                .and_then(|t| t.column("return"))
                .and_then(|r| r.last().copied());
            if let Some(r) = last.filter(|r| r.is_finite())
                && best.as_ref().is_none_or(|(b, _)| r > *b)
            {
                best = Some((r, run));
            }
        }
    }
    let mut written = Vec::new();
    let Some((_, run)) = best else {
        return Ok(written);
    };
    for (prefix, fig) in [("com", "fig5"), ("snapshots", "fig6")] {
        let found = std::fs::read_dir(&run).ok().and_then(|rd| {
            let mut c: Vec<PathBuf> = rd
                .filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|p| {
                    p.extension().is_some_and(|e| e == "svg")
                        && p.file_name()
                            .is_some_and(|n| n.to_string_lossy().starts_with(prefix))
                })
                .collect();
            c.sort();
            c.pop()
        });
        if let Some(src) = found {
            let dst = dir.join(format!(
                "{fig}-{}",
                src.file_name().expect("file").to_string_lossy()
            ));
            std::fs::copy(&src, &dst).map_err(|e| e.to_string())?;
            written.push(dst);
        }
    }
    Ok(written)
}
