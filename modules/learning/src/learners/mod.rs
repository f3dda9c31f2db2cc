//! Learners (paper II, IV-B): Peng's Q(λ), fitted Q iteration and Cohen's hierarchical RL, over
//! any FA module.

pub mod fqi;
mod fqi_checkpoint;
pub mod hrl;
pub mod qlambda;
