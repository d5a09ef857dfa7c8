//! The balance filter of a retargeted reference: the pelvis moved so that the centre of pressure
//! the reference demands stays inside the support of its own soles.
//!
//! A human clip retargeted onto the robot is kinematically right and dynamically wrong: the
//! robot's masses are not the actor's, and the scaled motion asks its feet for wrenches no contact
//! can give. Without the filter, the centre of pressure that cmu_02_05's momentum rate demands
//! leaves its support in 301 of 927 frames (by up to 0.54 m), which no tracker can follow.
//!
//! # Demanded centre of pressure
//! The reference's centroidal momentum `h = A_G(q) v` (linear, and angular about the COM `c`) is
//! differentiated by the same Savitzky-Golay fit as `v_ref` ([`super::smooth`]). The ground must
//! supply `f = ḣ_lin + m g e_z` and the moment `k̇ = ḣ_ang` about `c`, so for a floor at z = 0 the
//! centre of pressure is `p = c − (k̇_y + c_z f_x, −k̇_x + c_z f_y) / f_z`. The support of a frame is
//! the convex hull of its touching sole corners: lower than `support_height` and slower than
//! 1 m/s, the rule of the reference's contact states.
//!
//! # Filter
//! Each pass moves the COM by the cart-table model's answer to the COP error (Kajita's table-cart,
//! solved non-causally as in Nishiwaki's dynamics filter): with `ω² = g / c̄_z` (the clip's mean
//! COM height), a COM offset `δc` moves the COP by `δp = δc − δc̈ / ω²`, whose bounded solution
//! on the whole line is the convolution `δc(t) = ∫ (ω/2) e^{−ω|t−s|} δp(s) ds`.
//! - The wanted `δp` is the step from each frame's `p` to the nearest point of its support shrunk
//!   by `margin`, zero in frames without support (a flight phase has no COP to correct).
//! - It is weighted by the frame's `f_z / m g` (at most 2). Where the motion nearly falls freely,
//!   a COP error is a small moment error `f_z δp`, which the cart-table model, written for
//!   `f_z = m g`, would overshoot: cmu_02_05 asks for 0.5 m at `f_z = 0.1 m g`.
//! - The pelvis is shifted horizontally by `δc`, and every foot is placed back at its world pose by
//!   its own leg ([`super::reach`]). So the contacts, the floor and the sole heights of the
//!   reference stay. A straight leg that cannot reach lowers the pelvis (at most 1 cm).
//! - The COM follows the pelvis by a ratio below 1 (~0.85: the held legs stay behind). The ratio
//!   is measured once per clip and divided out.
//! - No frame's pelvis moves more than `max_shift`, so a clip whose support cannot carry its
//!   motion (a step onto one toe) is corrected only as far as its legs still reach.
//!
//! The model is linear and the support a projection, so the passes repeat (`iterations`) on the
//! updated motion until no frame's COP is moved by more than `tolerance`.

use nalgebra::{DVector, Vector2, Vector3, Vector6};

use super::polygon::Polygon;
use super::reach;
use super::retarget::{derivatives, touching};
use super::smooth;
use crate::dynamics::{
    center_of_mass, centroidal_momentum_matrix, forward_kinematics, link_pose, Data,
    STANDARD_GRAVITY,
};
use crate::model::spatial::Se3;
use crate::model::Robot;

/// Options of the balance filter (see the module docs).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BalanceOptions {
    /// How far (m) inside each sole's edge the corrected COP must stay (default 0.02).
    pub margin: f64,
    /// Sole corners lower than this (m) support the robot (default 0.005).
    pub support_height: f64,
    /// At most this many passes of the filter (default 20).
    pub iterations: usize,
    /// The filter stops once no frame's COP is moved by more than this (m; default 0.001).
    pub tolerance: f64,
    /// The farthest (m) the pelvis is moved in any frame (default 0.1): a clip whose support
    /// cannot carry its motion (a step onto one toe) is corrected only this far, where its legs
    /// still reach their feet.
    pub max_shift: f64,
}

impl Default for BalanceOptions {
    fn default() -> Self {
        BalanceOptions {
            margin: 0.02,
            support_height: 0.005,
            iterations: 20,
            tolerance: 0.001,
            max_shift: 0.1,
        }
    }
}

/// What one frame of a reference asks of the ground.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Demand {
    /// The robot's centre of mass (m, world).
    pub com: Vector3<f64>,
    /// The demanded centre of pressure on the floor; `None` when the motion needs no upward
    /// force (`f_z ≤ 0`: it falls faster than gravity).
    pub cop: Option<Vector2<f64>>,
    /// The demanded normal force over the robot's weight, `f_z / m g`.
    pub normal_force: f64,
    /// The COP's signed distance (m) to the support polygon, positive outside; +inf without
    /// support or without a COP.
    pub distance: f64,
}

