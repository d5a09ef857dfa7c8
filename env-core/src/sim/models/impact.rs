//! The collision model of the cyclic gait (dissertation §3.4.2, spec §7.2): the swing foot lands on
//! the rolling cylinder while the support foot leaves it, and impulses change every velocity.
//!
//! Bodies and coordinates (3.8)-(3.10), measured from the cylinder axis: the cylinder
//! q_o = [x_o, y_o, θ0] and each leg q = [x, y, α, θ2, l] (ankle position, foot angle α = θ0 + θ1,
//! ankle angle, link extension). Unknowns of (3.29), q̇ ∈ ℝ²⁶ = [o⁺ 0:3, s⁺ 3:8, c⁺ 8:13, c⁻ 13:18,
//! F0 18:20, F1 20:22, F2 22:24, F3 24:26]; Q is 23 × 26 (the spec's block table, with its print
//! fixes: the symmetric M_C, J_OC/J_OS in the leg columns, J_MS q̇_s⁻ in the (3.24a) rows).
//!
//! Q has rank 23; its three free directions are the swing leg's pre-impact velocity. We name them
//! w = [α̇_c⁻, θ̇_c2⁻, l̇_c⁻] (ẋ_c⁻, ẏ_c⁻ follow from the hip constraint (3.24a)), so that every
//! solution of (3.29) is q̇ = q̇_p + Z w, with q̇_p and Z from one LU of the square system [Q; S]
//! (S selects w). Given w this is the physical impact map; the gait optimizer searches over w.
//!
//! **[A] hip mass.** The print gives each leg the lump mass m2 and inertia I2, so the colliding
//! system carries the body twice. [`HipMass::Split`] (our default) gives each leg m2/2 and I2/2: the
//! two halves meet at the hip (3.24), so the body's translational momentum is m2·v_hip as in the
//! single-support model. [`HipMass::Printed`] reproduces the print.
//!
//! **Support contact.** The print keeps the support foot stuck through the impact (3.23b), so its
//! impulse F2 must hold it down. With the friction cones fixed (F·n ≥ 0, spec §7.2) that is
//! impossible whenever the landing would lift the trailing foot, and the only cyclic impacts left
//! carry zero impulse. We therefore also model the support foot *releasing*
//! ([`SupportContact::Release`]): F2 = 0 replaces (3.23b), and the foot must separate (its normal
//! velocity relative to the cylinder ≥ 0). Between the two, the foot may stay touching and slide
//! ([`SupportContact::SlideForward`] / [`SupportContact::SlideBackward`]: zero normal relative
//! velocity, F2 on the edge of its cone against the slip). [`physical_impact`] picks the consistent
//! mode of this complementarity between F2 and the foot's relative velocity.
//!
//! The flat-foot landing configuration is found by the pseudoinverse IK (3.37) on the COM position
//! (3.25) with the spec's fixed Jacobian (J11 without the extra r0): [`landing_configuration`].

use super::SagittalParams;
use crate::env::{require_positive, EnvError};
use nalgebra::{
    Matrix2, Matrix2x3, Matrix2x4, Matrix2x5, Matrix3, Matrix5, SMatrix, SVector, Vector2, Vector3,
    Vector4, Vector5,
};
use std::fmt;

/// Flat-foot state x = [θ0, θ1, θ2, l, θ̇0, θ̇1, θ̇2, l̇] (spec §1).
pub type FlatState = SVector<f64, 8>;
/// The unknowns of (3.29).
pub type ImpactVector = SVector<f64, 26>;

/// Column offsets of the blocks of q̇ in (3.29).
pub mod col {
    pub const O_PLUS: usize = 0;
    pub const S_PLUS: usize = 3;
    pub const C_PLUS: usize = 8;
    pub const C_MINUS: usize = 13;
    pub const F0: usize = 18;
    pub const F1: usize = 20;
    pub const F2: usize = 22;
    pub const F3: usize = 24;
}

const ROWS: usize = 23;
const UNKNOWNS: usize = 26;

/// How the lump mass is shared between the two legs in the collision model ([A], module docs).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum HipMass {
    /// Each leg carries m2/2 and I2/2.
    Split,
    /// Each leg carries m2 and I2, as printed.
    Printed,
}

impl HipMass {
    pub fn parse(s: &str) -> Result<HipMass, EnvError> {
        match s {
            "split" => Ok(HipMass::Split),
            "printed" => Ok(HipMass::Printed),
            _ => Err(EnvError::config(
                "hip_mass",
                format!("must be \"split\" or \"printed\", got {s:?}"),
            )),
        }
    }

    fn share(self) -> f64 {
        match self {
            HipMass::Split => 0.5,
            HipMass::Printed => 1.0,
        }
    }
}

/// Whether the support foot stays on the cylinder through the impact (3.23b), leaves it (F2 = 0),
/// or stays on it sliding along the sole's direction t(α) (forward: toward the toe) with F2 on the
/// edge of its friction cone that opposes the slip.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SupportContact {
    Stick,
    Release,
    SlideForward,
    SlideBackward,
}

/// Parameters of the collision model: the flat-foot model's bodies, the friction coefficient of
/// every contact (3.20) and the hip-mass choice.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ImpactParams {
    pub model: SagittalParams,
    /// Friction coefficient μ of the floor and both feet. The dissertation gives no value.
    pub mu: f64,
    pub hip_mass: HipMass,
}

