//! Small episodic tasks with known answers, for checking the learners: mountain car and the
//! lift-step toy of the structured FA.

pub mod lift_step;
pub mod mountain_car;
