//! Headless pictures as hand-written SVG: the CoM trajectory in the x–y plane (the paper's
//! Fig. 5) and a strip of side-view snapshots of the robot (Fig. 6).

use std::fmt::Write;

use nalgebra::{Isometry3, Point3};

use crate::model::{Model, Shape};

fn header(out: &mut String, w: f64, h: f64) {
    let _ = writeln!(
        out,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{w:.0}" height="{h:.0}" viewBox="0 0 {w:.0} {h:.0}">"#
    );
    let _ = writeln!(out, r#"<rect width="100%" height="100%" fill="white"/>"#);
}

/// The CoM trajectory as a polyline in the x–y plane with small arrows showing the direction
/// of motion. `points` are (x, y) in metres — e.g. the state's CoM relative to the centre of
/// the feet, as in Fig. 5, or world coordinates.
pub fn com_trajectory(points: &[[f64; 2]], title: &str) -> String {
    let (w, h, margin): (f64, f64, f64) = (640.0, 480.0, 50.0);
    let mut lo = [f64::INFINITY; 2];
    let mut hi = [f64::NEG_INFINITY; 2];
    for p in points {
        for k in 0..2 {
            lo[k] = lo[k].min(p[k]);
            hi[k] = hi[k].max(p[k]);
        }
    }
    if points.is_empty() {
        lo = [-0.1; 2];
        hi = [0.1; 2];
    }
    // Same scale on both axes, so the picture is not distorted.
    let span = (hi[0] - lo[0]).max(hi[1] - lo[1]).max(1e-3) * 1.1;
    let cx = 0.5 * (lo[0] + hi[0]);
    let cy = 0.5 * (lo[1] + hi[1]);
    let scale = (w - 2.0 * margin).min(h - 2.0 * margin) / span;
    let px = |x: f64| w / 2.0 + (x - cx) * scale;
    let py = |y: f64| h / 2.0 - (y - cy) * scale;

    let mut out = String::new();
    header(&mut out, w, h);
    let _ = writeln!(
        out,
        r#"<text x="{}" y="24" font-family="sans-serif" font-size="16" text-anchor="middle">{}</text>"#,
        w / 2.0,
        escape(title)
    );
    // Axes through the origin if visible, plus a scale bar.
    let _ = writeln!(
        out,
        r##"<line x1="{:.1}" y1="{:.1}" x2="{:.1}" y2="{:.1}" stroke="#bbb"/>"##,
        margin,
        py(0.0),
        w - margin,
        py(0.0)
    );
    let _ = writeln!(
        out,
        r##"<line x1="{:.1}" y1="{:.1}" x2="{:.1}" y2="{:.1}" stroke="#bbb"/>"##,
        px(0.0),
        margin,
        px(0.0),
        h - margin
    );
    let bar = nice_length(span / 4.0);
    let _ = writeln!(
        out,
        r#"<line x1="{m}" y1="{y}" x2="{x2:.1}" y2="{y}" stroke="black" stroke-width="2"/><text x="{m}" y="{ty}" font-family="sans-serif" font-size="12">{bar} m</text>"#,
        m = margin,
        y = h - 20.0,
        x2 = margin + bar * scale,
        ty = h - 26.0,
    );
    let _ = writeln!(
        out,
        r#"<text x="{:.1}" y="{:.1}" font-family="sans-serif" font-size="12">x_cm</text><text x="{:.1}" y="{:.1}" font-family="sans-serif" font-size="12">y_cm</text>"#,
        w - margin + 4.0,
        py(0.0) + 4.0,
        px(0.0) + 4.0,
        margin - 6.0
    );
    if !points.is_empty() {
        let mut d = String::new();
        for (i, p) in points.iter().enumerate() {
            let _ = write!(
                d,
                "{}{:.1},{:.1} ",
                if i == 0 { "M" } else { "L" },
                px(p[0]),
                py(p[1])
            );
        }
        let _ = writeln!(
            out,
            r##"<path d="{d}" fill="none" stroke="#1f5fbf" stroke-width="1.2"/>"##
        );
        // Arrows along the path, spaced by path length.
        let step = span / 12.0;
        let mut acc = 0.0;
        for win in points.windows(2) {
            let (a, b) = (win[0], win[1]);
            let seg = ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2)).sqrt();
            acc += seg;
            if acc >= step && seg > 1e-9 {
                acc = 0.0;
                let (ux, uy) = ((b[0] - a[0]) / seg, (b[1] - a[1]) / seg);
                let (x, y) = (px(b[0]), py(b[1]));
                // Screen direction (y flipped) and an arrowhead 8 px long.
                let (sx, sy) = (ux, -uy);
                let (l, wd) = (8.0, 4.0);
                let p1 = (x - l * sx + wd * sy, y - l * sy - wd * sx);
                let p2 = (x - l * sx - wd * sy, y - l * sy + wd * sx);
                let _ = writeln!(
                    out,
                    r##"<polygon points="{x:.1},{y:.1} {:.1},{:.1} {:.1},{:.1}" fill="#1f5fbf"/>"##,
                    p1.0, p1.1, p2.0, p2.1
                );
            }
        }
        let s = points[0];
        let _ = writeln!(
            out,
            r##"<circle cx="{:.1}" cy="{:.1}" r="4" fill="#2a2"/>"##,
            px(s[0]),
            py(s[1])
        );
    }
    out.push_str("</svg>\n");
    out
}

