//! Peng's Q(λ) (paper eqs. 1a–1d) for any FA implementing [`ActionValue`]:
//!
//! e  = R + γ V(x') − V(x),            (1a)   V(x) = max_u Q(x, u) over P(x)
//! e' = R + γ V(x') − Q(x, u),          (1b)
//! θ ← θ + α e Tr + α e' ∇θQ(x, u),    (1c)
//! Tr ← γλ (Tr ⊕ ∇θQ(x, u)).           (1d)
//!
//! All of V(x'), V(x), Q(x, u) and ∇θQ(x, u) are taken at θ before the update. Traces:
//! - accumulating: Tr ⊕ ∇ = Tr + ∇, as printed in (1d);
//! - replacing (the paper's choice, after Singh & Sutton \[23\]): for every component with
//!   ∇_i ≠ 0, (Tr ⊕ ∇)_i = sign(∇_i)·max(|Tr_i|, |∇_i|); other components keep Tr_i. With a table
//!   (∇ an indicator) this is \[23\]'s "set the trace to 1"; with nonnegative features (NGnet, whose
//!   φ sums to 1) it is max(Tr_i, φ_i), so a trace never exceeds the largest activation it had,
//!   however often a state recurs — which is what makes replacing traces stable. Blocks the
//!   FA marks as accumulating ([`Gradient::accumulating`], e.g. wire-fitting's U_i) are
//!   accumulated even then.
//!
//! λ = 0 gives Q(0): the trace stays zero and (1c) is one-step Q-learning (e' ∇Q).
//! A terminal transition uses V(x') = 0; see [`QLambda`] for the task protocol.

use crate::fa::{ActionValue, Alternative, FaRef, Gradient, check_len};
use skyrs_api::{
    Action, BuildArgs, ConfigError, Context, Module, ModuleConfig, ModuleError, ModuleRng,
    ModuleSpec, PortContext, PortShape, Ports, RngState, Schedule, Value, expect, rng_from_seed,
};
use skyrs_modules_core::learner::{EpisodeEvent, EpisodePort, PendingTransition, Transition};

#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Deserialize, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum TraceKind {
    Replacing,
    Accumulating,
}

/// The TD errors of one update.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TdErrors {
    /// e of (1a).
    pub e: f64,
    /// e' of (1b).
    pub e_prime: f64,
}

/// Peng's Q(λ) without ports: the trace and scratch buffers, sized to the FA.
#[derive(Clone, Debug)]
pub struct PengQ {
    pub gamma: f64,
    pub lambda: f64,
    pub trace_kind: TraceKind,
    /// The trace is Tr = scale · t: the decay (1d) multiplies `scale` only, so a step touches
    /// θ-sized data once (the e·Tr term) besides the gradient's blocks.
    t: Vec<f64>,
    scale: f64,
    /// Whether the trace may be nonzero (skips θ-sized work for Q(0) and after a clear).
    trace_live: bool,
    grad: Gradient,
    scratch: Action,
}

impl PengQ {
    pub fn new(num_params: usize, gamma: f64, lambda: f64, trace_kind: TraceKind) -> Self {
        Self {
            gamma,
            lambda,
            trace_kind,
            t: vec![0.0; num_params],
            scale: 1.0,
            trace_live: false,
            grad: Gradient::new(num_params),
            scratch: Action::default(),
        }
    }

    pub fn clear_traces(&mut self) {
        if self.trace_live {
            self.t.fill(0.0);
            self.trace_live = false;
        }
        self.scale = 1.0;
    }

    /// The eligibility trace Tr.
    pub fn trace(&self) -> Vec<f64> {
        self.t.iter().map(|t| t * self.scale).collect()
    }

    /// Sets the trace (checkpoints, tests).
    pub fn set_trace(&mut self, trace: &[f64]) {
        self.t = trace.to_vec();
        self.scale = 1.0;
        self.trace_live = trace.iter().any(|t| *t != 0.0);
    }

    /// V(x) = max_u Q(x, u) over `sel`.
    pub fn max_value(&mut self, fa: &mut dyn ActionValue, x: &[f64], sel: Option<&[i64]>) -> f64 {
        fa.greedy(x, sel, &mut self.scratch)
    }

