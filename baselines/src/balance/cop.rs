//! Desired centre of pressure from the balance loop's estimate: flat feet (2.11), geta feet
//! (2.12)–(2.15) with the spec's repairs (ψ = θ0 + θ2, f_z in place of f_y, the exact lump-mass
//! acceleration including l̇ and l̈). Points are (x, z) in the sagittal plane; angles clockwise
//! positive, n(φ) = (sin φ, cos φ), t(φ) = (cos φ, −sin φ) (spec conventions).

use super::LqrBalance;
use crate::control::ControlError;
use env_core::sim::models::GetaFoot;

fn n(phi: f64) -> [f64; 2] {
    [phi.sin(), phi.cos()]
}

fn t(phi: f64) -> [f64; 2] {
    [phi.cos(), -phi.sin()]
}

/// (2.11): P_COP^d = P0 + r0 θ̂1 t(α), with P0 the ankle projected onto the COP plane, α = θ0 + θ1
/// the measured sole inclination and θ̂1 = (Cx̂)₂ the estimated foot roll.
pub fn flat_desired_cop(p0: [f64; 2], alpha: f64, theta1_hat: f64, r0: f64) -> [f64; 2] {
    let d = r0 * theta1_hat;
    let t = t(alpha);
    [p0[0] + d * t[0], p0[1] + d * t[1]]
}

/// The geometry and lump mass that (2.12)–(2.15) need.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GetaCopModel {
    /// Cylinder radius.
    pub r0: f64,
    /// Ankle distance from the cylinder axis (spec §2 ρ, printed "h" in M).
    pub rho: f64,
    /// Nominal link length.
    pub l0: f64,
    /// Ankle height above the tooth (COP) plane (printed "h" in (2.15)).
    pub h_t: f64,
    /// Lump mass.
    pub m2: f64,
    /// Gravity.
    pub g: f64,
}

impl GetaCopModel {
    /// The geometry of a geta-foot model.
    pub fn of(model: &GetaFoot) -> Self {
        let p = &model.params;
        GetaCopModel {
            r0: p.r0,
            rho: model.rho(),
            l0: p.l0,
            h_t: model.geometry.h_t,
            m2: p.m2,
            g: p.g,
        }
    }

    /// Exact lump-mass acceleration (spec §4 step 2), q = [θ0, θ2, l]:
    /// p̈ = r0θ̈0 e_x + ρ(θ̈0 t(θ0) − θ̇0² n(θ0)) + l̈ n(ψ) + 2l̇ψ̇ t(ψ) + L(ψ̈ t(ψ) − ψ̇² n(ψ)).
    pub fn lump_acceleration(&self, q: [f64; 3], qd: [f64; 3], qdd: [f64; 3]) -> [f64; 2] {
        let (th0, psi, l) = (q[0], q[0] + q[1], self.l0 + q[2]);
        let (w0, wpsi, ld) = (qd[0], qd[0] + qd[1], qd[2]);
        let (a0, apsi, ldd) = (qdd[0], qdd[0] + qdd[1], qdd[2]);
        let (n0, t0, np, tp) = (n(th0), t(th0), n(psi), t(psi));
        let mut p = [0.0; 2];
        for i in 0..2 {
            p[i] = self.rho * (a0 * t0[i] - w0 * w0 * n0[i])
                + ldd * np[i]
                + 2.0 * ld * wpsi * tp[i]
                + l * (apsi * tp[i] - wpsi * wpsi * np[i]);
        }
        p[0] += self.r0 * a0;
        p
    }

    /// COP offset s along the sole from the ankle's projection (2.15):
    /// s = −[(f_x cos θ0 − f_z sin θ0) h_t + τ] / (f_x sin θ0 + f_z cos θ0), f = m2(p̈ + g e_z).
    /// That is the moment balance about the ankle: the support force f acting at the COP, h_t below
    /// the ankle and s along the sole, has the ankle moment τ.
    pub fn cop_offset(
        &self,
        q: [f64; 3],
        qd: [f64; 3],
        qdd: [f64; 3],
        tau: f64,
    ) -> Result<f64, ControlError> {
        let p = self.lump_acceleration(q, qd, qdd);
        let (fx, fz) = (self.m2 * p[0], self.m2 * (p[1] + self.g));
        let (s0, c0) = q[0].sin_cos();
        let normal = fx * s0 + fz * c0;
        if normal.is_nan() || normal <= 0.0 {
            return Err(ControlError::InvalidValue {
                name: "state",
                reason: format!(
                    "the estimated support force pulls the foot off the cylinder (normal force \
                     {normal:.3} N <= 0), so no COP exists"
                ),
            });
        }
        Ok(-((fx * c0 - fz * s0) * self.h_t + tau) / normal)
    }

    /// (2.14): P_COP^d = P0 + s t(θ̂0).
    pub fn desired_cop(
        &self,
        p0: [f64; 2],
        q: [f64; 3],
        qd: [f64; 3],
        qdd: [f64; 3],
        tau: f64,
    ) -> Result<[f64; 2], ControlError> {
        let s = self.cop_offset(q, qd, qdd, tau)?;
        let t = t(q[0]);
        Ok([p0[0] + s * t[0], p0[1] + s * t[1]])
    }

    /// The desired COP of a geta loop's last step: θ̂, θ̂̇ from the estimate behind the action, θ̂̈ from
    /// the observer rate (2.6) including its correction F(y − Cx̂) (spec §4 step 1, our choice), and τ
    /// the applied (clipped) ankle torque.
    pub fn desired_cop_of(
        &self,
        loop_: &LqrBalance,
        p0: [f64; 2],
    ) -> Result<[f64; 2], ControlError> {
        if loop_.plane() != super::BalancePlane::SagittalGeta {
            return Err(ControlError::InvalidValue {
                name: "loop_",
                reason: format!("must be a SagittalGeta loop, got {:?}", loop_.plane()),
            });
        }
        let x = loop_.applied_estimate();
        let xd = loop_.estimate_rate();
        let q = [x[0], x[1], x[2]];
        let qd = [x[3], x[4], x[5]];
        let qdd = [xd[3], xd[4], xd[5]];
        self.desired_cop(p0, q, qd, qdd, loop_.last_input()[0])
    }
}
