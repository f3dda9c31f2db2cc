//! Declaring a module type once: its ports as one enum, its configuration as one struct.
//!
//! ```
//! use skyrs_api::{ModuleConfig, ModuleSpec, Ports};
//!
//! /// The ports of a counter.
//! #[derive(Ports)]
//! enum Port {
//!     /// one tick
//!     #[port(slot, Unit, required)]
//!     Tick,
//!     /// the count so far, after each tick
//!     #[port(signal, Int)]
//!     Count,
//! }
//!
//! #[derive(ModuleConfig, serde::Deserialize)]
//! struct Cfg {
//!     /// the count to start from
//!     #[config(default = 0)]
//!     start: i64,
//! }
//!
//! let spec = ModuleSpec::declare::<Port, Cfg>("Counter", "Counts ticks.");
//! assert_eq!(spec.ports[1].name, "count");
//! assert_eq!(Port::from_index(1), Some(Port::Count));
//! assert_eq!(spec.config[0].name, "start");
//! ```
//!
//! `#[derive(Ports)]` numbers the ports by their position, names each after its variant in
//! snake case (`EpisodeStart` is `episode_start`; `name = "..."` overrides it), documents it
//! with its `///` comment and refuses two ports of one name and kind (one name may serve a
//! signal and an out: a connection picks by the kind of its other end). The attribute is
//! `#[port(KIND, TYPE [, required] [, many | max = N] [, name = "..."] [, after = INPUT.SLOT]...)]`
//! with KIND one of `signal`, `slot`, `out`, `input`, `fn_out`, `fn_in`, and TYPE a
//! [`PortType`](crate::PortType) variant (`Vector`, `Object("...")`) or any expression of type `PortType`; a
//! function port's type is `ARG -> RESULT`. `many` lets a sink take any number of links, read
//! by index (a list port). `after = INPUT.SLOT` (slots only, any number of times) declares a
//! delivery order ([`PortSpec::after`](crate::PortSpec::after)): every signal connected to this
//! slot must be connected, in an earlier line, to slot `SLOT` of the module feeding this
//! module's input `INPUT`, so that module has handled the event first; the graph builder
//! refuses an agent that breaks it, at both connections, and a provider without a slot `SLOT`.
//! `#[port(flatten)] Common(CommonPorts)` puts another `Ports` enum's ports at that position, so
//! modules can share a set of ports (and code generic over `P: Ports + From<CommonPorts>`).
//! The derive also implements `Clone`, `Copy`, `Debug`, `PartialEq` and `Eq`; do not derive
//! them as well.
//!
//! ```
//! # use skyrs_api::{PortKind, Ports};
//! /// A slot and a signal of one name, as a filter that passes values on.
//! #[derive(Ports)]
//! enum Port {
//!     /// a value to filter
//!     #[port(slot, Real)]
//!     Value,
//!     /// the filtered value
//!     #[port(signal, Real, name = "value")]
//!     Filtered,
//! }
//! let specs = Port::specs();
//! assert_eq!((specs[1].name, specs[1].kind), ("value", PortKind::Signal));
//! ```
//!
//! ```
//! # use skyrs_api::{PortType, Ports, ProviderSlot};
//! /// A task that reads the simulator when an episode starts: the simulator must be reset first.
//! #[derive(Ports)]
//! enum Port {
//!     /// start an episode from the reset observation
//!     #[port(slot, Int, after = observation.reset)]
//!     EpisodeStart,
//!     /// the simulator's observation
//!     #[port(input, Vector)]
//!     Observation,
//! }
//! let specs = Port::specs();
//! assert_eq!(specs[0].after, [ProviderSlot { input: "observation", slot: "reset" }]);
//! ```
//!
//! A delivery order goes on a slot and names one of the module's own inputs (when its ports
//! are flattened from another enum, the registry checks the input instead):
//!
//! ```compile_fail
//! #[derive(skyrs_api::Ports)]
//! enum Port {
//!     /// not a slot
//!     #[port(signal, Int, after = observation.reset)]
//!     Start,
//!     /// read
//!     #[port(input, Vector)]
//!     Observation,
//! }
//! ```
//!
//! ```compile_fail
//! #[derive(skyrs_api::Ports)]
//! enum Port {
//!     /// `observation` is an out here, not an input
//!     #[port(slot, Int, after = observation.reset)]
//!     Start,
//!     /// published
//!     #[port(out, Vector)]
//!     Observation,
//! }
//! ```
//!
//! ```compile_fail
//! /// Two slots of one name could not be told apart in a script.
//! #[derive(skyrs_api::Ports)]
//! enum Port {
//!     /// one
//!     #[port(slot, Real)]
//!     Value,
//!     /// another
//!     #[port(slot, Int, name = "value")]
//!     Other,
//! }
//! ```
//!
//! `#[derive(ModuleConfig)]` makes one config key per field, named after it, typed by the
//! field's Rust type ([`ConfigField`]), documented by its `///` comment, with
//! `#[config(default = EXPR)]` for a default (no default: the key must be given). A field whose
//! Rust type is read through serde from a string or a block (an enum, a nested struct) names
//! its config type: `#[config(ty = Str, default = "replacing")]`. Derive `serde::Deserialize`
//! on the same struct: [`ModuleConfig::from_config`] reads it. A field marked
//! `#[config(flatten)]` (with `#[serde(flatten)]`) is a struct deriving `ModuleConfig` whose
//! keys are the module's own, where the field stands: keys shared by several module types.
//!
//! ```
//! use skyrs_api::{ModuleConfig, ModuleSpec, Ports};
//!
//! #[derive(Ports)]
//! enum Port {
//!     /// the latest state
//!     #[port(out, Vector)]
//!     State,
//!     /// a new state
//!     #[port(signal, Vector, name = "state")]
//!     StateChanged,
//! }
//!
//! /// Keys several module types share.
//! #[derive(ModuleConfig, serde::Deserialize)]
//! struct Shared {
//!     /// step length (m)
//!     #[config(default = 0.1)]
//!     step: f64,
//! }
//!
//! #[derive(ModuleConfig, serde::Deserialize)]
//! struct Cfg {
//!     /// input file
//!     #[config(default = "")]
//!     file: String,
//!     #[serde(flatten)]
//!     #[config(flatten)]
//!     shared: Shared,
//! }
//!
//! let spec = ModuleSpec::declare::<Port, Cfg>("Stepper", "Steps.");
//! assert_eq!([spec.ports[0].name, spec.ports[1].name], ["state", "state"]);
//! let keys: Vec<&str> = spec.config.iter().map(|k| k.name).collect();
//! assert_eq!(keys, ["file", "step"]);
//! ```
//!
//! Two ports of one name and kind are refused when the module compiles:
//!
//! ```compile_fail
//! #[derive(skyrs_api::Ports)]
//! enum Port {
//!     /// a tick
//!     #[port(slot, Unit)]
//!     Tick,
//!     /// another tick
//!     #[port(slot, Unit, name = "tick")]
//!     TickIn,
//! }
//! ```

