//! `ScriptedGait`: the hand-designed gait over the primitives, as a policy module (the
//! reproducible MANUAL baseline).

use skyrs_api::{
    BuildArgs, ConfigError, Context, Module, ModuleConfig, ModuleError, ModuleSpec, PortContext,
    PortType, Ports, Value,
};
use skyrs_humanoid::{GaitConfig, Observation, ScriptedGait};

use crate::{object, stance_mode, to_port_action};

#[derive(Ports)]
enum Port {
    /// a decision is needed (the task's state); emits the action
    #[port(slot, Vector, required)]
    State,
    /// forget the swing-foot target of the last episode
    #[port(slot, Any)]
    EpisodeStart,
    /// the simulator's observation
    #[port(input, PortType::object::<Observation>(), required)]
    Observation,
    /// the chosen action
    #[port(signal, Action)]
    Action,
}

pub fn spec() -> ModuleSpec {
    ModuleSpec::declare::<Port, GaitCfg>(
        "ScriptedGait",
        "A hand-designed gait (the MANUAL baseline): in double stance shift onto the front foot (the left first); in single stance move the swing sole in sf steps to `step_length` ahead of the stance sole at `width`, then put it down. Like a keyboard operator it looks at the robot (the observation), not only at the state.",
    )
}

/// The gait's config keys (shared with `KeyboardGait`, which falls back to the gait).
#[derive(ModuleConfig, serde::Deserialize)]
pub(crate) struct GaitCfg {
    /// where the swing sole is put, ahead of the stance sole (m)
    #[config(default = GaitConfig::default().step_length)]
    step_length: f64,
    /// lateral distance between the soles (m)
    #[config(default = GaitConfig::default().width)]
    width: f64,
    /// largest |dx| or |dy| of one sf action (m)
    #[config(default = GaitConfig::default().sf_step)]
    sf_step: f64,
    /// distance from the swing-foot goal at which the foot is put down (m)
    #[config(default = GaitConfig::default().tolerance)]
    tolerance: f64,
}

impl GaitCfg {
    pub(crate) fn config(&self) -> Result<GaitConfig, ConfigError> {
        if self.sf_step <= 0.0 {
            return Err(ConfigError::at("sf_step", "must be positive"));
        }
        Ok(GaitConfig {
            step_length: self.step_length,
            width: self.width,
            sf_step: self.sf_step,
            tolerance: self.tolerance,
        })
    }
}

pub fn build(args: &BuildArgs) -> Result<Box<dyn Module>, ConfigError> {
    let c = GaitCfg::from_config(args.config)?;
    Ok(Box::new(ScriptedGaitModule {
        gait: ScriptedGait::new(c.config()?),
    }))
}

pub struct ScriptedGaitModule {
    gait: ScriptedGait,
}

/// The gait's action for `state` (its stance mode, read as arriving on `state_port`) and the
/// observation on input `observation`.
pub(crate) fn gait_action(
    gait: &mut ScriptedGait,
    state_port: impl Ports,
    state: &Value,
    ctx: &dyn Context,
    observation: impl Ports,
) -> Result<skyrs_api::Action, ModuleError> {
    let mode = stance_mode(state_port, state)?;
    let obs = object::<Observation>(ctx, observation)?;
    Ok(to_port_action(gait.act(mode, obs)))
}

impl Module for ScriptedGaitModule {
    fn on_signal(
        &mut self,
        slot: usize,
        value: &Value,
        ctx: &mut dyn Context,
    ) -> Result<(), ModuleError> {
        match Port::of(slot)? {
            Port::State => {
                let a = gait_action(&mut self.gait, Port::State, value, ctx, Port::Observation)?;
                ctx.send(Port::Action, a);
            }
            Port::EpisodeStart => self.gait.reset(),
            other => return Err(other.unhandled()),
        }
        Ok(())
    }
}
