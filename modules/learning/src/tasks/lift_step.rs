//! `LiftStepTask`: a small task in the shape of the walking task, whose state decides which
//! sub-action spaces are selectable, to validate the structured FA before the humanoid.
//!
//! A "foot" is down (mode 0) or lifted (mode 1), with a swing displacement f ∈ [0, 1] and a
//! travelled distance d. State x = (mode, f, d).
//! - mode 0: P(x) = {0}; sub-space 0 = {0: lift (→ mode 1, f = 0), 1: wait}.
//! - mode 1: P(x) = {1, 2}; sub-space 1 = {0: put down (d += f, f = 0, → mode 0)};
//!   sub-space 2 = a continuous move Δ = `params[0]` clipped to [−max_move, max_move],
//!   f ← clip(f + Δ, 0, 1).
//!
//! Every action costs `step_cost`; putting the foot down with d ≥ `goal_distance` adds
//! `goal_reward` and ends the episode (terminal). Cut off after `max_steps`.
//!
//! With the defaults (max_move 0.5, goal 2, cost 0.1, reward 1) the optimal policy is two
//! cycles of lift, +0.5, +0.5, down: 8 actions, return 1 − 0.8 = 0.2 (see [`optimal_return`]).

use skyrs_api::{Action, BuildArgs, ConfigError, Module, ModuleConfig, ModuleRng, ModuleSpec};
use skyrs_modules_core::task::{EpisodicTask, Report, Step, TaskModule, task_spec};

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LiftStep {
    pub max_move: f64,
    pub goal_distance: f64,
    pub step_cost: f64,
    pub goal_reward: f64,
    pub lifted: bool,
    pub f: f64,
    pub d: f64,
}

impl LiftStep {
    pub fn state(&self) -> [f64; 3] {
        [f64::from(u8::from(self.lifted)), self.f, self.d]
    }

    pub fn selectable(&self) -> &'static [i64] {
        if self.lifted { &[1, 2] } else { &[0] }
    }

    /// Applies (space, index, Δ); returns (reward, reached the goal). An action of a sub-space
    /// that is not selectable is an error.
    pub fn step(&mut self, space: usize, index: usize, delta: f64) -> Result<(f64, bool), String> {
        let mut reward = -self.step_cost;
        match (self.lifted, space) {
            (false, 0) => {
                if index == 0 {
                    self.lifted = true;
                    self.f = 0.0;
                }
            }
            (true, 1) => {
                self.d += self.f;
                self.f = 0.0;
                self.lifted = false;
                if self.d >= self.goal_distance - 1e-9 {
                    reward += self.goal_reward;
                    return Ok((reward, true));
                }
            }
            (true, 2) => {
                let m = delta.clamp(-self.max_move, self.max_move);
                self.f = (self.f + m).clamp(0.0, 1.0);
            }
            _ => {
                return Err(format!(
                    "sub-space {space} is not selectable in mode {}",
                    u8::from(self.lifted)
                ));
            }
        }
        Ok((reward, false))
    }
}

/// The best return: cycles of (lift, ⌈1/max_move⌉ moves, down) moving 1 each, the last cycle
/// only as far as needed. Returns (actions, return) of the best plan.
pub fn optimal_return(t: &LiftStep) -> (usize, f64) {
    let mut best = (usize::MAX, f64::NEG_INFINITY);
    // Try every per-cycle move count k (distance per cycle min(1, k·max_move)).
    for k in 1..=((1.0 / t.max_move).ceil() as usize) {
        let per = (k as f64 * t.max_move).min(1.0);
        let cycles = (t.goal_distance / per - 1e-9).ceil() as usize;
        let actions = cycles * (k + 2);
        if actions < best.0 {
            best = (actions, t.goal_reward - t.step_cost * actions as f64);
        }
    }
    best
}

/// LiftStepTask's configuration.
#[derive(skyrs_api::ModuleConfig, serde::Deserialize)]
struct Cfg {
    /// largest swing move |Δ|
    #[config(default = 0.5)]
    max_move: f64,
    /// distance that ends the episode
    #[config(default = 2.0)]
    goal_distance: f64,
    /// cost of every action
    #[config(default = 0.1)]
    step_cost: f64,
    /// reward on reaching the goal
    #[config(default = 1.0)]
    goal_reward: f64,
    /// actions after which an episode is cut off
    #[config(default = 50)]
    max_steps: i64,
}

