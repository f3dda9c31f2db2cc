//! The interface between function approximators and learners.
//!
//! A function approximator (FA) module owns its parameters θ and hands out a shared handle,
//! [`FaRef`], through a function port `fa` (`() -> FaRef`). A learner calls that port once in
//! `start` (the engine starts callees before callers, so the FA exists by then) and from then on
//! works on the FA directly through the [`ActionValue`] trait: no port traffic, no θ-sized
//! values travel per step. Several learners may hold the same handle (Q(λ) and fitted Q
//! iteration share one FA, as in the paper); the structured FA holds the handles of its sub-FAs.
//!
//! The FA's input `x` is a feature vector (e.g. NGnet's φ(x)); the learner maps the task's state
//! to it. `sel` is the selectable set P(x) (sub-space indices for the structured FA, action
//! indices for a discrete FA; `None`: everything is selectable).

pub mod action_grid;
pub mod linear;
pub mod structured;
pub mod wire_fitting;

use skyrs_api::{
    Action, ConfigError, Context, ModuleError, ModuleRng, PortContext, PortShape, PortType, Ports,
    Value,
};
use std::ops::Range;
use std::sync::{Arc, Mutex, MutexGuard};

/// An action-value function Q(x, u) with parameters θ.
pub trait ActionValue: Send {
    /// |θ|.
    fn num_params(&self) -> usize;
    /// Length of the feature vector `x` it expects.
    fn feature_len(&self) -> usize;
    /// The weight of this FA's action set in the weighted Boltzmann selection (10): |U| for a
    /// discrete set, the number of wires for wire-fitting.
    fn size_weight(&self) -> f64;
    /// |U| of a discrete action set; `None` for a continuous or structured one.
    fn discrete_actions(&self) -> Option<usize> {
        None
    }
    /// Q(x, u).
    fn value(&mut self, x: &[f64], u: &Action) -> f64;
    /// Writes the greedy action argmax_u Q(x, u) over `sel` into `out`; returns max_u Q(x, u).
    fn greedy(&mut self, x: &[f64], sel: Option<&[i64]>, out: &mut Action) -> f64;
    /// Writes an exploratory action (temperature `tau`) into `out`; returns its Q(x, u).
    fn select(
        &mut self,
        x: &[f64],
        sel: Option<&[i64]>,
        tau: f64,
        rng: &mut ModuleRng,
        out: &mut Action,
    ) -> f64;
    /// [`select`](Self::select), also writing into `why` the alternatives it chose among (for
    /// decision logs). It must draw from `rng` exactly as `select` does, so that switching a
    /// log on never changes a run. The default explains nothing.
    #[allow(clippy::too_many_arguments)] // select's arguments plus the explanation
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
        self.select(x, sel, tau, rng, out)
    }
    /// Writes ∇θ Q(x, u) into `grad` at `offset` (only the nonzero blocks, recorded as ranges)
    /// and returns Q(x, u), which it computes on the way.
    fn gradient(&mut self, x: &[f64], u: &Action, grad: &mut Gradient, offset: usize) -> f64;
    /// θ_i += scale · delta_i for i in `range` (`delta` has length `num_params()`).
    fn add_scaled(&mut self, scale: f64, delta: &[f64], range: Range<usize>);
    /// θ, flattened in the FA's documented order.
    fn params(&self) -> Vec<f64>;
    fn set_params(&mut self, params: &[f64]) -> Result<(), String>;
}

/// One alternative of an exploratory selection, with the value and probability it had.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Alternative {
    /// The sub-space (structured FA) it belongs to; 0 for a flat FA.
    pub space: usize,
    /// The action (or wire) index within that sub-space. At stage 0 of a structured FA, the
    /// candidate the sub-space proposed.
    pub index: usize,
    /// Q(x, u) of the alternative.
    pub value: f64,
    /// The probability it had of being drawn at its stage.
    pub prob: f64,
    /// 0: the final draw (among sub-spaces for a structured FA, among actions for a flat FA);
    /// 1: the draw inside a sub-space that proposed its candidate (eq. 10's first stage).
    pub stage: u8,
}

