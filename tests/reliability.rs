//! Reliability (docs/reliability.md): a killed or interrupted run resumes to byte-identical
//! outputs, learned parameters are reused with `--load` and `--greedy`, a diverging learner stops
//! with a named error and a kept checkpoint, no mutated agent text crashes the loader, and a run
//! of zero episodes ends cleanly.

#[path = "support/agent_fuzz.rs"]
mod agent_fuzz;
#[path = "support/checkpoint_fuzz.rs"]
mod checkpoint_fuzz;
#[path = "support/refused.rs"]
mod refused;

use agent_fuzz::{Generator, Mutator, Verdict, check_agent_text, check_agent_text_with};
use refused::refused;
use skyrs_framework::runtime::{CHECKPOINT_FILE, Checkpoint};
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::sync::{Mutex, OnceLock};
use std::time::{Duration, Instant};

const MAZE: &str = "agents/tutorial/maze-ql.agent";

fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// A fresh scratch folder for one test.
fn scratch(name: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR"))
        .join("reliability")
        .join(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn skyrs() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_skyrs"));
    c.current_dir(repo());
    c
}

fn run_to_end(args: &[&str]) -> Output {
    let out = skyrs().args(args).output().unwrap();
    assert!(
        out.status.success(),
        "skyrs {args:?} failed: {:?}\n{}",
        out.status.code(),
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

fn read(dir: &Path, name: &str) -> Vec<u8> {
    std::fs::read(dir.join(name))
        .unwrap_or_else(|e| panic!("cannot read {}: {e}", dir.join(name).display()))
}

fn lines(path: &Path) -> usize {
    std::fs::read(path).map_or(0, |b| b.iter().filter(|&&c| c == b'\n').count())
}

/// Byte-for-byte equality of the named files, with the first differing line on failure.
fn assert_same(expected: &Path, actual: &Path, files: &[&str]) {
    for f in files {
        let (e, a) = (read(expected, f), read(actual, f));
        if e != a {
            let (e, a) = (String::from_utf8_lossy(&e), String::from_utf8_lossy(&a));
            let at = e.lines().zip(a.lines()).position(|(x, y)| x != y);
            panic!(
                "{f} differs ({} vs {} lines); first difference at line {:?}:\n  straight: {:?}\n  resumed:  {:?}",
                e.lines().count(),
                a.lines().count(),
                at.map(|i| i + 1),
                at.and_then(|i| e.lines().nth(i)),
                at.and_then(|i| a.lines().nth(i)),
            );
        }
    }
}

/// The uninterrupted maze run of `episodes` episodes, done once per count and shared by the
/// tests (checkpointing rarely: checkpoints must not change any output, which this also checks).
fn straight_maze(episodes: u64) -> PathBuf {
    static RUNS: OnceLock<Mutex<HashMap<u64, PathBuf>>> = OnceLock::new();
    let runs = RUNS.get_or_init(Default::default);
    let mut runs = runs.lock().unwrap();
    runs.entry(episodes)
        .or_insert_with(|| {
            let dir = scratch(&format!("straight-{episodes}"));
            let n = episodes.to_string();
            run_to_end(&[
                "run",
                MAZE,
                "--quiet",
                "--episodes",
                &n,
                "--checkpoint-every",
                "1000000",
                "--out",
                dir.to_str().unwrap(),
            ]);
            dir
        })
        .clone()
}

/// Starts a maze run and returns it once `episodes.csv` has `lines` lines, or `None` if the run
/// ended before that (a machine so fast that the run is over before it can be stopped).
fn start_maze_until(dir: &Path, episodes: u64, at_lines: usize, extra: &[&str]) -> Option<Child> {
    let n = episodes.to_string();
    let mut child = skyrs()
        .args(["run", MAZE, "--quiet", "--episodes", &n, "--out"])
        .arg(dir)
        .args(extra)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let deadline = Instant::now() + Duration::from_secs(120);
    let csv = dir.join("episodes.csv");
    loop {
        if lines(&csv) >= at_lines {
            return Some(child);
        }
        if child.try_wait().unwrap().is_some() {
            return None;
        }
        assert!(Instant::now() < deadline, "the run made no progress");
        std::thread::sleep(Duration::from_millis(1));
    }
}

/// Runs `stop` on a maze run once it is under way; retries with longer runs if the run ended
/// first. Returns the run's episode count and its output after `stop`.
fn interrupted_maze(
    name: &str,
    stop: impl Fn(&mut Child),
    extra: &[&str],
) -> (u64, PathBuf, Output) {
    for episodes in [3000, 12_000, 48_000] {
        let dir = scratch(name);
        let Some(mut child) = start_maze_until(&dir, episodes, 300, extra) else {
            continue;
        };
        stop(&mut child);
        let out = child.wait_with_output().unwrap();
        let done = lines(&dir.join("episodes.csv"));
        if done > episodes as usize {
            continue; // it finished anyway
        }
        return (episodes, dir, out);
    }
    panic!("every maze run finished before it could be stopped");
}

fn resume(dir: &Path) -> Output {
    run_to_end(&["run", "--resume", dir.to_str().unwrap(), "--quiet"])
}

fn checkpoint(dir: &Path) -> Checkpoint {
    Checkpoint::read_dir(dir).unwrap_or_else(|e| panic!("{e}"))
}

fn checkpoint_episode(dir: &Path) -> u64 {
    checkpoint(dir).episode
}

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

/// A finished maze run of `episodes` in `dir` (a fresh scratch folder named `name`).
fn finished_maze(name: &str, episodes: u64) -> PathBuf {
    let dir = scratch(name);
    run_to_end(&[
        "run",
        MAZE,
        "--quiet",
        "--episodes",
        &episodes.to_string(),
        "--out",
        dir.to_str().unwrap(),
    ]);
    dir
}

/// Rewrites the checkpoint of `dir` with `edit` applied to it (a valid file, checksum and all:
/// the damage is in the content).
fn edit_checkpoint(dir: &Path, edit: impl FnOnce(&mut Checkpoint)) {
    let mut c = checkpoint(dir);
    edit(&mut c);
    std::fs::write(dir.join(CHECKPOINT_FILE), c.to_bytes()).unwrap();
}

/// `--resume` of `dir` is refused (exit 2) with a message naming `module`, and leaves every
/// file of the run as it was.
fn resume_refused(dir: &Path, module: &str, field: &str) -> String {
    let before: Vec<(String, Vec<u8>)> = ["episodes.csv", "run.json", "params.json"]
        .iter()
        .map(|f| (f.to_string(), read(dir, f)))
        .collect();
    let stderr =
        refused(
            skyrs()
                .args(["run", "--resume"])
                .arg(dir)
                .args(["--quiet", "--episodes", "80"]),
        );
    assert!(stderr.contains(&format!("module `{module}`")), "{stderr}");
    assert!(stderr.contains(field), "{stderr}");
    for (f, bytes) in before {
        assert_eq!(read(dir, &f), bytes, "{f} changed");
    }
    stderr
}

#[test]
fn a_checkpointed_table_shorter_than_the_agents_is_refused() {
    let dir = finished_maze("ckp-short", 40);
    edit_checkpoint(&dir, |c| {
        let q = c.modules.get_mut("learner").unwrap()["q"]
            .as_array_mut()
            .unwrap();
        q.truncate(100);
    });
    let e = resume_refused(&dir, "learner", "`q` has 100 entries");
    assert!(e.contains("320"), "{e}");
}

#[test]
fn a_checkpointed_table_longer_than_the_agents_is_refused() {
    let dir = finished_maze("ckp-long", 40);
    edit_checkpoint(&dir, |c| {
        let q = c.modules.get_mut("learner").unwrap()["q"]
            .as_array_mut()
            .unwrap();
        q.push(0.5.into());
    });
    resume_refused(&dir, "learner", "`q` has 321 entries");
}

#[test]
fn a_negative_logger_offset_is_refused_and_the_log_kept() {
    let dir = finished_maze("ckp-negative", 40);
    edit_checkpoint(&dir, |c| {
        c.modules.get_mut("log").unwrap()["bytes"] = (-5).into();
    });
    resume_refused(&dir, "log", "`bytes` is -5");
    assert_eq!(lines(&dir.join("episodes.csv")), 41);
}

#[test]
fn a_checkpoint_with_flipped_bytes_is_refused_as_damaged_not_missing() {
    let dir = finished_maze("ckp-flipped", 40);
    let path = dir.join(CHECKPOINT_FILE);
    let mut bytes = std::fs::read(&path).unwrap();
    let n = bytes.len();
    for i in [n / 3, n / 2, n - 2] {
        bytes[i] ^= 0x5a;
    }
    std::fs::write(&path, &bytes).unwrap();
    let stderr = refused(skyrs().args(["run", "--resume"]).arg(&dir).arg("--quiet"));
    assert!(
        stderr.contains("damaged") && stderr.contains("checksum"),
        "{stderr}"
    );
    assert!(!stderr.contains("no checkpoint"), "{stderr}");
    // A checkpoint of some other kind is refused too, not taken for a missing one.
    std::fs::write(&path, b"{\"format\":\"skyrs-checkpoint\"}").unwrap();
    let stderr = refused(skyrs().args(["run", "--resume"]).arg(&dir).arg("--quiet"));
    assert!(stderr.contains("not a `skyrs-checkpoint` file"), "{stderr}");
    assert_eq!(lines(&dir.join("episodes.csv")), 41);
}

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

#[test]
fn resume_without_a_checkpoint_is_refused_plainly() {
    let dir = scratch("no-checkpoint");
    let stderr = refused(skyrs().args(["run", "--resume"]).arg(&dir));
    assert!(stderr.contains("run.json"), "{stderr}");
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

/// Every agent file and bad-input case, read once.
fn corpus() -> Vec<(PathBuf, String)> {
    fn walk(dir: &Path, out: &mut Vec<PathBuf>) {
        let mut entries: Vec<PathBuf> = std::fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().path())
            .collect();
        entries.sort();
        for p in entries {
            if p.is_dir() {
                walk(&p, out);
            } else if p.extension().is_some_and(|e| e == "agent" || e == "inc") {
                out.push(p);
            }
        }
    }
    let root = repo();
    let mut files = Vec::new();
    walk(&root.join("agents"), &mut files);
    walk(&root.join("tests/cases"), &mut files);
    files
        .into_iter()
        .map(|p| {
            let text = std::fs::read_to_string(&p).unwrap();
            (p, text)
        })
        .collect()
}

/// Mutates the corpus `rounds` times (or until `until`) from `seed`, checking every text.
/// Returns (mutations, loaded, rejected) and the failures, at most five texts per kind.
fn mutation_rounds(
    seed: u64,
    rounds: usize,
    until: Option<Instant>,
) -> (usize, usize, usize, Vec<String>) {
    let corpus = corpus();
    assert!(corpus.len() > 20, "corpus too small: {}", corpus.len());
    let search = repo().join("agents");
    let mut m = Mutator::new(seed);
    let (mut loaded, mut rejected, mut done) = (0, 0, 0);
    let mut kinds: HashMap<String, usize> = HashMap::new();
    let mut failures = Vec::new();
    while done < rounds && until.is_none_or(|t| Instant::now() < t) {
        let (path, text) = &corpus[m.below(corpus.len())];
        let donor = &corpus[m.below(corpus.len())].1;
        let mutated = m.mutate(text, donor);
        match check_agent_text(path, &mutated, &search) {
            Ok(Verdict::Loaded) => loaded += 1,
            Ok(Verdict::Rejected) => rejected += 1,
            Err(why) => {
                // The first 60 characters of the message stand for the bug.
                let kind: String = why.chars().take(60).collect();
                let seen = kinds.entry(kind).or_default();
                *seen += 1;
                if *seen <= 5 {
                    failures.push(format!(
                        "mutation {done} of {}: {why}\n--- text ---\n{mutated}\n------------",
                        path.display()
                    ));
                }
            }
        }
        done += 1;
    }
    (done, loaded, rejected, failures)
}

#[test]
fn the_unmutated_corpus_loads_or_is_rejected_with_a_span() {
    let search = repo().join("agents");
    for (path, text) in corpus() {
        if let Err(why) = check_agent_text(&path, &text, &search) {
            panic!("{}: {why}", path.display());
        }
    }
}

#[test]
fn thousands_of_mutated_agents_never_crash_the_loader() {
    let (done, loaded, rejected, failures) = mutation_rounds(0x5eed_0007, 5000, None);
    eprintln!("{done} mutations: {loaded} loaded, {rejected} rejected with a diagnostic");
    assert!(
        failures.is_empty(),
        "{} mutated agent(s) broke the loader:\n\n{}",
        failures.len(),
        failures.join("\n\n")
    );
    assert!(
        rejected > done / 4,
        "mutations too tame: {rejected} of {done} rejected"
    );
}

/// Loads `rounds` generated agents (or until `until`) from `seed`; as `mutation_rounds`.
fn generated_rounds(
    seed: u64,
    rounds: usize,
    until: Option<Instant>,
) -> (usize, usize, usize, Vec<String>) {
    let search = repo().join("agents");
    let path = search.join("generated.agent");
    let mut g = Generator::new(seed);
    let (mut loaded, mut rejected, mut done) = (0, 0, 0);
    let mut failures = Vec::new();
    while done < rounds && until.is_none_or(|t| Instant::now() < t) {
        let (text, sets) = g.agent();
        match check_agent_text_with(&path, &text, &search, &sets) {
            Ok(Verdict::Loaded) => loaded += 1,
            Ok(Verdict::Rejected) => rejected += 1,
            Err(why) if failures.len() < 5 => {
                let shown: String = text.chars().take(4000).collect();
                failures.push(format!(
                    "generated agent {done} (seed {seed}): {why}\n--set {sets:?}\n--- text ---\n{shown}\n------------"
                ));
            }
            Err(_) => {}
        }
        done += 1;
    }
    (done, loaded, rejected, failures)
}

/// Resumes the maze from `rounds` damaged checkpoints (or until `until`) from `seed`.
/// Returns (rounds, accepted, refused) and the panics.
fn checkpoint_rounds(
    seed: u64,
    rounds: usize,
    until: Option<Instant>,
) -> (usize, usize, usize, Vec<String>) {
    let dir = scratch(&format!("checkpoint-fuzz-{seed}"));
    let base = checkpoint_fuzz::Seed::new(&dir.join("seed"));
    let mut m = Mutator::new(seed);
    let (mut accepted, mut refused, mut done) = (0, 0, 0);
    let mut failures = Vec::new();
    while done < rounds && until.is_none_or(|t| Instant::now() < t) {
        match checkpoint_fuzz::one_round(&base, &mut m, &dir.join("run")) {
            Ok(true) => accepted += 1,
            Ok(false) => refused += 1,
            Err(why) if failures.len() < 5 => failures.push(format!(
                "damaged checkpoint {done} (seed {seed}): panicked: {why}"
            )),
            Err(_) => {}
        }
        done += 1;
    }
    (done, accepted, refused, failures)
}

/// The structure-aware generator: agents with nesting, composite chains, sizes and `--set`
/// texts drawn on both sides of the loader's limits.
#[test]
fn generated_agents_never_crash_the_loader() {
    let (done, loaded, rejected, failures) = generated_rounds(0x6e4e_0001, 1500, None);
    eprintln!("{done} generated agents: {loaded} loaded, {rejected} rejected with a diagnostic");
    assert!(failures.is_empty(), "{}", failures.join("\n\n"));
    assert!(
        rejected > done / 2,
        "generator too tame: {rejected} of {done} rejected"
    );
    assert!(
        loaded > done / 20,
        "generator too wild: {loaded} of {done} loaded"
    );
}

#[test]
fn damaged_checkpoints_are_refused_or_resumed_never_a_panic() {
    let (done, accepted, refused, failures) = checkpoint_rounds(0xc4e6_0001, 300, None);
    eprintln!("{done} damaged checkpoints: {accepted} resumed, {refused} refused");
    assert!(failures.is_empty(), "{}", failures.join("\n\n"));
    assert!(
        refused > done / 3,
        "damage too tame: {refused} of {done} refused"
    );
}

/// The stable-Rust fuzz driver: the mutation test's body, the generator's and the damaged
/// checkpoints' in turn, in a loop, for long runs:
///
///     SKYRS_FUZZ_SECS=600 SKYRS_FUZZ_SEED=1 cargo test --release --test reliability -- --ignored --nocapture fuzz_for_a_while
#[test]
#[ignore = "long: run on purpose with SKYRS_FUZZ_SECS"]
fn fuzz_for_a_while() {
    let secs: u64 = std::env::var("SKYRS_FUZZ_SECS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(60);
    let seed: u64 = std::env::var("SKYRS_FUZZ_SEED")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(1);
    let start = Instant::now();
    let end = start + Duration::from_secs(secs);
    let mut totals = [(0, 0, 0); 3];
    let mut failures = Vec::new();
    let mut batch = 0u64;
    while Instant::now() < end && failures.is_empty() {
        let s = seed.wrapping_mul(1_000_003).wrapping_add(batch);
        let kind = (batch % 3) as usize;
        let (done, a, b, f) = match kind {
            0 => mutation_rounds(s, 2000, Some(end)),
            1 => generated_rounds(s, 500, Some(end)),
            _ => checkpoint_rounds(s, 100, Some(end)),
        };
        totals[kind].0 += done;
        totals[kind].1 += a;
        totals[kind].2 += b;
        failures.extend(f);
        batch += 1;
    }
    let [m, g, c] = totals;
    eprintln!(
        "fuzz: {:.0} s (seed {seed}): {} mutated agents ({} loaded, {} rejected), {} generated agents ({} loaded, {} rejected), {} damaged checkpoints ({} resumed, {} refused); {} failing",
        start.elapsed().as_secs_f64(),
        m.0,
        m.1,
        m.2,
        g.0,
        g.1,
        g.2,
        c.0,
        c.1,
        c.2,
        failures.len()
    );
    assert!(failures.is_empty(), "{}", failures.join("\n\n"));
}
