//! DOT export (`skyrs graph`): modules as boxes, signals solid, value reads dashed, function
//! calls bold, with a legend that says so (a reader of the picture has no other key to it).

use super::Graph;
use skyrs_api::PortKind;
use std::fmt::Write;

/// The edge style of each connection kind and what it means, as the legend shows it.
const STYLES: [(&str, &str); 3] = [
    ("solid", "signal → slot: an event, queued and pushed"),
    ("dashed", "out → in: a value read when needed"),
    ("bold", "fn-out → fn-in: a function call"),
];

fn style_of(kind: PortKind) -> &'static str {
    match kind {
        PortKind::Signal => STYLES[0].0,
        PortKind::Out => STYLES[1].0,
        _ => STYLES[2].0,
    }
}

pub fn to_dot(graph: &Graph) -> String {
    let mut out = String::from(
        "digraph agent {\n  rankdir=LR;\n  node [shape=box, fontname=\"monospace\"];\n",
    );
    for i in graph.graph.node_indices() {
        let n = &graph.graph[i];
        let _ = writeln!(
            out,
            "  n{} [label=\"{}\\n({})\"];",
            i.index(),
            escape(&n.name),
            n.spec.type_name
        );
    }
    for (a, b, e) in graph.edges_in_order() {
        let from = &graph.graph[a].spec.ports[e.from_port];
        let to = &graph.graph[b].spec.ports[e.to_port];
        let _ = writeln!(
            out,
            "  n{} -> n{} [label=\"{}→{}\", style={}];",
            a.index(),
            b.index(),
            from.name,
            to.name,
            style_of(from.kind)
        );
    }
    legend(&mut out);
    out.push_str("}\n");
    out
}

/// A boxed cluster with one sample edge per style, labelled with its meaning.
fn legend(out: &mut String) {
    out.push_str(
        "  subgraph cluster_legend {\n    label=\"legend: edge styles\";\n    fontname=\"monospace\";\n    node [shape=point, width=0.05];\n",
    );
    for (i, (style, meaning)) in STYLES.iter().enumerate() {
        let _ = writeln!(
            out,
            "    legend{i}a -> legend{i}b [label=\"{meaning}\", style={style}];"
        );
    }
    out.push_str("  }\n");
}

fn escape(s: &str) -> String {
    s.replace('\\', "\\\\").replace('"', "\\\"")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_edge_style_used_is_explained_by_the_legend() {
        for kind in [PortKind::Signal, PortKind::Out, PortKind::FnOut] {
            let style = style_of(kind);
            let mut s = String::new();
            legend(&mut s);
            assert!(
                s.contains(&format!("style={style}]")),
                "{style} missing from legend:\n{s}"
            );
        }
        let mut s = String::new();
        legend(&mut s);
        assert!(s.contains("label=\"signal → slot: an event, queued and pushed\", style=solid"));
        assert!(s.contains("label=\"out → in: a value read when needed\", style=dashed"));
        assert!(s.contains("label=\"fn-out → fn-in: a function call\", style=bold"));
        assert!(s.starts_with("  subgraph cluster_legend {"));
    }
}
