//! Plugins end to end: the example plugin's agent against its golden output, and every way a
//! `load` can fail (missing file, not a plugin, another API version, a duplicate type name, two
//! ports of one name, a module that panics, a module that misuses its `Context`) as a clear
//! one-line cause with exit code 1 or 2, never a crash.
//!
//! The plugin crates are workspace members; each test first builds them (once per test
//! process) with the profile and target folder of the `skyrs` binary under test, so that the
//! binary finds them next to itself.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::OnceLock;

const PLUGIN_CRATES: [&str; 6] = [
    "skyrs-tile-coding",
    "skyrs-fixture-not-a-plugin",
    "skyrs-fixture-wrong-abi",
    "skyrs-fixture-panicky",
    "skyrs-fixture-misuse",
    "skyrs-fixture-duplicate-ports",
];

fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn skyrs() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_skyrs"));
    c.current_dir(repo()).env_remove("SKYRS_PLUGIN_PATH");
    c
}

/// The folder the `skyrs` binary (and so every plugin built with it) is in.
fn bin_dir() -> PathBuf {
    Path::new(env!("CARGO_BIN_EXE_skyrs"))
        .parent()
        .unwrap()
        .to_path_buf()
}

/// Builds the plugin crates into the binary's folder, once.
fn build_plugins() {
    static BUILT: OnceLock<()> = OnceLock::new();
    BUILT.get_or_init(|| {
        let dir = bin_dir();
        let profile = match dir.file_name().unwrap().to_str().unwrap() {
            "debug" => "dev".to_string(),
            other => other.to_string(),
        };
        let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
        let mut cmd = Command::new(cargo);
        cmd.current_dir(repo())
            .args(["build", "--quiet", "--profile", &profile, "--target-dir"])
            .arg(dir.parent().unwrap());
        for c in PLUGIN_CRATES {
            cmd.args(["-p", c]);
        }
        let status = cmd.status().expect("cargo runs");
        assert!(status.success(), "building the plugin crates failed");
    });
}

