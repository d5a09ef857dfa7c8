//! geta's simulation core: robot models, rigid-body dynamics, simulation worlds, sensors, mocap and
//! the environments behind the [`env::Env`] trait.

pub mod dynamics;
pub mod env;
pub mod envs;
pub mod mocap;
pub mod model;
pub mod render;
pub mod rng;
pub mod sensors;
pub mod sim;
pub mod vector;
