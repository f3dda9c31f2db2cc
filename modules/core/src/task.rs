//! One protocol for episodic tasks: the [`EpisodicTask`] trait a task implements, the
//! [`TaskPort`]s every task offers a learner, and [`TaskModule`], the generic module that owns
//! those ports, the cut-off and the report.
//!
//! The protocol, as a learner sees it: `episode_start` resets the task and emits the first
//! `state`; after each `action`, the task emits the action's `reward`, then the next `state`
//! (unless the episode ended in a terminal state), then `end_of_episode` (true: terminal,
//! false: cut off) if the episode ended. `state` and `selectable` are published before each
//! emission, so a reader of them sees the state just emitted; `report` is published at least
//! when an episode starts and when it ends (so a reader at the episode's end sees its final
//! report; [`TaskModule`] publishes it then only). The learner's side, its slots and
//! bookkeeping, is [`crate::learner`].
//!
//! States travel as vectors (a point x) or as integers (a numbered state, for tables), and
//! actions as [`Action`]s or integers: a task chooses with [`EpisodicTask::State`] and
//! [`EpisodicTask::Action`], and [`task_spec`] gives its ports those types.

use skyrs_api::{
    Action, Context, Module, ModuleConfig, ModuleError, ModuleRng, ModuleSpec, PortContext,
    PortType, Ports, Record, RngState, Value, rng_from_seed,
};

/// An episodic task with synchronous actions: the environment side of the protocol.
pub trait EpisodicTask: Send {
    /// How a state travels: `Vec<f64>` (a point) or `i64` (a numbered state).
    type State: TaskState;
    /// How an action arrives: [`Action`] or `i64` (a numbered action).
    type Action: TaskAction + ?Sized;
    /// Starts an episode (`rng` is the task module's own stream, for random starts).
    fn reset(&mut self, rng: &mut ModuleRng);
    /// The current state x.
    fn state(&self) -> Self::State;
    /// P(x), if the task restricts the choice (`None`: everything is selectable).
    fn selectable(&self) -> Option<Vec<i64>> {
        None
    }
    /// Performs `action`: its reward and whether the episode reached a terminal state.
    fn step(&mut self, action: &Self::Action) -> Result<Step, String>;
    /// Writes what the task reports about the episode so far (e.g. `distance`, `goal`) after
    /// `steps` actions; the module adds nothing, so a task that wants `steps` in it reports
    /// them.
    fn report(&self, steps: u64, report: &mut Report<'_>);
}

/// A report being written: named numbers, in the order written. Written with the same names
/// again (the next episode's), it is updated in place, without allocating.
pub struct Report<'a> {
    fields: &'a mut Record,
    written: usize,
}

impl Report<'_> {
    /// Sets the next field.
    pub fn set(&mut self, name: &str, value: f64) {
        match self.fields.get_mut(self.written) {
            Some(field) if field.0 == name => field.1 = value,
            _ => {
                self.fields.truncate(self.written);
                self.fields.push((name.to_string(), value));
            }
        }
        self.written += 1;
    }
}

