//! Cost of one decision step of the paper's learner: a 405-feature NGnet (3 × 9 × 5 × 3) and the
//! structured FA Q_chst (2 actions) ⊕ Q_dwnft (1 action) ⊕ Q_sf (wire-fitting, 9 wires over a
//! 2-D action), learned by Peng's Q(λ) with replacing traces.
//!
//! A step is: φ(x'), the Q(λ) update of the pending transition (V(x'), V(x), Q(x,u), ∇Q, (1c),
//! (1d)) and the two-stage exploratory selection at x'. Printed: the median over repeats, in µs,
//! for the port-free algorithm and for the `QLambda` module driven through a `Context`.
//!
//!     cargo bench -p skyrs-learning --bench decision_step

use skyrs_api::testing::TestContext;
use skyrs_api::{Action, ConfigValue, Value, rng_from_seed};
use skyrs_learning::fa::FaRef;
use skyrs_learning::fa::linear::LinearFa;
use skyrs_learning::fa::structured::StructuredFa;
use skyrs_learning::fa::wire_fitting::WireFitting;
use skyrs_learning::learners::qlambda::{self, PengQ, TraceKind};
use skyrs_learning::{Grid, Ngnet};
use std::hint::black_box;
use std::time::Instant;

const STEPS: usize = 2000;
const REPEATS: usize = 31;

fn basis() -> Ngnet {
    let grid = Grid::with_auto_widths(
        vec![3, 9, 5, 3],
        vec![0.0, -0.2, -0.1, 0.0],
        vec![2.0, 0.2, 0.1, 2.0],
        0.5,
    );
    Ngnet::from_grid(&grid).unwrap()
}

fn paper_fa(k: usize) -> FaRef {
    let subs = vec![
        FaRef::new(LinearFa::new(k, 2, 0.0)),
        FaRef::new(LinearFa::new(k, 1, 0.0)),
        FaRef::new(WireFitting::on_grid(
            k,
            &[3, 3],
            &[-0.1, -0.1],
            &[0.1, 0.1],
            0.001,
        )),
    ];
    FaRef::new(StructuredFa::new(subs, None).unwrap())
}

/// A deterministic stream of states over the grid's range, with P(x) by (12).
fn states(n: usize) -> Vec<(Vec<f64>, Vec<i64>)> {
    let mut rng = rng_from_seed(7);
    use rand::Rng;
    (0..n)
        .map(|_| {
            let mode = rng.random_range(0..3) as f64;
            let x = vec![
                mode,
                rng.random_range(-0.2..0.2),
                rng.random_range(-0.1..0.1),
                rng.random_range(0..3) as f64,
            ];
            let sel = if mode == 1.0 { vec![0] } else { vec![1, 2] };
            (x, sel)
        })
        .collect()
}

