//! Wire-fitting (paper eqs. 5, 6) with q_i(x) = θ_iᵀφ(x) and constant wires u_i(x) = U_i:
//!
//! Q(x, u) = lim_{ε→0⁺} Σ_i (d_i + ε)⁻¹ q_i / Σ_i (d_i + ε)⁻¹,
//! d_i = ‖u − U_i‖² + C (max_i' q_i' − q_i).
//!
//! Where every d_i > 0 the limit is the ε = 0 formula. Where some d_i = 0 (u sits on a wire whose
//! q is the maximum) the limit is the mean of q over those wires, and so is its gradient (1/|Z|
//! on each such q_i, zero elsewhere). θ is laid out as (θ_1ᵀ, U_1ᵀ, θ_2ᵀ, U_2ᵀ, …) as in the
//! paper. The analytic gradient, with w_i = 1/d_i, S = Σ w_i and g_i = ∂Q/∂d_i = w_i²(Q − q_i)/S:
//!
//! ∂Q/∂q_j = w_j/S − C g_j + [j = argmax q] C Σ_i g_i,  ∂Q/∂θ_j = (∂Q/∂q_j) φ,
//! ∂Q/∂U_j = 2 g_j (U_j − u).
//!
//! Greedy action: the wire with the largest q_i, whose U_i it returns (then Q(x, U_i) = q_i =
//! max_u Q). Exploration (WF-Boltzmann): a wire drawn by Boltzmann over the q_i, action U_i.
//!
//! Two things the paper leaves to the implementation, done as the authors' SkyAI does: the
//! wires live in unit coordinates where [min, max] is [−1, 1] (`normalize`; SkyAI's agents scale
//! actions to [−1, 1], and C is relative to that), and after every update each U_i is clamped
//! to the range (`constrain`, SkyAI's min/max constraint). In metres over a few centimetres,
//! C(max q − q_i) dominates d_i, and the U-gradient, which grows as 1/d_i², throws the wires
//! metres outside the range within tens of episodes, where each means the same saturated move.
//!
//! A third, optional (`radius`): each U_i is kept within an ellipse of the given radii around
//! its initial grid point, before the range clamp — what SkyAI's grid wire-fitting
//! (`MAVFWireFittingGridBase`, constraint `gckEoGMinMax`) does, and requires. Without it, fitted
//! Q iteration's replays of actions that no longer sit on any wire pull wires by several unit
//! lengths per sample, and they pile up in the corners of the range.

use crate::fa::linear::dot;
use crate::fa::{
    ActionValue, Alternative, FaModule, FaPort, FaRef, Gradient, configured_features,
    push_alternatives, selection_probabilities,
};
use skyrs_api::{Action, BuildArgs, ConfigError, Module, ModuleConfig, ModuleRng, ModuleSpec};
use skyrs_modules_core::select::boltzmann;
use std::ops::Range;

/// Distances at or below this count as zero (u on a wire).
const ON_WIRE: f64 = 1e-12;

#[derive(Clone, Debug)]
pub struct WireFitting {
    pub features: usize,
    pub dim: usize,
    pub wires: usize,
    pub c: f64,
    /// Per wire: θ_i (`features`), then U_i (`dim`) in unit coordinates (see `centre`).
    pub params: Vec<f64>,
    /// Per action dimension: an action u is U = (u − centre) / half in the wires' unit
    /// coordinates, where distances are measured and U_i learned (0 and 1: the action itself).
    pub centre: Vec<f64>,
    pub half: Vec<f64>,
    /// Per action dimension (lower, upper) in unit coordinates: where updates keep every U_i;
    /// `None`: anywhere.
    pub bounds: Option<(Vec<f64>, Vec<f64>)>,
    /// Where updates keep each U_i (`within_radius`): the ellipse radii per dimension, in the
    /// wires' coordinates, and every wire's initial grid point (wire by wire); `None`: anywhere
    /// in `bounds`. One field, so radii never exist without the points they are around.
    near_grid: Option<(Vec<f64>, Vec<f64>)>,
    /// The gradient's Euclidean norm is scaled down to this when larger (0: never).
    pub gradient_max: f64,
    /// Whether eligibility traces accumulate the U_i even where they replace (see
    /// [`Gradient`]): SkyAI replaces the traces of θ only, having found learning unstable when
    /// every parameter's trace was replaced.
    pub accumulate_u_traces: bool,
    q: Vec<f64>,
    w: Vec<f64>,
    /// Scratch: an action in unit coordinates.
    unit: Vec<f64>,
}

