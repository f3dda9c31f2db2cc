//! The values that travel along ports, and their types.
//!
//! A closed set of payloads keeps events cheap to queue (no boxing for scalars) and lets a plugin
//! built against the same API version exchange values with the host. `Object` carries any other
//! Rust type behind an `Arc`, typed by its Rust type name, for rich data such as a simulator
//! state that only a few modules understand.

use std::any::Any;
use std::fmt;
use std::sync::Arc;

/// An action of a (possibly structured) action space: sub-space `space`, discrete choice
/// `index` within it, and continuous parameters `params` (empty for a discrete sub-space).
///
/// A plain discrete action set is sub-space 0 with `params` empty; a continuous action is
/// sub-space 0 with `params` set (and `index` the wire or sample it came from, informational).
#[derive(Clone, Debug, PartialEq, Default)]
pub struct Action {
    pub space: usize,
    pub index: usize,
    pub params: Vec<f64>,
}

impl Action {
    /// A discrete action `index` of sub-space `space`.
    pub fn discrete(space: usize, index: usize) -> Self {
        Self {
            space,
            index,
            params: Vec::new(),
        }
    }
}

/// Named numbers, e.g. what a task reports at the end of an episode (`distance`, `fell`).
pub type Record = Vec<(String, f64)>;

/// A value carried by a signal, published on an output, passed to or returned from a function.
#[derive(Clone, Default)]
#[repr(u8)]
pub enum Value {
    #[default]
    Unit,
    Bool(bool),
    Int(i64),
    Real(f64),
    Vector(Vec<f64>),
    IntList(Vec<i64>),
    /// Boxed, so that the value (and every queued event) stays four words: events mostly carry
    /// numbers, and an action is sent once per decision.
    Action(Box<Action>),
    Record(Record),
    Text(String),
    /// Any other Rust type; its port type is `PortType::Object(type_name)`.
    Object(Arc<dyn Any + Send + Sync>),
}

/// A value that owns nothing: a unit, bool, integer or real, what most events carry. It is a
/// tag and 64 bits, passed in two registers, so a module sending a number through
/// [`Context::emit_scalar`](crate::Context::emit_scalar) hands it to the runtime without
/// first writing a [`Value`] to memory for the runtime to read back. Made with `From` (`1.5`,
/// `3_i64`, `true`, `()`), turned back with [`Scalar::value`] or `Value::from`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Scalar {
    tag: ScalarTag,
    /// The payload: the bool as 0 or 1, the integer's or the real's bits.
    bits: u64,
}

/// Which value a [`Scalar`] makes: its [`Value::tag`]. An enum, so that `Option<Scalar>` takes
/// no more room than a `Scalar`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(u8)]
enum ScalarTag {
    Unit = 0,
    Bool = 1,
    Int = 2,
    Real = 3,
}

impl Scalar {
    /// The [`Value::tag`] of the value it makes.
    #[inline]
    pub fn tag(self) -> u8 {
        self.tag as u8
    }

    /// The value.
    #[inline]
    pub fn value(self) -> Value {
        match self.tag {
            ScalarTag::Unit => Value::Unit,
            ScalarTag::Bool => Value::Bool(self.bits != 0),
            ScalarTag::Int => Value::Int(self.bits as i64),
            ScalarTag::Real => Value::Real(f64::from_bits(self.bits)),
        }
    }
}

impl From<f64> for Scalar {
    #[inline]
    fn from(x: f64) -> Self {
        Self {
            tag: ScalarTag::Real,
            bits: x.to_bits(),
        }
    }
}

impl From<i64> for Scalar {
    #[inline]
    fn from(i: i64) -> Self {
        Self {
            tag: ScalarTag::Int,
            bits: i as u64,
        }
    }
}

impl From<bool> for Scalar {
    #[inline]
    fn from(b: bool) -> Self {
        Self {
            tag: ScalarTag::Bool,
            bits: u64::from(b),
        }
    }
}

impl From<()> for Scalar {
    #[inline]
    fn from((): ()) -> Self {
        Self {
            tag: ScalarTag::Unit,
            bits: 0,
        }
    }
}

impl From<Scalar> for Value {
    #[inline]
    fn from(scalar: Scalar) -> Self {
        scalar.value()
    }
}

impl Value {
    /// Whether the value owns nothing to free (unit, bool, int, real). The runtime skips the
    /// out-of-line drop for these on its per-event path.
    #[inline]
    pub fn is_scalar(&self) -> bool {
        matches!(
            self,
            Value::Unit | Value::Bool(_) | Value::Int(_) | Value::Real(_)
        )
    }

    /// The value as a [`Scalar`], if it owns nothing.
    #[inline]
    pub fn as_scalar(&self) -> Option<Scalar> {
        match *self {
            Value::Unit => Some(().into()),
            Value::Bool(b) => Some(b.into()),
            Value::Int(i) => Some(i.into()),
            Value::Real(x) => Some(x.into()),
            _ => None,
        }
    }

