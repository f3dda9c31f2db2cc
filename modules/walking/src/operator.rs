//! `OperatorGait`: a model of the paper's MANUAL baseline — a person walking the robot with a
//! keyboard over the same primitives the learners use, the best of 30 trials.
//!
//! With no person at hand, the 30 trials are 30 deterministic operator variants, one per
//! episode (episode e plays variant e mod 30). An operator presses only keys that are actions
//! of the discrete learners' 3 × 3 sf grid — "forward" is the grid point (+`step`, 0), "wait"
//! the centre (0, 0) — plus to-L, to-R and down, and looks at nothing but the stance mode, as
//! a person watching the robot would. Variant v = 5 (k − 1) + p, for k = 1…6 and p = 0…4:
//!
//! - in double stance: shift onto the foot that was put down last (the left one first), so the
//!   other foot swings;
//! - in single stance: press forward k times (⌈k/2⌉ on the very first step, when the feet are
//!   side by side), then wait p times, then put the foot down. The swing foot, which starts
//!   ⌈k/2⌉·`step` behind the stance foot after the first step, so travels k·`step` and lands
//!   about k·`step`/2 ahead of it.
//!
//! So k sets the step length (2.5 to 15 cm ahead of the stance foot with the grid's 5 cm) and
//! p the pause before the foot comes down. The MANUAL line is the best episode return of the
//! 30.

use skyrs_api::{
    BuildArgs, ConfigError, Context, Module, ModuleConfig, ModuleError, ModuleSpec, PortContext,
    Ports, Value,
};
use skyrs_humanoid::Support;
use skyrs_humanoid::primitives::Action as Primitive;

use crate::{stance_mode, to_port_action};

#[derive(Ports)]
enum Port {
    /// a decision is needed (the task's state, whose first entry is the stance mode); emits the action
    #[port(slot, Vector, required)]
    State,
    /// an episode starts; its number picks the variant (connect the manager's episode_start)
    #[port(slot, Int, required)]
    EpisodeStart,
    /// the chosen action
    #[port(signal, Action)]
    Action,
}

#[derive(ModuleConfig, serde::Deserialize)]
struct Cfg {
    /// the forward key's move (m): the sf grid's spacing (prims.sf_grid_max)
    #[config(default = 0.05)]
    step: f64,
}

/// Forward presses per step: 1..=MAX_PRESSES.
const MAX_PRESSES: u32 = 6;
/// Waits before the foot comes down: 0..PAUSES.
const PAUSES: u32 = 5;
/// Operator variants (trials).
pub const VARIANTS: u32 = MAX_PRESSES * PAUSES;

pub fn spec() -> ModuleSpec {
    ModuleSpec::declare::<Port, Cfg>(
        "OperatorGait",
        "A keyboard operator over the learners' own actions (to-L, to-R, down, and the sf grid points forward (+step, 0) and wait (0, 0)), seeing only the stance mode: episode e plays operator variant v = e mod 30, with k = v / 5 + 1 forward presses per step (half on the first) and p = v mod 5 waits before putting the foot down. The paper's MANUAL line is the best return of its 30 keyboard trials: run 30 episodes and take the best.",
    )
}

pub fn build(args: &BuildArgs) -> Result<Box<dyn Module>, ConfigError> {
    let c = Cfg::from_config(args.config)?;
    if !(c.step > 0.0 && c.step.is_finite()) {
        return Err(ConfigError::at("step", "must be a positive length"));
    }
    Ok(Box::new(OperatorGait::new(c.step, 0)))
}

/// One operator variant walking one episode.
#[derive(Clone, Debug, PartialEq)]
pub struct OperatorGait {
    step: f64,
    presses: u32,
    pauses: u32,
    /// Keys pressed so far in the current single stance.
    pressed: u32,
    /// Steps taken so far in the episode (the first is half as long).
    steps: u32,
    /// The foot to stand on at the next weight shift.
    next_stance: Support,
}

