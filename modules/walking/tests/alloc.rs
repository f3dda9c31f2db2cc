//! The per-physics-step event chain allocates nothing beyond what rapier's own step does: the
//! heap allocations between two consecutive `sim.stepped` events of the graph equal, step for
//! step, those of the library's `HumanoidEnv::step` (whose controller path allocates nothing;
//! rapier's step does). Steps at action boundaries are excluded (the decision allocates the
//! state and the action); the trajectory recorder is disabled so that its buffers' growth in
//! a first episode does not count.

use std::path::Path;
use std::sync::Mutex;

use skyrs_api::{
    BuildArgs, ConfigError, Context, Module, ModuleError, ModuleSpec, Ports, Registry, RunInfo,
    Value,
};
use skyrs_framework::{LoadOptions, NoPlugins, load_agent_text};
use skyrs_humanoid::{EnvConfig, GaitConfig, HumanoidEnv, Model, ScriptedGait, TaskConfig};

#[path = "support/counting_alloc.rs"]
mod counting_alloc;
use counting_alloc::allocations;

#[global_allocator]
static GLOBAL: counting_alloc::Counting = counting_alloc::Counting;

const SECONDS: f64 = 4.0;

/// Allocation counts between consecutive `stepped` events (None: an action boundary).
static DELTAS: Mutex<Vec<Option<u64>>> = Mutex::new(Vec::new());

struct Probe {
    last: u64,
    boundary: bool,
    deltas: Vec<Option<u64>>,
}

#[derive(Ports)]
enum Port {
    /// a physics step
    #[port(slot, Any)]
    Stepped,
    /// an action ended
    #[port(slot, Any)]
    Boundary,
}

fn probe_spec() -> ModuleSpec {
    ModuleSpec::declare::<Port, ()>("AllocProbe", "test only")
}

fn build_probe(_: &BuildArgs) -> Result<Box<dyn Module>, ConfigError> {
    Ok(Box::new(Probe {
        last: 0,
        boundary: true,
        deltas: Vec::with_capacity(10_000),
    }))
}

impl Module for Probe {
    fn on_signal(
        &mut self,
        slot: usize,
        _: &Value,
        _: &mut dyn Context,
    ) -> Result<(), ModuleError> {
        let now = allocations();
        match Port::of(slot)? {
            Port::Stepped => {
                let d = now - self.last;
                self.deltas.push((!self.boundary).then_some(d));
                self.boundary = false;
                self.last = allocations();
            }
            Port::Boundary => self.boundary = true,
        }
        Ok(())
    }

    fn finish(&mut self, _: &mut dyn Context) -> Result<(), ModuleError> {
        *DELTAS.lock().unwrap() = std::mem::take(&mut self.deltas);
        Ok(())
    }
}

#[test]
fn the_graph_allocates_per_physics_step_exactly_what_the_library_does() {
    let repo = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let agent = repo.join("agents/manual.agent");
    let text = std::fs::read_to_string(&agent).unwrap()
        + "\nmodule AllocProbe probe\nconnect sim.stepped, probe.stepped\nconnect prims.action_done, probe.boundary\n";
    let mut registry = Registry::new();
    skyrs_modules_core::register(&mut registry);
    skyrs_walking::register(&mut registry);
    registry.register(probe_spec(), build_probe).unwrap();
    let options = LoadOptions {
        overrides: vec![
            format!("task.max_time={SECONDS}"),
            // No samples, snapshots or replay frames after the episode's start: the recorder's
            // buffers would grow in this first episode. (Snapshots are taken over the whole
            // episode for snapshots.csv; max_snapshots only limits snapshots.svg.)
            "trajectory.every=1000000".into(),
            "trajectory.snapshot_interval=1000000.0".into(),
            "trajectory.replay_fps=0".into(),
        ],
        seed: 1,
        ..LoadOptions::default()
    };
    let loaded = load_agent_text(&agent, &text, &mut registry, &mut NoPlugins, &options)
        .unwrap_or_else(|e| panic!("{}", e.render()));
    let mut runtime = loaded.into_runtime(RunInfo {
        seed: 1,
        episodes: Some(1),
        ..RunInfo::default()
    });
    runtime.run().unwrap();
    let graph = std::mem::take(&mut *DELTAS.lock().unwrap());

    // The library: allocations of each `HumanoidEnv::step`, None where an action starts.
    let config = EnvConfig {
        task: TaskConfig {
            max_time: SECONDS,
            ..TaskConfig::default()
        },
        ..EnvConfig::default()
    };
    let model = Model::from_urdf_file(repo.join("models/humanoid.urdf")).unwrap();
    let mut env = HumanoidEnv::new(model, config);
    let mut gait = ScriptedGait::new(GaitConfig::default());
    let mut library: Vec<Option<u64>> = Vec::with_capacity(10_000);
    let mut boundary = true;
    while !env.is_done() {
        if env.primitives.active().is_none() {
            let a = gait.act(env.primitives.support(), env.observation());
            env.primitives.start(a, env.sim.observation()).unwrap();
            boundary = true;
        }
        let a0 = allocations();
        let finished = env.step();
        let d = allocations() - a0;
        library.push((!boundary).then_some(d));
        boundary = false;
        if finished || env.is_done() {
            env.task.finish_action(env.primitives.support());
        }
    }

    assert_eq!(graph.len(), library.len(), "same number of physics steps");
    let mut compared = 0;
    let mut rapier_total = 0;
    for (k, (g, l)) in graph.iter().zip(&library).enumerate() {
        if let (Some(g), Some(l)) = (g, l) {
            assert_eq!(g, l, "physics step {k}: graph {g} allocations, library {l}");
            compared += 1;
            rapier_total += l;
        }
    }
    println!(
        "{compared} of {} physics steps compared: the graph allocates exactly what the library does ({:.2} per step, all inside the library's Simulator::step, i.e. rapier)",
        graph.len(),
        rapier_total as f64 / compared as f64
    );
    assert!(compared > graph.len() * 9 / 10);
}
