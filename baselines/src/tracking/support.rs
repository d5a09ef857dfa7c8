//! The set W of wrenches from unit total force, through its support function h_W and support
//! mapping s_W (spec §8.2, (4.24)-(4.36)). Every support point comes with its generator: the
//! contact forces (3N values) whose wrench it is, so positive combinations of support points turn
//! back into forces (4.40)/(4.42) that satisfy the cones by construction.

use nalgebra::{DMatrix, Vector3, Vector6};

use super::ContactError;

/// Magnitude of one contact force (4.24).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ForceNorm {
    /// (4.24a) ‖f‖ = f1, the normal component.
    Normal,
    /// (4.24b) ‖f‖ = |f|.
    Magnitude,
}

/// How the contact magnitudes combine into σ, which fixes W (4.29).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Total {
    /// σ = Σ‖f_i‖: W = CH(∪ W_i).
    Sum,
    /// σ = max‖f_i‖: W = CH(⊕ (W_i ∪ {0})).
    Max,
}

/// W for a contact mapping G (6 × 3N, one column triplet (normal, tangent 1, tangent 2) per contact
/// point) and friction coefficients μ_i.
#[derive(Clone, Debug)]
pub struct WrenchSet {
    cols: Vec<Vector6<f64>>,
    mu: Vec<f64>,
    norm: ForceNorm,
    total: Total,
    scale: f64,
}

impl WrenchSet {
    /// `mu` has one value per contact point, or a single value for all.
    pub fn new(
        g: &DMatrix<f64>,
        mu: &[f64],
        norm: ForceNorm,
        total: Total,
    ) -> Result<Self, ContactError> {
        let mut set = WrenchSet {
            cols: Vec::new(),
            mu: Vec::new(),
            norm,
            total,
            scale: 0.0,
        };
        set.update(g, mu)?;
        Ok(set)
    }

    /// Replaces G and μ, reusing storage (the tracker calls this every control step).
    pub fn update(&mut self, g: &DMatrix<f64>, mu: &[f64]) -> Result<(), ContactError> {
        let (rows, ncols) = g.shape();
        if rows != 6 || ncols == 0 || ncols % 3 != 0 {
            return Err(ContactError::shape(
                "G",
                "(6, 3N) with N >= 1 contact points",
                format!("({rows}, {ncols})"),
            ));
        }
        if let Some(k) = g.iter().position(|v| !v.is_finite()) {
            return Err(ContactError::value(
                "G",
                format!("entry {k} (column-major) is not finite"),
            ));
        }
        let n = ncols / 3;
        if mu.len() != 1 && mu.len() != n {
            return Err(ContactError::shape(
                "mu",
                format!("a scalar or ({n},)"),
                format!("({},)", mu.len()),
            ));
        }
        if let Some(&bad) = mu.iter().find(|m| !(m.is_finite() && **m > 0.0)) {
            return Err(ContactError::value(
                "mu",
                format!("friction coefficients must be finite and > 0, got {bad}"),
            ));
        }
        self.cols.clear();
        self.cols
            .extend((0..ncols).map(|j| Vector6::from_iterator(g.column(j).iter().copied())));
        self.mu.clear();
        self.mu.extend((0..n).map(|i| mu[i.min(mu.len() - 1)]));
        self.scale = self.cols.iter().map(|c| c.norm()).fold(0.0, f64::max);
        Ok(())
    }

    pub fn n_contacts(&self) -> usize {
        self.mu.len()
    }

    pub fn norm(&self) -> ForceNorm {
        self.norm
    }

    pub fn total(&self) -> Total {
        self.total
    }

    /// Largest column norm of G: the wrench scale that absolute tolerances are relative to.
    pub fn scale(&self) -> f64 {
        self.scale
    }

    pub fn mu(&self, i: usize) -> f64 {
        self.mu[i]
    }

    /// G f for 3N forces.
    pub fn wrench(&self, f: &[f64]) -> Vector6<f64> {
        self.cols
            .iter()
            .zip(f)
            .fold(Vector6::zeros(), |acc, (c, &fj)| acc + c * fj)
    }

    /// Column j of G.
    pub fn column(&self, j: usize) -> &Vector6<f64> {
        &self.cols[j]
    }