impl WireFitting {
    /// θ = 0 and U_i on a grid of `levels[d]` points per action dimension over [min, max].
    pub fn on_grid(features: usize, levels: &[usize], min: &[f64], max: &[f64], c: f64) -> Self {
        let grid = crate::basis::ngnet::Grid {
            levels: levels.to_vec(),
            min: min.to_vec(),
            max: max.to_vec(),
            sigma: vec![1.0; levels.len()],
        };
        Self::with_wires(features, &grid.centres(), c)
    }

    pub fn with_wires(features: usize, wires: &[Vec<f64>], c: f64) -> Self {
        let dim = wires.first().map_or(0, Vec::len);
        let mut params = Vec::with_capacity(wires.len() * (features + dim));
        for u in wires {
            params.extend(std::iter::repeat_n(0.0, features));
            params.extend_from_slice(u);
        }
        Self {
            features,
            dim,
            wires: wires.len(),
            c,
            params,
            centre: vec![0.0; dim],
            half: vec![1.0; dim],
            bounds: None,
            near_grid: None,
            gradient_max: 0.0,
            accumulate_u_traces: false,
            q: vec![0.0; wires.len()],
            w: vec![0.0; wires.len()],
            unit: vec![0.0; dim],
        }
    }

    /// Measures distances and learns the wires in coordinates where [min, max] is [−1, 1] per
    /// action dimension (so that C weighs the same whatever the action's units). For wires still
    /// in action units, as built: before `constrained`.
    pub fn normalized(mut self, min: &[f64], max: &[f64]) -> Self {
        debug_assert!(self.bounds.is_none(), "normalize before constraining");
        let centre: Vec<f64> = min.iter().zip(max).map(|(a, b)| (a + b) / 2.0).collect();
        let half: Vec<f64> = min
            .iter()
            .zip(max)
            .map(|(a, b)| if b > a { (b - a) / 2.0 } else { 1.0 })
            .collect();
        self.centre = centre;
        self.half = half;
        let (k, s) = (self.features, self.stride());
        for i in 0..self.wires {
            for d in 0..self.dim {
                let j = i * s + k + d;
                self.params[j] = self.unit(d, self.params[j]);
            }
        }
        self
    }

    /// Keeps every U_i within the actions [lower, upper] (per dimension) after each update.
    pub fn constrained(mut self, lower: &[f64], upper: &[f64]) -> Self {
        let unit_of = |v: &[f64]| -> Vec<f64> {
            v.iter()
                .enumerate()
                .map(|(d, &x)| self.unit(d, x))
                .collect()
        };
        self.bounds = Some((unit_of(lower), unit_of(upper)));
        self
    }

    /// Keeps every U_i within the ellipse of radii `radius` (per dimension, in the wires'
    /// coordinates: unit ones if `normalized`) around where it is now, after each update; a
    /// radius of 0 pins that component. For wires still on their initial grid: call after
    /// `normalized`.
    pub fn within_radius(mut self, radius: &[f64]) -> Self {
        debug_assert_eq!(radius.len(), self.dim, "one radius per action dimension");
        let (k, s) = (self.features, self.stride());
        let anchors = (0..self.wires)
            .flat_map(|i| self.params[i * s + k..(i + 1) * s].to_vec())
            .collect();
        self.near_grid = Some((radius.to_vec(), anchors));
        self
    }