/// Publishes on out `port` (a `Record` port) the report `write` writes, reusing the published
/// record's storage.
pub fn publish_report<P: Ports>(
    ctx: &mut dyn Context,
    port: P,
    write: impl FnOnce(&mut Report<'_>),
) {
    let place = ctx.set_mut(port);
    if !matches!(place, Value::Record(_)) {
        *place = Value::Record(Record::new());
    }
    if let Value::Record(fields) = place {
        let mut report = Report { fields, written: 0 };
        write(&mut report);
        let written = report.written;
        fields.truncate(written);
    }
}

/// A type a task's state travels as.
pub trait TaskState: Into<Value> {
    /// The type of the state ports.
    const PORT_TYPE: PortType;
}

impl TaskState for Vec<f64> {
    const PORT_TYPE: PortType = PortType::Vector;
}

impl TaskState for i64 {
    const PORT_TYPE: PortType = PortType::Int;
}

/// A type a task's action arrives as.
pub trait TaskAction {
    /// The type of the action slot.
    const PORT_TYPE: PortType;
    /// What the slot takes, for the error message.
    const EXPECTED: &'static str;
    /// The action a value holds, if it is one.
    fn of(value: &Value) -> Option<&Self>;
}

impl TaskAction for Action {
    const PORT_TYPE: PortType = PortType::Action;
    const EXPECTED: &'static str = "an action";
    fn of(value: &Value) -> Option<&Self> {
        value.as_action()
    }
}

impl TaskAction for i64 {
    const PORT_TYPE: PortType = PortType::Int;
    const EXPECTED: &'static str = "an integer";
    fn of(value: &Value) -> Option<&Self> {
        match value {
            Value::Int(i) => Some(i),
            _ => None,
        }
    }
}

/// The spec of the [`TaskModule`] of task type `T` with configuration `C`: the
/// [`SteppedTaskPort`]s, their state and action ports of `T`'s types.
pub fn task_spec<T: EpisodicTask, C: ModuleConfig>(
    type_name: &'static str,
    doc: &'static str,
) -> ModuleSpec {
    let mut spec = ModuleSpec::declare::<SteppedTaskPort, C>(type_name, doc);
    for port in [TaskPort::StateSignal, TaskPort::State] {
        spec.ports[SteppedTaskPort::from(port).index()].ty = T::State::PORT_TYPE;
    }
    spec.ports[SteppedTaskPort::Action.index()].ty = T::Action::PORT_TYPE;
    spec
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
    /// a decision is needed in this state (a vector, or an integer for a numbered state)
    #[port(signal, Vector, name = "state")]
    StateSignal,
    /// reward of the last action
    #[port(signal, Real)]
    Reward,
    /// the episode ended: true in a terminal state, false when cut off
    #[port(signal, Bool)]
    EndOfEpisode,
    /// the latest state (of the `state` signal's type)
    #[port(out, Vector)]
    State,
    /// P(x): what is selectable in the latest state (empty list: the task restricts nothing)
    #[port(out, IntList)]
    Selectable,
    /// the task's report of the episode: published at least when it starts and when it ends
    /// (final at its end)
    #[port(out, Record)]
    Report,
}

/// The ports of a [`TaskModule`]: the task ports and the action it takes.
#[derive(Ports)]
pub enum SteppedTaskPort {
    #[port(flatten)]
    Task(TaskPort),
    /// perform an action (an `Action`, or an integer for numbered actions); one answering a
    /// cut-off state, after the end, is ignored
    #[port(slot, Action, required)]
    Action,
}

/// The emissions after an action, in the protocol's order: the reward, the next state unless
/// the episode ended terminally, then the end if it ended (`ended`: `Some(terminal)`).
#[inline]
pub fn after_action<P: Ports + From<TaskPort>>(
    ctx: &mut dyn Context,
    reward: f64,
    state: impl Into<Value>,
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
    /// The last published P(x) restricted the choice: an unrestricted state must publish the
    /// empty list again (an unrestricted task publishes it once).
    restricted: bool,
    /// Some input reads the `state` out (a learner usually takes the `state` signal instead):
    /// publishing a state nobody can read is skipped, once per action.
    state_read: bool,
}

/// The error for a value on the action slot that is not an action of the task's kind.
#[cold]
fn not_an_action<A: TaskAction + ?Sized>(value: &Value) -> ModuleError {
    ModuleError::new(format!(
        "port `action` expected {} but got {value:?}",
        A::EXPECTED
    ))
}

/// Short for the module's port type in its body.
type Stepped = SteppedTaskPort;

impl<T: EpisodicTask> TaskModule<T> {
    pub fn new(task: T, max_steps: u64, seed: u64) -> Self {
        Self {
            task,
            max_steps,
            rng: rng_from_seed(seed),
            steps: 0,
            running: false,
            restricted: true,
            state_read: true,
        }
    }

    /// Publishes the state (if read) and P(x).
    fn publish_state(&mut self, ctx: &mut dyn Context) {
        if self.state_read {
            ctx.set(Stepped::from(TaskPort::State), self.task.state());
        }
        match self.task.selectable() {
            Some(selectable) => {
                ctx.set(Stepped::from(TaskPort::Selectable), selectable);
                self.restricted = true;
            }
            None if self.restricted => {
                ctx.set(Stepped::from(TaskPort::Selectable), Vec::<i64>::new());
                self.restricted = false;
            }
            None => {}
        }
    }

    /// At an episode's ends only: out of line, off the per-action path.
    #[inline(never)]
    fn publish_report(&self, ctx: &mut dyn Context) {
        publish_report(ctx, Stepped::from(TaskPort::Report), |report| {
            self.task.report(self.steps, report);
        });
    }
}

impl<T: EpisodicTask> Module for TaskModule<T> {
    fn start(&mut self, ctx: &mut dyn Context) -> Result<(), ModuleError> {
        self.state_read = ctx.is_linked(Stepped::from(TaskPort::State));
        self.publish_state(ctx);
        self.publish_report(ctx);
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
                self.publish_state(ctx);
                self.publish_report(ctx);
                ctx.send(Stepped::from(TaskPort::StateSignal), self.task.state());
            }
            SteppedTaskPort::Action => {
                if !self.running {
                    return Ok(());
                }
                let Some(action) = T::Action::of(value) else {
                    return Err(not_an_action::<T::Action>(value));
                };
                let step = self.task.step(action).map_err(ModuleError::new)?;
                self.steps += 1;
                self.publish_state(ctx);
                let ended = if step.terminal {
                    Some(true)
                } else if self.steps >= self.max_steps {
                    Some(false)
                } else {
                    None
                };
                if ended.is_some() {
                    self.running = false;
                    // Published now, read when the events are delivered (after this handler).
                    self.publish_report(ctx);
                }
                after_action::<Stepped>(ctx, step.reward, self.task.state(), ended);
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
        type State = Vec<f64>;
        type Action = Action;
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
        fn report(&self, steps: u64, report: &mut Report<'_>) {
            report.set("steps", steps as f64);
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

    /// The same line with numbered states and actions.
    struct NumberedLine(i64);

    impl EpisodicTask for NumberedLine {
        type State = i64;
        type Action = i64;
        fn reset(&mut self, _: &mut ModuleRng) {
            self.0 = 0;
        }
        fn state(&self) -> i64 {
            self.0
        }
        fn step(&mut self, a: &i64) -> Result<Step, String> {
            if !(0..2).contains(a) {
                return Err(format!("action {a} is not 0 or 1"));
            }
            self.0 += a;
            Ok(Step {
                reward: -1.0,
                terminal: self.0 >= 2,
            })
        }
        fn report(&self, steps: u64, report: &mut Report<'_>) {
            report.set("steps", steps as f64);
        }
    }

    #[derive(skyrs_api::ModuleConfig, serde::Deserialize)]
    struct NoConfig {}

    #[test]
    fn a_numbered_task_has_integer_state_and_action_ports() {
        let spec = task_spec::<NumberedLine, NoConfig>("NumberedLine", "");
        let ty = |name: &str, kind: skyrs_api::PortKind| {
            spec.ports
                .iter()
                .find(|p| p.name == name && p.kind == kind)
                .map(|p| p.ty)
        };
        use skyrs_api::PortKind::{Out, Signal, Slot};
        assert_eq!(ty("state", Signal), Some(PortType::Int));
        assert_eq!(ty("state", Out), Some(PortType::Int));
        assert_eq!(ty("action", Slot), Some(PortType::Int));
        assert_eq!(ty("reward", Signal), Some(PortType::Real));
        // The vector task keeps the declared types.
        let spec = task_spec::<Line, NoConfig>("Line", "");
        let state = spec.ports.iter().find(|p| p.name == "state").unwrap();
        assert_eq!(state.ty, PortType::Vector);
    }

    #[test]
    fn a_state_nobody_reads_is_not_published() {
        let mut m = TaskModule::new(NumberedLine(0), 10, 1);
        let mut ctx = TestContext::new();
        m.start(&mut ctx).unwrap();
        m.on_signal(port(TaskPort::EpisodeStart), &Value::Int(0), &mut ctx)
            .unwrap();
        m.on_signal(SteppedTaskPort::Action.index(), &Value::Int(1), &mut ctx)
            .unwrap();
        // The signal still carries it; the out is left alone.
        assert_eq!(
            events(&mut ctx)[2],
            (port(TaskPort::StateSignal), "1".into())
        );
        assert!(!ctx.published.contains_key(&port(TaskPort::State)));
    }

    #[test]
    fn a_numbered_task_runs_the_protocol_and_reports_at_the_ends() {
        let mut m = TaskModule::new(NumberedLine(0), 10, 1);
        let mut ctx = TestContext::new();
        ctx.read_outs.insert(port(TaskPort::State));
        let action = SteppedTaskPort::Action.index();
        m.start(&mut ctx).unwrap();
        m.on_signal(port(TaskPort::EpisodeStart), &Value::Int(0), &mut ctx)
            .unwrap();
        assert_eq!(
            events(&mut ctx),
            vec![(port(TaskPort::StateSignal), "0".into())]
        );
        m.on_signal(action, &Value::Int(1), &mut ctx).unwrap();
        assert_eq!(
            events(&mut ctx),
            vec![
                (port(TaskPort::Reward), "-1".into()),
                (port(TaskPort::StateSignal), "1".into()),
            ]
        );
        assert_eq!(format!("{:?}", ctx.published[&port(TaskPort::State)]), "1");
        // Mid-episode the report is the one published at the start.
        assert_eq!(
            format!("{:?}", ctx.published[&port(TaskPort::Report)]),
            r#"[("steps", 0.0)]"#
        );
        // Unrestricted: P(x) is the empty list.
        assert_eq!(
            format!("{:?}", ctx.published[&port(TaskPort::Selectable)]),
            "[]"
        );
        m.on_signal(action, &Value::Int(1), &mut ctx).unwrap();
        assert_eq!(
            format!("{:?}", ctx.published[&port(TaskPort::Report)]),
            r#"[("steps", 2.0)]"#
        );
        // A bad action is the task's error; a value of another type, the slot's.
        m.on_signal(port(TaskPort::EpisodeStart), &Value::Int(1), &mut ctx)
            .unwrap();
        let e = m.on_signal(action, &Value::Int(5), &mut ctx).unwrap_err();
        assert_eq!(e.message, "action 5 is not 0 or 1");
        let e = m
            .on_signal(action, &Value::Real(1.0), &mut ctx)
            .unwrap_err();
        assert_eq!(e.message, "port `action` expected an integer but got 1");
    }
}