    /// One update (1a)–(1d) for (x, u, R, x'), where `v_next` = V(x') (0 if x' is terminal),
    /// computed by the caller at the current θ.
    #[allow(clippy::too_many_arguments)] // the inputs of (1a)–(1d), named as in the paper
    pub fn update(
        &mut self,
        fa: &mut dyn ActionValue,
        x: &[f64],
        sel: Option<&[i64]>,
        u: &Action,
        reward: f64,
        v_next: f64,
        alpha: f64,
    ) -> TdErrors {
        let n = fa.num_params();
        if self.t.len() != n {
            self.t = vec![0.0; n];
            self.scale = 1.0;
            self.trace_live = false;
        }
        let target = reward + self.gamma * v_next;
        let v_x = fa.greedy(x, sel, &mut self.scratch);
        self.grad.reset(n);
        let q_xu = fa.gradient(x, u, &mut self.grad, 0);
        let e = target - v_x;
        let e_prime = target - q_xu;
        // (1c): the trace term over all of θ, then the gradient term over its blocks.
        if self.trace_live && e != 0.0 {
            fa.add_scaled(alpha * e * self.scale, &self.t, 0..n);
        }
        for r in &self.grad.ranges {
            fa.add_scaled(alpha * e_prime, &self.grad.values, r.clone());
        }
        // (1d)
        let decay = self.gamma * self.lambda;
        if decay == 0.0 {
            self.clear_traces();
        } else {
            let (scale, inv) = (self.scale, 1.0 / self.scale);
            for (r, &accumulating) in self.grad.ranges.iter().zip(&self.grad.accumulating) {
                let (tr, g) = (&mut self.t[r.clone()], &self.grad.values[r.clone()]);
                match self.trace_kind {
                    TraceKind::Replacing if !accumulating => {
                        tr.iter_mut().zip(g).for_each(|(t, g)| {
                            if *g != 0.0 {
                                *t = g.signum() * (*t * scale).abs().max(g.abs()) * inv;
                            }
                        })
                    }
                    _ => tr.iter_mut().zip(g).for_each(|(t, g)| *t += g * inv),
                }
            }
            self.scale *= decay;
            if self.scale < 1e-100 {
                // Fold the scale back in; components below 1e-100 are flushed to zero, or they
                // would become subnormal numbers, which make every later pass many times slower.
                let s = self.scale;
                self.t.iter_mut().for_each(|t| {
                    *t *= s;
                    if t.abs() < 1e-100 {
                        *t = 0.0;
                    }
                });
                self.scale = 1.0;
            }
            self.trace_live = true;
        }
        TdErrors { e, e_prime }
    }
}

/// The JSON object a learner's `decision` signal carries.
pub(crate) fn decision_record(
    state: &Value,
    action: &Action,
    value: f64,
    tau: Option<f64>,
    alternatives: &[Alternative],
) -> Value {
    let record = serde_json::json!({
        "state": state.as_vector().unwrap_or(&[]),
        "action": { "space": action.space, "index": action.index, "params": action.params },
        "value": value,
        "tau": tau,
        "alternatives": alternatives,
    });
    Value::Text(record.to_string())
}

/// Reads the learner's `episode` input (0 if unconnected).
pub(crate) fn episode_of<P: Ports + From<LearnerPort>>(ctx: &dyn Context) -> u64 {
    ctx.get(P::from(LearnerPort::Episode))
        .and_then(Value::as_int)
        .map_or(0, |e| e.max(0) as u64)
}

/// A learner's view of a state: φ(x) (through the `features` function, or x itself) and P(x).
#[derive(Clone, Debug, Default)]
pub(crate) struct Observed {
    pub x: Vec<f64>,
    pub sel: Vec<i64>,
    pub has_sel: bool,
}

impl Observed {
    pub fn sel(&self) -> Option<&[i64]> {
        self.has_sel.then_some(&self.sel[..])
    }

