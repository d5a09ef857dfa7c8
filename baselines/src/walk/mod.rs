//! The static walk on the rolling cylinder (dissertation §3.3, spec §7.1): a frontal COM planner
//! that shifts the COP under the support foot, the sagittal foot state machine that rolls the
//! cylinder α per step with a double-support phase, the swing foot's reference trajectory, and the
//! whole-body IK that turns them into reference poses.

mod frontal;
mod ik;
mod policy;
mod reference;
mod settings;
mod states;
mod swing;

pub use frontal::{FrontalPlan, FrontalPlanner, MAX_FRAMES};
pub use ik::{IkError, IkReport, IkSettings, IkTargets, WholeBodyIk, TASK_ROWS};
pub use policy::{StaticWalk, WalkTrace};
pub use reference::{StaticWalkReference, WalkError, WalkParams, WalkReference};
pub use settings::WalkSettings;
pub use states::{Foot, FootPhase, StepMachine, StepSensors, StepThresholds};
pub use swing::{FootPose, SwingPlan, SwingSegment};
