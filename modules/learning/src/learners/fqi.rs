//! Fitted Q iteration (paper eqs. 2, 3), run beside Q(λ) on the same FA as in the paper.
//!
//! Four-tuples F_n = (x_n, u_n, x_{n+1}, R_n) are stored per episode (x_{n+1} = none when the
//! episode ended in a terminal state). Every `interval` (N_FQI) episodes, one iteration: the
//! targets o_n = R_n + γ max_u Q(x_{n+1}, u) (0 for a terminal x_{n+1}) are built from the
//! current FA for the samples of the `top_episodes` (N_smp) episodes of highest return seen so
//! far, then the FA is fitted to them by gradient descent on the squared error,
//! θ ← θ + α (o_n − Q(x_n, u_n)) ∇θ Q(x_n, u_n), `epochs` passes over the samples in order.
//!
//! Optionally, as SkyAI's fitted Q iteration does by default (`MinRewardDeviationRate` 0.2,
//! `EliminateSampleByDeviation`), an episode whose per-action rewards vary little is not used:
//! with `min_reward_deviation_rate` ρ > 0, an episode is stored only if the standard deviation
//! of its samples' rewards exceeds ρ times the largest such deviation of any episode so far
//! (this one included), and stored episodes that fall below that bar as it rises are dropped.
//! Episodes of near-constant reward (standing still, shuffling a foot) carry no information
//! about which action is better and would otherwise fill the store whenever their return beats
//! the early falls. The paper does not mention it.

use crate::fa::{ActionValue, FaRef, Gradient};
use crate::learners::fqi_checkpoint::{episode_from_json, episode_to_json};
use crate::learners::qlambda::Observed;
use skyrs_api::{
    Action, BuildArgs, ConfigError, Context, Module, ModuleConfig, ModuleError, ModuleSpec,
    PortContext, PortShape, Ports, Value, expect,
};
use skyrs_modules_core::learner::{EpisodeEvent, EpisodePort, PendingTransition};

/// A state as the FA sees it: features and P(x).
#[derive(Clone, Debug, PartialEq)]
pub struct StoredState {
    pub x: Vec<f64>,
    pub sel: Option<Vec<i64>>,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Sample {
    pub x: usize,
    pub u: Action,
    pub reward: f64,
    /// Index of x_{n+1} in the episode's states; `None`: terminal.
    pub next: Option<usize>,
}

/// One episode's samples.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Episode {
    pub states: Vec<StoredState>,
    pub samples: Vec<Sample>,
    pub ret: f64,
}

/// Fitted Q iteration without ports.
#[derive(Clone, Debug)]
pub struct FittedQ {
    pub gamma: f64,
    pub alpha: f64,
    pub top_episodes: usize,
    pub epochs: usize,
    /// ρ of the reward-deviation filter (0: off).
    pub min_deviation_rate: f64,
    /// Drop stored episodes that fall below the filter's bar as it rises.
    pub eliminate_by_deviation: bool,
    /// The largest standard deviation of an episode's rewards offered so far.
    pub max_deviation: f64,
    /// The best episodes so far, highest return first (ties: the earlier first).
    pub best: Vec<Episode>,
    targets: Vec<f64>,
    grad: Gradient,
    scratch: Action,
}

impl FittedQ {
    pub fn new(gamma: f64, alpha: f64, top_episodes: usize, epochs: usize) -> Self {
        Self {
            gamma,
            alpha,
            top_episodes,
            epochs,
            min_deviation_rate: 0.0,
            eliminate_by_deviation: true,
            max_deviation: 0.0,
            best: Vec::new(),
            targets: Vec::new(),
            grad: Gradient::default(),
            scratch: Action::default(),
        }
    }

