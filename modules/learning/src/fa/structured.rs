//! The structured FA (paper eqs. 7–10): Q(x, (p, u_p)) = Q_p(x, u_p) over the direct sum of
//! sub-action spaces U_p, each with its own sub-FA (LFA for a discrete set, wire-fitting for a
//! continuous one).
//!
//! - θ = (θ_1ᵀ, …, θ_|P|ᵀ)ᵀ; the gradient (8) is ∇θ_p Q_p in block p, zero elsewhere.
//! - Greedy (9): û_p = argmax Q_p(x, ·) for each p ∈ P(x), then the best of those.
//! - Exploration, two stages: each p ∈ P(x) proposes û_p by its own exploration (Boltzmann,
//!   WF-Boltzmann), then p is drawn by the weighted Boltzmann (10),
//!   π(û_p|x) ∝ w_p exp(Q_p(x, û_p)/τ), with w_p = |U_p| or the number of wires (or given).
//!
//! P(x) arrives with every query (the learner reads it from the task's `selectable` port); an
//! action's `space` is p.

use crate::fa::{
    ActionValue, Alternative, FaRef, Gradient, is_selectable, selection_probabilities,
};
use skyrs_api::{
    Action, BuildArgs, ConfigError, Context, Module, ModuleConfig, ModuleError, ModuleRng,
    ModuleSpec, PortContext, PortShape, Ports, Value,
};
use skyrs_modules_core::select::boltzmann;
use std::ops::Range;

pub struct StructuredFa {
    subs: Vec<FaRef>,
    offsets: Vec<usize>,
    sizes: Vec<usize>,
    pub weights: Vec<f64>,
    features: usize,
    candidates: Vec<Action>,
    values: Vec<f64>,
    picked_weights: Vec<f64>,
    spaces: Vec<usize>,
}

impl StructuredFa {
    /// Sub-FA p serves sub-space p. `weights`: w_p of (10); `None`: each sub-FA's size weight.
    pub fn new(subs: Vec<FaRef>, weights: Option<Vec<f64>>) -> Result<Self, String> {
        if subs.is_empty() {
            return Err("the structured FA needs at least one sub-FA".into());
        }
        let mut offsets = Vec::new();
        let mut sizes = Vec::new();
        let mut auto = Vec::new();
        let mut features = None;
        let mut total = 0;
        for (p, s) in subs.iter().enumerate() {
            let fa = s.lock();
            offsets.push(total);
            sizes.push(fa.num_params());
            total += fa.num_params();
            auto.push(fa.size_weight());
            match features {
                None => features = Some(fa.feature_len()),
                Some(f) if f != fa.feature_len() => {
                    return Err(format!(
                        "sub-FA {p} expects {} features, sub-FA 0 expects {f}",
                        fa.feature_len()
                    ));
                }
                _ => {}
            }
        }
        let weights = match weights {
            Some(w) if w.len() != subs.len() => {
                return Err(format!(
                    "{} weights given for {} sub-spaces",
                    w.len(),
                    subs.len()
                ));
            }
            Some(w) if w.iter().any(|w| *w <= 0.0 || w.is_nan()) => {
                return Err("weights must be positive".into());
            }
            Some(w) => w,
            None => auto,
        };
        let n = subs.len();
        Ok(Self {
            subs,
            offsets,
            sizes,
            weights,
            features: features.unwrap_or(0),
            candidates: vec![Action::default(); n],
            values: Vec::with_capacity(n),
            picked_weights: Vec::with_capacity(n),
            spaces: Vec::with_capacity(n),
        })
    }

    fn space_of(&self, u: &Action) -> usize {
        u.space.min(self.subs.len() - 1)
    }

    /// The selectable sub-spaces into `spaces` (all if P(x) is empty or selects nothing known).
    fn fill_spaces(&mut self, sel: Option<&[i64]>) {
        self.spaces.clear();
        self.spaces
            .extend((0..self.subs.len()).filter(|&p| is_selectable(sel, p)));
        if self.spaces.is_empty() {
            self.spaces.extend(0..self.subs.len());
        }
    }

