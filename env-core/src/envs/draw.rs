//! Scenes of the simplified models: the sagittal plane is world x–z (x forward, z up), so a planar
//! point (x, z) is drawn at (x, 0, z) and a clockwise planar angle φ is a rotation by φ about +y.

use crate::render::{Material, Scene};
use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector2, Vector3};

const CYLINDER: Material = Material::opaque([0.80, 0.55, 0.25]);
const FOOT: Material = Material::opaque([0.25, 0.25, 0.30]);
const BODY: Material = Material::opaque([0.20, 0.45, 0.85]);
const PUSH: Material = Material::opaque([0.90, 0.15, 0.15]);
/// Half the drawn width of the planar bodies across the plane.
const WIDTH: f64 = 0.15;
const SOLE_THICKNESS: f64 = 0.04;

pub fn at(p: Vector2<f64>) -> Point3<f64> {
    Point3::new(p.x, 0.0, p.y)
}

/// The pose of a body at planar point `p` turned by the clockwise planar angle `phi`.
pub fn planar_pose(p: Vector2<f64>, phi: f64) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::new(p.x, 0.0, p.y),
        UnitQuaternion::from_axis_angle(&Vector3::y_axis(), phi),
    )
}

/// The cylinder of radius `r0` rolled by `theta0`, centred at (r0 θ0, r0); the renderer's cylinder
/// axis is its pose's local y, which is already the world y (the rolling axis).
pub fn cylinder(scene: &mut Scene, r0: f64, theta0: f64) {
    let centre = Vector2::new(r0 * theta0, r0);
    scene.cylinder(planar_pose(centre, theta0), r0, 2.0 * WIDTH, 8, CYLINDER);
}

/// A sole plate along the foot's sole line through `sole_point`, from `-back` to `front` along
/// t(φ), lying on the sole's outer side (away from the cylinder).
pub fn sole(scene: &mut Scene, sole_point: Vector2<f64>, phi: f64, back: f64, front: f64) {
    let (t, n) = (
        Vector2::new(phi.cos(), -phi.sin()),
        Vector2::new(phi.sin(), phi.cos()),
    );
    let centre = sole_point + t * (0.5 * (front - back)) + n * (0.5 * SOLE_THICKNESS);
    let half = Vector3::new(0.5 * (front + back), WIDTH, 0.5 * SOLE_THICKNESS);
    scene.cuboid(planar_pose(centre, phi), half, FOOT);
}

/// A tooth of the geta: a thin plate standing between the sole and the tooth plane.
pub fn tooth(scene: &mut Scene, top: Vector2<f64>, bottom: Vector2<f64>, phi: f64) {
    let half = Vector3::new(0.015, WIDTH, 0.5 * (top - bottom).norm());
    scene.cuboid(planar_pose((top + bottom) * 0.5, phi), half, FOOT);
}

/// A flat plate (the frontal model's feet) centred at `centre`.
pub fn plate(scene: &mut Scene, centre: Point3<f64>, half_extents: Vector3<f64>) {
    scene.cuboid(
        Isometry3::translation(centre.x, centre.y, centre.z),
        half_extents,
        FOOT,
    );
}

/// The link from the ankle to the lump mass, and the mass.
pub fn body(scene: &mut Scene, ankle: Point3<f64>, mass: Point3<f64>) {
    scene.capsule(ankle, mass, 0.03, BODY);
    scene.sphere(mass, 0.12, BODY);
}

/// An arrow pushing the mass along the unit `axis` with `force` newtons (1 cm per newton, at least 20 cm).
pub fn push(scene: &mut Scene, mass: Point3<f64>, force: f64, axis: Vector3<f64>) {
    if force == 0.0 {
        return;
    }
    let dir = axis * force.signum();
    let tip = mass - dir * 0.13;
    scene.arrow(tip - dir * (0.01 * force.abs()).max(0.2), tip, 0.02, PUSH);
}
