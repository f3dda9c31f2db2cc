//! Learned parameters reused with `--load` and `--greedy`, and a `--load` file of the wrong
//! format refused.

use crate::helpers::{MAZE, read, run_to_end, scratch, skyrs, straight_maze};
use crate::refused::refused;

#[test]
fn learned_maze_parameters_walk_the_shortest_path_greedily() {
    let learned = straight_maze(3000);
    let dir = scratch("greedy");
    let params = learned.join("params.json");
    run_to_end(&[
        "run",
        MAZE,
        "--quiet",
        "--load",
        params.to_str().unwrap(),
        "--greedy",
        "--episodes",
        "3",
        "--out",
        dir.to_str().unwrap(),
    ]);
    let csv = String::from_utf8(read(&dir, "episodes.csv")).unwrap();
    let rows: Vec<&str> = csv.lines().skip(1).collect();
    assert_eq!(rows.len(), 3, "{csv}");
    for row in rows {
        // episode,return,steps,goal
        let f: Vec<&str> = row.split(',').collect();
        assert_eq!(
            (f[2], f[3]),
            ("15", "1"),
            "not the 15-step path to the goal: {csv}"
        );
    }
    // Greedy runs do not learn: the parameters come back unchanged.
    assert_eq!(read(&dir, "params.json"), read(&learned, "params.json"));
}

#[test]
fn load_rejects_a_file_of_the_wrong_format() {
    let dir = scratch("bad-load");
    let bad = dir.join("bad.json");
    std::fs::write(
        &bad,
        r#"{"format":"skyrs-params","version":99,"modules":{}}"#,
    )
    .unwrap();
    let stderr = refused(
        skyrs()
            .args(["run", MAZE, "--quiet", "--load"])
            .arg(&bad)
            .arg("--out")
            .arg(dir.join("run")),
    );
    assert!(stderr.contains("version 99"), "{stderr}");
}