    /// Projects wire `i`'s U_i onto its ellipse (`radius` around its anchor) if it is outside.
    fn keep_near_anchor(&mut self, i: usize) {
        let (k, s, dim) = (self.features, self.stride(), self.dim);
        let Some((radius, anchors)) = &self.near_grid else {
            return;
        };
        let anchor = &anchors[i * dim..(i + 1) * dim];
        let u = &mut self.params[i * s + k..(i + 1) * s];
        let mut norm2 = 0.0;
        for d in 0..dim {
            if radius[d] > 0.0 {
                let z = (u[d] - anchor[d]) / radius[d];
                norm2 += z * z;
            } else {
                u[d] = anchor[d];
            }
        }
        if norm2 > 1.0 {
            let shrink = 1.0 / norm2.sqrt();
            for d in 0..dim {
                u[d] = anchor[d] + (u[d] - anchor[d]) * shrink;
            }
        }
    }

    /// Action component `x` of dimension `d` in unit coordinates.
    fn unit(&self, d: usize, x: f64) -> f64 {
        (x - self.centre[d]) / self.half[d]
    }

    /// Action `u` in unit coordinates, into the scratch buffer `unit` that `interpolate` reads.
    fn load_unit(&mut self, u: &[f64]) {
        for (d, &x) in u.iter().enumerate().take(self.dim) {
            self.unit[d] = self.unit(d, x);
        }
    }

    /// Scales the gradient down to norm `max` where it is larger (0: never).
    pub fn with_gradient_max(mut self, max: f64) -> Self {
        self.gradient_max = max;
        self
    }

    /// Eligibility traces accumulate the U_i even where they replace (see the field).
    pub fn with_accumulating_u_traces(mut self, accumulate: bool) -> Self {
        self.accumulate_u_traces = accumulate;
        self
    }

    /// The gradient in `g` scaled down to norm `gradient_max` if it is longer.
    fn clip(&self, g: &mut [f64]) {
        if self.gradient_max <= 0.0 {
            return;
        }
        let norm = g.iter().map(|v| v * v).sum::<f64>().sqrt();
        if norm > self.gradient_max {
            let s = self.gradient_max / norm;
            g.iter_mut().for_each(|v| *v *= s);
        }
    }

    fn stride(&self) -> usize {
        self.features + self.dim
    }

    pub fn theta(&self, i: usize) -> &[f64] {
        let s = self.stride();
        &self.params[i * s..i * s + self.features]
    }

    pub fn wire(&self, i: usize) -> &[f64] {
        let s = self.stride();
        &self.params[i * s + self.features..(i + 1) * s]
    }

    /// q_i(x) into the scratch buffer; returns the index of the largest.
    fn compute_q(&mut self, x: &[f64]) -> usize {
        let mut best = 0;
        for i in 0..self.wires {
            self.q[i] = dot(self.theta(i), x);
            if self.q[i] > self.q[best] {
                best = i;
            }
        }
        best
    }

    /// Q at the action in `unit` (unit coordinates) from the q_i in scratch, with the weights
    /// w_i = 1/d_i left in `w` (all zero but the on-wire ones, set to 1, when the action is on a
    /// wire). Returns (Q, on a wire).
    fn interpolate(&mut self, best: usize) -> (f64, bool) {
        let qmax = self.q[best];
        let mut on_wire = false;
        for i in 0..self.wires {
            let dist: f64 = self
                .wire(i)
                .iter()
                .zip(&self.unit)
                .map(|(a, b)| (a - b) * (a - b))
                .sum();
            let d = dist + self.c * (qmax - self.q[i]);
            if d <= ON_WIRE {
                if !on_wire {
                    on_wire = true;
                    self.w[..i].fill(0.0);
                }
                self.w[i] = 1.0;
            } else if on_wire {
                self.w[i] = 0.0;
            } else {
                self.w[i] = 1.0 / d;
            }
        }
        let s: f64 = self.w.iter().sum();
        let n: f64 = self.w.iter().zip(&self.q).map(|(w, q)| w * q).sum();
        (n / s, on_wire)
    }

    /// Wire i's action U_i, in the action's own units.
    fn set_wire_action(&self, out: &mut Action, i: usize) {
        out.space = 0;
        out.index = i;
        out.params.clear();
        let wire = self.wire(i);
        out.params
            .extend((0..self.dim).map(|d| self.centre[d] + self.half[d] * wire[d]));
    }
}

