//! The maze tutorial's acceptance checks: it learns the 15-step shortest path for seeds 1..5
//! (mean steps of the last 20 default episodes ≤ 18) and a run is byte-for-byte reproducible.

use std::path::{Path, PathBuf};
use std::process::Command;

fn run(seed: u64, out: &Path) {
    let status = Command::new(env!("CARGO_BIN_EXE_skyrs"))
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .args([
            "run",
            "agents/tutorial/maze-ql.agent",
            "--quiet",
            "--seed",
            &seed.to_string(),
            "--out",
        ])
        .arg(out)
        .status()
        .unwrap();
    assert!(status.success());
}

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("skyrs-maze-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

#[test]
fn learns_the_shortest_path_for_seeds_1_to_5() {
    for seed in 1..=5 {
        let out = scratch(&format!("seed{seed}"));
        run(seed, &out);
        let csv = std::fs::read_to_string(out.join("episodes.csv")).unwrap();
        let mut lines = csv.lines();
        let header: Vec<&str> = lines.next().unwrap().split(',').collect();
        let steps_col = header.iter().position(|h| *h == "steps").unwrap();
        let steps: Vec<f64> = lines
            .map(|l| l.split(',').nth(steps_col).unwrap().parse().unwrap())
            .collect();
        assert_eq!(steps.len(), 150, "the agent's default is 150 episodes");
        let last20 = &steps[steps.len() - 20..];
        let mean = last20.iter().sum::<f64>() / 20.0;
        assert!(
            mean <= 18.0,
            "seed {seed}: mean steps of the last 20 episodes {mean} > 18"
        );
        assert!(last20.iter().all(|&s| s >= 15.0), "15 is the shortest path");
        std::fs::remove_dir_all(&out).unwrap();
    }
}

#[test]
fn the_same_seed_gives_byte_identical_outputs() {
    let (a, b) = (scratch("a"), scratch("b"));
    run(3, &a);
    run(3, &b);
    for file in ["episodes.csv", "params.json", "agent.resolved"] {
        assert_eq!(
            std::fs::read(a.join(file)).unwrap(),
            std::fs::read(b.join(file)).unwrap(),
            "{file} differs"
        );
    }
    let _ = std::fs::remove_dir_all(&a);
    let _ = std::fs::remove_dir_all(&b);
}
