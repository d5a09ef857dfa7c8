//! Seating the robot at reset: a hold phase before the episode's first observation.
//!
//! Built at its (noisy) reset pose, the robot rests on the cylinder but nothing is loaded yet: rapier
//! has solved no contact, so the ankle F/T sensors (contact impulses of the last step) read zero,
//! and the soles are not pressed into their contact springs. A controller that starts there meets
//! feet that seat under it: on flat feet the sole rocked 0.1-0.16 rad on the cylinder in the
//! first 0.15 s, and some seeds fell before any push (issue 4). So reset holds the robot for
//! `settle_time` with the cylinder's roll and travel locked (it may still seat on the floor) and
//! every joint held at its reset angle by stiff PD servos, then releases the cylinder. The episode
//! then starts in a seated, loaded standing state: the first observation's F/T carry the static
//! contact force of the last hold step, and the joint angles are the reset pose to within the
//! servos' sag.
//!
//! By default only flat feet are seated (`SETTLE_TIME` for flat, 0 for geta). On geta feet the
//! hold does not stay still: the two teeth on the held cylinder let the robot sway on its ankle
//! servos (pitch rate still 0.07 rad/s after 0.1 s, 0.05 after 0.2 s) and lean (seed 0: pelvis
//! tilt 0.036 rad and the COP 8 cm forward, on the front tooth, after 0.4 s), and the geta torque
//! loop held a 40 N push 1/10 times from there (seeds 0-9, 4 s; 10/10 unseated; 8/20 over 20 s
//! with a 0.1 s hold). Measured with `geta_torque_seeds` (`GD_KW=settle_time=...`).

use crate::env::EnvError;
use crate::model::BASE_NQ;
use crate::sim::rapier::{Humanoid, World};

/// Hold servo stiffness per unit of effort (N m/rad per N m), with damping `KD_PER_KP` times it
/// (rapier's implicit joint damping): four times position control's servos, so that the crouch
/// does not sag (the gain of the env tests' posture hold).
const HOLD_KP_PER_EFFORT: f64 = 20.0;

/// Holds the robot at joint angles `q[BASE_NQ..]` for `steps` physics steps on the locked
/// cylinder, then releases the cylinder. The caller sets the joint damping of its control mode
/// afterwards (the hold leaves its own).
pub(super) fn settle(
    world: &mut World,
    humanoid: &Humanoid,
    q: &[f64],
    steps: usize,
    limit_scale: f64,
) -> Result<(), EnvError> {
    if steps == 0 {
        return Ok(());
    }
    lock_cylinder(world, true);
    let kp: Vec<f64> = humanoid
        .torque_limits()
        .iter()
        .map(|l| HOLD_KP_PER_EFFORT * l / limit_scale)
        .collect();
    let kd: Vec<f64> = kp.iter().map(|k| super::KD_PER_KP * k).collect();
    humanoid.set_joint_damping(world, &kd)?;
    let n = humanoid.num_joints();
    let (mut qj, mut rates) = (vec![0.0; n], vec![0.0; n]);
    let (mut tau, mut applied) = (vec![0.0; n], vec![0.0; n]);
    for _ in 0..steps {
        humanoid.joint_state(world, &mut qj, &mut rates);
        for j in 0..n {
            tau[j] = kp[j] * (q[BASE_NQ + j] - qj[j]);
        }
        humanoid.apply_torques(world, &tau, &mut applied)?;
        world.step();
    }
    lock_cylinder(world, false);
    Ok(())
}

/// Locks (or frees) the cylinder's rotations and horizontal travel; its height stays free.
fn lock_cylinder(world: &mut World, locked: bool) {
    let c = world
        .cylinder()
        .expect("the env's world has a cylinder")
        .body;
    if let Some(rb) = world.physics.bodies.get_mut(c) {
        rb.lock_rotations(locked, true);
        rb.set_enabled_translations(!locked, !locked, true, true);
    }
}