fn plugin_file(crate_name: &str) -> PathBuf {
    bin_dir().join(format!(
        "{}{}{}",
        std::env::consts::DLL_PREFIX,
        crate_name.replace('-', "_"),
        std::env::consts::DLL_SUFFIX
    ))
}

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("skyrs-plugins-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// The process exited (no signal, no abort) with `code`, and the first line of stderr is
/// `error: ...` containing `cause`.
fn assert_failed(o: &Output, code: i32, cause: &str) {
    let err = stderr(o);
    assert_eq!(o.status.code(), Some(code), "stderr:\n{err}");
    let first = err.lines().next().unwrap_or("");
    assert!(first.starts_with("error: "), "first line: {first}\n{err}");
    assert!(
        first.contains(cause),
        "expected `{cause}` in the first line:\n{err}"
    );
}

/// A maze agent (the tutorial's, three episodes) that loads `load` and declares `extra`.
fn maze_agent(dir: &Path, load: &str, extra: &str) -> PathBuf {
    let text = format!(
        r#"load "{load}"

module LearningManager manager
module MazeTask maze
module TabularQ learner
module RewardAccumulator rewards
module EpisodeLogger log
{extra}
manager.config = {{ episodes = 3 }}
maze.config = {{
  map = ("1 1 1 1 1", "1 0 0 2 1", "1 1 1 1 1")
  start = (1, 1)
}}
learner.config = {{ states = 15  actions = 4 }}

connect manager.episode_start, maze.episode_start
connect manager.episode_start, learner.episode_start
connect manager.episode_start, rewards.reset
connect maze.end_of_episode, manager.end_of_episode
connect maze.state, learner.state
connect maze.reward, learner.reward
connect maze.end_of_episode, learner.end_of_episode
connect learner.action, maze.action
connect maze.reward, rewards.reward
connect manager.episode_end, log.episode_end
connect rewards.sum, log.return
connect rewards.count, log.steps
"#
    );
    let path = dir.join("agent.agent");
    std::fs::write(&path, text).unwrap();
    path
}

fn run(agent: &Path, out: &Path) -> Output {
    skyrs()
        .arg("run")
        .arg(agent)
        .args(["--seed", "1", "--quiet", "--out"])
        .arg(out)
        .output()
        .unwrap()
}

#[test]
fn the_example_plugin_agent_matches_its_golden_output() {
    build_plugins();
    let out = scratch("golden");
    let o = skyrs()
        .args(["run", "agents/examples/plugin-tile-coding.agent"])
        .args(["--seed", "1", "--episodes", "3", "--quiet", "--out"])
        .arg(out.join("run"))
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    let golden = repo().join("tests/golden/examples/plugin-tile-coding");
    for name in ["episodes.csv", "agent.resolved", "params.json"] {
        let expected = std::fs::read_to_string(golden.join(name))
            .unwrap_or_else(|e| panic!("{}: {e}", golden.join(name).display()));
        let actual = std::fs::read_to_string(out.join("run").join(name)).unwrap();
        assert_eq!(actual, expected, "{name} differs from its golden copy");
    }
    let episodes = std::fs::read_to_string(out.join("run/episodes.csv")).unwrap();
    assert_eq!(episodes.lines().count(), 4, "{episodes}");
    std::fs::remove_dir_all(&out).unwrap();
}

#[test]
fn a_missing_plugin_says_where_it_looked() {
    let dir = scratch("missing");
    let agent = maze_agent(&dir, "no_such_plugin", "");
    let o = run(&agent, &dir.join("run"));
    let name = format!(
        "{}no_such_plugin{}",
        std::env::consts::DLL_PREFIX,
        std::env::consts::DLL_SUFFIX
    );
    assert_failed(
        &o,
        2,
        &format!("plugin `no_such_plugin` not found (looked for `{name}`)"),
    );
    let err = stderr(&o);
    assert!(err.contains("agent.agent:1:1"), "{err}");
    assert!(
        err.contains(&format!("looked in: {}", dir.display())),
        "{err}"
    );
    assert!(!dir.join("run").exists(), "no run directory for bad input");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_library_that_is_not_a_plugin_is_refused() {
    build_plugins();
    let dir = scratch("not-a-plugin");
    let lib = plugin_file("skyrs-fixture-not-a-plugin");
    let agent = maze_agent(&dir, lib.to_str().unwrap(), "");
    let o = run(&agent, &dir.join("run"));
    assert_failed(
        &o,
        2,
        "is not a skyrs plugin: it has no `skyrs_plugin_api_version` symbol",
    );
    assert!(!dir.join("run").exists());
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_plugin_built_for_another_api_version_is_refused_naming_both_versions() {
    build_plugins();
    let dir = scratch("wrong-abi");
    let lib = plugin_file("skyrs-fixture-wrong-abi");
    let agent = maze_agent(&dir, lib.to_str().unwrap(), "");
    let o = run(&agent, &dir.join("run"));
    let v = skyrs_api::API_VERSION;
    assert_failed(
        &o,
        2,
        &format!(
            "was built with skyrs API version {}, but this skyrs has skyrs API version {v}",
            v + 1
        ),
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_panicking_plugin_module_fails_the_run_and_keeps_the_episodes_written_before() {
    build_plugins();
    let dir = scratch("panicky");
    let lib = plugin_file("skyrs-fixture-panicky");
    let agent = maze_agent(
        &dir,
        lib.to_str().unwrap(),
        "module PanicAfter bomb\nbomb.config = { episode = 2 }\nconnect manager.episode_start, bomb.episode_start\n",
    );
    let out = dir.join("run");
    let o = run(&agent, &out);
    assert_failed(
        &o,
        1,
        "module `bomb` failed in `episode_start`: plugin module type `PanicAfter` panicked at ",
    );
    let err = stderr(&o);
    assert!(
        err.lines()
            .next()
            .unwrap()
            .ends_with(": episode 2 is one too many (in slot `episode_start`)"),
        "{err}"
    );
    assert!(!err.contains("thread 'main' panicked"), "{err}");
    let episodes = std::fs::read_to_string(out.join("episodes.csv")).unwrap();
    let lines: Vec<&str> = episodes.lines().collect();
    assert_eq!(lines.len(), 3, "header and episodes 0 and 1:\n{episodes}");
    assert!(
        lines[1].starts_with("0,") && lines[2].starts_with("1,"),
        "{episodes}"
    );
    assert!(out.join("agent.resolved").is_file());
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Every way the `Misuse` fixture misuses its `Context`, and what the run error must say after
/// `module `bad` failed in `episode_start`: `.
const MISTAKES: [(&str, &str); 18] = [
    (
        "emit-1000",
        "`emit` on port 1000, but the module has 5 ports (0 to 4)",
    ),
    (
        "publish-past-own-ports",
        "`publish` on port 5, but the module has 5 ports (0 to 4)",
    ),
    (
        "published-mut-1000",
        "`published_mut` on port 1000, but the module has 5 ports (0 to 4)",
    ),
    (
        "input-1000",
        "`input` on port 1000, but the module has 5 ports (0 to 4)",
    ),
    (
        "connections-1000",
        "`connections` on port 1000, but the module has 5 ports (0 to 4)",
    ),
    (
        "call-1000",
        "`call` on port 1000, but the module has 5 ports (0 to 4)",
    ),
    (
        "emit-on-slot",
        "`emit` on port 0 (`episode_start`), which is a slot; `emit` takes a signal",
    ),
    (
        "publish-on-signal",
        "`publish` on port 1 (`tick`), which is a signal; `publish` takes an out",
    ),
    (
        "input-on-out",
        "`input` on port 2 (`features`), which is an out; `input` takes an in",
    ),
    (
        "call-on-in",
        "`call` on port 3 (`level`), which is an in; `call` takes a fn-in",
    ),
    (
        "real-on-vector",
        "`publish` of `f64` on out `features`, which carries `Vec<f64>`",
    ),
    (
        "vector-on-real",
        "`emit` of `Vec<f64>` on signal `tick`, which carries `f64`",
    ),
    (
        "call-with-real",
        "`call` with a `f64` argument on fn-in `feature_fn`, which takes `Vec<f64>`",
    ),
    (
        "emit-scalar-1000",
        "`emit` on port 1000, but the module has 5 ports (0 to 4)",
    ),
    (
        "emit-scalar-on-slot",
        "`emit` on port 0 (`episode_start`), which is a slot; `emit` takes a signal",
    ),
    (
        "publish-scalar-past-own-ports",
        "`publish` on port 5, but the module has 5 ports (0 to 4)",
    ),
    (
        "int-on-real-signal",
        "`emit` of `i64` on signal `tick`, which carries `f64`",
    ),
    (
        "real-on-vector-scalar",
        "`publish` of `f64` on out `features`, which carries `Vec<f64>`",
    ),
];

#[test]
fn a_plugin_module_that_misuses_its_context_fails_the_run_cleanly() {
    build_plugins();
    let lib = plugin_file("skyrs-fixture-misuse");
    for (mistake, says) in MISTAKES {
        let dir = scratch(&format!("misuse-{mistake}"));
        let agent = maze_agent(
            &dir,
            lib.to_str().unwrap(),
            &format!(
                "module Misuse bad\nbad.config = {{ mistake = \"{mistake}\" }}\nconnect manager.episode_start, bad.episode_start\n"
            ),
        );
        let out = dir.join("run");
        let o = run(&agent, &out);
        // Not 134 (abort: a host panic unwinding into the plugin), not 101 (a host panic).
        assert_failed(
            &o,
            1,
            &format!("module `bad` failed in `episode_start`: {says}"),
        );
        let err = stderr(&o);
        assert!(!err.contains("panicked"), "{mistake}: {err}");
        // Episode 0 ran before the mistake (at the start of episode 1) and was logged.
        let episodes = std::fs::read_to_string(out.join("episodes.csv")).unwrap();
        assert_eq!(episodes.lines().count(), 2, "{mistake}:\n{episodes}");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}

#[test]
fn a_plugin_type_with_two_ports_of_one_name_is_refused_at_the_load() {
    build_plugins();
    let dir = scratch("duplicate-ports");
    let lib = plugin_file("skyrs-fixture-duplicate-ports");
    let agent = maze_agent(&dir, lib.to_str().unwrap(), "");
    let o = skyrs().arg("check").arg(&agent).output().unwrap();
    assert_failed(
        &o,
        2,
        "is refused: module type `Twice` declares two slot ports named `reward` (ports 0 and 2)",
    );
    let err = stderr(&o);
    assert!(err.contains("agent.agent:1:1"), "{err}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn load_searches_the_folders_above_an_agent_given_by_its_bare_file_name() {
    build_plugins();
    // A cargo project with its plugin in target/debug and the agent in a subfolder, run from
    // that subfolder as `skyrs check agent.agent`: the agent's folder is the empty path.
    let project = scratch("bare-name");
    let target = project.join("target/debug");
    std::fs::create_dir_all(&target).unwrap();
    // A name found nowhere else (not next to the skyrs binary).
    let file = format!(
        "{}project_tiles{}",
        std::env::consts::DLL_PREFIX,
        std::env::consts::DLL_SUFFIX
    );
    std::fs::copy(plugin_file("skyrs-tile-coding"), target.join(&file)).unwrap();
    let agents = project.join("agents");
    std::fs::create_dir_all(&agents).unwrap();
    maze_agent(&agents, "project_tiles", "");
    let o = skyrs()
        .current_dir(&agents)
        .args(["check", "agent.agent"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    std::fs::remove_dir_all(&project).unwrap();
}

#[test]
fn a_plugin_type_name_that_is_taken_is_refused_and_loading_a_file_twice_is_harmless() {
    build_plugins();
    let dir = scratch("duplicate");
    let original = plugin_file("skyrs-tile-coding");
    // The same file twice: one load.
    let agent = maze_agent(
        &dir,
        original.to_str().unwrap(),
        &format!("load \"{}\"\n", original.display()),
    );
    let o = skyrs().arg("check").arg(&agent).output().unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    // A copy of it: its `TileCoding` clashes with the first one's.
    let copy = dir.join(format!(
        "{}copy{}",
        std::env::consts::DLL_PREFIX,
        std::env::consts::DLL_SUFFIX
    ));
    std::fs::copy(&original, &copy).unwrap();
    let agent = maze_agent(&dir, original.to_str().unwrap(), "load \"copy\"\n");
    let o = skyrs().arg("check").arg(&agent).output().unwrap();
    assert_failed(&o, 2, "registers module type `TileCoding`, which plugin `");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn skyrs_modules_lists_a_plugins_types_with_ports_and_config() {
    build_plugins();
    let o = skyrs()
        .args(["modules", "--plugin", "skyrs_tile_coding"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(text.starts_with("TileCoding\n"), "{text}");
    for needle in [
        "slot    state",
        "fn-out  features",
        "Vec<f64> -> Vec<f64>",
        "tilings",
        "= 8",
    ] {
        assert!(text.contains(needle), "`{needle}` missing in:\n{text}");
    }
    assert!(
        !text.contains("TabularQ"),
        "only the plugin's types:\n{text}"
    );
    let path = plugin_file("skyrs-tile-coding");
    let o = skyrs()
        .args(["modules", "TileCoding", "--plugin"])
        .arg(&path)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    let o = skyrs()
        .args(["modules", "--plugin", "nowhere/libnothing.so"])
        .output()
        .unwrap();
    assert_failed(&o, 2, "plugin `nowhere/libnothing.so` not found");
}