/// A strip of side views (x–z plane, looking from −y) of the robot's visual shapes, one per
/// entry of `snapshots` (link poses indexed like `Model::links`), placed `spacing` metres
/// apart, each with its time label.
pub fn snapshots(model: &Model, snapshots: &[(f64, &[Isometry3<f64>])], spacing: f64) -> String {
    let scale = 200.0; // px per metre
    let n = snapshots.len().max(1) as f64;
    let (margin, height) = (30.0, 1.9);
    let w = 2.0 * margin + (n - 1.0) * spacing * scale + 0.8 * scale;
    let h = 2.0 * margin + height * scale;
    let ground = h - margin - 0.1 * scale;
    let mut out = String::new();
    header(&mut out, w, h);
    let _ = writeln!(
        out,
        r##"<line x1="0" y1="{ground:.1}" x2="{w:.1}" y2="{ground:.1}" stroke="#555" stroke-width="2"/>"##
    );
    for (i, (time, poses)) in snapshots.iter().enumerate() {
        let x0 = margin + 0.4 * scale + i as f64 * spacing * scale;
        let torso_x = poses[0].translation.x;
        let px = |x: f64| x0 + (x - torso_x) * scale;
        let pz = |z: f64| ground - z * scale;
        for (l, shade) in side_order(model, poses) {
            let fill = match shade {
                Shade::Torso => "#8aa4c8",
                Shade::Far => "#c9c9c9",
                Shade::Near => "#9a9a9a",
            };
            for v in &model.links[l].visuals {
                match side_outline(&(poses[l] * v.origin), &v.shape) {
                    SideOutline::Circle { x, z, r } => {
                        let _ = writeln!(
                            out,
                            r##"<circle cx="{:.1}" cy="{:.1}" r="{:.1}" fill="{fill}" stroke="#333"/>"##,
                            px(x),
                            pz(z),
                            r * scale
                        );
                    }
                    SideOutline::Corners(corners) => {
                        let mut pts: Vec<(f64, f64)> =
                            corners.iter().map(|&(x, z)| (px(x), pz(z))).collect();
                        let hull = convex_hull(&mut pts);
                        let mut s = String::new();
                        for (x, y) in hull {
                            let _ = write!(s, "{x:.1},{y:.1} ");
                        }
                        let _ = writeln!(
                            out,
                            r##"<polygon points="{s}" fill="{fill}" stroke="#333"/>"##
                        );
                    }
                }
            }
        }
        let _ = writeln!(
            out,
            r#"<text x="{x0:.1}" y="{:.1}" font-family="sans-serif" font-size="14" text-anchor="middle">{time:.1} s</text>"#,
            h - 8.0
        );
    }
    out.push_str("</svg>\n");
    out
}

/// How a link is shaded in a side view: the torso, a link on the far side (drawn first and
/// lighter, so the near leg is on top), or a near one.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Shade {
    /// The torso (link 0).
    Torso,
    /// A link more than 2 cm beyond the torso, away from the viewer.
    Far,
    /// Any other link.
    Near,
}

impl Shade {
    /// The shade's name in snapshots.csv.
    pub fn name(self) -> &'static str {
        match self {
            Shade::Torso => "torso",
            Shade::Far => "far",
            Shade::Near => "near",
        }
    }
}

/// The links in drawing order for a side view (looking from −y), with their shades.
pub fn side_order(model: &Model, poses: &[Isometry3<f64>]) -> Vec<(usize, Shade)> {
    let mut order: Vec<usize> = (0..model.links.len()).collect();
    order.sort_by(|&a, &b| {
        let ya = poses[a].translation.y;
        let yb = poses[b].translation.y;
        yb.partial_cmp(&ya).unwrap_or(std::cmp::Ordering::Equal)
    });
    order
        .into_iter()
        .map(|l| {
            let shade = if l == 0 {
                Shade::Torso
            } else if poses[l].translation.y > poses[0].translation.y + 0.02 {
                Shade::Far
            } else {
                Shade::Near
            };
            (l, shade)
        })
        .collect()
}

