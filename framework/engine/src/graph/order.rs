//! The delivery-order check: a slot may declare that its deliveries must come after the same
//! signal reached a slot of the module feeding one of its inputs ([`skyrs_api::PortSpec::after`];
//! e.g. a task that reads the simulator's observation when an episode starts needs the
//! simulator reset first). The executor delivers one event to the slots of its signal in the
//! order of their `connect` statements, so the rule is one about the script: for every signal
//! feeding the slot, the provider's slot must be fed by that signal too, by a connection above.

use super::{Edge, Graph};
use crate::diag::{Diagnostic, Span};
use petgraph::Direction;
use petgraph::graph::{EdgeIndex, NodeIndex};
use petgraph::visit::EdgeRef;
use skyrs_api::{PortKind, ProviderSlot};

/// Checks every delivery order the modules of `graph` declare.
pub fn check_delivery_order(graph: &Graph) -> Result<(), Diagnostic> {
    for node in graph.graph.node_indices() {
        for (port, spec) in graph.graph[node].spec.ports.iter().enumerate() {
            for order in &spec.after {
                check_order(graph, node, port, order)?;
            }
        }
    }
    Ok(())
}

/// `node.port`, for messages.
fn label(graph: &Graph, node: NodeIndex, port: usize) -> String {
    let n = &graph.graph[node];
    format!("{}.{}", n.name, n.spec.ports[port].name)
}

/// `connect SOURCE, SINK` as written in a script.
fn connect_line(graph: &Graph, from: (NodeIndex, usize), to: (NodeIndex, usize)) -> String {
    format!(
        "connect {}, {}",
        label(graph, from.0, from.1),
        label(graph, to.0, to.1)
    )
}

/// The connections into port `port` of `node`, in script order (an edge's index is its
/// position in the script).
fn incoming(graph: &Graph, node: NodeIndex, port: usize) -> Vec<(EdgeIndex, NodeIndex, &Edge)> {
    let mut edges: Vec<_> = graph
        .graph
        .edges_directed(node, Direction::Incoming)
        .filter(|e| e.weight().to_port == port)
        .map(|e| (e.id(), e.source(), e.weight()))
        .collect();
    edges.sort_by_key(|(id, _, _)| id.index());
    edges
}

/// One declaration: slot `port` of `node` after slot `order.slot` of each module feeding
/// input `order.input`. An unconnected input has no provider, so nothing to order.
fn check_order(
    graph: &Graph,
    node: NodeIndex,
    port: usize,
    order: &ProviderSlot,
) -> Result<(), Diagnostic> {
    let n = &graph.graph[node];
    // The registry made sure the input exists.
    let Some(input) = n
        .spec
        .ports
        .iter()
        .position(|p| p.kind == PortKind::In && p.name == order.input)
    else {
        return Ok(());
    };
    let deliveries = incoming(graph, node, port);
    if deliveries.is_empty() {
        // No signal feeds the slot: nothing to order, whatever the provider is.
        return Ok(());
    }
    for (_, provider, feed) in incoming(graph, node, input) {
        let p = &graph.graph[provider];
        let Some(provider_slot) = p
            .spec
            .ports
            .iter()
            .position(|q| q.kind == PortKind::Slot && q.name == order.slot)
        else {
            return Err(Diagnostic::at(
                feed.span,
                format!(
                    "`{}` comes from `{}` ({}), which has no slot `{}`: `{}` ({}) must run after the `{}` of the module feeding `{}`",
                    label(graph, node, input),
                    p.name,
                    p.spec.type_name,
                    order.slot,
                    label(graph, node, port),
                    n.spec.type_name,
                    order.slot,
                    order.input,
                ),
            )
            .hint(format!(
                "feed `{}` from a module with a slot `{}` (`skyrs modules {}` documents `{}`)",
                label(graph, node, input),
                order.slot,
                n.spec.type_name,
                n.spec.ports[port].name,
            )));
        };
        let provider_feeds = incoming(graph, provider, provider_slot);
        for &(id, signal, edge) in &deliveries {
            let earlier = provider_feeds
                .iter()
                .find(|(_, s, e)| *s == signal && e.from_port == edge.from_port);
            match earlier {
                Some((first, _, _)) if first.index() < id.index() => {}
                found => {
                    return Err(misordered(
                        graph,
                        (signal, edge.from_port),
                        (node, port),
                        (provider, provider_slot),
                        (provider, feed.from_port),
                        (edge.span, feed.span, found.map(|(_, _, e)| e.span)),
                    ));
                }
            }
        }
    }
    Ok(())
}

