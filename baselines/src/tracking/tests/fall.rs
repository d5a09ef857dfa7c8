//! Fall guard pieces against hand-computed values: the support hull, t_b, the weight law with
//! its rate limits, and the blend's end points.

use nalgebra::{UnitQuaternion, Vector2, Vector3};

use crate::tracking::{FallGuard, SupportPolygon};

#[test]
fn the_hull_of_two_soles_and_the_time_to_its_boundary() {
    // Two 0.25 x 0.10 soles side by side (y = ±0.1), corners in scrambled order, plus an
    // interior point that the hull must drop.
    let pts: Vec<Vector2<f64>> = [
        (0.19, 0.15),
        (-0.06, 0.05),
        (0.19, -0.05),
        (-0.06, -0.15),
        (0.0, 0.0),
        (-0.06, 0.15),
        (0.19, 0.05),
        (0.19, -0.15),
    ]
    .iter()
    .map(|&(x, y)| Vector2::new(x, y))
    .collect();
    let hull = SupportPolygon::hull(&pts);
    assert_eq!(hull.len, 4);
    let c = Vector2::new(0.05, 0.02);
    // Toward +x at 0.7 m/s: the toe edge x = 0.19 is 0.14 m away.
    let t = hull.time_to_boundary(&c, &Vector2::new(0.7, 0.0));
    assert!((t - 0.2).abs() < 1e-12, "{t}");
    // Diagonal: the first edge hit is y = 0.15 (0.13 m at 1 m/s) before x = 0.19 (0.14 m).
    let t = hull.time_to_boundary(&c, &Vector2::new(1.0, 1.0));
    assert!((t - 0.13).abs() < 1e-12, "{t}");
    assert_eq!(hull.time_to_boundary(&c, &Vector2::zeros()), f64::INFINITY);
    assert_eq!(
        hull.time_to_boundary(&Vector2::new(0.3, 0.0), &Vector2::zeros()),
        0.0
    );
    // A point or an edge supports nothing.
    let edge = SupportPolygon::hull(&pts[..1]);
    assert_eq!(edge.time_to_boundary(&pts[0], &Vector2::zeros()), 0.0);
}

#[test]
fn the_weight_law_and_its_rate_limits() {
    let g = FallGuard::new(vec![0.0; 7], 0.2, 1.0).unwrap();
    assert_eq!(g.weight(0.1, 0.0), 1.0);
    assert!((g.weight(0.6, 0.0) - 0.5).abs() < 1e-12);
    assert_eq!(g.weight(2.0, 1.0), 0.0);
    assert_eq!(g.weight(f64::INFINITY, 0.3), 0.0);
    let g = g.with_rates(0.1, 1.0, 0.01).unwrap();
    // Rises by at most 0.1 and falls by at most 0.01 per step.
    assert!((g.weight(0.0, 0.2) - 0.3).abs() < 1e-12);
    assert!((g.weight(5.0, 0.2) - 0.19).abs() < 1e-12);
    assert!(FallGuard::new(vec![0.0; 7], 1.0, 0.5).is_err());
    assert!(FallGuard::new(vec![f64::NAN; 7], 0.1, 0.5).is_err());
    assert!(FallGuard::new(vec![0.0; 7], 0.1, 0.5)
        .unwrap()
        .with_rates(-1.0, 0.0, 0.01)
        .is_err());
}

#[test]
fn the_blend_runs_from_main_to_safe() {
    let yaw = |a: f64| UnitQuaternion::from_axis_angle(&Vector3::z_axis(), a);
    let pose = |x: f64, r: UnitQuaternion<f64>, j: f64| vec![x, 0.0, 0.9, r.i, r.j, r.k, r.w, j];
    let safe = pose(0.0, yaw(0.0), 0.0);
    let main = pose(1.0, yaw(1.0), 2.0);
    let g = FallGuard::new(safe.clone(), 0.1, 0.5).unwrap();
    let (v, a) = (vec![1.0; 7], vec![2.0; 7]);
    let (mut q, mut vo, mut ao) = (vec![0.0; 8], vec![0.0; 7], vec![0.0; 7]);
    g.blend(0.25, &main, &v, &a, &mut q, &mut vo, &mut ao);
    let want = pose(0.75, yaw(0.75), 1.5);
    for k in 0..8 {
        assert!((q[k] - want[k]).abs() < 1e-12, "{q:?} vs {want:?}");
    }
    assert!(vo.iter().all(|x| (x - 0.75).abs() < 1e-15));
    assert!(ao.iter().all(|x| (x - 1.5).abs() < 1e-15));
    g.blend(1.0, &main, &v, &a, &mut q, &mut vo, &mut ao);
    for k in 0..8 {
        assert!((q[k] - safe[k]).abs() < 1e-12);
    }
}