impl Default for ImpactParams {
    fn default() -> Self {
        ImpactParams {
            model: SagittalParams::default(),
            mu: 1.0,
            hip_mass: HipMass::Split,
        }
    }
}

impl ImpactParams {
    pub fn validate(&self) -> Result<(), EnvError> {
        self.model.validate()?;
        require_positive("mu", self.mu)
    }
}

/// A collision that cannot be computed.
#[derive(Clone, Debug, PartialEq)]
pub enum ImpactError {
    /// A state or configuration entry is NaN or infinite.
    NonFinite { what: &'static str },
    /// [Q; S] is singular (only for degenerate geometry, e.g. a leg of zero length).
    Singular,
    /// The IK (3.37) did not bring the COM to its target.
    IkDiverged { residual: f64 },
}

impl fmt::Display for ImpactError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ImpactError::NonFinite { what } => write!(f, "{what} must contain only finite numbers"),
            ImpactError::Singular => write!(
                f,
                "the collision system [Q; S] is singular (degenerate leg geometry)"
            ),
            ImpactError::IkDiverged { residual } => write!(
                f,
                "the landing IK did not converge: the COM misses its target by {residual:.3e} m"
            ),
        }
    }
}

impl std::error::Error for ImpactError {}

/// One leg's quantities at a flat-foot configuration θ = [θ0, θ1, θ2, l].
#[derive(Clone, Copy, Debug)]
pub struct Leg {
    /// q = [x, y, α, θ2, l].
    pub q: Vector5<f64>,
    /// Cylinder point under the foot (J_CO / J_SO), on q_o.
    pub j_cyl: Matrix2x3<f64>,
    /// Foot point on the cylinder (J_OC / J_OS), on the leg's q.
    pub j_foot: Matrix2x5<f64>,
    /// Hip / lump mass (J_MC / J_MS).
    pub j_hip: Matrix2x5<f64>,
    /// Mass matrix (M_C / M_S) with the leg's share of the lump mass.
    pub mass: Matrix5<f64>,
    /// Friction rows N_iᵀ (3.20), with the spec's fixed second row.
    pub friction: Matrix2<f64>,
}

impl Leg {
    pub fn new(params: &ImpactParams, theta: &Vector4<f64>) -> Leg {
        let SagittalParams {
            m1,
            i1,
            m2,
            i2,
            r0,
            l0,
            ..
        } = params.model;
        let share = params.hip_mass.share();
        let (m2, i2) = (m2 * share, i2 * share);
        let (th1, th2, l) = (theta[1], theta[2], theta[3]);
        let alpha = theta[0] + th1;
        let (sa, ca) = alpha.sin_cos();
        let x = r0 * (sa - th1 * ca);
        let y = r0 * (ca + th1 * sa);
        // λ = (x − x_o) cos α − (y − y_o) sin α = −r0 θ1: the contact's offset along the sole.
        let lambda = -r0 * th1;
        let (s, c) = (alpha + th2).sin_cos();
        let len = l0 + l;
        #[rustfmt::skip]
        let j_cyl = Matrix2x3::new(
            1.0, 0.0, r0 * ca,
            0.0, 1.0, -r0 * sa,
        );
        #[rustfmt::skip]
        let j_foot = Matrix2x5::new(
            1.0, 0.0, lambda * sa, 0.0, 0.0,
            0.0, 1.0, lambda * ca, 0.0, 0.0,
        );
        #[rustfmt::skip]
        let j_hip = Matrix2x5::new(
            1.0, 0.0, len * c, len * c, s,
            0.0, 1.0, -len * s, -len * s, c,
        );
        let m3 = m2 * len * len + i2;
        let (a, b) = (m2 * len * c, -m2 * len * s);
        #[rustfmt::skip]
        let mass = Matrix5::new(
            m1 + m2, 0.0, a, a, m2 * s,
            0.0, m1 + m2, b, b, m2 * c,
            a, b, m3 + i1, m3, 0.0,
            a, b, m3, m3, 0.0,
            m2 * s, m2 * c, 0.0, 0.0, m2,
        );
        let mu = params.mu;
        #[rustfmt::skip]
        let friction = Matrix2::new(
            mu * sa + ca, mu * ca - sa,
            mu * sa - ca, mu * ca + sa,
        );
        Leg {
            q: Vector5::new(x, y, alpha, th2, l),
            j_cyl,
            j_foot,
            j_hip,
            mass,
            friction,
        }
    }

    /// Lump-mass position relative to the cylinder axis (3.17).
    pub fn hip(&self, params: &ImpactParams) -> Vector2<f64> {
        let len = params.model.l0 + self.q[4];
        let psi = self.q[2] + self.q[3];
        Vector2::new(self.q[0] + len * psi.sin(), self.q[1] + len * psi.cos())
    }
}

/// Pre-impact world velocities (3.28) of the cylinder and the support leg at the flat-foot state x.
pub fn pre_impact_velocities(r0: f64, x: &FlatState) -> (Vector3<f64>, Vector5<f64>) {
    let (th1, d0, d1) = (x[1], x[4], x[5]);
    let (sp, cp) = (x[0] + th1).sin_cos();
    let r11 = r0 * (1.0 + cp + th1 * sp);
    let r12 = r0 * th1 * sp;
    let r21 = r0 * (th1 * cp - sp);
    let r22 = r0 * th1 * cp;
    (
        Vector3::new(r0 * d0, 0.0, d0),
        Vector5::new(
            r11 * d0 + r12 * d1,
            r21 * d0 + r22 * d1,
            d0 + d1,
            x[6],
            x[7],
        ),
    )
}

