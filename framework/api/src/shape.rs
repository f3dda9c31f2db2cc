//! What a module knows about the sizes on its ports once it is built, so that `skyrs check` can
//! refuse wirings whose sizes disagree before anything runs (a basis making 49 features into an
//! FA built for 81; a higher layer with 3 actions over 2 lower modules).
//!
//! A port's shape is a list of named dimensions (`len` of a vector, `features` and `actions` of
//! an FA handle). Along every connection, each dimension the sink names that the source also
//! names must agree. A dimension is a number ([`Dim::Is`]), a variable of the module
//! ([`Dim::Var`]: every port of the module naming the same variable must see the same number),
//! a size the module's configuration leaves to its connections ([`Dim::Open`]), or the number
//! of links of one of the module's list ports ([`Dim::LinksOf`]).
//!
//! Variables are solved in both directions of a connection: a number known at either end binds
//! a variable at the other, and bindings spread through a module's other ports naming the same
//! variable, until nothing new is learnt. So an FA whose `features` are not given learns them
//! from the basis that the learner connected to both reads. Once every connection agrees, the
//! engine tells each module the value of each of its open sizes through
//! [`Module::sized`](crate::Module::sized), before anything runs; an open size that no
//! connection fixes is refused.

use crate::declare::Ports;

/// One dimension of a port's values.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Dim {
    /// Known: this many.
    Is(usize),
    /// Whatever the connections bring, the same at every port of the module naming it.
    Var(&'static str),
    /// A variable the module cannot run without (a size its configuration did not give): the
    /// connections must fix it, and the engine then passes its value to
    /// [`Module::sized`](crate::Module::sized). Otherwise like [`Dim::Var`].
    Open(&'static str),
    /// The number of links of port `index` of the same module.
    LinksOf(usize),
}

/// The dimensions of one port.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct PortShape {
    pub port: usize,
    pub dims: Vec<(&'static str, Dim)>,
}

impl PortShape {
    /// The shape of `port`, with no dimensions yet.
    pub fn of<P: Ports>(port: P) -> Self {
        Self {
            port: port.index(),
            dims: Vec::new(),
        }
    }

    /// Dimension `name` is `n`.
    pub fn is(mut self, name: &'static str, n: usize) -> Self {
        self.dims.push((name, Dim::Is(n)));
        self
    }

    /// Dimension `name` is the module's variable `var`.
    pub fn var(mut self, name: &'static str, var: &'static str) -> Self {
        self.dims.push((name, Dim::Var(var)));
        self
    }

    /// Dimension `name` is the module's open size `var`, to be fixed by the connections (see
    /// [`Dim::Open`]).
    pub fn open(mut self, name: &'static str, var: &'static str) -> Self {
        self.dims.push((name, Dim::Open(var)));
        self
    }

    /// Dimension `name` is the number of links of `port`.
    pub fn links_of<P: Ports>(mut self, name: &'static str, port: P) -> Self {
        self.dims.push((name, Dim::LinksOf(port.index())));
        self
    }
}
