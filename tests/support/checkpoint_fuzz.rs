//! The body of the checkpoint fuzzer: damage a real checkpoint of the maze tutorial (its bytes,
//! or its decoded state: numbers, lengths, types, missing keys) and resume from it in-process.
//! A damaged checkpoint must be refused with a message, or, if it is still a valid state,
//! accepted and run; never a panic.

use crate::agent_fuzz::{Mutator, registry};
use serde_json::Value as J;
use skyrs_api::RunInfo;
use skyrs_framework::runtime::{CHECKPOINT_FILE, Cadence, Checkpoint, Checkpointer};
use skyrs_framework::{LoadOptions, NoPlugins, load_agent};
use std::cell::RefCell;
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::{Path, PathBuf};
use std::rc::Rc;

const MAZE: &str = "agents/tutorial/maze-ql.agent";

fn maze() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(MAZE)
}

/// Runs the maze for `episodes` in `dir` (which the run owns), checkpointing as `skyrs run`
/// does, starting from `from` if given; `Err` if the checkpoint is refused.
fn run_maze(dir: &Path, episodes: u64, from: Option<&Checkpoint>) -> Result<(), String> {
    let options = LoadOptions {
        seed: 1,
        ..LoadOptions::default()
    };
    let agent =
        load_agent(&maze(), &mut registry(), &mut NoPlugins, &options).map_err(|f| f.render())?;
    let mut runtime = agent.into_runtime(RunInfo {
        seed: 1,
        episodes: Some(episodes),
        out_dir: Some(dir.to_path_buf()),
        greedy: false,
    });
    let first = match from {
        Some(c) => {
            c.restore(&mut runtime)?;
            c.episode
        }
        None => 0,
    };
    let hook = Rc::new(RefCell::new(Checkpointer::new(
        dir.to_path_buf(),
        Cadence::from_count(None),
        first,
        Some(episodes),
    )));
    let h = hook.clone();
    runtime
        .on_boundary("manager", "episode_start", move |b| {
            h.borrow_mut().at_boundary(b)
        })
        .map_err(|e| e.to_string())?;
    // A run that fails (a file shorter than its checkpoint, ...) is fine: it said why.
    let _ = runtime.run();
    Ok(())
}

/// A real checkpoint and the run directory it belongs to.
pub struct Seed {
    dir: PathBuf,
    bytes: Vec<u8>,
    log: Vec<u8>,
}

impl Seed {
    /// Runs the maze for 30 episodes in `dir`.
    pub fn new(dir: &Path) -> Self {
        let _ = std::fs::remove_dir_all(dir);
        std::fs::create_dir_all(dir).unwrap();
        run_maze(dir, 30, None).unwrap();
        Self {
            dir: dir.to_path_buf(),
            bytes: std::fs::read(dir.join(CHECKPOINT_FILE)).unwrap(),
            log: std::fs::read(dir.join("episodes.csv")).unwrap(),
        }
    }
}

/// A value to put in place of another: the kinds a hostile file holds.
fn odd_value(m: &mut Mutator) -> J {
    match m.below(10) {
        0 => J::Null,
        1 => (-5).into(),
        2 => u64::MAX.into(),
        3 => i64::MIN.into(),
        4 => 1e300.into(),
        5 => "x".into(),
        6 => J::Array(vec![]),
        7 => J::Array(vec![0.5.into(); m.below(1000)]),
        8 => serde_json::json!({ "a": 1 }),
        _ => (m.below(400) as u64).into(),
    }
}

/// Changes one random place inside `v`.
fn damage(v: &mut J, m: &mut Mutator) {
    match v {
        J::Object(o) if !o.is_empty() => {
            let keys: Vec<String> = o.keys().cloned().collect();
            let k = &keys[m.below(keys.len())];
            match m.below(5) {
                0 => {
                    o.remove(k);
                }
                1 => {
                    o.insert(k.clone(), odd_value(m));
                }
                _ => damage(o.get_mut(k).unwrap(), m),
            }
        }
        J::Array(a) if !a.is_empty() => match m.below(5) {
            0 => {
                let n = m.below(a.len());
                a.truncate(n);
            }
            1 => a.push(odd_value(m)),
            _ => {
                let i = m.below(a.len());
                damage(&mut a[i], m);
            }
        },
        other => *other = odd_value(m),
    }
}

/// One fuzz input from `seed`: its bytes are damaged directly, or its state is, and then it is
/// resumed from. `Err` explains a panic.
pub fn one_round(seed: &Seed, m: &mut Mutator, scratch: &Path) -> Result<bool, String> {
    let bytes = if m.below(3) == 0 {
        let mut b = seed.bytes.clone();
        for _ in 0..1 + m.below(4) {
            let i = m.below(b.len());
            match m.below(3) {
                0 => b[i] ^= 1 << m.below(8),
                1 => b.truncate(i),
                _ => b.insert(i, m.next() as u8),
            }
            if b.is_empty() {
                break;
            }
        }
        b
    } else {
        let mut c = Checkpoint::from_bytes(&seed.bytes).unwrap();
        let mut modules = J::Object(c.modules.into_iter().collect());
        for _ in 0..1 + m.below(3) {
            damage(&mut modules, m);
        }
        c.modules = match modules {
            J::Object(o) => o.into_iter().collect(),
            _ => Default::default(),
        };
        if m.below(8) == 0 {
            c.episode = m.next() % 64;
        }
        c.to_bytes()
    };
    let _ = std::fs::remove_dir_all(scratch);
    std::fs::create_dir_all(scratch).unwrap();
    std::fs::write(scratch.join("episodes.csv"), &seed.log).unwrap();
    let outcome = catch_unwind(AssertUnwindSafe(|| {
        let Ok(c) = Checkpoint::from_bytes(&bytes) else {
            return false;
        };
        run_maze(scratch, 34, Some(&c)).is_ok()
    }));
    let _ = &seed.dir;
    outcome.map_err(|p| {
        p.downcast_ref::<String>()
            .cloned()
            .or_else(|| p.downcast_ref::<&str>().map(|s| s.to_string()))
            .unwrap_or_else(|| "(no message)".into())
    })
}
