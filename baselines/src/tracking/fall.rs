//! Fall prevention by reference interpolation (§4.6.4, spec §8.5). The tracker alone keeps the
//! contact forces feasible but cannot foresee a reference that tips the robot over; so the main
//! reference is blended toward a safe one (a static-equilibrium pose) by the time t_b at which the
//! centre of mass, moving on at its current ground velocity, would leave the support polygon.
//! The blend law is ours: the text only says "the shorter the time, the larger the weight" and
//! switches fully below a threshold.

use env_core::mocap::monotone_chain;
use nalgebra::{Quaternion, UnitQuaternion, Vector2};

use super::ContactError;

/// Most support vertices (two feet of four corners).
pub const MAX_SUPPORT: usize = 8;

/// The support polygon {x : n_eᵀx ≤ d_e for every edge e}: the convex hull of the ground contact
/// vertices, counter-clockwise.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SupportPolygon {
    pub vertices: [Vector2<f64>; MAX_SUPPORT],
    pub len: usize,
}

impl SupportPolygon {
    /// The convex hull of at most [`MAX_SUPPORT`] points (extra points are ignored).
    pub fn hull(points: &[Vector2<f64>]) -> Self {
        let n = points.len().min(MAX_SUPPORT);
        let mut p = [Vector2::zeros(); MAX_SUPPORT];
        p[..n].copy_from_slice(&points[..n]);
        p[..n].sort_unstable_by(|a, b| a.x.total_cmp(&b.x).then(a.y.total_cmp(&b.y)));
        let mut h = [Vector2::zeros(); 2 * MAX_SUPPORT];
        let len = monotone_chain(&p[..n], &mut h);
        let mut vertices = [Vector2::zeros(); MAX_SUPPORT];
        vertices[..len].copy_from_slice(&h[..len]);
        SupportPolygon { vertices, len }
    }

    /// Edge `e` as (outward unit normal n_e, offset d_e).
    fn edge(&self, e: usize) -> (Vector2<f64>, f64) {
        let a = self.vertices[e];
        let b = self.vertices[(e + 1) % self.len];
        let d = b - a;
        let n = Vector2::new(d.y, -d.x) / d.norm();
        (n, n.dot(&a))
    }

    /// Largest n_eᵀx − d_e over the edges: ≤ 0 inside, the distance outside a face's edge.
    pub fn violation(&self, x: &Vector2<f64>) -> f64 {
        if self.len < 3 {
            return f64::INFINITY;
        }
        (0..self.len)
            .map(|e| {
                let (n, d) = self.edge(e);
                n.dot(x) - d
            })
            .fold(f64::NEG_INFINITY, f64::max)
    }

    /// t_b = min over edges with n_eᵀv > 0 of (d_e − n_eᵀc)/(n_eᵀv); 0 when c is outside (or the
    /// polygon is degenerate: a point or an edge supports nothing statically), ∞ when no edge
    /// lies ahead.
    pub fn time_to_boundary(&self, c: &Vector2<f64>, v: &Vector2<f64>) -> f64 {
        if self.violation(c) > 0.0 {
            return 0.0;
        }
        let mut t = f64::INFINITY;
        for e in 0..self.len {
            let (n, d) = self.edge(e);
            let rate = n.dot(v);
            if rate > 0.0 {
                t = t.min((d - n.dot(c)) / rate);
            }
        }
        t
    }
}

/// The safe reference and the thresholds of the blend weight.
#[derive(Clone, Debug, PartialEq)]
pub struct FallGuard {
    /// A static-equilibrium configuration (robot layout); its velocity and acceleration are zero.
    pub safe_q: Vec<f64>,
    /// Below t_lo (s) the reference is the safe one.
    pub t_lo: f64,
    /// Above t_hi (s) the reference is the main one.
    pub t_hi: f64,
    /// Per step, the weight rises by at most `rise` and falls by at most `release` (1: no
    /// memory). Without them a centre of mass that creeps to the support edge flips the reference
    /// between the two poses within a few steps (t_b is 0 just outside, ∞ just inside at rest),
    /// and the step in the reference tips the feet.
    pub rise: f64,
    pub release: f64,
}

