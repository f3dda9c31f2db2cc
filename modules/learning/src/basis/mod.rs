//! Basis functions (paper III-A): the features φ(x) an FA reads.

pub mod grid_command;
pub mod ngnet;
