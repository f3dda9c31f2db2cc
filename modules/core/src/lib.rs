#![doc = include_str!("../README.md")]

pub mod action_logger;
pub mod csv_file;
pub mod decision_logger;
pub mod episode_logger;
pub mod learner;
pub mod manager;
pub mod maze;
pub mod reward;
pub mod select;
pub mod tabular_q;
pub mod task;
pub mod utils;

use skyrs_api::Registry;

/// Registers every module type of this crate.
pub fn register(registry: &mut Registry) {
    let types = [
        (manager::spec(), manager::build as skyrs_api::Factory),
        (reward::spec(), reward::build),
        (episode_logger::spec(), episode_logger::build),
        (action_logger::spec(), action_logger::build),
        (decision_logger::spec(), decision_logger::build),
        (utils::counter_spec(), utils::build_counter),
        (utils::constant_spec(), utils::build_constant),
        (utils::printer_spec(), utils::build_printer),
        (maze::spec(), maze::build),
        (tabular_q::spec(), tabular_q::build),
    ];
    for (spec, factory) in types {
        registry
            .register(spec, factory)
            .expect("built-in module type names are unique");
    }
}
