//! The graph flattened into tables the executor indexes without hashing or searching.
//!
//! Every port of every module gets a global id `base[module] + port`. `links(id)` lists the
//! global ids at the other end of its connections, in script order: for a signal the slots it
//! feeds (the delivery order), for an input the outputs it reads, for a function input the
//! function it calls, and the reverse for the other kinds. The lists live in one flat array
//! (`link_start[id]..link_start[id + 1]`), and a signal's slots are also stored as
//! (module, port) pairs, so delivering an event is a walk over one contiguous slice.

use crate::graph::Graph;
use crate::graph::schedule::start_order;

#[derive(Clone, Debug)]
pub struct Plan {
    pub names: Vec<String>,
    pub port_names: Vec<Vec<&'static str>>,
    pub base: Vec<u32>,
    /// Owning module and local port index of each global port id.
    pub owner: Vec<(u32, u32)>,
    /// `link_to[link_start[id]..link_start[id + 1]]`: the ports connected to port `id`.
    link_start: Vec<u32>,
    link_to: Vec<u32>,
    /// The same ranges of `link_to` as (owning module, local port, the module's base), for
    /// delivering events.
    link_owner: Vec<(u32, u32, u32)>,
    /// Kind of each global port, to catch a module using a port index of the wrong kind.
    pub kinds: Vec<skyrs_api::PortKind>,
    /// Declared type of each global port (the argument type of a function port), to catch a
    /// module sending a value of another type.
    pub types: Vec<skyrs_api::PortType>,
    /// Result type of each global port (`Unit` but for function ports).
    pub rets: Vec<skyrs_api::PortType>,
    /// How many ports each module has: its local port indices are `0..port_count[module]`.
    pub port_count: Vec<u32>,
    pub start_order: Vec<usize>,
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
        let mut link_start = Vec::with_capacity(links.len() + 1);
        let mut link_to = Vec::new();
        link_start.push(0);
        for to in &links {
            link_to.extend_from_slice(to);
            link_start.push(link_to.len() as u32);
        }
        let link_owner = link_to
            .iter()
            .map(|&to| {
                let (m, p) = owner[to as usize];
                (m, p, base[m as usize])
            })
            .collect();
        Self {
            names,
            port_names,
            base,
            owner,
            link_start,
            link_to,
            link_owner,
            kinds,
            types,
            rets,
            port_count,
            start_order: start_order(graph),
        }
    }

    /// The ports connected to port `id`, in script order.
    #[inline]
    pub fn links(&self, id: usize) -> &[u32] {
        &self.link_to[self.link_start[id] as usize..self.link_start[id + 1] as usize]
    }

    /// The (module, local port, module base) of each slot signal `id` feeds, in delivery order.
    #[inline]
    pub fn slots_of(&self, id: usize) -> &[(u32, u32, u32)] {
        &self.link_owner[self.link_start[id] as usize..self.link_start[id + 1] as usize]
    }

    /// Whether port `id` has any connection.
    #[inline]
    pub fn is_linked(&self, id: usize) -> bool {
        self.link_start[id] != self.link_start[id + 1]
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