/// The collision of a swing leg landing at configuration θ_c while the support leg is at x_sf.
#[derive(Clone, Debug)]
pub struct ImpactModel {
    pub params: ImpactParams,
    pub contact: SupportContact,
    /// Landing configuration θ_c = [θ0, θ1, θ2, l] of the new support leg.
    pub theta_c: Vector4<f64>,
    pub swing: Leg,
    pub support: Leg,
    pub m_o: Matrix3<f64>,
    pub j_floor: Matrix2x3<f64>,
    pub qd_o_minus: Vector3<f64>,
    pub qd_s_minus: Vector5<f64>,
    pub q: SMatrix<f64, ROWS, UNKNOWNS>,
    pub b: SVector<f64, ROWS>,
    /// Particular solution (w = 0) and null-space basis of Q (columns: unit w entries).
    pub particular: ImpactVector,
    pub null_basis: SMatrix<f64, UNKNOWNS, 3>,
    /// The contact rows on q̇, all ≥ 0 for a physical impact: the friction cones (3.20) N0ᵀF0,
    /// N1ᵀF1, N2ᵀF2 (rows 0-5), and for a releasing support foot its separation velocity (row 6).
    pub friction: SMatrix<f64, 7, UNKNOWNS>,
    /// P of (3.30): the new support leg's [θ̇0⁺, θ̇1⁺, θ̇2⁺, l̇⁺].
    pub selector: SMatrix<f64, 4, UNKNOWNS>,
}

/// The outcome of one impact.
#[derive(Clone, Debug)]
pub struct Impact {
    pub qdot: ImpactVector,
    /// The new support leg's flat-foot state [θ_c; P q̇].
    pub post_state: FlatState,
    /// The contact margins (friction cones and separation, see [`ImpactModel::friction`]).
    pub friction_margins: SVector<f64, 7>,
    pub contact: SupportContact,
}

impl Impact {
    /// All impulses inside their friction cones, up to `tol` (N s).
    pub fn feasible(&self, tol: f64) -> bool {
        self.friction_margins.iter().all(|&m| m >= -tol)
    }
}

fn check_finite<const R: usize>(
    what: &'static str,
    v: &SVector<f64, R>,
) -> Result<(), ImpactError> {
    if v.iter().all(|x| x.is_finite()) {
        Ok(())
    } else {
        Err(ImpactError::NonFinite { what })
    }
}