impl FallGuard {
    /// A guard that releases at once; see [`FallGuard::with_release`].
    pub fn new(safe_q: Vec<f64>, t_lo: f64, t_hi: f64) -> Result<Self, ContactError> {
        if !(t_lo.is_finite() && t_lo >= 0.0 && t_hi.is_finite() && t_hi > t_lo) {
            return Err(ContactError::value(
                "fall_guard",
                format!("thresholds must satisfy 0 <= t_lo < t_hi < inf, got t_lo = {t_lo}, t_hi = {t_hi}"),
            ));
        }
        if let Some(i) = safe_q.iter().position(|x| !x.is_finite()) {
            return Err(ContactError::value(
                "safe_q",
                format!("safe_q[{i}] = {} is not finite", safe_q[i]),
            ));
        }
        Ok(FallGuard {
            safe_q,
            t_lo,
            t_hi,
            rise: 1.0,
            release: 1.0,
        })
    }

    /// The weight takes at least `rise` seconds to go from 0 to 1 and `release` seconds back,
    /// in control steps of `dt` (0: at once).
    pub fn with_rates(mut self, rise: f64, release: f64, dt: f64) -> Result<Self, ContactError> {
        let ok = |s: f64| s.is_finite() && s >= 0.0;
        if !(ok(rise) && ok(release) && dt.is_finite() && dt > 0.0) {
            return Err(ContactError::value(
                "rates",
                format!("needs rise, release >= 0 and dt > 0, got {rise}, {release} and {dt}"),
            ));
        }
        let per_step = |s: f64| if s == 0.0 { 1.0 } else { (dt / s).min(1.0) };
        self.rise = per_step(rise);
        self.release = per_step(release);
        Ok(self)
    }

    /// w = 1 if t_b < t_lo, else clamp((t_hi − t_b)/(t_hi − t_lo), 0, 1) (spec §8.5); then
    /// moved from the last step's weight `last` by no more than the rise or release.
    pub fn weight(&self, t_b: f64, last: f64) -> f64 {
        let w = if t_b < self.t_lo {
            1.0
        } else {
            ((self.t_hi - t_b) / (self.t_hi - self.t_lo)).clamp(0.0, 1.0)
        };
        w.clamp(last - self.release, last + self.rise)
    }

    /// ref = (1 − w)·main + w·safe for q (base orientation by slerp), q̇ and q̈ (the safe rates are
    /// zero), written into the `out_*` buffers.
    pub fn blend(
        &self,
        w: f64,
        q: &[f64],
        v: &[f64],
        a: &[f64],
        out_q: &mut [f64],
        out_v: &mut [f64],
        out_a: &mut [f64],
    ) {
        let s = &self.safe_q;
        for i in 0..q.len() {
            out_q[i] = (1.0 - w) * q[i] + w * s[i];
        }
        let main = quat(&q[3..7]);
        let mut safe = quat(&s[3..7]);
        if main.coords.dot(&safe.coords) < 0.0 {
            safe = UnitQuaternion::new_unchecked(-safe.into_inner());
        }
        let r = main.try_slerp(&safe, w, 1e-12).unwrap_or(main);
        out_q[3..7].copy_from_slice(&[r.i, r.j, r.k, r.w]);
        for i in 0..v.len() {
            out_v[i] = (1.0 - w) * v[i];
            out_a[i] = (1.0 - w) * a[i];
        }
    }
}

fn quat(xyzw: &[f64]) -> UnitQuaternion<f64> {
    UnitQuaternion::new_normalize(Quaternion::new(xyzw[3], xyzw[0], xyzw[1], xyzw[2]))
}