    /// Fills from the raw state `value` (which arrived on the learner's `state`), calling its
    /// function input `features` if connected and reading its input `selectable`.
    pub fn observe<P: Ports>(
        &mut self,
        value: &Value,
        ctx: &mut dyn Context,
        features: P,
        selectable: P,
    ) -> Result<(), ModuleError> {
        let raw: &[f64] = expect(LearnerPort::State, value)?;
        if ctx.is_linked(features) {
            match ctx.invoke(features, value)? {
                Value::Vector(phi) => self.x = phi,
                other => return Err(features.bad_value(&other)),
            }
        } else {
            self.x.clear();
            self.x.extend_from_slice(raw);
        }
        self.sel.clear();
        self.has_sel = false;
        if let Some(s) = ctx.get(selectable).and_then(Value::as_int_list) {
            self.sel.extend_from_slice(s);
            self.has_sel = true;
        }
        Ok(())
    }
}

/// The ports every learner on an FA has (`QLambda`, `CohenHRL`) besides the episode slots
/// ([`EpisodePort`], flattened beside these): the state, P(x), the basis and the schedules'
/// episode number.
#[derive(Ports)]
pub(crate) enum LearnerPort {
    /// a decision is needed: learn from the pending transition (bootstrapping from this state), then choose and emit the next action
    #[port(slot, Vector, required)]
    State,
    /// episode number N_eps for the schedules (default 0)
    #[port(input, Int)]
    Episode,
    /// P(x): selectable sub-spaces (structured FA) or actions (discrete FA) of the current state; unconnected: all
    #[port(input, IntList)]
    Selectable,
    /// maps the task's state to the FA's features (e.g. NGnet.features); unconnected: the state is the feature vector
    #[port(fn_in, Vector -> Vector)]
    Features,
}

/// QLambda's ports.
#[derive(Ports)]
enum Port {
    #[port(flatten)]
    Episode(EpisodePort),
    #[port(flatten)]
    Learner(LearnerPort),
    /// the function approximator to learn (an FA module's `fa`)
    #[port(fn_in, Unit -> FaRef::port_type(), required)]
    Fa,
    /// the chosen action
    #[port(signal, Action, name = "action")]
    ActionSignal,
    /// the last chosen action
    #[port(out, Action)]
    Action,
    /// e' of the last update (eq. 1b)
    #[port(out, Real)]
    TdError,
    /// per decision, a JSON object: the raw state, the chosen action, its value, τ and the alternatives chosen among (value and probability of each); emitted only when connected
    #[port(signal, Text)]
    Decision,
}

pub fn spec() -> ModuleSpec {
    ModuleSpec::declare::<Port, Cfg>(
        "QLambda",
        "Peng's Q(λ) (paper eqs. 1a–1d) on any FA module (LinearFA, WireFitting, StructuredFA): replacing or accumulating traces, λ = 0 gives Q(0); exploration by the FA's own selection at temperature τ. α and τ follow schedules over `episode`.",
    )
}

/// The configuration of a Peng's Q(λ) learner, declared once for `QLambda` and both layers of
/// `CohenHRL`.
#[derive(skyrs_api::ModuleConfig, serde::Deserialize)]
pub(crate) struct Cfg {
    /// discount factor γ
    #[config(default = 0.95)]
    pub gamma: f64,
    /// trace decay λ (0: Q(0))
    #[config(default = 0.9)]
    pub lambda: f64,
    /// step size α = max(min, init·exp(−decay·N_eps))
    #[config(ty = Block, default = Schedule::decaying(0.3, 0.002, 0.05).to_config())]
    pub alpha: Schedule,
    /// temperature τ = max(min, init·exp(−decay·N_eps))
    #[config(ty = Block, default = Schedule::decaying(1.0, 0.002, 0.0).to_config())]
    pub tau: Schedule,
    /// eligibility trace: "replacing" (elementwise sign(∇)·max(|Tr|, |∇|)) or "accumulating"
    #[config(ty = Str, default = "replacing")]
    pub trace: TraceKind,
}

impl Cfg {
    pub fn check(&self) -> Result<(), ConfigError> {
        if !(0.0..=1.0).contains(&self.gamma) {
            return Err(ConfigError::at("gamma", "must be in [0, 1]"));
        }
        if !(0.0..=1.0).contains(&self.lambda) {
            return Err(ConfigError::at("lambda", "must be in [0, 1]"));
        }
        Ok(())
    }
}

