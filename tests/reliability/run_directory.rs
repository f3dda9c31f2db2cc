//! One run per run directory: a second run beside a live one, or one of other options after it,
//! is refused.

use crate::helpers::{MAZE, assert_same, lines, scratch, skyrs, start_maze_until, straight_maze};
use crate::refused::refused;

/// Two runs on one `--out`: the second is refused while the first lives, and the first's
/// outputs are those of a run alone.
#[test]
fn a_second_run_on_the_same_directory_is_refused() {
    for episodes in [3000, 12_000, 48_000] {
        let dir = scratch("two-runs");
        let Some(first) = start_maze_until(&dir, episodes, 50, &[]) else {
            continue;
        };
        let stderr = refused(
            skyrs()
                .args([
                    "run",
                    MAZE,
                    "--quiet",
                    "--episodes",
                    "20",
                    "--seed",
                    "2",
                    "--out",
                ])
                .arg(&dir),
        );
        assert!(stderr.contains("another run is using"), "{stderr}");
        // Not even a resume of the same directory may run beside it.
        let stderr = refused(skyrs().args(["run", "--quiet", "--resume"]).arg(&dir));
        assert!(stderr.contains("another run is using"), "{stderr}");
        let out = first.wait_with_output().unwrap();
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        if lines(&dir.join("episodes.csv")) < 60 {
            continue; // the first run ended before the second was tried: try a longer one
        }
        assert_same(
            &straight_maze(episodes),
            &dir,
            &["episodes.csv", "params.json", "agent.resolved"],
        );
        // Once it has ended, a run of other options is still refused: the directory holds the
        // first run, which only `--resume` may continue.
        let stderr = refused(
            skyrs()
                .args([
                    "run",
                    MAZE,
                    "--quiet",
                    "--episodes",
                    "20",
                    "--seed",
                    "2",
                    "--out",
                ])
                .arg(&dir),
        );
        assert!(
            stderr.contains("holds another run") && stderr.contains("seed"),
            "{stderr}"
        );
        assert!(stderr.contains("--resume"), "{stderr}");
        return;
    }
    panic!("every first run finished before the second could be started");
}
