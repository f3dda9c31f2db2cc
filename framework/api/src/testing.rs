//! A `Context` for unit-testing a module alone: it records emitted events and published
//! values, serves inputs the test sets, and answers function calls with a closure; and
//! [`build_with_defaults`], a module instance without a script.

use crate::config::{Config, ConfigValue};
use crate::module::{BuildArgs, Context, Factory, Module, ModuleError, ModuleSpec, RunInfo};
use crate::value::Value;
use std::collections::HashMap;

/// Builds instance `name` with the configuration of `spec`'s defaults plus `given`, seed 1 and
/// no script folder. Panics if the factory refuses it (a test's own mistake).
pub fn build_with_defaults(
    spec: &ModuleSpec,
    factory: Factory,
    name: &str,
    given: &[(&str, ConfigValue)],
) -> Box<dyn Module> {
    let config = Config::with_defaults(&spec.config, given);
    let args = BuildArgs {
        name,
        config: &config,
        seed: 1,
        base_dir: None,
    };
    factory(&args).unwrap_or_else(|e| panic!("building `{name}`: {e:?}"))
}

type CallHandler = Box<dyn FnMut(usize, &Value) -> Result<Value, ModuleError>>;
type CallAtHandler = Box<dyn FnMut(usize, usize, &Value) -> Result<Value, ModuleError>>;

pub struct TestContext {
    /// `(signal port, value)` in emission order.
    pub emitted: Vec<(usize, Value)>,
    /// Published values by output port.
    pub published: HashMap<usize, Value>,
    /// Values served on input ports (one connection each).
    pub inputs: HashMap<usize, Value>,
    pub info: RunInfo,
    pub stopped: bool,
    /// How many links a port has, where a test says (list ports); others have one if served.
    pub links: HashMap<usize, usize>,
    call: Option<CallHandler>,
    call_at: Option<CallAtHandler>,
    name: String,
}

impl Default for TestContext {
    fn default() -> Self {
        Self::new()
    }
}

impl TestContext {
    pub fn new() -> Self {
        Self {
            emitted: Vec::new(),
            published: HashMap::new(),
            inputs: HashMap::new(),
            info: RunInfo::default(),
            stopped: false,
            links: HashMap::new(),
            call: None,
            call_at: None,
            name: "test".into(),
        }
    }

    /// Answers `ctx.call(input, arg)` with `f(input, arg)`.
    pub fn on_call(
        mut self,
        f: impl FnMut(usize, &Value) -> Result<Value, ModuleError> + 'static,
    ) -> Self {
        self.call = Some(Box::new(f));
        self
    }

    /// Answers `ctx.call_at(input, link, arg)` (calls on list ports) with `f(input, link, arg)`;
    /// plain calls are link 0.
    pub fn on_call_at(
        mut self,
        f: impl FnMut(usize, usize, &Value) -> Result<Value, ModuleError> + 'static,
    ) -> Self {
        self.call_at = Some(Box::new(f));
        self
    }

    /// Takes the events emitted so far.
    pub fn take_emitted(&mut self) -> Vec<(usize, Value)> {
        std::mem::take(&mut self.emitted)
    }
}

impl Context for TestContext {
    fn emit(&mut self, signal: usize, value: Value) {
        self.emitted.push((signal, value));
    }
    fn publish(&mut self, out: usize, value: Value) {
        self.published.insert(out, value);
    }
    fn published_mut(&mut self, out: usize) -> &mut Value {
        self.published.entry(out).or_default()
    }
    fn input_at(&self, input: usize, connection: usize) -> Option<&Value> {
        (connection == 0).then(|| self.inputs.get(&input)).flatten()
    }
    fn connections(&self, port: usize) -> usize {
        match self.links.get(&port) {
            Some(&n) => n,
            None => usize::from(
                self.inputs.contains_key(&port) || self.call.is_some() || self.call_at.is_some(),
            ),
        }
    }
    fn call(&mut self, input: usize, arg: &Value) -> Result<Value, ModuleError> {
        self.call_at(input, 0, arg)
    }
    fn call_at(&mut self, input: usize, link: usize, arg: &Value) -> Result<Value, ModuleError> {
        match (&mut self.call_at, &mut self.call) {
            (Some(f), _) => f(input, link, arg),
            (None, Some(f)) if link == 0 => f(input, arg),
            _ => Err(ModuleError::new(format!(
                "TestContext: no call handler for link {link} of port {input}"
            ))),
        }
    }
    fn stop_run(&mut self) {
        self.stopped = true;
    }
    fn run_info(&self) -> &RunInfo {
        &self.info
    }
    fn module_name(&self) -> &str {
        &self.name
    }
}
