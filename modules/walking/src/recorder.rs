//! `TrajectoryRecorder`: the CoM trajectory of an episode as CSV, and the paper's Fig. 5 (CoM in
//! the x–y plane) and Fig. 6 (side-view snapshots) as SVG, written into the run directory.

use std::fmt::Write as _;
use std::path::Path;

use nalgebra::Isometry3;
use skyrs_api::{
    BuildArgs, ConfigError, ConfigKey, Context, Module, ModuleError, ModuleSpec, PortSpec,
    PortType, Value,
};
use skyrs_humanoid::{Observation, svg};

use crate::{Robot, object};

const STEPPED: usize = 0;
const EPISODE_START: usize = 1;
const EPISODE_END: usize = 2;
const OBSERVATION: usize = 3;
const ROBOT: usize = 4;
const RETURN: usize = 5;

pub fn spec() -> ModuleSpec {
    ModuleSpec {
        type_name: "TrajectoryRecorder",
        doc: "Records the CoM every `every` physics steps and side-view snapshots every `snapshot_interval` s; at the end of an episode writes <prefix>trajectory.csv (time, com_x, com_y, com_z, feet_x, feet_y, rel_x, rel_y: world CoM, midpoint of the soles, CoM relative to it), <prefix>com-trajectory.svg (Fig. 5: the relative CoM in the x-y plane), <prefix>snapshots.svg (Fig. 6) and <prefix>snapshots.csv (episode, return, time, link, shade, kind, points: the side view of every snapshot in world metres, for `skyrs plot`) into the run directory, for the best episode so far, the last one, or every one.",
        ports: vec![
            PortSpec::slot(
                "stepped",
                PortType::Any,
                "a physics step was taken (connect the simulator's `stepped`)",
            )
            .required(),
            PortSpec::slot(
                "episode_start",
                PortType::Any,
                "start recording (connect the manager's episode_start after the simulator's reset)",
            )
            .required(),
            PortSpec::slot(
                "episode_end",
                PortType::Int,
                "the episode ended: write files (connect the manager's episode_end)",
            )
            .required(),
            PortSpec::input(
                "observation",
                PortType::object::<Observation>(),
                "the simulator's observation",
            )
            .required(),
            PortSpec::input(
                "robot",
                PortType::object::<crate::Robot>(),
                "the model, for the snapshots (unconnected: no snapshots.svg)",
            ),
            PortSpec::input(
                "return",
                PortType::Real,
                "the episode's return, to pick the best episode (e.g. RewardAccumulator.sum)",
            ),
        ],
        config: vec![
            ConfigKey::int("every", 10, "physics steps between CoM samples"),
            ConfigKey::real(
                "snapshot_interval",
                1.0,
                "simulated seconds between snapshots",
            ),
            ConfigKey::int(
                "max_snapshots",
                12,
                "snapshots in snapshots.svg at most (snapshots.csv has every one of the episode)",
            ),
            ConfigKey::real(
                "spacing",
                0.6,
                "distance between snapshots in the strip (m)",
            ),
            ConfigKey::str(
                "which",
                "best",
                "\"best\" (highest return so far; needs `return`), \"last\", or \"all\" (files named <prefix>episode-N-...)",
            ),
            ConfigKey::str("prefix", "", "prefix of the file names"),
        ],
    }
}

