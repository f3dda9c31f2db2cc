//! What a new user meets first, on the command line: `--set` on an inner module of a composite,
//! the hint of a missing include, the learning curve of a renamed log, the warning of an agent
//! with two managers, and the legend of `skyrs graph`.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn skyrs(dir: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_skyrs"))
        .current_dir(dir)
        .args(args)
        .output()
        .unwrap()
}

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("skyrs-first-hour-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// A one-corridor maze driven by manager `MANAGER`, learned by `LEARNER`, logged by `LOG`.
fn maze(manager: &str, maze: &str, learner: &str) -> String {
    format!(
        r#"
module LearningManager {manager}
module MazeTask {maze}
module TabularQ {learner}
{manager}.config = {{ episodes = 3 }}
{maze}.config = {{ map = ("1 1 1 1 1 1", "1 0 0 0 2 1", "1 1 1 1 1 1")  start = (1, 1) }}
{learner}.config = {{ states = 18  actions = 4 }}
connect {manager}.episode_start, {maze}.episode_start
connect {manager}.episode_start, {learner}.episode_start
connect {maze}.end_of_episode, {learner}.end_of_episode
connect {maze}.end_of_episode, {manager}.end_of_episode
connect {maze}.state, {learner}.state
connect {maze}.reward, {learner}.reward
connect {learner}.action, {maze}.action
"#
    )
}

const LOG: &str = r#"
module RewardAccumulator rewards
module EpisodeLogger log
connect manager.episode_start, rewards.reset
connect maze.reward, rewards.reward
connect manager.episode_end, log.episode_end
connect rewards.sum, log.return
connect rewards.count, log.steps
"#;

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

#[test]
fn set_reaches_an_inner_module_of_a_composite_by_its_slash_name() {
    let d = scratch("set");
    let text = format!(
        "composite Learner {{\n  module TabularQ learner\n  learner.config = {{ states = 18  actions = 4 }}\n  export learner.state as state\n  export learner.reward as reward\n  export learner.end_of_episode as end_of_episode\n  export learner.episode_start as episode_start\n  export learner.action as action\n}}\nmodule Learner b\n{}",
        maze("manager", "maze", "b")
            .replace("module TabularQ b\n", "")
            .replace("b.config = { states = 18  actions = 4 }\n", "")
    );
    std::fs::write(d.join("a.agent"), text).unwrap();
    let o = skyrs(
        &d,
        &[
            "run",
            "a.agent",
            "--quiet",
            "--episodes",
            "1",
            "--out",
            "run",
            "--set",
            "b/learner.gamma=0.95",
        ],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let resolved = std::fs::read_to_string(d.join("run/agent.resolved")).unwrap();
    assert!(
        resolved.contains("b/learner.config = { states = 18 actions = 4 gamma = 0.95 }"),
        "{resolved}"
    );
    // A wrong inner name is bad input, with the inner names listed.
    let o = skyrs(&d, &["check", "a.agent", "--set", "b/lerner.gamma=0.95"]);
    assert_eq!(o.status.code(), Some(2));
    let e = stderr(&o);
    assert!(e.contains("unknown module `b/lerner`"), "{e}");
    assert!(e.contains("did you mean `b/learner`?"), "{e}");
}

#[test]
fn a_missing_include_lists_the_folders_looked_in() {
    let d = scratch("include");
    std::fs::create_dir_all(d.join("agents")).unwrap();
    std::fs::write(
        d.join("a.agent"),
        "include \"include/logging.inc\"\nmodule LearningManager m\n",
    )
    .unwrap();
    let o = skyrs(&d, &["check", "a.agent", "--path", "nowhere"]);
    assert_eq!(o.status.code(), Some(2));
    let e = stderr(&o);
    assert!(e.contains("a.agent:1:1"), "{e}");
    assert!(
        e.contains("looked in: ., agents, nowhere (no such folder); add a folder with --path DIR"),
        "{e}"
    );
}

#[test]
fn a_renamed_log_still_gets_its_learning_curve_without_a_warning() {
    let d = scratch("renamed-log");
    let text = maze("manager", "maze", "learner") + LOG + "log.config = { file = \"maze.csv\" }\n";
    std::fs::write(d.join("a.agent"), text).unwrap();
    let o = skyrs(&d, &["run", "a.agent", "--out", "run"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(!stderr(&o).contains("warning"), "{}", stderr(&o));
    assert!(d.join("run/maze.csv").is_file());
    let svg = std::fs::read_to_string(d.join("run/learning-curve.svg")).unwrap();
    assert!(svg.starts_with("<svg"), "{svg}");
}

#[test]
fn two_managers_get_a_warning_that_says_what_to_do() {
    let d = scratch("two-managers");
    let text = maze("manager", "maze", "learner") + LOG + &maze("other", "maze2", "learner2");
    std::fs::write(d.join("a.agent"), text).unwrap();
    let o = skyrs(&d, &["run", "a.agent", "--out", "run"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let e = stderr(&o);
    assert_eq!(e.matches("warning:").count(), 1, "{e}");
    assert!(
        e.contains("warning: episode 1 starts while other events are pending (the agent has 2 LearningManagers (manager, other) and `manager` marks the episodes), so no checkpoint is written there"),
        "{e}"
    );
    assert!(
        e.contains("hint: for a resumable run, let a single LearningManager start the episodes"),
        "{e}"
    );
}

#[test]
fn the_graph_has_a_legend_of_its_edge_styles() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let o = skyrs(root, &["graph", "agents/tutorial/mountain-car-ql.agent"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let dot = String::from_utf8(o.stdout).unwrap();
    assert!(
        dot.contains("style=solid") && dot.contains("style=dashed"),
        "{dot}"
    );
    assert!(dot.contains("subgraph cluster_legend {"), "{dot}");
    for line in [
        "label=\"signal → slot: an event, queued and pushed\", style=solid",
        "label=\"out → in: a value read when needed\", style=dashed",
        "label=\"fn-out → fn-in: a function call\", style=bold",
    ] {
        assert!(dot.contains(line), "{line} missing:\n{dot}");
    }
    assert!(dot.trim_end().ends_with('}'));
}