    /// The two-stage draw of (10); with `why`, also what it chose among (the same draws).
    fn draw(
        &mut self,
        x: &[f64],
        sel: Option<&[i64]>,
        tau: f64,
        rng: &mut ModuleRng,
        out: &mut Action,
        mut why: Option<&mut Vec<Alternative>>,
    ) -> f64 {
        self.fill_spaces(sel);
        self.values.clear();
        self.picked_weights.clear();
        let mut inner = Vec::new();
        for &p in &self.spaces {
            let mut sub = self.subs[p].lock();
            let v = match why.as_deref_mut() {
                Some(why) => {
                    let v = sub.select_explained(
                        x,
                        None,
                        tau,
                        rng,
                        &mut self.candidates[p],
                        &mut inner,
                    );
                    why.extend(inner.drain(..).map(|a| Alternative {
                        space: p,
                        stage: 1,
                        ..a
                    }));
                    v
                }
                None => sub.select(x, None, tau, rng, &mut self.candidates[p]),
            };
            self.values.push(v);
            self.picked_weights.push(self.weights[p]);
        }
        let i = boltzmann(rng, &self.values, Some(&self.picked_weights), tau);
        if let Some(why) = why {
            let probs = selection_probabilities(&self.values, Some(&self.picked_weights), tau);
            for (k, &p) in self.spaces.iter().enumerate() {
                why.push(Alternative {
                    space: p,
                    index: self.candidates[p].index,
                    value: self.values[k],
                    prob: probs[k],
                    stage: 0,
                });
            }
        }
        let p = self.spaces[i];
        out.clone_from(&self.candidates[p]);
        out.space = p;
        self.values[i]
    }
}

impl ActionValue for StructuredFa {
    fn num_params(&self) -> usize {
        self.offsets.last().unwrap() + self.sizes.last().unwrap()
    }
    fn feature_len(&self) -> usize {
        self.features
    }
    fn size_weight(&self) -> f64 {
        self.weights.iter().sum()
    }
    fn value(&mut self, x: &[f64], u: &Action) -> f64 {
        let p = self.space_of(u);
        self.subs[p].lock().value(x, u)
    }
    fn greedy(&mut self, x: &[f64], sel: Option<&[i64]>, out: &mut Action) -> f64 {
        self.fill_spaces(sel);
        let mut best: Option<(usize, f64)> = None;
        for &p in &self.spaces {
            let v = self.subs[p].lock().greedy(x, None, &mut self.candidates[p]);
            if best.is_none_or(|(_, b)| v > b) {
                best = Some((p, v));
            }
        }
        let (p, v) = best.expect("at least one sub-space");
        out.clone_from(&self.candidates[p]);
        out.space = p;
        v
    }
    fn select(
        &mut self,
        x: &[f64],
        sel: Option<&[i64]>,
        tau: f64,
        rng: &mut ModuleRng,
        out: &mut Action,
    ) -> f64 {
        self.draw(x, sel, tau, rng, out, None)
    }
    /// Stage 1: each selectable sub-space's own alternatives (stage 1 entries, its draw's
    /// probabilities); stage 0: the candidates they proposed, with the probabilities of (10).
    fn select_explained(
        &mut self,
        x: &[f64],
        sel: Option<&[i64]>,
        tau: f64,
        rng: &mut ModuleRng,
        out: &mut Action,
        why: &mut Vec<Alternative>,
    ) -> f64 {
        why.clear();
        self.draw(x, sel, tau, rng, out, Some(why))
    }
    fn gradient(&mut self, x: &[f64], u: &Action, grad: &mut Gradient, offset: usize) -> f64 {
        let p = self.space_of(u);
        self.subs[p]
            .lock()
            .gradient(x, u, grad, offset + self.offsets[p])
    }
    fn add_scaled(&mut self, scale: f64, delta: &[f64], range: Range<usize>) {
        for p in 0..self.subs.len() {
            let (lo, n) = (self.offsets[p], self.sizes[p]);
            let start = range.start.max(lo);
            let end = range.end.min(lo + n);
            if start < end {
                self.subs[p]
                    .lock()
                    .add_scaled(scale, &delta[lo..lo + n], start - lo..end - lo);
            }
        }
    }
    fn params(&self) -> Vec<f64> {
        self.subs.iter().flat_map(|s| s.lock().params()).collect()
    }
    fn set_params(&mut self, params: &[f64]) -> Result<(), String> {
        if params.len() != self.num_params() {
            return Err(format!(
                "{} parameters given, the FA has {}",
                params.len(),
                self.num_params()
            ));
        }
        for p in 0..self.subs.len() {
            let (lo, n) = (self.offsets[p], self.sizes[p]);
            self.subs[p].lock().set_params(&params[lo..lo + n])?;
        }
        Ok(())
    }
}

