#![doc = include_str!("../README.md")]

use serde::Deserialize;
use skyrs_api::{
    BuildArgs, ConfigError, Context, Module, ModuleConfig, ModuleError, ModuleSpec, PortContext,
    Ports, Registry, Value, expect,
};

/// A tile coder without ports: usable from plain Rust.
///
/// Dimension `d` of `[min_d, max_d]` is cut into `tiles_d` tiles of width `w_d`. Tiling `k` is
/// shifted by `frac(k·(2d+1)/tilings)·w_d` in dimension `d` (the asymmetric offsets Sutton &
/// Barto recommend, which avoid the diagonal artefacts of equal shifts), so it needs
/// `tiles_d + 1` tiles to cover the range. φ has `tilings · Π(tiles_d + 1)` entries, of which
/// one per tiling is `value` and the rest 0. States outside the range are clamped.
#[derive(Clone, Debug, PartialEq)]
pub struct TileCoder {
    min: Vec<f64>,
    width: Vec<f64>,
    tiles: Vec<usize>,
    tilings: usize,
    value: f64,
}

impl TileCoder {
    pub fn new(
        min: &[f64],
        max: &[f64],
        tiles: &[usize],
        tilings: usize,
        value: f64,
    ) -> Result<Self, String> {
        if min.is_empty() || min.len() != max.len() || min.len() != tiles.len() {
            return Err(format!(
                "`min`, `max` and `tiles` need one entry per state dimension (got {}, {} and {})",
                min.len(),
                max.len(),
                tiles.len()
            ));
        }
        if tilings == 0 || tiles.contains(&0) {
            return Err("`tilings` and every entry of `tiles` must be at least 1".into());
        }
        if let Some(d) = (0..min.len())
            .find(|&d| max[d].partial_cmp(&min[d]) != Some(std::cmp::Ordering::Greater))
        {
            return Err(format!(
                "dimension {d}: `max` ({}) must be greater than `min` ({})",
                max[d], min[d]
            ));
        }
        Ok(Self {
            min: min.to_vec(),
            width: (0..min.len())
                .map(|d| (max[d] - min[d]) / tiles[d] as f64)
                .collect(),
            tiles: tiles.to_vec(),
            tilings,
            value,
        })
    }

    /// Tiles per tiling.
    pub fn tiles_per_tiling(&self) -> usize {
        self.tiles.iter().map(|t| t + 1).product()
    }

    /// Length of φ.
    pub fn len(&self) -> usize {
        self.tilings * self.tiles_per_tiling()
    }

    pub fn is_empty(&self) -> bool {
        false
    }

    pub fn dims(&self) -> usize {
        self.min.len()
    }

    /// The index of the active tile of each tiling, into φ.
    pub fn active<'a>(&'a self, x: &'a [f64]) -> impl Iterator<Item = usize> + 'a {
        let per = self.tiles_per_tiling();
        (0..self.tilings).map(move |k| {
            let mut flat = 0;
            for (d, (xd, ((min, width), &tiles))) in x
                .iter()
                .zip(self.min.iter().zip(&self.width).zip(&self.tiles))
                .enumerate()
            {
                let shift = ((k * (2 * d + 1)) % self.tilings) as f64 / self.tilings as f64;
                let u = (xd - min) / width + shift;
                let i = (u.floor().max(0.0) as usize).min(tiles);
                flat = flat * (tiles + 1) + i;
            }
            k * per + flat
        })
    }

    /// φ(x) into `out` (resized to [`len`](Self::len)).
    pub fn features_into(&self, x: &[f64], out: &mut Vec<f64>) {
        out.clear();
        out.resize(self.len(), 0.0);
        for i in self.active(x) {
            out[i] = self.value;
        }
    }
}

#[derive(Ports)]
enum Port {
    /// compute φ(x), publish it on `phi` and emit `phi`
    #[port(slot, Vector)]
    State,
    /// φ(x) for a state x
    #[port(fn_out, Vector -> Vector)]
    Features,
    /// φ of the last state received on `state`
    #[port(out, Vector)]
    Phi,
    /// φ of each state received on `state`
    #[port(signal, Vector, name = "phi")]
    PhiSignal,
}

#[derive(ModuleConfig, Deserialize)]
struct Cfg {
    /// lower end of the range per state dimension
    min: Vec<f64>,
    /// upper end of the range per state dimension
    max: Vec<f64>,
    /// tiles per dimension in each tiling, e.g. (8, 8)
    tiles: Vec<i64>,
    /// number of offset tilings
    #[config(default = 8)]
    tilings: i64,
    /// value of an active tile; 0 means 1/tilings, so that φ sums to 1
    #[config(default = 0.0)]
    value: f64,
}

pub fn spec() -> ModuleSpec {
    ModuleSpec::declare::<Port, Cfg>(
        "TileCoding",
        "Tile coding (CMAC): `tilings` offset grids of `tiles` tiles per dimension over [`min`, `max`]; φ(x) has tilings × Π(tiles + 1) entries, one active (= `value`) per tiling. Connect `features` (fn) to a learner's `features`.",
    )
}

pub fn build(args: &BuildArgs) -> Result<Box<dyn Module>, ConfigError> {
    let cfg = Cfg::from_config(args.config)?;
    let tiles = cfg
        .tiles
        .iter()
        .map(|&t| usize::try_from(t).map_err(|_| ConfigError::at("tiles", "must be positive")))
        .collect::<Result<Vec<_>, _>>()?;
    let tilings =
        usize::try_from(cfg.tilings).map_err(|_| ConfigError::at("tilings", "must be positive"))?;
    let mut factors: Vec<u64> = tiles.iter().map(|&t| t as u64 + 1).collect();
    factors.push(tilings as u64);
    skyrs_api::checked_size("tiles", "φ (tilings × Π(tiles + 1))", &factors)?;
    let value = if cfg.value == 0.0 {
        1.0 / tilings.max(1) as f64
    } else {
        cfg.value
    };
    let coder = TileCoder::new(&cfg.min, &cfg.max, &tiles, tilings, value)
        .map_err(|m| ConfigError::at("tiles", m))?;
    Ok(Box::new(TileCoding { coder }))
}

