//! `Balancer`: the embedded primitive balancing controller as a module.

use std::sync::Arc;

use skyrs_api::{
    BuildArgs, ConfigError, Context, Module, ModuleConfig, ModuleError, ModuleSpec, PortContext,
    PortType, Ports, Value,
};
use skyrs_humanoid::{BalanceReference, Balancer, BalancerConfig, JointTargets, Observation};

use crate::{Robot, object};

#[derive(Ports)]
enum Port {
    /// compute `targets` for the next physics step, then emit `updated` (connect the primitives' `drive`)
    #[port(slot, Any)]
    Update,
    /// forget the latched feet and filters (connect the manager's episode_start, after the simulator's reset)
    #[port(slot, Any)]
    Reset,
    /// the simulator's observation
    #[port(input, PortType::object::<Observation>(), required)]
    Observation,
    /// support mode, CoM offset and swing-foot position (the primitives' `reference`)
    #[port(input, PortType::object::<BalanceReference>(), required)]
    Reference,
    /// model, dt and gravity (the simulator's `robot`)
    #[port(input, PortType::object::<Robot>(), required)]
    Robot,
    /// joint PD targets, updated in place
    #[port(out, PortType::object::<JointTargets>())]
    Targets,
    /// targets are ready (connect the simulator's `step`)
    #[port(signal, Unit)]
    Updated,
}

#[derive(ModuleConfig, serde::Deserialize)]
struct Cfg {
    /// torso height above the ground (m)
    #[config(default = BalancerConfig::default().stand_height)]
    stand_height: f64,
    /// PD stiffness per leg joint: hip yaw, hip roll, hip pitch, knee, ankle pitch, ankle roll (N m/rad)
    #[config(default = BalancerConfig::default().kp.to_vec())]
    kp: Vec<f64>,
    /// PD damping per leg joint (N m s/rad)
    #[config(default = BalancerConfig::default().kd.to_vec())]
    kd: Vec<f64>,
    /// add the weight-support and swing-leg gravity feed-forward
    #[config(default = BalancerConfig::default().feedforward)]
    feedforward: bool,
    /// time constant of the filtered CoM-torso offset (s)
    #[config(default = BalancerConfig::default().com_offset_tau)]
    com_offset_tau: f64,
    /// seconds of CoM velocity error subtracted from the torso target (sway damping)
    #[config(default = BalancerConfig::default().com_velocity_gain)]
    com_velocity_gain: f64,
    /// fastest change of a leg's weight share (1/s)
    #[config(default = BalancerConfig::default().load_rate)]
    load_rate: f64,
    /// gain factor of an unloaded leg in double stance
    #[config(default = BalancerConfig::default().double_stance_min_gain)]
    double_stance_min_gain: f64,
    /// fastest change of gain factors and swing-frame blend (1/s)
    #[config(default = BalancerConfig::default().blend_rate)]
    blend_rate: f64,
    /// time constant with which stance anchors follow the measured feet (s)
    #[config(default = BalancerConfig::default().anchor_tau)]
    anchor_tau: f64,
    /// walking direction (yaw, rad) of the torso and swing foot
    #[config(default = BalancerConfig::default().heading)]
    heading: f64,
    /// fastest the CoM target may move (m/s)
    #[config(default = BalancerConfig::default().max_com_speed)]
    max_com_speed: f64,
    /// leg IK iterations per step
    #[config(default = BalancerConfig::default().ik_iterations as i64)]
    ik_iterations: i64,
}

pub fn spec() -> ModuleSpec {
    ModuleSpec::declare::<Port, Cfg>(
        "Balancer",
        "The embedded primitive balancing controller: regulates the CoM to the centre of the support region given by `reference` (both feet, or the stance foot) and tracks the commanded swing-foot position; computes joint PD targets with weight-support feed-forward. It does not plan swing motions: a fast swing can still topple the robot.",
    )
}

pub fn build(args: &BuildArgs) -> Result<Box<dyn Module>, ConfigError> {
    let c = Cfg::from_config(args.config)?;
    let six = |v: &[f64], key: &str| -> Result<[f64; 6], ConfigError> {
        v.try_into()
            .map_err(|_| ConfigError::at(key, format!("needs 6 values, got {}", v.len())))
    };
    if c.ik_iterations < 1 {
        return Err(ConfigError::at("ik_iterations", "must be at least 1"));
    }
    let config = BalancerConfig {
        stand_height: c.stand_height,
        kp: six(&c.kp, "kp")?,
        kd: six(&c.kd, "kd")?,
        feedforward: c.feedforward,
        com_offset_tau: c.com_offset_tau,
        com_velocity_gain: c.com_velocity_gain,
        load_rate: c.load_rate,
        double_stance_min_gain: c.double_stance_min_gain,
        blend_rate: c.blend_rate,
        anchor_tau: c.anchor_tau,
        heading: c.heading,
        max_com_speed: c.max_com_speed,
        ik_iterations: c.ik_iterations as usize,
        ..BalancerConfig::default()
    };
    Ok(Box::new(BalancerModule {
        config,
        inner: None,
    }))
}

/// The module; the controller is built on first use from the simulator's `robot`.
pub struct BalancerModule {
    config: BalancerConfig,
    inner: Option<(Balancer, f64)>,
}

impl BalancerModule {
    fn inner(&mut self, ctx: &dyn Context) -> Result<&mut (Balancer, f64), ModuleError> {
        if self.inner.is_none() {
            let robot = object::<Robot>(ctx, Port::Robot)?;
            let config = BalancerConfig {
                gravity: robot.gravity,
                ..self.config.clone()
            };
            self.inner = Some((Balancer::new(&robot.model, config), robot.dt));
        }
        Ok(self.inner.as_mut().expect("just built"))
    }
}

impl Module for BalancerModule {
    fn on_signal(
        &mut self,
        slot: usize,
        _: &Value,
        ctx: &mut dyn Context,
    ) -> Result<(), ModuleError> {
        match Port::of(slot)? {
            Port::Update => {
                // Take the published targets out so they can be written while the inputs are
                // read; they go back in place (no allocation after the first step).
                let mut out = std::mem::take(ctx.set_mut(Port::Targets));
                if out.downcast_mut::<JointTargets>().is_none() {
                    let n = object::<Robot>(ctx, Port::Robot)?.model.joints.len();
                    out = Value::Object(Arc::new(JointTargets::new(n)));
                }
                let result = (|| {
                    let (balancer, dt) = self.inner(ctx)?;
                    let obs = object::<Observation>(ctx, Port::Observation)?;
                    let reference = object::<BalanceReference>(ctx, Port::Reference)?;
                    let targets = out.downcast_mut::<JointTargets>().expect("checked above");
                    balancer.compute(obs, reference, *dt, targets);
                    Ok::<(), ModuleError>(())
                })();
                *ctx.set_mut(Port::Targets) = out;
                result?;
                ctx.send(Port::Updated, ());
            }
            Port::Reset => self.inner(ctx)?.0.reset(),
            other => return Err(other.unhandled()),
        }
        Ok(())
    }
}
