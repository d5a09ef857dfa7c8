//! The analytic controllers of Zheng's dissertation, built on env-core's models.

pub mod balance;
pub mod control;
pub mod gait;
pub mod policies;
pub mod tracking;
pub mod walk;
