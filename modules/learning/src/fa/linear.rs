//! LFA-NGnet (paper III-A): Q(x, u) = θ_uᵀ φ(x) for a discrete action set, θ = 0 initially.
//! ∇θ Q(x, u) = (δ_1u φᵀ, …, δ_|U|u φᵀ)ᵀ: the block of action u is φ(x), the rest is zero.
//! θ is laid out as (θ_1ᵀ, …, θ_|U|ᵀ).

use crate::fa::{
    ActionValue, Alternative, FaModule, FaPort, FaRef, Gradient, configured_features,
    is_selectable, push_alternatives, selection_probabilities,
};
use skyrs_api::{Action, BuildArgs, ConfigError, Module, ModuleConfig, ModuleRng, ModuleSpec};
use skyrs_modules_core::select::boltzmann;
use std::ops::Range;

#[derive(Clone, Debug)]
pub struct LinearFa {
    pub features: usize,
    pub actions: usize,
    pub theta: Vec<f64>,
    /// Scratch for selection over the selectable actions (no allocation per step).
    values: Vec<f64>,
    indices: Vec<usize>,
}

impl LinearFa {
    pub fn new(features: usize, actions: usize, init: f64) -> Self {
        Self {
            features,
            actions,
            theta: vec![init; features * actions],
            values: Vec::with_capacity(actions),
            indices: Vec::with_capacity(actions),
        }
    }

    fn q(&self, x: &[f64], u: usize) -> f64 {
        let k = self.features;
        dot(&self.theta[u * k..(u + 1) * k], x)
    }

    /// Q(x, u) of every selectable action into the scratch buffers.
    fn fill(&mut self, x: &[f64], sel: Option<&[i64]>) {
        self.values.clear();
        self.indices.clear();
        for u in 0..self.actions {
            if is_selectable(sel, u) {
                let q = self.q(x, u);
                self.values.push(q);
                self.indices.push(u);
            }
        }
        if self.indices.is_empty() {
            // An empty selectable set is a task bug; acting on everything is safer than failing.
            for u in 0..self.actions {
                let q = self.q(x, u);
                self.values.push(q);
                self.indices.push(u);
            }
        }
    }
}

/// aᵀb with four independent partial sums (a single running sum is bound by the latency of one
/// addition per element; this is ~4× faster for |K| = 405 and still deterministic).
pub(crate) fn dot(a: &[f64], b: &[f64]) -> f64 {
    let n = a.len().min(b.len());
    let (a, b) = (&a[..n], &b[..n]);
    let mut acc = [0.0f64; 4];
    let (ca, cb) = (a.chunks_exact(4), b.chunks_exact(4));
    let (ra, rb) = (ca.remainder(), cb.remainder());
    for (x, y) in ca.zip(cb) {
        for i in 0..4 {
            acc[i] += x[i] * y[i];
        }
    }
    let mut tail = 0.0;
    for (x, y) in ra.iter().zip(rb) {
        tail += x * y;
    }
    (acc[0] + acc[1]) + (acc[2] + acc[3]) + tail
}

pub(crate) fn set_discrete(out: &mut Action, index: usize) {
    out.space = 0;
    out.index = index;
    out.params.clear();
}

