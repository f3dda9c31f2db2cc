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
            Dim::Var(v) => self.bound[node.index()].get(v).map(|b| b.value),
        }
    }

    fn label(&self, node: NodeIndex, port: usize) -> String {
        let n = &self.graph.graph[node];
        format!("{}.{}", n.name, n.spec.ports[port].name)
    }
}

/// Checks the sizes `instances` declare along every connection of `graph`.
pub fn check_shapes(graph: &Graph, instances: &[Box<dyn Module>]) -> Result<(), Diagnostic> {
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
        return Ok(());
    }
    let mut s = Shapes {
        graph,
        bound: (0..ports.len()).map(|_| HashMap::new()).collect(),
        ports,
    };
    // A variable bound at one connection may fix a source dimension another connection reads
    // (a structured FA's features come from its sub-FAs): repeat until nothing new is bound.
    loop {
        let mut changed = false;
        for (a, b, edge) in graph.edges_in_order() {
            let (Some(sink), Some(source)) = (
                s.ports[b.index()].get(&edge.to_port),
                s.ports[a.index()].get(&edge.from_port),
            ) else {
                continue;
            };
            for &(name, sink_dim) in sink {
                let Some(&(_, source_dim)) = source.iter().find(|(n, _)| *n == name) else {
                    continue;
                };
                let Some(n) = s.value(a, source_dim) else {
                    continue;
                };
                let port = graph.graph[b].spec.ports[edge.to_port].name;
                let from = s.label(a, edge.from_port);
                let expected = match sink_dim {
                    Dim::Var(v) => match s.bound[b.index()].get(v) {
                        None => {
                            s.bound[b.index()].insert(
                                v,
                                Binding {
                                    value: n,
                                    span: edge.span,
                                    port,
                                    dim: name,
                                    from,
                                },
                            );
                            changed = true;
                            continue;
                        }
                        Some(first) if first.value != n => {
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
                        Some(_) => continue,
                    },
                    Dim::Is(k) => k,
                    Dim::LinksOf(port) => s.links(b, port),
                };
                if expected != n {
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
        }
        if !changed {
            return Ok(());
        }
    }
}
