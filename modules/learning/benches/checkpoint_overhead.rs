//! Checkpoint overhead: two tutorial runs as `skyrs run` does them (the engine's `Run`), with its
//! default checkpointing (a checkpoint by wall time and before the last episode, a NaN check of
//! the learned parameters before each) against the same runs without checkpoints (no boundary
//! hook at all), side by side in one process, interleaved.
//!
//!     cargo bench -p skyrs-learning --bench checkpoint_overhead
//!
//! Both variants write the run's logs and `params.json` into a scratch run directory. Prints
//! the median of several repeats of each and their ratio (checkpointed / off); the episode logs
//! of the two must be identical, which the bench checks first.

use skyrs_framework::run::{Host, Run, RunSettings};
use std::path::{Path, PathBuf};
use std::time::Instant;

const SEED: u64 = 1;

fn registry() -> skyrs_api::Registry {
    let mut registry = skyrs_api::Registry::new();
    skyrs_modules_core::register(&mut registry);
    skyrs_learning::register(&mut registry);
    registry
}

/// One run of `agent` for `episodes` in `dir`, as `skyrs run` does it, with or without
/// checkpoints; returns its wall time in seconds (the run itself, not the load and the run
/// directory's preparation, which both pay alike).
fn run(agent: &Path, episodes: u64, dir: &Path, checkpoints: bool) -> f64 {
    let _ = std::fs::remove_dir_all(dir);
    let settings = RunSettings {
        episodes: Some(episodes),
        ..RunSettings::new(agent, SEED)
    };
    let mut run = Run::fresh(settings, Some(dir), &mut Host::new(registry()))
        .unwrap_or_else(|e| panic!("{}", e.render()));
    if !checkpoints {
        run = run.without_checkpoints();
    }
    let start = Instant::now();
    let report = run.execute();
    let t = start.elapsed().as_secs_f64();
    report.result.expect("runs");
    report.flushed.expect("flushes");
    if checkpoints {
        assert_eq!(report.checkpoint, Some(episodes - 1), "last checkpoint");
    }
    t
}

fn median(xs: &mut [f64]) -> f64 {
    xs.sort_by(f64::total_cmp);
    xs[xs.len() / 2]
}

fn bench(name: &str, agent: PathBuf, episodes: u64, repeats: usize) {
    let scratch = std::env::temp_dir().join(format!("skyrs-ckp-bench-{}", std::process::id()));
    let (on_dir, off_dir) = (scratch.join("on"), scratch.join("off"));
    // Same logs either way: checkpoints must not change a run.
    run(&agent, episodes, &on_dir, true);
    run(&agent, episodes, &off_dir, false);
    let log = |d: &Path| std::fs::read(d.join("episodes.csv")).unwrap();
    assert_eq!(log(&on_dir), log(&off_dir), "{name}: the logs differ");
    let (mut on, mut off) = (Vec::new(), Vec::new());
    for _ in 0..repeats {
        on.push(run(&agent, episodes, &on_dir, true));
        off.push(run(&agent, episodes, &off_dir, false));
    }
    let (on, off) = (median(&mut on), median(&mut off));
    println!(
        "{name:<34} {episodes:>4} episodes: checkpoints {on:>8.4} s, off {off:>8.4} s, ratio {:.3}",
        on / off
    );
    let _ = std::fs::remove_dir_all(&scratch);
}

fn main() {
    let agents = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../agents/tutorial");
    println!("median of interleaved repeats (wall time of the run, load excluded)");
    bench("maze Q(lambda)", agents.join("maze-ql.agent"), 500, 21);
    bench(
        "mountain car Q(lambda)+FQI",
        agents.join("mountain-car-qlfqi.agent"),
        100,
        7,
    );
}