/// One visual seen from the side, in world metres (x, z): a sphere's circle, or the eight
/// corners of a box's (a capsule's, a cylinder's bounding box's) projection.
#[derive(Clone, Debug, PartialEq)]
pub enum SideOutline {
    /// A sphere: its centre and radius.
    Circle {
        /// Centre, x.
        x: f64,
        /// Centre, z.
        z: f64,
        /// Radius.
        r: f64,
    },
    /// Any other shape: the projected corners of its (bounding) box, in no particular order.
    Corners([(f64, f64); 8]),
}

/// The side view of a visual of `shape` at `pose` (world).
pub fn side_outline(pose: &Isometry3<f64>, shape: &Shape) -> SideOutline {
    let he = match *shape {
        Shape::Sphere { radius } => {
            return SideOutline::Circle {
                x: pose.translation.x,
                z: pose.translation.z,
                r: radius,
            };
        }
        Shape::Box { half_extents } => half_extents,
        Shape::Capsule {
            radius,
            half_length,
        } => nalgebra::Vector3::new(radius, radius, half_length + radius),
        Shape::Cylinder {
            radius,
            half_length,
        } => nalgebra::Vector3::new(radius, radius, half_length),
    };
    let mut corners = [(0.0, 0.0); 8];
    let mut i = 0;
    for sx in [-1.0, 1.0] {
        for sy in [-1.0, 1.0] {
            for sz in [-1.0, 1.0] {
                let c = pose * Point3::new(sx * he.x, sy * he.y, sz * he.z);
                corners[i] = (c.x, c.z);
                i += 1;
            }
        }
    }
    SideOutline::Corners(corners)
}

/// The side view of the robot in world metres as CSV rows `LEAD,link,shade,kind,points`
/// (`lead` is written first in every row, e.g. the episode and time): `kind` is `circle`
/// (points "x z r") or `polygon` (the convex outline, points "x z x z …"), in drawing order,
/// so that a plotting program can draw the robot without the model.
pub fn side_view_rows(model: &Model, lead: &str, poses: &[Isometry3<f64>], out: &mut String) {
    for (l, shade) in side_order(model, poses) {
        for v in &model.links[l].visuals {
            let _ = write!(out, "{lead},{},{},", model.links[l].name, shade.name());
            match side_outline(&(poses[l] * v.origin), &v.shape) {
                SideOutline::Circle { x, z, r } => {
                    let _ = writeln!(out, "circle,{x:.5} {z:.5} {r:.5}");
                }
                SideOutline::Corners(corners) => {
                    let mut pts = corners.to_vec();
                    let hull = convex_hull(&mut pts);
                    let points: Vec<String> =
                        hull.iter().map(|(x, z)| format!("{x:.5} {z:.5}")).collect();
                    let _ = writeln!(out, "polygon,{}", points.join(" "));
                }
            }
        }
    }
}

/// Monotone-chain convex hull of screen points.
fn convex_hull(pts: &mut [(f64, f64)]) -> Vec<(f64, f64)> {
    pts.sort_by(|a, b| a.partial_cmp(b).unwrap_or(std::cmp::Ordering::Equal));
    let cross = |o: (f64, f64), a: (f64, f64), b: (f64, f64)| {
        (a.0 - o.0) * (b.1 - o.1) - (a.1 - o.1) * (b.0 - o.0)
    };
    let mut hull: Vec<(f64, f64)> = Vec::with_capacity(pts.len() * 2);
    // Lower hull left to right, then upper hull right to left.
    for &p in pts.iter() {
        while hull.len() >= 2 && cross(hull[hull.len() - 2], hull[hull.len() - 1], p) <= 0.0 {
            hull.pop();
        }
        hull.push(p);
    }
    let lower = hull.len() + 1;
    for &p in pts.iter().rev().skip(1) {
        while hull.len() >= lower && cross(hull[hull.len() - 2], hull[hull.len() - 1], p) <= 0.0 {
            hull.pop();
        }
        hull.push(p);
    }
    hull.pop();
    hull
}

fn nice_length(x: f64) -> f64 {
    let p = 10f64.powf(x.log10().floor());
    for m in [1.0, 2.0, 5.0] {
        if m * p >= x {
            return m * p;
        }
    }
    10.0 * p
}

fn escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}
