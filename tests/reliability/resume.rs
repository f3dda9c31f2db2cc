//! A killed or interrupted run resumes to byte-identical outputs, and a finished run extends
//! to a longer one.

use crate::helpers::{
    MAZE, assert_same, checkpoint_episode, interrupted_maze, lines, read, resume, run_to_end,
    scratch, skyrs, straight_maze,
};
use crate::refused::refused;
use skyrs_framework::runtime::CHECKPOINT_FILE;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

#[test]
fn maze_killed_and_resumed_matches_a_straight_run() {
    let (episodes, dir, out) = interrupted_maze(
        "sigkill",
        |c| c.kill().unwrap(),
        &["--checkpoint-every", "1"],
    );
    assert_eq!(out.status.code(), None, "killed by a signal");
    let done = checkpoint_episode(&dir);
    assert!(
        done >= 290 && done < episodes,
        "checkpoint after {done} episodes"
    );
    resume(&dir);
    assert_same(
        &straight_maze(episodes),
        &dir,
        &["episodes.csv", "params.json"],
    );
}

/// `--resume DIR --episodes N` continues a finished run to N episodes: the same outputs as a
/// run started with N, and `run.json` records N so that a later resume keeps it.
#[test]
fn a_finished_maze_run_extended_matches_a_straight_run() {
    let dir = scratch("extended");
    let d = dir.to_str().unwrap();
    run_to_end(&["run", MAZE, "--quiet", "--episodes", "40", "--out", d]);
    assert_eq!(checkpoint_episode(&dir), 39);
    run_to_end(&["run", "--resume", d, "--episodes", "120", "--quiet"]);
    assert_same(&straight_maze(120), &dir, &["episodes.csv", "params.json"]);
    let settings: serde_json::Value = serde_json::from_slice(&read(&dir, "run.json")).unwrap();
    assert_eq!(settings["episodes"], 120);
    assert_eq!(settings["seed"], 1);

    // A count the checkpoint is already past is refused, and changes nothing.
    let before = read(&dir, "episodes.csv");
    let stderr = refused(skyrs().args(["run", "--resume", d, "--episodes", "100", "--quiet"]));
    assert!(
        stderr.contains("--episodes 100") && stderr.contains("after 119 episode(s)"),
        "{stderr}"
    );
    assert_eq!(read(&dir, "episodes.csv"), before);
}

#[test]
fn maze_with_sparse_checkpoints_killed_and_resumed_matches() {
    let (episodes, dir, _) = interrupted_maze(
        "sigkill-every-7",
        |c| c.kill().unwrap(),
        &["--checkpoint-every", "7"],
    );
    assert_eq!(checkpoint_episode(&dir) % 7, 0);
    resume(&dir);
    assert_same(
        &straight_maze(episodes),
        &dir,
        &["episodes.csv", "params.json"],
    );
}

/// The default cadence (by wall time) leaves a checkpoint that a killed run resumes from to
/// the same outputs: the run is killed some episodes after its first timed checkpoint, resumed
/// to a count past it, and compared with a run started with that count.
#[test]
fn maze_with_default_checkpoints_killed_and_resumed_matches() {
    let dir = scratch("sigkill-default");
    let mut child = skyrs()
        .args(["run", MAZE, "--quiet", "--episodes", "100000000", "--out"])
        .arg(&dir)
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let deadline = Instant::now() + Duration::from_secs(120);
    while !dir.join(CHECKPOINT_FILE).exists() {
        assert!(Instant::now() < deadline, "no timed checkpoint");
        assert!(child.try_wait().unwrap().is_none(), "the run ended");
        std::thread::sleep(Duration::from_millis(20));
    }
    let done = checkpoint_episode(&dir);
    while lines(&dir.join("episodes.csv")) < done as usize + 50 {
        std::thread::sleep(Duration::from_millis(1));
    }
    child.kill().unwrap();
    child.wait().unwrap();
    // Killed before the next timed checkpoint (5 s later).
    assert_eq!(checkpoint_episode(&dir), done);
    let total = done + 100;
    run_to_end(&[
        "run",
        "--resume",
        dir.to_str().unwrap(),
        "--quiet",
        "--episodes",
        &total.to_string(),
    ]);
    assert_same(
        &straight_maze(total),
        &dir,
        &["episodes.csv", "params.json"],
    );
}

#[test]
fn maze_interrupted_by_sigint_exits_130_and_resumes() {
    let (episodes, dir, out) = interrupted_maze(
        "sigint",
        |c| {
            let ok = Command::new("kill")
                .args(["-INT", &c.id().to_string()])
                .status()
                .unwrap();
            assert!(ok.success());
        },
        &[],
    );
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(130), "{stderr}");
    assert!(stderr.contains("--resume"), "{stderr}");
    let done = checkpoint_episode(&dir);
    assert!(done < episodes);
    // The run finished the episode in progress and checkpointed at that boundary: the log is
    // the header plus exactly the finished episodes.
    assert!(done >= 300, "checkpoint after {done} episodes");
    assert_eq!(lines(&dir.join("episodes.csv")) as u64, done + 1);
    resume(&dir);
    assert_same(
        &straight_maze(episodes),
        &dir,
        &["episodes.csv", "params.json"],
    );
}

/// The humanoid (scripted MANUAL gait over the walking task), short episodes.
#[test]
fn humanoid_killed_and_resumed_matches_a_straight_run() {
    let args = [
        "run",
        "agents/manual.agent",
        "--quiet",
        "--episodes",
        "4",
        "--set",
        "task.max_time=1",
        "--checkpoint-every",
        "1",
    ];
    let straight = scratch("humanoid-straight");
    let mut a = args.to_vec();
    a.extend(["--out", straight.to_str().unwrap()]);
    run_to_end(&a);

    let dir = scratch("humanoid-killed");
    let mut child = skyrs()
        .args(args)
        .arg("--out")
        .arg(&dir)
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let csv = dir.join("episodes.csv");
    while lines(&csv) < 3 && child.try_wait().unwrap().is_none() {
        std::thread::sleep(Duration::from_millis(2));
    }
    let _ = child.kill();
    child.wait().unwrap();
    if lines(&csv) < 5 {
        resume(&dir);
    }
    assert_same(
        &straight,
        &dir,
        &[
            "episodes.csv",
            "trajectory.csv",
            "com-trajectory.svg",
            "snapshots.svg",
        ],
    );
}
