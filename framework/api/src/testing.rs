//! A `Context` for unit-testing a module alone: it records emitted events and published
//! values, serves inputs the test sets, and answers function calls with a closure; and
//! [`build_with_defaults`], a module instance without a script.

use crate::config::{Config, ConfigValue};
use crate::module::{BuildArgs, Context, Factory, Module, ModuleError, ModuleSpec, RunInfo};
use crate::value::Value;
use std::collections::{HashMap, HashSet};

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
    /// Values served on list inputs (`many`), one per link: `input_at(port, link)` is the
    /// `link`-th, `connections(port)` their number. A port here is not looked up in `inputs`.
    pub list_inputs: HashMap<usize, Vec<Value>>,
    /// Out ports some input reads: `connections` answers 1 for them (a module may skip
    /// publishing on an out nobody reads).
    pub read_outs: HashSet<usize>,
    pub info: RunInfo,
    pub stopped: bool,
    call: Option<CallHandler>,
    call_at: Option<CallAtHandler>,
    /// Links of the function inputs `on_call_at` serves.
    fn_links: HashMap<usize, usize>,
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
            list_inputs: HashMap::new(),
            read_outs: HashSet::new(),
            info: RunInfo::default(),
            stopped: false,
            call: None,
            call_at: None,
            fn_links: HashMap::new(),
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

    /// Answers `ctx.call_at(input, link, arg)` (and `ctx.call`, link 0) with
    /// `f(input, link, arg)`, for function list ports: `links` gives each such input its
    /// number of links, which `connections` reports and `call_at` checks.
    pub fn on_call_at(
        mut self,
        links: &[(usize, usize)],
        f: impl FnMut(usize, usize, &Value) -> Result<Value, ModuleError> + 'static,
    ) -> Self {
        self.fn_links.extend(links.iter().copied());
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
        match self.list_inputs.get(&input) {
            Some(links) => links.get(connection),
            None => (connection == 0).then(|| self.inputs.get(&input)).flatten(),
        }
    }
    fn connections(&self, port: usize) -> usize {
        if let Some(links) = self.list_inputs.get(&port) {
            return links.len();
        }
        if let Some(&n) = self.fn_links.get(&port) {
            return n;
        }
        usize::from(
            self.inputs.contains_key(&port)
                || self.read_outs.contains(&port)
                || self.call.is_some()
                || self.call_at.is_some(),
        )
    }
    fn call(&mut self, input: usize, arg: &Value) -> Result<Value, ModuleError> {
        match (&mut self.call, &self.call_at) {
            (Some(f), _) => f(input, arg),
            (None, Some(_)) => self.call_at(input, 0, arg),
            (None, None) => Err(ModuleError::new("TestContext: no call handler set")),
        }
    }
    fn call_at(
        &mut self,
        input: usize,
        connection: usize,
        arg: &Value,
    ) -> Result<Value, ModuleError> {
        if self.call_at.is_none() {
            return match connection {
                0 => self.call(input, arg),
                _ => Err(ModuleError::new(format!(
                    "TestContext: no call_at handler set for link {connection} of input {input}"
                ))),
            };
        }
        let links = self.fn_links.get(&input).copied().unwrap_or(1);
        if connection >= links {
            return Err(ModuleError::new(format!(
                "function input {input} has no link {connection} ({links} links)"
            )));
        }
        let f = self.call_at.as_mut().expect("checked above");
        f(input, connection, arg)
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
