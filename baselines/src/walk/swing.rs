//! Swing-foot reference trajectories of the static gait (states c-e of [`super::StepMachine`],
//! spec §7.1), in the sagittal plane relative to the cylinder axis.
//!
//! A foot on the cylinder is placed by its polar angle β from the top (clockwise positive, forward,
//! as θ0) and the height h of its sole above the surface; its pitch is β, so a foot at h = 0 is
//! tangent to the cylinder (horizontal on top). Lift (c) raises the swing foot from h = 0 to the
//! clearance H at its angle β_s; swing (d) carries it at height H to the touchdown angle β_t (the
//! support foot's angle rotated −α about the axis); touchdown (e) lowers it to h = 0. Each segment
//! follows the minimum-jerk profile s(τ) = 10τ³ − 15τ⁴ + 6τ⁵, which starts and ends at rest.

use crate::control::ControlError;
use nalgebra::Vector2;

/// A foot's reference in the cylinder-axis frame (x forward, z up).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FootPose {
    /// Sole-centre position (m) and its velocity (m/s).
    pub position: Vector2<f64>,
    pub velocity: Vector2<f64>,
    /// Sole pitch (rad, clockwise positive) and its rate.
    pub pitch: f64,
    pub pitch_rate: f64,
}

/// Which segment of the swing.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SwingSegment {
    Lift,
    Swing,
    TouchDown,
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SwingPlan {
    /// Cylinder radius (m) and the swing clearance H (m).
    pub radius: f64,
    pub clearance: f64,
    /// Polar angles of the lift-off and touchdown points (rad).
    pub lift_angle: f64,
    pub touchdown_angle: f64,
    /// Durations of the lift, the swing and the touchdown (s).
    pub durations: [f64; 3],
}

/// s(τ), ds/dτ of the minimum-jerk profile on τ ∈ [0, 1].
fn min_jerk(tau: f64) -> (f64, f64) {
    let t = tau.clamp(0.0, 1.0);
    let s = t * t * t * (10.0 + t * (-15.0 + 6.0 * t));
    let ds = 30.0 * t * t * (1.0 - t) * (1.0 - t);
    (s, ds)
}