impl ImpactModel {
    /// Builds (3.29) for a swing leg landing at `theta_c` while the support leg is at `x_sf`.
    pub fn new(
        params: &ImpactParams,
        theta_c: &Vector4<f64>,
        x_sf: &FlatState,
        contact: SupportContact,
    ) -> Result<Self, ImpactError> {
        check_finite("theta_c", theta_c)?;
        check_finite("x_sf", x_sf)?;
        let SagittalParams { m0, i0, r0, .. } = params.model;
        let swing = Leg::new(params, theta_c);
        let support = Leg::new(params, &x_sf.fixed_rows::<4>(0).into_owned());
        let m_o = Matrix3::from_diagonal(&Vector3::new(m0, m0, i0));
        #[rustfmt::skip]
        let j_floor = Matrix2x3::new(
            1.0, 0.0, -r0,
            0.0, 1.0, 0.0,
        );
        let (qd_o_minus, qd_s_minus) = pre_impact_velocities(r0, x_sf);

        let mut q = SMatrix::<f64, ROWS, UNKNOWNS>::zeros();
        let mut b = SVector::<f64, ROWS>::zeros();
        use col::*;
        // (3.19a) cylinder impulse-momentum.
        q.fixed_view_mut::<3, 3>(0, O_PLUS).copy_from(&m_o);
        q.fixed_view_mut::<3, 2>(0, F0)
            .copy_from(&(-j_floor.transpose()));
        q.fixed_view_mut::<3, 2>(0, F1)
            .copy_from(&swing.j_cyl.transpose());
        q.fixed_view_mut::<3, 2>(0, F2)
            .copy_from(&support.j_cyl.transpose());
        b.fixed_rows_mut::<3>(0).copy_from(&(m_o * qd_o_minus));
        // (3.19b) swing leg.
        q.fixed_view_mut::<5, 5>(3, C_PLUS)
            .copy_from(&(-swing.mass));
        q.fixed_view_mut::<5, 5>(3, C_MINUS).copy_from(&swing.mass);
        q.fixed_view_mut::<5, 2>(3, F1)
            .copy_from(&swing.j_foot.transpose());
        q.fixed_view_mut::<5, 2>(3, F3)
            .copy_from(&swing.j_hip.transpose());
        // (3.19c) support leg.
        q.fixed_view_mut::<5, 5>(8, S_PLUS).copy_from(&support.mass);
        q.fixed_view_mut::<5, 2>(8, F2)
            .copy_from(&(-support.j_foot.transpose()));
        q.fixed_view_mut::<5, 2>(8, F3)
            .copy_from(&support.j_hip.transpose());
        b.fixed_rows_mut::<5>(8)
            .copy_from(&(support.mass * qd_s_minus));
        // (3.21b) the cylinder rolls on the floor.
        q.fixed_view_mut::<2, 3>(13, O_PLUS).copy_from(&j_floor);
        // (3.22) the landing foot sticks.
        q.fixed_view_mut::<2, 3>(15, O_PLUS).copy_from(&swing.j_cyl);
        q.fixed_view_mut::<2, 5>(15, C_PLUS)
            .copy_from(&(-swing.j_foot));
        match contact {
            // (3.23b) the support foot sticks through the impact.
            SupportContact::Stick => {
                q.fixed_view_mut::<2, 3>(17, O_PLUS)
                    .copy_from(&support.j_cyl);
                q.fixed_view_mut::<2, 5>(17, S_PLUS)
                    .copy_from(&(-support.j_foot));
            }
            // Or it leaves the cylinder without impulse.
            SupportContact::Release => {
                q[(17, F2)] = 1.0;
                q[(18, F2 + 1)] = 1.0;
            }
            // Or it keeps touching (no normal relative velocity) and slides, its impulse on the
            // cone edge μn ∓ t·F2 = 0 that opposes the slip (friction row 0 is μn + t, row 1 μn − t).
            SupportContact::SlideForward | SupportContact::SlideBackward => {
                let normal = normal_row(support.q[2]);
                q.fixed_view_mut::<1, 5>(17, S_PLUS)
                    .copy_from(&(normal * support.j_foot));
                q.fixed_view_mut::<1, 3>(17, O_PLUS)
                    .copy_from(&(-(normal * support.j_cyl)));
                let edge = usize::from(contact == SupportContact::SlideBackward);
                q.fixed_view_mut::<1, 2>(18, F2)
                    .copy_from(&support.friction.row(edge));
            }
        }
        // (3.24a) one hip velocity before the impact.
        q.fixed_view_mut::<2, 5>(19, C_MINUS)
            .copy_from(&swing.j_hip);
        b.fixed_rows_mut::<2>(19)
            .copy_from(&(support.j_hip * qd_s_minus));
        // (3.24b) and after it.
        q.fixed_view_mut::<2, 5>(21, S_PLUS)
            .copy_from(&support.j_hip);
        q.fixed_view_mut::<2, 5>(21, C_PLUS)
            .copy_from(&(-swing.j_hip));

        // [Q; S] with S selecting w = [α̇_c⁻, θ̇_c2⁻, l̇_c⁻].
        let mut square = SMatrix::<f64, UNKNOWNS, UNKNOWNS>::zeros();
        square.fixed_view_mut::<ROWS, UNKNOWNS>(0, 0).copy_from(&q);
        for k in 0..3 {
            square[(ROWS + k, C_MINUS + 2 + k)] = 1.0;
        }
        let lu = square.lu();
        let mut rhs = SMatrix::<f64, UNKNOWNS, 4>::zeros();
        rhs.fixed_view_mut::<ROWS, 1>(0, 0).copy_from(&b);
        for k in 0..3 {
            rhs[(ROWS + k, 1 + k)] = 1.0;
        }
        let sol = lu.solve(&rhs).ok_or(ImpactError::Singular)?;
        if sol.iter().any(|v| !v.is_finite()) {
            return Err(ImpactError::Singular);
        }
        let particular = sol.column(0).into_owned();
        let null_basis = sol.fixed_columns::<3>(1).into_owned();

        let mut friction = SMatrix::<f64, 7, UNKNOWNS>::zeros();
        let mu = params.mu;
        friction
            .fixed_view_mut::<2, 2>(0, F0)
            .copy_from(&Matrix2::new(1.0, mu, -1.0, mu));
        friction
            .fixed_view_mut::<2, 2>(2, F1)
            .copy_from(&swing.friction);
        friction
            .fixed_view_mut::<2, 2>(4, F2)
            .copy_from(&support.friction);
        // Row 6 on the support foot's velocity relative to the cylinder point under it: for a
        // releasing foot n(α_s)·v ≥ 0 (it separates), for a sliding one ±t(α_s)·v ≥ 0 (it slides the
        // way its friction opposes).
        let alpha = support.q[2];
        let row6 = match contact {
            SupportContact::Stick => None,
            SupportContact::Release => Some(normal_row(alpha)),
            SupportContact::SlideForward => Some(tangent_row(alpha)),
            SupportContact::SlideBackward => Some(-tangent_row(alpha)),
        };
        if let Some(dir) = row6 {
            friction
                .fixed_view_mut::<1, 5>(6, S_PLUS)
                .copy_from(&(dir * support.j_foot));
            friction
                .fixed_view_mut::<1, 3>(6, O_PLUS)
                .copy_from(&(-(dir * support.j_cyl)));
        }

        let mut selector = SMatrix::<f64, 4, UNKNOWNS>::zeros();
        selector[(0, O_PLUS + 2)] = 1.0;
        selector[(1, O_PLUS + 2)] = -1.0;
        selector[(1, C_PLUS + 2)] = 1.0;
        selector[(2, C_PLUS + 3)] = 1.0;
        selector[(3, C_PLUS + 4)] = 1.0;

        Ok(ImpactModel {
            params: *params,
            contact,
            theta_c: *theta_c,
            swing,
            support,
            m_o,
            j_floor,
            qd_o_minus,
            qd_s_minus,
            q,
            b,
            particular,
            null_basis,
            friction,
            selector,
        })
    }

