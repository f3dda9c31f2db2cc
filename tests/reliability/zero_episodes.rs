//! A run of zero episodes ends cleanly.

use crate::helpers::{read, run_to_end, scratch};

#[test]
fn a_run_of_zero_episodes_says_so_and_draws_nothing() {
    let out = scratch("zero-episodes");
    let dir = out.to_str().unwrap();
    let output = run_to_end(&[
        "run",
        "agents/tutorial/maze-ql.agent",
        "--episodes",
        "0",
        "--out",
        dir,
    ]);
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(stderr.contains("finished: no episode ended"), "{stderr}");
    assert!(
        !stderr.contains("NaN") && !stderr.contains("warning"),
        "{stderr}"
    );
    // Its columns are known once the first episode has ended, so not even a header.
    let csv = read(&out, "episodes.csv");
    assert!(
        csv.is_empty(),
        "no episode rows: {}",
        String::from_utf8_lossy(&csv)
    );
    assert!(!out.join("learning-curve.svg").exists());
}
