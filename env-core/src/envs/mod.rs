//! One module per environment, each implementing [`crate::env::Env`], and the registry that builds
//! an env from its id and kwargs.

mod cyclic_gait;
mod cylinder_balance;
mod cylinder_walk;
mod draw;
mod frontal_balance;
mod mocap_track;
mod planar;
mod push;
mod reward;
mod sagittal_cylinder;

pub use cyclic_gait::{
    register_gait_designer, CyclicGait, CyclicGaitConfig, Dynamics, GaitDesigner, GaitPlan,
};
pub use cylinder_balance::{
    pose as cylinder_balance_pose, Control, CylinderBalance, CylinderBalanceConfig,
    Observe as CylinderObserve, PushDirection, PHYSICS_DT, POSITION_CONTACT, POSITION_SUBSTEPS,
    TORQUE_CONTACT, TORQUE_SUBSTEPS,
};
pub use cylinder_walk::{Command as WalkCommand, CylinderWalk, CylinderWalkConfig};
pub use frontal_balance::{FrontalBalance, FrontalConfig};
pub use mocap_track::{
    load_robot as tracking_robot, MocapTrack, MocapTrackConfig, Start as TrackStart, TrackObserve,
    TrackingWeights,
};
pub use push::{PushConfig, PushTime};
pub use reward::{RewardTerms, RewardWeights};
pub use sagittal_cylinder::{Feet, Observe, SagittalConfig, SagittalCylinder};

use crate::env::{ConfigValue, Configure, Env, EnvError};
use crate::render::{Camera, RenderError, Renderer, Scene, View, WorldFrame};

/// Every env id geta registers.
pub const ENV_IDS: [&str; 6] = [
    SagittalCylinder::ID,
    FrontalBalance::ID,
    CylinderBalance::ID,
    CylinderWalk::ID,
    CyclicGait::ID,
    MocapTrack::ID,
];

/// Builds the env `id` from kwargs.
pub fn make(id: &str, kwargs: &[(String, ConfigValue)]) -> Result<Box<dyn Env>, EnvError> {
    Ok(match id {
        SagittalCylinder::ID => {
            Box::new(SagittalCylinder::new(SagittalConfig::from_kwargs(kwargs)?)?)
        }
        FrontalBalance::ID => Box::new(FrontalBalance::new(FrontalConfig::from_kwargs(kwargs)?)?),
        CylinderBalance::ID => Box::new(CylinderBalance::from_kwargs(kwargs)?),
        CylinderWalk::ID => Box::new(CylinderWalk::from_kwargs(kwargs)?),
        MocapTrack::ID => Box::new(MocapTrack::from_kwargs(kwargs)?),
        CyclicGait::ID => Box::new(CyclicGait::from_config(CyclicGaitConfig::from_kwargs(
            kwargs,
        )?)?),
        _ => {
            return Err(EnvError::config(
                "id",
                format!("unknown env id {id:?}; known: {}", ENV_IDS.join(", ")),
            ));
        }
    })
}

/// A kwarg that counts something (substeps, ...): an integer ≥ 1.
fn positive_count(key: &str, value: &ConfigValue) -> Result<usize, EnvError> {
    match value {
        ConfigValue::Int(n) if *n >= 1 && *n <= 1_000 => Ok(*n as usize),
        _ => Err(EnvError::config(
            key,
            format!("must be an integer in 1..=1000, got {value}"),
        )),
    }
}

/// Renders `env`'s current state from `view` (the env's default preset if `None`), the camera
/// tracking the point the env names. Returns the `H × W × 3` RGB frame held by `renderer`.
pub fn render<'r>(
    env: &dyn Env,
    renderer: &'r mut Renderer,
    scene: &mut Scene,
    view: Option<View>,
) -> Result<&'r [u8], RenderError> {
    scene.clear();
    let target = env.draw(scene);
    let spec = env.spec();
    let camera = Camera::preset(
        view.unwrap_or(spec.view),
        target,
        spec.camera_distance,
        &WorldFrame::z_up(),
    )?;
    renderer.render(scene, &camera)
}
