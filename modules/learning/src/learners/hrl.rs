//! Cohen's hierarchical RL, as the paper uses it (II-C, IV-B): two layers, one reward.
//!
//! The higher module learns Q_H(x, m) over the lower modules m (a discrete FA whose actions are
//! the lower modules; P(x) restricts them); each lower module m has its own FA Q_m(x, u_m) over
//! its own sub-action space. At each decision the higher module picks m (Boltzmann over
//! Q_H(x, ·) restricted to P(x)), then m picks u_m by its own exploration; the action sent to
//! the task is (space m, u_m). After the reward R and the next state x', both layers learn with
//! Peng's Q(λ) from the same R and the same bootstrap, the hierarchy's value
//! V_H(x') = max_{m' ∈ P(x')} Q_H(x', m') (0 if terminal):
//!
//! - higher: (x, m, R, x') with V_H(x');
//! - the active lower m: (x, u_m, R, x') with V_H(x') — m learns the value of its sub-action
//!   followed by the hierarchy's policy; the other lower modules do not change (their traces
//!   wait for their next turn).

use crate::fa::{FaRef, check_len};
use crate::learners::qlambda::{Cfg, LearnerPort, Observed, PengQ, TraceKind, episode_of};
use skyrs_api::{
    Action, BuildArgs, ConfigError, Context, Module, ModuleConfig, ModuleError, ModuleRng,
    ModuleSpec, PortContext, PortShape, Ports, Value, rng_from_seed,
};
use skyrs_modules_core::learner::{EpisodeEvent, EpisodePort, PendingTransition, Transition};

/// What the hierarchy chose at a state: the lower module m (an action of the higher FA) and
/// m's action, whose `space` is m.
#[derive(Clone, Debug, Default)]
struct Decision {
    module: Action,
    action: Action,
}

/// The two layers: their FAs and their Peng's Q(λ).
struct Layers {
    higher: FaRef,
    lowers: Vec<FaRef>,
    higher_q: PengQ,
    lower_q: Vec<PengQ>,
}

impl Layers {
    fn clear_traces(&mut self) {
        self.higher_q.clear_traces();
        self.lower_q.iter_mut().for_each(PengQ::clear_traces);
    }

    /// Learns the transition `t` into `next` (`None`: terminal). Returns e' of the higher layer.
    fn learn(
        &mut self,
        t: &Transition<'_, Observed, Decision>,
        next: Option<(&[f64], Option<&[i64]>)>,
        alpha: f64,
    ) -> f64 {
        let (x, decision) = (&*t.state, &*t.action);
        let mut h = self.higher.lock();
        let v_next = next.map_or(0.0, |(x, sel)| self.higher_q.max_value(&mut *h, x, sel));
        let td = self.higher_q.update(
            &mut *h,
            &x.x,
            x.sel(),
            &decision.module,
            t.reward,
            v_next,
            alpha,
        );
        drop(h);
        let m = decision.module.index;
        let mut l = self.lowers[m].lock();
        self.lower_q[m].update(
            &mut *l,
            &x.x,
            None,
            &decision.action,
            t.reward,
            v_next,
            alpha,
        );
        td.e_prime
    }

    /// Chooses at `x`: the lower module, then its action.
    fn choose(
        &self,
        x: &Observed,
        tau: f64,
        greedy: bool,
        rng: &mut ModuleRng,
        decision: &mut Decision,
    ) {
        {
            let mut h = self.higher.lock();
            if greedy {
                h.greedy(&x.x, x.sel(), &mut decision.module);
            } else {
                h.select(&x.x, x.sel(), tau, rng, &mut decision.module);
            }
        }
        let m = decision.module.index;
        let mut l = self.lowers[m].lock();
        if greedy {
            l.greedy(&x.x, None, &mut decision.action);
        } else {
            l.select(&x.x, None, tau, rng, &mut decision.action);
        }
        decision.action.space = m;
    }
}

/// The two-layer learner without ports.
pub struct CohenHrl {
    layers: Layers,
    /// The state of the pending decision, the decision and the reward since.
    pending: PendingTransition<Observed, Decision>,
}

impl CohenHrl {
    pub fn new(
        higher: FaRef,
        lowers: Vec<FaRef>,
        gamma: f64,
        lambda: f64,
        trace: TraceKind,
    ) -> Result<Self, String> {
        let modules = higher.lock().size_weight() as usize;
        if modules != lowers.len() {
            return Err(format!(
                "the higher FA has {modules} actions but {} lower modules are connected",
                lowers.len()
            ));
        }
        let higher_q = PengQ::new(higher.lock().num_params(), gamma, lambda, trace);
        let lower_q = lowers
            .iter()
            .map(|l| PengQ::new(l.lock().num_params(), gamma, lambda, trace))
            .collect();
        Ok(Self {
            layers: Layers {
                higher,
                lowers,
                higher_q,
                lower_q,
            },
            pending: PendingTransition::default(),
        })
    }