/// The probabilities of a Boltzmann draw at temperature `tau`, greedy (one-hot at the first
/// maximum) where `select` is greedy.
pub fn selection_probabilities(values: &[f64], weights: Option<&[f64]>, tau: f64) -> Vec<f64> {
    if tau <= 1e-12 {
        let best = skyrs_modules_core::select::argmax(values);
        return (0..values.len())
            .map(|i| f64::from(u8::from(i == best)))
            .collect();
    }
    skyrs_modules_core::select::boltzmann_probabilities(values, weights, tau)
}

/// Appends one alternative per value of a flat draw at `stage`.
pub fn push_alternatives(
    why: &mut Vec<Alternative>,
    space: usize,
    indices: impl Iterator<Item = usize>,
    values: &[f64],
    probs: &[f64],
    stage: u8,
) {
    why.extend(
        indices
            .zip(values.iter().zip(probs))
            .map(|(index, (&value, &prob))| Alternative {
                space,
                index,
                value,
                prob,
                stage,
            }),
    );
}

/// A sparse-by-blocks gradient in a dense buffer: `values` has length |θ|; only `ranges` are
/// nonzero, so clearing and applying cost the touched size, not |θ|.
///
/// The FA also says, per block, whether a replacing eligibility trace may replace it
/// (`accumulating[i]` false) or must accumulate it as printed in (1d) (true): replacing suits
/// weights of nonnegative features, not parameters such as wire-fitting's wire positions U_i,
/// whose gradient changes sign from step to step.
#[derive(Clone, Debug, Default)]
pub struct Gradient {
    pub values: Vec<f64>,
    pub ranges: Vec<Range<usize>>,
    /// Per range: whether traces accumulate it even when they replace elsewhere.
    pub accumulating: Vec<bool>,
}

impl Gradient {
    pub fn new(len: usize) -> Self {
        Self {
            values: vec![0.0; len],
            ranges: Vec::new(),
            accumulating: Vec::new(),
        }
    }

    /// Zeroes the touched ranges and makes the buffer `len` long.
    pub fn reset(&mut self, len: usize) {
        for r in self.ranges.drain(..) {
            self.values[r].fill(0.0);
        }
        self.accumulating.clear();
        if self.values.len() != len {
            self.values.clear();
            self.values.resize(len, 0.0);
        }
    }

    /// The block at `range`, recorded as touched, for the FA to fill.
    pub fn block(&mut self, range: Range<usize>) -> &mut [f64] {
        self.touch(range.clone(), false);
        &mut self.values[range]
    }

    /// Records `range` as touched (the FA fills `values` itself); `accumulating`: see the type.
    /// A block that continues the last one under the same rule extends it, so an FA may touch
    /// its parts one by one and the learners still walk as few ranges as there are rules.
    pub fn touch(&mut self, range: Range<usize>, accumulating: bool) {
        if let (Some(last), Some(&rule)) = (self.ranges.last_mut(), self.accumulating.last())
            && rule == accumulating
            && last.end == range.start
        {
            last.end = range.end;
            return;
        }
        self.ranges.push(range);
        self.accumulating.push(accumulating);
    }

    /// The gradient as a dense vector (tests).
    pub fn dense(&self) -> Vec<f64> {
        self.values.clone()
    }
}

/// A shared handle to an FA module's function approximator.
#[derive(Clone)]
pub struct FaRef(pub Arc<Mutex<dyn ActionValue>>);

impl FaRef {
    pub fn new(fa: impl ActionValue + 'static) -> Self {
        Self(Arc::new(Mutex::new(fa)))
    }

    /// Locks the FA. A poisoned lock (a panic elsewhere) is taken over: the FA's data are plain
    /// numbers with no invariant a panic could break halfway.
    pub fn lock(&self) -> MutexGuard<'_, dyn ActionValue + 'static> {
        self.0.lock().unwrap_or_else(|e| e.into_inner())
    }

    pub fn port_type() -> PortType {
        PortType::object::<FaRef>()
    }

