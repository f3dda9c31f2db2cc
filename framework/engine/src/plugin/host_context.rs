//! The host's `Context` as a plugin's module sees it: every call guarded on the host's side.

use skyrs_api::plugin as abi;
use skyrs_api::{Context, ModuleError, Progress, RunInfo, Scalar, Value};
use std::cell::RefCell;

/// The host's `Context` as a plugin's module sees it.
///
/// Every `Context` method a plugin calls runs host code. A panic there must not unwind into the
/// plugin: the plugin's copy of the standard library cannot catch it ("Rust cannot catch
/// foreign exceptions") and the process aborts. So each call is guarded here, on the host's
/// side, with the host's `catch_unwind`. The runtime's own context does not panic on a bad
/// port (it reports it as a run error); what is left is code it runs for the plugin: modules
/// reached through `call`, and the progress display. A caught panic fails the plugin's method
/// when it returns, and from then on the context does nothing (the run is ending).
pub(super) struct HostContext<'c> {
    inner: &'c mut dyn Context,
    /// The first panic caught, as `skyrs panicked at FILE:LINE:COL: MESSAGE (in `emit`)`.
    pub(super) panic: RefCell<Option<String>>,
    /// What `published_mut` lends after a panic.
    scratch: Value,
}

impl<'c> HostContext<'c> {
    pub(super) fn new(inner: &'c mut dyn Context) -> Self {
        Self {
            inner,
            panic: RefCell::new(None),
            scratch: Value::Unit,
        }
    }
}

/// Runs `f` (host code) and records a panic in it in `panic`; `None` if it panicked or an
/// earlier call did.
fn guarded<T>(panic: &RefCell<Option<String>>, what: &str, f: impl FnOnce() -> T) -> Option<T> {
    if panic.borrow().is_some() {
        return None;
    }
    abi::guard(f)
        .map_err(|caught| {
            *panic.borrow_mut() = Some(format!(
                "skyrs {caught} (in `{what}`, called by the plugin's module)"
            ));
        })
        .ok()
}

impl Context for HostContext<'_> {
    fn emit(&mut self, signal: usize, value: Value) {
        let Self { inner, panic, .. } = self;
        guarded(panic, "emit", move || inner.emit(signal, value));
    }

    fn publish(&mut self, out: usize, value: Value) {
        let Self { inner, panic, .. } = self;
        guarded(panic, "publish", move || inner.publish(out, value));
    }

    fn emit_scalar(&mut self, signal: usize, value: Scalar) {
        let Self { inner, panic, .. } = self;
        guarded(panic, "emit", move || inner.emit_scalar(signal, value));
    }

    fn publish_scalar(&mut self, out: usize, value: Scalar) {
        let Self { inner, panic, .. } = self;
        guarded(panic, "publish", move || inner.publish_scalar(out, value));
    }

    fn published_mut(&mut self, out: usize) -> &mut Value {
        let Self {
            inner,
            panic,
            scratch,
        } = self;
        match guarded(panic, "published_mut", move || inner.published_mut(out)) {
            Some(value) => value,
            None => {
                *scratch = Value::Unit;
                scratch
            }
        }
    }

    fn input_at(&self, input: usize, connection: usize) -> Option<&Value> {
        guarded(&self.panic, "input", || {
            self.inner.input_at(input, connection)
        })
        .flatten()
    }

    fn connections(&self, port: usize) -> usize {
        guarded(&self.panic, "connections", || self.inner.connections(port)).unwrap_or(0)
    }

    fn call(&mut self, input: usize, arg: &Value) -> Result<Value, ModuleError> {
        let Self { inner, panic, .. } = self;
        guarded(panic, "call", move || inner.call(input, arg)).unwrap_or_else(|| {
            Err(ModuleError::new(
                "the call was not made: skyrs failed (see the run's error)",
            ))
        })
    }

    fn call_at(
        &mut self,
        input: usize,
        connection: usize,
        arg: &Value,
    ) -> Result<Value, ModuleError> {
        let Self { inner, panic, .. } = self;
        guarded(panic, "call", move || inner.call_at(input, connection, arg)).unwrap_or_else(|| {
            Err(ModuleError::new(
                "the call was not made: skyrs failed (see the run's error)",
            ))
        })
    }

    fn stop_run(&mut self) {
        let Self { inner, panic, .. } = self;
        guarded(panic, "stop_run", move || inner.stop_run());
    }

    // Field reads, which cannot panic.
    fn run_info(&self) -> &RunInfo {
        self.inner.run_info()
    }
    fn module_name(&self) -> &str {
        self.inner.module_name()
    }

    fn progress(&mut self, progress: Progress) {
        let Self { inner, panic, .. } = self;
        guarded(panic, "progress", move || inner.progress(progress));
    }
}
