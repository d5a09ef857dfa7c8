//! Drawing the world: the cylinder with stripes, the robot's collision primitives and the push arrow
//! (the floor is the scene's ground).

use nalgebra::{Isometry3, Point3, Quaternion, Translation3, UnitQuaternion, Vector3};
use rapier3d_f64::prelude::*;

use crate::render::{Material, Scene};
use crate::sim::rapier::{Humanoid, World};

const CYLINDER: Material = Material::opaque([0.80, 0.55, 0.25]);
const ROBOT: Material = Material::opaque([0.20, 0.45, 0.85]);
const FOOT: Material = Material::opaque([0.25, 0.25, 0.30]);
const PUSH: Material = Material::opaque([0.90, 0.15, 0.15]);

fn iso(p: &Pose) -> Isometry3<f64> {
    let r = p.rotation;
    Isometry3::from_parts(
        Translation3::new(p.translation.x, p.translation.y, p.translation.z),
        UnitQuaternion::new_normalize(Quaternion::new(r.w, r.x, r.y, r.z)),
    )
}

fn point(v: Vector) -> Point3<f64> {
    Point3::new(v.x, v.y, v.z)
}

/// Draws `co`, posed by its body (`body_pose`): a collider's own pose is synchronized only by a
/// physics step, so it lags a state set directly (a reset by `Humanoid::set_state`).
fn collider(scene: &mut Scene, co: &Collider, body_pose: &Pose, material: Material) {
    let pose = &co
        .position_wrt_parent()
        .map_or(*co.position(), |local| body_pose * local);
    let shape = co.shape();
    if let Some(b) = shape.as_cuboid() {
        let h = b.half_extents;
        scene.cuboid(iso(pose), Vector3::new(h.x, h.y, h.z), material);
    } else if let Some(b) = shape.as_round_cuboid() {
        let h = b.inner_shape.half_extents + Vector::splat(b.border_radius);
        scene.cuboid(iso(pose), Vector3::new(h.x, h.y, h.z), material);
    } else if let Some(s) = shape.as_ball() {
        scene.sphere(point(pose.translation), s.radius, material);
    } else if let Some(c) = shape.as_capsule() {
        let (a, b) = (c.segment.a, c.segment.b);
        scene.capsule(
            point(pose.transform_point(a)),
            point(pose.transform_point(b)),
            c.radius,
            material,
        );
    } else if let Some(c) = shape.as_cylinder() {
        scene.cylinder(iso(pose), c.radius, c.half_height, 0, material);
    }
}

/// Draws the world into `scene`; returns the point the camera tracks (the pelvis, at mid height).
pub fn draw(
    scene: &mut Scene,
    world: &World,
    humanoid: &Humanoid,
    feet: [RigidBodyHandle; 2],
    push_force: f64,
    push_axis: Vector,
) -> Point3<f64> {
    if let Some(c) = world.cylinder() {
        let body = &world.physics.bodies[c.body];
        scene.cylinder(iso(body.position()), c.radius, 0.5 * c.length, 8, CYLINDER);
    }
    for &h in &humanoid.built.bodies {
        let material = if feet.contains(&h) { FOOT } else { ROBOT };
        let body = &world.physics.bodies[h];
        for &ch in body.colliders() {
            collider(
                scene,
                &world.physics.colliders[ch],
                body.position(),
                material,
            );
        }
    }
    let pelvis = world.physics.bodies[humanoid.root_body()].center_of_mass();
    if push_force != 0.0 {
        let dir = push_axis * push_force.signum();
        let tip = pelvis - dir * 0.2;
        let tail = tip - dir * (0.01 * push_force.abs()).max(0.2);
        scene.arrow(point(tail), point(tip), 0.02, PUSH);
    }
    Point3::new(pelvis.x, pelvis.y, 0.5 * pelvis.z + 0.2)
}
