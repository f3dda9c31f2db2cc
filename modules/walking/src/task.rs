//! `WalkingTask`: state (11), selectable sets (12), reward (13) integrated over each action,
//! falls and the 75 s limit, as a module.

use skyrs_api::{
    BuildArgs, ConfigError, ConfigKey, Context, Module, ModuleError, ModuleSpec, PortSpec,
    PortType, Value,
};
use skyrs_humanoid::primitives::selectable;
use skyrs_humanoid::{BalanceReference, Observation, TaskConfig, WalkingTask};

use crate::{object, space_of};

const EPISODE_START: usize = 0;
const STEPPED: usize = 1;
const ACTION_DONE: usize = 2;
const OBSERVATION: usize = 3;
const REFERENCE: usize = 4;
const REWARD: usize = 5;
const STATE_SIGNAL: usize = 6;
const END_OF_EPISODE: usize = 7;
const NEXT_STEP: usize = 8;
const STATE: usize = 9;
const SELECTABLE: usize = 10;
const REPORT: usize = 11;

pub fn spec() -> ModuleSpec {
    let d = TaskConfig::default();
    ModuleSpec {
        type_name: "WalkingTask",
        doc: "The walking task: state (11) x = (mode_st, x_cm, y_cm, mode_pst) with modes left = +1, double = 0, right = -1 and the CoM relative to the midpoint of the soles; P(x) of (12) on `selectable` (0 = chst, 1 = dwnft, 2 = sf); reward (13) r = move_gain v_x dt - step_cost dt, - fall_penalty on a fall, summed over each action. After each action: reward, then state (also when cut off by max_time), then end_of_episode(true on a fall, false at the time limit) if the episode ended.",
        ports: vec![
            PortSpec::slot(
                "episode_start",
                PortType::Int,
                "start an episode standing still (after the simulator's reset) and emit the first state",
            )
            .required(),
            PortSpec::slot(
                "stepped",
                PortType::Real,
                "a physics step of dt (payload) was taken: add r dt, detect falls and the time limit (connect the simulator's `stepped`)",
            )
            .required(),
            PortSpec::slot(
                "action_done",
                PortType::Any,
                "the running action ended: emit its reward and the next state (connect the primitives' `action_done`)",
            )
            .required(),
            PortSpec::input(
                "observation",
                PortType::object::<Observation>(),
                "the simulator's observation",
            )
            .required(),
            PortSpec::input(
                "reference",
                PortType::object::<BalanceReference>(),
                "the primitives' reference (its support mode is the stance mode)",
            )
            .required(),
            PortSpec::signal(
                "reward",
                PortType::Real,
                "reward (13) integrated over the last action",
            ),
            PortSpec::signal(
                "state",
                PortType::Vector,
                "a decision is needed in this state (11)",
            ),
            PortSpec::signal(
                "end_of_episode",
                PortType::Bool,
                "the episode ended: true after a fall (terminal), false at the time limit",
            ),
            PortSpec::signal(
                "next_step",
                PortType::Unit,
                "the episode goes on after this physics step (connect the primitives' `stepped`)",
            ),
            PortSpec::out("state", PortType::Vector, "the latest state (11)"),
            PortSpec::out(
                "selectable",
                PortType::IntList,
                "P(x) of (12): selectable sub-spaces of the latest state",
            ),
            PortSpec::out(
                "report",
                PortType::Record,
                "distance (forward CoM displacement, m; 0 after a blow-up), fell (1/0; a simulator blow-up counts as a fall), blowup (1/0: the fall was a simulator blow-up), time (simulated s) of the current episode, final at its end",
            ),
        ],
        config: vec![
            ConfigKey::real(
                "fall_angle_deg",
                d.fall_angle_deg,
                "a fall: |roll| or |pitch| of the torso above this (degrees)",
            ),
            ConfigKey::real(
                "max_time",
                d.max_time,
                "the episode ends when the time exceeds this (s)",
            ),
            ConfigKey::real(
                "move_gain",
                d.move_gain,
                "reward per metre of forward CoM motion (13b)",
            ),
            ConfigKey::real("step_cost", d.step_cost, "cost per second (13c)"),
            ConfigKey::real(
                "fall_penalty",
                d.fall_penalty,
                "penalty for falling (13d)",
            ),
        ],
    }
}

#[derive(serde::Deserialize)]
struct Cfg {
    fall_angle_deg: f64,
    max_time: f64,
    move_gain: f64,
    step_cost: f64,
    fall_penalty: f64,
}