/// The error for a delivery to `sink` from `signal` that `provider_slot` does not get first:
/// at the delivery, with the provider slot's own (later) connection, or else the connection
/// through which the sink's module reads `provider_out`, as a note.
fn misordered(
    graph: &Graph,
    signal: (NodeIndex, usize),
    sink: (NodeIndex, usize),
    provider_slot: (NodeIndex, usize),
    provider_out: (NodeIndex, usize),
    (delivery, feed, later): (Span, Span, Option<Span>),
) -> Diagnostic {
    let n = &graph.graph[sink.0];
    let (signal_label, sink_label, slot_label, read) = (
        label(graph, signal.0, signal.1),
        label(graph, sink.0, sink.1),
        label(graph, provider_slot.0, provider_slot.1),
        label(graph, provider_out.0, provider_out.1),
    );
    let needed = connect_line(graph, signal, provider_slot);
    let this = connect_line(graph, signal, sink);
    let why = format!(
        "`{}` ({}) reads `{read}` and needs `{slot_label}` to get the signal first",
        n.name, n.spec.type_name
    );
    match later {
        Some(later) => Diagnostic::at(
            delivery,
            format!("`{signal_label}` reaches `{sink_label}` before `{slot_label}`: {why}"),
        )
        .note(
            later,
            format!("`{slot_label}` gets `{signal_label}` only here, later"),
        )
        .hint(format!(
            "the slots of one signal run in the order of their connections: move `{needed}` above `{this}`"
        )),
        None => Diagnostic::at(
            delivery,
            format!("`{signal_label}` reaches `{sink_label}` but not `{slot_label}`: {why}"),
        )
        .note(feed, format!("`{}` reads `{read}` here", n.name))
        .hint(format!("add `{needed}` above `{this}`")),
    }
}

#[cfg(test)]
mod tests {
    //! The check on small test-only module types: `Clock` emits `tick` and `tock`; `Sim` has a
    //! `reset` slot and publishes `obs`; `Task` reads `obs` and orders `start` after the
    //! provider's `reset`; `Replay` publishes `obs` but has no `reset`.
    use crate::diag::SourceMap;
    use crate::graph::build::build_graph;
    use crate::script::resolve::{SearchPath, resolve_text};
    use skyrs_api::{BuildArgs, ConfigError, Module, ModuleSpec, PortSpec, PortType, Registry};
    use std::path::Path;

    struct Inert;
    impl Module for Inert {}

    fn inert(_: &BuildArgs) -> Result<Box<dyn Module>, ConfigError> {
        Ok(Box::new(Inert))
    }

    fn registry() -> Registry {
        let spec = |type_name, ports| ModuleSpec {
            type_name,
            doc: "",
            ports,
            config: vec![],
        };
        let mut r = Registry::new();
        for s in [
            spec(
                "Clock",
                vec![
                    PortSpec::signal("tick", PortType::Int, ""),
                    PortSpec::signal("tock", PortType::Int, ""),
                ],
            ),
            spec(
                "Sim",
                vec![
                    PortSpec::slot("reset", PortType::Any, ""),
                    PortSpec::out("obs", PortType::Real, ""),
                ],
            ),
            spec(
                "Task",
                vec![
                    PortSpec::slot("start", PortType::Int, "").after("obs", "reset"),
                    PortSpec::input("obs", PortType::Real, ""),
                ],
            ),
            spec("Replay", vec![PortSpec::out("obs", PortType::Real, "")]),
        ] {
            r.register(s, inert).unwrap();
        }
        r
    }

    const MODULES: &str = "module Clock clock\nmodule Sim sim\nmodule Task task\n";

    /// Builds `MODULES` followed by `connections`; the rendered diagnostic on failure.
    fn build(connections: &str) -> Result<(), String> {
        let mut sources = SourceMap::default();
        let program = resolve_text(
            &mut sources,
            Path::new("t.agent"),
            format!("{MODULES}{connections}"),
            &SearchPath::default(),
            &[],
        )
        .map_err(|d| d.render(&sources))?;
        build_graph(&program, &sources, &registry(), 1)
            .map(|_| ())
            .map_err(|d| d.render(&sources))
    }