/// StructuredFA's ports.
#[derive(Ports)]
enum Port {
    /// handle to this function approximator (connect to a learner's `fa`)
    #[port(fn_out, Unit -> FaRef::port_type())]
    Fa,
    /// the sub-FAs, one link each, in connection order: link p serves sub-action space p (connect each sub-FA's `fa`)
    #[port(fn_in, Unit -> FaRef::port_type(), required, many)]
    Sub,
}

/// StructuredFA's configuration.
#[derive(skyrs_api::ModuleConfig, serde::Deserialize)]
struct Cfg {
    /// w_p of eq. 10 per sub-space (empty: |U_p| for discrete sub-FAs, the number of wires for wire-fitting)
    #[config(default = vec![])]
    weights: Vec<f64>,
}

pub fn spec() -> ModuleSpec {
    ModuleSpec::declare::<Port, Cfg>(
        "StructuredFA",
        "Structured FA (paper eqs. 7–10) over sub-action spaces U_p, p = 0.. (the links of `sub`, in connection order): Q(x,(p,u_p)) = Q_p(x,u_p); greedy by (9) over P(x) (the learner's `selectable`); two-stage exploration: each sub-FA proposes, then the weighted Boltzmann (10). Actions carry `space` = p.",
    )
}

pub fn build(args: &BuildArgs) -> Result<Box<dyn Module>, ConfigError> {
    let cfg = Cfg::from_config(args.config)?;
    Ok(Box::new(StructuredModule {
        weights: (!cfg.weights.is_empty()).then_some(cfg.weights),
        handle: None,
    }))
}

pub struct StructuredModule {
    weights: Option<Vec<f64>>,
    handle: Option<FaRef>,
}

impl Module for StructuredModule {
    /// Every sub-FA reads the same features, and so does the structured FA.
    fn shapes(&self) -> Vec<PortShape> {
        vec![
            PortShape::of(Port::Sub).var("features", "features"),
            PortShape::of(Port::Fa).var("features", "features"),
        ]
    }

    fn start(&mut self, ctx: &mut dyn Context) -> Result<(), ModuleError> {
        let subs = (0..ctx.links(Port::Sub))
            .map(|p| FaRef::fetch_at(ctx, Port::Sub, p))
            .collect::<Result<Vec<_>, _>>()?;
        let fa = StructuredFa::new(subs, self.weights.take()).map_err(ModuleError::new)?;
        self.handle = Some(FaRef::new(fa));
        Ok(())
    }

