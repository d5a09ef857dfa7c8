//! Simulated worlds: the simplified planar models of spec §1-3 and the rapier worlds.

pub mod models;
pub mod rapier;
