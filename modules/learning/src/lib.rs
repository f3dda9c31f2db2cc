#![doc = include_str!("../README.md")]

// Folders in the order of the paper's section III: the basis, the function approximators over
// it, the learners over those; then the tasks that check them.
pub mod basis;
pub mod fa;
pub mod learners;
pub mod tasks;

pub use basis::grid_command::ngnet_grid_command;
pub use basis::ngnet::{Grid, Ngnet, grid_file_text, write_grid_file};
pub use fa::{ActionValue, FaRef, Gradient};

use basis::ngnet;
use fa::{action_grid, linear, structured, wire_fitting};
use learners::{fqi, hrl, qlambda};
use tasks::{lift_step, mountain_car};

use skyrs_api::Registry;

/// Registers every module type of this crate.
pub fn register(registry: &mut Registry) {
    let types = [
        (ngnet::spec(), ngnet::build as skyrs_api::Factory),
        (linear::spec(), linear::build),
        (wire_fitting::spec(), wire_fitting::build),
        (structured::spec(), structured::build),
        (qlambda::spec(), qlambda::build),
        (fqi::spec(), fqi::build),
        (hrl::spec(), hrl::build),
        (mountain_car::spec(), mountain_car::build),
        (lift_step::spec(), lift_step::build),
        (action_grid::spec(), action_grid::build),
    ];
    for (spec, factory) in types {
        registry
            .register(spec, factory)
            .expect("built-in module type names are unique");
    }
}