    /// Which variant the value is (its type's [`PortType::tag`]): one byte to load, so checking
    /// a value against a port's type is one compare.
    #[inline]
    pub fn tag(&self) -> u8 {
        match self {
            Value::Unit => 0,
            Value::Bool(_) => 1,
            Value::Int(_) => 2,
            Value::Real(_) => 3,
            Value::Vector(_) => 4,
            Value::IntList(_) => 5,
            Value::Action(_) => 6,
            Value::Record(_) => 7,
            Value::Text(_) => 8,
            Value::Object(_) => 9,
        }
    }

    /// The port type this value belongs to.
    pub fn port_type(&self) -> PortType {
        match self {
            Value::Unit => PortType::Unit,
            Value::Bool(_) => PortType::Bool,
            Value::Int(_) => PortType::Int,
            Value::Real(_) => PortType::Real,
            Value::Vector(_) => PortType::Vector,
            Value::IntList(_) => PortType::IntList,
            Value::Action(_) => PortType::Action,
            Value::Record(_) => PortType::Record,
            Value::Text(_) => PortType::Text,
            Value::Object(_) => PortType::Object("object"),
        }
    }

    pub fn as_int(&self) -> Option<i64> {
        match self {
            Value::Int(i) => Some(*i),
            _ => None,
        }
    }

    /// A real, also accepting an integer (widened).
    pub fn as_real(&self) -> Option<f64> {
        match self {
            Value::Real(x) => Some(*x),
            Value::Int(i) => Some(*i as f64),
            _ => None,
        }
    }

    pub fn as_bool(&self) -> Option<bool> {
        match self {
            Value::Bool(b) => Some(*b),
            _ => None,
        }
    }

    pub fn as_vector(&self) -> Option<&[f64]> {
        match self {
            Value::Vector(v) => Some(v),
            _ => None,
        }
    }

    pub fn as_int_list(&self) -> Option<&[i64]> {
        match self {
            Value::IntList(v) => Some(v),
            _ => None,
        }
    }

    pub fn as_action(&self) -> Option<&Action> {
        match self {
            Value::Action(a) => Some(a),
            _ => None,
        }
    }

    pub fn as_text(&self) -> Option<&str> {
        match self {
            Value::Text(s) => Some(s),
            _ => None,
        }
    }

    pub fn as_record(&self) -> Option<&Record> {
        match self {
            Value::Record(r) => Some(r),
            _ => None,
        }
    }

    /// The object inside, if it is a `T`.
    pub fn downcast_ref<T: Any>(&self) -> Option<&T> {
        match self {
            Value::Object(o) => o.downcast_ref::<T>(),
            _ => None,
        }
    }

    /// The object inside, mutably, if it is a `T` and not shared (for in-place updates of a
    /// published output without allocating).
    pub fn downcast_mut<T: Any>(&mut self) -> Option<&mut T> {
        match self {
            Value::Object(o) => Arc::get_mut(o).and_then(|o| o.downcast_mut::<T>()),
            _ => None,
        }
    }

    /// Writes the value as a CSV/log field: numbers in Rust's shortest round-trip form.
    pub fn write_field(&self, out: &mut String) {
        use std::fmt::Write;
        match self {
            Value::Unit => {}
            Value::Bool(b) => out.push_str(if *b { "1" } else { "0" }),
            Value::Int(i) => {
                let _ = write!(out, "{i}");
            }
            Value::Real(x) => {
                let _ = write!(out, "{x}");
            }
            Value::Vector(v) => join(out, v.iter()),
            Value::IntList(v) => join(out, v.iter()),
            Value::Action(a) => {
                let _ = write!(out, "{}:{}", a.space, a.index);
                if !a.params.is_empty() {
                    out.push(':');
                    join(out, a.params.iter());
                }
            }
            Value::Record(r) => {
                for (i, (k, v)) in r.iter().enumerate() {
                    if i > 0 {
                        out.push(' ');
                    }
                    let _ = write!(out, "{k}={v}");
                }
            }
            Value::Text(s) => out.push_str(s),
            Value::Object(_) => out.push_str("<object>"),
        }
    }
}

fn join<T: fmt::Display>(out: &mut String, items: impl Iterator<Item = T>) {
    use std::fmt::Write;
    for (i, x) in items.enumerate() {
        if i > 0 {
            out.push(' ');
        }
        let _ = write!(out, "{x}");
    }
}