    /// ‖f_i‖ in this set's norm (4.24).
    pub fn force_norm(&self, f: &[f64]) -> f64 {
        match self.norm {
            ForceNorm::Normal => f[0],
            ForceNorm::Magnitude => (f[0] * f[0] + f[1] * f[1] + f[2] * f[2]).sqrt(),
        }
    }

    /// σ of all forces (4.25) in this set's norm and total.
    pub fn sigma(&self, forces: &[f64]) -> f64 {
        let per = forces.chunks_exact(3).map(|f| self.force_norm(f));
        match self.total {
            Total::Sum => per.sum(),
            Total::Max => per.fold(0.0, f64::max),
        }
    }

    fn d(&self, i: usize, u: &Vector6<f64>) -> Vector3<f64> {
        Vector3::new(
            self.cols[3 * i].dot(u),
            self.cols[3 * i + 1].dot(u),
            self.cols[3 * i + 2].dot(u),
        )
    }

    fn triplet_wrench(&self, i: usize, s: &Vector3<f64>) -> Vector6<f64> {
        self.cols[3 * i] * s[0] + self.cols[3 * i + 1] * s[1] + self.cols[3 * i + 2] * s[2]
    }

    /// h_W(u) alone.
    pub fn support_value(&self, u: &Vector6<f64>) -> f64 {
        let per = (0..self.n_contacts())
            .map(|i| unit_force_support(self.norm, self.mu[i], &self.d(i, u)).0);
        match self.total {
            Total::Sum => per.fold(f64::NEG_INFINITY, f64::max),
            Total::Max => per.filter(|h| *h > 0.0).sum(),
        }
    }

    /// h_W(u) and s_W(u) (4.32)-(4.33); writes the generator of s_W(u) into `gen` (3N values).
    pub fn support(&self, u: &Vector6<f64>, gen: &mut [f64]) -> (f64, Vector6<f64>) {
        gen.fill(0.0);
        match self.total {
            Total::Sum => {
                let mut best = (f64::NEG_INFINITY, 0, Vector3::zeros());
                for i in 0..self.n_contacts() {
                    let (h, s) = unit_force_support(self.norm, self.mu[i], &self.d(i, u));
                    if h > best.0 {
                        best = (h, i, s);
                    }
                }
                let (h, i, s) = best;
                gen[3 * i..3 * i + 3].copy_from_slice(s.as_slice());
                (h, self.triplet_wrench(i, &s))
            }
            Total::Max => {
                let mut h_sum = 0.0;
                let mut point = Vector6::zeros();
                for i in 0..self.n_contacts() {
                    let (h, s) = unit_force_support(self.norm, self.mu[i], &self.d(i, u));
                    // I* = {i : h_i > 0}: a contact whose best unit force points away from u
                    // contributes its zero force (the ∪{0} of §8.2).
                    if h > 0.0 {
                        h_sum += h;
                        point += self.triplet_wrench(i, &s);
                        gen[3 * i..3 * i + 3].copy_from_slice(s.as_slice());
                    }
                }
                (h_sum, point)
            }
        }
    }
}

/// h_U(d) and s_U(d) of the unit forces of one friction cone (the table of §8.2).
pub(crate) fn unit_force_support(
    norm: ForceNorm,
    mu: f64,
    d: &Vector3<f64>,
) -> (f64, Vector3<f64>) {
    let h = (d[1] * d[1] + d[2] * d[2]).sqrt();
    // Unit tangent direction of d; when d has no tangential part every direction is as good.
    let (t1, t2) = if h > 0.0 {
        (d[1] / h, d[2] / h)
    } else {
        (1.0, 0.0)
    };
    match norm {
        ForceNorm::Normal => {
            if h > 0.0 {
                (d[0] + mu * h, Vector3::new(1.0, mu * t1, mu * t2))
            } else {
                (d[0], Vector3::new(1.0, 0.0, 0.0))
            }
        }
        ForceNorm::Magnitude => {
            let len = d.norm();
            if h <= mu * d[0] && len > 0.0 {
                (len, d / len)
            } else {
                let k = 1.0 / (1.0 + mu * mu).sqrt();
                (
                    (d[0] + mu * h) * k,
                    Vector3::new(k, mu * t1 * k, mu * t2 * k),
                )
            }
        }
    }
}