    /// The solution of (3.29) whose swing leg had pre-impact velocity w = [α̇_c⁻, θ̇_c2⁻, l̇_c⁻].
    pub fn velocities(&self, w: &Vector3<f64>) -> ImpactVector {
        self.particular + self.null_basis * w
    }

    /// The physical impact map: the post-impact state of the new support leg, the impulses and
    /// their friction margins, for the swing leg's pre-impact velocity `w`.
    pub fn impact(&self, w: &Vector3<f64>) -> Impact {
        let qdot = self.velocities(w);
        let mut post_state = FlatState::zeros();
        post_state.fixed_rows_mut::<4>(0).copy_from(&self.theta_c);
        post_state
            .fixed_rows_mut::<4>(4)
            .copy_from(&(self.selector * qdot));
        Impact {
            friction_margins: self.friction * qdot,
            contact: self.contact,
            qdot,
            post_state,
        }
    }
}

/// n(α) = (sin α, cos α) and t(α) = (cos α, −sin α) as rows.
fn normal_row(alpha: f64) -> nalgebra::RowVector2<f64> {
    nalgebra::RowVector2::new(alpha.sin(), alpha.cos())
}

fn tangent_row(alpha: f64) -> nalgebra::RowVector2<f64> {
    nalgebra::RowVector2::new(alpha.cos(), -alpha.sin())
}

/// The physical impact map for the swing velocity `w`: the first consistent support contact of
/// stick (its impulse inside the friction cone), release (the foot separates) and slide (the foot
/// keeps touching with its impulse on the cone's edge, sliding against it): the modes of the
/// contact's complementarity. When none is consistent the sticking impact is returned, flagged by
/// its negative margins.
pub fn physical_impact(
    params: &ImpactParams,
    theta_c: &Vector4<f64>,
    x_sf: &FlatState,
    w: &Vector3<f64>,
    tol: f64,
) -> Result<Impact, ImpactError> {
    let stick = ImpactModel::new(params, theta_c, x_sf, SupportContact::Stick)?.impact(w);
    if stick.feasible(tol) {
        return Ok(stick);
    }
    for contact in [
        SupportContact::Release,
        SupportContact::SlideForward,
        SupportContact::SlideBackward,
    ] {
        let impact = ImpactModel::new(params, theta_c, x_sf, contact)?.impact(w);
        if impact.feasible(tol) {
            return Ok(impact);
        }
    }
    Ok(stick)
}

/// COM (lump mass) position relative to the cylinder axis (3.25) at θ = [θ0, θ1, θ2, l].
pub fn com_position(params: &SagittalParams, theta: &Vector4<f64>) -> Vector2<f64> {
    let (r0, len) = (params.r0, params.l0 + theta[3]);
    let th1 = theta[1];
    let (s1, c1) = (theta[0] + th1).sin_cos();
    let (s2, c2) = (theta[0] + th1 + theta[2]).sin_cos();
    Vector2::new(
        r0 * (s1 - th1 * c1) + len * s2,
        r0 * (c1 + th1 * s1) + len * c2,
    )
}

/// ∂p/∂θ of (3.25), the spec's fixed J (J11 = r0 cos θ01 + J1: the print's r0(1 + cos θ01) is the
/// world-frame entry, where the axis itself moves by r0 θ0).
pub fn com_jacobian(params: &SagittalParams, theta: &Vector4<f64>) -> Matrix2x4<f64> {
    let (r0, len) = (params.r0, params.l0 + theta[3]);
    let th1 = theta[1];
    let (s1, c1) = (theta[0] + th1).sin_cos();
    let (s2, c2) = (theta[0] + th1 + theta[2]).sin_cos();
    let j1 = r0 * th1 * s1 + len * c2;
    let j2 = r0 * th1 * c1 - len * s2;
    #[rustfmt::skip]
    let j = Matrix2x4::new(
        r0 * c1 + j1, j1, len * c2, s2,
        j2 - r0 * s1, j2, -len * s2, c2,
    );
    j
}

/// IK (3.37): the configuration nearest `start` (in the pseudoinverse sense) whose COM is at
/// `target`, iterating θ += J†(target − p(θ)) until the step is below `tol`.
pub fn landing_configuration(
    params: &SagittalParams,
    target: &Vector2<f64>,
    start: &Vector4<f64>,
    tol: f64,
) -> Result<Vector4<f64>, ImpactError> {
    check_finite("target", target)?;
    check_finite("start", start)?;
    const MAX_ITER: usize = 50;
    let mut theta = *start;
    for _ in 0..MAX_ITER {
        let err = target - com_position(params, &theta);
        let j = com_jacobian(params, &theta);
        let jjt = j * j.transpose();
        let Some(inv) = jjt.try_inverse() else { break };
        let step = j.transpose() * (inv * err);
        theta += step;
        if step.norm() < tol {
            let residual = (target - com_position(params, &theta)).norm();
            if residual < 1e3 * tol.max(1e-15) {
                return Ok(theta);
            }
        }
    }
    Err(ImpactError::IkDiverged {
        residual: (target - com_position(params, &theta)).norm(),
    })
}

#[cfg(test)]
mod tests {
    use super::super::{FlatFoot, PlanarModel};
    use super::*;
    use nalgebra::DMatrix;

    fn params() -> ImpactParams {
        ImpactParams::default()
    }