impl fmt::Debug for Value {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Value::Unit => write!(f, "()"),
            Value::Bool(b) => write!(f, "{b}"),
            Value::Int(i) => write!(f, "{i}"),
            Value::Real(x) => write!(f, "{x}"),
            Value::Vector(v) => write!(f, "{v:?}"),
            Value::IntList(v) => write!(f, "{v:?}"),
            Value::Action(a) => write!(f, "{a:?}"),
            Value::Record(r) => write!(f, "{r:?}"),
            Value::Text(s) => write!(f, "{s:?}"),
            Value::Object(_) => write!(f, "<object>"),
        }
    }
}

/// The type of a port. Connections are accepted only between equal types (or into `Any`).
/// Displayed as the Rust type the value holds.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum PortType {
    Unit,
    Bool,
    Int,
    Real,
    Vector,
    IntList,
    Action,
    Record,
    Text,
    /// A `Value::Object` holding the named Rust type (its `std::any::type_name`).
    Object(&'static str),
    /// Accepts any type (loggers, relays). Only valid on the receiving end.
    Any,
}

impl PortType {
    /// The port type of objects of Rust type `T`.
    pub fn object<T: Any>() -> Self {
        PortType::Object(std::any::type_name::<T>())
    }

    /// Whether a value of type `self` may flow into a port of type `sink`.
    pub fn flows_into(self, sink: PortType) -> bool {
        sink == PortType::Any || self == sink
    }

    /// Whether a value belongs to this type (objects are checked by the producer).
    #[inline]
    pub fn admits(self, value: &Value) -> bool {
        self.tag().is_none_or(|tag| tag == value.tag())
    }

    /// The [`Value::tag`] of the values of this type: one variant's, every object's for an
    /// object type (the Rust type inside is the producer's to check); `None` for `Any`.
    pub const fn tag(self) -> Option<u8> {
        Some(match self {
            PortType::Unit => 0,
            PortType::Bool => 1,
            PortType::Int => 2,
            PortType::Real => 3,
            PortType::Vector => 4,
            PortType::IntList => 5,
            PortType::Action => 6,
            PortType::Record => 7,
            PortType::Text => 8,
            PortType::Object(_) => 9,
            PortType::Any => return None,
        })
    }
}

impl fmt::Display for PortType {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let name = match self {
            PortType::Unit => "()",
            PortType::Bool => "bool",
            PortType::Int => "i64",
            PortType::Real => "f64",
            PortType::Vector => "Vec<f64>",
            PortType::IntList => "Vec<i64>",
            PortType::Action => "Action",
            PortType::Record => "Record",
            PortType::Text => "String",
            PortType::Object(name) => name,
            PortType::Any => "any",
        };
        f.write_str(name)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn type_names_read_like_rust() {
        assert_eq!(PortType::Vector.to_string(), "Vec<f64>");
        assert_eq!(
            PortType::object::<String>().to_string(),
            "alloc::string::String"
        );
    }

    #[test]
    fn any_accepts_everything_but_only_as_sink() {
        assert!(PortType::Real.flows_into(PortType::Any));
        assert!(!PortType::Any.flows_into(PortType::Real));
        assert!(!PortType::Int.flows_into(PortType::Real));
    }

    #[test]
    fn a_value_is_four_words() {
        // Every queued event moves one; the boxed action keeps it at this size.
        assert_eq!(std::mem::size_of::<Value>(), 32);
    }

    #[test]
    fn a_type_admits_exactly_its_own_values() {
        let values = [
            Value::Unit,
            Value::Bool(true),
            Value::Int(1),
            Value::Real(1.0),
            Value::Vector(vec![1.0]),
            Value::IntList(vec![1]),
            Value::Action(Box::new(Action::discrete(0, 1))),
            Value::Record(vec![("x".into(), 1.0)]),
            Value::Text("x".into()),
            Value::Object(Arc::new(1u8)),
        ];
        for (i, value) in values.iter().enumerate() {
            assert!(PortType::Any.admits(value));
            for (j, other) in values.iter().enumerate() {
                let ty = other.port_type();
                assert_eq!(ty.admits(value), i == j, "{ty} admits {value:?}");
            }
        }
        // An object port admits any object: the Rust type inside is the producer's to check.
        assert!(PortType::object::<String>().admits(&values[9]));
        // No widening: an integer is not a real.
        assert!(!PortType::Real.admits(&Value::Int(1)));
    }

    #[test]
    fn objects_update_in_place_when_unshared() {
        let mut v = Value::Object(Arc::new(vec![1.0f64]));
        v.downcast_mut::<Vec<f64>>().unwrap().push(2.0);
        assert_eq!(v.downcast_ref::<Vec<f64>>().unwrap(), &vec![1.0, 2.0]);
    }

    #[test]
    fn fields_are_shortest_round_trip() {
        let mut s = String::new();
        Value::Vector(vec![0.1, 2.0]).write_field(&mut s);
        assert_eq!(s, "0.1 2");
    }
}
