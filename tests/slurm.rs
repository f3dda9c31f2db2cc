//! The cluster backend of `skyrs sweep` (docs/cluster.md).
//!
//! The first tests need no scheduler: they check the sbatch script, and run a manifest's entries
//! one by one with `--index` / `--index-from-env` the way any array scheduler would, then
//! `--collect`. The last one submits a real job array to a single-node Slurm on this machine
//! (`scripts/slurm-local.sh start`, done by `.ci/run`, which sets `SKYRS_SLURM_TEST=1`); without
//! that variable it says it is skipped and passes.
//!
//! Every comparison is byte for byte with the local backend's aggregate.csv and summary.csv for
//! the same 2-agent × 2-run maze sweep (also the one for a sweep extended to more episodes).

#[path = "support/refused.rs"]
mod refused;

use refused::refused;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::time::{Duration, Instant};

const RUNS: &str = "2";
const EPISODES: &str = "40";

fn skyrs() -> Command {
    Command::new(env!("CARGO_BIN_EXE_skyrs"))
}

fn run_ok(cmd: &mut Command) -> Output {
    let out = cmd.output().expect("start the command");
    assert!(
        out.status.success(),
        "{cmd:?} failed ({:?}):\n{}{}",
        out.status.code(),
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

/// A fresh folder for one test, with the two maze agents: the tutorial's, and a copy that
/// discounts more (gamma 0.8), so the two agents learn differently.
fn setup(test: &str) -> (PathBuf, Vec<PathBuf>) {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("slurm-{test}"));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let tutorial = Path::new(env!("CARGO_MANIFEST_DIR")).join("agents/tutorial/maze-ql.agent");
    let text = std::fs::read_to_string(&tutorial).unwrap();
    assert!(
        text.contains("gamma = 0.9"),
        "the tutorial maze agent changed; update this test"
    );
    let copy = dir.join("maze-ql-gamma08.agent");
    std::fs::write(&copy, text.replace("gamma = 0.9", "gamma = 0.8")).unwrap();
    (dir, vec![tutorial, copy])
}

fn sweep_args(cmd: &mut Command, agents: &[PathBuf], out: &Path) {
    cmd.arg("sweep")
        .args(agents)
        .args(["--runs", RUNS, "--episodes", EPISODES, "--out"])
        .arg(out);
}

/// The reference: the same sweep with the local backend.
fn local_sweep(dir: &Path, agents: &[PathBuf]) -> PathBuf {
    let out = dir.join("local");
    let mut cmd = skyrs();
    sweep_args(&mut cmd, agents, &out);
    run_ok(cmd.args(["-j", "2"]));
    out
}

fn assert_same_results(local: &Path, other: &Path) {
    for file in ["aggregate.csv", "summary.csv"] {
        let a = std::fs::read(local.join(file)).unwrap();
        let b = std::fs::read(other.join(file)).unwrap();
        assert!(a.len() > 100, "{file} of the local sweep is nearly empty");
        assert!(
            a == b,
            "{file} differs between {} and {}",
            local.display(),
            other.display()
        );
    }
    let summary = std::fs::read_to_string(local.join("summary.csv")).unwrap();
    let rows = summary.lines().filter(|l| l.contains(",2,")).count();
    assert!(
        rows >= 80,
        "summary.csv should have 2 agents × 40 episodes of 2 runs:\n{summary}"
    );
}

#[test]
fn dry_run_writes_a_self_contained_manifest_and_the_array_script() {
    let (dir, agents) = setup("dry-run");
    let out = dir.join("cluster");
    let mut cmd = skyrs();
    sweep_args(&mut cmd, &agents, &out);
    cmd.args([
        "--backend",
        "slurm",
        "--partition",
        "debug",
        "--max-parallel",
        "3",
        "--time",
        "0:10:00",
    ]);
    cmd.args(["--set", "maze.max_steps=500", "--dry-run"]);
    let printed = String::from_utf8(run_ok(&mut cmd).stdout).unwrap();
    let script = std::fs::read_to_string(out.join("sweep.sbatch")).unwrap();
    assert_eq!(printed, script, "--dry-run prints the script it wrote");
    for line in [
        "#SBATCH --array=0-3%3",
        "#SBATCH --partition=debug",
        "#SBATCH --time=0:10:00",
        "--index \"$SLURM_ARRAY_TASK_ID\"",
    ] {
        assert!(script.contains(line), "no `{line}` in\n{script}");
    }
    assert!(script.contains(&format!(
        "--manifest {}",
        out.join("manifest.tsv").display()
    )));
    let manifest = std::fs::read_to_string(out.join("manifest.tsv")).unwrap();
    let mut lines = manifest.lines();
    let header = lines.next().unwrap();
    assert!(header.starts_with("# skyrs-sweep {"), "{header}");
    assert!(
        header.contains("\"episodes\":40") && header.contains("maze.max_steps=500"),
        "{header}"
    );
    assert_eq!(lines.next(), Some("index\tagent\trun\tseed\tdir\tname"));
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split('\t').collect()).collect();
    assert_eq!(rows.len(), 4);
    for (i, row) in rows.iter().enumerate() {
        assert_eq!(row[0], i.to_string());
        assert!(
            Path::new(row[1]).is_absolute() && Path::new(row[4]).is_absolute(),
            "{row:?}"
        );
        assert_eq!(row[3], (1 + i % 2).to_string(), "run r has seed 1 + r");
    }
    assert!(!out.join("maze-ql").exists(), "a dry run runs nothing");
    // Nothing is finished yet: --collect says so and fails.
    let collected = skyrs()
        .arg("sweep")
        .arg("--collect")
        .arg(&out)
        .output()
        .unwrap();
    assert_eq!(collected.status.code(), Some(1));
    let stderr = String::from_utf8_lossy(&collected.stderr);
    assert!(stderr.contains("not finished: indices 0,1,2,3"), "{stderr}");
}

