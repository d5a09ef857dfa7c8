//! The torque mapping (2.21)–(2.29), spec §5, after Yamane & Hodgins (2009), with the cylinder in
//! the dynamics, solved in closed form.
//!
//! # The system
//! Generalized velocities q̇ = [q̇_r (robot, nv); q̇_c (cylinder)] with the cylinder's **3 planar DOF**
//! q̇_c = [ẋ, ż, θ̇] (centre velocity along x and z, roll rate about +y): M_c = diag(m0, m0, I0),
//! c_c = [0, m0 g, 0]. Its out-of-plane motion (sliding along its axis, tilting, yawing) is held by
//! the floor's line contact, which takes those components of the feet's wrenches unmodelled.
//!
//! Unknowns y = [τ (n_j); f1 (two 6-D wrenches on the feet, [force; moment about the ankle], world
//! axes); f2 (the floor's force (f_x, f_z) on the cylinder at its lowest point)]. (2.21) reads
//! M̄ q̈ + c̄ = [Nᵀτ; 0] + J̄ᵀf with J̄ᵀf = [J_lᵀ f1_l + J_rᵀ f1_r; −J_cl ᵀ f1_l − J_crᵀ f1_r + J_fᵀ f2],
//! J_l,r the ankle Jacobians, J_cl,cr the cylinder's at the same points (the reaction), J_f that of
//! its floor contact. So q̈ = Φy + φ0 with Φ = M̄⁻¹[N̄ᵀ, J̄ᵀ] and φ0 = −M̄⁻¹c̄.
//!
//! # Cost (2.23)–(2.28)
//! * Z_q = ½‖q̂̈ − q̈‖²_{W_q} over robot and cylinder coordinates (q̂̈ from the caller, e.g. (2.22)).
//! * Z_c = ½‖r̂̈ − r̈‖²_{W_c}: r̈ stacks each foot's acceleration relative to the cylinder's material
//!   point under its ankle (6 + 6, from J q̈ + J̇q̇ of both bodies) and the acceleration of the
//!   cylinder's floor contact (2): the contacts' consistency, Ψy + ψ0.
//! * Z_COP = ½‖Πy‖²_{W_P}, Π f1 = Eᵀ Σᵢ (mᵢ + (pᵢ − p_d) × fᵢ), the in-plane moment about the desired
//!   COP (the spec's reading of the print's P).
//! * Z_m = ½τᵀW_τ τ + ½fᵀW_f f.
//!
//! H = ΦᵀW_qΦ + ΨᵀW_cΨ + ΠᵀW_PΠ + blkdiag(W_τ, W_f), g = ΦᵀW_q(φ0 − q̂̈) + ΨᵀW_c(ψ0 − r̂̈), and
//! y* = −H⁻¹g by Cholesky on the preallocated workspace ([`super::dense`]). H is assembled as AᵀA + W_m
//! from the √W-scaled rows A = [Φ; Ψ; Π], the stacked least squares of the same cost. There are no friction constraints (spec §5).

use super::cop::CopPlane;
use super::dense;
use super::estimate::CylinderState;
use super::geometry::CylinderParams;
use crate::control::ControlError;
use env_core::dynamics::{crba, jacobian, jdot_qdot, nonlinear_effects, Data};
use env_core::model::{Robot, BASE_NV};
use nalgebra::{DMatrix, DVector, Vector3};

/// The cylinder's generalized coordinates in the mapping: [x, z, θ].
pub const CYLINDER_NV: usize = 3;
/// Contact-acceleration rows: two feet (6 each) and the floor contact (2).
pub const CONTACT_ROWS: usize = 14;
/// Wrench unknowns: two feet (6 each) and the floor force (2).
pub const WRENCH_UNKNOWNS: usize = 14;