    /// Offers a finished episode to the store of the best `top_episodes`.
    pub fn add_episode(&mut self, episode: Episode) {
        if episode.samples.is_empty() || self.top_episodes == 0 {
            return;
        }
        if self.min_deviation_rate > 0.0 {
            let deviation = reward_deviation(&episode);
            self.max_deviation = self.max_deviation.max(deviation);
            let bar = self.min_deviation_rate * self.max_deviation;
            if self.eliminate_by_deviation {
                self.best.retain(|e| reward_deviation(e) >= bar);
            }
            if deviation <= bar && episode.samples.len() > 1 {
                return;
            }
        }
        let at = self
            .best
            .iter()
            .position(|e| e.ret < episode.ret)
            .unwrap_or(self.best.len());
        if at < self.top_episodes {
            self.best.insert(at, episode);
            self.best.truncate(self.top_episodes);
        }
    }

    pub fn sample_count(&self) -> usize {
        self.best.iter().map(|e| e.samples.len()).sum()
    }

    /// One iteration (2)(3) over the stored samples; returns the mean squared error of the fit
    /// before it.
    pub fn iterate(&mut self, fa: &mut dyn ActionValue) -> f64 {
        self.targets.clear();
        for ep in &self.best {
            for s in &ep.samples {
                let v = s.next.map_or(0.0, |n| {
                    let st = &ep.states[n];
                    fa.greedy(&st.x, st.sel.as_deref(), &mut self.scratch)
                });
                self.targets.push(s.reward + self.gamma * v);
            }
        }
        let n = fa.num_params();
        let mut sq = 0.0;
        for epoch in 0..self.epochs {
            let mut t = 0;
            for ep in &self.best {
                for s in &ep.samples {
                    let x = &ep.states[s.x].x;
                    self.grad.reset(n);
                    let err = self.targets[t] - fa.gradient(x, &s.u, &mut self.grad, 0);
                    t += 1;
                    if epoch == 0 {
                        sq += err * err;
                    }
                    for r in &self.grad.ranges {
                        fa.add_scaled(self.alpha * err, &self.grad.values, r.clone());
                    }
                }
            }
        }
        sq / self.targets.len().max(1) as f64
    }
}

/// The standard deviation (population) of an episode's per-action rewards.
pub fn reward_deviation(episode: &Episode) -> f64 {
    let n = episode.samples.len() as f64;
    if n == 0.0 {
        return 0.0;
    }
    let mean = episode.samples.iter().map(|s| s.reward).sum::<f64>() / n;
    let sq = episode
        .samples
        .iter()
        .map(|s| s.reward * s.reward)
        .sum::<f64>()
        / n;
    (sq - mean * mean).max(0.0).sqrt()
}

/// FittedQ's ports.
#[derive(Ports)]
enum Port {
    /// The task's episode slots; to "learn" the pending transition is to store it as a sample.
    #[port(flatten)]
    Episode(EpisodePort),
    /// a state of the task (as the learner sees it)
    #[port(slot, Vector, required)]
    State,
    /// the action taken in the last state (the learner's action)
    #[port(slot, Action, required)]
    Action,
    /// close the episode; every `interval` episodes run one iteration (connect the manager's episode_end)
    #[port(slot, Int, required)]
    EpisodeEnd,
    /// P(x) of the current state, stored with it
    #[port(input, IntList)]
    Selectable,
    /// state → features, as for the learner
    #[port(fn_in, Vector -> Vector)]
    Features,
    /// the FA to fit (the same one the learner uses)
    #[port(fn_in, Unit -> FaRef::port_type(), required)]
    Fa,
    /// iterations done
    #[port(out, Int)]
    Iterations,
    /// mean squared error against the targets before the last iteration
    #[port(out, Real)]
    FitError,
}

/// FittedQ's configuration.
#[derive(skyrs_api::ModuleConfig, serde::Deserialize)]
struct Cfg {
    /// discount factor γ of eq. 3
    #[config(default = 0.95)]
    gamma: f64,
    /// step size of the least-squares gradient descent
    #[config(default = 0.05)]
    alpha: f64,
    /// N_FQI: episodes between iterations
    #[config(default = 3)]
    interval: i64,
    /// N_smp: iterate over the samples of this many best episodes
    #[config(default = 10)]
    top_episodes: i64,
    /// gradient-descent passes over the samples per iteration
    #[config(default = 1)]
    epochs: i64,
    /// ρ: use an episode only if the standard deviation of its per-action rewards exceeds ρ times the largest seen (SkyAI's MinRewardDeviationRate; 0: off)
    #[config(default = 0.0)]
    min_reward_deviation_rate: f64,
    /// with ρ > 0, also drop stored episodes that fall below the bar as it rises (SkyAI's EliminateSampleByDeviation)
    #[config(default = true)]
    eliminate_by_deviation: bool,
}