use crate::config::{Config, ConfigError, ConfigKey, ConfigType, ConfigValue};
use crate::module::{Context, ModuleError, ModuleSpec};
use crate::port::PortSpec;
use crate::value::{Action, Record, Value};
use serde::de::DeserializeOwned;

pub use skyrs_derive::{ModuleConfig, Ports};

/// A module type's ports: one enum variant per port, generated by `#[derive(Ports)]`.
pub trait Ports: Copy + Eq + std::fmt::Debug + 'static {
    /// How many ports.
    const COUNT: usize;
    /// The declarations, in index order.
    fn specs() -> Vec<PortSpec>;
    /// The port's index in [`ModuleSpec::ports`].
    fn index(self) -> usize;
    /// The port of index `index`, if the module has one.
    fn from_index(index: usize) -> Option<Self>;
    /// The port's name in scripts.
    fn name(self) -> &'static str;

    /// The port a handler was called for, or an error naming the index (the runtime calls a
    /// handler only for the module's own ports, so this fails only on a runtime bug).
    #[inline]
    fn of(index: usize) -> Result<Self, ModuleError> {
        Self::from_index(index).ok_or_else(|| no_port(index))
    }

    /// The error for a port the module declared but whose event or call it does not handle.
    #[cold]
    fn unhandled(self) -> ModuleError {
        unhandled_port(self.name())
    }

    /// The error for a value of the wrong shape on this port.
    #[cold]
    fn bad_value(self, value: &Value) -> ModuleError {
        ModuleError::bad_value(self.name(), value)
    }
}