/// What [`demands`] and [`balance`] need to differentiate a motion's frames and find their
/// support: the robot, the frame time and Savitzky-Golay half-width, and the feet.
pub(super) struct Frames<'a> {
    pub robot: &'a Robot,
    pub dt: f64,
    pub half: usize,
    /// The robot's feet and their sole corners in the foot frame.
    pub feet: &'a [usize],
    pub soles: &'a [[Vector3<f64>; 4]],
}

impl Frames<'_> {
    /// The support polygon of each frame: the sole corners that touch the floor (lower than
    /// `height` and slower than [`super::retarget::SOLE_TOUCH_SPEED`], as the reference's
    /// contact states count them), each moved `margin` toward its sole's centre.
    fn supports(&self, qs: &[f64], height: f64, margin: f64) -> Vec<Polygon> {
        let (robot, nq, feet) = (self.robot, self.robot.nq, self.feet.len());
        let mut data = Data::new(robot);
        let mut corners = Vec::with_capacity(qs.len() / nq * feet);
        let mut inner = Vec::with_capacity(corners.capacity());
        for q in qs.chunks_exact(nq) {
            forward_kinematics(robot, &mut data, q);
            for (&foot, sole) in self.feet.iter().zip(self.soles) {
                let pose = link_pose(robot, &data, foot);
                let centre = sole.iter().sum::<Vector3<f64>>() / 4.0;
                corners.push(sole.map(|c| pose.act_point(&c)));
                inner.push(sole.map(|c| {
                    let inward = centre - c;
                    let shrink = margin.min(0.5 * inward.norm());
                    pose.act_point(&(c + inward.normalize() * shrink)).xy()
                }));
            }
        }
        let touch = touching(&corners, feet, self.dt, height);
        inner
            .chunks_exact(feet)
            .zip(touch.chunks_exact(feet))
            .map(|(soles, touch)| {
                let points: Vec<Vector2<f64>> = soles
                    .iter()
                    .zip(touch)
                    .flat_map(|(s, t)| s.iter().zip(t).filter(|(_, &t)| t).map(|(p, _)| *p))
                    .collect();
                Polygon::hull(&points)
            })
            .collect()
    }

    /// COM, demanded COP and normal force of every frame (module docs, # Demanded centre of
    /// pressure); the distances are left at +inf.
    fn demands(&self, qs: &[f64]) -> Vec<Demand> {
        let robot = self.robot;
        let (nq, nv) = (robot.nq, robot.nv);
        let nf = qs.len() / nq;
        let (vs, _) = derivatives(qs, nq, nv, self.dt, self.half);
        let mut data = Data::new(robot);
        let mut h = Vec::with_capacity(nf);
        let mut com = Vec::with_capacity(nf);
        for k in 0..nf {
            let q = &qs[k * nq..(k + 1) * nq];
            let a_g = centroidal_momentum_matrix(robot, &mut data, q);
            h.push(Vector6::from_column_slice(
                (a_g * DVector::from_column_slice(&vs[k * nv..(k + 1) * nv])).as_slice(),
            ));
            com.push(center_of_mass(robot, &mut data, q));
        }
        let weight = robot.total_mass() * STANDARD_GRAVITY;
        smooth::windows(nf, self.half.max(1), self.dt)
            .iter()
            .zip(&com)
            .map(|(w, c)| {
                let rate = |i: usize| w.apply(1, |j| h[j][i]);
                let f = Vector3::new(rate(0), rate(1), rate(2) + weight);
                let cop = (f.z > 0.0).then(|| {
                    Vector2::new(
                        c.x - (rate(4) + c.z * f.x) / f.z,
                        c.y + (rate(3) - c.z * f.y) / f.z,
                    )
                });
                Demand {
                    com: *c,
                    cop,
                    normal_force: f.z / weight,
                    distance: f64::INFINITY,
                }
            })
            .collect()
    }
}

/// The demands of the motion `qs`, with each COP's distance to its frame's support.
pub(super) fn demands(frames: &Frames, qs: &[f64], support_height: f64) -> Vec<Demand> {
    let supports = frames.supports(qs, support_height, 0.0);
    let mut out = frames.demands(qs);
    for (d, s) in out.iter_mut().zip(&supports) {
        if let Some(p) = d.cop {
            d.distance = s.signed_distance(&p);
        }
    }
    out
}

