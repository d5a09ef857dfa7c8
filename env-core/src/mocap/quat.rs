//! Quaternion log/exp and shortest-path slerp, written out so the double cover is handled
//! explicitly (q and −q are the same rotation; differences must take the short way round).

use nalgebra::{Quaternion, UnitQuaternion, Vector3};

/// The rotation vector (axis × angle, angle in [0, π]) of `q`.
pub fn log(q: &UnitQuaternion<f64>) -> Vector3<f64> {
    let (w, v) = if q.w < 0.0 {
        (-q.w, -q.imag())
    } else {
        (q.w, q.imag())
    };
    let s = v.norm();
    if s < 1e-12 {
        // angle ≈ 2 s, axis = v / s
        return 2.0 * v;
    }
    v * (2.0 * s.atan2(w) / s)
}

/// The rotation by the rotation vector `r`.
pub fn exp(r: &Vector3<f64>) -> UnitQuaternion<f64> {
    let angle = r.norm();
    if angle < 1e-12 {
        return UnitQuaternion::new_normalize(Quaternion::new(
            1.0,
            0.5 * r.x,
            0.5 * r.y,
            0.5 * r.z,
        ));
    }
    let half = 0.5 * angle;
    let v = r * (half.sin() / angle);
    UnitQuaternion::new_unchecked(Quaternion::new(half.cos(), v.x, v.y, v.z))
}

/// Shortest-path spherical interpolation: `a` at `alpha = 0`, `b` at `alpha = 1`.
pub fn slerp(a: &UnitQuaternion<f64>, b: &UnitQuaternion<f64>, alpha: f64) -> UnitQuaternion<f64> {
    a * exp(&(log(&(a.inverse() * b)) * alpha))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn log_exp_round_trip_and_short_way() {
        let q = UnitQuaternion::from_euler_angles(0.3, -1.2, 2.5);
        let r = log(&q);
        assert!(r.norm() <= std::f64::consts::PI + 1e-12);
        assert!(exp(&r).angle_to(&q) < 1e-12);
        // −q is the same rotation: same log
        let neg = UnitQuaternion::new_unchecked(-q.into_inner());
        assert!((log(&neg) - r).norm() < 1e-12);
    }

    #[test]
    fn slerp_midpoint_is_half_the_angle_about_the_same_axis() {
        let a = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), 0.2);
        let b = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), 1.4);
        let m = slerp(&a, &b, 0.5);
        let expect = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), 0.8);
        assert!(m.angle_to(&expect) < 1e-12);
        // across the double cover: b given as −b must interpolate the same way
        let nb = UnitQuaternion::new_unchecked(-b.into_inner());
        assert!(slerp(&a, &nb, 0.5).angle_to(&expect) < 1e-12);
    }
}
