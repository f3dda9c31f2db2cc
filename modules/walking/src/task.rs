//! `WalkingTask`: state (11), selectable sets (12), reward (13) integrated over each action,
//! falls and the 75 s limit, as a module.

use skyrs_api::{
    BuildArgs, ConfigError, Context, Module, ModuleConfig, ModuleError, ModuleSpec, PortContext,
    PortType, Ports, ProviderSlot, Value, expect,
};
use skyrs_humanoid::primitives::selectable;
use skyrs_humanoid::{BalanceReference, Observation, TaskConfig, WalkingTask};
use skyrs_modules_core::task::{TaskPort, after_action, publish_report};

use crate::{object, space_of};

/// The task ports of the protocol (modules/core's `task`), and what an asynchronous action
/// needs: the physics steps it runs for, its end, and what the task reads.
#[derive(Ports)]
enum Port {
    /// the task side of the protocol: episode_start (from the reset observation: after the
    /// simulator's reset), the state (11) and P(x) of (12), the reward (13) of each action,
    /// end_of_episode (true after a fall, false at the time limit), and the report
    #[port(flatten)]
    Task(TaskPort),
    /// a physics step of dt (payload) was taken: add r dt, detect falls and the time limit (connect the simulator's `stepped`)
    #[port(slot, Real, required)]
    Stepped,
    /// the running action ended: emit its reward and the next state (connect the primitives' `action_done`)
    #[port(slot, Any, required)]
    ActionDone,
    /// the simulator's observation
    #[port(input, PortType::object::<Observation>(), required)]
    Observation,
    /// the primitives' reference (its support mode is the stance mode)
    #[port(input, PortType::object::<BalanceReference>(), required)]
    Reference,
    /// the episode goes on after this physics step (connect the primitives' `stepped`)
    #[port(signal, Unit)]
    NextStep,
}

#[derive(ModuleConfig, serde::Deserialize)]
struct Cfg {
    /// a fall: |roll| or |pitch| of the torso above this (degrees)
    #[config(default = TaskConfig::default().fall_angle_deg)]
    fall_angle_deg: f64,
    /// the episode ends when the time exceeds this (s)
    #[config(default = TaskConfig::default().max_time)]
    max_time: f64,
    /// reward per metre of forward CoM motion (13b)
    #[config(default = TaskConfig::default().move_gain)]
    move_gain: f64,
    /// cost per second (13c)
    #[config(default = TaskConfig::default().step_cost)]
    step_cost: f64,
    /// penalty for falling (13d)
    #[config(default = TaskConfig::default().fall_penalty)]
    fall_penalty: f64,
}

pub fn spec() -> ModuleSpec {
    let mut spec = ModuleSpec::declare::<Port, Cfg>(
        "WalkingTask",
        "The walking task: state (11) x = (mode_st, x_cm, y_cm, mode_pst) with modes left = +1, double = 0, right = -1 and the CoM relative to the midpoint of the soles; P(x) of (12) on `selectable` (0 = chst, 1 = dwnft, 2 = sf); reward (13) r = move_gain v_x dt - step_cost dt, - fall_penalty on a fall, summed over each action. After each action: reward, then state (also when cut off by max_time), then end_of_episode(true on a fall, false at the time limit) if the episode ended.",
    );
    // The first state is read from the observation: the simulator must be reset first.
    spec.ports[Port::from(TaskPort::EpisodeStart).index()]
        .after
        .push(ProviderSlot {
            input: "observation",
            slot: "reset",
        });
    spec
}