pub fn build(args: &BuildArgs) -> Result<Box<dyn Module>, ConfigError> {
    let c: Cfg = args.config.deserialize()?;
    if c.max_time <= 0.0 {
        return Err(ConfigError::at("max_time", "must be positive"));
    }
    Ok(Box::new(WalkingTaskModule {
        task: WalkingTask::new(TaskConfig {
            fall_angle_deg: c.fall_angle_deg,
            max_time: c.max_time,
            move_gain: c.move_gain,
            step_cost: c.step_cost,
            fall_penalty: c.fall_penalty,
        }),
        running: false,
        distance: 0.0,
        time: 0.0,
    }))
}

pub struct WalkingTaskModule {
    task: WalkingTask,
    running: bool,
    distance: f64,
    time: f64,
}

impl WalkingTaskModule {
    fn publish_report(&self, ctx: &mut dyn Context) {
        let fields = [
            self.distance,
            f64::from(u8::from(self.task.fell())),
            f64::from(u8::from(self.task.blew_up())),
            self.time,
        ];
        match ctx.published_mut(REPORT) {
            Value::Record(r) if r.len() == fields.len() => {
                for (slot, v) in r.iter_mut().zip(fields) {
                    slot.1 = v;
                }
            }
            other => {
                *other = Value::Record(
                    ["distance", "fell", "blowup", "time"]
                        .iter()
                        .zip(fields)
                        .map(|(k, v)| (k.to_string(), v))
                        .collect(),
                );
            }
        }
    }

    /// Publishes P(x) and the state, then emits the state.
    fn decide(&self, ctx: &mut dyn Context) -> Result<(), ModuleError> {
        let support = object::<BalanceReference>(ctx, REFERENCE, "reference")?.support;
        let x = self
            .task
            .state_vector(object::<Observation>(ctx, OBSERVATION, "observation")?);
        let sel = selectable(support).iter().map(|k| space_of(*k) as i64);
        match ctx.published_mut(SELECTABLE) {
            Value::IntList(v) => {
                v.clear();
                v.extend(sel);
            }
            other => *other = Value::IntList(sel.collect()),
        }
        ctx.publish(STATE, Value::Vector(x.to_vec()));
        ctx.emit(STATE_SIGNAL, Value::Vector(x.to_vec()));
        Ok(())
    }

    fn finish_action(&mut self, ctx: &mut dyn Context) -> Result<f64, ModuleError> {
        let support = object::<BalanceReference>(ctx, REFERENCE, "reference")?.support;
        Ok(self.task.finish_action(support))
    }
}

impl Module for WalkingTaskModule {
    fn start(&mut self, ctx: &mut dyn Context) -> Result<(), ModuleError> {
        self.publish_report(ctx);
        Ok(())
    }

    fn on_signal(
        &mut self,
        slot: usize,
        value: &Value,
        ctx: &mut dyn Context,
    ) -> Result<(), ModuleError> {
        match slot {
            EPISODE_START => {
                let obs = object::<Observation>(ctx, OBSERVATION, "observation")?;
                if obs.time != 0.0 {
                    return Err(ModuleError::new(format!(
                        "episode_start found the simulator at t = {} s: connect the simulator's `reset` to the episode start before the task's `episode_start`",
                        obs.time
                    )));
                }
                self.task.reset(obs);
                self.running = true;
                self.distance = 0.0;
                self.time = 0.0;
                self.publish_report(ctx);
                self.decide(ctx)?;
            }
            STEPPED => {
                if !self.running {
                    return Ok(());
                }
                let dt = value
                    .as_real()
                    .ok_or_else(|| ModuleError::bad_value("stepped", value))?;
                let obs = object::<Observation>(ctx, OBSERVATION, "observation")?;
                self.task.reward_step(obs, dt);
                if !self.task.is_done(obs) {
                    ctx.emit(NEXT_STEP, Value::Unit);
                    return Ok(());
                }
                // The episode ended during the running action: deliver its reward now.
                let d = self.task.distance(obs);
                self.distance = if d.is_finite() { d } else { 0.0 };
                self.time = obs.time;
                self.running = false;
                let r = self.finish_action(ctx)?;
                let fell = self.task.fell();
                self.publish_report(ctx);
                ctx.emit(REWARD, Value::Real(r));
                if !fell {
                    self.decide(ctx)?;
                }
                ctx.emit(END_OF_EPISODE, Value::Bool(fell));
            }
            ACTION_DONE => {
                if !self.running {
                    return Ok(());
                }
                let r = self.finish_action(ctx)?;
                // The report follows the episode action by action (decision logs read it).
                let obs = object::<Observation>(ctx, OBSERVATION, "observation")?;
                let d = self.task.distance(obs);
                self.distance = if d.is_finite() { d } else { 0.0 };
                self.time = obs.time;
                self.publish_report(ctx);
                ctx.emit(REWARD, Value::Real(r));
                self.decide(ctx)?;
            }
            _ => return Err(ModuleError::bad_value("?", value)),
        }
        Ok(())
    }
}