impl ActionValue for WireFitting {
    fn num_params(&self) -> usize {
        self.params.len()
    }
    fn feature_len(&self) -> usize {
        self.features
    }
    fn size_weight(&self) -> f64 {
        self.wires as f64
    }
    fn value(&mut self, x: &[f64], u: &Action) -> f64 {
        let best = self.compute_q(x);
        self.load_unit(&u.params);
        self.interpolate(best).0
    }
    fn greedy(&mut self, x: &[f64], _sel: Option<&[i64]>, out: &mut Action) -> f64 {
        let best = self.compute_q(x);
        self.set_wire_action(out, best);
        self.q[best]
    }
    fn select(
        &mut self,
        x: &[f64],
        _sel: Option<&[i64]>,
        tau: f64,
        rng: &mut ModuleRng,
        out: &mut Action,
    ) -> f64 {
        let best = self.compute_q(x);
        let i = boltzmann(rng, &self.q, None, tau);
        self.set_wire_action(out, i);
        // On wire i: its own unit coordinates, not the round trip through the action's units.
        let at = i * self.stride() + self.features;
        self.unit.copy_from_slice(&self.params[at..at + self.dim]);
        self.interpolate(best).0
    }
    /// WF-Boltzmann's alternatives are the wires, each valued q_i(x).
    fn select_explained(
        &mut self,
        x: &[f64],
        sel: Option<&[i64]>,
        tau: f64,
        rng: &mut ModuleRng,
        out: &mut Action,
        why: &mut Vec<Alternative>,
    ) -> f64 {
        let v = self.select(x, sel, tau, rng, out);
        why.clear();
        let probs = selection_probabilities(&self.q, None, tau);
        push_alternatives(why, 0, 0..self.wires, &self.q, &probs, 0);
        v
    }
    fn gradient(&mut self, x: &[f64], u: &Action, grad: &mut Gradient, offset: usize) -> f64 {
        let best = self.compute_q(x);
        self.load_unit(&u.params);
        let (q_u, on_wire) = self.interpolate(best);
        let (k, dim, s_len) = (self.features, self.dim, self.stride());
        let n = self.num_params();
        let s: f64 = self.w.iter().sum();
        for i in 0..self.wires {
            let base = offset + i * s_len;
            grad.touch(base..base + k, false);
            grad.touch(base + k..base + s_len, self.accumulate_u_traces);
        }
        let g = &mut grad.values[offset..offset + n];
        if on_wire {
            for i in 0..self.wires {
                let dq = self.w[i] / s;
                let base = i * s_len;
                for (gj, xj) in g[base..base + k].iter_mut().zip(x) {
                    *gj = dq * xj;
                }
                g[base + k..base + k + dim].fill(0.0);
            }
            self.clip(g);
            return q_u;
        }
        // g_i = ∂Q/∂d_i, and the sum that flows through max q.
        let mut sum_gd = 0.0;
        for i in 0..self.wires {
            sum_gd += self.w[i] * self.w[i] * (q_u - self.q[i]) / s;
        }
        for i in 0..self.wires {
            let gd = self.w[i] * self.w[i] * (q_u - self.q[i]) / s;
            let mut dq = self.w[i] / s - self.c * gd;
            if i == best {
                dq += self.c * sum_gd;
            }
            let base = i * s_len;
            for (gj, xj) in g[base..base + k].iter_mut().zip(x) {
                *gj = dq * xj;
            }
            let wire = &self.params[base + k..base + k + dim];
            for ((gj, uj), aj) in g[base + k..base + k + dim]
                .iter_mut()
                .zip(wire)
                .zip(&self.unit)
            {
                *gj = 2.0 * gd * (uj - aj);
            }
        }
        self.clip(g);
        q_u
    }
    fn add_scaled(&mut self, scale: f64, delta: &[f64], range: Range<usize>) {
        for (t, d) in self.params[range.clone()]
            .iter_mut()
            .zip(&delta[range.clone()])
        {
            *t += scale * d;
        }
        if self.near_grid.is_none() && self.bounds.is_none() {
            return;
        }
        let (k, s) = (self.features, self.stride());
        for i in 0..self.wires {
            let wire = i * s + k..(i + 1) * s;
            if wire.start < range.end && range.start < wire.end {
                self.keep_near_anchor(i);
                if let Some((lower, upper)) = &self.bounds {
                    for ((u, lo), hi) in self.params[wire].iter_mut().zip(lower).zip(upper) {
                        *u = u.clamp(*lo, *hi);
                    }
                }
            }
        }
    }
    fn params(&self) -> Vec<f64> {
        self.params.clone()
    }
    fn set_params(&mut self, params: &[f64]) -> Result<(), String> {
        if params.len() != self.params.len() {
            return Err(format!(
                "{} parameters given, the FA has {}",
                params.len(),
                self.params.len()
            ));
        }
        self.params.copy_from_slice(params);
        Ok(())
    }
}