pub fn build(args: &BuildArgs) -> Result<Box<dyn Module>, ConfigError> {
    let cfg = Cfg::from_config(args.config)?;
    cfg.check()?;
    Ok(Box::new(QLambda {
        peng: PengQ::new(0, cfg.gamma, cfg.lambda, cfg.trace),
        alpha: cfg.alpha,
        tau: cfg.tau,
        rng: rng_from_seed(args.seed),
        fa: None,
        pending: PendingTransition::default(),
        next: Observed::default(),
        episode: 0,
        alternatives: Vec::new(),
    }))
}

/// The module: drives [`PengQ`] by the task protocol, whose bookkeeping is
/// [`PendingTransition`]'s.
///
/// On `state(x')`: if a transition (x, u) is pending, update with V(x') over P(x'); then choose
/// u' at x' (greedy under `--greedy`, else the FA's exploration at τ), emit it and keep (x', u')
/// pending. On `end_of_episode(true)`: update the pending transition with V(x') = 0. On
/// `end_of_episode(false)` (time limit): drop it — its last state was already learned from, and
/// the action answering it is ignored by the task.
pub struct QLambda {
    peng: PengQ,
    alpha: Schedule,
    tau: Schedule,
    rng: ModuleRng,
    fa: Option<FaRef>,
    /// φ(x) and P(x) of the pending state, the action chosen there and the reward since.
    pending: PendingTransition<Observed, Action>,
    /// The state that just arrived, before it becomes the pending one.
    next: Observed,
    /// N_eps of the episode in progress, read from `episode` when it starts: the manager
    /// publishes the next number while it handles `end_of_episode`, so a read at the last
    /// update would depend on whether this module's `end_of_episode` slot is connected before
    /// or after the manager's.
    episode: u64,
    /// What the last explained selection chose among (only when `decision` is connected).
    alternatives: Vec<Alternative>,
}

/// Updates `fa` by [`PengQ`] for the transition `t` into `next` (`None`: terminal) at step
/// size `alpha`, and publishes e'.
fn learn(
    peng: &mut PengQ,
    fa: &FaRef,
    t: &Transition<'_, Observed, Action>,
    next: Option<&Observed>,
    alpha: f64,
    ctx: &mut dyn Context,
) -> Result<(), ModuleError> {
    let mut fa = fa.lock();
    let v_next = match next {
        None => 0.0,
        Some(next) => peng.max_value(&mut *fa, &next.x, next.sel()),
    };
    let td = peng.update(
        &mut *fa,
        &t.state.x,
        t.state.sel(),
        t.action,
        t.reward,
        v_next,
        alpha,
    );
    if !td.e_prime.is_finite() {
        return Err(ModuleError::diverged(format!(
            "the TD error became {}",
            td.e_prime
        )));
    }
    ctx.set(Port::TdError, td.e_prime);
    Ok(())
}

impl Module for QLambda {
    /// The basis's features are the FA's.
    fn shapes(&self) -> Vec<PortShape> {
        vec![
            PortShape::of(Port::from(LearnerPort::Features)).var("len", "features"),
            PortShape::of(Port::Fa).var("features", "features"),
        ]
    }

    fn start(&mut self, ctx: &mut dyn Context) -> Result<(), ModuleError> {
        let fa = FaRef::fetch(ctx, Port::Fa)?;
        let n = fa.lock().num_params();
        self.peng = PengQ::new(n, self.peng.gamma, self.peng.lambda, self.peng.trace_kind);
        self.fa = Some(fa);
        Ok(())
    }

