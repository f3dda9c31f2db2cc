//! Checkpoint overhead: two tutorial runs with `skyrs run`'s default checkpointing (the same
//! boundary hook: a NaN check of the learned parameters at every episode boundary, a
//! checkpoint by wall time, after the first and before the last episode) against the same runs
//! with no hook at all, side by side in one process, interleaved.
//!
//!     cargo bench -p skyrs-learning --bench checkpoint_overhead
//!
//! Both variants write the run's logs into a scratch run directory, as `skyrs run` does. Prints
//! the median of several repeats of each and their ratio (checkpointed / off); the episode logs
//! of the two must be identical, which the bench checks first.

use skyrs_api::RunInfo;
use skyrs_framework::runtime::{Cadence, Checkpointer};
use skyrs_framework::{LoadOptions, NoPlugins, load_agent};
use std::cell::RefCell;
use std::path::{Path, PathBuf};
use std::rc::Rc;
use std::time::Instant;

const SEED: u64 = 1;

fn registry() -> skyrs_api::Registry {
    let mut registry = skyrs_api::Registry::new();
    skyrs_modules_core::register(&mut registry);
    skyrs_learning::register(&mut registry);
    registry
}

/// One run of `agent` for `episodes` in `dir`, with or without checkpoints; returns its wall
/// time in seconds (the run itself, not the load, which both pay alike).
fn run(agent: &Path, episodes: u64, dir: &Path, checkpoints: bool) -> f64 {
    let _ = std::fs::remove_dir_all(dir);
    std::fs::create_dir_all(dir).unwrap();
    let options = LoadOptions {
        seed: SEED,
        ..LoadOptions::default()
    };
    let loaded = load_agent(agent, &mut registry(), &mut NoPlugins, &options).expect("loads");
    let mut runtime = loaded.into_runtime(RunInfo {
        seed: SEED,
        episodes: Some(episodes),
        out_dir: Some(dir.to_path_buf()),
        greedy: false,
    });
    let hook = Rc::new(RefCell::new(Checkpointer::new(
        dir.to_path_buf(),
        Cadence::from_count(None),
        0,
        Some(episodes),
    )));
    let start = Instant::now();
    if checkpoints {
        let h = hook.clone();
        runtime
            .on_boundary("manager", "episode_start", move |b| {
                h.borrow_mut().at_boundary(b)
            })
            .expect("the agent has a manager");
        runtime.finish_episode_on_interrupt();
    }
    runtime.run().expect("runs");
    hook.borrow_mut().flush().expect("flushes");
    let t = start.elapsed().as_secs_f64();
    if checkpoints {
        assert_eq!(hook.borrow().written, Some(episodes - 1), "last checkpoint");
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