/// What any array scheduler does: one `--index` per task, in any order, each task knowing only
/// the manifest; a task run twice does nothing the second time.
#[test]
fn index_tasks_then_collect_match_the_local_backend() {
    let (dir, agents) = setup("index");
    let local = local_sweep(&dir, &agents);
    let out = dir.join("array");
    let mut cmd = skyrs();
    sweep_args(&mut cmd, &agents, &out);
    run_ok(cmd.args(["--backend", "slurm", "--dry-run"]));
    let manifest = out.join("manifest.tsv");
    // From another working directory, so nothing relative can leak in.
    for i in [3, 1] {
        run_ok(
            skyrs()
                .current_dir(&dir)
                .arg("sweep")
                .arg("--manifest")
                .arg(&manifest)
                .args(["--index", &i.to_string()]),
        );
    }
    let partial = skyrs()
        .arg("sweep")
        .arg("--collect")
        .arg(&out)
        .output()
        .unwrap();
    assert_eq!(partial.status.code(), Some(1), "two runs are missing");
    let stderr = String::from_utf8_lossy(&partial.stderr);
    assert!(
        stderr.contains("2 of 4 runs finished") && stderr.contains("indices 0,2"),
        "{stderr}"
    );
    // Kubernetes Indexed Jobs give the index in JOB_COMPLETION_INDEX.
    for i in [0, 2, 1] {
        let mut task = skyrs();
        task.current_dir(&dir)
            .env("JOB_COMPLETION_INDEX", i.to_string());
        task.arg("sweep")
            .arg("--manifest")
            .arg(&manifest)
            .args(["--index-from-env", "JOB_COMPLETION_INDEX"]);
        let stderr = String::from_utf8(run_ok(&mut task).stderr).unwrap();
        if i == 1 {
            assert!(stderr.contains("already done, skipped"), "{stderr}");
        }
    }
    run_ok(skyrs().arg("sweep").arg("--collect").arg(&out));
    assert_same_results(&local, &out);
    assert!(
        out.join("fig4-learning-curves.svg").is_file(),
        "--collect draws the figures"
    );
    // A bad index is refused.
    refused(
        skyrs()
            .arg("sweep")
            .arg("--manifest")
            .arg(&manifest)
            .args(["--index", "4"]),
    );
}

