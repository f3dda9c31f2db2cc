//! Mountain car (Sutton & Barto, *Reinforcement Learning*, 2nd ed., §10.1):
//! v ← clip(v + 0.001·F − 0.0025·cos(3x), ±0.07), x ← x + v; at the left wall x = −1.2 the car
//! stops (v = 0); reaching x ≥ 0.5 is the goal (terminal). Reward −1 per step. Starts at
//! x ∈ U[−0.6, −0.4), v = 0.
//!
//! The force F comes from an action: a discrete action `index` 0, 1, 2 means F = −1, 0, +1; an
//! action with `params` means F = `params[0]` clipped to [−1, 1] (continuous force).

use rand::Rng;
use skyrs_api::{Action, BuildArgs, ConfigError, Module, ModuleConfig, ModuleRng, ModuleSpec};
use skyrs_modules_core::task::{EpisodicTask, Report, Step, TaskModule, task_spec};

pub const X_MIN: f64 = -1.2;
pub const X_GOAL: f64 = 0.5;
pub const V_MAX: f64 = 0.07;

/// The car, without ports.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MountainCar {
    pub x: f64,
    pub v: f64,
}

impl MountainCar {
    pub fn start(rng: &mut impl Rng) -> Self {
        Self {
            x: rng.random_range(-0.6..-0.4),
            v: 0.0,
        }
    }

    /// One step with force `force` (clipped to [−1, 1]); returns whether the goal was reached.
    pub fn step(&mut self, force: f64) -> bool {
        let f = force.clamp(-1.0, 1.0);
        self.v = (self.v + 0.001 * f - 0.0025 * (3.0 * self.x).cos()).clamp(-V_MAX, V_MAX);
        self.x += self.v;
        if self.x <= X_MIN {
            self.x = X_MIN;
            self.v = 0.0;
        }
        self.x >= X_GOAL
    }

    /// The force an action means.
    pub fn force(action: &Action) -> f64 {
        match action.params.first() {
            Some(f) => *f,
            None => action.index.min(2) as f64 - 1.0,
        }
    }
}

/// MountainCarTask's configuration.
#[derive(skyrs_api::ModuleConfig, serde::Deserialize)]
struct Cfg {
    /// steps after which an episode is cut off
    #[config(default = 1000)]
    max_steps: i64,
    /// start at x ∈ U[−0.6, −0.4) (false: x = −0.5)
    #[config(default = true)]
    random_start: bool,
}

pub fn spec() -> ModuleSpec {
    task_spec::<MountainCarTask, Cfg>(
        "MountainCarTask",
        "Mountain car (Sutton & Barto): state (x, v); actions: discrete index 0/1/2 = force −1/0/+1, or a continuous force in params[0] (clipped to [−1, 1]). Reward −1 per step; x ≥ 0.5 is terminal; cut off after max_steps. After each action: reward, then state (unless terminal), then end_of_episode if it ended. Reports steps and goal (1/0).",
    )
}

pub fn build(args: &BuildArgs) -> Result<Box<dyn Module>, ConfigError> {
    let cfg = Cfg::from_config(args.config)?;
    if cfg.max_steps < 1 {
        return Err(ConfigError::at("max_steps", "must be at least 1"));
    }
    let task = MountainCarTask {
        car: MountainCar { x: -0.5, v: 0.0 },
        random_start: cfg.random_start,
        goal: false,
    };
    Ok(Box::new(TaskModule::new(
        task,
        cfg.max_steps as u64,
        args.seed,
    )))
}

/// The mountain car as an episodic task.
pub struct MountainCarTask {
    car: MountainCar,
    random_start: bool,
    goal: bool,
}

impl EpisodicTask for MountainCarTask {
    type State = Vec<f64>;
    type Action = Action;

    fn reset(&mut self, rng: &mut ModuleRng) {
        self.car = if self.random_start {
            MountainCar::start(rng)
        } else {
            MountainCar { x: -0.5, v: 0.0 }
        };
        self.goal = false;
    }

    fn state(&self) -> Vec<f64> {
        vec![self.car.x, self.car.v]
    }

    fn step(&mut self, action: &Action) -> Result<Step, String> {
        let force = MountainCar::force(action);
        if !force.is_finite() {
            return Err(format!("force {force} is not a number"));
        }
        self.goal = self.car.step(force);
        Ok(Step {
            reward: -1.0,
            terminal: self.goal,
        })
    }

    fn report(&self, steps: u64, report: &mut Report<'_>) {
        report.set("steps", steps as f64);
        report.set("goal", f64::from(u8::from(self.goal)));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn full_throttle_alone_does_not_climb_but_rocking_does() {
        let mut car = MountainCar { x: -0.5, v: 0.0 };
        assert!(
            !(0..500).any(|_| car.step(1.0)),
            "the engine is too weak to drive straight up"
        );
        let mut car = MountainCar { x: -0.5, v: 0.0 };
        // bang-bang on the sign of v reaches the goal
        let steps = (1..1000).find(|_| {
            let f = if car.v >= 0.0 { 1.0 } else { -1.0 };
            car.step(f)
        });
        assert!(steps.is_some_and(|s| s < 200), "{steps:?}");
    }

    #[test]
    fn the_left_wall_stops_the_car() {
        let mut car = MountainCar { x: -1.19, v: -0.05 };
        car.step(-1.0);
        assert_eq!((car.x, car.v), (X_MIN, 0.0));
    }
}