    pub fn to_value(&self) -> Value {
        Value::Object(Arc::new(self.clone()))
    }

    /// Calls function input `port` of the calling module and takes the handle it returns.
    pub fn fetch<P: Ports>(ctx: &mut dyn Context, port: P) -> Result<FaRef, ModuleError> {
        Self::fetch_at(ctx, port, 0)
    }

    /// As [`fetch`](Self::fetch), from the `link`-th link of a list port.
    pub fn fetch_at<P: Ports>(
        ctx: &mut dyn Context,
        port: P,
        link: usize,
    ) -> Result<FaRef, ModuleError> {
        let v = ctx.invoke_at(port, link, &Value::Unit)?;
        v.downcast_ref::<FaRef>().cloned().ok_or_else(|| {
            ModuleError::new(format!(
                "port `{}` (link {link}) did not return an FA handle",
                port.name()
            ))
        })
    }
}

/// The one port every FA module offers.
#[derive(Ports)]
pub enum FaPort {
    /// handle to this function approximator (connect to a learner's `fa`)
    #[port(fn_out, Unit -> FaRef::port_type())]
    Fa,
}

/// Whether index `i` is in the selectable set (`None`: all are).
pub fn is_selectable(sel: Option<&[i64]>, i: usize) -> bool {
    sel.is_none_or(|s| s.contains(&(i as i64)))
}

/// Checks that `x` has the expected length.
pub fn check_len(x: &[f64], expected: usize) -> Result<(), ModuleError> {
    if x.len() == expected {
        Ok(())
    } else {
        Err(ModuleError::new(format!(
            "feature vector has {} entries, the FA expects {expected} (check the basis and the FA's `features`)",
            x.len()
        )))
    }
}

/// Finite-difference check of an FA's gradient at (x, u), for tests: the largest relative error
/// |g_i − g_fd,i| / max(|g_i|, |g_fd,i|, 1e-3) over all parameters, with central differences of
/// step `h`. (The floor 1e-3 keeps components that are zero in both from dividing by zero.)
pub fn gradient_error(fa: &mut dyn ActionValue, x: &[f64], u: &Action, h: f64) -> f64 {
    let n = fa.num_params();
    let mut g = Gradient::new(n);
    let q = fa.gradient(x, u, &mut g, 0);
    assert!(
        (q - fa.value(x, u)).abs() <= 1e-12 * q.abs().max(1.0),
        "gradient() returned a different Q"
    );
    let mut worst: f64 = 0.0;
    let mut unit = vec![0.0; n];
    for i in 0..n {
        unit[i] = 1.0;
        fa.add_scaled(h, &unit, i..i + 1);
        let plus = fa.value(x, u);
        fa.add_scaled(-2.0 * h, &unit, i..i + 1);
        let minus = fa.value(x, u);
        fa.add_scaled(h, &unit, i..i + 1);
        unit[i] = 0.0;
        let fd = (plus - minus) / (2.0 * h);
        let scale = g.values[i].abs().max(fd.abs()).max(1e-3);
        worst = worst.max((g.values[i] - fd).abs() / scale);
    }
    worst
}

/// An FA's `features` as configured: the number given, or `None` when left out, which leaves
/// them to the connections.
pub fn configured_features(features: Option<i64>) -> Result<Option<usize>, ConfigError> {
    match features {
        None => Ok(None),
        Some(n) if n < 1 => Err(ConfigError::at(
            "features",
            "must be at least 1 (or left out: as many as the connected basis makes)",
        )),
        Some(n) => Ok(Some(n as usize)),
    }
}

/// Builds an FA for a number of features once it is known; refuses a size the rest of the
/// configuration does not fit (too many parameters).
pub type BuildForFeatures = Box<dyn FnMut(usize) -> Result<FaRef, ConfigError> + Send>;

