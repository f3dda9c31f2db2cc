//! The tutorial agents learn: mountain car (LFA and wire-fitting) and the structured-FA toy,
//! for seeds 1..5, run through the engine exactly as `skyrs run` does.

use skyrs_api::Registry;
use skyrs_framework::run::{Host, Run, RunSettings};
use std::path::{Path, PathBuf};

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// (return, steps, report columns) of every episode.
pub struct Row {
    pub ret: f64,
    pub steps: f64,
    pub extra: Vec<(String, f64)>,
}

fn run(agent: &str, seed: u64, overrides: &[&str]) -> Vec<Row> {
    run_text(agent, seed, overrides, None).0
}

/// Runs an agent; returns its rows and the raw episodes.csv.
fn run_text(
    agent: &str,
    seed: u64,
    overrides: &[&str],
    episodes: Option<u64>,
) -> (Vec<Row>, String) {
    let mut registry = Registry::new();
    skyrs_modules_core::register(&mut registry);
    skyrs_learning::register(&mut registry);
    let mut host = Host::new(registry).with_search(vec![repo().join("agents")]);
    let settings = RunSettings {
        episodes,
        overrides: overrides.iter().map(|s| s.to_string()).collect(),
        ..RunSettings::new(repo().join(agent), seed)
    };
    let out = std::env::temp_dir().join(format!(
        "skyrs-learning-test-{}-{seed}-{}-{}",
        agent.replace('/', "_"),
        episodes.unwrap_or(0),
        std::process::id()
    ));
    let _ = std::fs::remove_dir_all(&out);
    let run =
        Run::fresh(settings, Some(&out), &mut host).unwrap_or_else(|e| panic!("{}", e.render()));
    run.execute().result.unwrap_or_else(|e| panic!("{e}"));
    let text = std::fs::read_to_string(out.join("episodes.csv")).unwrap();
    let _ = std::fs::remove_dir_all(&out);
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let rows = lines
        .map(|l| {
            let v: Vec<f64> = l.split(',').map(|t| t.parse().unwrap()).collect();
            Row {
                ret: v[1],
                steps: v[2],
                extra: header[3..]
                    .iter()
                    .zip(&v[3..])
                    .map(|(k, v)| (k.to_string(), *v))
                    .collect(),
            }
        })
        .collect();
    (rows, text)
}

fn col(row: &Row, name: &str) -> f64 {
    row.extra
        .iter()
        .find(|(k, _)| k == name)
        .map(|(_, v)| *v)
        .unwrap()
}

fn check_mountain_car(agent: &str) {
    let mut report = Vec::new();
    for seed in 1..=5 {
        let rows = run(agent, seed, &[]);
        let n = rows.len();
        assert!(n >= 40);
        let mean = |r: &[Row]| r.iter().map(|r| r.steps).sum::<f64>() / r.len() as f64;
        let (first, last) = (mean(&rows[..20]), mean(&rows[n - 20..]));
        let all_goal = rows[n - 20..].iter().all(|r| col(r, "goal") == 1.0);
        report.push(format!("seed {seed}: first 20 {first:.1} steps, last 20 {last:.1} steps, all last 20 reach the goal: {all_goal}"));
        eprintln!("{agent}: {}", report.last().unwrap());
        assert!(
            last <= 0.5 * first && all_goal,
            "{agent}:\n{}",
            report.join("\n")
        );
    }
}

#[test]
fn mountain_car_lfa_learns() {
    check_mountain_car("agents/tutorial/mountain-car-ql.agent");
}

#[test]
fn mountain_car_wire_fitting_learns() {
    check_mountain_car("agents/tutorial/mountain-car-wf.agent");
}

/// The known optimum of the toy with its agent's settings: 8 actions, return 0.2.
const TOY_OPTIMUM: f64 = 0.2;
/// Stated tolerance: the mean return of the last 10 episodes (still exploring at the final
/// temperature) is within 0.02 of the optimum, and the best of them attains it (1e-9).
const TOY_TOLERANCE: f64 = 0.02;

fn check_toy(agent: &str) {
    let mut report = Vec::new();
    for seed in 1..=5 {
        let rows = run(agent, seed, &[]);
        let n = rows.len();
        let last = &rows[n - 10..];
        let mean = last.iter().map(|r| r.ret).sum::<f64>() / 10.0;
        let best = last.iter().map(|r| r.ret).fold(f64::NEG_INFINITY, f64::max);
        let first = rows[..10].iter().map(|r| r.ret).sum::<f64>() / 10.0;
        report.push(format!("{agent}: seed {seed}: first 10 mean return {first:.3}, last 10 mean {mean:.4}, best {best:.4} (optimum {TOY_OPTIMUM})"));
        eprintln!("{}", report.last().unwrap());
        assert!(
            (mean - TOY_OPTIMUM).abs() <= TOY_TOLERANCE && (best - TOY_OPTIMUM).abs() < 1e-9,
            "{}",
            report.join("\n")
        );
    }
}

#[test]
fn mountain_car_q_lambda_with_fitted_q_iteration_learns() {
    check_mountain_car("agents/tutorial/mountain-car-qlfqi.agent");
}

#[test]
fn structured_fa_toy_reaches_the_optimum() {
    check_toy("agents/tutorial/lift-step-structured.agent");
}

#[test]
fn hierarchical_toy_reaches_the_optimum() {
    check_toy("agents/tutorial/lift-step-hrl.agent");
}

/// Every agent of this crate is deterministic: the same seed gives the same episodes.csv, byte
/// for byte (what the golden outputs rely on), and a short run (`--episodes 3`) works.
#[test]
fn agents_are_deterministic() {
    for agent in [
        "agents/tutorial/mountain-car-ql.agent",
        "agents/tutorial/mountain-car-wf.agent",
        "agents/tutorial/mountain-car-qlfqi.agent",
        "agents/tutorial/lift-step-structured.agent",
        "agents/tutorial/lift-step-hrl.agent",
    ] {
        let (rows, a) = run_text(agent, 1, &[], Some(3));
        assert_eq!(rows.len(), 3, "{agent}");
        let (_, b) = run_text(agent, 1, &[], Some(3));
        assert_eq!(a, b, "{agent}");
        // (the first mountain-car episodes are all cut off at 1000 steps, so compare longer runs)
        let (_, c) = run_text(agent, 1, &[], Some(20));
        let (_, d) = run_text(agent, 2, &[], Some(20));
        assert_ne!(c, d, "{agent}: another seed gives another run");
    }
}