#[derive(serde::Deserialize)]
struct Cfg {
    every: i64,
    snapshot_interval: f64,
    max_snapshots: i64,
    spacing: f64,
    which: String,
    prefix: String,
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum Which {
    Best,
    Last,
    All,
}

pub fn build(args: &BuildArgs) -> Result<Box<dyn Module>, ConfigError> {
    let c: Cfg = args.config.deserialize()?;
    if c.every < 1 {
        return Err(ConfigError::at("every", "must be at least 1"));
    }
    if c.snapshot_interval <= 0.0 {
        return Err(ConfigError::at("snapshot_interval", "must be positive"));
    }
    let which = match c.which.as_str() {
        "best" => Which::Best,
        "last" => Which::Last,
        "all" => Which::All,
        other => {
            return Err(ConfigError::at(
                "which",
                format!("`{other}` is not one of \"best\", \"last\", \"all\""),
            ));
        }
    };
    // The longest name it writes stands for all three (they share the prefix).
    skyrs_api::check_run_file_name(&format!("{}com-trajectory.svg", c.prefix))
        .map_err(|e| ConfigError::at("prefix", e))?;
    Ok(Box::new(TrajectoryRecorder {
        every: c.every as u64,
        snapshot_interval: c.snapshot_interval,
        max_snapshots: c.max_snapshots.max(0) as usize,
        spacing: c.spacing,
        which,
        prefix: c.prefix,
        steps: 0,
        next_snapshot: 0.0,
        current: Recording::default(),
        best: None,
        recording: false,
    }))
}

/// One episode's samples. Buffers are kept across episodes so recording does not allocate
/// once they have grown.
#[derive(Default)]
struct Recording {
    /// time, com x/y/z, feet centre x/y, relative x/y.
    samples: Vec<[f64; 8]>,
    snapshots: Vec<(f64, Vec<Isometry3<f64>>)>,
    used_snapshots: usize,
    episode: i64,
    ret: f64,
}

impl Recording {
    fn clear(&mut self) {
        self.samples.clear();
        self.used_snapshots = 0;
    }

    fn sample(&mut self, o: &Observation) {
        let f = o.feet_centre();
        self.samples.push([
            o.time,
            o.com.x,
            o.com.y,
            o.com.z,
            f.x,
            f.y,
            o.com.x - f.x,
            o.com.y - f.y,
        ]);
    }

    fn snapshot(&mut self, o: &Observation) {
        let i = self.used_snapshots;
        if i < self.snapshots.len() {
            self.snapshots[i].0 = o.time;
            self.snapshots[i].1.clear();
            self.snapshots[i].1.extend_from_slice(&o.link_poses);
        } else {
            self.snapshots.push((o.time, o.link_poses.clone()));
        }
        self.used_snapshots += 1;
    }
}

pub struct TrajectoryRecorder {
    every: u64,
    snapshot_interval: f64,
    max_snapshots: usize,
    spacing: f64,
    which: Which,
    prefix: String,
    steps: u64,
    next_snapshot: f64,
    current: Recording,
    best: Option<Recording>,
    recording: bool,
}

fn write_file(dir: &Path, name: &str, text: &str) -> Result<(), ModuleError> {
    let path = dir.join(name);
    let tmp = dir.join(format!(".{name}.tmp"));
    std::fs::write(&tmp, text)
        .and_then(|()| std::fs::rename(&tmp, &path))
        .map_err(|e| ModuleError::new(format!("cannot write `{}`: {e}", path.display())))
}

impl TrajectoryRecorder {
    fn observe(&mut self, o: &Observation, force_sample: bool) {
        if force_sample || self.steps.is_multiple_of(self.every) {
            self.current.sample(o);
        }
        // Snapshots are taken over the whole episode: snapshots.csv has them all (a figure
        // picks some across the episode), snapshots.svg the first `max_snapshots`.
        if o.time >= self.next_snapshot - 1e-9 {
            self.current.snapshot(o);
            self.next_snapshot += self.snapshot_interval;
        }
    }

