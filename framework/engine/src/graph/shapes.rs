//! The size check: along every connection, the dimensions both ends name must agree (see
//! `skyrs_api::shape`). Runs after the graph is built, on the built instances, so the sizes
//! their configurations fix are known; a disagreement is reported at both connections.

use super::Graph;
use crate::diag::{Diagnostic, Span};
use petgraph::graph::NodeIndex;
use skyrs_api::{Dim, Module, PortShape};
use std::collections::HashMap;

/// Where a module variable got its value: the number and the connection that brought it.
struct Binding {
    value: usize,
    span: Span,
    /// For the message: the module's port, the dimension's name, the source port.
    port: &'static str,
    dim: &'static str,
    from: String,
}

struct Shapes<'g> {
    graph: &'g Graph,
    /// Per node: port → its dimensions.
    ports: Vec<HashMap<usize, Vec<(&'static str, Dim)>>>,
    bound: Vec<HashMap<&'static str, Binding>>,
}

impl Shapes<'_> {
    /// How many connections port `port` of `node` has.
    fn links(&self, node: NodeIndex, port: usize) -> usize {
        self.graph.edges_at(node, port).len()
    }

    /// The number `dim` of `node` stands for, if known yet.
    fn value(&self, node: NodeIndex, dim: Dim) -> Option<usize> {
        match dim {
            Dim::Is(n) => Some(n),
            Dim::LinksOf(port) => Some(self.links(node, port)),
            Dim::Var(v) | Dim::Open(v) => self.bound[node.index()].get(v).map(|b| b.value),
        }
    }

    fn label(&self, node: NodeIndex, port: usize) -> String {
        let n = &self.graph.graph[node];
        format!("{}.{}", n.name, n.spec.ports[port].name)
    }
}

/// The size the connections fixed for each open size (`Dim::Open`) of each module, by node
/// index, in the order the module's shapes first name them.
pub type OpenSizes = Vec<Vec<(&'static str, usize)>>;

/// The variable a dimension stands for, if it is one.
fn variable(dim: Dim) -> Option<&'static str> {
    match dim {
        Dim::Var(v) | Dim::Open(v) => Some(v),
        Dim::Is(_) | Dim::LinksOf(_) => None,
    }
}

impl Shapes<'_> {
    /// Binds variable `var` of `node` to `value`, which came over `span` from port `from` into
    /// the module's port `port` as dimension `dim`.
    #[allow(clippy::too_many_arguments)] // the binding's value and where it came from
    fn bind(
        &mut self,
        node: NodeIndex,
        var: &'static str,
        value: usize,
        span: Span,
        port: usize,
        dim: &'static str,
        from: String,
    ) {
        let port = self.graph.graph[node].spec.ports[port].name;
        self.bound[node.index()].insert(
            var,
            Binding {
                value,
                span,
                port,
                dim,
                from,
            },
        );
    }

    /// Every open size of every module with its bound value; an open size no connection fixed
    /// is refused at the module's declaration.
    fn open_sizes(&self) -> Result<OpenSizes, Diagnostic> {
        let mut all = Vec::with_capacity(self.ports.len());
        for (i, ports) in self.ports.iter().enumerate() {
            let node = NodeIndex::new(i);
            let mut by_port: Vec<_> = ports.iter().collect();
            by_port.sort_by_key(|(port, _)| **port);
            let mut sizes: Vec<(&'static str, usize)> = Vec::new();
            for (&port, dims) in by_port {
                for &(name, dim) in dims {
                    let Dim::Open(var) = dim else { continue };
                    if sizes.iter().any(|(v, _)| *v == var) {
                        continue;
                    }
                    let Some(b) = self.bound[i].get(var) else {
                        return Err(self.unfixed(node, port, name));
                    };
                    sizes.push((var, b.value));
                }
            }
            all.push(sizes);
        }
        Ok(all)
    }

    /// The refusal of an open size `dim` at `port` of `node` that nothing fixes.
    fn unfixed(&self, node: NodeIndex, port: usize, dim: &str) -> Diagnostic {
        let n = &self.graph.graph[node];
        let label = self.label(node, port);
        let cause = if self.links(node, port) == 0 {
            format!("`{label}` is not connected")
        } else {
            format!("no module connected to `{label}` knows them")
        };
        Diagnostic::at(
            n.span,
            format!(
                "module `{}` ({}) does not know its {dim}: its config does not give them and {cause}",
                n.name, n.spec.type_name
            ),
        )
        .hint(format!(
            "give `{dim} = N` in `{}.config`, or connect `{label}` to a module that fixes them (e.g. a learner whose `features` come from a basis)",
            n.name
        ))
    }
}

