//! An interrupted sweep exits 130 and, run again, continues to the uninterrupted sweep's
//! aggregate.

use crate::helpers::{MAZE, assert_same, lines, scratch, skyrs};
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

fn sweep_maze(out: &Path, episodes: u64) -> Command {
    let mut c = skyrs();
    c.args(["sweep", MAZE, "--runs", "2", "-j", "2", "--episodes"])
        .arg(episodes.to_string())
        .arg("--out")
        .arg(out);
    c
}

/// Ctrl-C on a sweep: it tells each running run once, each writes its checkpoint, no run is
/// marked failed, the sweep exits 130 saying how to continue, and continuing gives the
/// uninterrupted sweep's aggregate byte for byte.
#[test]
fn sweep_interrupted_by_sigint_exits_130_and_continues() {
    for episodes in [3000, 12_000, 48_000] {
        let dir = scratch("sweep-sigint");
        let out = dir.join("sweep");
        let mut sweep = sweep_maze(&out, episodes)
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        let csvs = [0, 1].map(|r| out.join(format!("maze-ql/run-{r}/episodes.csv")));
        let deadline = Instant::now() + Duration::from_secs(120);
        while csvs.iter().any(|c| lines(c) < 300) && sweep.try_wait().unwrap().is_none() {
            assert!(Instant::now() < deadline, "the sweep made no progress");
            std::thread::sleep(Duration::from_millis(1));
        }
        let ok = Command::new("kill")
            .args(["-INT", &sweep.id().to_string()])
            .status()
            .unwrap();
        assert!(ok.success());
        let result = sweep.wait_with_output().unwrap();
        if result.status.success() {
            continue; // both runs ended before the signal: try longer ones
        }
        let stderr = String::from_utf8_lossy(&result.stderr);
        assert_eq!(result.status.code(), Some(130), "{stderr}");
        assert!(
            stderr.contains("sweep interrupted") && stderr.contains("run the same command again"),
            "{stderr}"
        );
        assert!(!stderr.contains("FAILED"), "{stderr}");
        for r in 0..2 {
            let run = out.join(format!("maze-ql/run-{r}"));
            assert!(!run.join("failed").exists(), "run {r} marked failed");
            let log = std::fs::read_to_string(run.join("stderr.log")).unwrap();
            assert!(
                !log.contains("interrupted again"),
                "run {r} got two signals: {log}"
            );
        }
        let again = sweep_maze(&out, episodes).output().unwrap();
        assert!(
            again.status.success(),
            "{}",
            String::from_utf8_lossy(&again.stderr)
        );
        let straight = dir.join("straight");
        let reference = sweep_maze(&straight, episodes).output().unwrap();
        assert!(reference.status.success());
        assert_same(&straight, &out, &["aggregate.csv", "summary.csv"]);
        return;
    }
    panic!("every sweep finished before it could be interrupted");
}