    /// A pre-impact support state and a landing configuration with the hips at one point.
    fn scene(p: &ImpactParams) -> (FlatState, Vector4<f64>) {
        let x_sf = FlatState::from_column_slice(&[0.05, 0.02, -0.1, 0.01, 0.3, -0.2, 0.1, 0.05]);
        let target = com_position(&p.model, &x_sf.fixed_rows::<4>(0).into_owned());
        let start = Vector4::new(-0.05, 0.0, 0.05, 0.0);
        let theta_c = landing_configuration(&p.model, &target, &start, 1e-14).unwrap();
        (x_sf, theta_c)
    }

    fn fd<const R: usize, const C: usize>(
        f: impl Fn(&SVector<f64, C>) -> SVector<f64, R>,
        at: &SVector<f64, C>,
    ) -> SMatrix<f64, R, C> {
        let h = 1e-6;
        let mut j = SMatrix::<f64, R, C>::zeros();
        for k in 0..C {
            let (mut a, mut b) = (*at, *at);
            a[k] += h;
            b[k] -= h;
            j.set_column(k, &((f(&a) - f(&b)) / (2.0 * h)));
        }
        j
    }

    #[test]
    fn jacobians_are_the_derivatives_of_the_material_points() {
        let p = params();
        let theta = Vector4::new(-0.07, 0.03, 0.12, 0.02);
        let leg = Leg::new(&p, &theta);
        let (alpha, lambda) = (leg.q[2], -p.model.r0 * theta[1]);
        // Foot point λ behind the ankle along the sole, carried by the foot (λ frozen).
        let foot = |q: &Vector5<f64>| {
            Vector2::new(q[0], q[1]) - Vector2::new(q[2].cos(), -q[2].sin()) * lambda
        };
        let hip = |q: &Vector5<f64>| {
            let len = p.model.l0 + q[4];
            let psi = q[2] + q[3];
            Vector2::new(q[0] + len * psi.sin(), q[1] + len * psi.cos())
        };
        // The cylinder's material point at angle α (clockwise from the top), carried by θ0.
        let r0 = p.model.r0;
        let cyl = |qo: &Vector3<f64>| {
            let a = alpha + qo[2];
            Vector2::new(qo[0] + r0 * a.sin(), qo[1] + r0 * a.cos())
        };
        let floor = |qo: &Vector3<f64>| {
            let a = std::f64::consts::PI + qo[2];
            Vector2::new(qo[0] + r0 * a.sin(), qo[1] + r0 * a.cos())
        };
        let tol = 1e-8;
        assert!((fd(foot, &leg.q) - leg.j_foot).amax() < tol);
        assert!((fd(hip, &leg.q) - leg.j_hip).amax() < tol);
        assert!((fd(cyl, &Vector3::zeros()) - leg.j_cyl).amax() < tol);
        let m = ImpactModel::new(&p, &theta, &FlatState::zeros(), SupportContact::Stick).unwrap();
        assert!((fd(floor, &Vector3::zeros()) - m.j_floor).amax() < tol);
        // The foot point is the cylinder point: the contact of the involute sole (spec §1).
        assert!((foot(&leg.q) - cyl(&Vector3::zeros())).norm() < 1e-15);
    }

    #[test]
    fn leg_mass_matrix_is_the_kinetic_energy_hessian() {
        for hip_mass in [HipMass::Split, HipMass::Printed] {
            let p = ImpactParams {
                hip_mass,
                ..params()
            };
            let leg = Leg::new(&p, &Vector4::new(0.1, -0.04, 0.3, 0.05));
            let share = hip_mass.share();
            let SagittalParams { m1, i1, m2, i2, .. } = p.model;
            let qd = Vector5::new(0.3, -0.7, 1.1, -0.4, 0.25);
            let v_hip = leg.j_hip * qd;
            let kinetic = 0.5 * m1 * (qd[0] * qd[0] + qd[1] * qd[1])
                + 0.5 * i1 * qd[2] * qd[2]
                + 0.5 * share * m2 * v_hip.norm_squared()
                + 0.5 * share * i2 * (qd[2] + qd[3]).powi(2);
            assert!((0.5 * qd.dot(&(leg.mass * qd)) - kinetic).abs() < 1e-12 * kinetic);
            // The spec's symmetry fix: entry (1,4) (1-based) is m2 L c, like (4,1).
            assert!((leg.mass - leg.mass.transpose()).amax() < 1e-15);
        }
    }

    #[test]
    fn friction_rows_are_the_cone_about_the_contact_normal() {
        let p = params();
        let theta = Vector4::new(-0.2, 0.05, 0.0, 0.0);
        let leg = Leg::new(&p, &theta);
        let alpha = leg.q[2];
        let (n, t) = (
            Vector2::new(alpha.sin(), alpha.cos()),
            Vector2::new(alpha.cos(), -alpha.sin()),
        );
        let mu = p.mu;
        // F = n + k t is inside the cone iff |k| ≤ μ; on its edges one row is zero.
        for (k, inside) in [
            (0.0, true),
            (0.9 * mu, true),
            (-0.9 * mu, true),
            (1.1 * mu, false),
            (-1.1 * mu, false),
        ] {
            let m = leg.friction * (n + t * k);
            assert_eq!(m.min() >= 0.0, inside, "k = {k}: {m}");
        }
        assert!((leg.friction * (n + t * mu))[1].abs() < 1e-14);
        // At α = 0 the foot's rows are the floor's N0.
        let flat = Leg::new(&p, &Vector4::zeros());
        assert!((flat.friction - Matrix2::new(1.0, mu, -1.0, mu)).amax() < 1e-15);
    }