/// One mapping problem's state and targets.
#[derive(Clone, Copy, Debug)]
pub struct MappingInput<'a> {
    /// Robot configuration and velocity.
    pub q: &'a [f64],
    pub v: &'a [f64],
    pub cylinder: &'a CylinderState,
    /// The feet links (left, right); their wrenches act at the link origins.
    pub foot_links: [usize; 2],
    /// q̂̈ over [robot (nv); cylinder (3)].
    pub qdd_des: &'a [f64],
    /// r̂̈ of the 14 contact rows.
    pub rdd_des: &'a [f64],
    /// COP plane and desired COP on it.
    pub plane: &'a CopPlane,
    pub cop_des: &'a Vector3<f64>,
}

/// Diagonal weights of the cost.
#[derive(Clone, Debug, PartialEq)]
pub struct MappingWeights {
    /// W_q over [robot (nv); cylinder (3)].
    pub w_q: Vec<f64>,
    /// W_c over the 14 contact rows.
    pub w_c: Vec<f64>,
    /// W_P over the (sagittal, lateral) in-plane moments about the desired COP.
    pub w_cop: [f64; 2],
    /// W_τ (n_j) and W_f (14).
    pub w_tau: Vec<f64>,
    pub w_f: Vec<f64>,
}

/// Closed-form torque mapping with its preallocated workspace.
#[derive(Clone, Debug)]
pub struct TorqueMapping {
    nv: usize,
    nj: usize,
    weights: MappingWeights,
    cylinder: CylinderParams,
    gravity: f64,
    mass: DMatrix<f64>,
    bias: DVector<f64>,
    phi_r: DMatrix<f64>,
    phi: DMatrix<f64>,
    phi0: DVector<f64>,
    /// J_relᵀ (nvb × 14), stored transposed so Ψ = J_rel Φ is a product of contiguous columns.
    j_rel_t: DMatrix<f64>,
    drift: DVector<f64>,
    psi: DMatrix<f64>,
    psi0: DVector<f64>,
    pi: DMatrix<f64>,
    /// √W-scaled rows [Φ; Ψ; Π] and right-hand side of the stacked least squares.
    stacked: DMatrix<f64>,
    rhs: DVector<f64>,
    sqrt_w: Vec<f64>,
    h: DMatrix<f64>,
    g: DVector<f64>,
    y: DVector<f64>,
    qdd: DVector<f64>,
}

impl TorqueMapping {
    pub fn new(
        robot: &Robot,
        cylinder: CylinderParams,
        gravity: f64,
        weights: MappingWeights,
    ) -> Result<Self, ControlError> {
        let nv = robot.nv;
        let nj = robot.joints.len();
        let nvb = nv + CYLINDER_NV;
        let ny = nj + WRENCH_UNKNOWNS;
        for (name, w, n, positive) in [
            ("w_q", &weights.w_q, nvb, false),
            ("w_c", &weights.w_c, CONTACT_ROWS, false),
            ("w_tau", &weights.w_tau, nj, true),
            ("w_f", &weights.w_f, WRENCH_UNKNOWNS, true),
        ] {
            if w.len() != n {
                return Err(ControlError::Shape {
                    name,
                    expected: format!("({n},)"),
                    got: (w.len(), 1),
                });
            }
            if let Some(bad) = w
                .iter()
                .find(|x| !x.is_finite() || **x < 0.0 || (positive && **x == 0.0))
            {
                return Err(ControlError::InvalidValue {
                    name,
                    reason: format!(
                        "weights must be finite and {}, got {bad}",
                        if positive { "> 0" } else { ">= 0" }
                    ),
                });
            }
        }
        if weights.w_cop.iter().any(|x| !x.is_finite() || *x < 0.0) {
            return Err(ControlError::InvalidValue {
                name: "w_cop",
                reason: format!("weights must be finite and >= 0, got {:?}", weights.w_cop),
            });
        }
        let sqrt_w = weights
            .w_q
            .iter()
            .chain(&weights.w_c)
            .chain(&weights.w_cop)
            .map(|w| w.sqrt())
            .collect();
        Ok(TorqueMapping {
            nv,
            nj,
            weights,
            cylinder,
            gravity,
            mass: DMatrix::zeros(nv, nv),
            bias: DVector::zeros(nv),
            phi_r: DMatrix::zeros(nv, ny),
            phi: DMatrix::zeros(nvb, ny),
            phi0: DVector::zeros(nvb),
            j_rel_t: DMatrix::zeros(nvb, CONTACT_ROWS),
            drift: DVector::zeros(CONTACT_ROWS),
            psi: DMatrix::zeros(CONTACT_ROWS, ny),
            psi0: DVector::zeros(CONTACT_ROWS),
            pi: DMatrix::zeros(2, ny),
            stacked: DMatrix::zeros(nvb + CONTACT_ROWS + 2, ny),
            rhs: DVector::zeros(nvb + CONTACT_ROWS + 2),
            sqrt_w,
            h: DMatrix::zeros(ny, ny),
            g: DVector::zeros(ny),
            y: DVector::zeros(ny),
            qdd: DVector::zeros(nvb),
        })
    }