// The errors are out of line: a handler's hot path then carries a call, not the formatting.
#[cold]
#[inline(never)]
fn unhandled_port(name: &str) -> ModuleError {
    ModuleError::new(format!("port `{name}` is not handled by the module"))
}

#[cold]
#[inline(never)]
fn unexpected_value(port: &str, expected: &str, value: &Value) -> ModuleError {
    ModuleError::new(format!(
        "port `{port}` expected {expected} but got {value:?}"
    ))
}

#[cold]
#[inline(never)]
fn no_port(index: usize) -> ModuleError {
    ModuleError::new(format!("the module has no port {index}"))
}

/// A module without ports.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum NoPorts {}

impl Ports for NoPorts {
    const COUNT: usize = 0;
    fn specs() -> Vec<PortSpec> {
        Vec::new()
    }
    fn index(self) -> usize {
        match self {}
    }
    fn from_index(_: usize) -> Option<Self> {
        None
    }
    fn name(self) -> &'static str {
        match self {}
    }
}

/// A module type's configuration: one key per field, generated by `#[derive(ModuleConfig)]`.
pub trait ModuleConfig: Sized {
    /// The keys, in field order.
    fn keys() -> Vec<ConfigKey>;

    /// Reads the checked configuration (every key present, of its declared type). Errors
    /// name the key, so the engine points at its value in the script.
    fn from_config(config: &Config) -> Result<Self, ConfigError>
    where
        Self: DeserializeOwned,
    {
        config.deserialize()
    }
}

/// A module without configuration.
impl ModuleConfig for () {
    fn keys() -> Vec<ConfigKey> {
        Vec::new()
    }
}

/// A Rust type a config key can have: its [`ConfigType`] and how a default is written.
pub trait ConfigField {
    const TYPE: ConfigType;
    fn to_config_value(&self) -> ConfigValue;
}

macro_rules! config_field {
    ($ty:ty, $config:ident, |$x:ident| $value:expr) => {
        impl ConfigField for $ty {
            const TYPE: ConfigType = ConfigType::$config;
            fn to_config_value(&self) -> ConfigValue {
                let $x = self;
                $value
            }
        }
    };
}

config_field!(f64, Real, |x| ConfigValue::Real(*x));
config_field!(bool, Bool, |x| ConfigValue::Bool(*x));
config_field!(i64, Int, |x| ConfigValue::Int(*x));
config_field!(i32, Int, |x| ConfigValue::Int(i64::from(*x)));
config_field!(u32, Int, |x| ConfigValue::Int(i64::from(*x)));
config_field!(u64, Int, |x| ConfigValue::Int(*x as i64));
config_field!(usize, Int, |x| ConfigValue::Int(*x as i64));
config_field!(String, Str, |x| ConfigValue::Str(x.clone()));
config_field!(Vec<f64>, RealList, |x| ConfigValue::List(
    x.iter().map(|v| ConfigValue::Real(*v)).collect()
));
config_field!(Vec<i64>, IntList, |x| ConfigValue::List(
    x.iter().map(|v| ConfigValue::Int(*v)).collect()
));
config_field!(Vec<usize>, IntList, |x| ConfigValue::List(
    x.iter().map(|v| ConfigValue::Int(*v as i64)).collect()
));
config_field!(Vec<String>, StrList, |x| ConfigValue::List(
    x.iter().map(|v| ConfigValue::Str(v.clone())).collect()
));
config_field!(Vec<Vec<f64>>, List, |x| ConfigValue::List(
    x.iter().map(|row| row.to_config_value()).collect()
));

impl From<f64> for ConfigValue {
    fn from(x: f64) -> Self {
        ConfigValue::Real(x)
    }
}
impl From<i64> for ConfigValue {
    fn from(x: i64) -> Self {
        ConfigValue::Int(x)
    }
}
impl From<bool> for ConfigValue {
    fn from(x: bool) -> Self {
        ConfigValue::Bool(x)
    }
}
impl From<&str> for ConfigValue {
    fn from(x: &str) -> Self {
        ConfigValue::Str(x.to_string())
    }
}