/// `δc = ∫ (ω/2) e^{−ω|t−s|} δp(s) ds` on samples `dt` apart, as two first-order recursions
/// (causal and anti-causal) instead of the O(n²) sum.
fn cart_table_offsets(dp: &[Vector2<f64>], omega: f64, dt: f64) -> Vec<Vector2<f64>> {
    let decay = (-omega * dt).exp();
    let n = dp.len();
    let mut forward = vec![Vector2::zeros(); n];
    let mut acc = Vector2::zeros();
    for (f, p) in forward.iter_mut().zip(dp) {
        acc = acc * decay + p;
        *f = acc;
    }
    let mut out = vec![Vector2::zeros(); n];
    acc = Vector2::zeros();
    for k in (0..n).rev() {
        acc = acc * decay + dp[k];
        out[k] = (forward[k] + acc - dp[k]) * (0.5 * omega * dt);
    }
    out
}

/// Moves the pelvis of the pose `q` horizontally by `shift`, each foot put back at its `goals`.
/// Where a foot stays off (a straight leg too short, or joints at their limits), the pelvis is
/// lowered by the miss (at most 1 cm in all) while that brings the foot closer.
fn shift_pelvis(
    frames: &Frames,
    data: &mut Data,
    q: &mut [f64],
    shift: Vector2<f64>,
    goals: &[Se3],
    chains: &[Vec<usize>],
) {
    let place = |data: &mut Data, q: &mut [f64]| {
        let mut miss: f64 = 0.0;
        for ((&foot, chain), goal) in frames.feet.iter().zip(chains).zip(goals) {
            reach::place_link(frames.robot, data, q, foot, goal, chain);
            let pose = link_pose(frames.robot, data, foot);
            miss = miss.max((pose.translation - goal.translation).norm());
        }
        miss
    };
    // A straight leg misses by about δ²/2L for a shift δ: 6 mm at 0.1 m.
    const MAX_LOWERING: f64 = 0.01;
    let start_height = q[2];
    q[0] += shift.x;
    q[1] += shift.y;
    let mut miss = place(data, q);
    let mut lower = q.to_vec();
    for _ in 0..4 {
        if miss < 1e-4 {
            break;
        }
        lower.copy_from_slice(q);
        lower[2] = (q[2] - miss).max(start_height - MAX_LOWERING);
        let m = place(data, &mut lower);
        if m >= miss {
            break;
        }
        q.copy_from_slice(&lower);
        miss = m;
    }
}