    pub fn begin_episode(&mut self) {
        self.layers.clear_traces();
        self.pending.start_episode();
    }

    /// A state x' arrived (`next`): learns the pending transition bootstrapping from V_H(x'),
    /// unless `alpha` is `None` (a greedy run). Returns e' of the higher layer.
    pub(crate) fn learn_into(
        &mut self,
        next: (&[f64], Option<&[i64]>),
        alpha: Option<f64>,
    ) -> Option<f64> {
        let t = self.pending.next_state()?;
        alpha.map(|alpha| self.layers.learn(&t, Some(next), alpha))
    }

    /// Chooses the action at `obs` (which becomes the pending state).
    pub(crate) fn act(
        &mut self,
        obs: &Observed,
        tau: f64,
        greedy: bool,
        rng: &mut ModuleRng,
    ) -> &Action {
        let (x, decision) = self.pending.set_pending_in_place();
        x.clone_from(obs);
        self.layers.choose(x, tau, greedy, rng, decision);
        &decision.action
    }

    /// Port-free step for loops and tests: learn from `reward` into state `x` (with `sel`), then
    /// act there.
    #[allow(clippy::too_many_arguments)]
    pub fn step(
        &mut self,
        reward: f64,
        x: &[f64],
        sel: Option<&[i64]>,
        alpha: f64,
        tau: f64,
        greedy: bool,
        rng: &mut ModuleRng,
    ) -> Action {
        self.pending.add_reward(reward);
        self.learn_into((x, sel), (!greedy).then_some(alpha));
        let obs = Observed {
            x: x.to_vec(),
            sel: sel.map(<[i64]>::to_vec).unwrap_or_default(),
            has_sel: sel.is_some(),
        };
        self.act(&obs, tau, greedy, rng).clone()
    }

    /// Port-free end of an episode.
    pub fn end(&mut self, reward: f64, terminal: bool, alpha: f64) {
        self.pending.add_reward(reward);
        if let Some(t) = self.pending.end_episode(terminal) {
            self.layers.learn(&t, None, alpha);
        }
    }
}

/// CohenHRL's ports.
#[derive(Ports)]
enum Port {
    #[port(flatten)]
    Episode(EpisodePort),
    #[port(flatten)]
    Learner(LearnerPort),
    /// FA of the higher module: a discrete FA with one action per lower module
    #[port(fn_in, Unit -> FaRef::port_type(), required)]
    Higher,
    /// FAs of the lower modules, one link each, in connection order: link m is lower module m (sub-action space m)
    #[port(fn_in, Unit -> FaRef::port_type(), required, many)]
    Lower,
    /// the chosen action: space = the lower module, then its sub-action
    #[port(signal, Action, name = "action")]
    ActionSignal,
    /// the last chosen action
    #[port(out, Action)]
    Action,
    /// the lower module chosen last
    #[port(out, Int)]
    Module,
    /// e' of the higher module's last update
    #[port(out, Real)]
    TdError,
}

pub fn spec() -> ModuleSpec {
    ModuleSpec::declare::<Port, Cfg>(
        "CohenHRL",
        "Cohen's hierarchical RL, two layers, one reward (paper II-C, IV-B): the higher module picks a lower module m ∈ P(x) by Boltzmann over Q_H(x, m); lower module m (its own FA and sub-action space, the m-th link of `lower`) picks u_m; both layers learn by Peng's Q(λ) from the same reward, bootstrapping from max_m' Q_H(x', m').",
    )
}

pub fn build(args: &BuildArgs) -> Result<Box<dyn Module>, ConfigError> {
    let cfg = Cfg::from_config(args.config)?;
    cfg.check()?;
    Ok(Box::new(HrlModule {
        cfg,
        rng: rng_from_seed(args.seed),
        hrl: None,
        obs: Observed::default(),
        episode: 0,
    }))
}

pub struct HrlModule {
    cfg: Cfg,
    rng: ModuleRng,
    hrl: Option<CohenHrl>,
    obs: Observed,
    /// N_eps of the episode in progress, read from `episode` at `episode_start` (see QLambda).
    episode: u64,
}

/// Publishes the higher layer's e' `td` of an update, or fails the run if it diverged.
fn checked_td(td: f64, ctx: &mut dyn Context) -> Result<(), ModuleError> {
    if !td.is_finite() {
        return Err(ModuleError::diverged(format!("the TD error became {td}")));
    }
    ctx.set(Port::TdError, td);
    Ok(())
}