/// How a learner's replacing eligibility trace treats the wires' positions U_i.
#[derive(serde::Deserialize, PartialEq)]
#[serde(rename_all = "lowercase")]
enum UTrace {
    Accumulating,
    Replacing,
}

/// WireFitting's configuration.
#[derive(skyrs_api::ModuleConfig, serde::Deserialize)]
struct Cfg {
    /// length of φ(x); left out: as many as the basis makes that the connected learner reads (the size check fixes it before the run, and refuses the agent if nothing does)
    features: Option<i64>,
    /// lower end of the action range per dimension
    min: Vec<f64>,
    /// upper end of the action range per dimension
    max: Vec<f64>,
    /// wires per action dimension on the initial grid (empty: 3 each)
    #[config(default = vec![])]
    levels: Vec<i64>,
    /// smoothing factor C of eq. 6
    #[config(default = 0.001)]
    c: f64,
    /// measure distances and learn U_i in coordinates where [min, max] is [−1, 1] per dimension, so that C weighs the same in any units (SkyAI's wire-fitting works on actions scaled to [−1, 1]); false: in the action's own units
    #[config(default = true)]
    normalize: bool,
    /// keep every U_i within [min, max] after each update (SkyAI's min/max constraint); false: wires move freely
    #[config(default = true)]
    constrain: bool,
    /// per action dimension, keep each U_i within the ellipse of these radii around its initial grid point after each update, in the wires' coordinates (unit ones with `normalize`); SkyAI's grid wire-fitting requires this (its Radiuses; 0.4 with a 3-point grid over [−1, 1] in its humanoid agents); empty: no such limit
    #[config(default = vec![])]
    radius: Vec<f64>,
    /// the gradient ∇θQ is scaled down to this Euclidean norm when longer (SkyAI's GradientMax of its humanoid wire-fitting agents); 0: never
    #[config(default = 0.0)]
    gradient_max: f64,
    /// how a learner's replacing eligibility trace treats the U_i: "replacing", like θ, or "accumulating" (as SkyAI does: it replaces the traces of θ only, having found learning unstable when every parameter's trace was replaced). Accumulating learner traces accumulate everything
    #[config(ty = Str, default = "replacing")]
    u_trace: UTrace,
}

pub fn spec() -> ModuleSpec {
    ModuleSpec::declare::<FaPort, Cfg>(
        "WireFitting",
        "Wire-fitting over a continuous action space (paper eqs. 5, 6): q_i = θ_iᵀφ(x), u_i = U_i, θ = 0, U_i on a grid over [min, max] (`levels` per action dimension, 3×3 for 2-D). Greedy: the wire with the largest q_i; exploration: WF-Boltzmann. Actions carry the wire index and U_i in `params`. Without `features` it takes the length of φ(x) from the basis its learner reads.",
    )
}