pub fn spec() -> ModuleSpec {
    ModuleSpec::declare::<Port, Cfg>(
        "FittedQ",
        "Fitted Q iteration (paper eqs. 2, 3) beside a learner on the same FA: records the four-tuples of each episode (connect the task's state/reward/end_of_episode and the learner's action), and every `interval` episodes fits the FA once to R + γ max_u Q(x', u) over the samples of the `top_episodes` best episodes by return.",
    )
}

pub fn build(args: &BuildArgs) -> Result<Box<dyn Module>, ConfigError> {
    let cfg = Cfg::from_config(args.config)?;
    if !(0.0..1.0).contains(&cfg.min_reward_deviation_rate) {
        return Err(ConfigError::at(
            "min_reward_deviation_rate",
            "must be in [0, 1)",
        ));
    }
    if !(0.0..=1.0).contains(&cfg.gamma) {
        return Err(ConfigError::at("gamma", "must be in [0, 1]"));
    }
    for (k, v) in [
        ("interval", cfg.interval),
        ("top_episodes", cfg.top_episodes),
        ("epochs", cfg.epochs),
    ] {
        if v < 1 {
            return Err(ConfigError::at(k, "must be at least 1"));
        }
    }
    let mut fqi = FittedQ::new(
        cfg.gamma,
        cfg.alpha,
        cfg.top_episodes as usize,
        cfg.epochs as usize,
    );
    fqi.min_deviation_rate = cfg.min_reward_deviation_rate;
    fqi.eliminate_by_deviation = cfg.eliminate_by_deviation;
    Ok(Box::new(FqiModule {
        fqi,
        interval: cfg.interval as u64,
        fa: None,
        current: Episode::default(),
        pending: PendingTransition::default(),
        episodes: 0,
        iterations: 0,
        obs: Observed::default(),
    }))
}

pub struct FqiModule {
    fqi: FittedQ,
    interval: u64,
    fa: Option<FaRef>,
    current: Episode,
    /// (index of the state, action taken there) awaiting the next state, and the reward since.
    pending: PendingTransition<usize, Action>,
    episodes: u64,
    iterations: i64,
    obs: Observed,
}

impl Module for FqiModule {
    /// The basis's features are the FA's.
    fn shapes(&self) -> Vec<PortShape> {
        vec![
            PortShape::of(Port::Features).var("len", "features"),
            PortShape::of(Port::Fa).var("features", "features"),
        ]
    }

    /// The stored best episodes and the counters (checkpoints are at episode boundaries).
    fn save_state(&self) -> Option<serde_json::Value> {
        Some(serde_json::json!({
            "episodes": self.episodes,
            "iterations": self.iterations,
            "max_deviation": self.fqi.max_deviation,
            "best": self.fqi.best.iter().map(episode_to_json).collect::<Vec<_>>(),
        }))
    }

    fn load_state(&mut self, state: &serde_json::Value) -> Result<(), ModuleError> {
        let bad = |e: serde_json::Error| ModuleError::new(format!("bad checkpoint: {e}"));
        let episodes = serde_json::from_value(state["episodes"].clone()).map_err(bad)?;
        let iterations = serde_json::from_value(state["iterations"].clone()).map_err(bad)?;
        let best: Vec<serde_json::Value> =
            serde_json::from_value(state["best"].clone()).map_err(bad)?;
        let best: Vec<Episode> = best
            .iter()
            .map(episode_from_json)
            .collect::<Result<_, _>>()
            .map_err(bad)?;
        // A sample pointing past its episode's states would index out of bounds in the fit.
        if best.len() > self.fqi.top_episodes {
            return Err(ModuleError::new(format!(
                "bad checkpoint: `best` holds {} episodes, more than `top_episodes` = {}",
                best.len(),
                self.fqi.top_episodes
            )));
        }
        for (e, episode) in best.iter().enumerate() {
            let n = episode.states.len();
            for (i, sample) in episode.samples.iter().enumerate() {
                if sample.x >= n || sample.next.is_some_and(|next| next >= n) {
                    return Err(ModuleError::new(format!(
                        "bad checkpoint: `best[{e}].samples[{i}]` refers to a state the episode does not store (it stores {n})"
                    )));
                }
            }
        }
        // Checkpoints written before the reward-deviation filter existed have no deviation:
        // 0 is what it was.
        let max_deviation = state["max_deviation"].as_f64().unwrap_or(0.0);
        if !(max_deviation >= 0.0 && max_deviation.is_finite()) {
            return Err(ModuleError::new(format!(
                "bad checkpoint: `max_deviation` is {max_deviation}, not a finite deviation"
            )));
        }
        self.fqi.best = best;
        self.fqi.max_deviation = max_deviation;
        self.episodes = episodes;
        self.iterations = iterations;
        Ok(())
    }