    /// Assembles and solves the QP; returns y* = [τ; f1_l; f1_r; f2].
    pub fn solve(
        &mut self,
        robot: &Robot,
        data: &mut Data,
        input: &MappingInput,
    ) -> Result<&[f64], ControlError> {
        let (nv, nj) = (self.nv, self.nj);
        let nvb = nv + CYLINDER_NV;
        if input.q.len() != robot.nq || input.v.len() != nv {
            return Err(ControlError::Shape {
                name: "q, v",
                expected: format!("({},) and ({nv},)", robot.nq),
                got: (input.q.len(), input.v.len()),
            });
        }
        if input.qdd_des.len() != nvb || input.rdd_des.len() != CONTACT_ROWS {
            return Err(ControlError::Shape {
                name: "qdd_des, rdd_des",
                expected: format!("({nvb},) and ({CONTACT_ROWS},)"),
                got: (input.qdd_des.len(), input.rdd_des.len()),
            });
        }
        let cyl = input.cylinder;
        let r0 = self.cylinder.radius;

        // M_r, c_r, and the contact Jacobians.
        self.mass.copy_from(crba(robot, data, input.q));
        self.bias
            .copy_from(nonlinear_effects(robot, data, input.q, input.v));
        self.phi_r.fill(0.0);
        self.j_rel_t.fill(0.0);
        self.drift.fill(0.0);
        self.phi.fill(0.0);
        for j in 0..nj {
            self.phi_r[(BASE_NV + j, j)] = 1.0;
        }
        let mut ankles = [Vector3::zeros(); 2];
        for side in 0..2 {
            let link = input.foot_links[side];
            let jac = jacobian(robot, data, input.q, link, &Vector3::zeros());
            let col = nj + 6 * side;
            for r in 0..6 {
                for c in 0..nv {
                    let x = jac[(r, c)];
                    self.phi_r[(c, col + r)] = x;
                    self.j_rel_t[(c, 6 * side + r)] = x;
                }
            }
            let l = &robot.links[link];
            ankles[side] = data.world_from_body[l.body]
                .compose(&l.placement)
                .translation;
            let jd = jdot_qdot(robot, data, input.q, input.v, link, &Vector3::zeros());
            let rel = ankles[side] - cyl.centre;
            let w2 = cyl.omega * cyl.omega;
            for r in 0..6 {
                self.drift[6 * side + r] = jd[r];
            }
            // Minus the cylinder's material-point acceleration: centripetal −θ̇² r (x–z).
            self.drift[6 * side] += w2 * rel.x;
            self.drift[6 * side + 2] += w2 * rel.z;
            // −J_c(p) rows: cylinder point velocity [ẋ + θ̇ r_z, 0, ż − θ̇ r_x], angular [0, θ̇, 0].
            let (cx, cz, ct) = (nv, nv + 1, nv + 2);
            let row = 6 * side;
            self.j_rel_t[(cx, row)] = -1.0;
            self.j_rel_t[(ct, row)] = -rel.z;
            self.j_rel_t[(cz, row + 2)] = -1.0;
            self.j_rel_t[(ct, row + 2)] = rel.x;
            self.j_rel_t[(ct, row + 4)] = -1.0;
            // Reaction on the cylinder: −J_cᵀ f1 in Φ's cylinder rows (before M_c⁻¹).
            let m0 = self.cylinder.mass;
            let i0 = self.cylinder.inertia;
            self.phi[(nv, col)] = -1.0 / m0;
            self.phi[(nv + 1, col + 2)] = -1.0 / m0;
            self.phi[(nv + 2, col)] = -rel.z / i0;
            self.phi[(nv + 2, col + 2)] = rel.x / i0;
            self.phi[(nv + 2, col + 4)] = -1.0 / i0;
        }
        // Floor contact: velocity [ẋ − r0 θ̇, ż]; its force enters as J_fᵀ f2.
        {
            let (m0, i0) = (self.cylinder.mass, self.cylinder.inertia);
            let f2 = nj + 12;
            self.j_rel_t[(nv, 12)] = 1.0;
            self.j_rel_t[(nv + 2, 12)] = -r0;
            self.j_rel_t[(nv + 1, 13)] = 1.0;
            self.phi[(nv, f2)] = 1.0 / m0;
            self.phi[(nv + 2, f2)] = -r0 / i0;
            self.phi[(nv + 1, f2 + 1)] = 1.0 / m0;
        }

        // Φ_r = M_r⁻¹ [Nᵀ, J_lᵀ, J_rᵀ, 0], φ0 = −M̄⁻¹ c̄.
        if !dense::cholesky_in_place(&mut self.mass) {
            return Err(ControlError::InvalidValue {
                name: "q",
                reason: "the robot's mass matrix is not positive definite at this configuration"
                    .into(),
            });
        }
        dense::cholesky_solve_columns(&self.mass, &mut self.phi_r);
        dense::cholesky_solve(&self.mass, self.bias.as_mut_slice());
        self.phi
            .view_mut((0, 0), (nv, self.phi_r.ncols()))
            .copy_from(&self.phi_r);
        for i in 0..nv {
            self.phi0[i] = -self.bias[i];
        }
        self.phi0[nv] = 0.0;
        // An infinitely heavy cylinder is a fixed one: nothing, gravity included, moves it.
        self.phi0[nv + 1] = if self.cylinder.mass.is_finite() {
            -self.gravity
        } else {
            0.0
        };
        self.phi0[nv + 2] = 0.0;

        // Ψ = J_rel Φ, ψ0 = J_rel φ0 + drift.
        dense::tr_mul(&self.j_rel_t, &self.phi, &mut self.psi);
        self.psi0.copy_from(&self.drift);
        self.psi0.gemv_tr(1.0, &self.j_rel_t, &self.phi0, 1.0);

        // Π: Eᵀ[(pᵢ − p_d)×] on forces, Eᵀ on moments.
        self.pi.fill(0.0);
        let e = input.plane.basis();
        for side in 0..2 {
            let col = nj + 6 * side;
            let arm = (ankles[side] - input.cop_des).cross_matrix();
            let ef = e.transpose() * arm;
            for r in 0..2 {
                for k in 0..3 {
                    self.pi[(r, col + k)] = ef[(r, k)];
                    self.pi[(r, col + 3 + k)] = e[(k, r)];
                }
            }
        }

        // H = AᵀA + W_m and g = −Aᵀb for the stacked least squares ‖Ay − b‖² of Z_q, Z_c, Z_COP.
        let w = &self.weights;
        let rows = self.stacked.nrows();
        let ny = self.y.len();
        {
            let a = self.stacked.as_mut_slice();
            let (phi, psi, pi) = (self.phi.as_slice(), self.psi.as_slice(), self.pi.as_slice());
            for c in 0..ny {
                let col = &mut a[c * rows..(c + 1) * rows];
                for i in 0..nvb {
                    col[i] = self.sqrt_w[i] * phi[c * nvb + i];
                }
                for i in 0..CONTACT_ROWS {
                    col[nvb + i] = self.sqrt_w[nvb + i] * psi[c * CONTACT_ROWS + i];
                }
                for r in 0..2 {
                    col[nvb + CONTACT_ROWS + r] =
                        self.sqrt_w[nvb + CONTACT_ROWS + r] * pi[c * 2 + r];
                }
            }
        }
        for i in 0..nvb {
            self.rhs[i] = self.sqrt_w[i] * (input.qdd_des[i] - self.phi0[i]);
        }
        for i in 0..CONTACT_ROWS {
            self.rhs[nvb + i] = self.sqrt_w[nvb + i] * (input.rdd_des[i] - self.psi0[i]);
        }
        dense::gram(&self.stacked, &mut self.h);
        {
            let a = self.stacked.as_slice();
            for c in 0..ny {
                let col = &a[c * rows..(c + 1) * rows];
                self.g[c] = -col
                    .iter()
                    .zip(self.rhs.iter())
                    .map(|(x, y)| x * y)
                    .sum::<f64>();
            }
        }
        // The regularisers W_τ, W_f are tiny next to the contact rows' Gram entries (light feet:
        // ~1e8), so in some configurations H is singular to rounding. Then a ridge relative to H's
        // largest diagonal (1e-12, growing ×1e3) is added and H rebuilt, at most three times.
        let mut ridge = 0.0;
        for attempt in 0..4 {
            if attempt > 0 {
                dense::gram(&self.stacked, &mut self.h);
            }
            for j in 0..nj {
                self.h[(j, j)] += w.w_tau[j];
            }
            for k in 0..WRENCH_UNKNOWNS {
                self.h[(nj + k, nj + k)] += w.w_f[k];
            }
            let largest = (0..ny).map(|i| self.h[(i, i)]).fold(0.0, f64::max);
            for i in 0..ny {
                self.h[(i, i)] += ridge * largest;
            }
            if dense::cholesky_in_place(&mut self.h) {
                break;
            }
            if attempt == 3 {
                return Err(ControlError::InvalidValue {
                    name: "weights",
                    reason: "the mapping's Hessian H is not positive definite".into(),
                });
            }
            ridge = if ridge == 0.0 { 1e-12 } else { ridge * 1e3 };
        }
        self.y.copy_from(&self.g);
        self.y.neg_mut();
        dense::cholesky_solve(&self.h, self.y.as_mut_slice());
        if self.y.iter().any(|v| !v.is_finite()) {
            return Err(ControlError::InvalidValue {
                name: "state",
                reason: "the torque mapping produced non-finite values".into(),
            });
        }
        self.qdd.copy_from(&self.phi0);
        self.qdd.gemv(1.0, &self.phi, &self.y, 1.0);
        Ok(self.y.as_slice())
    }

    /// The last solution y* = [τ; f1_l; f1_r; f2].
    pub fn solution(&self) -> &[f64] {
        self.y.as_slice()
    }

    /// The accelerations [q̈_r; q̈_c] = Φy* + φ0 the model predicts for y*.
    pub fn predicted_acceleration(&self) -> &[f64] {
        self.qdd.as_slice()
    }

    /// Φ, φ0, Ψ, ψ0 and Π of the last solve (for checks against a generic solver).
    pub fn phi(&self) -> (&DMatrix<f64>, &DVector<f64>) {
        (&self.phi, &self.phi0)
    }

    pub fn psi(&self) -> (&DMatrix<f64>, &DVector<f64>) {
        (&self.psi, &self.psi0)
    }

    pub fn pi(&self) -> &DMatrix<f64> {
        &self.pi
    }

    pub fn weights(&self) -> &MappingWeights {
        &self.weights
    }

    pub fn num_unknowns(&self) -> usize {
        self.y.len()
    }
}
