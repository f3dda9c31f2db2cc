//! The walking task through the `skyrs` binary: the MANUAL agents as a user runs them.
//! (The bit-identity of graph and library and the fast-swing fall are tested in
//! modules/walking/tests/graph.rs.)

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("skyrs-walking-bin-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

/// Runs `skyrs run AGENT --seed 1 --out OUT ARGS...` with no standard input; returns stderr.
fn run(agent: &str, out: &Path, args: &[&str]) -> String {
    let result = Command::new(env!("CARGO_BIN_EXE_skyrs"))
        .current_dir(repo())
        .args(["run", agent, "--seed", "1", "--out"])
        .arg(out)
        .args(args)
        .stdin(Stdio::null())
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&result.stderr).into_owned();
    assert!(result.status.success(), "{agent} failed:\n{stderr}");
    stderr
}

/// The columns and the first episode's values of episodes.csv.
fn first_episode(out: &Path) -> Vec<(String, f64)> {
    let text = std::fs::read_to_string(out.join("episodes.csv")).unwrap();
    let mut lines = text.lines();
    let head: Vec<&str> = lines.next().unwrap().split(',').collect();
    let row = lines.next().unwrap().split(',').map(|v| v.parse().unwrap());
    head.iter().map(|h| h.to_string()).zip(row).collect()
}

fn get(row: &[(String, f64)], name: &str) -> f64 {
    row.iter()
        .find(|(h, _)| h == name)
        .unwrap_or_else(|| panic!("no column {name} in {row:?}"))
        .1
}

#[test]
fn the_manual_agent_walks_two_metres_in_75_s_without_falling() {
    let out = scratch("manual");
    let stderr = run("agents/manual.agent", &out, &["--episodes", "1"]);
    let row = first_episode(&out);
    let (ret, distance) = (get(&row, "return"), get(&row, "distance"));
    println!("manual agent: {row:?}");
    assert_eq!(get(&row, "fell"), 0.0);
    assert!(get(&row, "time") > 75.0);
    assert!(distance >= 2.0, "walked {distance} m");
    assert!(
        stderr.contains(&format!("last return {ret:.4}")),
        "the return is printed: {stderr}"
    );
    for f in [
        "trajectory.csv",
        "com-trajectory.svg",
        "snapshots.svg",
        "snapshots.csv",
    ] {
        assert!(out.join(f).is_file(), "{f} is written");
    }
    figures_of_the_recorded_episode(&out, distance);
    let _ = std::fs::remove_dir_all(&out);
}

/// `skyrs plot RUN_DIR` draws Figs. 5 and 6 of the recorded 75 s episode: snapshots from its
/// start to its end (past the first 12 that snapshots.svg shows), each at its world x.
fn figures_of_the_recorded_episode(out: &Path, distance: f64) {
    let plotted = Command::new(env!("CARGO_BIN_EXE_skyrs"))
        .arg("plot")
        .arg(out)
        .stdin(Stdio::null())
        .output()
        .unwrap();
    assert!(
        plotted.status.success(),
        "{}",
        String::from_utf8_lossy(&plotted.stderr)
    );
    for f in [
        "fig5-com-trajectory.svg",
        "fig5-com-trajectory.png",
        "fig6-snapshots.svg",
        "fig6-snapshots.png",
    ] {
        assert!(out.join(f).is_file(), "{f} is drawn");
    }
    let fig5 = std::fs::read_to_string(out.join("fig5-com-trajectory.svg")).unwrap();
    assert!(fig5.contains("manual, seed 1, episode 1 (return"), "{fig5}");
    let fig6 = std::fs::read_to_string(out.join("fig6-snapshots.svg")).unwrap();
    assert!(
        fig6.contains("9 snapshots over 0–75 s"),
        "the title: {fig6}"
    );
    assert!(
        fig6.contains("\n75 s\n"),
        "the last snapshot is labelled: {fig6}"
    );
    // The torso's outline moves forward with the robot: the first x of its polygon at the
    // first snapshot and at the last are about the walked distance apart.
    let csv = std::fs::read_to_string(out.join("snapshots.csv")).unwrap();
    let torso_x: Vec<(f64, f64)> = csv
        .lines()
        .skip(1)
        .map(|l| l.split(',').collect::<Vec<_>>())
        .filter(|f| f[4] == "torso")
        .map(|f| {
            let x = f[6].split(' ').next().unwrap().parse().unwrap();
            (f[2].parse().unwrap(), x)
        })
        .collect();
    let (first, last) = (torso_x[0], torso_x[torso_x.len() - 1]);
    assert!(last.0 > 74.0, "snapshots until the end: {last:?}");
    assert!(
        (last.1 - first.1 - distance).abs() < 0.3,
        "the torso moved {} m, the robot {distance} m",
        last.1 - first.1
    );
}

#[test]
fn the_keyboard_agent_runs_without_a_terminal() {
    // No key file and a closed standard input: the keys run out at once and the scripted gait
    // walks the episode.
    let out = scratch("keyboard");
    run(
        "agents/manual-keyboard.agent",
        &out,
        &["--episodes", "1", "--set", "task.max_time=3"],
    );
    let row = first_episode(&out);
    assert_eq!(get(&row, "fell"), 0.0);
    assert!(get(&row, "time") > 3.0);
    let _ = std::fs::remove_dir_all(&out);
}
