//! The PD law and the edge/point projections (4.8)-(4.11).

use env_core::rng::Rng;
use nalgebra::{DMatrix, DVector, Matrix3, Vector3, Vector6};

use crate::tracking::pd::{
    joint_accel, link_accel, project_edge, project_point, stop_clip, ContactState, LinkError,
};

fn random3(rng: &mut Rng) -> Vector3<f64> {
    Vector3::from_fn(|_, _| rng.uniform_in(-0.2, 0.2))
}

/// Acceleration of a body point p for link acceleration [a; α] without velocity products.
fn point_accel(r: &Vector6<f64>, p: &Vector3<f64>) -> Vector3<f64> {
    let a = Vector3::new(r[0], r[1], r[2]);
    let alpha = Vector3::new(r[3], r[4], r[5]);
    a + alpha.cross(p)
}

/// Orthogonal projection onto {r : C r = 0} by SVD of C: an independent reference.
fn null_space_projection(c: &DMatrix<f64>, r0: &Vector6<f64>) -> Vector6<f64> {
    let svd = c.clone().svd(false, true);
    let v_t = svd.v_t.unwrap();
    let r0 = DVector::from_column_slice(r0.as_slice());
    let mut row_space = DVector::zeros(6);
    for (k, s) in svd.singular_values.iter().enumerate() {
        if *s > 1e-10 {
            let v = v_t.row(k).transpose();
            row_space += &v * v.dot(&r0);
        }
    }
    Vector6::from_iterator((r0 - row_space).iter().copied())
}

/// Rows a + α × p = 0, i.e. [I, −[p×]] r = 0, for each vertex.
fn vertex_constraints(points: &[Vector3<f64>]) -> DMatrix<f64> {
    let mut c = DMatrix::zeros(3 * points.len(), 6);
    for (k, p) in points.iter().enumerate() {
        c.view_mut((3 * k, 0), (3, 3))
            .copy_from(&Matrix3::identity());
        c.view_mut((3 * k, 3), (3, 3))
            .copy_from(&(-p.cross_matrix()));
    }
    c
}

#[test]
fn edge_projection_keeps_the_edge_still_and_is_orthogonal() {
    let mut rng = Rng::new(41);
    for _ in 0..200 {
        let (p1, p2) = (random3(&mut rng), random3(&mut rng));
        let r0 = Vector6::from_fn(|_, _| rng.normal());
        let r = project_edge(&p1, &p2, &r0).unwrap();
        assert!(point_accel(&r, &p1).norm() < 1e-12);
        assert!(point_accel(&r, &p2).norm() < 1e-12);
        let reference = null_space_projection(&vertex_constraints(&[p1, p2]), &r0);
        assert!((r - reference).norm() < 1e-10, "{r} vs {reference}");
        assert!((project_edge(&p1, &p2, &r).unwrap() - r).norm() < 1e-12);
    }
    assert!(project_edge(&Vector3::x(), &Vector3::x(), &Vector6::zeros()).is_err());
}

#[test]
fn point_projection_keeps_the_vertex_still_and_is_orthogonal() {
    let mut rng = Rng::new(42);
    for _ in 0..200 {
        let p1 = random3(&mut rng);
        let r0 = Vector6::from_fn(|_, _| rng.normal());
        let r = project_point(&p1, &r0);
        assert!(point_accel(&r, &p1).norm() < 1e-12);
        let reference = null_space_projection(&vertex_constraints(&[p1]), &r0);
        assert!((r - reference).norm() < 1e-10);
    }
}

#[test]
fn pd_laws_by_contact_state() {
    let q_ref = [0.1, -0.2, 0.3];
    let qd_ref = [1.0, 0.0, -1.0];
    let qdd_ref = [0.5, 0.5, 0.5];
    let q = [0.0, 0.0, 0.0];
    let qd = [0.0, 1.0, 0.0];
    let mut out = [0.0; 3];
    joint_accel(&q_ref, &qd_ref, &qdd_ref, &q, &qd, 100.0, 20.0, &mut out).unwrap();
    assert_eq!(
        out,
        [0.5 + 20.0 + 10.0, 0.5 - 20.0 - 20.0, 0.5 - 20.0 + 30.0]
    );
    let e = joint_accel(&q_ref, &qd_ref, &qdd_ref, &q[..2], &qd, 1.0, 1.0, &mut out).unwrap_err();
    assert!(e.to_string().starts_with("q must have shape (3,)"), "{e}");

    let err = LinkError {
        acc_ref: Vector6::repeat(1.0),
        vel_error: Vector6::repeat(0.5),
        pose_error: Vector6::repeat(0.01),
    };
    let free = link_accel(&ContactState::Free, &err, 100.0, 20.0).unwrap();
    assert!((free - Vector6::repeat(1.0 + 10.0 + 1.0)).norm() < 1e-12);
    assert_eq!(
        link_accel(&ContactState::Face, &err, 100.0, 20.0).unwrap(),
        Vector6::zeros()
    );
    let p1 = Vector3::new(0.1, 0.05, -0.05);
    let point = link_accel(&ContactState::Point(p1), &err, 100.0, 20.0).unwrap();
    assert!((point - project_point(&p1, &free)).norm() < 1e-12);
}

/// Integrated at the clipped acceleration for the horizon, a joint heading for a stop arrives at
/// it exactly; inside the range, far from either stop, the acceleration passes unchanged.
#[test]
fn the_stop_clip_brings_a_joint_to_its_stop_at_the_horizon() {
    let (lower, upper, h) = (-0.4, 0.4, 0.1);
    let mut rng = Rng::new(5);
    for _ in 0..1000 {
        let q = rng.uniform_in(-0.45, 0.45);
        let qd = rng.uniform_in(-3.0, 3.0);
        let qdd = rng.uniform_in(-500.0, 500.0);
        let a = stop_clip(qdd, q, qd, lower, upper, h);
        let at_horizon = q + qd * h + 0.5 * a * h * h;
        if a != qdd {
            let stop = if a < qdd { upper } else { lower };
            assert!((at_horizon - stop).abs() < 1e-12, "{at_horizon} vs {stop}");
        } else {
            assert!(at_horizon >= lower - 1e-12 && at_horizon <= upper + 1e-12);
        }
    }
    assert_eq!(stop_clip(3.0, 0.0, 0.0, lower, upper, h), 3.0);
}
