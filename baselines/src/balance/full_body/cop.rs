//! COP measurement (2.16)–(2.20) from the ankle wrenches, and the simplified models' configuration
//! (§2.5.3, spec §4 "Configuration measurement"). Points are world-frame 3-vectors; the sagittal
//! plane is x–z and the angles are rotations about +y (see [`super`]).

use crate::control::ControlError;
use env_core::model::humanoid::Feet;
use nalgebra::{Matrix3x2, Vector2, Vector3};

/// The COP plane p = p0 + E[u; v] (2.16), E = [[cos α, 0], [0, 1], [−sin α, 0]].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CopPlane {
    pub p0: Vector3<f64>,
    /// Inclination α: the plane's in-plane sagittal direction is t(α) = (cos α, 0, −sin α).
    pub alpha: f64,
}

impl CopPlane {
    pub fn tangent(&self) -> Vector3<f64> {
        Vector3::new(self.alpha.cos(), 0.0, -self.alpha.sin())
    }

    pub fn normal(&self) -> Vector3<f64> {
        Vector3::new(self.alpha.sin(), 0.0, self.alpha.cos())
    }

    /// E of (2.16).
    pub fn basis(&self) -> Matrix3x2<f64> {
        let (s, c) = self.alpha.sin_cos();
        Matrix3x2::new(c, 0.0, 0.0, 1.0, -s, 0.0)
    }

    /// The point p0 + E[u; v].
    pub fn point(&self, uv: Vector2<f64>) -> Vector3<f64> {
        self.p0 + self.basis() * uv
    }

    /// In-plane coordinates Eᵀ(p − p0) of a point.
    pub fn coordinates(&self, p: &Vector3<f64>) -> Vector2<f64> {
        self.basis().transpose() * (p - self.p0)
    }
}

/// A contact wrench on the robot: force and moment about `point`, world axes.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct FootWrench {
    pub point: Vector3<f64>,
    pub force: Vector3<f64>,
    pub moment: Vector3<f64>,
}

/// The COP on `plane` of the summed wrenches (2.17)–(2.20): with f the net force, n_0 the net moment
/// about p0 and b = −Eᵀn_0, u = b₂/f_n and v = −b₁/f_n (f_n = f·n). Errors if the normal force is
/// below `min_normal` (no COP: the feet are unloaded or pulled).
pub fn measure_cop(
    plane: &CopPlane,
    wrenches: &[FootWrench],
    min_normal: f64,
) -> Result<Vector3<f64>, ControlError> {
    let (mut f, mut n0) = (Vector3::zeros(), Vector3::zeros());
    for w in wrenches {
        f += w.force;
        n0 += w.moment + (w.point - plane.p0).cross(&w.force);
    }
    let f_n = f.dot(&plane.normal());
    if f_n.is_nan() || f_n < min_normal {
        return Err(ControlError::InvalidValue {
            name: "contact",
            reason: format!(
                "the feet's normal force {f_n:.3} N is below {min_normal} N, so there is no COP"
            ),
        });
    }
    let b = -(plane.basis().transpose() * n0);
    Ok(plane.point(Vector2::new(b[1] / f_n, -b[0] / f_n)))
}

/// The measured configuration of the simplified models.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SimplifiedConfiguration {
    /// Cylinder roll θ0, foot roll θ1 (flat feet; 0 for geta), ankle angle θ2, link length change l.
    pub theta0: f64,
    pub theta1: f64,
    pub theta2: f64,
    pub l: f64,
    /// Sole inclination α = θ0 + θ1 (mean over the feet).
    pub alpha: f64,
    /// COP offset d along the COP plane from the mean model-ankle projection P0.
    pub d: f64,
}

impl SimplifiedConfiguration {
    /// The sagittal loop's measurement y = q of the geta model: [θ0, θ2, l] (geta) and, for flat
    /// feet (the flat model's I1 → 0 limit, see `super::geometry`), [θ0, θ1 + θ2, l].
    pub fn sagittal(&self, feet: Feet, out: &mut [f64]) {
        match feet {
            Feet::Flat => out.copy_from_slice(&[self.theta0, self.theta1 + self.theta2, self.l]),
            Feet::Geta => out.copy_from_slice(&[self.theta0, self.theta2, self.l]),
        }
    }
}

/// §2.5.3 for each foot, averaged over both (double support). For foot i with model-ankle projection
/// P0ᵢ on the COP plane and sole inclination αᵢ: d = (p_COP − P0ᵢ)·t(αᵢ); flat: θ1 = d/r0,
/// θ0 = αᵢ − d/r0; geta: θ0 = αᵢ, θ1 = 0. With the model ankle aᵢ = P0ᵢ + h_t n(αᵢ) and
/// Δ = COM − aᵢ in the x–z plane: θ2 = atan2(Δx, Δz) − αᵢ, l = |Δ| − l0.
pub fn measure_configuration(
    feet: Feet,
    r0: f64,
    l0: f64,
    h_t: f64,
    plane_points: &[Vector3<f64>; 2],
    alphas: &[f64; 2],
    cop: &Vector3<f64>,
    com: &Vector3<f64>,
) -> SimplifiedConfiguration {
    let mut out = SimplifiedConfiguration::default();
    for (p0, &alpha) in plane_points.iter().zip(alphas) {
        let (s, c) = alpha.sin_cos();
        let d = (cop.x - p0.x) * c - (cop.z - p0.z) * s;
        let (theta0, theta1) = match feet {
            Feet::Flat => (alpha - d / r0, d / r0),
            Feet::Geta => (alpha, 0.0),
        };
        let (ax, az) = (p0.x + h_t * s, p0.z + h_t * c);
        let (dx, dz) = (com.x - ax, com.z - az);
        out.theta0 += 0.5 * theta0;
        out.theta1 += 0.5 * theta1;
        out.theta2 += 0.5 * (dx.atan2(dz) - alpha);
        out.l += 0.5 * ((dx * dx + dz * dz).sqrt() - l0);
        out.alpha += 0.5 * alpha;
        out.d += 0.5 * d;
    }
    out
}
