//! The tracker driving the humanoid in a flat rapier world (the cylinder env's robot, actuation and
//! 2 ms / 1 substep physics step, without the cylinder), with what the tests measure.

#![allow(dead_code)]

use baselines::tracking::{Reference, Tracker};
use env_core::envs::cylinder_balance_pose::standing_pose;
use env_core::envs::PHYSICS_DT;
use env_core::model::humanoid::Feet;
use env_core::model::Robot;
use env_core::sim::rapier::{contact_wrench, Humanoid, HumanoidConfig, World, WorldConfig};
use nalgebra::{Vector2, Vector3, Vector6};

/// The flat-feet standing pose with the soles on the floor (z = 0).
pub fn standing(robot: &Robot) -> Vec<f64> {
    let mut q = standing_pose(robot, Feet::Flat, 0.254).unwrap();
    q[2] -= 2.0 * 0.254;
    q
}

pub struct Sim {
    pub world: World,
    pub humanoid: Humanoid,
    pub q: Vec<f64>,
    pub v: Vec<f64>,
    tau: Vec<f64>,
    applied: Vec<f64>,
}

/// Per-step record: measured state, the optimized and simulated wrench on each foot (force;
/// moment about the ankle, world axes), and the global COP of the simulated contact forces.
pub struct Record {
    pub q: Vec<f64>,
    pub optimized: [Vector6<f64>; 2],
    pub simulated: [Vector6<f64>; 2],
    pub cop: Vector2<f64>,
    pub guard_weight: f64,
}

impl Sim {
    pub fn new(robot: &Robot, q0: &[f64]) -> Sim {
        let mut world = World::new(&WorldConfig {
            dt: PHYSICS_DT,
            substeps: 1,
            cylinder: None,
            ..WorldConfig::default()
        })
        .unwrap();
        let humanoid = Humanoid::build(&mut world, robot, &HumanoidConfig::default(), q0).unwrap();
        let nj = robot.joints.len();
        Sim {
            world,
            humanoid,
            q: q0.to_vec(),
            v: vec![0.0; robot.nv],
            tau: vec![0.0; nj],
            applied: vec![0.0; nj],
        }
    }

    /// One control and physics step with the tracker.
    pub fn step(&mut self, tracker: &mut Tracker, reference: &Reference) -> Record {
        self.humanoid.state(&self.world, &mut self.q, &mut self.v);
        if let Err(e) = tracker.step(&self.q, &self.v, reference, &mut self.tau) {
            panic!(
                "t = {}: {e}; q {:?} v {:?} forces {:?}",
                self.world.time(),
                self.q,
                self.v,
                tracker.last().forces()
            );
        }
        self.humanoid
            .apply_torques(&mut self.world, &self.tau, &mut self.applied)
            .unwrap();
        self.world.step();
        let report = tracker.last();
        let mut simulated = [Vector6::zeros(); 2];
        let (mut fz, mut mx, mut my) = (0.0, 0.0, 0.0);
        for (i, l) in tracker.contact_links().iter().enumerate() {
            let (body, _) = self.humanoid.link_body(l.link);
            let ankle = self.humanoid.link_pose(&self.world, l.link).translation;
            let w = contact_wrench(&self.world.physics, body, ankle, self.world.dt());
            simulated[i] = Vector6::new(
                w.force.x, w.force.y, w.force.z, w.torque.x, w.torque.y, w.torque.z,
            );
            // Moment about the world origin: m_o = m_ankle + ankle × f.
            fz += w.force.z;
            mx += w.torque.x + ankle.y * w.force.z - ankle.z * w.force.y;
            my += w.torque.y + ankle.z * w.force.x - ankle.x * w.force.z;
        }
        // COP on the floor from the moments about the world origin: m_x = y f_z, m_y = -x f_z.
        let cop = if fz > 1.0 {
            Vector2::new(-my / fz, mx / fz)
        } else {
            Vector2::new(f64::NAN, f64::NAN)
        };
        Record {
            q: self.q.clone(),
            optimized: [report.link_wrench(0), report.link_wrench(1)],
            simulated,
            cop,
            guard_weight: report.guard_weight(),
        }
    }
}

/// Tilt of the pelvis from upright (rad).
pub fn tilt(q: &[f64]) -> f64 {
    let r =
        nalgebra::UnitQuaternion::new_normalize(nalgebra::Quaternion::new(q[6], q[3], q[4], q[5]));
    (r * Vector3::z()).z.clamp(-1.0, 1.0).acos()
}