impl SwingPlan {
    /// The swing of a foot lifting off at `lift_angle` and landing α behind the support foot at
    /// `support_angle`.
    pub fn new(
        radius: f64,
        clearance: f64,
        lift_angle: f64,
        support_angle: f64,
        alpha: f64,
        durations: [f64; 3],
    ) -> Result<Self, ControlError> {
        for (name, v) in [
            ("radius", radius),
            ("clearance", clearance),
            ("lift_duration", durations[0]),
            ("swing_duration", durations[1]),
            ("touchdown_duration", durations[2]),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(ControlError::InvalidValue {
                    name,
                    reason: format!("must be a finite number > 0, got {v}"),
                });
            }
        }
        if ![lift_angle, support_angle, alpha]
            .iter()
            .all(|v| v.is_finite())
        {
            return Err(ControlError::NonFinite {
                name: "lift_angle, support_angle, alpha",
            });
        }
        Ok(SwingPlan {
            radius,
            clearance,
            lift_angle,
            touchdown_angle: support_angle - alpha,
            durations,
        })
    }

    pub fn duration(&self) -> f64 {
        self.durations.iter().sum()
    }

    /// The segment and the reference at time `t` since lift-off (held at the ends outside
    /// [0, duration]).
    pub fn at(&self, t: f64) -> (SwingSegment, FootPose) {
        let [d_lift, d_swing, d_down] = self.durations;
        let h_max = self.clearance;
        let (b0, b1) = (self.lift_angle, self.touchdown_angle);
        // (segment, β, β̇, h, ḣ)
        let (segment, beta, beta_rate, h, h_rate) = if t < d_lift {
            let (s, ds) = min_jerk(t / d_lift);
            (SwingSegment::Lift, b0, 0.0, h_max * s, h_max * ds / d_lift)
        } else if t < d_lift + d_swing {
            let (s, ds) = min_jerk((t - d_lift) / d_swing);
            let b = b0 + (b1 - b0) * s;
            (SwingSegment::Swing, b, (b1 - b0) * ds / d_swing, h_max, 0.0)
        } else {
            let (s, ds) = min_jerk((t - d_lift - d_swing) / d_down);
            (
                SwingSegment::TouchDown,
                b1,
                0.0,
                h_max * (1.0 - s),
                -h_max * ds / d_down,
            )
        };
        let rho = self.radius + h;
        let (sb, cb) = beta.sin_cos();
        let radial = Vector2::new(sb, cb);
        let tangent = Vector2::new(cb, -sb);
        (
            segment,
            FootPose {
                position: radial * rho,
                velocity: radial * h_rate + tangent * (rho * beta_rate),
                pitch: beta,
                pitch_rate: beta_rate,
            },
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn plan() -> SwingPlan {
        SwingPlan::new(0.254, 0.03, 0.0, -0.1, 0.1, [0.3, 0.5, 0.3]).unwrap()
    }

    #[test]
    fn swing_starts_at_the_lift_point_and_lands_alpha_behind_the_support_foot() {
        let p = plan();
        let (seg, start) = p.at(0.0);
        assert_eq!(seg, SwingSegment::Lift);
        assert!((start.position - Vector2::new(0.0, 0.254)).amax() < 1e-15);
        let (seg, end) = p.at(p.duration());
        assert_eq!(seg, SwingSegment::TouchDown);
        let beta: f64 = -0.2;
        assert!((end.position - Vector2::new(beta.sin(), beta.cos()) * 0.254).amax() < 1e-15);
        assert!((end.pitch - beta).abs() < 1e-15);
        // At rest at lift-off, at every segment boundary and at touchdown.
        for t in [0.0, 0.3, 0.8, 1.1] {
            let (_, pose) = p.at(t);
            assert!(
                pose.velocity.amax() < 1e-12 && pose.pitch_rate.abs() < 1e-12,
                "t = {t}"
            );
        }
    }

    #[test]
    fn velocities_are_the_derivatives_and_the_swing_keeps_its_clearance() {
        let p = plan();
        let h = 1e-6;
        for k in 1..110 {
            let t = k as f64 * 0.01;
            let (seg, pose) = p.at(t);
            let d = (p.at(t + h).1.position - p.at(t - h).1.position) / (2.0 * h);
            assert!(
                (d - pose.velocity).amax() < 1e-6,
                "t = {t}: {d} vs {}",
                pose.velocity
            );
            let dp = (p.at(t + h).1.pitch - p.at(t - h).1.pitch) / (2.0 * h);
            assert!((dp - pose.pitch_rate).abs() < 1e-6, "t = {t}");
            // Never below the surface; the full clearance while it moves along the cylinder.
            let rho = pose.position.norm();
            assert!(rho >= 0.254 - 1e-15);
            if seg == SwingSegment::Swing {
                assert!((rho - 0.284).abs() < 1e-12);
            }
        }
    }

    #[test]
    fn bad_arguments_name_the_parameter() {
        let e = SwingPlan::new(0.254, 0.0, 0.0, 0.0, 0.1, [0.3, 0.5, 0.3]).unwrap_err();
        assert!(e.to_string().starts_with("invalid clearance:"), "{e}");
        let e = SwingPlan::new(0.254, 0.03, 0.0, 0.0, 0.1, [0.3, -1.0, 0.3]).unwrap_err();
        assert!(e.to_string().starts_with("invalid swing_duration:"), "{e}");
        let e = SwingPlan::new(0.254, 0.03, f64::NAN, 0.0, 0.1, [0.3, 0.5, 0.3]).unwrap_err();
        assert!(e.to_string().contains("lift_angle"), "{e}");
    }
}
