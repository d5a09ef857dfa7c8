//! The flat-ground world of issue 5: the cylinder world of issue 4 without its cylinder, with the
//! same humanoid multibody ([`Humanoid`]), torque-pair actuation and contact readout, so the two
//! worlds differ only in what the feet stand on.
//!
//! The half-space floor has its top at z = 0 (x forward, y left, z up). [`FlatGround`] adds what
//! a tracking controller needs on top of [`Humanoid`]: the full state in the robot's `q`/`v`
//! layout (see [`crate::model`]) read and set ([`FlatGround::set_state`], for reference state
//! initialization), the net floor wrench on any robot link, and which links touch the floor.

use rapier3d_f64::prelude::*;

use super::contact_readout::{contact_wrench_between, ContactWrench};
use super::humanoid::{Humanoid, HumanoidConfig};
use super::world::{ContactSoftness, FloorConfig, FloorShape, World, WorldConfig};
use crate::env::EnvError;
use crate::model::Robot;

/// Everything [`FlatGround::new`] needs.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FlatGroundConfig {
    /// Physics step (s) and solver substeps.
    pub dt: f64,
    pub substeps: usize,
    /// Coulomb friction of the floor (a pair uses the mean with the robot collider's).
    pub floor_friction: f64,
    /// Softness of the robot's contacts with the floor.
    pub contact_softness: ContactSoftness,
    /// Solver substeps between rebuilds of the multibody mass matrix ([`WorldConfig`]).
    pub mass_matrix_interval: usize,
    pub humanoid: HumanoidConfig,
}

impl Default for FlatGroundConfig {
    /// 2 ms and 1 substep, the cylinder env's step (measured stable there for a PD posture hold
    /// with flat feet on the floor for 20 s).
    fn default() -> Self {
        FlatGroundConfig {
            dt: 0.002,
            substeps: 1,
            floor_friction: 1.0,
            contact_softness: ContactSoftness::RAPIER_STATIC_DEFAULT,
            mass_matrix_interval: 1,
            humanoid: HumanoidConfig::default(),
        }
    }
}

/// A robot on flat ground.
pub struct FlatGround {
    pub world: World,
    pub humanoid: Humanoid,
}

impl FlatGround {
    /// Builds the floor and `robot` at configuration `q` (robot layout), at rest.
    pub fn new(robot: &Robot, config: &FlatGroundConfig, q: &[f64]) -> Result<Self, EnvError> {
        let mut world = World::new(&WorldConfig {
            dt: config.dt,
            substeps: config.substeps,
            floor: FloorConfig {
                shape: FloorShape::HalfSpace,
                friction: config.floor_friction,
            },
            cylinder: None,
            static_contact_softness: config.contact_softness,
            mass_matrix_interval: config.mass_matrix_interval,
            ..WorldConfig::default()
        })?;
        let humanoid = Humanoid::build(&mut world, robot, &config.humanoid, q)?;
        Ok(FlatGround { world, humanoid })
    }

    /// The state in the robot's layout (`robot.nq`, `robot.nv` values); see
    /// [`Humanoid::state`].
    pub fn state(&self, q: &mut [f64], v: &mut [f64]) {
        self.humanoid.state(&self.world, q, v);
    }

    /// Moves the robot to state (`q`, `v`); see [`Humanoid::set_state`].
    pub fn set_state(&mut self, q: &[f64], v: &[f64]) -> Result<(), EnvError> {
        self.humanoid.set_state(&mut self.world, q, v)
    }

    /// Applies the joint torques `tau` (robot joint order, clipped to the limits into `applied`)
    /// for one physics step and takes it.
    pub fn step(&mut self, tau: &[f64], applied: &mut [f64]) -> Result<(), EnvError> {
        self.humanoid.apply_torques(&mut self.world, tau, applied)?;
        self.world.step();
        Ok(())
    }

    /// Net floor wrench on robot link `link` over the last step, torque about the link origin.
    pub fn floor_wrench(&self, link: usize) -> ContactWrench {
        let (body, local) = self.humanoid.link_body(link);
        let origin = (self.world.physics.bodies[body].position() * local).translation;
        contact_wrench_between(
            &self.world.physics,
            body,
            self.world.floor_body(),
            origin,
            self.world.dt(),
        )
    }

    /// Whether the simulated body carrying robot link `link` pressed on the floor in the last step.
    pub fn touches_floor(&self, link: usize) -> bool {
        self.floor_wrench(link).normal_force > 0.0
    }