impl Module for HrlModule {
    /// One feature vector for every layer; the higher module has one action per lower module.
    fn shapes(&self) -> Vec<PortShape> {
        vec![
            PortShape::of(Port::from(LearnerPort::Features)).var("len", "features"),
            PortShape::of(Port::Higher)
                .var("features", "features")
                .links_of("actions", Port::Lower),
            PortShape::of(Port::Lower).var("features", "features"),
        ]
    }

    /// Checkpoints are taken at episode boundaries, where traces are about to be cleared and
    /// nothing is pending: the random stream is the whole state (θ lives in the FA modules).
    fn save_state(&self) -> Option<serde_json::Value> {
        Some(serde_json::json!({ "rng": skyrs_api::RngState::capture(&self.rng) }))
    }

    fn load_state(&mut self, state: &serde_json::Value) -> Result<(), ModuleError> {
        let rng: skyrs_api::RngState = serde_json::from_value(state["rng"].clone())
            .map_err(|e| ModuleError::new(format!("bad checkpoint: {e}")))?;
        self.rng = rng.restore();
        Ok(())
    }

    fn start(&mut self, ctx: &mut dyn Context) -> Result<(), ModuleError> {
        let higher = FaRef::fetch(ctx, Port::Higher)?;
        let lowers = (0..ctx.links(Port::Lower))
            .map(|m| FaRef::fetch_at(ctx, Port::Lower, m))
            .collect::<Result<Vec<_>, _>>()?;
        self.hrl = Some(
            CohenHrl::new(
                higher,
                lowers,
                self.cfg.gamma,
                self.cfg.lambda,
                self.cfg.trace,
            )
            .map_err(ModuleError::new)?,
        );
        Ok(())
    }