impl ActionValue for LinearFa {
    fn num_params(&self) -> usize {
        self.theta.len()
    }
    fn feature_len(&self) -> usize {
        self.features
    }
    fn size_weight(&self) -> f64 {
        self.actions as f64
    }
    fn discrete_actions(&self) -> Option<usize> {
        Some(self.actions)
    }
    fn value(&mut self, x: &[f64], u: &Action) -> f64 {
        self.q(x, u.index.min(self.actions - 1))
    }
    fn greedy(&mut self, x: &[f64], sel: Option<&[i64]>, out: &mut Action) -> f64 {
        self.fill(x, sel);
        let mut best = 0;
        for i in 1..self.values.len() {
            if self.values[i] > self.values[best] {
                best = i;
            }
        }
        set_discrete(out, self.indices[best]);
        self.values[best]
    }
    fn select(
        &mut self,
        x: &[f64],
        sel: Option<&[i64]>,
        tau: f64,
        rng: &mut ModuleRng,
        out: &mut Action,
    ) -> f64 {
        self.fill(x, sel);
        let i = boltzmann(rng, &self.values, None, tau);
        set_discrete(out, self.indices[i]);
        self.values[i]
    }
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
        let probs = selection_probabilities(&self.values, None, tau);
        push_alternatives(
            why,
            0,
            self.indices.iter().copied(),
            &self.values,
            &probs,
            0,
        );
        v
    }
    fn gradient(&mut self, x: &[f64], u: &Action, grad: &mut Gradient, offset: usize) -> f64 {
        let k = self.features;
        let u = u.index.min(self.actions - 1);
        grad.block(offset + u * k..offset + (u + 1) * k)
            .copy_from_slice(&x[..k]);
        self.q(x, u)
    }
    fn add_scaled(&mut self, scale: f64, delta: &[f64], range: Range<usize>) {
        for (t, d) in self.theta[range.clone()].iter_mut().zip(&delta[range]) {
            *t += scale * d;
        }
    }
    fn params(&self) -> Vec<f64> {
        self.theta.clone()
    }
    fn set_params(&mut self, params: &[f64]) -> Result<(), String> {
        if params.len() != self.theta.len() {
            return Err(format!(
                "{} parameters given, the FA has {}",
                params.len(),
                self.theta.len()
            ));
        }
        self.theta.copy_from_slice(params);
        Ok(())
    }
}

/// LinearFA's configuration.
#[derive(skyrs_api::ModuleConfig, serde::Deserialize)]
struct Cfg {
    /// length of φ(x) (e.g. the NGnet's number of Gaussians); left out: as many as the basis makes that the connected learner reads (the size check fixes it before the run, and refuses the agent if nothing does)
    features: Option<i64>,
    /// number of discrete actions |U|
    actions: i64,
    /// initial value of every θ entry
    #[config(default = 0.0)]
    init: f64,
}

pub fn spec() -> ModuleSpec {
    ModuleSpec::declare::<FaPort, Cfg>(
        "LinearFA",
        "LFA over a discrete action set (paper III-A): Q(x,u) = θ_uᵀφ(x), θ = init (0). Greedy: argmax over the selectable actions (P(x) read as action indices); exploration: Boltzmann. Share it through `fa`. Without `features` it takes the length of φ(x) from the basis its learner reads.",
    )
}

pub fn build(args: &BuildArgs) -> Result<Box<dyn Module>, ConfigError> {
    let cfg = Cfg::from_config(args.config)?;
    let features = configured_features(cfg.features)?;
    if cfg.actions < 1 {
        return Err(ConfigError::at("actions", "must be at least 1"));
    }
    let (actions, init) = (cfg.actions as usize, cfg.init);
    let build = move |features: usize| {
        skyrs_api::checked_size(
            "features",
            "the parameters (features × actions)",
            &[features as u64, actions as u64],
        )?;
        Ok(FaRef::new(LinearFa::new(features, actions, init)))
    };
    let module = FaModule::with_features(features, Some(actions), Box::new(build))?;
    Ok(Box::new(module))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fa::gradient_error;

    #[test]
    fn gradient_matches_finite_differences() {
        let mut fa = LinearFa::new(3, 2, 0.0);
        fa.theta = vec![0.3, -0.2, 0.5, 1.0, 0.1, -0.7];
        let x = [0.2, 0.5, 0.3];
        for u in 0..2 {
            let err = gradient_error(&mut fa, &x, &Action::discrete(0, u), 1e-6);
            eprintln!("LFA gradient rel. error u={u}: {err:.2e}");
            assert!(err < 1e-5, "u={u}: {err}");
        }
    }

    #[test]
    fn greedy_respects_the_selectable_set() {
        let mut fa = LinearFa::new(1, 3, 0.0);
        fa.theta = vec![1.0, 3.0, 2.0];
        let mut a = Action::default();
        assert_eq!(fa.greedy(&[1.0], None, &mut a), 3.0);
        assert_eq!(a.index, 1);
        assert_eq!(fa.greedy(&[1.0], Some(&[0, 2]), &mut a), 2.0);
        assert_eq!(a.index, 2);
    }
}