/// Runs the filter on the frames `qs` in place (module docs, # Filter).
pub(super) fn balance(frames: &Frames, qs: &mut [f64], options: &BalanceOptions) {
    let robot = frames.robot;
    let nq = robot.nq;
    let nf = qs.len() / nq;
    let mut data = Data::new(robot);
    // Where every foot stands in every frame, to be kept.
    let goals: Vec<_> = qs
        .chunks_exact(nq)
        .map(|q| {
            forward_kinematics(robot, &mut data, q);
            frames
                .feet
                .iter()
                .map(|&f| link_pose(robot, &data, f))
                .collect::<Vec<_>>()
        })
        .collect();
    let chains: Vec<_> = frames
        .feet
        .iter()
        .map(|&f| reach::chain(robot, f))
        .collect();
    let supports = frames.supports(qs, options.support_height, options.margin);
    // The COM follows the pelvis less than fully (the planted legs stay behind): ~0.85 on the
    // humanoid, measured here once on the first frame's pose with a 1 cm shift.
    let ratio = {
        let mut q = qs[..nq].to_vec();
        let before = center_of_mass(robot, &mut data, &q);
        shift_pelvis(
            frames,
            &mut data,
            &mut q,
            Vector2::new(0.01, 0.0),
            &goals[0],
            &chains,
        );
        ((center_of_mass(robot, &mut data, &q).x - before.x) / 0.01).clamp(0.2, 1.0)
    };
    let mut offsets = vec![Vector2::zeros(); nf];
    for _ in 0..options.iterations {
        let demand = frames.demands(qs);
        let height = demand.iter().map(|d| d.com.z).sum::<f64>() / nf as f64;
        let omega = (STANDARD_GRAVITY / height.max(1e-3)).sqrt();
        let dp: Vec<Vector2<f64>> = demand
            .iter()
            .zip(&supports)
            .map(|(d, s)| match (d.cop, d.cop.and_then(|p| s.nearest(&p))) {
                (Some(p), Some(target)) => (target - p) * d.normal_force.min(2.0),
                _ => Vector2::zeros(),
            })
            .collect();
        if dp.iter().all(|d| d.norm() < options.tolerance) {
            break;
        }
        let dc = cart_table_offsets(&dp, omega, frames.dt);
        for (k, moved) in offsets.iter_mut().enumerate() {
            let total = *moved + dc[k] / ratio;
            let total = total * (options.max_shift / total.norm()).min(1.0);
            let q = &mut qs[k * nq..(k + 1) * nq];
            shift_pelvis(frames, &mut data, q, total - *moved, &goals[k], &chains);
            *moved = total;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_cart_table_offset_moves_the_cop_by_the_requested_step() {
        // δc − δc̈/ω² must equal δp (here a 0.6 s pulse of 5 cm inside a 4 s clip), up to the
        // sampling error of the sum and of the second difference.
        let (dt, omega) = (0.002, 3.5);
        let n = 2000;
        let dp: Vec<Vector2<f64>> = (0..n)
            .map(|k| {
                let t = k as f64 * dt;
                let on = (1.0..1.6).contains(&t);
                Vector2::new(0.05 * on as u8 as f64, -0.02 * on as u8 as f64)
            })
            .collect();
        let dc = cart_table_offsets(&dp, omega, dt);
        let mut worst: f64 = 0.0;
        for k in 1..n - 1 {
            let t = k as f64 * dt;
            // The pulse's edges are discontinuous; δc̈ jumps there.
            if (t - 1.0).abs() < 0.01 || (t - 1.6).abs() < 0.01 {
                continue;
            }
            let ddc = (dc[k + 1] - dc[k] * 2.0 + dc[k - 1]) / (dt * dt);
            worst = worst.max((dc[k] - ddc / (omega * omega) - dp[k]).norm());
        }
        assert!(worst < 2e-4, "COP residual {worst} m");
        // Away from the pulse the offset decays as e^{-ω|t|}, so the clip's ends barely move.
        assert!(dc[0].norm() < 0.05 * (-omega * 1.0f64).exp());
    }

    #[test]
    fn the_filter_brings_cmu_02_05s_demanded_cop_into_its_support_and_keeps_its_feet() {
        use crate::mocap::{clips, retarget, JointMap, RetargetOptions};
        use crate::model::humanoid::{humanoid, Feet};
        let robot = humanoid(Feet::Flat);
        let motion = clips::load("cmu_02_05").unwrap();
        let run = |balance| {
            let options = RetargetOptions {
                balance,
                ..RetargetOptions::default()
            };
            retarget(&motion, &robot, &JointMap::geta(), &options).unwrap()
        };
        let (raw, filtered) = (run(None), run(Some(BalanceOptions::default())));
        let outside = |r: &crate::mocap::Reference| {
            let d = r.demands(&robot, 0.005).unwrap();
            let inside_support = d.iter().filter(|d| d.distance.is_finite());
            let worst = inside_support.map(|d| d.distance).fold(f64::MIN, f64::max);
            (d.iter().filter(|d| d.distance > 0.0).count(), worst)
        };
        // Measured: 301 frames up to 0.54 m outside, then 10 up to 0.019 m (inside the 2 cm
        // margin the filter aims for).
        let (n_raw, worst_raw) = outside(&raw);
        let (n, worst) = outside(&filtered);
        assert!(
            n_raw > 250 && worst_raw > 0.4,
            "raw: {n_raw} frames, {worst_raw} m"
        );
        assert!(n < 20 && worst < 0.03, "filtered: {n} frames, {worst} m");
        // The feet stand where they stood: the contacts and, where planted, the soles.
        let (mut data, mut raw_data) = (Data::new(&robot), Data::new(&robot));
        let (mut slide, mut changed): (f64, usize) = (0.0, 0);
        for k in 0..raw.num_frames() {
            let t = k as f64 * raw.frame_time();
            forward_kinematics(&robot, &mut data, filtered.frame(k).0);
            forward_kinematics(&robot, &mut raw_data, raw.frame(k).0);
            for (f, &link) in raw.feet().iter().enumerate() {
                let state = raw.contacts(t)[f];
                changed += usize::from(filtered.contacts(t)[f] != state);
                if state != crate::mocap::ContactState::None {
                    let moved = link_pose(&robot, &data, link).translation
                        - link_pose(&robot, &raw_data, link).translation;
                    slide = slide.max(moved.norm());
                }
            }
        }
        // Measured: 5 of 1854 foot states change, and planted feet move by up to 2.3 mm.
        assert!(changed < 20, "{changed} foot states changed");
        assert!(slide < 3e-3, "a planted foot moved by {slide} m");
        // And the pelvis moved where the COP asked: at most `max_shift`, and not everywhere.
        let shift = (0..raw.num_frames())
            .map(|k| {
                (Vector2::from_column_slice(&filtered.frame(k).0[..2])
                    - Vector2::from_column_slice(&raw.frame(k).0[..2]))
                .norm()
            })
            .fold(0.0, f64::max);
        assert!(
            shift > 0.02 && shift <= 0.1 + 1e-9,
            "pelvis moved by up to {shift} m"
        );
    }
}
