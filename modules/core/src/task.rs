//! One protocol for episodic tasks: the [`EpisodicTask`] trait a task implements, the
//! [`TaskPort`]s every task offers a learner, and [`TaskModule`], the generic module that owns
//! those ports, the cut-off and the report.
//!
//! The protocol, as a learner sees it: `episode_start` resets the task and emits the first
//! `state`; after each `action`, the task emits the action's `reward`, then the next `state`
//! (unless the episode ended in a terminal state), then `end_of_episode` (true: terminal,
//! false: cut off) if the episode ended. `state`, `selectable` and `report` are published
//! before each emission, so a reader of them sees the state just emitted. The learner's side,
//! its slots and bookkeeping, is [`crate::learner`].

use skyrs_api::{
    Action, Context, Module, ModuleError, ModuleRng, PortContext, Ports, Record, RngState, Value,
    expect, rng_from_seed,
};

/// An episodic task with synchronous actions: the environment side of the protocol.
pub trait EpisodicTask: Send {
    /// Starts an episode (`rng` is the task module's own stream, for random starts).
    fn reset(&mut self, rng: &mut ModuleRng);
    /// The current state x.
    fn state(&self) -> Vec<f64>;
    /// P(x), if the task restricts the choice (`None`: everything is selectable).
    fn selectable(&self) -> Option<Vec<i64>> {
        None
    }
    /// Performs `action`: its reward and whether the episode reached a terminal state.
    fn step(&mut self, action: &Action) -> Result<Step, String>;
    /// What the task reports about the episode so far (e.g. `distance`, `goal`); the module
    /// adds nothing, so a task that wants `steps` in it reports them.
    fn report(&self, steps: u64) -> Record;
}

/// The outcome of one action.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Step {
    pub reward: f64,
    pub terminal: bool,
}

/// The ports every task offers a learner.
#[derive(Ports)]
pub enum TaskPort {
    /// start an episode and emit its first state
    #[port(slot, Int, required)]
    EpisodeStart,
    /// a decision is needed in this state
    #[port(signal, Vector, name = "state")]
    StateSignal,
    /// reward of the last action
    #[port(signal, Real)]
    Reward,
    /// the episode ended: true in a terminal state, false when cut off
    #[port(signal, Bool)]
    EndOfEpisode,
    /// the latest state
    #[port(out, Vector)]
    State,
    /// P(x): what is selectable in the latest state (empty list: the task restricts nothing)
    #[port(out, IntList)]
    Selectable,
    /// the task's report of the current episode (final at its end)
    #[port(out, Record)]
    Report,
}

/// The ports of a [`TaskModule`]: the task ports and the action it takes.
#[derive(Ports)]
pub enum SteppedTaskPort {
    #[port(flatten)]
    Task(TaskPort),
    /// perform an action (one answering a cut-off state, after the end, is ignored)
    #[port(slot, Action, required)]
    Action,
}

/// Publishes a task's `state`, `selectable` and `report`.
pub fn publish<P: Ports + From<TaskPort>>(
    ctx: &mut dyn Context,
    state: Vec<f64>,
    selectable: Option<Vec<i64>>,
    report: Record,
) {
    ctx.set(P::from(TaskPort::State), state);
    ctx.set(
        P::from(TaskPort::Selectable),
        selectable.unwrap_or_default(),
    );
    ctx.set(P::from(TaskPort::Report), report);
}

/// The emissions after an action, in the protocol's order: the reward, the next state unless
/// the episode ended terminally, then the end if it ended (`ended`: `Some(terminal)`).
pub fn after_action<P: Ports + From<TaskPort>>(
    ctx: &mut dyn Context,
    reward: f64,
    state: Vec<f64>,
    ended: Option<bool>,
) {
    ctx.send(P::from(TaskPort::Reward), reward);
    if ended != Some(true) {
        ctx.send(P::from(TaskPort::StateSignal), state);
    }
    if let Some(terminal) = ended {
        ctx.send(P::from(TaskPort::EndOfEpisode), terminal);
    }
}

/// The module of an [`EpisodicTask`]: the protocol, the cut-off after `max_steps` actions, the
/// report, and the task's random stream (saved in checkpoints).
pub struct TaskModule<T> {
    task: T,
    max_steps: u64,
    rng: ModuleRng,
    steps: u64,
    running: bool,
}

impl<T: EpisodicTask> TaskModule<T> {
    pub fn new(task: T, max_steps: u64, seed: u64) -> Self {
        Self {
            task,
            max_steps,
            rng: rng_from_seed(seed),
            steps: 0,
            running: false,
        }
    }

    fn publish(&self, ctx: &mut dyn Context) {
        publish::<SteppedTaskPort>(
            ctx,
            self.task.state(),
            self.task.selectable(),
            self.task.report(self.steps),
        );
    }
}