/// Checks the sizes `instances` declare along every connection of `graph`, and returns the
/// values the connections fixed for the modules' open sizes.
pub fn check_shapes(graph: &Graph, instances: &[Box<dyn Module>]) -> Result<OpenSizes, Diagnostic> {
    let ports: Vec<HashMap<usize, Vec<(&'static str, Dim)>>> = instances
        .iter()
        .map(|m| {
            m.shapes()
                .into_iter()
                .map(|PortShape { port, dims }| (port, dims))
                .collect()
        })
        .collect();
    if ports.iter().all(HashMap::is_empty) {
        return Ok(vec![Vec::new(); instances.len()]);
    }
    let mut s = Shapes {
        graph,
        bound: (0..ports.len()).map(|_| HashMap::new()).collect(),
        ports,
    };
    // A variable bound at one connection may fix a dimension another connection reads (a
    // structured FA's features come from its sub-FAs, or reach them from the learner): repeat
    // until nothing new is bound.
    loop {
        let mut changed = false;
        for (a, b, edge) in graph.edges_in_order() {
            // By index, as binding writes to `s` while the dimensions are read from it.
            let Some(sink_len) = s.ports[b.index()].get(&edge.to_port).map(Vec::len) else {
                continue;
            };
            if !s.ports[a.index()].contains_key(&edge.from_port) {
                continue;
            }
            for i in 0..sink_len {
                let (name, sink_dim) = s.ports[b.index()][&edge.to_port][i];
                let Some(&(_, source_dim)) = s.ports[a.index()][&edge.from_port]
                    .iter()
                    .find(|(n, _)| *n == name)
                else {
                    continue;
                };
                let (n, expected) = match (s.value(a, source_dim), s.value(b, sink_dim)) {
                    (None, None) => continue,
                    (Some(n), Some(k)) => (n, k),
                    // Only a variable has no value yet: the other end's number binds it.
                    (Some(n), None) => {
                        let v = variable(sink_dim).expect("an unknown dimension is a variable");
                        let from = s.label(a, edge.from_port);
                        s.bind(b, v, n, edge.span, edge.to_port, name, from);
                        changed = true;
                        continue;
                    }
                    (None, Some(k)) => {
                        let v = variable(source_dim).expect("an unknown dimension is a variable");
                        let from = s.label(b, edge.to_port);
                        s.bind(a, v, k, edge.span, edge.from_port, name, from);
                        changed = true;
                        continue;
                    }
                };
                if expected == n {
                    continue;
                }
                let port = graph.graph[b].spec.ports[edge.to_port].name;
                let from = s.label(a, edge.from_port);
                if let Some(first) = variable(sink_dim).and_then(|v| s.bound[b.index()].get(v)) {
                    return Err(Diagnostic::at(
                        edge.span,
                        format!(
                            "sizes disagree at `{}`: `{port}` gets {name} = {n} from `{from}`, but `{}` got {} = {} from `{}`",
                            graph.graph[b].name,
                            first.port,
                            first.dim,
                            first.value,
                            first.from,
                        ),
                    )
                    .note(
                        first.span,
                        format!("{} = {} comes from here", first.dim, first.value),
                    )
                    .hint("the two must be equal: make the config of one module match the other's (e.g. an FA's `features` equal to its basis's number of features)"));
                }
                let why = match sink_dim {
                    Dim::LinksOf(port) => {
                        format!(" (the number of links of `{}`)", s.label(b, port))
                    }
                    _ => String::new(),
                };
                let mut d = Diagnostic::at(
                    edge.span,
                    format!(
                        "sizes disagree at `{}`: `{port}` gets {name} = {n} from `{from}`, but expects {expected}{why}",
                        graph.graph[b].name
                    ),
                )
                .hint("make the config of the two modules agree");
                if let Dim::LinksOf(port) = sink_dim
                    && let Some(&first) = graph.edges_at(b, port).first()
                {
                    d = d.note(
                        first,
                        format!("the links of `{}` start here", s.label(b, port)),
                    );
                }
                return Err(d);
            }
        }
        if !changed {
            return s.open_sizes();
        }
    }
}