    fn on_signal(
        &mut self,
        slot: usize,
        value: &Value,
        ctx: &mut dyn Context,
    ) -> Result<(), ModuleError> {
        let hrl = self.hrl.as_mut().expect("started");
        let greedy = ctx.run_info().greedy;
        let n_eps = self.episode;
        match Port::of(slot)? {
            Port::Episode(port) => match hrl.pending.on_signal(port, value)? {
                EpisodeEvent::Started(_) => {
                    self.episode = episode_of::<Port>(ctx);
                    hrl.layers.clear_traces();
                }
                // As after an update from a state: e' checked for divergence, then published.
                EpisodeEvent::Terminal(t) => {
                    if !greedy {
                        let td = hrl.layers.learn(&t, None, self.cfg.alpha.at(n_eps));
                        checked_td(td, ctx)?;
                    }
                }
                EpisodeEvent::Rewarded(_) | EpisodeEvent::Ended => {}
            },
            Port::Learner(LearnerPort::State) => {
                self.obs.observe(
                    value,
                    ctx,
                    Port::from(LearnerPort::Features),
                    Port::from(LearnerPort::Selectable),
                )?;
                check_len(&self.obs.x, hrl.layers.higher.lock().feature_len())?;
                let alpha = (!greedy).then(|| self.cfg.alpha.at(n_eps));
                if let Some(td) = hrl.learn_into((&self.obs.x, self.obs.sel()), alpha) {
                    checked_td(td, ctx)?;
                }
                let a = hrl
                    .act(&self.obs, self.cfg.tau.at(n_eps), greedy, &mut self.rng)
                    .clone();
                ctx.set(Port::Module, a.space as i64);
                ctx.set(Port::Action, a.clone());
                ctx.send(Port::ActionSignal, a);
            }
            other => return Err(other.unhandled()),
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fa::linear::LinearFa;
    use skyrs_api::Schedule;

    /// Two rooms joined by a door; start top-left, goal bottom-right, 8 moves at best.
    /// Lower module 0 moves horizontally {left, right}, lower module 1 vertically {up, down}.
    const MAP: [&str; 5] = [
        "#########",
        "#...#...#",
        "#.......#",
        "#...#..G#",
        "#########",
    ];

    fn step(pos: (usize, usize), module: usize, index: usize) -> ((usize, usize), bool) {
        let (x, y) = pos;
        let (nx, ny) = match (module, index) {
            (0, 0) => (x - 1, y),
            (0, _) => (x + 1, y),
            (_, 0) => (x, y - 1),
            (_, _) => (x, y + 1),
        };
        let cell = MAP[ny].as_bytes()[nx];
        let next = if cell == b'#' { pos } else { (nx, ny) };
        (next, MAP[next.1].as_bytes()[next.0] == b'G')
    }

    fn one_hot(pos: (usize, usize)) -> Vec<f64> {
        let mut v = vec![0.0; 45];
        v[pos.1 * 9 + pos.0] = 1.0;
        v
    }

    /// Runs an episode; returns its length.
    fn episode(hrl: &mut CohenHrl, n: u64, greedy: bool, rng: &mut ModuleRng) -> usize {
        let alpha = Schedule::constant(0.3).at(n);
        let tau = Schedule::decaying(1.0, 0.02, 0.0).at(n);
        hrl.begin_episode();
        let mut pos = (1, 1);
        let mut reward = 0.0;
        for t in 1..=200 {
            let a = hrl.step(reward, &one_hot(pos), None, alpha, tau, greedy, rng);
            let (next, goal) = step(pos, a.space, a.index);
            pos = next;
            reward = -1.0;
            if goal {
                hrl.end(reward, !greedy, alpha);
                return t;
            }
        }
        hrl.end(reward, false, alpha);
        200
    }

    #[test]
    fn learns_the_two_room_task() {
        for seed in 1..=5 {
            let higher = FaRef::new(LinearFa::new(45, 2, 0.0));
            let lowers = vec![
                FaRef::new(LinearFa::new(45, 2, 0.0)),
                FaRef::new(LinearFa::new(45, 2, 0.0)),
            ];
            let mut hrl = CohenHrl::new(higher, lowers, 0.95, 0.9, TraceKind::Replacing).unwrap();
            let mut rng = skyrs_api::rng_from_seed(seed);
            let first = episode(&mut hrl, 0, false, &mut rng);
            for n in 1..300 {
                episode(&mut hrl, n, false, &mut rng);
            }
            let greedy = episode(&mut hrl, 300, true, &mut rng);
            assert_eq!(
                greedy, 8,
                "seed {seed}: greedy path {greedy} steps (first episode {first})"
            );
        }
    }

    /// The terminal update of an episode uses α of the episode that started, whatever
    /// `episode` reads by the time the end arrives (the manager may count the episode done
    /// before the learner hears of its end).
    #[test]
    fn the_schedules_follow_the_episode_that_started() {
        let mut m = skyrs_api::testing::build_with_defaults(
            &spec(),
            build,
            "hrl",
            &[
                ("lambda", skyrs_api::ConfigValue::Real(0.0)),
                ("gamma", skyrs_api::ConfigValue::Real(0.5)),
            ],
        );
        // A higher module over eight lower modules, each one a single action on one feature.
        const LOWERS: usize = 8;
        let higher = FaRef::new(LinearFa::new(1, LOWERS, 0.0));
        let lowers: Vec<FaRef> = (0..LOWERS)
            .map(|_| FaRef::new(LinearFa::new(1, 1, 0.0)))
            .collect();
        let (h, l) = (higher.clone(), lowers.clone());
        let lower_links = [(Port::Lower.index(), LOWERS)];
        let mut ctx = skyrs_api::testing::TestContext::new().on_call_at(
            &lower_links,
            move |port, link, arg| match Port::from_index(port) {
                Some(Port::Higher) => Ok(h.to_value()),
                Some(Port::Learner(LearnerPort::Features)) => Ok(arg.clone()),
                Some(Port::Lower) => Ok(l[link].to_value()),
                _ => unreachable!(),
            },
        );
        m.start(&mut ctx).unwrap();
        ctx.inputs
            .insert(Port::from(LearnerPort::Episode).index(), Value::Int(0));
        m.on_signal(
            Port::from(EpisodePort::EpisodeStart).index(),
            &Value::Int(0),
            &mut ctx,
        )
        .unwrap();
        m.on_signal(
            Port::from(LearnerPort::State).index(),
            &Value::Vector(vec![1.0]),
            &mut ctx,
        )
        .unwrap();
        let chosen = ctx.take_emitted()[0].1.as_action().unwrap().space;
        m.on_signal(
            Port::from(EpisodePort::Reward).index(),
            &Value::Real(1.0),
            &mut ctx,
        )
        .unwrap();
        // α(1000) = max(0.05, 0.3·e^−2) = 0.05; α(0) = 0.3: a terminal target of 1 from Q = 0.
        ctx.inputs
            .insert(Port::from(LearnerPort::Episode).index(), Value::Int(1000));
        m.on_signal(
            Port::from(EpisodePort::EndOfEpisode).index(),
            &Value::Bool(true),
            &mut ctx,
        )
        .unwrap();
        let mut expect_higher = vec![0.0; LOWERS];
        expect_higher[chosen] = 0.3;
        assert_eq!(higher.lock().params(), expect_higher);
        for (i, lower) in lowers.iter().enumerate() {
            let expect = if i == chosen { 0.3 } else { 0.0 };
            assert_eq!(lower.lock().params(), vec![expect], "lower {i}");
        }
        // The terminal update's e' = 1 + 0 − Q = 1 is published (the first state had none).
        assert_eq!(ctx.published[&Port::TdError.index()].as_real(), Some(1.0));
    }
}