impl<T: EpisodicTask> Module for TaskModule<T> {
    fn start(&mut self, ctx: &mut dyn Context) -> Result<(), ModuleError> {
        self.publish(ctx);
        Ok(())
    }

    fn on_signal(
        &mut self,
        slot: usize,
        value: &Value,
        ctx: &mut dyn Context,
    ) -> Result<(), ModuleError> {
        match SteppedTaskPort::of(slot)? {
            SteppedTaskPort::Task(TaskPort::EpisodeStart) => {
                self.task.reset(&mut self.rng);
                self.steps = 0;
                self.running = true;
                self.publish(ctx);
                ctx.send(TaskPort::StateSignal, self.task.state());
            }
            SteppedTaskPort::Action => {
                if !self.running {
                    return Ok(());
                }
                let action: &Action = expect(SteppedTaskPort::Action, value)?;
                let step = self.task.step(action).map_err(ModuleError::new)?;
                self.steps += 1;
                let ended = if step.terminal {
                    Some(true)
                } else if self.steps >= self.max_steps {
                    Some(false)
                } else {
                    None
                };
                self.running = ended.is_none();
                self.publish(ctx);
                after_action::<SteppedTaskPort>(ctx, step.reward, self.task.state(), ended);
            }
            other => return Err(other.unhandled()),
        }
        Ok(())
    }

    fn save_state(&self) -> Option<serde_json::Value> {
        Some(serde_json::json!({ "rng": RngState::capture(&self.rng) }))
    }

    fn load_state(&mut self, state: &serde_json::Value) -> Result<(), ModuleError> {
        let rng: RngState = serde_json::from_value(state["rng"].clone())
            .map_err(|e| ModuleError::new(format!("bad checkpoint: {e}")))?;
        self.rng = rng.restore();
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use skyrs_api::testing::TestContext;

    /// Walk right on a line from 0; reaching 2 is terminal.
    struct Line(i64);

    impl EpisodicTask for Line {
        fn reset(&mut self, _: &mut ModuleRng) {
            self.0 = 0;
        }
        fn state(&self) -> Vec<f64> {
            vec![self.0 as f64]
        }
        fn step(&mut self, a: &Action) -> Result<Step, String> {
            self.0 += a.index as i64;
            Ok(Step {
                reward: -1.0,
                terminal: self.0 >= 2,
            })
        }
        fn report(&self, steps: u64) -> Record {
            vec![("steps".into(), steps as f64)]
        }
    }

    fn port(p: TaskPort) -> usize {
        SteppedTaskPort::from(p).index()
    }

    /// (port, value) of the events emitted, as text.
    fn events(ctx: &mut TestContext) -> Vec<(usize, String)> {
        ctx.take_emitted()
            .into_iter()
            .map(|(p, v)| (p, format!("{v:?}")))
            .collect()
    }

    #[test]
    fn reward_then_state_then_end_terminal_and_cut_off() {
        let mut m = TaskModule::new(Line(0), 3, 1);
        let mut ctx = TestContext::new();
        let act = |i| Value::from(Action::discrete(0, i));
        let action = SteppedTaskPort::Action.index();
        m.on_signal(port(TaskPort::EpisodeStart), &Value::Int(0), &mut ctx)
            .unwrap();
        assert_eq!(
            events(&mut ctx),
            vec![(port(TaskPort::StateSignal), "[0.0]".into())]
        );
        m.on_signal(action, &act(1), &mut ctx).unwrap();
        assert_eq!(
            events(&mut ctx),
            vec![
                (port(TaskPort::Reward), "-1".into()),
                (port(TaskPort::StateSignal), "[1.0]".into()),
            ]
        );
        // Terminal: no state after the reward.
        m.on_signal(action, &act(1), &mut ctx).unwrap();
        assert_eq!(
            events(&mut ctx),
            vec![
                (port(TaskPort::Reward), "-1".into()),
                (port(TaskPort::EndOfEpisode), "true".into()),
            ]
        );
        assert_eq!(
            format!("{:?}", ctx.published[&port(TaskPort::Report)]),
            r#"[("steps", 2.0)]"#
        );
        // An action after the end is ignored.
        m.on_signal(action, &act(1), &mut ctx).unwrap();
        assert!(events(&mut ctx).is_empty());
        // Cut off after 3 actions: the state, then the end.
        m.on_signal(port(TaskPort::EpisodeStart), &Value::Int(1), &mut ctx)
            .unwrap();
        for _ in 0..3 {
            m.on_signal(action, &act(0), &mut ctx).unwrap();
        }
        let last: Vec<_> = events(&mut ctx).into_iter().rev().take(2).collect();
        assert_eq!(
            last,
            vec![
                (port(TaskPort::EndOfEpisode), "false".into()),
                (port(TaskPort::StateSignal), "[0.0]".into()),
            ]
        );
    }
}
