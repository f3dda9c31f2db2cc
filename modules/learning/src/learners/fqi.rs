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

/// A stored state's features as one string of their f64 bits, 16 hex digits each. A
/// checkpoint holds thousands of states of hundreds of features; as JSON numbers, one value
/// each, writing the checkpoint of the ten best 75 s walking episodes took ≈ 0.6 s at every
/// episode boundary, as one string per state a small fraction of that (docs/performance.md).
fn bits_to_hex(xs: &[f64]) -> String {
    const DIGITS: &[u8; 16] = b"0123456789abcdef";
    let mut out = String::with_capacity(16 * xs.len());
    for x in xs {
        let bits = x.to_bits();
        for shift in (0..16).rev() {
            out.push(DIGITS[((bits >> (4 * shift)) & 0xf) as usize] as char);
        }
    }
    out
}

/// The inverse of [`bits_to_hex`]; `None` for a string that is not one.
fn hex_to_bits(hex: &str) -> Option<Vec<f64>> {
    // Hex digits only: `from_str_radix` alone would also take a sign.
    if !hex.bytes().all(|b| b.is_ascii_hexdigit()) || !hex.len().is_multiple_of(16) {
        return None;
    }
    (0..hex.len() / 16)
        .map(|i| {
            u64::from_str_radix(&hex[16 * i..16 * i + 16], 16)
                .ok()
                .map(f64::from_bits)
        })
        .collect()
}

/// An episode by columns: every state's features in one hex string (`x_bits`, cut by
/// `x_lens`), and each field of the samples as one list. An object per state and per sample
/// (the layout `episode_from_json` also reads) costs a map and its keys each, which made
/// copying the stored episodes for a checkpoint most of the checkpoint's time.
fn episode_to_json(e: &Episode) -> serde_json::Value {
    use serde_json::Value as J;
    let all: Vec<f64> = e.states.iter().flat_map(|s| s.x.iter().copied()).collect();
    let column = |f: &dyn Fn(&Sample) -> J| J::Array(e.samples.iter().map(f).collect());
    serde_json::json!({
        "ret": e.ret,
        "x_bits": bits_to_hex(&all),
        "x_lens": e.states.iter().map(|s| s.x.len()).collect::<Vec<_>>(),
        "sel": e.states.iter().map(|s| s.sel.as_ref().map_or(J::Null, |sel| sel.as_slice().into())).collect::<Vec<_>>(),
        "sample_x": column(&|s| s.x.into()),
        "sample_space": column(&|s| s.u.space.into()),
        "sample_index": column(&|s| s.u.index.into()),
        "sample_params": column(&|s| s.u.params.as_slice().into()),
        "sample_reward": column(&|s| s.reward.into()),
        "sample_next": column(&|s| s.next.map_or(J::Null, Into::into)),
    })
}

/// Reads [`episode_to_json`]'s columns.
fn episode_from_columns(v: &serde_json::Value) -> Result<Episode, serde_json::Error> {
    use serde::Deserialize;
    use serde::de::Error;
    let hex = v["x_bits"]
        .as_str()
        .ok_or_else(|| serde_json::Error::custom("`x_bits` is not a string"))?;
    let all = hex_to_bits(hex)
        .ok_or_else(|| serde_json::Error::custom("`x_bits` is not hex f64 bits"))?;
    let lens = Vec::<usize>::deserialize(&v["x_lens"])?;
    let sel = Vec::<Option<Vec<i64>>>::deserialize(&v["sel"])?;
    if lens.iter().try_fold(0usize, |a, &n| a.checked_add(n)) != Some(all.len())
        || sel.len() != lens.len()
    {
        return Err(serde_json::Error::custom(
            "`x_lens` and `sel` do not match the stored features",
        ));
    }
    let mut at = 0;
    let states = lens
        .iter()
        .zip(sel)
        .map(|(&n, sel)| {
            at += n;
            StoredState {
                x: all[at - n..at].to_vec(),
                sel,
            }
        })
        .collect();
    let x = Vec::<usize>::deserialize(&v["sample_x"])?;
    let space = Vec::<usize>::deserialize(&v["sample_space"])?;
    let index = Vec::<usize>::deserialize(&v["sample_index"])?;
    let params = Vec::<Vec<f64>>::deserialize(&v["sample_params"])?;
    let reward = Vec::<f64>::deserialize(&v["sample_reward"])?;
    let next = Vec::<Option<usize>>::deserialize(&v["sample_next"])?;
    let n = x.len();
    if [
        space.len(),
        index.len(),
        params.len(),
        reward.len(),
        next.len(),
    ] != [n; 5]
    {
        return Err(serde_json::Error::custom(
            "the sample columns differ in length",
        ));
    }
    let samples = (0..n)
        .zip(params)
        .map(|(i, params)| Sample {
            x: x[i],
            u: Action {
                space: space[i],
                index: index[i],
                params,
            },
            reward: reward[i],
            next: next[i],
        })
        .collect();
    Ok(Episode {
        ret: f64::deserialize(&v["ret"])?,
        states,
        samples,
    })
}

