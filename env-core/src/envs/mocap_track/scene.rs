//! The reference pose drawn as a translucent ghost of the robot's collision shapes.

use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};

use crate::dynamics::{forward_kinematics, link_pose, Data};
use crate::model::{Robot, Shape};
use crate::render::{Material, Scene};

const GHOST: Material = Material::translucent([0.95, 0.75, 0.20], 0.35);

/// Draws `robot` at configuration `q` as a ghost.
pub fn ghost(scene: &mut Scene, robot: &Robot, q: &[f64]) {
    let mut data = Data::new(robot);
    forward_kinematics(robot, &mut data, q);
    for (i, link) in robot.links.iter().enumerate() {
        let frame = link_pose(robot, &data, i);
        for c in &link.collisions {
            let m = frame.compose(&c.origin);
            let rotation = UnitQuaternion::from_matrix(&m.rotation);
            let pose = Isometry3::from_parts(Translation3::from(m.translation), rotation);
            match c.shape {
                Shape::Box { size } => scene.cuboid(pose, size * 0.5, GHOST),
                Shape::Sphere { radius } => {
                    scene.sphere(Point3::from(m.translation), radius, GHOST)
                }
                Shape::Capsule { radius, length } => {
                    let h = Vector3::new(0.0, 0.0, 0.5 * length);
                    scene.capsule(
                        Point3::from(m.act_point(&-h)),
                        Point3::from(m.act_point(&h)),
                        radius,
                        GHOST,
                    )
                }
                Shape::Cylinder { radius, length } => {
                    // The scene's cylinder runs along its local y; the URDF's along z.
                    let turn = UnitQuaternion::from_axis_angle(
                        &Vector3::x_axis(),
                        std::f64::consts::FRAC_PI_2,
                    );
                    scene.cylinder(pose * turn, radius, 0.5 * length, 0, GHOST)
                }
            }
        }
    }
}