    #[test]
    fn the_provider_reset_first_builds() {
        build(
            "connect sim.obs, task.obs\n\
             connect clock.tick, sim.reset\nconnect clock.tick, task.start\n",
        )
        .unwrap();
    }

    #[test]
    fn the_provider_reset_later_is_refused_at_the_delivery_with_the_reset_as_a_note() {
        let e = build(
            "connect sim.obs, task.obs\n\
             connect clock.tick, task.start\nconnect clock.tick, sim.reset\n",
        )
        .unwrap_err();
        assert!(
            e.starts_with(
                "error: `clock.tick` reaches `task.start` before `sim.reset`: `task` (Task) reads `sim.obs` and needs `sim.reset` to get the signal first\n --> t.agent:5:1\n"
            ),
            "{e}"
        );
        assert!(
            e.contains(" --> t.agent:6:1\n")
                && e.contains("`sim.reset` gets `clock.tick` only here, later"),
            "{e}"
        );
        assert!(
            e.contains(
                "hint: the slots of one signal run in the order of their connections: move `connect clock.tick, sim.reset` above `connect clock.tick, task.start`"
            ),
            "{e}"
        );
    }

    #[test]
    fn a_provider_reset_by_another_signal_only_is_refused_with_the_read_as_a_note() {
        // The reset comes first in the script, but from `tock`: the `tick` event never
        // reaches it.
        let e = build(
            "connect sim.obs, task.obs\n\
             connect clock.tock, sim.reset\nconnect clock.tick, task.start\n",
        )
        .unwrap_err();
        assert!(
            e.starts_with(
                "error: `clock.tick` reaches `task.start` but not `sim.reset`: `task` (Task) reads `sim.obs` and needs `sim.reset` to get the signal first\n --> t.agent:6:1\n"
            ),
            "{e}"
        );
        assert!(
            e.contains(" --> t.agent:4:1\n") && e.contains("`task` reads `sim.obs` here"),
            "{e}"
        );
        assert!(
            e.contains(
                "hint: add `connect clock.tick, sim.reset` above `connect clock.tick, task.start`"
            ),
            "{e}"
        );
    }

    #[test]
    fn every_signal_into_the_slot_is_checked() {
        let e = build(
            "connect sim.obs, task.obs\nconnect clock.tick, sim.reset\n\
             connect clock.tick, task.start\nconnect clock.tock, task.start\n",
        )
        .unwrap_err();
        assert!(
            e.contains("`clock.tock` reaches `task.start` but not `sim.reset`"),
            "{e}"
        );
        build(
            "connect sim.obs, task.obs\nconnect clock.tick, sim.reset\nconnect clock.tock, sim.reset\n\
             connect clock.tick, task.start\nconnect clock.tock, task.start\n",
        )
        .unwrap();
    }

    #[test]
    fn an_unconnected_input_has_no_provider_to_wait_for() {
        build("connect clock.tick, task.start\nconnect clock.tick, sim.reset\n").unwrap();
    }

    #[test]
    fn a_slot_no_signal_feeds_has_nothing_to_order() {
        build("connect sim.obs, task.obs\n").unwrap();
    }

    #[test]
    fn a_provider_without_the_slot_is_refused_at_the_read() {
        let e = build(
            "module Replay replay\nconnect replay.obs, task.obs\nconnect clock.tick, task.start\n",
        )
        .unwrap_err();
        assert!(
            e.starts_with(
                "error: `task.obs` comes from `replay` (Replay), which has no slot `reset`: `task.start` (Task) must run after the `reset` of the module feeding `obs`\n --> t.agent:5:1\n"
            ),
            "{e}"
        );
        assert!(
            e.contains(
                "hint: feed `task.obs` from a module with a slot `reset` (`skyrs modules Task` documents `start`)"
            ),
            "{e}"
        );
        // Unless no signal feeds `start`: then there is nothing to order.
        build("module Replay replay\nconnect replay.obs, task.obs\n").unwrap();
    }
}