/// CPU time of this thread in seconds (Linux: /proc/thread-self/stat, 100 Hz ticks), to report
/// a cost that does not count time the thread waited for a core on a busy machine.
fn thread_cpu_seconds() -> Option<f64> {
    let stat = std::fs::read_to_string("/proc/thread-self/stat").ok()?;
    let after = &stat[stat.rfind(')')? + 2..];
    let fields: Vec<&str> = after.split_whitespace().collect();
    let utime: f64 = fields.get(11)?.parse().ok()?;
    let stime: f64 = fields.get(12)?.parse().ok()?;
    Some((utime + stime) / 100.0)
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn bench_algorithm(net: &Ngnet, xs: &[(Vec<f64>, Vec<i64>)]) -> f64 {
    let fa = paper_fa(net.len());
    let n = fa.lock().num_params();
    let mut q = PengQ::new(n, 0.95, 0.9, TraceKind::Replacing);
    let mut rng = rng_from_seed(1);
    let (mut phi, mut phi_next) = (vec![0.0; net.len()], vec![0.0; net.len()]);
    let mut u = Action::default();
    let mut times = Vec::new();
    for rep in 0..REPEATS + 3 {
        net.features_into(&xs[0].0, &mut phi);
        let mut sel = &xs[0].1;
        fa.lock().select(&phi, Some(sel), 0.5, &mut rng, &mut u);
        let t = Instant::now();
        for (i, (x, sel_next)) in xs.iter().enumerate().skip(1) {
            let reward = if i % 7 == 0 { 1.0 } else { -0.1 };
            net.features_into(x, &mut phi_next);
            let mut f = fa.lock();
            let v_next = q.max_value(&mut *f, &phi_next, Some(sel_next));
            q.update(&mut *f, &phi, Some(sel), &u, reward, v_next, 0.1);
            f.select(&phi_next, Some(sel_next), 0.5, &mut rng, &mut u);
            drop(f);
            std::mem::swap(&mut phi, &mut phi_next);
            sel = sel_next;
        }
        let per_step = t.elapsed().as_secs_f64() * 1e6 / (xs.len() - 1) as f64;
        if rep >= 3 {
            times.push(per_step); // the first repeats warm up the traces and caches
        }
    }
    black_box(fa.lock().params());
    median(times)
}

fn bench_module(net: &Ngnet, xs: &[(Vec<f64>, Vec<i64>)]) -> f64 {
    let fa = paper_fa(net.len());
    let spec = qlambda::spec();
    let mut m = skyrs_api::testing::build_with_defaults(
        &spec,
        qlambda::build,
        "learner",
        &[("lambda", ConfigValue::Real(0.9))],
    );
    let (features, fa_port, selectable) = (
        spec.port_index("features").unwrap(),
        spec.port_index("fa").unwrap(),
        spec.port_index("selectable").unwrap(),
    );
    let basis = net.clone();
    let handle = fa.clone();
    let mut ctx = TestContext::new().on_call(move |port, arg| {
        if port == fa_port {
            Ok(handle.to_value())
        } else {
            assert_eq!(port, features);
            Ok(Value::Vector(basis.features(arg.as_vector().unwrap())))
        }
    });
    m.start(&mut ctx).unwrap();
    let (state, reward) = (
        spec.port_index("state").unwrap(),
        spec.port_index("reward").unwrap(),
    );
    let values: Vec<(Value, Value)> = xs
        .iter()
        .map(|(x, s)| (Value::Vector(x.clone()), Value::IntList(s.clone())))
        .collect();
    let mut times = Vec::new();
    for rep in 0..REPEATS + 3 {
        let t = Instant::now();
        for (i, (x, sel)) in values.iter().enumerate() {
            ctx.inputs.insert(selectable, sel.clone());
            m.on_signal(
                reward,
                &Value::Real(if i % 7 == 0 { 1.0 } else { -0.1 }),
                &mut ctx,
            )
            .unwrap();
            m.on_signal(state, x, &mut ctx).unwrap();
            ctx.emitted.clear();
        }
        let per_step = t.elapsed().as_secs_f64() * 1e6 / values.len() as f64;
        if rep >= 3 {
            times.push(per_step);
        }
    }
    median(times)
}

fn main() {
    let net = basis();
    let xs = states(STEPS);
    let n = paper_fa(net.len()).lock().num_params();
    println!(
        "decision step: NGnet {} features, structured FA 2 + 1 actions + 9 wires ({} parameters), Peng's Q(λ), replacing traces",
        net.len(),
        n
    );
    let cpu0 = thread_cpu_seconds();
    let wall0 = Instant::now();
    let a = bench_algorithm(&net, &xs);
    let wall = wall0.elapsed().as_secs_f64();
    let cpu = cpu0.zip(thread_cpu_seconds()).map(|(a, b)| b - a);
    println!(
        "  algorithm (φ + update + select):           {a:8.2} µs per step (median of {REPEATS} × {STEPS} steps)"
    );
    if let Some(cpu) = cpu {
        let steps = ((REPEATS + 3) * (STEPS - 1)) as f64;
        println!(
            "  algorithm, CPU time (mean of all steps):   {:8.2} µs per step (wall clock {:.2} µs; the rest is waiting for a core)",
            cpu * 1e6 / steps,
            wall * 1e6 / steps
        );
    }
    let m = bench_module(&net, &xs);
    println!(
        "  QLambda module through a Context:          {m:8.2} µs per step (median of {REPEATS} × {STEPS} steps)"
    );
    println!("  breakdown (median per call):");
    breakdown(&net, &xs);
}

/// Where the time goes (printed after the totals).
pub fn breakdown(net: &Ngnet, xs: &[(Vec<f64>, Vec<i64>)]) {
    let fa = paper_fa(net.len());
    let n = fa.lock().num_params();
    let mut q = PengQ::new(n, 0.95, 0.9, TraceKind::Replacing);
    let mut rng = rng_from_seed(1);
    let phis: Vec<Vec<f64>> = xs.iter().map(|(x, _)| net.features(x)).collect();
    let mut u = Action::default();
    let time = |label: &str, f: &mut dyn FnMut()| {
        let mut times = Vec::new();
        for _ in 0..REPEATS {
            let t = Instant::now();
            f();
            times.push(t.elapsed().as_secs_f64() * 1e6 / xs.len() as f64);
        }
        println!("    {label:<40} {:8.2} µs", median(times));
    };
    let mut out = vec![0.0; net.len()];
    time("φ(x) (NGnet, 405 Gaussians)", &mut || {
        for (x, _) in xs {
            net.features_into(x, &mut out);
        }
        black_box(&out);
    });
    time("select (two-stage, eq. 10)", &mut || {
        let mut f = fa.lock();
        for (phi, (_, sel)) in phis.iter().zip(xs) {
            f.select(phi, Some(sel), 0.5, &mut rng, &mut u);
        }
    });
    time("V(x) (greedy, eq. 9)", &mut || {
        let mut f = fa.lock();
        for (phi, (_, sel)) in phis.iter().zip(xs) {
            black_box(q.max_value(&mut *f, phi, Some(sel)));
        }
    });
    let acts: Vec<Action> = phis
        .iter()
        .zip(xs)
        .map(|(phi, (_, sel))| {
            let mut a = Action::default();
            fa.lock().select(phi, Some(sel), 0.5, &mut rng, &mut a);
            a
        })
        .collect();
    time("update (1a)-(1d), V(x') given", &mut || {
        let mut f = fa.lock();
        for (i, phi) in phis.iter().enumerate() {
            q.update(&mut *f, phi, Some(&xs[i].1), &acts[i], -0.1, 0.0, 0.01);
        }
    });
}