    fn write(&self, rec: &Recording, ctx: &dyn Context) -> Result<(), ModuleError> {
        let Some(dir) = ctx.out_dir() else {
            return Ok(());
        };
        let stem = match self.which {
            Which::All => format!("{}episode-{}-", self.prefix, rec.episode),
            _ => self.prefix.clone(),
        };
        let mut csv = String::from("time,com_x,com_y,com_z,feet_x,feet_y,rel_x,rel_y\n");
        for s in &rec.samples {
            for (i, v) in s.iter().enumerate() {
                if i > 0 {
                    csv.push(',');
                }
                let _ = write!(csv, "{v}");
            }
            csv.push('\n');
        }
        write_file(dir, &format!("{stem}trajectory.csv"), &csv)?;
        let rel: Vec<[f64; 2]> = rec.samples.iter().map(|s| [s[6], s[7]]).collect();
        let title = format!(
            "CoM relative to the centre of the feet, episode {} (return {:.1})",
            rec.episode, rec.ret
        );
        write_file(
            dir,
            &format!("{stem}com-trajectory.svg"),
            &svg::com_trajectory(&rel, &title),
        )?;
        if let Some(robot) = ctx.input(ROBOT).and_then(|v| v.downcast_ref::<Robot>()) {
            let taken = &rec.snapshots[..rec.used_snapshots];
            let snaps: Vec<(f64, &[Isometry3<f64>])> = taken[..taken.len().min(self.max_snapshots)]
                .iter()
                .map(|(t, p)| (*t, p.as_slice()))
                .collect();
            let mut rows = String::from("episode,return,time,link,shade,kind,points\n");
            for (t, poses) in taken {
                let lead = format!("{},{},{t}", rec.episode, rec.ret);
                svg::side_view_rows(&robot.model, &lead, poses, &mut rows);
            }
            write_file(dir, &format!("{stem}snapshots.csv"), &rows)?;
            write_file(
                dir,
                &format!("{stem}snapshots.svg"),
                &svg::snapshots(&robot.model, &snaps, self.spacing),
            )?;
        }
        Ok(())
    }
}

impl Module for TrajectoryRecorder {
    fn on_signal(
        &mut self,
        slot: usize,
        value: &Value,
        ctx: &mut dyn Context,
    ) -> Result<(), ModuleError> {
        match slot {
            STEPPED => {
                if !self.recording {
                    return Ok(());
                }
                self.steps += 1;
                let o = object::<Observation>(ctx, OBSERVATION, "observation")?;
                // Split borrows: `observe` needs `self` mutably while `o` borrows `ctx`.
                self.observe(o, false);
            }
            EPISODE_START => {
                self.current.clear();
                self.steps = 0;
                self.next_snapshot = 0.0;
                self.recording = true;
                let o = object::<Observation>(ctx, OBSERVATION, "observation")?;
                self.observe(o, true);
            }
            EPISODE_END => {
                self.recording = false;
                self.current.episode = value
                    .as_int()
                    .ok_or_else(|| ModuleError::bad_value("episode_end", value))?;
                self.current.ret = ctx.input(RETURN).and_then(Value::as_real).unwrap_or(0.0);
                // The final state, if it fell between samples.
                if let Some(o) = ctx.input(OBSERVATION).and_then(|v| v.downcast_ref()) {
                    let o: &Observation = o;
                    if self.current.samples.last().is_none_or(|s| s[0] != o.time) {
                        self.current.sample(o);
                    }
                }
                match self.which {
                    Which::Best => {
                        let better = self.best.as_ref().is_none_or(|b| self.current.ret > b.ret);
                        if better {
                            let old = self.best.take().unwrap_or_default();
                            self.best = Some(std::mem::replace(&mut self.current, old));
                            self.write(self.best.as_ref().expect("just set"), ctx)?;
                        }
                    }
                    Which::Last | Which::All => self.write(&self.current, ctx)?,
                }
            }
            _ => return Err(ModuleError::bad_value("?", value)),
        }
        Ok(())
    }

    /// The best episode's number and return, so that a resumed run does not overwrite the
    /// best episode's files with a worse one (the samples themselves are in those files).
    fn save_state(&self) -> Option<serde_json::Value> {
        let b = self.best.as_ref()?;
        Some(serde_json::json!({ "best_episode": b.episode, "best_return": b.ret }))
    }

    fn load_state(&mut self, state: &serde_json::Value) -> Result<(), ModuleError> {
        if let (Some(episode), Some(ret)) = (
            state["best_episode"].as_i64(),
            state["best_return"].as_f64(),
        ) {
            self.best = Some(Recording {
                episode,
                ret,
                ..Recording::default()
            });
        }
        Ok(())
    }
}