impl OperatorGait {
    /// Variant `v` (taken mod 30) with forward moves of `step`.
    pub fn new(step: f64, variant: u32) -> Self {
        let v = variant % VARIANTS;
        Self {
            step,
            presses: v / PAUSES + 1,
            pauses: v % PAUSES,
            pressed: 0,
            steps: 0,
            next_stance: Support::Left,
        }
    }

    /// (forward presses per step, waits before down).
    pub fn variant(&self) -> (u32, u32) {
        (self.presses, self.pauses)
    }

    /// The key for the current stance mode.
    pub fn act(&mut self, mode: Support) -> Primitive {
        match mode {
            Support::Double => {
                self.pressed = 0;
                match self.next_stance {
                    Support::Right => Primitive::ToRight,
                    _ => Primitive::ToLeft,
                }
            }
            stance => {
                let forward = if self.steps == 0 {
                    self.presses.div_ceil(2)
                } else {
                    self.presses
                };
                self.pressed += 1;
                if self.pressed <= forward {
                    Primitive::MoveSwing {
                        dx: self.step,
                        dy: 0.0,
                    }
                } else if self.pressed <= forward + self.pauses {
                    Primitive::MoveSwing { dx: 0.0, dy: 0.0 }
                } else {
                    self.steps += 1;
                    // The foot now put down is the front one: stand on it next.
                    self.next_stance = match stance {
                        Support::Left => Support::Right,
                        _ => Support::Left,
                    };
                    Primitive::Down
                }
            }
        }
    }
}

impl Module for OperatorGait {
    fn on_signal(
        &mut self,
        slot: usize,
        value: &Value,
        ctx: &mut dyn Context,
    ) -> Result<(), ModuleError> {
        match Port::of(slot)? {
            Port::State => {
                let mode = stance_mode(Port::State, value)?;
                let a = self.act(mode);
                ctx.send(Port::Action, to_port_action(a));
            }
            Port::EpisodeStart => {
                let episode = value.as_int().unwrap_or(0).max(0) as u32;
                *self = OperatorGait::new(self.step, episode);
            }
            other => return Err(other.unhandled()),
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn keys(variant: u32, modes: &[Support]) -> Vec<Primitive> {
        let mut g = OperatorGait::new(0.05, variant);
        modes.iter().map(|&m| g.act(m)).collect()
    }

    /// Variant 11 = (k 3, p 1): first step ⌈3/2⌉ = 2 forward, 1 wait, down; then onto the right
    /// foot (the one put down), 3 forward, 1 wait, down; then onto the left.
    #[test]
    fn a_variant_presses_its_keys_in_order() {
        use Support::{Double as D, Left as L, Right as R};
        let fwd = Primitive::MoveSwing { dx: 0.05, dy: 0.0 };
        let wait = Primitive::MoveSwing { dx: 0.0, dy: 0.0 };
        assert_eq!(OperatorGait::new(0.05, 11).variant(), (3, 1));
        let got = keys(11, &[D, L, L, L, L, D, R, R, R, R, R, D]);
        let want = vec![
            Primitive::ToLeft,
            fwd,
            fwd,
            wait,
            Primitive::Down,
            Primitive::ToRight,
            fwd,
            fwd,
            fwd,
            wait,
            Primitive::Down,
            Primitive::ToLeft,
        ];
        assert_eq!(got, want);
    }

    #[test]
    fn thirty_distinct_variants_cover_every_press_and_pause_count() {
        let mut seen: Vec<(u32, u32)> = (0..VARIANTS)
            .map(|v| OperatorGait::new(0.05, v).variant())
            .collect();
        seen.sort_unstable();
        seen.dedup();
        assert_eq!(seen.len(), 30);
        assert_eq!(seen.first(), Some(&(1, 0)));
        assert_eq!(seen.last(), Some(&(6, 4)));
        assert_eq!(OperatorGait::new(0.05, 30), OperatorGait::new(0.05, 0));
    }
}
