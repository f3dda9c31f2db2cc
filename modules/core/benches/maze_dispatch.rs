//! Dispatch overhead: the maze tutorial run through the module graph vs a hand-written loop of
//! the same algorithm (same `MazeWorld`, same `TabularQLambda`, same seeds, same schedules).
//! Both must produce the same episode lengths — the bench checks that first — so the time
//! difference is the cost of the graph: queued events, dynamic dispatch, published values.
//!
//!     cargo bench -p skyrs-modules-core --bench maze_dispatch
//!
//! Prints the median of several repeats of each, interleaved, their ratio, and the dispatch
//! overhead: the median over repeats of the graph's time minus the hand-written loop's time in
//! the same repeat. Both runs spend most of a step in the same algorithm code (the same
//! functions of one binary), so the difference is what the graph adds; the ratio also moves
//! with how fast that shared code happens to run in a given build (where its loops fall).

use skyrs_api::{RunInfo, Schedule, derive_seed, rng_from_seed};
use skyrs_framework::{LoadOptions, NoPlugins, load_agent};
use skyrs_modules_core::maze::MazeWorld;
use skyrs_modules_core::tabular_q::TabularQLambda;
use std::path::Path;
use std::time::Instant;

const EPISODES: u64 = 300;
const SEED: u64 = 1;
const REPEATS: usize = 15;

fn agent_path() -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../agents/tutorial/maze-ql.agent")
}

/// Loads and builds the maze agent (timed separately: it is paid once per run).
fn load_graph() -> skyrs_framework::Runtime {
    let mut registry = skyrs_api::Registry::new();
    skyrs_modules_core::register(&mut registry);
    let options = LoadOptions {
        seed: SEED,
        ..LoadOptions::default()
    };
    let agent = load_agent(&agent_path(), &mut registry, &mut NoPlugins, &options)
        .expect("maze agent loads");
    agent.into_runtime(RunInfo {
        seed: SEED,
        episodes: Some(EPISODES),
        ..RunInfo::default()
    })
}

/// Runs the loaded graph; returns the number of slot deliveries.
#[inline(never)]
fn run_graph(mut runtime: skyrs_framework::Runtime) -> u64 {
    runtime.run().expect("maze runs");
    runtime.delivered()
}

/// The same algorithm written by hand: returns the total number of steps.
#[inline(never)]
fn run_by_hand(rows: &[String]) -> (u64, Vec<u64>) {
    let mut world = MazeWorld::from_rows(rows, (1, 3)).unwrap();
    let mut table = TabularQLambda::new(80, 4, 0.9, 0.9, 0.0);
    let alpha = Schedule::decaying(0.3, 0.002, 0.05);
    let tau = Schedule::decaying(1.0, 0.05, 0.0);
    let mut rng = rng_from_seed(derive_seed(SEED, "learner"));
    let mut lengths = Vec::with_capacity(EPISODES as usize);
    let mut total_return = 0.0;
    for episode in 0..EPISODES {
        table.clear_traces();
        let mut x = world.reset();
        let mut ret = 0.0;
        let mut steps = 0u64;
        // The schedules change per episode (TabularQ also evaluates them once per episode).
        let (a, t) = (alpha.at(episode), tau.at(episode));
        loop {
            let u = table.select(&mut rng, x, t);
            let step = world.step(u);
            steps += 1;
            ret += step.reward;
            if step.goal {
                table.update(x, u, step.reward, None, a);
                break;
            }
            table.update(x, u, step.reward, Some(step.state), a);
            if steps >= 1000 {
                // The graph's learner answers the cut-off state with an action (ignored).
                let _ = table.select(&mut rng, step.state, t);
                break;
            }
            x = step.state;
        }
        total_return += ret;
        lengths.push(steps);
    }
    std::hint::black_box(total_return);
    (lengths.iter().sum(), lengths)
}

fn graph_lengths() -> Vec<u64> {
    let dir = std::env::temp_dir().join(format!("skyrs-bench-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let mut registry = skyrs_api::Registry::new();
    skyrs_modules_core::register(&mut registry);
    let options = LoadOptions {
        seed: SEED,
        ..LoadOptions::default()
    };
    let agent = load_agent(&agent_path(), &mut registry, &mut NoPlugins, &options).unwrap();
    let mut runtime = agent.into_runtime(RunInfo {
        seed: SEED,
        episodes: Some(EPISODES),
        out_dir: Some(dir.clone()),
        ..RunInfo::default()
    });
    runtime.run().unwrap();
    let csv = std::fs::read_to_string(dir.join("episodes.csv")).unwrap();
    std::fs::remove_dir_all(&dir).unwrap();
    csv.lines()
        .skip(1)
        .map(|l| l.split(',').nth(2).unwrap().parse().unwrap())
        .collect()
}

fn maze_rows() -> Vec<String> {
    let text = std::fs::read_to_string(agent_path()).unwrap();
    text.lines()
        .map(str::trim)
        .filter(|l| l.starts_with("\"1"))
        .map(|l| l.trim_end_matches(',').trim_matches('"').to_string())
        .collect()
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn main() {
    let rows = maze_rows();
    let (hand_steps, hand_lengths) = run_by_hand(&rows);
    let graph = graph_lengths();
    assert_eq!(
        graph, hand_lengths,
        "the hand-written loop must reproduce the graph's episodes exactly"
    );
    println!(
        "maze dispatch benchmark: {EPISODES} episodes, seed {SEED}, {hand_steps} steps per run, {REPEATS} repeats each (interleaved)"
    );
    let mut graph_times = Vec::new();
    let mut load_times = Vec::new();
    let mut hand_times = Vec::new();
    let mut events = 0;
    let only = std::env::var("SKYRS_BENCH_ONLY").unwrap_or_default();
    for _ in 0..REPEATS {
        if only == "hand" {
            run_by_hand(&rows);
            continue;
        }
        if only == "graph" {
            run_graph(load_graph());
            continue;
        }
        let t = Instant::now();
        let runtime = load_graph();
        load_times.push(t.elapsed().as_secs_f64());
        let t = Instant::now();
        events = std::hint::black_box(run_graph(runtime));
        graph_times.push(t.elapsed().as_secs_f64());
        let t = Instant::now();
        std::hint::black_box(run_by_hand(&rows));
        hand_times.push(t.elapsed().as_secs_f64());
    }
    if !only.is_empty() {
        return;
    }
    let overheads = graph_times
        .iter()
        .zip(&hand_times)
        .map(|(g, h)| g - h)
        .collect();
    let g = median(graph_times);
    let h = median(hand_times);
    println!(
        "  graph load + build (once):    {:>9.3} ms",
        median(load_times) * 1e3
    );
    println!(
        "  graph run:                    {:>9.3} ms  ({events} slot deliveries, {:.1} ns per step)",
        g * 1e3,
        g * 1e9 / hand_steps as f64
    );
    println!(
        "  hand-written loop:            {:>9.3} ms  ({:.1} ns per step)",
        h * 1e3,
        h * 1e9 / hand_steps as f64
    );
    let overhead = median(overheads);
    println!(
        "  dispatch overhead (graph - hand-written, per repeat): {:.3} ms  ({:.1} ns per step)",
        overhead * 1e3,
        overhead * 1e9 / hand_steps as f64
    );
    println!("  ratio graph / hand-written:   {:>9.3}", g / h);
}