struct TileCoding {
    coder: TileCoder,
}

impl TileCoding {
    /// φ(x) of `x`, which arrived on `port`.
    fn compute(&self, port: Port, x: &Value) -> Result<Vec<f64>, ModuleError> {
        let x: &[f64] = expect(port, x)?;
        if x.len() != self.coder.dims() {
            return Err(ModuleError::new(format!(
                "the state has {} dimensions, the tiling {}",
                x.len(),
                self.coder.dims()
            )));
        }
        let mut phi = Vec::new();
        self.coder.features_into(x, &mut phi);
        Ok(phi)
    }
}

impl Module for TileCoding {
    fn on_signal(
        &mut self,
        slot: usize,
        value: &Value,
        ctx: &mut dyn Context,
    ) -> Result<(), ModuleError> {
        match Port::of(slot)? {
            Port::State => {
                let phi = self.compute(Port::State, value)?;
                ctx.set(Port::Phi, phi.clone());
                ctx.send(Port::PhiSignal, phi);
                Ok(())
            }
            other => Err(other.unhandled()),
        }
    }

    fn call(
        &mut self,
        port: usize,
        arg: &Value,
        _: &mut dyn Context,
    ) -> Result<Value, ModuleError> {
        match Port::of(port)? {
            Port::Features => Ok(Value::Vector(self.compute(Port::Features, arg)?)),
            other => Err(other.unhandled()),
        }
    }
}

/// Registers the plugin's module types (also usable to link the plugin statically).
pub fn register(registry: &mut Registry) {
    registry
        .register(spec(), build)
        .expect("the plugin's type names are unique");
}

skyrs_api::export_plugin!(register);

#[cfg(test)]
mod tests {
    use super::*;
    use skyrs_api::ConfigValue;
    use skyrs_api::testing::TestContext;

    #[test]
    fn one_tile_per_tiling_is_active() {
        let c = TileCoder::new(&[0.0, 0.0], &[1.0, 1.0], &[4, 4], 8, 0.125).unwrap();
        assert_eq!(c.len(), 8 * 25);
        let mut phi = Vec::new();
        for x in [[0.0, 0.0], [0.3, 0.9], [1.0, 1.0], [-5.0, 7.0]] {
            c.features_into(&x, &mut phi);
            assert_eq!(phi.iter().filter(|v| **v != 0.0).count(), 8);
            assert!((phi.iter().sum::<f64>() - 1.0).abs() < 1e-12);
        }
    }

    /// One dimension, [0, 1] in 2 tiles of width 0.5, 2 tilings: tiling 1 is shifted by
    /// 1/2 · w = 0.25, so x = 0.3 is in tile floor(0.6) = 0 of tiling 0 and floor(0.6 + 0.5) = 1
    /// of tiling 1 (index 3 + 1 = 4 in φ).
    #[test]
    fn matches_hand_computed_tiles() {
        let c = TileCoder::new(&[0.0], &[1.0], &[2], 2, 1.0).unwrap();
        assert_eq!(c.active(&[0.3]).collect::<Vec<_>>(), vec![0, 4]);
        assert_eq!(c.active(&[0.8]).collect::<Vec<_>>(), vec![1, 5]);
        assert_eq!(c.active(&[1.0]).collect::<Vec<_>>(), vec![2, 5]);
    }

    #[test]
    fn nearby_states_share_tiles_and_far_ones_do_not() {
        let c = TileCoder::new(&[-1.2, -0.07], &[0.5, 0.07], &[8, 8], 8, 1.0).unwrap();
        let shared =
            |a: &[f64], b: &[f64]| c.active(a).zip(c.active(b)).filter(|(i, j)| i == j).count();
        assert!(shared(&[-0.5, 0.0], &[-0.49, 0.0]) >= 6);
        assert_eq!(shared(&[-1.0, -0.05], &[0.4, 0.05]), 0);
    }

    #[test]
    fn the_module_computes_features_for_calls_and_states() {
        let mut registry = Registry::new();
        register(&mut registry);
        let config = skyrs_api::Config::from_entries(vec![
            (
                "min".into(),
                ConfigValue::List(vec![ConfigValue::Real(0.0)]),
            ),
            (
                "max".into(),
                ConfigValue::List(vec![ConfigValue::Real(1.0)]),
            ),
            ("tiles".into(), ConfigValue::List(vec![ConfigValue::Int(2)])),
            ("tilings".into(), ConfigValue::Int(2)),
            ("value".into(), ConfigValue::Real(0.0)),
        ]);
        let args = BuildArgs {
            name: "basis",
            config: &config,
            seed: 0,
            base_dir: None,
        };
        let mut m = (registry.get("TileCoding").unwrap().factory)(&args).unwrap();
        let mut ctx = TestContext::new();
        let phi = m
            .call(Port::Features.index(), &Value::Vector(vec![0.3]), &mut ctx)
            .unwrap();
        assert_eq!(phi.as_vector().unwrap(), &[0.5, 0.0, 0.0, 0.0, 0.5, 0.0]);
        m.on_signal(Port::State.index(), &Value::Vector(vec![0.3]), &mut ctx)
            .unwrap();
        assert_eq!(ctx.emitted.len(), 1);
        assert!(
            m.call(
                Port::Features.index(),
                &Value::Vector(vec![0.3, 1.0]),
                &mut ctx
            )
            .is_err()
        );
    }
}