pub fn build(args: &BuildArgs) -> Result<Box<dyn Module>, ConfigError> {
    let cfg = Cfg::from_config(args.config)?;
    let features = configured_features(cfg.features)?;
    if cfg.min.is_empty() || cfg.min.len() != cfg.max.len() {
        return Err(ConfigError::at(
            "max",
            "min and max need one entry per action dimension",
        ));
    }
    if cfg.min.iter().zip(&cfg.max).any(|(a, b)| a > b) {
        return Err(ConfigError::at("max", "min must not exceed max"));
    }
    let levels: Vec<usize> = if cfg.levels.is_empty() {
        vec![3; cfg.min.len()]
    } else if cfg.levels.len() != cfg.min.len() || cfg.levels.iter().any(|&l| l < 1) {
        return Err(ConfigError::at(
            "levels",
            "need one positive entry per action dimension",
        ));
    } else {
        cfg.levels.iter().map(|&l| l as usize).collect()
    };
    if cfg.c < 0.0 || cfg.c.is_nan() {
        return Err(ConfigError::at("c", "must be 0 or more"));
    }
    if !cfg.radius.is_empty() {
        if cfg.radius.len() != cfg.min.len() {
            return Err(ConfigError::at(
                "radius",
                format!(
                    "needs one entry per action dimension ({}), or none",
                    cfg.min.len()
                ),
            ));
        }
        if cfg.radius.iter().any(|r| r.is_nan() || *r < 0.0) {
            return Err(ConfigError::at("radius", "radii must be 0 or more"));
        }
    }
    if cfg.gradient_max < 0.0 || cfg.gradient_max.is_nan() {
        return Err(ConfigError::at("gradient_max", "must be 0 or more"));
    }
    let build = move |features: usize| {
        let mut params: Vec<u64> = levels.iter().map(|&l| l as u64).collect();
        params.push(features as u64 + levels.len() as u64);
        skyrs_api::checked_size(
            "levels",
            "the parameters (wires × (features + dimensions))",
            &params,
        )?;
        let mut fa = WireFitting::on_grid(features, &levels, &cfg.min, &cfg.max, cfg.c);
        if cfg.normalize {
            fa = fa.normalized(&cfg.min, &cfg.max);
        }
        if !cfg.radius.is_empty() {
            fa = fa.within_radius(&cfg.radius);
        }
        if cfg.constrain {
            fa = fa.constrained(&cfg.min, &cfg.max);
        }
        fa = fa
            .with_gradient_max(cfg.gradient_max)
            .with_accumulating_u_traces(cfg.u_trace == UTrace::Accumulating);
        Ok(FaRef::new(fa))
    };
    let module = FaModule::with_features(features, None, Box::new(build))?;
    Ok(Box::new(module))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fa::gradient_error;
    use rand::{Rng, SeedableRng};

    fn random_fa(seed: u64) -> WireFitting {
        let mut fa = WireFitting::on_grid(4, &[3, 3], &[-1.0, -0.5], &[1.0, 0.5], 0.001);
        let mut rng = rand::rngs::StdRng::seed_from_u64(seed);
        for i in 0..fa.wires {
            let s = fa.stride();
            for j in 0..fa.features {
                fa.params[i * s + j] = rng.random_range(-1.0..1.0);
            }
        }
        fa
    }

    /// The analytic gradient of the FAs `make(seed)` against finite differences at a few u.
    fn check_gradients(make: impl Fn(u64) -> WireFitting) {
        let x = [0.1, 0.4, 0.3, 0.2];
        for seed in 0..5 {
            let mut fa = make(seed);
            for u in [[0.3, 0.1], [-0.8, 0.45], [0.05, -0.2]] {
                let a = Action {
                    space: 0,
                    index: 0,
                    params: u.to_vec(),
                };
                let err = gradient_error(&mut fa, &x, &a, 1e-6);
                eprintln!("wire-fitting gradient rel. error seed {seed} u {u:?}: {err:.2e}");
                assert!(err < 1e-5, "seed {seed} u {u:?}: {err}");
            }
        }
    }

    #[test]
    fn gradient_wrt_theta_and_u_matches_finite_differences() {
        check_gradients(random_fa);
        let x = [0.1, 0.4, 0.3, 0.2];
        // A larger C makes the max-q term matter.
        let mut fa = random_fa(9);
        fa.c = 0.5;
        let a = Action {
            space: 0,
            index: 0,
            params: vec![0.2, 0.2],
        };
        assert!(gradient_error(&mut fa, &x, &a, 1e-6) < 1e-5);
    }

    #[test]
    fn max_over_u_is_the_best_wire_and_greedy_is_its_u() {
        let x = [0.1, 0.4, 0.3, 0.2];
        let mut fa = random_fa(3);
        let mut a = Action::default();
        let v = fa.greedy(&x, None, &mut a);
        let qs: Vec<f64> = (0..fa.wires).map(|i| dot(fa.theta(i), &x)).collect();
        let best = qs.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        assert_eq!(v, best);
        assert_eq!(a.params, fa.wire(a.index).to_vec());
        assert_eq!(qs[a.index], best);
        assert!((fa.value(&x, &a) - best).abs() < 1e-12);
        // Q never exceeds max_i q_i anywhere on a dense sample of the action range.
        for i in 0..=40 {
            for j in 0..=40 {
                let u = vec![-1.0 + 0.05 * i as f64, -0.5 + 0.025 * j as f64];
                let q = fa.value(
                    &x,
                    &Action {
                        space: 0,
                        index: 0,
                        params: u,
                    },
                );
                assert!(q <= best + 1e-12);
            }
        }
    }

    /// In unit coordinates a 3-wire grid over ±5 cm sits at −1, 0, 1, actions come out in metres,
    /// and Q equals that of the same wires in metres with C scaled by half² (d_i scales by
    /// 1/half², the weights' ratios do not change).
    #[test]
    fn normalized_wires_measure_distances_in_unit_coordinates() {
        let mut unit =
            WireFitting::on_grid(2, &[3], &[-0.05], &[0.05], 0.001).normalized(&[-0.05], &[0.05]);
        let mut metres = WireFitting::on_grid(2, &[3], &[-0.05], &[0.05], 0.001 * 0.05 * 0.05);
        assert_eq!(
            [unit.wire(0), unit.wire(1), unit.wire(2)],
            [[-1.0], [0.0], [1.0]]
        );
        let theta = [0.3, -0.2, 0.5, 0.5, 1.0, 0.9];
        for (i, t) in theta.chunks(2).enumerate() {
            unit.params[i * 3..i * 3 + 2].copy_from_slice(t);
            metres.params[i * 3..i * 3 + 2].copy_from_slice(t);
        }
        let x = [0.6, 0.4];
        let mut greedy = Action::default();
        unit.greedy(&x, None, &mut greedy);
        assert_eq!(
            greedy.params,
            vec![0.05],
            "wire 2 (q = 0.9·0.4 + …) in metres"
        );
        for u in [-0.05, -0.031, 0.0, 0.012, 0.049] {
            let a = Action {
                space: 0,
                index: 0,
                params: vec![u],
            };
            let (qu, qm) = (unit.value(&x, &a), metres.value(&x, &a));
            assert!((qu - qm).abs() < 1e-12, "u {u}: {qu} vs {qm}");
        }
    }

    /// The gradient w.r.t. θ and the unit-coordinate wires, against finite differences.
    #[test]
    fn normalized_gradient_matches_finite_differences() {
        check_gradients(|seed| random_fa(seed).normalized(&[-1.0, -0.5], &[1.0, 0.5]));
    }

    /// The gradient is scaled down to `gradient_max` when longer, and left alone otherwise.
    #[test]
    fn gradient_max_bounds_the_gradient_norm() {
        let x = [0.1, 0.4, 0.3, 0.2];
        let a = Action {
            space: 0,
            index: 0,
            params: vec![0.3, 0.1],
        };
        let norm = |fa: &mut WireFitting| {
            let mut g = Gradient::new(fa.num_params());
            fa.gradient(&x, &a, &mut g, 0);
            g.values.iter().map(|v| v * v).sum::<f64>().sqrt()
        };
        let free = norm(&mut random_fa(3));
        assert!(free > 0.0);
        let clipped = norm(&mut random_fa(3).with_gradient_max(free / 2.0));
        assert!(
            (clipped - free / 2.0).abs() < 1e-12 * free,
            "{clipped} vs {free}"
        );
        let loose = norm(&mut random_fa(3).with_gradient_max(2.0 * free));
        assert_eq!(loose, free);
    }

    /// Updates clamp the wires they touch to the range, and only the wires; unconstrained
    /// wires go where the update sends them.
    #[test]
    fn updates_keep_the_wires_within_the_action_range() {
        let mut fa =
            WireFitting::on_grid(2, &[2], &[-0.05], &[0.05], 0.001).constrained(&[-0.05], &[0.05]);
        let mut free = WireFitting::on_grid(2, &[2], &[-0.05], &[0.05], 0.001);
        // layout: θ_0 (2), U_0, θ_1 (2), U_1
        let delta = [10.0, -10.0, 3.0, 10.0, 10.0, -3.0];
        fa.add_scaled(1.0, &delta, 0..6);
        free.add_scaled(1.0, &delta, 0..6);
        assert_eq!(fa.params, vec![10.0, -10.0, 0.05, 10.0, 10.0, -0.05]);
        assert_eq!(free.params, vec![10.0, -10.0, 2.95, 10.0, 10.0, -2.95]);
        // A range that covers only θ_1 leaves U_0 as it is, even where it is out of range.
        fa.params[2] = 0.5;
        fa.add_scaled(1.0, &delta, 3..5);
        assert_eq!(fa.params[2], 0.5);
        fa.add_scaled(1.0, &[0.0; 6], 2..3);
        assert_eq!(fa.params[2], 0.05);
    }

    /// With a radius, an update keeps each touched U_i within its ellipse around its grid
    /// point (projected along the line to it), then within the range; computed by hand.
    #[test]
    fn updates_keep_each_wire_near_its_grid_point() {
        // Two wires at −1 and 1 (unit coordinates of ±5 cm) in 2-D: U_0 = (−1, −1), U_1 = (1, 1).
        let make = || {
            WireFitting::on_grid(1, &[2, 2], &[-0.05, -0.05], &[0.05, 0.05], 0.001)
                .normalized(&[-0.05, -0.05], &[0.05, 0.05])
                .within_radius(&[0.4, 0.2])
                .constrained(&[-0.05, -0.05], &[0.05, 0.05])
        };
        let mut fa = make();
        // layout per wire: θ (1), U (2); wire 0 is (−1, −1), wire 3 is (1, 1).
        let mut delta = vec![0.0; 12];
        // Wire 0 moved by (+0.8, +0.2): (0.8/0.4)² + (0.2/0.2)² = 5 > 1, so it is pulled back
        // to anchor + (0.8, 0.2)/√5 = (−1 + 0.357771, −1 + 0.089443).
        delta[1] = 0.8;
        delta[2] = 0.2;
        // Wire 3 moved by (−0.2, 0): (0.5)² < 1, inside: it stays at (0.8, 1).
        delta[10] = -0.2;
        fa.add_scaled(1.0, &delta, 0..12);
        let r5 = 5f64.sqrt();
        assert!((fa.wire(0)[0] - (-1.0 + 0.8 / r5)).abs() < 1e-15);
        assert!((fa.wire(0)[1] - (-1.0 + 0.2 / r5)).abs() < 1e-15);
        assert_eq!(fa.wire(3), &[0.8, 1.0]);
        // Moved outward (−0.3, 0): inside the ellipse ((0.3/0.4)² < 1) but outside the range, so
        // the range clamp still applies.
        let mut fa = make();
        let mut out = vec![0.0; 12];
        out[1] = -0.3;
        fa.add_scaled(1.0, &out, 0..12);
        assert_eq!(fa.wire(0), &[-1.0, -1.0]);
        // A zero radius pins its component; the other still moves within its radius.
        let mut pinned = WireFitting::on_grid(1, &[2, 2], &[-1.0, -1.0], &[1.0, 1.0], 0.001)
            .within_radius(&[0.0, 0.5]);
        let mut moved = vec![0.0; 12];
        moved[1] = 0.3;
        moved[2] = 0.3;
        pinned.add_scaled(1.0, &moved, 0..12);
        assert_eq!(pinned.wire(0), &[-1.0, -0.7]);
    }

    #[test]
    fn initial_wires_form_a_grid() {
        let fa = WireFitting::on_grid(1, &[3, 3], &[-1.0, 0.0], &[1.0, 2.0], 0.001);
        assert_eq!(fa.wires, 9);
        assert_eq!(fa.wire(0), &[-1.0, 0.0]);
        assert_eq!(fa.wire(4), &[0.0, 1.0]);
        assert_eq!(fa.wire(8), &[1.0, 2.0]);
    }
}
