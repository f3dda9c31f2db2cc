//! The module graph: instances as nodes, connections as edges, on petgraph.

pub mod build;
pub mod dot;
pub mod order;
pub mod schedule;
pub mod shapes;

use crate::diag::Span;
use petgraph::graph::{DiGraph, NodeIndex};
use petgraph::visit::EdgeRef;
use skyrs_api::{Config, ModuleSpec};

/// A module instance.
#[derive(Clone, Debug)]
pub struct Node {
    pub name: String,
    pub spec: ModuleSpec,
    pub span: Span,
    pub config: Config,
}

/// A connection from a source port of the edge's source node to a sink port of its target.
#[derive(Clone, Debug)]
pub struct Edge {
    pub from_port: usize,
    pub to_port: usize,
    pub span: Span,
}

/// The checked graph. Node indices equal declaration order (instances are added in order and
/// never removed).
#[derive(Clone, Debug, Default)]
pub struct Graph {
    pub graph: DiGraph<Node, Edge>,
}

impl Graph {
    pub fn node_by_name(&self, name: &str) -> Option<NodeIndex> {
        self.graph
            .node_indices()
            .find(|&i| self.graph[i].name == name)
    }

    /// Spans of the connections at port `port` of `node` (either end), in script order.
    pub fn edges_at(&self, node: NodeIndex, port: usize) -> Vec<Span> {
        let mut spans: Vec<(usize, Span)> = self
            .graph
            .edges_directed(node, petgraph::Direction::Outgoing)
            .filter(|e| e.weight().from_port == port)
            .chain(
                self.graph
                    .edges_directed(node, petgraph::Direction::Incoming)
                    .filter(|e| e.weight().to_port == port),
            )
            .map(|e| (e.id().index(), e.weight().span))
            .collect();
        spans.sort_by_key(|(i, _)| *i);
        spans.into_iter().map(|(_, s)| s).collect()
    }

    /// Edges in script order (petgraph keeps insertion order in edge indices).
    pub fn edges_in_order(&self) -> impl Iterator<Item = (NodeIndex, NodeIndex, &Edge)> {
        self.graph.edge_indices().map(move |e| {
            let (a, b) = self.graph.edge_endpoints(e).expect("edge exists");
            (a, b, &self.graph[e])
        })
    }

    /// One line per module and connection count, for `skyrs check`.
    pub fn summary(&self) -> String {
        let mut kinds = [0usize; 3];
        for (a, _, e) in self.edges_in_order() {
            let k = self.graph[a].spec.ports[e.from_port].kind;
            let i = match k {
                skyrs_api::PortKind::Signal => 0,
                skyrs_api::PortKind::Out => 1,
                _ => 2,
            };
            kinds[i] += 1;
        }
        format!(
            "{} modules, {} connections ({} signal→slot, {} out→in, {} function)",
            self.graph.node_count(),
            self.graph.edge_count(),
            kinds[0],
            kinds[1],
            kinds[2]
        )
    }
}