    /// The rapier bodies of the robot that pressed on the floor in the last step.
    pub fn bodies_on_floor(&self) -> impl Iterator<Item = RigidBodyHandle> + '_ {
        let floor = self.world.floor_body();
        let dt = self.world.dt();
        self.humanoid
            .built
            .bodies
            .iter()
            .copied()
            .filter(move |&b| {
                contact_wrench_between(&self.world.physics, b, floor, Vector::ZERO, dt).normal_force
                    > 0.0
            })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dynamics::{forward_kinematics, jacobian, link_pose, Data};
    use crate::model::humanoid::{humanoid, Feet};
    use crate::model::BASE_NQ;
    use crate::rng::Rng;
    use nalgebra::{DVector, Vector3};

    /// A state off the Euler singularities: joints well inside their ranges, a tilted base.
    fn some_state(robot: &Robot, seed: u64) -> (Vec<f64>, Vec<f64>) {
        let mut rng = Rng::new(seed);
        let mut q = robot.neutral();
        q[..3].copy_from_slice(&[0.3, -0.2, 1.5]);
        let r = nalgebra::UnitQuaternion::from_euler_angles(0.2, -0.3, 0.7);
        q[3..7].copy_from_slice(&[r.i, r.j, r.k, r.w]);
        for (j, joint) in robot.joints.iter().enumerate() {
            let (lo, hi) = (joint.limits.lower.max(-1.0), joint.limits.upper.min(1.0));
            q[BASE_NQ + j] = rng.uniform_in(lo + 0.25 * (hi - lo), hi - 0.25 * (hi - lo));
        }
        let v = (0..robot.nv).map(|_| rng.uniform_in(-1.0, 1.0)).collect();
        (q, v)
    }

    #[test]
    fn set_state_round_trips_and_poses_the_links_as_the_model() {
        let robot = humanoid(Feet::Flat);
        let mut data = Data::new(&robot);
        for seed in 0..3 {
            let (q, v) = some_state(&robot, seed);
            let mut ground =
                FlatGround::new(&robot, &FlatGroundConfig::default(), &q).expect("world");
            // From a pose other than the build's too.
            let (q1, v1) = some_state(&robot, seed + 10);
            ground.set_state(&q1, &v1).expect("set_state");
            ground.set_state(&q, &v).expect("set_state");
            let (mut q2, mut v2) = (vec![0.0; robot.nq], vec![0.0; robot.nv]);
            ground.state(&mut q2, &mut v2);
            // The quaternion may come back negated.
            let sign = if q2[6] * q[6] < 0.0 { -1.0 } else { 1.0 };
            for i in 0..robot.nq {
                let expect = if (3..7).contains(&i) {
                    sign * q[i]
                } else {
                    q[i]
                };
                assert!(
                    (q2[i] - expect).abs() < 1e-9,
                    "q[{i}]: {} vs {expect}",
                    q2[i]
                );
            }
            for i in 0..robot.nv {
                assert!((v2[i] - v[i]).abs() < 1e-8, "v[{i}]: {} vs {}", v2[i], v[i]);
            }
            forward_kinematics(&robot, &mut data, &q);
            // Middle links of spherical joints are merged into their children (not simulated).
            for link in (0..robot.links.len()).filter(|&l| !ground.humanoid.is_merged_link(l)) {
                let expect = link_pose(&robot, &data, link);
                let pose = ground.humanoid.link_pose(&ground.world, link);
                let p = pose.translation;
                let dp = (Vector3::new(p.x, p.y, p.z) - expect.translation).norm();
                assert!(dp < 1e-9, "link {link} position off by {dp}");
            }
        }
    }