impl ModuleSpec {
    /// The declaration of a module type whose ports are `P` and whose configuration is `C`.
    pub fn declare<P: Ports, C: ModuleConfig>(
        type_name: &'static str,
        doc: &'static str,
    ) -> ModuleSpec {
        ModuleSpec {
            type_name,
            doc,
            ports: P::specs(),
            config: C::keys(),
        }
    }
}

/// A value read from a port in the type the module expects.
pub trait FromValue<'a>: Sized {
    /// What the port should carry, for the error message.
    const EXPECTED: &'static str;
    fn from_value(value: &'a Value) -> Option<Self>;
}

macro_rules! from_value {
    ($ty:ty, $expected:literal, $method:ident) => {
        impl<'a> FromValue<'a> for $ty {
            const EXPECTED: &'static str = $expected;
            fn from_value(value: &'a Value) -> Option<Self> {
                value.$method()
            }
        }
    };
}

from_value!(f64, "a real number", as_real);
from_value!(i64, "an integer", as_int);
from_value!(bool, "a boolean", as_bool);
from_value!(&'a [f64], "a vector", as_vector);
from_value!(&'a [i64], "a list of integers", as_int_list);
from_value!(&'a Action, "an action", as_action);
from_value!(&'a str, "a text", as_text);
from_value!(&'a Record, "a record", as_record);

impl<'a> FromValue<'a> for &'a Value {
    const EXPECTED: &'static str = "a value";
    fn from_value(value: &'a Value) -> Option<Self> {
        Some(value)
    }
}

/// Reads `value` (which arrived on `port`) as `T`, or an error naming the port.
#[inline]
pub fn expect<'a, T: FromValue<'a>, P: Ports>(port: P, value: &'a Value) -> Result<T, ModuleError> {
    match T::from_value(value) {
        Some(x) => Ok(x),
        None => Err(unexpected_value(port.name(), T::EXPECTED, value)),
    }
}

/// Port-typed access to a [`Context`]: the module names its own ports by their enum variant,
/// never by a number, and reads values in the type it expects.
pub trait PortContext {
    /// Queues an event on signal `port`.
    fn send<P: Ports>(&mut self, port: P, value: impl Into<Value>);
    /// Publishes `value` on output `port`.
    fn set<P: Ports>(&mut self, port: P, value: impl Into<Value>);
    /// The stored value of output `port`, for in-place updates.
    fn set_mut<P: Ports>(&mut self, port: P) -> &mut Value;
    /// The value on the `link`-th output connected to input `port`, if connected.
    fn get_at<P: Ports>(&self, port: P, link: usize) -> Option<&Value>;
    /// How many links `port` has (a list port's length).
    fn links<P: Ports>(&self, port: P) -> usize;
    /// Calls the function on the `link`-th link of function input `port`.
    fn invoke_at<P: Ports>(
        &mut self,
        port: P,
        link: usize,
        arg: &Value,
    ) -> Result<Value, ModuleError>;

    /// The value on the output connected to input `port`, if connected.
    fn get<P: Ports>(&self, port: P) -> Option<&Value> {
        self.get_at(port, 0)
    }
    /// The value on input `port` as `T`; an error naming the port if it is unconnected or of
    /// another type.
    fn read<'a, T: FromValue<'a>, P: Ports>(&'a self, port: P) -> Result<T, ModuleError> {
        self.read_at(port, 0)
    }
    /// As [`read`](Self::read), from the `link`-th link of a list port.
    fn read_at<'a, T: FromValue<'a>, P: Ports>(
        &'a self,
        port: P,
        link: usize,
    ) -> Result<T, ModuleError> {
        let value = self.get_at(port, link).ok_or_else(|| {
            ModuleError::new(format!("input `{}` has no link {link}", port.name()))
        })?;
        expect(port, value)
    }
    /// Calls the function connected to function input `port`.
    fn invoke<P: Ports>(&mut self, port: P, arg: &Value) -> Result<Value, ModuleError> {
        self.invoke_at(port, 0, arg)
    }
    fn is_linked<P: Ports>(&self, port: P) -> bool {
        self.links(port) > 0
    }
}

impl PortContext for dyn Context + '_ {
    // A number goes in registers (`emit_scalar`); for a value of a known type the choice is
    // made at compile time.
    #[inline]
    fn send<P: Ports>(&mut self, port: P, value: impl Into<Value>) {
        let value = value.into();
        match value.as_scalar() {
            Some(scalar) => {
                // It owns nothing: no drop to call.
                std::mem::forget(value);
                self.emit_scalar(port.index(), scalar)
            }
            None => self.emit(port.index(), value),
        }
    }
    #[inline]
    fn set<P: Ports>(&mut self, port: P, value: impl Into<Value>) {
        let value = value.into();
        match value.as_scalar() {
            Some(scalar) => {
                // It owns nothing: no drop to call.
                std::mem::forget(value);
                self.publish_scalar(port.index(), scalar)
            }
            None => self.publish(port.index(), value),
        }
    }
    #[inline]
    fn set_mut<P: Ports>(&mut self, port: P) -> &mut Value {
        self.published_mut(port.index())
    }
    #[inline]
    fn get_at<P: Ports>(&self, port: P, link: usize) -> Option<&Value> {
        self.input_at(port.index(), link)
    }
    #[inline]
    fn links<P: Ports>(&self, port: P) -> usize {
        self.connections(port.index())
    }
    #[inline]
    fn invoke_at<P: Ports>(
        &mut self,
        port: P,
        link: usize,
        arg: &Value,
    ) -> Result<Value, ModuleError> {
        self.call_at(port.index(), link, arg)
    }
}

impl From<f64> for Value {
    fn from(x: f64) -> Self {
        Value::Real(x)
    }
}
impl From<i64> for Value {
    fn from(x: i64) -> Self {
        Value::Int(x)
    }
}
impl From<bool> for Value {
    fn from(x: bool) -> Self {
        Value::Bool(x)
    }
}
impl From<Vec<f64>> for Value {
    fn from(x: Vec<f64>) -> Self {
        Value::Vector(x)
    }
}
impl From<Vec<i64>> for Value {
    fn from(x: Vec<i64>) -> Self {
        Value::IntList(x)
    }
}
impl From<Action> for Value {
    fn from(x: Action) -> Self {
        Value::Action(Box::new(x))
    }
}
impl From<String> for Value {
    fn from(x: String) -> Self {
        Value::Text(x)
    }
}
impl From<()> for Value {
    fn from((): ()) -> Self {
        Value::Unit
    }
}
impl From<Record> for Value {
    fn from(x: Record) -> Self {
        Value::Record(x)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::port::PortKind;
    use crate::value::PortType;

    /// Shared ports, flattened into two modules' port sets.
    #[derive(Ports)]
    enum Common {
        /// a state
        #[port(slot, Vector, required)]
        State,
        /// the features
        #[port(fn_in, Vector -> Vector)]
        Features,
    }

    #[derive(Ports)]
    enum Learner {
        /// the value
        #[port(out, Real)]
        Value,
        #[port(flatten)]
        Common(Common),
        /// the chosen action
        #[port(signal, Action, name = "action")]
        ActionSignal,
        /// the last action
        #[port(out, Action)]
        Action,
        /// the sub-FAs
        #[port(fn_in, Unit -> Object("x"), many)]
        Sub,
    }

    #[test]
    fn ports_are_numbered_in_order_through_flattened_sets() {
        let specs = Learner::specs();
        let names: Vec<_> = specs.iter().map(|p| (p.name, p.kind)).collect();
        assert_eq!(
            names,
            vec![
                ("value", PortKind::Out),
                ("state", PortKind::Slot),
                ("features", PortKind::FnIn),
                ("action", PortKind::Signal),
                ("action", PortKind::Out),
                ("sub", PortKind::FnIn),
            ]
        );
        assert_eq!(Learner::COUNT, 6);
        assert!(specs[1].required && !specs[0].required);
        assert_eq!(
            (specs[2].ty, specs[2].ret),
            (PortType::Vector, PortType::Vector)
        );
        assert_eq!(specs[5].ret, PortType::Object("x"));
        assert_eq!(specs[5].max_connections, None, "`many`");
        assert_eq!(specs[2].max_connections, Some(1));
        assert_eq!(specs[1].doc, "a state");
        for (i, spec) in specs.iter().enumerate() {
            let p = Learner::from_index(i).unwrap();
            assert_eq!(p.index(), i);
            assert_eq!(p.name(), spec.name);
        }
        assert_eq!(Learner::from_index(6), None);
        assert_eq!(
            Learner::from(Common::Features),
            Learner::Common(Common::Features)
        );
        assert_eq!(Learner::Common(Common::Features).index(), 2);
        assert!(Learner::of(99).is_err());
    }

    /// Inputs a delivery order names: one of a flattened set (which the derive cannot see, so
    /// the registry checks it) and one whose script name is a Rust keyword.
    #[derive(Ports)]
    enum Reader {
        #[port(flatten)]
        Common(Observed),
        /// the episode's return
        #[port(input, Real, name = "return")]
        Return,
        /// start an episode after both providers have been reset
        #[port(slot, Int, after = observation.reset, after = return.clear)]
        Start,
    }

    #[derive(Ports)]
    enum Observed {
        /// the observation
        #[port(input, Vector)]
        Observation,
    }

    #[test]
    fn delivery_orders_name_inputs_by_their_script_names() {
        use crate::port::ProviderSlot;
        let specs = Reader::specs();
        assert_eq!(
            specs[2].after,
            [
                ProviderSlot {
                    input: "observation",
                    slot: "reset"
                },
                ProviderSlot {
                    input: "return",
                    slot: "clear"
                },
            ]
        );
        assert!(specs[0].after.is_empty() && specs[1].after.is_empty());
        let spec = ModuleSpec::declare::<Reader, ()>("Reader", "");
        crate::registry::check_spec(&spec).expect("both inputs exist");
    }

    #[derive(ModuleConfig, serde::Deserialize)]
    #[allow(dead_code)]
    struct Cfg {
        /// a real
        #[config(default = 0.5)]
        rate: f64,
        /// an integer, given as a literal the field's type takes
        #[config(default = 3)]
        count: usize,
        /// a flag
        #[config(default = true)]
        on: bool,
        /// a name
        #[config(default = "x")]
        name: String,
        /// reals
        #[config(default = vec![1.0, 2.0])]
        list: Vec<f64>,
        /// must be given
        size: i64,
        /// read from a string
        #[config(ty = Str, default = "replacing")]
        kind: String,
        /// may be left out
        limit: Option<i64>,
    }

    /// Types come from the fields, so a key cannot be declared one type and read as another:
    /// the defaults read back, whatever the field's type.
    #[test]
    fn config_keys_are_typed_by_their_fields_and_defaults_read_back() {
        let keys = Cfg::keys();
        let types: Vec<_> = keys.iter().map(|k| (k.name, k.ty)).collect();
        assert_eq!(
            types,
            vec![
                ("rate", ConfigType::Real),
                ("count", ConfigType::Int),
                ("on", ConfigType::Bool),
                ("name", ConfigType::Str),
                ("list", ConfigType::RealList),
                ("size", ConfigType::Int),
                ("kind", ConfigType::Str),
                ("limit", ConfigType::Int),
            ]
        );
        assert!(keys[5].default.is_none(), "no default: required");
        assert!(!keys[5].optional);
        assert!(
            keys[7].default.is_none() && keys[7].optional,
            "an Option: optional"
        );
        assert_eq!(keys[1].default, Some(ConfigValue::Int(3)));
        assert_eq!(keys[0].doc, "a real");
        let config = Config::with_defaults(&keys, &[("size", ConfigValue::Int(7))]);
        let c = Cfg::from_config(&config).unwrap();
        assert_eq!((c.rate, c.count, c.on, c.size), (0.5, 3, true, 7));
        assert_eq!((c.name.as_str(), c.kind.as_str()), ("x", "replacing"));
        assert_eq!(c.list, vec![1.0, 2.0]);
        assert_eq!(c.limit, None);
        let given = [
            ("size", ConfigValue::Int(7)),
            ("limit", ConfigValue::Int(2)),
        ];
        let c = Cfg::from_config(&Config::with_defaults(&keys, &given)).unwrap();
        assert_eq!(c.limit, Some(2));
    }
}
