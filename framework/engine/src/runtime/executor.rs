//! The executor: starts modules, delivers queued events until none are left, finishes modules.
//!
//! Semantics (documented in docs/ARCHITECTURE.md, "Execution"):
//! - `emit` appends one event to a FIFO queue. An event is delivered to every connected slot in
//!   connection (script) order; each handler runs to completion before the next begins. Events
//!   emitted by a handler are delivered after all events already queued.
//! - A module is taken out of its place while it runs, so a function call that would reach it
//!   again fails instead of aliasing it, and ends the run ([`RuntimeError::ReEntrant`]; the
//!   graph builder already rejects call cycles, so this is a second line of defence).
//! - The run ends when the queue is empty, a module asks to stop, a handler fails, or the
//!   interrupt flag is raised; every module's `finish` runs in all those cases.
//! - A boundary hook ([`Runtime::on_boundary`]) is called just before an event of one chosen
//!   signal (the learning manager's `episode_start`) is delivered, with every module idle: the
//!   moment a checkpoint is taken (docs/reliability.md).
//! - The context checks every port index a module passes, in every build: that it is one of
//!   the module's own ports, of the kind the method needs (emit: signal, publish and
//!   published_mut: out, input: in, call: fn-in), and that a value emitted, published or
//!   passed to a call has the port's declared type (and a function's result, its result
//!   type). A bad one is never served (nothing is written, reads see nothing) and fails the
//!   handler when it returns, naming the module, the method and the index. It never panics:
//!   a plugin's module calls this code, and a panic cannot unwind back through the plugin.

use super::error::RuntimeError;
use super::plan::{ANY_TAG, LINKED, Plan, gate_key};
use super::queue::EventQueue;
use skyrs_api::{
    Context, Module, ModuleError, PortKind, PortType, Progress, RunInfo, Scalar, Value,
};
use std::cell::Cell;
use std::panic::{AssertUnwindSafe, catch_unwind, resume_unwind};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

/// How a run ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Outcome {
    /// No events were left.
    Completed,
    /// A module called `stop_run`.
    Stopped,
    /// The interrupt flag was raised (Ctrl-C).
    Interrupted,
}

struct State {
    values: Vec<Value>,
    queue: EventQueue,
    /// A module called `stop_run`, made a re-entrant call or misused a port: the run ends when
    /// the running handler returns. One flag, so that a delivery checks one word. A `Cell`: a
    /// misuse is found through `&` too (`input_at`).
    stop: Cell<bool>,
    info: RunInfo,
    delivered: u64,
    on_progress: Option<Box<dyn FnMut(Progress)>>,
    /// The callee (global port) of a re-entrant call, which ends the run.
    reentered: Option<u32>,
    /// The first port misuse the context found in the running handler, reported as the
    /// handler's failure when it returns. A `Cell`: `input_at` finds misuses too, through `&`.
    misuse: Cell<Option<Misuse>>,
    /// What `published_mut` lends for a port it refuses.
    scratch: Value,
}

impl State {
    /// The misuse recorded while the handler `handler` ran, as its error.
    #[cold]
    fn take_misuse(&mut self, plan: &Plan, handler: &str) -> Option<RuntimeError> {
        self.misuse
            .get_mut()
            .take()
            .map(|m| m.into_error(plan, handler))
    }
}

/// A module's misuse of a port: a bad index, kind or value type.
struct Misuse {
    /// The module that misused it.
    module: usize,
    /// The handler it was in, when not the one that fails (a function it was called in).
    handler: Option<&'static str>,
    message: String,
}

impl Misuse {
    #[cold]
    fn into_error(self, plan: &Plan, handler: &str) -> RuntimeError {
        RuntimeError::handler(
            &plan.names[self.module],
            self.handler.unwrap_or(handler),
            ModuleError::new(self.message),
        )
    }
}

/// The moment just before a boundary event is delivered: every handler has returned, so every
/// module can be asked for its state.
pub struct Boundary<'a> {
    /// The payload of the boundary event (for `episode_start`: the episode about to begin,
    /// which is also the number of episodes done).
    pub value: &'a Value,
    /// Only the boundary event is queued, so starting a fresh runtime whose modules were
    /// restored to the states saved now re-creates this exact moment (the manager's `start`
    /// emits the same `episode_start`). Otherwise a checkpoint taken now would lose the other
    /// queued events.
    pub clean: bool,
    /// The interrupt flag is raised and the run stops here, after the hook (see
    /// [`Runtime::finish_episode_on_interrupt`]): the moment for a last checkpoint.
    pub interrupted: bool,
    names: &'a [String],
    modules: &'a [Option<Box<dyn Module>>],
}

