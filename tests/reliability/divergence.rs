//! A diverging learner stops with a named error and a kept checkpoint.

use crate::helpers::{MAZE, checkpoint, checkpoint_episode, scratch, skyrs};

#[test]
fn injected_nan_stops_with_the_module_and_episode_named() {
    let dir = scratch("nan");
    let out = skyrs()
        .args([
            "run",
            MAZE,
            "--quiet",
            "--episodes",
            "100",
            "--set",
            "learner.inject_nan_at_episode=40",
            "--checkpoint-every",
            "1",
            "--out",
        ])
        .arg(&dir)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(
        stderr.contains("module `learner` diverged in episode 40"),
        "{stderr}"
    );
    assert!(stderr.contains("NaN"), "{stderr}");
    // The last good checkpoint (after episodes 0..=39) is kept; no NaN parameters are written.
    assert_eq!(checkpoint_episode(&dir), 40);
    assert!(!dir.join("params.json").exists());
    let kept = checkpoint(&dir);
    let q = kept.modules["learner"]["q"].as_array().unwrap();
    assert!(
        q.iter().all(serde_json::Value::is_f64),
        "a non-number in {q:?}"
    );
}