    fn call(&mut self, port: usize, _: &Value, _: &mut dyn Context) -> Result<Value, ModuleError> {
        match Port::of(port)? {
            Port::Fa => {
                self.handle.as_ref().map(FaRef::to_value).ok_or_else(|| {
                    ModuleError::new("the structured FA is called before it started")
                })
            }
            other => Err(other.unhandled()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fa::gradient_error;
    use crate::fa::linear::LinearFa;
    use crate::fa::wire_fitting::WireFitting;
    use skyrs_modules_core::select::boltzmann_probabilities;

    /// The paper's layout: chst (2 actions), dwnft (1 action), sf (3×3 wires).
    pub(crate) fn paper_fa(features: usize) -> StructuredFa {
        let subs = vec![
            FaRef::new(LinearFa::new(features, 2, 0.0)),
            FaRef::new(LinearFa::new(features, 1, 0.0)),
            FaRef::new(WireFitting::on_grid(
                features,
                &[3, 3],
                &[-0.1, -0.1],
                &[0.1, 0.1],
                0.001,
            )),
        ];
        StructuredFa::new(subs, None).unwrap()
    }

    fn randomize(fa: &mut StructuredFa, seed: u64) {
        use rand::{Rng, SeedableRng};
        let mut rng = rand::rngs::StdRng::seed_from_u64(seed);
        let n = fa.num_params();
        let delta: Vec<f64> = (0..n).map(|_| rng.random_range(-1.0..1.0)).collect();
        // Perturb θ everywhere; wires (U) move a little too, which the gradient must follow.
        fa.add_scaled(0.5, &delta, 0..n);
    }

    #[test]
    fn block_gradient_matches_finite_differences() {
        let mut fa = paper_fa(4);
        randomize(&mut fa, 1);
        let x = [0.1, 0.2, 0.3, 0.4];
        for u in [
            Action::discrete(0, 1),
            Action::discrete(1, 0),
            Action {
                space: 2,
                index: 0,
                params: vec![0.03, -0.04],
            },
        ] {
            let err = gradient_error(&mut fa, &x, &u, 1e-6);
            eprintln!("structured gradient rel. error {u:?}: {err:.2e}");
            assert!(err < 1e-5, "{u:?}: {err}");
            let mut g = Gradient::new(fa.num_params());
            fa.gradient(&x, &u, &mut g, 0);
            let (lo, n) = (fa.offsets[u.space], fa.sizes[u.space]);
            assert!(
                g.values
                    .iter()
                    .enumerate()
                    .all(|(i, v)| (lo..lo + n).contains(&i) || *v == 0.0)
            );
        }
    }

    #[test]
    fn weights_follow_the_action_set_sizes() {
        let fa = paper_fa(4);
        assert_eq!(fa.weights, vec![2.0, 1.0, 9.0]);
        assert_eq!(fa.num_params(), 4 * 2 + 4 + 9 * (4 + 2));
    }

    /// With all Q equal (θ = 0), (10) draws sub-space p with probability w_p / Σ w.
    #[test]
    fn equal_values_give_probabilities_proportional_to_weights() {
        let mut fa = paper_fa(4);
        let x = [0.25; 4];
        let sel = [1i64, 2];
        let mut rng = skyrs_api::rng_from_seed(5);
        let mut counts = [0usize; 3];
        let mut a = Action::default();
        let n = 40_000;
        for _ in 0..n {
            fa.select(&x, Some(&sel), 0.7, &mut rng, &mut a);
            counts[a.space] += 1;
        }
        assert_eq!(counts[0], 0, "chst is not selectable");
        let p_sf = counts[2] as f64 / n as f64;
        assert!((p_sf - 0.9).abs() < 0.01, "{p_sf}");
        // and the probabilities themselves, exactly:
        let p = boltzmann_probabilities(&[0.0, 0.0], Some(&[1.0, 9.0]), 0.7);
        assert!((p[0] - 0.1).abs() < 1e-15 && (p[1] - 0.9).abs() < 1e-15);
    }

    #[test]
    fn greedy_is_the_best_selectable_sub_action() {
        let mut fa = paper_fa(1);
        // chst: q = (0.5, 0.9); dwnft: 0.2; sf: wire 4 gets 0.7
        let n = fa.num_params();
        let mut theta = vec![0.0; n];
        theta[0] = 0.5;
        theta[1] = 0.9;
        theta[2] = 0.2;
        let wf0 = 3;
        theta[wf0 + 4 * 3] = 0.7;
        fa.add_scaled(1.0, &theta, 0..3);
        fa.add_scaled(1.0, &theta, wf0 + 12..wf0 + 13);
        let mut a = Action::default();
        assert_eq!(fa.greedy(&[1.0], None, &mut a), 0.9);
        assert_eq!((a.space, a.index), (0, 1));
        assert_eq!(fa.greedy(&[1.0], Some(&[1, 2]), &mut a), 0.7);
        assert_eq!((a.space, a.index), (2, 4));
        assert_eq!(a.params, vec![0.0, 0.0]);
    }
}