fn episode_from_json(v: &serde_json::Value) -> Result<Episode, serde_json::Error> {
    use serde::Deserialize;
    use serde::de::Error;
    if v.get("x_lens").is_some() {
        return episode_from_columns(v);
    }
    /// The layout of earlier checkpoints, an object per state and per sample: `x_bits`, or
    /// `x`, a list of numbers, in the oldest.
    #[derive(serde::Deserialize)]
    struct S {
        #[serde(default)]
        x: Option<Vec<f64>>,
        #[serde(default)]
        x_bits: Option<String>,
        sel: Option<Vec<i64>>,
    }
    #[derive(serde::Deserialize)]
    struct T {
        x: usize,
        space: usize,
        index: usize,
        params: Vec<f64>,
        reward: f64,
        next: Option<usize>,
    }
    // Read from borrowed values: a clone of the stored episodes would double the work.
    let states = Vec::<S>::deserialize(&v["states"])?;
    let samples = Vec::<T>::deserialize(&v["samples"])?;
    let states = states
        .into_iter()
        .map(|s| {
            let x = match (s.x_bits, s.x) {
                (Some(hex), _) => hex_to_bits(&hex)
                    .ok_or_else(|| serde_json::Error::custom("`x_bits` is not hex f64 bits"))?,
                (None, Some(x)) => x,
                (None, None) => return Err(serde_json::Error::missing_field("x_bits")),
            };
            Ok(StoredState { x, sel: s.sel })
        })
        .collect::<Result<Vec<_>, serde_json::Error>>()?;
    Ok(Episode {
        ret: f64::deserialize(&v["ret"])?,
        states,
        samples: samples
            .into_iter()
            .map(|t| Sample {
                x: t.x,
                u: Action {
                    space: t.space,
                    index: t.index,
                    params: t.params,
                },
                reward: t.reward,
                next: t.next,
            })
            .collect(),
    })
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

    #[test]
    fn stored_episodes_round_trip_through_json() {
        let ep = Episode {
            ret: 1.5,
            states: vec![
                StoredState {
                    x: vec![0.25, 0.75],
                    sel: Some(vec![1, 2]),
                },
                StoredState {
                    x: vec![1.0, 0.0],
                    sel: None,
                },
            ],
            samples: vec![Sample {
                x: 0,
                u: Action {
                    space: 2,
                    index: 4,
                    params: vec![0.1, -0.1],
                },
                reward: 1.5,
                next: Some(1),
            }],
        };
        let columns = episode_to_json(&ep);
        assert_eq!(columns["x_lens"], serde_json::json!([2, 2]));
        assert_eq!(columns["sample_next"], serde_json::json!([1]));
        assert_eq!(episode_from_json(&columns).unwrap(), ep);
        // Columns that do not fit each other are refused, not cut.
        let mut bad = columns.clone();
        bad["x_lens"] = serde_json::json!([2, 3]);
        assert!(episode_from_json(&bad).is_err());
        let mut bad = columns.clone();
        bad["sample_reward"] = serde_json::json!([]);
        assert!(episode_from_json(&bad).is_err());
        // The layouts of earlier checkpoints, an object per state and per sample, with the
        // features as bits or (the oldest) as numbers, still load.
        let sample = serde_json::json!({ "x": 0, "space": 2, "index": 4, "params": [0.1, -0.1], "reward": 1.5, "next": 1 });
        let objects = |x_of: &dyn Fn(&StoredState) -> (&'static str, serde_json::Value)| {
            let states: Vec<serde_json::Value> = ep
                .states
                .iter()
                .map(|s| {
                    let (k, v) = x_of(s);
                    serde_json::json!({ k: v, "sel": s.sel })
                })
                .collect();
            serde_json::json!({ "ret": 1.5, "states": states, "samples": [sample.clone()] })
        };
        let bits = objects(&|s| ("x_bits", bits_to_hex(&s.x).into()));
        assert_eq!(episode_from_json(&bits).unwrap(), ep);
        let numbers = objects(&|s| ("x", serde_json::json!(s.x)));
        assert_eq!(episode_from_json(&numbers).unwrap(), ep);
    }

    #[test]
    fn features_round_trip_bit_for_bit_as_hex() {
        let xs = [0.1 + 0.2, -0.0, 5e-324, f64::MAX, -1.0 / 3.0, f64::INFINITY];
        let hex = bits_to_hex(&xs);
        assert_eq!(&hex[..16], "3fd3333333333334", "0.1 + 0.2");
        assert_eq!(&hex[16..32], "8000000000000000", "-0");
        let back = hex_to_bits(&hex).unwrap();
        assert!(
            back.iter()
                .zip(&xs)
                .all(|(a, b)| a.to_bits() == b.to_bits())
        );
        let nan = hex_to_bits(&bits_to_hex(&[f64::NAN])).unwrap();
        assert_eq!(nan[0].to_bits(), f64::NAN.to_bits());
        assert!(hex_to_bits("3fd333333333333").is_none(), "15 digits");
        assert!(hex_to_bits("3fd333333333333g").is_none(), "not hex");
        assert!(hex_to_bits("é3fd33333333333").is_none(), "not ASCII");
        assert!(hex_to_bits("+fd3333333333334").is_none(), "a sign");
        assert_eq!(hex_to_bits(""), Some(vec![]));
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
