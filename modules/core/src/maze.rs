//! The grid maze of SkyAI's tutorial: `MazeWorld` (the dynamics) and `MazeTask` (the episodic task the module runs).
//!
//! Cells: 0 free, 1 wall, 2 goal. Actions 0 up, 1 down, 2 left, 3 right; a move into a wall
//! stays put. Every step costs `step_reward`; entering the goal adds `goal_reward` and ends the
//! episode (terminal); after `max_steps` steps the episode is cut off (not terminal).

use crate::task::{self, EpisodicTask, Report, TaskModule, task_spec};
use skyrs_api::{BuildArgs, ConfigError, Module, ModuleConfig, ModuleRng, ModuleSpec};

/// The maze's dynamics, without ports: used by the module and by hand-written loops.
#[derive(Clone, Debug)]
pub struct MazeWorld {
    pub width: usize,
    pub height: usize,
    cells: Vec<u8>,
    pub start: (usize, usize),
    pub step_reward: f64,
    pub goal_reward: f64,
    pos: (usize, usize),
}

/// What one step did.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Step {
    pub state: usize,
    pub reward: f64,
    pub goal: bool,
}

impl MazeWorld {
    /// Parses rows of digits separated by spaces or not (`"1 0 2"` or `"102"`).
    pub fn from_rows(rows: &[String], start: (usize, usize)) -> Result<Self, String> {
        let grid: Vec<Vec<u8>> = rows
            .iter()
            .map(|r| {
                r.chars()
                    .filter(|c| !c.is_whitespace())
                    .map(|c| match c {
                        '0' => Ok(0),
                        '1' => Ok(1),
                        '2' => Ok(2),
                        other => Err(format!(
                            "cell `{other}` is not 0 (free), 1 (wall) or 2 (goal)"
                        )),
                    })
                    .collect()
            })
            .collect::<Result<_, _>>()?;
        let width = grid.first().map_or(0, Vec::len);
        if width == 0 || grid.iter().any(|r| r.len() != width) {
            return Err("rows must be non-empty and of equal length".into());
        }
        let height = grid.len();
        let cells: Vec<u8> = grid.into_iter().flatten().collect();
        if !cells.contains(&2) {
            return Err("the map has no goal cell (2)".into());
        }
        if start.0 >= width || start.1 >= height || cells[start.1 * width + start.0] != 0 {
            return Err(format!("start {start:?} is not a free cell"));
        }
        Ok(Self {
            width,
            height,
            cells,
            start,
            step_reward: -0.01,
            goal_reward: 1.0,
            pos: start,
        })
    }

    pub fn states(&self) -> usize {
        self.width * self.height
    }

    pub fn state(&self) -> usize {
        self.pos.1 * self.width + self.pos.0
    }

    pub fn reset(&mut self) -> usize {
        self.pos = self.start;
        self.state()
    }

    pub fn step(&mut self, action: usize) -> Step {
        let (x, y) = self.pos;
        let (nx, ny) = match action {
            0 => (x, y.wrapping_sub(1)),
            1 => (x, y + 1),
            2 => (x.wrapping_sub(1), y),
            _ => (x + 1, y),
        };
        if nx < self.width && ny < self.height && self.cells[ny * self.width + nx] != 1 {
            self.pos = (nx, ny);
        }
        let goal = self.cells[self.state()] == 2;
        let reward = self.step_reward + if goal { self.goal_reward } else { 0.0 };
        Step {
            state: self.state(),
            reward,
            goal,
        }
    }
}

#[derive(ModuleConfig, serde::Deserialize)]
struct Cfg {
    /// rows of the maze, top to bottom: 0 free, 1 wall, 2 goal
    map: Vec<String>,
    /// start cell (x, y)
    #[config(default = vec![1, 1])]
    start: Vec<i64>,
    /// reward of every step
    #[config(default = -0.01)]
    step_reward: f64,
    /// reward added on reaching the goal
    #[config(default = 1.0)]
    goal_reward: f64,
    /// steps after which an episode is cut off
    #[config(default = 1000)]
    max_steps: i64,
}

pub fn spec() -> ModuleSpec {
    task_spec::<MazeTask, Cfg>(
        "MazeTask",
        "SkyAI's grid maze: state = y·width + x, actions 0 up, 1 down, 2 left, 3 right. After each action: reward, then state (unless the goal was reached), then end_of_episode if the episode ended. Reports goal (1/0).",
    )
}

pub fn build(args: &BuildArgs) -> Result<Box<dyn Module>, ConfigError> {
    let cfg = Cfg::from_config(args.config)?;
    let [x, y] = cfg.start[..] else {
        return Err(ConfigError::at("start", "must be (x, y)"));
    };
    if x < 0 || y < 0 {
        return Err(ConfigError::at("start", "coordinates must be 0 or more"));
    }
    let mut world = MazeWorld::from_rows(&cfg.map, (x as usize, y as usize)).map_err(|m| {
        ConfigError::at(
            if m.starts_with("start") {
                "start"
            } else {
                "map"
            },
            m,
        )
    })?;
    world.step_reward = cfg.step_reward;
    world.goal_reward = cfg.goal_reward;
    if cfg.max_steps < 1 {
        return Err(ConfigError::at("max_steps", "must be at least 1"));
    }
    let task = MazeTask { world, goal: false };
    Ok(Box::new(TaskModule::new(
        task,
        cfg.max_steps as u64,
        args.seed,
    )))
}

/// The maze as an episodic task of numbered states and actions.
pub struct MazeTask {
    world: MazeWorld,
    goal: bool,
}

impl EpisodicTask for MazeTask {
    type State = i64;
    type Action = i64;

    fn reset(&mut self, _: &mut ModuleRng) {
        self.world.reset();
        self.goal = false;
    }

    fn state(&self) -> i64 {
        self.world.state() as i64
    }

    #[inline]
    fn step(&mut self, action: &i64) -> Result<task::Step, String> {
        if !(0..4).contains(action) {
            return Err(not_an_action(*action));
        }
        let step = self.world.step(*action as usize);
        self.goal = step.goal;
        Ok(task::Step {
            reward: step.reward,
            terminal: step.goal,
        })
    }

    fn report(&self, _steps: u64, report: &mut Report<'_>) {
        report.set("goal", f64::from(u8::from(self.goal)));
    }
}

#[cold]
fn not_an_action(action: i64) -> String {
    format!("action {action} is not one of 0..3")
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rows(text: &str) -> Vec<String> {
        text.lines().map(str::to_string).collect()
    }

    #[test]
    fn walls_block_and_goal_rewards() {
        let mut w = MazeWorld::from_rows(&rows("1111\n1021\n1111"), (1, 1)).unwrap();
        assert_eq!(w.step(0).state, w.state(), "wall above: stays");
        let s = w.step(3);
        assert!(s.goal);
        assert!((s.reward - 0.99).abs() < 1e-12);
    }

    #[test]
    fn bad_maps_are_rejected() {
        assert!(MazeWorld::from_rows(&rows("10\n1"), (0, 0)).is_err());
        assert!(
            MazeWorld::from_rows(&rows("100"), (1, 0)).is_err(),
            "no goal"
        );
        assert!(
            MazeWorld::from_rows(&rows("102"), (0, 0)).is_err(),
            "start in a wall"
        );
    }
}
