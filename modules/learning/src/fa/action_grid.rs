//! `ActionGrid`: turns a discrete action of one sub-space into the continuous action at a grid
//! point, so a discretised FA (the paper's Q_sf^disc, an LFA over a 3×3 grid of U_sf) can drive a
//! task that expects continuous parameters. Actions of other sub-spaces pass through unchanged.

use crate::basis::ngnet::Grid;
use skyrs_api::{
    Action, BuildArgs, ConfigError, Context, Module, ModuleConfig, ModuleError, ModuleSpec,
    PortContext, Ports, Value, expect,
};

/// The grid points, the first dimension varying slowest (index i ↦ point i).
pub fn grid_points(levels: &[usize], min: &[f64], max: &[f64]) -> Vec<Vec<f64>> {
    Grid {
        levels: levels.to_vec(),
        min: min.to_vec(),
        max: max.to_vec(),
        sigma: vec![1.0; levels.len()],
    }
    .centres()
}

/// Sets `params` of a discrete action of sub-space `space` to its grid point.
pub fn map_action(action: &mut Action, space: usize, points: &[Vec<f64>]) -> Result<(), String> {
    if action.space != space || !action.params.is_empty() {
        return Ok(());
    }
    let p = points.get(action.index).ok_or_else(|| {
        format!(
            "action index {} is outside the grid of {} points",
            action.index,
            points.len()
        )
    })?;
    action.params.extend_from_slice(p);
    Ok(())
}

/// ActionGrid's ports.
#[derive(Ports)]
enum Port {
    /// an action from the learner
    #[port(slot, Action, required, name = "action")]
    ActionIn,
    /// the same action, with `params` set to its grid point if it is of sub-space `space`
    #[port(signal, Action, name = "action")]
    ActionOut,
}

/// ActionGrid's configuration.
#[derive(skyrs_api::ModuleConfig, serde::Deserialize)]
struct Cfg {
    /// the sub-space whose discrete actions are grid points
    #[config(default = 0)]
    space: i64,
    /// grid points per dimension
    #[config(default = vec![3, 3])]
    levels: Vec<i64>,
    /// lower end per dimension
    min: Vec<f64>,
    /// upper end per dimension
    max: Vec<f64>,
}

pub fn spec() -> ModuleSpec {
    ModuleSpec::declare::<Port, Cfg>(
        "ActionGrid",
        "Maps a discrete action (index i) of sub-space `space` to the continuous action at point i of a grid over [min, max] (`levels` per dimension, first dimension slowest); other actions pass through. Put it between a learner using a discretised FA and the task.",
    )
}

pub fn build(args: &BuildArgs) -> Result<Box<dyn Module>, ConfigError> {
    let c = Cfg::from_config(args.config)?;
    if c.space < 0 {
        return Err(ConfigError::at("space", "must be 0 or more"));
    }
    if c.levels.is_empty()
        || c.levels.iter().any(|&l| l < 1)
        || c.levels.len() != c.min.len()
        || c.min.len() != c.max.len()
    {
        return Err(ConfigError::at(
            "levels",
            "levels, min and max need one entry per dimension, levels at least 1",
        ));
    }
    let mut factors: Vec<u64> = c.levels.iter().map(|&l| l as u64).collect();
    factors.push(c.levels.len() as u64);
    skyrs_api::checked_size("levels", "the grid (levels product × dimensions)", &factors)?;
    let levels: Vec<usize> = c.levels.iter().map(|&l| l as usize).collect();
    Ok(Box::new(ActionGrid {
        space: c.space as usize,
        points: grid_points(&levels, &c.min, &c.max),
    }))
}

pub struct ActionGrid {
    space: usize,
    points: Vec<Vec<f64>>,
}

impl Module for ActionGrid {
    fn on_signal(
        &mut self,
        slot: usize,
        value: &Value,
        ctx: &mut dyn Context,
    ) -> Result<(), ModuleError> {
        match Port::of(slot)? {
            Port::ActionIn => {
                let mut a = expect::<&Action, _>(Port::ActionIn, value)?.clone();
                map_action(&mut a, self.space, &self.points).map_err(ModuleError::new)?;
                ctx.send(Port::ActionOut, a);
                Ok(())
            }
            other => Err(other.unhandled()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn discrete_actions_of_the_space_become_grid_points() {
        let points = grid_points(&[3, 3], &[-0.1, -0.2], &[0.1, 0.2]);
        let mut a = Action::discrete(2, 5);
        map_action(&mut a, 2, &points).unwrap();
        assert_eq!(a.params, vec![0.0, 0.2]);
        let mut other = Action::discrete(0, 1);
        map_action(&mut other, 2, &points).unwrap();
        assert!(other.params.is_empty());
        assert!(map_action(&mut Action::discrete(2, 9), 2, &points).is_err());
    }
}