/// What an FA module has: its FA, or what it needs to build one once its features are known.
enum FaSlot {
    Ready(FaRef),
    /// `features` were not given: the size check fixes them from the connections, and
    /// [`Module::sized`](skyrs_api::Module::sized) builds the FA.
    AwaitingFeatures {
        /// |U| of a discrete action set, known from the config, so that the size check can
        /// still compare it.
        actions: Option<usize>,
        build: BuildForFeatures,
    },
}

/// The module of an FA that needs nothing but its parameters: `fa` returns the handle, and the
/// learned parameters are saved and loaded as θ.
pub struct FaModule {
    fa: FaSlot,
}

impl FaModule {
    pub fn new(handle: FaRef) -> Self {
        Self {
            fa: FaSlot::Ready(handle),
        }
    }

    /// The module of an FA of `features`, built now if they are given, else once the
    /// connections fix them (`actions`: its discrete |U|, if it has one).
    pub fn with_features(
        features: Option<usize>,
        actions: Option<usize>,
        mut build: BuildForFeatures,
    ) -> Result<Self, ConfigError> {
        Ok(match features {
            Some(n) => Self::new(build(n)?),
            None => Self {
                fa: FaSlot::AwaitingFeatures { actions, build },
            },
        })
    }

    fn handle(&self) -> Result<&FaRef, ModuleError> {
        match &self.fa {
            FaSlot::Ready(handle) => Ok(handle),
            FaSlot::AwaitingFeatures { .. } => Err(ModuleError::new(
                "the FA's number of features was never fixed (the size check should have refused the agent)",
            )),
        }
    }
}

impl skyrs_api::Module for FaModule {
    fn shapes(&self) -> Vec<PortShape> {
        let shape = PortShape::of(FaPort::Fa);
        let (shape, actions) = match &self.fa {
            FaSlot::Ready(handle) => {
                let fa = handle.lock();
                (
                    shape.is("features", fa.feature_len()),
                    fa.discrete_actions(),
                )
            }
            FaSlot::AwaitingFeatures { actions, .. } => {
                (shape.open("features", "features"), *actions)
            }
        };
        vec![match actions {
            Some(n) => shape.is("actions", n),
            None => shape,
        }]
    }

    fn sized(&mut self, var: &str, n: usize) -> Result<(), ConfigError> {
        if let ("features", FaSlot::AwaitingFeatures { build, .. }) = (var, &mut self.fa) {
            self.fa = FaSlot::Ready(build(n)?);
        }
        Ok(())
    }

    fn call(
        &mut self,
        _port: usize,
        _arg: &Value,
        _: &mut dyn Context,
    ) -> Result<Value, ModuleError> {
        Ok(self.handle()?.to_value())
    }

    fn save_params(&self) -> Option<serde_json::Value> {
        let handle = self.handle().ok()?;
        Some(serde_json::json!({ "theta": handle.lock().params() }))
    }

    /// θ must have the size of the FA, which the size check fixed before any loading.
    fn load_params(&mut self, params: &serde_json::Value) -> Result<(), ModuleError> {
        let theta: Vec<f64> = serde_json::from_value(params["theta"].clone())
            .map_err(|e| ModuleError::new(format!("bad parameters: {e}")))?;
        self.handle()?
            .lock()
            .set_params(&theta)
            .map_err(ModuleError::new)
    }

    fn save_state(&self) -> Option<serde_json::Value> {
        self.save_params()
    }

    fn load_state(&mut self, state: &serde_json::Value) -> Result<(), ModuleError> {
        self.load_params(state)
    }
}

#[cfg(test)]
mod tests {
    use super::Gradient;

    #[test]
    fn adjacent_blocks_of_one_rule_make_one_range() {
        let mut g = Gradient::new(10);
        g.touch(0..3, false);
        g.touch(3..4, false);
        g.touch(4..5, true);
        g.touch(5..6, true);
        g.touch(6..8, false);
        g.touch(9..10, false);
        assert_eq!(g.ranges, vec![0..4, 4..6, 6..8, 9..10]);
        assert_eq!(g.accumulating, vec![false, true, false, false]);
        g.reset(10);
        assert!(g.ranges.is_empty() && g.accumulating.is_empty());
    }
}