    #[test]
    fn the_links_move_with_the_model_velocities_of_the_state_set() {
        let robot = humanoid(Feet::Flat);
        let (q, v) = some_state(&robot, 7);
        // A short step, so that one step's displacement is the velocity to O(dt) (free flight).
        let config = FlatGroundConfig {
            dt: 1e-4,
            ..FlatGroundConfig::default()
        };
        let mut ground = FlatGround::new(&robot, &config, &q).expect("world");
        ground.set_state(&q, &v).expect("set_state");
        let mut data = Data::new(&robot);
        let links: Vec<usize> = (0..robot.links.len())
            .filter(|&l| !ground.humanoid.is_merged_link(l))
            .collect();
        let before: Vec<Vector> = links
            .iter()
            .map(|&l| ground.humanoid.link_pose(&ground.world, l).translation)
            .collect();
        let n = robot.joints.len();
        ground.step(&vec![0.0; n], &mut vec![0.0; n]).expect("step");
        let vd = DVector::from_column_slice(&v);
        let mut worst = 0.0f64;
        for (&link, p0) in links.iter().zip(&before) {
            let p1 = ground.humanoid.link_pose(&ground.world, link).translation;
            let moved = (p1 - *p0) / config.dt;
            let j = jacobian(&robot, &mut data, &q, link, &Vector3::zeros()).clone();
            let expect = j * &vd;
            for k in 0..3 {
                worst = worst.max((moved[k] - expect[k]).abs());
            }
        }
        // Before the root body frame moved to the pelvis centre of mass, the root's 5.5 cm offset
        // alone made this ~0.05 m/s (see the `humanoid` module doc).
        assert!(worst < 2e-3, "link velocities off by up to {worst} m/s");
    }

    /// Rapier integrates a free root's linear DOFs as its body frame origin's velocity; with that
    /// origin away from the root's centre of mass, the reported base velocity was short by
    /// ω × (c − o) (0.055 m/s per rad/s of pelvis rate).
    #[test]
    fn root_velocity_is_the_urdf_origin_velocity() {
        let robot = humanoid(Feet::Flat);
        let (q, mut v) = some_state(&robot, 3);
        // A fast pelvis turn, so the old defect would be ~0.2 m/s.
        v[3..6].copy_from_slice(&[2.0, -2.5, 1.5]);
        let config = FlatGroundConfig {
            dt: 1e-4,
            ..FlatGroundConfig::default()
        };
        let mut ground = FlatGround::new(&robot, &config, &q).expect("world");
        ground.set_state(&q, &v).expect("set_state");
        let n = robot.joints.len();
        let (mut q0, mut v0) = (vec![0.0; robot.nq], vec![0.0; robot.nv]);
        let (mut q1, mut v1) = (q0.clone(), v0.clone());
        let mut worst = 0.0f64;
        for _ in 0..20 {
            ground.state(&mut q0, &mut v0);
            ground.step(&vec![0.0; n], &mut vec![0.0; n]).expect("step");
            ground.state(&mut q1, &mut v1);
            let rot = |q: &[f64]| {
                nalgebra::UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(
                    q[6], q[3], q[4], q[5],
                ))
            };
            // Symplectic Euler moves the poses with the step's final velocity; the base
            // velocity is in the base frame.
            let moved = Vector3::new(q1[0] - q0[0], q1[1] - q0[1], q1[2] - q0[2]) / config.dt;
            let reported = rot(&q1) * Vector3::new(v1[0], v1[1], v1[2]);
            let turned = (rot(&q1) * rot(&q0).inverse()).scaled_axis() / config.dt;
            let w = rot(&q1) * Vector3::new(v1[3], v1[4], v1[5]);
            worst = worst
                .max((moved - reported).norm())
                .max((turned - w).norm());
        }
        // O(dt |ω|² |c − o|) from the finite difference: ~1e-5 m/s.
        assert!(
            worst < 1e-3,
            "base velocity off its finite difference by {worst}"
        );
    }

    #[test]
    fn a_state_set_far_from_the_build_pose_leaves_no_contact_behind() {
        let robot = humanoid(Feet::Flat);
        // Built at the neutral pose with the pelvis at z = 0: the legs deep in the floor.
        let config = FlatGroundConfig::default();
        let mut ground = FlatGround::new(&robot, &config, &robot.neutral()).expect("world");
        let mut q = robot.neutral();
        q[2] = 5.0;
        let mut v = vec![0.0; robot.nv];
        v[0] = 1.0;
        ground.set_state(&q, &v).expect("set_state");
        let n = robot.joints.len();
        ground.step(&vec![0.0; n], &mut vec![0.0; n]).expect("step");
        let (mut q1, mut v1) = (vec![0.0; robot.nq], vec![0.0; robot.nv]);
        ground.state(&mut q1, &mut v1);
        // Free fall: only gravity changed the velocity.
        let expect = [1.0, 0.0, -9.81 * config.dt];
        for k in 0..3 {
            assert!((v1[k] - expect[k]).abs() < 1e-9, "v[{k}] = {}", v1[k]);
        }
        assert!(v1[3..].iter().all(|x| x.abs() < 1e-9), "{v1:?}");
    }
}
