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
//!
//! # Structure used
//! M_r is factored once per solve and reused for every column of Φ_r and for φ0, all solved in one
//! pass of row-wise axpys; τ_j's column of [N̄ᵀ, J̄ᵀ] is the unit vector e_{6+j}, so the forward
//! sweep reaches it only at row 6 + j, and f2's is zero in the robot rows. A foot's Jacobian is zero
//! outside its chain to the root (12 of 31 columns), so Ψ = J_rel Φ sums over the chain only. The
//! feet's J̇q̇ reuse the RNEA's pass over the tree. Zero-weight rows (the base's linear acceleration
//! by default) are left out of A, and only H's lower triangle is formed.

use super::cop::CopPlane;
use super::dense;
use super::estimate::CylinderState;
use super::geometry::CylinderParams;
use crate::control::ControlError;
use env_core::dynamics::{crba, nonlinear_effects, point_jacobian, point_jdot_qdot, Data};
use env_core::model::{Robot, BASE_NV};
use nalgebra::{DMatrix, DVector, Vector3};

/// The cylinder's generalized coordinates in the mapping: [x, z, θ].
pub const CYLINDER_NV: usize = 3;
/// Contact-acceleration rows: two feet (6 each) and the floor contact (2).
pub const CONTACT_ROWS: usize = 14;
/// Wrench unknowns: two feet (6 each) and the floor force (2).
pub const WRENCH_UNKNOWNS: usize = 14;
/// The leading columns of the mass-matrix solves, non-zero from the base down: c_r and both feet's
/// Jacobians (transposed).
const SOLVE_LEAD: usize = 13;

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
    /// The Cholesky factor of M_r (L below the diagonal, Lᵀ above, see [`dense::cholesky`]).
    mass_l: DMatrix<f64>,
    /// The right-hand sides of M_r X = [c_r, J_lᵀ, J_rᵀ, Nᵀ], row-major (nv × (13 + nj)), solved
    /// together; `first_row[c]` is the row above which column c is zero (Nᵀ's τ_j column is the
    /// unit vector e_{6+j}).
    solves: Vec<f64>,
    first_row: Vec<usize>,
    /// Φ (nvb × ny).
    phi: DMatrix<f64>,
    phi0: DVector<f64>,
    /// J_rel (14 × nvb): column k is what coordinate k's rate adds to the contact rows.
    j_rel: DMatrix<f64>,
    /// The coordinates each foot's rows of J_rel can depend on: the foot's chain to the root, then
    /// the cylinder's. All others are structurally zero, so Ψ = J_rel Φ skips them.
    support: [Vec<usize>; 2],
    support_union: Vec<usize>,
    drift: DVector<f64>,
    psi: DMatrix<f64>,
    psi0: DVector<f64>,
    pi: DMatrix<f64>,
    /// The rows of [Φ; Ψ; Π] with a non-zero weight, √W-scaled, padded with zero rows to a multiple
    /// of 4 (the dot kernel's width), and the right-hand side of the stacked least squares.
    kept_rows: Vec<usize>,
    /// How many of `kept_rows` are Φ's and Ψ's (the rest are Π's).
    kept_q: usize,
    kept_c: usize,
    stacked: DMatrix<f64>,
    rhs: DVector<f64>,
    sqrt_w: Vec<f64>,
    /// H's lower triangle, and its Cholesky factor.
    h: DMatrix<f64>,
    h_l: DMatrix<f64>,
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
        // A zero-weight row adds nothing to H or g.
        let (kept_rows, sqrt_w): (Vec<usize>, Vec<f64>) = weights
            .w_q
            .iter()
            .chain(&weights.w_c)
            .chain(&weights.w_cop)
            .enumerate()
            .filter(|(_, w)| **w > 0.0)
            .map(|(i, w)| (i, w.sqrt()))
            .unzip();
        let rows = kept_rows.len().div_ceil(4) * 4;
        let kept_q = kept_rows.iter().filter(|&&r| r < nvb).count();
        let kept_c = kept_rows
            .iter()
            .filter(|&&r| (nvb..nvb + CONTACT_ROWS).contains(&r))
            .count();
        Ok(TorqueMapping {
            nv,
            nj,
            weights,
            cylinder,
            gravity,
            mass_l: DMatrix::zeros(nv, nv),
            solves: vec![0.0; nv * (SOLVE_LEAD + nj)],
            first_row: (0..SOLVE_LEAD)
                .map(|_| 0)
                .chain((0..nj).map(|j| BASE_NV + j))
                .collect(),
            phi: DMatrix::zeros(nvb, ny),
            phi0: DVector::zeros(nvb),
            j_rel: DMatrix::zeros(CONTACT_ROWS, nvb),
            support: [Vec::with_capacity(nvb), Vec::with_capacity(nvb)],
            support_union: Vec::with_capacity(2 * nvb),
            drift: DVector::zeros(CONTACT_ROWS),
            psi: DMatrix::zeros(CONTACT_ROWS, ny),
            psi0: DVector::zeros(CONTACT_ROWS),
            pi: DMatrix::zeros(2, ny),
            kept_rows,
            kept_q,
            kept_c,
            stacked: DMatrix::zeros(rows, ny),
            rhs: DVector::zeros(rows),
            sqrt_w,
            h: DMatrix::zeros(ny, ny),
            h_l: DMatrix::zeros(ny, ny),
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
        let ny = self.y.len();

        // M_r = L Lᵀ, c_r.
        if !dense::cholesky(crba(robot, data, input.q), 0.0, &mut self.mass_l) {
            return Err(ControlError::InvalidValue {
                name: "q",
                reason: "the robot's mass matrix is not positive definite at this configuration"
                    .into(),
            });
        }
        let m = self.first_row.len();
        let x = &mut self.solves;
        x.fill(0.0);
        for (k, c) in nonlinear_effects(robot, data, input.q, input.v)
            .iter()
            .enumerate()
        {
            x[k * m] = *c;
        }
        for j in 0..nj {
            x[(BASE_NV + j) * m + SOLVE_LEAD + j] = 1.0;
        }

        // Φ's cylinder rows of [N̄ᵀ, J̄ᵀ] (its robot rows are the solves'), the contact Jacobians
        // in J_rel.
        self.phi.fill(0.0);
        self.j_rel.fill(0.0);
        let mut ankles = [Vector3::zeros(); 2];
        for side in 0..2 {
            let link = input.foot_links[side];
            let body = robot.links[link].body;
            let support = &mut self.support[side];
            support.clear();
            let mut b = body;
            while let Some(p) = robot.bodies[b].parent {
                support.push(BASE_NV + b - 1);
                b = p;
            }
            support.extend((0..BASE_NV).rev());
            support.reverse();
            support.extend(nv..nvb);
            // The poses are the RNEA's forward kinematics at the same q.
            let jac = point_jacobian(robot, data, link, &Vector3::zeros());
            let col = nj + 6 * side;
            for &c in &support[..support.len() - CYLINDER_NV] {
                for r in 0..6 {
                    let x = jac[(r, c)];
                    self.solves[c * m + 1 + 6 * side + r] = x;
                    self.j_rel[(6 * side + r, c)] = x;
                }
            }
            let l = &robot.links[link];
            ankles[side] = data.world_from_body[l.body]
                .compose(&l.placement)
                .translation;
            let rel = ankles[side] - cyl.centre;
            // −J_c(p) rows: cylinder point velocity [ẋ + θ̇ r_z, 0, ż − θ̇ r_x], angular [0, θ̇, 0].
            let (cx, cz, ct) = (nv, nv + 1, nv + 2);
            let row = 6 * side;
            self.j_rel[(row, cx)] = -1.0;
            self.j_rel[(row, ct)] = -rel.z;
            self.j_rel[(row + 2, cz)] = -1.0;
            self.j_rel[(row + 2, ct)] = rel.x;
            self.j_rel[(row + 4, ct)] = -1.0;
            // Reaction on the cylinder: −J_cᵀ f1 in Φ's cylinder rows (before M_c⁻¹).
            let m0 = self.cylinder.mass;
            let i0 = self.cylinder.inertia;
            self.phi[(nv, col)] = -1.0 / m0;
            self.phi[(nv + 1, col + 2)] = -1.0 / m0;
            self.phi[(nv + 2, col)] = -rel.z / i0;
            self.phi[(nv + 2, col + 2)] = rel.x / i0;
            self.phi[(nv + 2, col + 4)] = -1.0 / i0;
        }
        // Drift J̇q̇ of both feet from the body velocities and accelerations `nonlinear_effects` left
        // in `data`, minus the cylinder's material-point acceleration under each ankle: centripetal
        // −θ̇² r (x–z). Its RNEA accelerated the world by −g (Featherstone's gravity), which adds −g
        // to every point's classical acceleration and nothing to the angular ones: g is added back.
        let w2 = cyl.omega * cyl.omega;
        let gravity = data.gravity;
        for side in 0..2 {
            let jd = point_jdot_qdot(robot, data, input.foot_links[side], &Vector3::zeros());
            let rel = ankles[side] - cyl.centre;
            for r in 0..6 {
                self.drift[6 * side + r] = jd[r];
            }
            for k in 0..3 {
                self.drift[6 * side + k] += gravity[k];
            }
            self.drift[6 * side] += w2 * rel.x;
            self.drift[6 * side + 2] += w2 * rel.z;
        }
        // Floor contact: velocity [ẋ − r0 θ̇, ż]; its force enters as J_fᵀ f2.
        {
            let (m0, i0) = (self.cylinder.mass, self.cylinder.inertia);
            let f2 = nj + 12;
            self.j_rel[(12, nv)] = 1.0;
            self.j_rel[(12, nv + 2)] = -r0;
            self.j_rel[(13, nv + 1)] = 1.0;
            self.phi[(nv, f2)] = 1.0 / m0;
            self.phi[(nv + 2, f2)] = -r0 / i0;
            self.phi[(nv + 1, f2 + 1)] = 1.0 / m0;
        }

        // Φ_r = M_r⁻¹ [Nᵀ, J_lᵀ, J_rᵀ, 0] (f2's robot rows are zero), φ0 = −M̄⁻¹ c̄.
        dense::cholesky_solve_rows(&self.mass_l, &mut self.solves, &self.first_row);
        for (k, row) in self.solves.chunks_exact(m).enumerate() {
            self.phi0[k] = -row[0];
            for j in 0..nj {
                self.phi[(k, j)] = row[SOLVE_LEAD + j];
            }
            for r in 0..12 {
                self.phi[(k, nj + r)] = row[1 + r];
            }
        }
        self.phi0[nv] = 0.0;
        // An infinitely heavy cylinder is a fixed one: nothing, gravity included, moves it.
        self.phi0[nv + 1] = if self.cylinder.mass.is_finite() {
            -self.gravity
        } else {
            0.0
        };
        self.phi0[nv + 2] = 0.0;

        // Ψ = J_rel Φ, ψ0 = J_rel φ0 + drift, as sums of J_rel's columns over the coordinates either
        // foot's rows depend on (the union of both supports), 14 accumulators at a time.
        {
            let union = &mut self.support_union;
            union.clear();
            union.extend_from_slice(&self.support[0]);
            union.extend_from_slice(&self.support[1]);
            union.sort_unstable();
            union.dedup();
            let jrt = self.j_rel.as_slice();
            let apply = |x: &[f64], out: &mut [f64]| {
                let mut acc = [0.0; CONTACT_ROWS];
                for &k in union.iter() {
                    let p = x[k];
                    if p != 0.0 {
                        for (a, j) in acc.iter_mut().zip(&jrt[k * CONTACT_ROWS..]) {
                            *a += p * j;
                        }
                    }
                }
                out.copy_from_slice(&acc);
            };
            let phi = self.phi.as_slice();
            for (c, out) in self
                .psi
                .as_mut_slice()
                .chunks_exact_mut(CONTACT_ROWS)
                .enumerate()
            {
                apply(&phi[c * nvb..(c + 1) * nvb], out);
            }
            apply(self.phi0.as_slice(), self.psi0.as_mut_slice());
            self.psi0 += &self.drift;
        }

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
        let rows = self.stacked.nrows();
        {
            let a = self.stacked.as_mut_slice();
            let (phi, psi, pi) = (self.phi.as_slice(), self.psi.as_slice(), self.pi.as_slice());
            let cr = nvb + CONTACT_ROWS;
            let (nq, nc) = (self.kept_q, self.kept_c);
            let (src, sw) = (&self.kept_rows, &self.sqrt_w);
            for c in 0..ny {
                let col = &mut a[c * rows..(c + 1) * rows];
                let (x, y, z) = (
                    &phi[c * nvb..(c + 1) * nvb],
                    &psi[c * CONTACT_ROWS..(c + 1) * CONTACT_ROWS],
                    &pi[c * 2..(c + 1) * 2],
                );
                for d in 0..nq {
                    col[d] = sw[d] * x[src[d]];
                }
                for d in nq..nq + nc {
                    col[d] = sw[d] * y[src[d] - nvb];
                }
                for d in nq + nc..src.len() {
                    col[d] = sw[d] * z[src[d] - cr];
                }
            }
            for (d, (&src, &s)) in self.kept_rows.iter().zip(&self.sqrt_w).enumerate() {
                // Z_COP's target is zero: the moment about the desired COP.
                self.rhs[d] = s * if src < nvb {
                    input.qdd_des[src] - self.phi0[src]
                } else if src < cr {
                    input.rdd_des[src - nvb] - self.psi0[src - nvb]
                } else {
                    0.0
                };
            }
        }
        dense::gram_lower(&self.stacked, &mut self.h);
        {
            let a = self.stacked.as_slice();
            for c in 0..ny {
                self.g[c] = -dense::dot(&a[c * rows..(c + 1) * rows], self.rhs.as_slice());
            }
        }
        let w = &self.weights;
        for j in 0..nj {
            self.h[(j, j)] += w.w_tau[j];
        }
        for k in 0..WRENCH_UNKNOWNS {
            self.h[(nj + k, nj + k)] += w.w_f[k];
        }
        // The regularisers W_τ, W_f are tiny next to the contact rows' Gram entries (light feet:
        // ~1e8), so in some configurations H is singular to rounding. Then a ridge relative to H's
        // largest diagonal (1e-12, growing ×1e3) is added, at most three times.
        let largest = (0..ny).map(|i| self.h[(i, i)]).fold(0.0, f64::max);
        let mut ridge = 0.0;
        for attempt in 0..4 {
            if dense::cholesky(&self.h, ridge * largest, &mut self.h_l) {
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
        dense::cholesky_solve(&self.h_l, self.y.as_mut_slice(), 0);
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
