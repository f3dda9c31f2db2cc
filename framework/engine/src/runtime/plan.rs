//! The graph flattened into tables the executor indexes without hashing or searching.
//!
//! Every port of every module gets a global id `base[module] + port`. `links(id)` lists the
//! global ids at the other end of its connections, in script order: for a signal the slots it
//! feeds (the delivery order), for an input the outputs it reads, for a function input the
//! function it calls, and the reverse for the other kinds. The lists live in one flat array
//! (`link_range[id]` is a range of it), and a signal's slots are also stored as [`Slot`]s, so
//! delivering an event is a walk over one contiguous slice. Each port's kind, type and whether
//! it is linked are one word, its [`gate`], so that checking a module's use of a port is one
//! load and one compare.

use crate::graph::Graph;
use crate::graph::schedule::start_order;
use skyrs_api::{PortKind, PortType};

#[derive(Clone, Debug)]
pub struct Plan {
    pub names: Vec<String>,
    pub port_names: Vec<Vec<&'static str>>,
    pub base: Vec<u32>,
    /// Owning module and local port index of each global port id.
    pub owner: Vec<(u32, u32)>,
    /// `link_to[start..end]` for `(start, end) = link_range[id]`: the ports connected to port
    /// `id`.
    link_range: Vec<(u32, u32)>,
    link_to: Vec<u32>,
    /// The same ranges of `link_to` as the slots they are, for delivering events.
    link_owner: Vec<Slot>,
    /// Kind of each global port, to catch a module using a port index of the wrong kind.
    pub kinds: Vec<skyrs_api::PortKind>,
    /// Declared type of each global port (the argument type of a function port), to catch a
    /// module sending a value of another type.
    pub types: Vec<skyrs_api::PortType>,
    /// Result type of each global port (`Unit` but for function ports).
    pub rets: Vec<skyrs_api::PortType>,
    /// Kind and type of each global port as one word ([`gate`]), so that the context checks a
    /// module's use of a port with one load and one compare.
    pub gates: Vec<u32>,
    /// How many ports each module has: its local port indices are `0..port_count[module]`.
    pub port_count: Vec<u32>,
    pub start_order: Vec<usize>,
}

/// A port's gate: the [`gate_key`] of its kind and type in the low 16 bits, and [`LINKED`].
pub fn gate(kind: PortKind, ty: PortType) -> u32 {
    u32::from(gate_key(kind, ty.tag().unwrap_or(ANY_TAG)))
}

/// A kind and a value tag ([`skyrs_api::Value::tag`]) as one number: a value may go on a
/// port of kind `kind` when the port's gate holds `gate_key(kind, value.tag())` (or, for a
/// port of type `Any`, `gate_key(kind, ANY_TAG)`).
#[inline]
pub const fn gate_key(kind: PortKind, tag: u8) -> u16 {
    (kind as u16) << 8 | tag as u16
}

/// The tag of a gate whose port takes any type.
pub const ANY_TAG: u8 = 0xff;

/// The bit of a [`gate`] that says the port has a connection (so that emitting on a signal
/// nobody listens to is skipped without looking up its links).
pub const LINKED: u32 = 1 << 31;

/// The far end of a link, with what delivering an event to it needs: the owning module, its
/// local port, and the module's global ports `base..end`.
#[derive(Clone, Copy, Debug)]
pub struct Slot {
    pub module: u32,
    pub port: u32,
    pub base: u32,
    pub end: u32,
}

impl Plan {
    pub fn new(graph: &Graph) -> Self {
        let mut base = Vec::new();
        let mut owner = Vec::new();
        let mut names = Vec::new();
        let mut port_names = Vec::new();
        let mut kinds = Vec::new();
        let mut types = Vec::new();
        let mut rets = Vec::new();
        let mut gates = Vec::new();
        let mut port_count = Vec::new();
        for i in graph.graph.node_indices() {
            let node = &graph.graph[i];
            base.push(owner.len() as u32);
            port_count.push(node.spec.ports.len() as u32);
            for (p, spec) in node.spec.ports.iter().enumerate() {
                owner.push((i.index() as u32, p as u32));
                kinds.push(spec.kind);
                types.push(spec.ty);
                rets.push(spec.ret);
                gates.push(gate(spec.kind, spec.ty));
            }
            names.push(node.name.clone());
            port_names.push(node.spec.ports.iter().map(|p| p.name).collect());
        }
        let mut links = vec![Vec::new(); owner.len()];
        for (a, b, e) in graph.edges_in_order() {
            let from = base[a.index()] + e.from_port as u32;
            let to = base[b.index()] + e.to_port as u32;
            links[from as usize].push(to);
            links[to as usize].push(from);
        }
        let mut link_range = Vec::with_capacity(links.len());
        let mut link_to = Vec::new();
        for (to, gate) in links.iter().zip(&mut gates) {
            let start = link_to.len() as u32;
            link_to.extend_from_slice(to);
            link_range.push((start, link_to.len() as u32));
            if !to.is_empty() {
                *gate |= LINKED;
            }
        }
        let link_owner = link_to
            .iter()
            .map(|&to| {
                let (module, port) = owner[to as usize];
                let base = base[module as usize];
                Slot {
                    module,
                    port,
                    base,
                    end: base + port_count[module as usize],
                }
            })
            .collect();
        Self {
            names,
            port_names,
            base,
            owner,
            link_range,
            link_to,
            link_owner,
            kinds,
            types,
            rets,
            gates,
            port_count,
            start_order: start_order(graph),
        }
    }

    /// The ports connected to port `id`, in script order.
    #[inline]
    pub fn links(&self, id: usize) -> &[u32] {
        let (start, end) = self.link_range[id];
        &self.link_to[start as usize..end as usize]
    }

    /// The slots signal `id` feeds, in delivery order.
    #[inline]
    pub fn slots_of(&self, id: usize) -> &[Slot] {
        let (start, end) = self.link_range[id];
        &self.link_owner[start as usize..end as usize]
    }

    /// The gates of module `module`'s ports, indexed by local port.
    #[inline]
    pub fn gates_of(&self, module: usize) -> &[u32] {
        let base = self.base[module] as usize;
        &self.gates[base..base + self.port_count[module] as usize]
    }

    #[inline]
    pub fn global(&self, module: usize, port: usize) -> usize {
        self.base[module] as usize + port
    }

    /// `module.port` of a global port id, for messages.
    pub fn port_label(&self, id: usize) -> String {
        let (m, p) = self.owner[id];
        format!(
            "{}.{}",
            self.names[m as usize], self.port_names[m as usize][p as usize]
        )
    }
}