    #[test]
    fn q_has_rank_23_and_pre_impact_velocities_satisfy_the_contacts() {
        let p = params();
        let (x_sf, theta_c) = scene(&p);
        let m = ImpactModel::new(&p, &theta_c, &x_sf, SupportContact::Stick).unwrap();
        let q = DMatrix::from_iterator(ROWS, UNKNOWNS, m.q.iter().copied());
        let sv = q.singular_values();
        let tol = 1e-10 * sv.max();
        assert_eq!(sv.iter().filter(|&&s| s > tol).count(), 23, "{sv}");
        assert!(sv.min() > 1e-3, "well conditioned: {sv}");
        // (3.21a) and (3.23a) hold for (3.28).
        assert!((m.j_floor * m.qd_o_minus).amax() < 1e-15);
        let slip = m.support.j_cyl * m.qd_o_minus - m.support.j_foot * m.qd_s_minus;
        assert!(slip.amax() < 1e-14, "{slip}");
        // Z spans the null space of Q.
        assert!((m.q * m.null_basis).amax() < 1e-9);
    }

    /// Clockwise angular momentum about `o` of a point mass at `r` with velocity `v`.
    fn moment(o: &Vector2<f64>, r: &Vector2<f64>, v: &Vector2<f64>, m: f64) -> f64 {
        let d = r - o;
        m * (d.y * v.x - d.x * v.y)
    }

    fn leg_momentum(p: &ImpactParams, leg: &Leg, qd: &Vector5<f64>, o: &Vector2<f64>) -> f64 {
        let share = p.hip_mass.share();
        let SagittalParams { m1, i1, m2, i2, .. } = p.model;
        let ankle = Vector2::new(leg.q[0], leg.q[1]);
        moment(o, &ankle, &Vector2::new(qd[0], qd[1]), m1)
            + i1 * qd[2]
            + moment(o, &leg.hip(p), &(leg.j_hip * qd), share * m2)
            + share * i2 * (qd[2] + qd[3])
    }

    #[test]
    fn impact_conserves_momentum_and_keeps_the_contacts() {
        let modes = [SupportContact::Stick, SupportContact::Release];
        for (hip_mass, contact) in [HipMass::Split, HipMass::Printed]
            .into_iter()
            .zip(modes)
            .chain([
                (HipMass::Split, SupportContact::Release),
                (HipMass::Split, SupportContact::SlideForward),
                (HipMass::Printed, SupportContact::SlideBackward),
            ])
        {
            let p = ImpactParams {
                hip_mass,
                ..params()
            };
            let (x_sf, theta_c) = scene(&p);
            let m = ImpactModel::new(&p, &theta_c, &x_sf, contact).unwrap();
            let w = Vector3::new(0.2, -0.1, 0.05);
            let imp = m.impact(&w);
            let v = imp.qdot;
            let seg = |a: usize| -> Vector5<f64> { v.fixed_rows::<5>(a).into_owned() };
            let (o_p, s_p, c_p, c_m) = (
                v.fixed_rows::<3>(col::O_PLUS).into_owned(),
                seg(col::S_PLUS),
                seg(col::C_PLUS),
                seg(col::C_MINUS),
            );
            let f = |a: usize| -> Vector2<f64> { v.fixed_rows::<2>(a).into_owned() };
            let (f0, f1, f2, f3) = (f(col::F0), f(col::F1), f(col::F2), f(col::F3));
            // The swing velocity is the one asked for.
            assert!((c_m.fixed_rows::<3>(2) - w).amax() < 1e-12);
            // Impulse-momentum (3.19) of each body.
            let r_o = m.m_o * (o_p - m.qd_o_minus)
                - (m.j_floor.transpose() * f0
                    - m.swing.j_cyl.transpose() * f1
                    - m.support.j_cyl.transpose() * f2);
            let r_c = m.swing.mass * (c_p - c_m)
                - (m.swing.j_foot.transpose() * f1 + m.swing.j_hip.transpose() * f3);
            let r_s = m.support.mass * (s_p - m.qd_s_minus)
                - (m.support.j_foot.transpose() * f2 - m.support.j_hip.transpose() * f3);
            for r in [r_o.amax(), r_c.amax(), r_s.amax()] {
                assert!(r < 1e-9, "momentum residual {r:e}");
            }
            // No slip after the impact (3.21b), (3.22), (3.23b), one hip (3.24).
            let support_slip = match contact {
                SupportContact::Stick => (m.support.j_cyl * o_p - m.support.j_foot * s_p).amax(),
                SupportContact::Release => f2.amax(),
                // Touching (no normal relative velocity), the impulse on the cone edge.
                SupportContact::SlideForward | SupportContact::SlideBackward => {
                    let rel = m.support.j_foot * s_p - m.support.j_cyl * o_p;
                    let alpha = m.support.q[2];
                    let edge = usize::from(contact == SupportContact::SlideBackward);
                    let on_edge = (m.support.friction.row(edge) * f2)[0].abs();
                    (normal_row(alpha) * rel)[0].abs().max(on_edge)
                }
            };
            let residuals = [
                (m.j_floor * o_p).amax(),
                (m.swing.j_cyl * o_p - m.swing.j_foot * c_p).amax(),
                support_slip,
                (m.swing.j_hip * c_m - m.support.j_hip * m.qd_s_minus).amax(),
                (m.swing.j_hip * c_p - m.support.j_hip * s_p).amax(),
            ];
            for r in residuals {
                assert!(r < 1e-9, "constraint residual {r:e}");
            }
            // Total angular momentum about the floor contact (F0's point) is conserved: the internal
            // impulses act at coincident points, which the IK makes true for the hip.
            let floor = Vector2::new(0.0, -p.model.r0);
            let h = |o: &Vector3<f64>, s: &Vector5<f64>, c: &Vector5<f64>| {
                moment(
                    &floor,
                    &Vector2::zeros(),
                    &Vector2::new(o[0], o[1]),
                    p.model.m0,
                ) + p.model.i0 * o[2]
                    + leg_momentum(&p, &m.support, s, &floor)
                    + leg_momentum(&p, &m.swing, c, &floor)
            };
            let (h_minus, h_plus) = (h(&m.qd_o_minus, &m.qd_s_minus, &c_m), h(&o_p, &s_p, &c_p));
            assert!(
                (h_plus - h_minus).abs() < 1e-9 * h_minus.abs().max(1.0),
                "{h_minus} -> {h_plus}"
            );
            // The post-impact flat-foot state moves the new support ankle as the leg does.
            let flat = FlatFoot::new(p.model);
            let x = imp.post_state;
            let k = flat.kinematics(
                &x.fixed_rows::<4>(0).into_owned(),
                &x.fixed_rows::<4>(4).into_owned(),
            );
            let ankle_v = k.j_a * x.fixed_rows::<4>(4);
            assert!((ankle_v - Vector2::new(c_p[0], c_p[1])).amax() < 1e-9);
            // ... and its lump mass as the hip does.
            let hip_v = k.j_p * x.fixed_rows::<4>(4);
            assert!((hip_v - m.swing.j_hip * c_p).amax() < 1e-9);
            let _ = flat.linearize();
        }
    }