/// A failed run is reported as failed, and `--collect` fails.
#[test]
fn collect_reports_failed_runs() {
    let (dir, agents) = setup("failed");
    let out = dir.join("array");
    let mut cmd = skyrs();
    sweep_args(&mut cmd, &agents[..1], &out);
    run_ok(cmd.args(["--backend", "slurm", "--dry-run"]));
    // Break the agent after the sweep was set up.
    let manifest = out.join("manifest.tsv");
    let text = std::fs::read_to_string(&manifest).unwrap();
    std::fs::write(
        &manifest,
        text.replace(agents[0].to_str().unwrap(), "/nonexistent/maze.agent"),
    )
    .unwrap();
    let task = skyrs()
        .arg("sweep")
        .arg("--manifest")
        .arg(&manifest)
        .args(["--index", "0"])
        .output()
        .unwrap();
    assert_eq!(task.status.code(), Some(1));
    let collected = skyrs()
        .arg("sweep")
        .arg("--collect")
        .arg(&out)
        .output()
        .unwrap();
    assert_eq!(collected.status.code(), Some(1));
    let stderr = String::from_utf8_lossy(&collected.stderr);
    assert!(
        stderr.contains("index 0: maze-ql run 0") && stderr.contains("failed: exit"),
        "{stderr}"
    );
    assert!(
        stderr.contains("index 1: maze-ql run 1") && stderr.contains("missing"),
        "{stderr}"
    );
}

/// A sweep asked again with more episodes extends its finished runs from their checkpoints; the
/// result is the sweep that was started with the larger count, byte for byte.
#[test]
fn a_sweep_rerun_with_more_episodes_extends_its_runs() {
    let (dir, agents) = setup("extend");
    let local = local_sweep(&dir, &agents);
    let out = dir.join("extended");
    run_ok(
        skyrs()
            .arg("sweep")
            .args(&agents)
            .args(["--runs", RUNS, "--episodes", "15", "-j", "2", "--out"])
            .arg(&out),
    );
    let mut cmd = skyrs();
    sweep_args(&mut cmd, &agents, &out);
    let extended = run_ok(cmd.args(["-j", "2"]));
    let stderr = String::from_utf8_lossy(&extended.stderr);
    assert_eq!(
        stderr.matches("extended from 15 to 40 episodes").count(),
        4,
        "{stderr}"
    );
    assert_same_results(&local, &out);
    // Asked once more, nothing is left to do.
    let mut cmd = skyrs();
    sweep_args(&mut cmd, &agents, &out);
    let again = run_ok(&mut cmd);
    let stderr = String::from_utf8_lossy(&again.stderr);
    assert_eq!(
        stderr.matches("already done, skipped").count(),
        4,
        "{stderr}"
    );
}

/// A sweep started without `--episodes` ran each agent's own count (150 for the maze); asked
/// again with more, it extends those runs too.
#[test]
fn a_sweep_of_the_agents_own_count_extends_to_more_episodes() {
    let (dir, agents) = setup("extend-own");
    let out = dir.join("sweep");
    let sweep = |episodes: Option<&str>| {
        let mut cmd = skyrs();
        cmd.arg("sweep")
            .args(&agents)
            .args(["--runs", RUNS, "-j", "2", "--out"])
            .arg(&out);
        if let Some(e) = episodes {
            cmd.args(["--episodes", e]);
        }
        String::from_utf8_lossy(&run_ok(&mut cmd).stderr).into_owned()
    };
    sweep(None);
    let stderr = sweep(Some("160"));
    assert_eq!(
        stderr.matches("extended from 150 to 160 episodes").count(),
        4,
        "{stderr}"
    );
    for agent in ["maze-ql", "maze-ql-gamma08"] {
        for run in 0..2 {
            let csv = std::fs::read_to_string(out.join(format!("{agent}/run-{run}/episodes.csv")))
                .unwrap();
            assert_eq!(
                csv.lines().count(),
                161,
                "{agent} run {run}: header + 160 episodes"
            );
        }
    }
}