    fn start(&mut self, ctx: &mut dyn Context) -> Result<(), ModuleError> {
        self.fa = Some(FaRef::fetch(ctx, Port::Fa)?);
        ctx.set(Port::Iterations, 0i64);
        Ok(())
    }

    fn on_signal(
        &mut self,
        slot: usize,
        value: &Value,
        ctx: &mut dyn Context,
    ) -> Result<(), ModuleError> {
        match Port::of(slot)? {
            Port::Episode(port) => match self.pending.on_signal(port, value)? {
                EpisodeEvent::Started(_) => self.current = Episode::default(),
                EpisodeEvent::Rewarded(r) => self.current.ret += r,
                EpisodeEvent::Terminal(t) => self.current.samples.push(Sample {
                    x: *t.state,
                    u: std::mem::take(t.action),
                    reward: t.reward,
                    next: None,
                }),
                EpisodeEvent::Ended => {}
            },
            Port::State => {
                self.obs
                    .observe(value, ctx, Port::Features, Port::Selectable)?;
                let idx = self.current.states.len();
                self.current.states.push(StoredState {
                    x: std::mem::take(&mut self.obs.x),
                    sel: self.obs.sel().map(<[i64]>::to_vec),
                });
                if let Some(t) = self.pending.next_state() {
                    self.current.samples.push(Sample {
                        x: *t.state,
                        u: std::mem::take(t.action),
                        reward: t.reward,
                        next: Some(idx),
                    });
                }
                // The action answering this state arrives next.
                self.pending.set_pending(idx, Action::default());
            }
            Port::Action => {
                let a: &Action = expect(Port::Action, value)?;
                if let Some((_, u)) = self.pending.pending_mut() {
                    u.clone_from(a);
                }
            }
            Port::EpisodeEnd => {
                self.fqi.add_episode(std::mem::take(&mut self.current));
                self.episodes += 1;
                if self.episodes.is_multiple_of(self.interval)
                    && !ctx.run_info().greedy
                    && self.fqi.sample_count() > 0
                {
                    let handle = self.fa.as_ref().expect("started");
                    let err = self.fqi.iterate(&mut *handle.lock());
                    self.iterations += 1;
                    ctx.set(Port::Iterations, self.iterations);
                    ctx.set(Port::FitError, err);
                }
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

    /// A 4-state deterministic MDP with 2 actions: action 1 moves right (reward 0, from state 3:
    /// reward 1 and terminal), action 0 stays (reward 0.1, state 3 to 0). Features one-hot, so
    /// the FA can represent Q exactly; FQI over every (x, u) must reach the value-iteration Q.
    #[test]
    #[allow(clippy::needless_range_loop)] // (s, a) index Q as in the equations
    fn reaches_the_value_iteration_q() {
        let gamma = 0.9;
        let step = |s: usize, a: usize| -> (f64, Option<usize>) {
            match (s, a) {
                (3, 1) => (1.0, None),
                (s, 1) => (0.0, Some(s + 1)),
                (3, _) => (0.1, Some(0)),
                (s, _) => (0.1, Some(s)),
            }
        };
        // value iteration
        let mut q = [[0.0f64; 2]; 4];
        for _ in 0..2000 {
            let mut nq = q;
            for s in 0..4 {
                for a in 0..2 {
                    let (r, n) = step(s, a);
                    nq[s][a] = r + gamma * n.map_or(0.0, |n| q[n][0].max(q[n][1]));
                }
            }
            q = nq;
        }
        let one_hot = |s: usize| {
            (0..4)
                .map(|i| f64::from(u8::from(i == s)))
                .collect::<Vec<_>>()
        };
        let mut ep = Episode::default();
        for s in 0..4 {
            ep.states.push(StoredState {
                x: one_hot(s),
                sel: None,
            });
        }
        for s in 0..4 {
            for a in 0..2 {
                let (r, n) = step(s, a);
                ep.samples.push(Sample {
                    x: s,
                    u: Action::discrete(0, a),
                    reward: r,
                    next: n,
                });
            }
        }
        let mut fqi = FittedQ::new(gamma, 0.05, 10, 20);
        fqi.add_episode(ep);
        let mut fa = LinearFa::new(4, 2, 0.0);
        for _ in 0..400 {
            fqi.iterate(&mut fa);
        }
        let mut worst: f64 = 0.0;
        for s in 0..4 {
            for a in 0..2 {
                worst = worst.max((fa.theta[a * 4 + s] - q[s][a]).abs());
            }
        }
        eprintln!("FQI: max |Q_FQI − Q_VI| = {worst:.2e}");
        assert!(worst < 1e-3, "max |Q_FQI − Q_VI| = {worst}");
    }

    /// The module assembles four-tuples from the task protocol and iterates every `interval`.
    #[test]
    fn module_records_four_tuples_by_the_task_protocol() {
        use skyrs_api::ConfigValue;
        let fa = FaRef::new(LinearFa::new(1, 2, 0.0));
        let mut m = skyrs_api::testing::build_with_defaults(
            &spec(),
            build,
            "fqi",
            &[("interval", ConfigValue::Int(2))],
        );
        let handle = fa.clone();
        let mut ctx =
            skyrs_api::testing::TestContext::new().on_call(
                move |port, arg| match Port::from_index(port) {
                    Some(Port::Fa) => Ok(handle.to_value()),
                    Some(Port::Features) => Ok(arg.clone()),
                    _ => unreachable!(),
                },
            );
        m.start(&mut ctx).unwrap();
        let x = |v: f64| Value::Vector(vec![v]);
        let act = |i: usize| Value::from(Action::discrete(0, i));
        let mut send = |slot: Port, v: Value, ctx: &mut skyrs_api::testing::TestContext| {
            m.on_signal(slot.index(), &v, ctx).unwrap()
        };
        // episode 0, terminal: x0 -a1-> (r 1) x1 -a0-> (r 2) end
        send(
            Port::Episode(EpisodePort::EpisodeStart),
            Value::Int(0),
            &mut ctx,
        );
        send(Port::State, x(1.0), &mut ctx);
        send(Port::Action, act(1), &mut ctx);
        send(
            Port::Episode(EpisodePort::Reward),
            Value::Real(1.0),
            &mut ctx,
        );
        send(Port::State, x(0.5), &mut ctx);
        send(Port::Action, act(0), &mut ctx);
        send(
            Port::Episode(EpisodePort::Reward),
            Value::Real(2.0),
            &mut ctx,
        );
        send(
            Port::Episode(EpisodePort::EndOfEpisode),
            Value::Bool(true),
            &mut ctx,
        );
        send(Port::EpisodeEnd, Value::Int(0), &mut ctx);
        assert_eq!(
            fa.lock().params(),
            vec![0.0, 0.0],
            "no iteration after 1 of 2 episodes"
        );
        // episode 1, cut off: the action answering the last state is dropped
        send(
            Port::Episode(EpisodePort::EpisodeStart),
            Value::Int(1),
            &mut ctx,
        );
        send(Port::State, x(1.0), &mut ctx);
        send(Port::Action, act(0), &mut ctx);
        send(
            Port::Episode(EpisodePort::Reward),
            Value::Real(-1.0),
            &mut ctx,
        );
        send(Port::State, x(1.0), &mut ctx);
        send(Port::Action, act(0), &mut ctx);
        send(
            Port::Episode(EpisodePort::EndOfEpisode),
            Value::Bool(false),
            &mut ctx,
        );
        send(Port::EpisodeEnd, Value::Int(1), &mut ctx);
        let state = m.save_state().unwrap();
        let best: Vec<Episode> = state["best"]
            .as_array()
            .unwrap()
            .iter()
            .map(|e| episode_from_json(e).unwrap())
            .collect();
        assert_eq!(best.len(), 2);
        assert_eq!(best[0].ret, 3.0);
        let s0 = &best[0].samples;
        assert_eq!(s0.len(), 2);
        assert_eq!((s0[0].u.index, s0[0].reward, s0[0].next), (1, 1.0, Some(1)));
        assert_eq!((s0[1].u.index, s0[1].reward, s0[1].next), (0, 2.0, None));
        assert_eq!(best[1].samples.len(), 1, "cut off: one complete tuple");
        assert_eq!(state["iterations"], 1);
        assert_ne!(fa.lock().params(), vec![0.0, 0.0]);
    }

    /// SkyAI's reward-deviation filter with ρ = 0.2, by hand: rewards (−1, 1) have σ = 1,
    /// (−0.1, −0.1) σ = 0, (0, 10) σ = 5, (−2, 0) σ = 1.
    #[test]
    fn reward_deviation_filter_drops_flat_episodes() {
        let ep = |rewards: &[f64]| Episode {
            states: vec![],
            samples: rewards
                .iter()
                .map(|&reward| Sample {
                    x: 0,
                    u: Action::default(),
                    reward,
                    next: None,
                })
                .collect(),
            ret: rewards.iter().sum(),
        };
        assert_eq!(reward_deviation(&ep(&[-1.0, 1.0])), 1.0);
        assert_eq!(reward_deviation(&ep(&[0.0, 10.0])), 5.0);
        let mut f = FittedQ::new(0.9, 0.05, 10, 1);
        f.min_deviation_rate = 0.2;
        f.add_episode(ep(&[-1.0, 1.0])); // max σ 1, bar 0.2: kept
        f.add_episode(ep(&[-0.1, -0.1])); // σ 0 ≤ 0.2: not stored, though its return is higher
        assert_eq!(f.best.len(), 1);
        f.add_episode(ep(&[0.0, 10.0])); // max σ 5, bar 1: the σ = 1 episode (1 < 1? no) stays
        assert_eq!(f.best.len(), 2);
        f.add_episode(ep(&[0.0, 12.0])); // max σ 6, bar 1.2: the σ = 1 episode is dropped
        let rets: Vec<f64> = f.best.iter().map(|e| e.ret).collect();
        assert_eq!(rets, vec![12.0, 10.0]);
        assert_eq!(f.max_deviation, 6.0);
        f.add_episode(ep(&[-2.0, 0.0])); // σ 1 ≤ 1.2: not stored
        assert_eq!(f.best.len(), 2);
        // Without elimination the stored σ = 1 episode would have stayed.
        let mut g = FittedQ::new(0.9, 0.05, 10, 1);
        g.min_deviation_rate = 0.2;
        g.eliminate_by_deviation = false;
        for e in [ep(&[-1.0, 1.0]), ep(&[0.0, 12.0])] {
            g.add_episode(e);
        }
        assert_eq!(g.best.len(), 2);
    }

    #[test]
    fn keeps_the_best_episodes() {
        let mut f = FittedQ::new(0.9, 0.05, 2, 1);
        let ep = |ret: f64| Episode {
            states: vec![],
            samples: vec![Sample {
                x: 0,
                u: Action::default(),
                reward: ret,
                next: None,
            }],
            ret,
        };
        f.add_episode(ep(1.0));
        f.add_episode(ep(3.0));
        f.add_episode(ep(2.0));
        f.add_episode(ep(0.5));
        let rets: Vec<f64> = f.best.iter().map(|e| e.ret).collect();
        assert_eq!(rets, vec![3.0, 2.0]);
    }
}