pub fn spec() -> ModuleSpec {
    task_spec::<LiftStepTask, Cfg>(
        "LiftStepTask",
        "Toy task for the structured FA: state (mode, f, d); mode 0 (foot down): P = {0} with sub-space 0 = {lift, wait}; mode 1 (lifted): P = {1, 2} with sub-space 1 = {put down (d += f)} and sub-space 2 = continuous swing Δ ∈ [−max_move, max_move]. Each action costs step_cost; d ≥ goal_distance on put-down gives goal_reward and ends. Defaults: optimum 8 actions, return 0.2. Actions: space 0/1 discrete, space 2 with params[0] = Δ. Reports steps, distance and goal (1/0).",
    )
}

pub fn build(args: &BuildArgs) -> Result<Box<dyn Module>, ConfigError> {
    let c = Cfg::from_config(args.config)?;
    if c.max_move <= 0.0 || c.max_move.is_nan() {
        return Err(ConfigError::at("max_move", "must be positive"));
    }
    if c.max_steps < 1 {
        return Err(ConfigError::at("max_steps", "must be at least 1"));
    }
    let world = LiftStep {
        max_move: c.max_move,
        goal_distance: c.goal_distance,
        step_cost: c.step_cost,
        goal_reward: c.goal_reward,
        lifted: false,
        f: 0.0,
        d: 0.0,
    };
    let task = LiftStepTask {
        world,
        initial: world,
        goal: false,
    };
    Ok(Box::new(TaskModule::new(
        task,
        c.max_steps as u64,
        args.seed,
    )))
}

/// The toy as an episodic task.
pub struct LiftStepTask {
    world: LiftStep,
    initial: LiftStep,
    goal: bool,
}

impl EpisodicTask for LiftStepTask {
    type State = Vec<f64>;
    type Action = Action;

    fn reset(&mut self, _: &mut ModuleRng) {
        self.world = self.initial;
        self.goal = false;
    }

    fn state(&self) -> Vec<f64> {
        self.world.state().to_vec()
    }

    fn selectable(&self) -> Option<Vec<i64>> {
        Some(self.world.selectable().to_vec())
    }

    fn step(&mut self, a: &Action) -> Result<Step, String> {
        let delta = a.params.first().copied().unwrap_or(0.0);
        let (reward, goal) = self.world.step(a.space, a.index, delta)?;
        self.goal = goal;
        Ok(Step {
            reward,
            terminal: goal,
        })
    }

    fn report(&self, steps: u64, report: &mut Report<'_>) {
        report.set("steps", steps as f64);
        report.set("distance", self.world.d);
        report.set("goal", f64::from(u8::from(self.goal)));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn default_world() -> LiftStep {
        LiftStep {
            max_move: 0.5,
            goal_distance: 2.0,
            step_cost: 0.1,
            goal_reward: 1.0,
            lifted: false,
            f: 0.0,
            d: 0.0,
        }
    }

    #[test]
    fn the_optimal_plan_takes_eight_actions() {
        let mut w = default_world();
        assert_eq!(optimal_return(&w).0, 8);
        assert!((optimal_return(&w).1 - 0.2).abs() < 1e-12);
        let plan = [(0, 0, 0.0), (2, 0, 0.6), (2, 0, 0.6), (1, 0, 0.0)];
        let mut ret = 0.0;
        for (i, (s, k, d)) in plan.iter().chain(plan.iter()).enumerate() {
            let (r, goal) = w.step(*s, *k, *d).unwrap();
            ret += r;
            assert_eq!(goal, i == 7);
        }
        assert!((ret - 0.2).abs() < 1e-12);
    }

    #[test]
    fn unselectable_sub_spaces_are_refused() {
        let mut w = default_world();
        assert_eq!(w.selectable(), &[0]);
        assert!(w.step(2, 0, 0.3).is_err());
    }
}