    #[test]
    fn a_hard_landing_is_flagged_outside_the_friction_cone() {
        let p = params();
        let (x_sf, theta_c) = scene(&p);
        let m = ImpactModel::new(&p, &theta_c, &x_sf, SupportContact::Stick).unwrap();
        // A foot swung fast toward the toe must be held by a tangential impulse beyond μ·normal.
        let gentle = m.impact(&Vector3::new(x_sf[4] + x_sf[5], x_sf[6], x_sf[7]));
        let violent = m.impact(&Vector3::new(60.0, -60.0, 0.0));
        assert!(!violent.feasible(0.0), "{}", violent.friction_margins);
        assert_eq!(gentle.feasible(0.0), gentle.friction_margins.min() >= 0.0);
        let margins: SVector<f64, 7> = m.friction * violent.qdot;
        assert_eq!(margins, violent.friction_margins);
        // Some landing pushes the body off the support foot: sticking would need a pulling F2,
        // and the physical map releases the foot instead (F2 = 0, separating).
        let mut released = 0;
        for i in -6..=6 {
            for k in -6..=6 {
                let w = Vector3::new(
                    x_sf[4] + x_sf[5] + 0.5 * i as f64,
                    x_sf[6],
                    x_sf[7] + 0.5 * k as f64,
                );
                let stick = m.impact(&w);
                let chosen = physical_impact(&p, &theta_c, &x_sf, &w, 1e-9).unwrap();
                if stick.feasible(1e-9) {
                    assert_eq!(chosen.contact, SupportContact::Stick);
                } else if chosen.contact == SupportContact::Release {
                    released += 1;
                    assert!(chosen.feasible(1e-9), "{}", chosen.friction_margins);
                    assert!(chosen.qdot.fixed_rows::<2>(col::F2).amax() < 1e-12);
                    assert!(stick.friction_margins.rows(4, 2).min() < 0.0);
                } else if chosen.contact != SupportContact::Stick {
                    // A sliding foot: a consistent mode, its impulse on the cone's edge.
                    assert!(chosen.feasible(1e-9), "{}", chosen.friction_margins);
                    assert!(chosen.friction_margins.rows(4, 2).min().abs() < 1e-9);
                }
            }
        }
        assert!(released > 0);
    }

    #[test]
    fn com_jacobian_is_the_derivative_and_ik_reaches_its_target() {
        let p = params().model;
        let theta = Vector4::new(-0.04, 0.02, 0.07, 0.01);
        let j = com_jacobian(&p, &theta);
        let num = fd(|t: &Vector4<f64>| com_position(&p, t), &theta);
        assert!((j - num).amax() < 1e-8, "{j}{num}");
        // The printed J11 = r0(1 + cos θ01) + J1 is off by r0.
        assert!(
            (num[(0, 0)] - (p.r0 * (1.0 + (theta[0] + theta[1]).cos()) + j[(0, 1)])).abs() > 0.4
        );
        let target = com_position(&p, &theta) + Vector2::new(0.01, -0.005);
        let sol = landing_configuration(&p, &target, &theta, 1e-13).unwrap();
        assert!((com_position(&p, &sol) - target).norm() < 1e-12);
        // The pseudoinverse moves the least: the step is orthogonal to the null space of J at sol.
        assert!((sol - theta).norm() < 0.05);
        let bad = landing_configuration(&p, &Vector2::new(f64::NAN, 0.0), &theta, 1e-12);
        assert!(matches!(
            bad,
            Err(ImpactError::NonFinite { what: "target" })
        ));
    }
}