impl Boundary<'_> {
    /// Every module, by instance name, in declaration order.
    pub fn modules(&self) -> impl Iterator<Item = (&str, &dyn Module)> {
        self.names.iter().map(String::as_str).zip(
            self.modules
                .iter()
                .map(|m| m.as_deref().expect("every module is idle at a boundary")),
        )
    }
}

type BoundaryHook = Box<dyn FnMut(&Boundary<'_>) -> Result<(), RuntimeError>>;

pub struct Runtime {
    plan: Plan,
    modules: Vec<Option<Box<dyn Module>>>,
    state: State,
    interrupt: Arc<AtomicBool>,
    boundary: Option<(u32, BoundaryHook)>,
    /// On an interrupt, go on to the next boundary and stop there.
    to_boundary_on_interrupt: bool,
}

impl Runtime {
    pub fn new(plan: Plan, modules: Vec<Box<dyn Module>>, info: RunInfo) -> Self {
        let ports = plan.owner.len();
        Self {
            plan,
            modules: modules.into_iter().map(Some).collect(),
            state: State {
                values: vec![Value::Unit; ports],
                queue: EventQueue::with_capacity(64),
                stop: Cell::new(false),
                info,
                delivered: 0,
                on_progress: None,
                reentered: None,
                misuse: Cell::new(None),
                scratch: Value::Unit,
            },
            interrupt: Arc::new(AtomicBool::new(false)),
            boundary: None,
            to_boundary_on_interrupt: false,
        }
    }

    /// With a boundary hook, an interrupt no longer stops the run before the next event: the
    /// run goes on to the next boundary, calls the hook there with `interrupted` set (so that
    /// it can take a checkpoint of that moment), and stops. Without this, an interrupted run
    /// could only keep the last checkpoint taken, which with checkpoints far apart loses the
    /// episodes since. A run whose last episode is in progress ends normally.
    pub fn finish_episode_on_interrupt(&mut self) {
        self.to_boundary_on_interrupt = true;
    }

    /// Calls `hook` just before every event of signal `module.signal` is delivered (all modules
    /// idle); an error from the hook ends the run like a failing handler. One hook at a time.
    pub fn on_boundary(
        &mut self,
        module: &str,
        signal: &str,
        hook: impl FnMut(&Boundary<'_>) -> Result<(), RuntimeError> + 'static,
    ) -> Result<(), String> {
        let m = self
            .plan
            .names
            .iter()
            .position(|n| n == module)
            .ok_or_else(|| format!("no module `{module}`"))?;
        let p = self.plan.port_names[m]
            .iter()
            .position(|n| *n == signal)
            .ok_or_else(|| format!("module `{module}` has no port `{signal}`"))?;
        let id = self.plan.global(m, p);
        if self.plan.kinds[id] != PortKind::Signal {
            return Err(format!("`{module}.{signal}` is not a signal"));
        }
        self.boundary = Some((id as u32, Box::new(hook)));
        Ok(())
    }

    /// A flag that, when set (e.g. by a signal handler), stops the run at the next event.
    pub fn interrupt_flag(&self) -> Arc<AtomicBool> {
        self.interrupt.clone()
    }

    /// Calls `f` whenever a module reports progress (an episode finished).
    pub fn on_progress(&mut self, f: impl FnMut(Progress) + 'static) {
        self.state.on_progress = Some(Box::new(f));
    }

    pub fn plan(&self) -> &Plan {
        &self.plan
    }

    /// Events delivered so far (to slots), for benchmarks and progress.
    pub fn delivered(&self) -> u64 {
        self.state.delivered
    }

    /// The modules, for saving state after a run (index = declaration order).
    pub fn modules(&self) -> impl Iterator<Item = (&str, &dyn Module)> {
        self.plan.names.iter().map(String::as_str).zip(
            self.modules
                .iter()
                .map(|m| m.as_deref().expect("no module is running between runs")),
        )
    }

    /// The module named `name`, to restore its state or parameters before a run.
    pub fn module_mut(&mut self, name: &str) -> Option<&mut Box<dyn Module>> {
        let m = self.plan.names.iter().position(|n| n == name)?;
        self.modules[m].as_mut()
    }

    pub fn modules_mut(&mut self) -> impl Iterator<Item = (&str, &mut Box<dyn Module>)> {
        self.plan.names.iter().map(String::as_str).zip(
            self.modules
                .iter_mut()
                .map(|m| m.as_mut().expect("no module is running between runs")),
        )
    }

    /// Runs the graph to the end: `start` on every module, events until none are left (or a
    /// stop), then `finish` on every module, also after a failure.
    pub fn run(&mut self) -> Result<Outcome, RuntimeError> {
        let result = self.start_and_pump();
        let finished = self.finish_all();
        let outcome = result?;
        finished?;
        Ok(outcome)
    }

    fn start_and_pump(&mut self) -> Result<Outcome, RuntimeError> {
        let order = self.plan.start_order.clone();
        for m in order {
            self.with_module(m, "start", |module, ctx| module.start(ctx))?;
            if self.state.stop.get() {
                return Ok(Outcome::Stopped);
            }
        }
        self.pump()
    }

    /// Delivers queued events until the queue is empty or the run stops.
    pub fn pump(&mut self) -> Result<Outcome, RuntimeError> {
        let Self {
            plan,
            modules,
            state,
            interrupt,
            boundary,
            to_boundary_on_interrupt,
        } = self;
        let defer_interrupt = *to_boundary_on_interrupt && boundary.is_some();
        // The boundary signal's id, or one no port has: one compare per event.
        let boundary_id = boundary.as_ref().map_or(u32::MAX, |(id, _)| *id);
        // Each module's gates, sliced once rather than per delivery.
        let gates: Vec<&[u32]> = (0..modules.len()).map(|m| plan.gates_of(m)).collect();
        // One context for the whole loop, pointed at each receiving module in turn.
        let mut ctx = Ctx {
            me: 0,
            base: 0,
            gates: &[],
            plan,
            state,
            modules,
        };
        while let Some((signal, value)) = ctx.state.queue.pop() {
            // Read once, so that the hook and the stop below agree.
            let interrupted = interrupt.load(Ordering::Relaxed);
            if signal == boundary_id
                && let Some((_, hook)) = boundary
            {
                hook(&Boundary {
                    value: &value,
                    clean: ctx.state.queue.is_empty(),
                    interrupted,
                    names: &plan.names,
                    modules: ctx.modules,
                })?;
                if interrupted {
                    return Ok(Outcome::Interrupted);
                }
            } else if interrupted && !defer_interrupt {
                return Ok(Outcome::Interrupted);
            }
            for slot in plan.slots_of(signal as usize) {
                let (m, p) = (slot.module as usize, slot.port as usize);
                let mut module = ctx.modules[m]
                    .take()
                    .expect("a delivered-to module is idle");
                ctx.state.delivered += 1;
                ctx.me = m;
                ctx.base = slot.base as usize;
                ctx.gates = gates[m];
                let result = module.on_signal(p, &value, &mut ctx);
                put_back(&mut ctx.modules[m], module);
                if result.is_err() || ctx.state.stop.get() {
                    return handler_ended_run(plan, ctx.state, m, p, result);
                }
            }
            forget_if_scalar(value);
        }
        Ok(Outcome::Completed)
    }

    fn finish_all(&mut self) -> Result<(), RuntimeError> {
        let mut first_error = None;
        for m in 0..self.modules.len() {
            if let Err(e) = self.with_module(m, "finish", |module, ctx| module.finish(ctx)) {
                first_error.get_or_insert(e);
            }
        }
        first_error.map_or(Ok(()), Err)
    }

    fn with_module<T>(
        &mut self,
        m: usize,
        what: &str,
        f: impl FnOnce(&mut dyn Module, &mut dyn Context) -> Result<T, ModuleError>,
    ) -> Result<T, RuntimeError> {
        let mut module = self.modules[m].take().expect("module is idle");
        let result = f(
            module.as_mut(),
            &mut Ctx {
                me: m,
                base: self.plan.base[m] as usize,
                gates: self.plan.gates_of(m),
                plan: &self.plan,
                state: &mut self.state,
                modules: &mut self.modules,
            },
        );
        self.modules[m] = Some(module);
        if let Some(e) = self.state.take_misuse(&self.plan, what) {
            return Err(e);
        }
        if let Some(e) = reentered(&self.plan, &mut self.state, m, what) {
            return Err(e);
        }
        result.map_err(|error| RuntimeError::handler(&self.plan.names[m], what, error))
    }
}

/// How the run ends after module `m`'s handler at slot `p` returned `result` and failed or
/// stopped the run: with its first port misuse, else its error, else its re-entrant call, else
/// as stopped.
#[cold]
fn handler_ended_run(
    plan: &Plan,
    state: &mut State,
    m: usize,
    p: usize,
    result: Result<(), ModuleError>,
) -> Result<Outcome, RuntimeError> {
    let port = plan.port_names[m][p];
    if let Some(e) = state.take_misuse(plan, port) {
        return Err(e);
    }
    if let Err(error) = result {
        return Err(reentered(plan, state, m, port)
            .unwrap_or_else(|| RuntimeError::handler(&plan.names[m], port, error)));
    }
    state.queue.clear();
    match reentered(plan, state, m, port) {
        Some(e) => Err(e),
        None => Ok(Outcome::Stopped),
    }
}

/// The error of module `m`'s handler at `port` if it made a re-entrant call.
fn reentered(plan: &Plan, state: &mut State, m: usize, port: &str) -> Option<RuntimeError> {
    let callee = state.reentered.take()?;
    Some(RuntimeError::ReEntrant {
        module: plan.names[m].clone(),
        port: port.to_string(),
        callee: plan.port_label(callee as usize),
    })
}

/// Returns a module to the place it was taken from, which is empty: writing it without the
/// drop of the old content that an assignment would check for (a delivery's bookkeeping).
#[inline]
fn put_back(place: &mut Option<Box<dyn Module>>, module: Box<dyn Module>) {
    let empty = place.replace(module);
    debug_assert!(empty.is_none(), "a module's place is empty while it runs");
    std::mem::forget(empty);
}

/// Drops `value` without the out-of-line drop glue when it owns nothing (most events carry
/// a number; the glue call is a measurable part of a cheap step).
#[inline]
fn forget_if_scalar(value: Value) {
    if value.is_scalar() {
        std::mem::forget(value);
    }
}

/// Writes `value` over a published value, without the drop glue an assignment would call when
/// the old value owns nothing.
#[inline]
fn store(place: &mut Value, value: Value) {
    if place.is_scalar() {
        std::mem::forget(std::mem::replace(place, value));
    } else {
        *place = value;
    }
}

/// The gate of a port index past the module's ports: its kind byte (0xff) is no kind's.
const NO_PORT: u32 = u32::MAX;

/// The `Context` of the module currently running.
struct Ctx<'a> {
    me: usize,
    /// `plan.base[me]`: local port p is global port `base + p`.
    base: usize,
    /// The gates of the module's ports (`plan.gates[base..]`, one per local port).
    gates: &'a [u32],
    plan: &'a Plan,
    state: &'a mut State,
    modules: &'a mut [Option<Box<dyn Module>>],
}

impl Ctx<'_> {
    /// The global id and the gate of this module's port `port` if it is of kind `kind` and
    /// admits `value` (else the caller records the misuse: [`Ctx::refuse`]).
    #[inline]
    fn admit(&self, port: usize, kind: PortKind, value: &Value) -> Option<(usize, u32)> {
        self.admit_tag(port, kind, value.tag())
    }

    /// [`Ctx::admit`] for a value of tag `tag` ([`Value::tag`]).
    #[inline]
    fn admit_tag(&self, port: usize, kind: PortKind, tag: u8) -> Option<(usize, u32)> {
        // A port past the module's own reads a gate no kind matches: one branch, not two.
        let gate = *self.gates.get(port).unwrap_or(&NO_PORT);
        let key = gate as u16;
        (key == gate_key(kind, tag) || key == gate_key(kind, ANY_TAG))
            .then(|| (self.base + port, gate))
    }

    /// [`Ctx::refuse`] for a value sent with `op`, which is dropped. Out of line, so that the
    /// methods that send values need no stack frame for it.
    #[cold]
    #[inline(never)]
    fn refuse_value(&self, port: usize, kind: PortKind, value: Value, op: &str) {
        self.refuse(port, Some(kind), Some(&value), op);
    }

    /// [`Ctx::refuse_value`] for a number: the value is made only here, off the hot path.
    #[cold]
    #[inline(never)]
    fn refuse_scalar(&self, port: usize, kind: PortKind, value: Scalar, op: &str) {
        self.refuse(port, Some(kind), Some(&value.value()), op);
    }

    /// The global id of this module's port `port` if it is of kind `kind` (any kind for
    /// `None`); otherwise the misuse is recorded for method `op`.
    #[inline]
    fn port_id(&self, port: usize, kind: Option<PortKind>, op: &str) -> Option<usize> {
        match self.gates.get(port) {
            Some(&gate) if kind.is_none_or(|k| (gate as u16) >> 8 == k as u16) => {
                Some(self.base + port)
            }
            _ => {
                self.refuse(port, kind, None, op);
                None
            }
        }
    }

    /// Records why `op` may not use port `port` (not the module's, of another kind than
    /// `kind`, or not admitting `value`) and returns the message.
    #[cold]
    #[inline(never)]
    fn refuse(
        &self,
        port: usize,
        kind: Option<PortKind>,
        value: Option<&Value>,
        op: &str,
    ) -> String {
        let count = self.gates.len();
        // Only read for one of the module's own ports (`port` may be any number).
        let id = self.base.wrapping_add(port);
        let message = match (port < count, kind) {
            (true, Some(wanted)) if self.plan.kinds[id] != wanted => format!(
                "`{op}` on port {port} (`{}`), which is {}; `{op}` takes {}",
                self.plan.port_names[self.me][port],
                with_article(self.plan.kinds[id]),
                with_article(wanted)
            ),
            (true, _) => {
                let name = self.plan.port_names[self.me][port];
                let (kind, declared) = (self.plan.kinds[id].word(), self.plan.types[id]);
                let sent = value.map_or(PortType::Unit, Value::port_type);
                if op == "call" {
                    format!(
                        "`call` with a `{sent}` argument on {kind} `{name}`, which takes `{declared}`"
                    )
                } else {
                    format!("`{op}` of `{sent}` on {kind} `{name}`, which carries `{declared}`")
                }
            }
            _ if count == 0 => format!("`{op}` on port {port}, but the module has no ports"),
            _ if count == 1 => format!("`{op}` on port {port}, but the module has one port (0)"),
            _ => format!(
                "`{op}` on port {port}, but the module has {count} ports (0 to {})",
                count - 1
            ),
        };
        self.record(self.me, None, message.clone());
        message
    }

    /// Function `p` of module `m` (global port `id`) returned a value of another type.
    #[cold]
    #[inline(never)]
    fn bad_result(&self, m: usize, p: usize, id: usize, value: &Value) -> ModuleError {
        let name = self.plan.port_names[m][p];
        let message = format!(
            "fn-out `{name}` returned `{}`, but it returns `{}`",
            value.port_type(),
            self.plan.rets[id]
        );
        self.record(m, Some(name), message.clone());
        ModuleError::new(message)
    }

    /// Keeps the first misuse of a handler (later ones are usually its consequences).
    #[cold]
    fn record(&self, module: usize, handler: Option<&'static str>, message: String) {
        self.state.stop.set(true);
        let first = self.state.misuse.take();
        self.state.misuse.set(Some(first.unwrap_or(Misuse {
            module,
            handler,
            message,
        })));
    }
}

