//! The contact gate: which of the reference's contact vertices the robot's sole can carry.

use env_core::mocap::ContactState;
use env_core::model::humanoid::{humanoid, Feet, FEET_LINKS};
use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};

use crate::tracking::contact_links::{gate_vertices, select_vertices, ContactLink};

/// The left foot pitched `pitch` rad nose down, its real toe edge on the floor: the margin's
/// vertices (moved inward) and the real corners, in the world frame, and the link origin.
fn toe_stand(margin: f64, pitch: f64) -> ([Vector3<f64>; 4], [Vector3<f64>; 4], Vector3<f64>) {
    let robot = humanoid(Feet::Flat);
    let link = ContactLink::new(&robot, FEET_LINKS[0], margin).unwrap();
    let rotation = UnitQuaternion::from_axis_angle(&Vector3::y_axis(), pitch);
    let toe_z = (rotation * link.edges[2]).z;
    let pose = Isometry3::from_parts(Translation3::new(0.0, 0.0, -toe_z), rotation);
    let world = link.sole.corners.map(|c| (pose * Point3::from(c)).coords);
    let edges = link.edges.map(|c| (pose * Point3::from(c)).coords);
    (world, edges, pose.translation.vector)
}

/// Regression: the gate measured the margin's vertex, which a sole on its toes holds 6.5 mm up
/// for cmu_05_12's 40° toe stand, so the toe the reference stood on never carried force.
#[test]
fn a_sole_on_its_toe_edge_passes_the_gate_by_its_real_corner() {
    let (world, edges, origin) = toe_stand(0.01, 0.7);
    assert!(edges[2].z.abs() < 1e-12 && edges[3].z.abs() < 1e-12);
    for state in [ContactState::Point, ContactState::Edge] {
        let mut verts = select_vertices(state, &world, &origin);
        let n = verts.len;
        let lowest_vertex = verts
            .as_slice()
            .iter()
            .map(|r| origin.z + r.z)
            .fold(f64::INFINITY, f64::min);
        // The vertex itself is above a 5 mm gate: gating on it would drop the toe.
        assert!(lowest_vertex > 0.005, "{lowest_vertex}");
        gate_vertices(&mut verts, &edges, 0.005);
        assert_eq!(verts.len, n, "{state:?}");
    }
    // A face contact keeps only the toe's two corners: the heel is in the air.
    let mut verts = select_vertices(ContactState::Face, &world, &origin);
    gate_vertices(&mut verts, &edges, 0.005);
    assert_eq!(verts.len, 2);
    // Lifted 6 mm, the real toe is above the gate too.
    let up = Vector3::new(0.0, 0.0, 0.006);
    let (world, edges, origin) = (world.map(|p| p + up), edges.map(|p| p + up), origin + up);
    let mut verts = select_vertices(ContactState::Point, &world, &origin);
    gate_vertices(&mut verts, &edges, 0.005);
    assert_eq!(verts.len, 0);
}
