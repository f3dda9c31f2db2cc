//! Port declarations: what a module type offers and needs.

use crate::value::PortType;

/// The role of a port. Connections go from a source kind to its sink kind:
/// `Signal → Slot` (push), `Out → In` (pull a published value), `FnOut → FnIn` (call a
/// function on demand).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum PortKind {
    /// Emits events (push) with a payload of the port's type.
    Signal,
    /// Receives events from signals.
    Slot,
    /// A value the module publishes; readers see the latest published value.
    Out,
    /// Reads the value published on the connected `Out`.
    In,
    /// A function other modules may call: argument of type `ty`, result of type `ret`.
    FnOut,
    /// Calls the connected `FnOut`.
    FnIn,
}

impl PortKind {
    /// The kind a connection from this (source) kind must end in, or `None` for sink kinds.
    pub fn sink_kind(self) -> Option<PortKind> {
        match self {
            PortKind::Signal => Some(PortKind::Slot),
            PortKind::Out => Some(PortKind::In),
            PortKind::FnOut => Some(PortKind::FnIn),
            _ => None,
        }
    }

    pub fn is_source(self) -> bool {
        self.sink_kind().is_some()
    }

    /// The word a script user sees for this kind.
    pub fn word(self) -> &'static str {
        match self {
            PortKind::Signal => "signal",
            PortKind::Slot => "slot",
            PortKind::Out => "out",
            PortKind::In => "in",
            PortKind::FnOut => "fn-out",
            PortKind::FnIn => "fn-in",
        }
    }
}

/// A slot of whichever module feeds one of this module's inputs: the other end of a delivery
/// order a slot declares ([`PortSpec::after`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ProviderSlot {
    /// An `In` port of the declaring module; the module connected to it is the provider.
    pub input: &'static str,
    /// A slot of the provider.
    pub slot: &'static str,
}

/// One port of a module type.
#[derive(Clone, Debug)]
pub struct PortSpec {
    pub name: &'static str,
    pub kind: PortKind,
    /// Payload type (signals, slots, outs, ins) or argument type (functions).
    pub ty: PortType,
    /// Result type of a function port; `Unit` otherwise.
    pub ret: PortType,
    /// Must be connected for the graph to build.
    pub required: bool,
    /// How many connections the port takes at most (`None`: unlimited).
    pub max_connections: Option<usize>,
    /// For a slot: when a signal feeds this slot, the provider of each listed input must get
    /// the same signal at the listed slot earlier (a connection above this one in the script),
    /// e.g. a task that reads the simulator's observation when an episode starts needs the
    /// simulator reset first. The graph builder refuses an agent that breaks it, and one whose
    /// provider has no such slot (once a signal feeds this slot); an unconnected input has no
    /// provider and is not checked. The registry refuses a declaration on a port that is not a
    /// slot, or naming an input the module lacks.
    pub after: Vec<ProviderSlot>,
    pub doc: &'static str,
}

impl PortSpec {
    fn new(name: &'static str, kind: PortKind, ty: PortType, doc: &'static str) -> Self {
        // Pull sinks read one source by default; pushes fan in and out freely.
        let max_connections = match kind {
            PortKind::In | PortKind::FnIn => Some(1),
            _ => None,
        };
        Self {
            name,
            kind,
            ty,
            ret: PortType::Unit,
            required: false,
            max_connections,
            after: Vec::new(),
            doc,
        }
    }

    /// The type shown in listings and errors, e.g. `f64` or `Vec<f64> -> f64`.
    pub fn signature(&self) -> String {
        match self.kind {
            PortKind::FnOut | PortKind::FnIn => format!("{} -> {}", self.ty, self.ret),
            _ => self.ty.to_string(),
        }
    }
}

/// Builder methods used in `ModuleSpec` declarations.
impl PortSpec {
    pub fn signal(name: &'static str, ty: PortType, doc: &'static str) -> Self {
        Self::new(name, PortKind::Signal, ty, doc)
    }
    pub fn slot(name: &'static str, ty: PortType, doc: &'static str) -> Self {
        Self::new(name, PortKind::Slot, ty, doc)
    }
    pub fn out(name: &'static str, ty: PortType, doc: &'static str) -> Self {
        Self::new(name, PortKind::Out, ty, doc)
    }
    pub fn input(name: &'static str, ty: PortType, doc: &'static str) -> Self {
        Self::new(name, PortKind::In, ty, doc)
    }
    pub fn fn_out(name: &'static str, arg: PortType, ret: PortType, doc: &'static str) -> Self {
        Self {
            ret,
            ..Self::new(name, PortKind::FnOut, arg, doc)
        }
    }
    pub fn fn_in(name: &'static str, arg: PortType, ret: PortType, doc: &'static str) -> Self {
        Self {
            ret,
            ..Self::new(name, PortKind::FnIn, arg, doc)
        }
    }
    /// Marks the port as one that must be connected.
    pub fn required(mut self) -> Self {
        self.required = true;
        self
    }
    /// Allows up to `n` connections (`None`: unlimited).
    pub fn max_connections(mut self, n: Option<usize>) -> Self {
        self.max_connections = n;
        self
    }
    /// For a slot: deliveries to it must come after the same signal reached slot `slot` of
    /// the module feeding input `input` (see [`PortSpec::after`]).
    pub fn after(mut self, input: &'static str, slot: &'static str) -> Self {
        self.after.push(ProviderSlot { input, slot });
        self
    }
}