/// `a signal`, `an out`, ...
fn with_article(kind: PortKind) -> String {
    let article = match kind {
        PortKind::Out | PortKind::In => "an",
        _ => "a",
    };
    format!("{article} {}", kind.word())
}

impl Context for Ctx<'_> {
    fn emit(&mut self, signal: usize, value: Value) {
        let Some((id, gate)) = self.admit(signal, PortKind::Signal, &value) else {
            return self.refuse_value(signal, PortKind::Signal, value, "emit");
        };
        // An unconnected signal costs nothing.
        if gate & LINKED != 0 {
            self.state.queue.push(id as u32, value);
        } else {
            forget_if_scalar(value);
        }
    }

    fn publish(&mut self, out: usize, value: Value) {
        let Some((id, _)) = self.admit(out, PortKind::Out, &value) else {
            return self.refuse_value(out, PortKind::Out, value, "publish");
        };
        store(&mut self.state.values[id], value);
    }

    fn emit_scalar(&mut self, signal: usize, value: Scalar) {
        let Some((id, gate)) = self.admit_tag(signal, PortKind::Signal, value.tag()) else {
            return self.refuse_scalar(signal, PortKind::Signal, value, "emit");
        };
        if gate & LINKED != 0 {
            self.state.queue.push_scalar(id as u32, value);
        }
    }

    fn publish_scalar(&mut self, out: usize, value: Scalar) {
        let Some((id, _)) = self.admit_tag(out, PortKind::Out, value.tag()) else {
            return self.refuse_scalar(out, PortKind::Out, value, "publish");
        };
        store(&mut self.state.values[id], value.value());
    }

    fn published_mut(&mut self, out: usize) -> &mut Value {
        match self.port_id(out, Some(PortKind::Out), "published_mut") {
            Some(id) => &mut self.state.values[id],
            None => {
                self.state.scratch = Value::Unit;
                &mut self.state.scratch
            }
        }
    }

    fn input_at(&self, input: usize, connection: usize) -> Option<&Value> {
        let id = self.port_id(input, Some(PortKind::In), "input")?;
        self.plan
            .links(id)
            .get(connection)
            .map(|&out| &self.state.values[out as usize])
    }

    fn connections(&self, port: usize) -> usize {
        self.port_id(port, None, "connections")
            .map_or(0, |id| self.plan.links(id).len())
    }

    fn call(&mut self, input: usize, arg: &Value) -> Result<Value, ModuleError> {
        self.call_at(input, 0, arg)
    }

    fn call_at(
        &mut self,
        input: usize,
        connection: usize,
        arg: &Value,
    ) -> Result<Value, ModuleError> {
        let Some((id, _)) = self.admit(input, PortKind::FnIn, arg) else {
            return Err(ModuleError::new(self.refuse(
                input,
                Some(PortKind::FnIn),
                Some(arg),
                "call",
            )));
        };
        let Some(&callee) = self.plan.links(id).get(connection) else {
            return Err(ModuleError::new(if connection == 0 {
                format!(
                    "function input `{}` is not connected",
                    self.plan.port_label(id)
                )
            } else {
                format!(
                    "function input `{}` has no link {connection}",
                    self.plan.port_label(id)
                )
            }));
        };
        let (m, p) = self.plan.owner[callee as usize];
        let (m, p) = (m as usize, p as usize);
        let Some(mut module) = self.modules[m].take() else {
            self.state.reentered.get_or_insert(callee);
            self.state.stop.set(true);
            return Err(ModuleError::new(format!(
                "re-entrant call into `{}` while it is running",
                self.plan.port_label(callee as usize)
            )));
        };
        // Put back even if the callee panics (which goes on unwinding): a caller that catches
        // the panic (the plugin boundary) ends the run, and the module must be there to finish.
        let result = catch_unwind(AssertUnwindSafe(|| {
            module.call(
                p,
                arg,
                &mut Ctx {
                    me: m,
                    base: self.plan.base[m] as usize,
                    gates: self.plan.gates_of(m),
                    plan: self.plan,
                    state: self.state,
                    modules: self.modules,
                },
            )
        }));
        self.modules[m] = Some(module);
        let result = result.unwrap_or_else(|panic| resume_unwind(panic));
        // A misuse by the callee is reported in the callee's function, not the caller's handler.
        if let Some(x) = self.state.misuse.get_mut()
            && x.module == m
            && x.handler.is_none()
        {
            x.handler = Some(self.plan.port_names[m][p]);
        }
        let result = result.and_then(|value| {
            if self.plan.rets[callee as usize].admits(&value) {
                Ok(value)
            } else {
                Err(self.bad_result(m, p, callee as usize, &value))
            }
        });
        result.map_err(|e| ModuleError {
            message: format!(
                "in call to `{}`: {}",
                self.plan.port_label(callee as usize),
                e.message
            ),
            ..e
        })
    }

    fn stop_run(&mut self) {
        self.state.stop.set(true);
    }

    fn run_info(&self) -> &RunInfo {
        &self.state.info
    }

    fn module_name(&self) -> &str {
        &self.plan.names[self.me]
    }

    fn progress(&mut self, progress: Progress) {
        if let Some(f) = &mut self.state.on_progress {
            f(progress);
        }
    }
}
