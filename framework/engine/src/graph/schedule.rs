//! Ordering rules, checked in one place.
//!
//! - Function calls (`fn-out → fn-in`) must not form a cycle: a call into a module that is
//!   already running would be re-entrant. Value reads (`out → in`) and signals may form cycles
//!   freely, because reads see published values and signals are queued.
//! - Start order: a module starts after every module whose functions it calls (so a caller may
//!   call in `start`); otherwise declaration order.

use super::Graph;
use crate::diag::Diagnostic;
use petgraph::algo::tarjan_scc;
use petgraph::graph::{DiGraph, NodeIndex};
use skyrs_api::PortKind;

/// The call graph: an edge caller → callee for every function connection.
fn call_graph(graph: &Graph) -> DiGraph<NodeIndex, usize> {
    let mut calls = DiGraph::new();
    let nodes: Vec<_> = graph
        .graph
        .node_indices()
        .map(|n| calls.add_node(n))
        .collect();
    for (i, (from, to, e)) in graph.edges_in_order().enumerate() {
        if graph.graph[from].spec.ports[e.from_port].kind == PortKind::FnOut {
            calls.add_edge(nodes[to.index()], nodes[from.index()], i);
        }
    }
    calls
}

/// Rejects cycles of function calls, naming the modules on the cycle.
pub fn check_call_cycles(graph: &Graph) -> Result<(), Diagnostic> {
    let calls = call_graph(graph);
    for scc in tarjan_scc(&calls) {
        let self_loop = scc.len() == 1 && calls.contains_edge(scc[0], scc[0]);
        if scc.len() < 2 && !self_loop {
            continue;
        }
        let mut members: Vec<usize> = scc.iter().map(|n| calls[*n].index()).collect();
        members.sort_unstable();
        let names: Vec<&str> = members
            .iter()
            .map(|&i| graph.graph[NodeIndex::new(i)].name.as_str())
            .collect();
        let edges: Vec<_> = graph
            .edges_in_order()
            .filter(|(a, b, e)| {
                graph.graph[*a].spec.ports[e.from_port].kind == PortKind::FnOut
                    && members.contains(&a.index())
                    && members.contains(&b.index())
            })
            .map(|(_, _, e)| e.span)
            .collect();
        let mut d = Diagnostic::at(
            edges[0],
            format!("function calls form a cycle: {} -> {}", names.join(" -> "), names[0]),
        )
        .hint("a call may not reach a module that is already running; publish the value on an `out` port (read with an `in` port) instead of calling back");
        for span in edges.iter().skip(1) {
            d = d.note(*span, "also on the cycle");
        }
        return Err(d);
    }
    Ok(())
}

/// Start order: callees before callers, otherwise declaration order.
pub fn start_order(graph: &Graph) -> Vec<usize> {
    use std::cmp::Reverse;
    use std::collections::BinaryHeap;
    let calls = call_graph(graph);
    let n = calls.node_count();
    // Repeatedly take the first module (in declaration order) whose callees have all started:
    // a topological order with the ready modules in a min-heap, linear but for the heap. The
    // call graph is acyclic, so every module becomes ready.
    let mut waiting: Vec<usize> = (0..n)
        .map(|i| {
            calls
                .neighbors(NodeIndex::new(i))
                .filter(|c| c.index() != i)
                .count()
        })
        .collect();
    let mut ready: BinaryHeap<Reverse<usize>> =
        (0..n).filter(|&i| waiting[i] == 0).map(Reverse).collect();
    let mut order = Vec::with_capacity(n);
    while let Some(Reverse(next)) = ready.pop() {
        order.push(next);
        for caller in calls.neighbors_directed(NodeIndex::new(next), petgraph::Direction::Incoming)
        {
            let c = caller.index();
            if c == next {
                continue;
            }
            waiting[c] -= 1;
            if waiting[c] == 0 {
                ready.push(Reverse(c));
            }
        }
    }
    assert_eq!(order.len(), n, "call graph is acyclic");
    order
}