    fn on_signal(
        &mut self,
        slot: usize,
        value: &Value,
        ctx: &mut dyn Context,
    ) -> Result<(), ModuleError> {
        let fa = self.fa.as_ref().expect("started");
        match Port::of(slot)? {
            Port::Episode(port) => match self.pending.on_signal(port, value)? {
                EpisodeEvent::Started(_) => {
                    self.episode = episode_of::<Port>(ctx);
                    self.peng.clear_traces();
                }
                EpisodeEvent::Terminal(t) => {
                    if !ctx.run_info().greedy {
                        let alpha = self.alpha.at(self.episode);
                        learn(&mut self.peng, fa, &t, None, alpha, ctx)?;
                    }
                }
                EpisodeEvent::Rewarded(_) | EpisodeEvent::Ended => {}
            },
            Port::Learner(LearnerPort::State) => {
                self.next.observe(
                    value,
                    ctx,
                    Port::from(LearnerPort::Features),
                    Port::from(LearnerPort::Selectable),
                )?;
                check_len(&self.next.x, fa.lock().feature_len())?;
                if let Some(t) = self.pending.next_state()
                    && !ctx.run_info().greedy
                {
                    let alpha = self.alpha.at(self.episode);
                    learn(&mut self.peng, fa, &t, Some(&self.next), alpha, ctx)?;
                }
                // The state that arrived becomes the pending one; its old buffers take the next.
                let (last, action) = self.pending.set_pending_in_place();
                std::mem::swap(last, &mut self.next);
                let mut fa = fa.lock();
                let explain = ctx.is_linked(Port::Decision);
                let greedy = ctx.run_info().greedy;
                let tau = (!greedy).then(|| self.tau.at(self.episode));
                let q = match tau {
                    None => fa.greedy(&last.x, last.sel(), action),
                    Some(tau) if explain => fa.select_explained(
                        &last.x,
                        last.sel(),
                        tau,
                        &mut self.rng,
                        action,
                        &mut self.alternatives,
                    ),
                    Some(tau) => fa.select(&last.x, last.sel(), tau, &mut self.rng, action),
                };
                drop(fa);
                ctx.set(Port::Action, action.clone());
                ctx.send(Port::ActionSignal, action.clone());
                if explain {
                    if greedy {
                        self.alternatives.clear();
                    }
                    let record = decision_record(value, action, q, tau, &self.alternatives);
                    ctx.send(Port::Decision, record);
                }
            }
            other => return Err(other.unhandled()),
        }
        Ok(())
    }

    fn save_state(&self) -> Option<serde_json::Value> {
        Some(serde_json::json!({
            "trace": self.peng.trace(),
            "rng": RngState::capture(&self.rng),
        }))
    }