pub fn build(args: &BuildArgs) -> Result<Box<dyn Module>, ConfigError> {
    let c = Cfg::from_config(args.config)?;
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
    /// distance, fell, blowup and time of the episode so far.
    fn publish_report(&self, ctx: &mut dyn Context) {
        publish_report(ctx, Port::from(TaskPort::Report), |report| {
            report.set("distance", self.distance);
            report.set("fell", f64::from(u8::from(self.task.fell())));
            report.set("blowup", f64::from(u8::from(self.task.blew_up())));
            report.set("time", self.time);
        });
    }

    /// Publishes P(x) and the state (11) x.
    fn publish_state(&self, ctx: &mut dyn Context) -> Result<Vec<f64>, ModuleError> {
        let support = object::<BalanceReference>(ctx, Port::Reference)?.support;
        let x = self
            .task
            .state_vector(object::<Observation>(ctx, Port::Observation)?);
        let sel = selectable(support).iter().map(|k| space_of(*k) as i64);
        match ctx.set_mut(Port::from(TaskPort::Selectable)) {
            Value::IntList(v) => {
                v.clear();
                v.extend(sel);
            }
            other => *other = Value::IntList(sel.collect()),
        }
        ctx.set(Port::from(TaskPort::State), x.to_vec());
        Ok(x.to_vec())
    }

    fn finish_action(&mut self, ctx: &mut dyn Context) -> Result<f64, ModuleError> {
        let support = object::<BalanceReference>(ctx, Port::Reference)?.support;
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
        match Port::of(slot)? {
            Port::Task(TaskPort::EpisodeStart) => {
                let obs = object::<Observation>(ctx, Port::Observation)?;
                // The graph builder has checked the wiring (`after = observation.reset`); this
                // checks the provider keeps its side: a `reset` that really returns to t = 0.
                // It matters for observations from a module other than HumanoidSimulator (a
                // plugin's) and for a task driven outside an agent, as in a unit test.
                if obs.time != 0.0 {
                    return Err(ModuleError::new(format!(
                        "episode_start found the observation at t = {} s, not 0: the module feeding `observation` must be back at t = 0 after its `reset`",
                        obs.time
                    )));
                }
                self.task.reset(obs);
                self.running = true;
                self.distance = 0.0;
                self.time = 0.0;
                self.publish_report(ctx);
                let x = self.publish_state(ctx)?;
                ctx.send(Port::from(TaskPort::StateSignal), x);
            }
            Port::Stepped => {
                if !self.running {
                    return Ok(());
                }
                let dt: f64 = expect(Port::Stepped, value)?;
                let obs = object::<Observation>(ctx, Port::Observation)?;
                self.task.reward_step(obs, dt);
                if !self.task.is_done(obs) {
                    ctx.send(Port::NextStep, ());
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
                // A fall is terminal: no next state.
                let x = if fell {
                    Vec::new()
                } else {
                    self.publish_state(ctx)?
                };
                after_action::<Port>(ctx, r, x, Some(fell));
            }
            Port::ActionDone => {
                if !self.running {
                    return Ok(());
                }
                let r = self.finish_action(ctx)?;
                // The report follows the episode action by action (decision logs read it).
                let obs = object::<Observation>(ctx, Port::Observation)?;
                let d = self.task.distance(obs);
                self.distance = if d.is_finite() { d } else { 0.0 };
                self.time = obs.time;
                self.publish_report(ctx);
                let x = self.publish_state(ctx)?;
                after_action::<Port>(ctx, r, x, None);
            }
            other => return Err(other.unhandled()),
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use skyrs_api::testing::{TestContext, build_with_defaults};
    use skyrs_humanoid::{JointTargets, Model, SimConfig, Simulator};
    use std::sync::Arc;

    /// Outside an agent nothing checked the order: a task started on an observation that was
    /// not reset still refuses, naming the time it found.
    #[test]
    fn an_episode_start_on_an_observation_not_reset_is_refused() {
        let model = Model::bundled();
        let joints = model.joints.len();
        let mut sim = Simulator::new(model, SimConfig::default());
        sim.step(&JointTargets::new(joints));
        let t = sim.observation().time;
        assert!(t > 0.0);
        let mut task = build_with_defaults(&spec(), build, "task", &[]);
        let mut ctx = TestContext::new();
        ctx.inputs.insert(
            Port::Observation.index(),
            Value::Object(Arc::new(sim.observation().clone())),
        );
        let e = task
            .on_signal(
                Port::from(TaskPort::EpisodeStart).index(),
                &Value::Int(0),
                &mut ctx,
            )
            .unwrap_err();
        assert_eq!(
            e.to_string(),
            format!(
                "episode_start found the observation at t = {t} s, not 0: the module feeding `observation` must be back at t = 0 after its `reset`"
            )
        );
        assert!(ctx.emitted.is_empty(), "no first state");
    }
}