/// Two agents of one name would share their runs' folders: refused before anything runs.
#[test]
fn a_sweep_refuses_two_agents_of_one_name() {
    let (dir, agents) = setup("same-name");
    let other = dir.join("other");
    std::fs::create_dir_all(&other).unwrap();
    let twin = other.join("maze-ql.agent");
    std::fs::copy(&agents[0], &twin).unwrap();
    let out = dir.join("sweep");
    let stderr = refused(
        skyrs()
            .arg("sweep")
            .arg(&agents[0])
            .arg(&twin)
            .args(["--runs", "1", "--episodes", "2", "--out"])
            .arg(&out),
    );
    assert!(stderr.contains("are both named `maze-ql`"), "{stderr}");
    assert!(!out.join("maze-ql").exists(), "nothing ran");
}

fn command_text(program: &str, args: &[&str]) -> String {
    match Command::new(program).args(args).output() {
        Ok(o) => format!(
            "{}{}",
            String::from_utf8_lossy(&o.stdout),
            String::from_utf8_lossy(&o.stderr)
        ),
        Err(e) => format!("cannot run {program}: {e}"),
    }
}

/// The real thing: sbatch, a job array on a single-node Slurm, squeue until it is gone,
/// `--collect`, and the same bytes as the local backend.
#[test]
fn slurm_job_array_matches_the_local_backend() {
    if std::env::var("SKYRS_SLURM_TEST").as_deref() != Ok("1") {
        eprintln!(
            "skipped: set SKYRS_SLURM_TEST=1 after `scripts/slurm-local.sh start` (.ci/run does) to submit to Slurm"
        );
        return;
    }
    let (dir, agents) = setup("real");
    let local = local_sweep(&dir, &agents);
    let out = dir.join("slurm");
    let started = Instant::now();
    let mut cmd = skyrs();
    sweep_args(&mut cmd, &agents, &out);
    cmd.args(["--backend", "slurm", "--max-parallel", "2", "--time", "5"]);
    let job = String::from_utf8(run_ok(&mut cmd).stdout)
        .unwrap()
        .trim()
        .to_string();
    assert!(
        job.parse::<u64>().is_ok(),
        "sbatch --parsable printed `{job}`"
    );
    let deadline = Duration::from_secs(300);
    loop {
        let queue = Command::new("squeue")
            .args(["-h", "-j", &job, "-o", "%i %T"])
            .output()
            .expect("run squeue");
        let text = String::from_utf8_lossy(&queue.stdout).to_string();
        if queue.status.success() && text.trim().is_empty() {
            break;
        }
        if started.elapsed() > deadline {
            let _ = Command::new("scancel").arg(&job).status();
            panic!(
                "job array {job} not finished after {deadline:?}:\n{text}\n{}\n{}",
                command_text("sinfo", &[]),
                command_text("scontrol", &["show", "job", &job])
            );
        }
        std::thread::sleep(Duration::from_millis(500));
    }
    eprintln!(
        "job array {job} (4 tasks) finished in {:.1} s",
        started.elapsed().as_secs_f64()
    );
    // Each task ran where Slurm put it, and said so in its log.
    for i in 0..4 {
        let log =
            std::fs::read_to_string(out.join(format!("slurm/{job}_{i}.out"))).unwrap_or_default();
        assert!(
            log.contains(&format!("[{i}] ")) && log.contains(": done in"),
            "task {i} log:\n{log}"
        );
    }
    let collected = skyrs()
        .arg("sweep")
        .arg("--collect")
        .arg(&out)
        .output()
        .unwrap();
    assert!(
        collected.status.success(),
        "--collect failed:\n{}\n{}",
        String::from_utf8_lossy(&collected.stderr),
        command_text("scontrol", &["show", "job", &job])
    );
    assert_same_results(&local, &out);
}