    fn load_state(&mut self, state: &serde_json::Value) -> Result<(), ModuleError> {
        let bad = |e: serde_json::Error| ModuleError::new(format!("bad checkpoint: {e}"));
        let trace: Vec<f64> = serde_json::from_value(state["trace"].clone()).map_err(bad)?;
        self.peng.set_trace(&trace);
        let rng: RngState = serde_json::from_value(state["rng"].clone()).map_err(bad)?;
        self.rng = rng.restore();
        // Checkpoints are at episode boundaries, where nothing is pending.
        self.pending.start_episode();
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    use skyrs_api::ConfigValue;

    /// The index of learner port `p` in QLambda's ports.
    fn learner(p: LearnerPort) -> usize {
        Port::from(p).index()
    }

    /// The index of episode slot `p` in QLambda's ports.
    fn slot(p: EpisodePort) -> usize {
        Port::from(p).index()
    }
    use crate::fa::linear::LinearFa;

    /// One update on a 3-state chain 0 → 1 → 2 with two actions and overlapping features
    /// φ(0) = (1, 0, 0), φ(1) = (0.5, 0.5, 0), φ(2) = (0, 0, 1), computed by hand from (1a)–(1d).
    #[test]
    fn one_update_matches_hand_computation() {
        let mut fa = LinearFa::new(3, 2, 0.0);
        // θ_0 = (0.2, 0.4, 0.0), θ_1 = (0.6, 0.0, 1.0)
        fa.theta = vec![0.2, 0.4, 0.0, 0.6, 0.0, 1.0];
        let mut q = PengQ::new(6, 0.9, 0.5, TraceKind::Replacing);
        // a trace left by an earlier step from state 0 with action 1: Tr = (0,0,0, 0.45,0,0)
        // a negative entry, to show the sign rule
        q.set_trace(&[-0.2, 0.0, 0.0, 0.45, 0.0, 0.0]);
        let (x, x_next) = ([0.5, 0.5, 0.0], [0.0, 0.0, 1.0]);
        let mut s = Action::default();
        let v_next = fa.clone().greedy(&x_next, None, &mut s);
        assert_eq!(v_next, 1.0); // Q(2,0) = 0, Q(2,1) = 1
        let td = q.update(&mut fa, &x, None, &Action::discrete(0, 0), 0.5, v_next, 0.1);
        // Q(1,0) = 0.5·0.2 + 0.5·0.4 = 0.3; Q(1,1) = 0.5·0.6 = 0.3; V(1) = 0.3.
        // target = 0.5 + 0.9·1 = 1.4; e = 1.1; e' = 1.1.
        assert!((td.e - 1.1).abs() < 1e-12 && (td.e_prime - 1.1).abs() < 1e-12);
        // (1c): θ += 0.1·1.1·Tr + 0.1·1.1·∇, ∇ = (0.5, 0.5, 0, 0, 0, 0)
        let expect = [
            0.2 + 0.11 * -0.2 + 0.11 * 0.5,
            0.4 + 0.11 * 0.5,
            0.0,
            0.6 + 0.11 * 0.45,
            0.0,
            1.0,
        ];
        for (a, b) in fa.theta.iter().zip(expect) {
            assert!((a - b).abs() < 1e-12, "{:?}", fa.theta);
        }
        // (1d) replacing: Tr_0 = sign(0.5)·max(0.2, 0.5) = 0.5, Tr_1 = 0.5, Tr_3 untouched;
        // then × γλ = 0.45.
        let expect_tr = [0.225, 0.225, 0.0, 0.2025, 0.0, 0.0];
        for (a, b) in q.trace().iter().zip(expect_tr) {
            assert!((a - b).abs() < 1e-12, "{:?}", q.trace());
        }
    }

    /// Under replacing traces, the blocks an FA marks as accumulating (wire-fitting's U_i) get
    /// Tr + ∇ of (1d), the others sign(∇)·max(|Tr|, |∇|).
    #[test]
    fn replacing_traces_accumulate_the_blocks_the_fa_marks() {
        use crate::fa::wire_fitting::WireFitting;
        for accumulate in [true, false] {
            // One action dimension over [-1, 1], wires at -1, 0, 1; two features.
            let mut fa = WireFitting::on_grid(2, &[3], &[-1.0], &[1.0], 0.001)
                .with_accumulating_u_traces(accumulate);
            let theta = [0.3, -0.2, 0.5, 0.1, -0.4, 0.6];
            for (i, t) in theta.chunks(2).enumerate() {
                fa.params[i * 3..i * 3 + 2].copy_from_slice(t);
            }
            let (x, u) = (
                [0.7, 0.3],
                Action {
                    space: 0,
                    index: 0,
                    params: vec![0.3],
                },
            );
            let n = fa.num_params();
            let mut g = Gradient::new(n);
            fa.clone().gradient(&x, &u, &mut g, 0);
            let before: Vec<f64> = (0..n)
                .map(|j| 0.05 * (j as f64 + 1.0) * (-1f64).powi(j as i32))
                .collect();
            let mut q = PengQ::new(n, 0.9, 0.5, TraceKind::Replacing);
            q.set_trace(&before);
            q.update(&mut fa, &x, None, &u, 0.0, 0.0, 0.0);
            for (j, ((t, b), g)) in q.trace().iter().zip(&before).zip(&g.values).enumerate() {
                let is_u = j % 3 == 2;
                assert!(*g != 0.0, "component {j} has a gradient");
                let expect = if is_u && accumulate {
                    0.45 * (b + g)
                } else {
                    0.45 * g.signum() * b.abs().max(g.abs())
                };
                assert!(
                    (t - expect).abs() < 1e-12,
                    "accumulate {accumulate}, {j}: {t} vs {expect}"
                );
            }
        }
    }

    #[test]
    fn lambda_zero_is_one_step_q_learning() {
        let mut fa = LinearFa::new(1, 2, 0.0);
        let mut q = PengQ::new(2, 0.9, 0.0, TraceKind::Replacing);
        q.update(
            &mut fa,
            &[1.0],
            None,
            &Action::discrete(0, 1),
            1.0,
            0.0,
            0.5,
        );
        assert_eq!(fa.theta, vec![0.0, 0.5]);
        assert!(q.trace().iter().all(|t| *t == 0.0));
        q.update(
            &mut fa,
            &[1.0],
            None,
            &Action::discrete(0, 0),
            0.0,
            2.0,
            0.5,
        );
        assert_eq!(fa.theta, vec![0.9, 0.5], "only e'·∇ acts; e·Tr is gone");
    }

    /// The lazily scaled trace (and its renormalisation) equals the trace of (1d) kept directly.
    #[test]
    fn scaled_trace_equals_the_direct_one_over_long_runs() {
        let mut fa = LinearFa::new(3, 2, 0.0);
        let mut q = PengQ::new(6, 0.95, 0.9, TraceKind::Replacing);
        let mut direct = [0.0f64; 6];
        for step in 0..3000 {
            let s = step % 3;
            let x = [
                f64::from(u8::from(s == 0)),
                0.5 * f64::from(u8::from(s == 1)),
                f64::from(u8::from(s == 2)),
            ];
            let u = step % 2;
            q.update(&mut fa, &x, None, &Action::discrete(0, u), 0.01, 0.0, 0.001);
            for (j, xj) in x.iter().enumerate() {
                let i = u * 3 + j;
                if *xj != 0.0 {
                    direct[i] = direct[i].abs().max(xj.abs());
                }
            }
            direct.iter_mut().for_each(|t| *t *= 0.95 * 0.9);
        }
        for (a, b) in q.trace().iter().zip(direct) {
            assert!((a - b).abs() <= 1e-12 * b.abs() + 1e-100, "{a} vs {b}");
        }
    }

    /// Drives the module through the task protocol with a TestContext.
    fn module_with(fa: FaRef, greedy: bool) -> (Box<dyn Module>, skyrs_api::testing::TestContext) {
        let mut m = skyrs_api::testing::build_with_defaults(
            &spec(),
            build,
            "learner",
            &[
                ("lambda", ConfigValue::Real(0.0)),
                ("gamma", ConfigValue::Real(0.5)),
            ],
        );
        let handle = fa.clone();
        let mut ctx =
            skyrs_api::testing::TestContext::new().on_call(
                move |port, arg| match Port::from_index(port) {
                    Some(Port::Fa) => Ok(handle.to_value()),
                    Some(Port::Learner(LearnerPort::Features)) => Ok(arg.clone()),
                    _ => unreachable!(),
                },
            );
        ctx.info.greedy = greedy;
        m.start(&mut ctx).unwrap();
        (m, ctx)
    }

    #[test]
    fn module_follows_the_task_protocol() {
        let fa = FaRef::new(LinearFa::new(2, 1, 0.0));
        let (mut m, mut ctx) = module_with(fa.clone(), false);
        let theta = |fa: &FaRef| fa.lock().params();
        m.on_signal(slot(EpisodePort::EpisodeStart), &Value::Int(0), &mut ctx)
            .unwrap();
        m.on_signal(
            learner(LearnerPort::State),
            &Value::Vector(vec![1.0, 0.0]),
            &mut ctx,
        )
        .unwrap();
        let emitted = ctx.take_emitted();
        let on = |port: usize| emitted.iter().filter(move |(p, _)| *p == port);
        assert_eq!(
            on(Port::ActionSignal.index()).count(),
            1,
            "one action per state"
        );
        // The decision record: the FA's one action, valued 0, drawn for sure.
        let record: serde_json::Value = serde_json::from_str(
            on(Port::Decision.index())
                .next()
                .unwrap()
                .1
                .as_text()
                .unwrap(),
        )
        .unwrap();
        assert_eq!(record["state"], serde_json::json!([1.0, 0.0]));
        assert_eq!(record["tau"], serde_json::json!(1.0));
        let probs: Vec<f64> = record["alternatives"]
            .as_array()
            .unwrap()
            .iter()
            .map(|a| a["prob"].as_f64().unwrap())
            .collect();
        assert_eq!(probs, vec![1.0]);
        assert_eq!(record["value"], serde_json::json!(0.0));
        m.on_signal(slot(EpisodePort::Reward), &Value::Real(1.0), &mut ctx)
            .unwrap();
        // x' = (0, 1): target 1 + 0.5·0 = 1, α = 0.3 ⇒ θ_0 = 0.3
        m.on_signal(
            learner(LearnerPort::State),
            &Value::Vector(vec![0.0, 1.0]),
            &mut ctx,
        )
        .unwrap();
        assert_eq!(theta(&fa), vec![0.3, 0.0]);
        // terminal: V(x') = 0, reward 2 ⇒ θ_1 += 0.3·2
        m.on_signal(slot(EpisodePort::Reward), &Value::Real(2.0), &mut ctx)
            .unwrap();
        m.on_signal(
            slot(EpisodePort::EndOfEpisode),
            &Value::Bool(true),
            &mut ctx,
        )
        .unwrap();
        assert_eq!(theta(&fa), vec![0.3, 0.6]);
        // cut off: the state before it was learned from; the end itself changes nothing
        m.on_signal(slot(EpisodePort::EpisodeStart), &Value::Int(1), &mut ctx)
            .unwrap();
        m.on_signal(
            learner(LearnerPort::State),
            &Value::Vector(vec![1.0, 0.0]),
            &mut ctx,
        )
        .unwrap();
        m.on_signal(slot(EpisodePort::Reward), &Value::Real(0.0), &mut ctx)
            .unwrap();
        m.on_signal(
            learner(LearnerPort::State),
            &Value::Vector(vec![0.0, 1.0]),
            &mut ctx,
        )
        .unwrap();
        let before = theta(&fa);
        // target 0 + 0.5·0.6 = 0.3 = Q(x, u): no change
        assert!((before[0] - 0.3).abs() < 1e-15);
        m.on_signal(
            slot(EpisodePort::EndOfEpisode),
            &Value::Bool(false),
            &mut ctx,
        )
        .unwrap();
        assert_eq!(theta(&fa), before);
    }

    /// α (and τ) are those of the episode that started, even when `episode` already holds the
    /// next number as `end_of_episode` arrives (the manager's slot connected before this one).
    #[test]
    fn the_schedules_follow_the_episode_that_started() {
        let fa = FaRef::new(LinearFa::new(1, 1, 0.0));
        let (mut m, mut ctx) = module_with(fa.clone(), false);
        ctx.inputs
            .insert(learner(LearnerPort::Episode), Value::Int(0));
        m.on_signal(slot(EpisodePort::EpisodeStart), &Value::Int(0), &mut ctx)
            .unwrap();
        m.on_signal(
            learner(LearnerPort::State),
            &Value::Vector(vec![1.0]),
            &mut ctx,
        )
        .unwrap();
        m.on_signal(slot(EpisodePort::Reward), &Value::Real(1.0), &mut ctx)
            .unwrap();
        // α(1000) = max(0.05, 0.3·e^−2) = 0.05; α(0) = 0.3
        ctx.inputs
            .insert(learner(LearnerPort::Episode), Value::Int(1000));
        m.on_signal(
            slot(EpisodePort::EndOfEpisode),
            &Value::Bool(true),
            &mut ctx,
        )
        .unwrap();
        assert_eq!(fa.lock().params(), vec![0.3]);
    }

    #[test]
    fn greedy_runs_do_not_learn() {
        let fa = FaRef::new(LinearFa::new(1, 2, 0.0));
        fa.lock().set_params(&[0.0, 1.0]).unwrap();
        let (mut m, mut ctx) = module_with(fa.clone(), true);
        m.on_signal(slot(EpisodePort::EpisodeStart), &Value::Int(0), &mut ctx)
            .unwrap();
        m.on_signal(
            learner(LearnerPort::State),
            &Value::Vector(vec![1.0]),
            &mut ctx,
        )
        .unwrap();
        m.on_signal(slot(EpisodePort::Reward), &Value::Real(5.0), &mut ctx)
            .unwrap();
        m.on_signal(
            slot(EpisodePort::EndOfEpisode),
            &Value::Bool(true),
            &mut ctx,
        )
        .unwrap();
        assert_eq!(fa.lock().params(), vec![0.0, 1.0]);
        let emitted = ctx.take_emitted();
        let (_, action) = emitted
            .iter()
            .find(|(p, _)| *p == Port::ActionSignal.index())
            .unwrap();
        assert_eq!(action.as_action().unwrap().index, 1);
    }

    #[test]
    fn accumulating_traces_add() {
        let mut fa = LinearFa::new(1, 1, 0.0);
        let mut q = PengQ::new(1, 1.0, 1.0, TraceKind::Accumulating);
        q.update(
            &mut fa,
            &[1.0],
            None,
            &Action::discrete(0, 0),
            0.0,
            0.0,
            0.1,
        );
        q.update(
            &mut fa,
            &[1.0],
            None,
            &Action::discrete(0, 0),
            0.0,
            0.0,
            0.1,
        );
        assert_eq!(q.trace(), vec![2.0]);
    }
}
