//! Kinematic correction of planted feet: no sliding, no sinking below the planted height.
//!
//! Method, per foot:
//! 1. Every contact interval of every sole marker (a run of frames in which it touches, from
//!    [`super::contact::detect`]) gets an **anchor**: the marker's mean horizontal position over the
//!    interval, at its planted height above the floor.
//! 2. In each frame with touching markers the foot is moved rigidly onto their anchors: turned by
//!    the smallest rotation that aligns its first and last touching markers (heel→toe, say) with
//!    their anchors, and shifted so the markers' mean lands on the anchors' mean. One touching
//!    marker: shift only, the foot rolls about it as in the reference. Between contacts the
//!    correction fades to none within `blend_time` of the neighbouring contacts (or is interpolated
//!    across gaps shorter than twice that), so the swing stays smooth. The shift is then raised
//!    where needed so that no marker is below its planted height.
//! 3. The leg reaches the moved ankle by analytic **two-bone IK** (hip and knee rotations; the bend
//!    stays in the leg's own plane, so a hinge knee stays a hinge), and the ankle's local rotation is
//!    recomputed so the foot takes its corrected world orientation. The root and the upper body are
//!    unchanged. A target beyond the leg's reach leaves the leg straight toward it.

use nalgebra::{Unit, UnitQuaternion, Vector3};

use super::contact::{roles, Contacts};
use super::error::MocapError;
use super::motion::{forward_kinematics, Motion};
use super::quat;

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CorrectionOptions {
    /// Seconds over which the correction fades in before and out after a contact (default 0.2).
    pub blend_time: f64,
}

impl Default for CorrectionOptions {
    fn default() -> Self {
        CorrectionOptions { blend_time: 0.2 }
    }
}

/// Runs of `true` as inclusive (first, last) frame pairs.
fn intervals(flags: impl Iterator<Item = bool>) -> Vec<(usize, usize)> {
    let mut out = Vec::new();
    let mut start = None;
    let mut last = 0;
    for (k, f) in flags.enumerate() {
        match (f, start) {
            (true, None) => start = Some(k),
            (false, Some(s)) => {
                out.push((s, k - 1));
                start = None;
            }
            _ => {}
        }
        last = k;
    }
    if let Some(s) = start {
        out.push((s, last));
    }
    out
}

/// A correction of one foot in one frame: the ankle moves by `shift` and the foot turns by `turn`
/// (world frame, about the ankle).
#[derive(Clone, Copy)]
struct FootCorrection {
    shift: Vector3<f64>,
    turn: UnitQuaternion<f64>,
}

impl FootCorrection {
    const NONE: FootCorrection = FootCorrection {
        shift: Vector3::new(0.0, 0.0, 0.0),
        turn: UnitQuaternion::new_unchecked(nalgebra::Quaternion::new(1.0, 0.0, 0.0, 0.0)),
    };

    fn scaled(&self, w: f64) -> Self {
        FootCorrection {
            shift: self.shift * w,
            turn: quat::slerp(&UnitQuaternion::identity(), &self.turn, w),
        }
    }

    fn lerp(&self, other: &Self, w: f64) -> Self {
        FootCorrection {
            shift: self.shift.lerp(&other.shift, w),
            turn: quat::slerp(&self.turn, &other.turn, w),
        }
    }

    fn then(&self, other: &Self) -> Self {
        FootCorrection {
            shift: self.shift + other.shift,
            turn: other.turn * self.turn,
        }
    }
}

/// The corrected copy of `motion`, holding the feet as `contacts` says they are planted.
pub fn correct_feet(
    motion: &Motion,
    contacts: &Contacts,
    options: &CorrectionOptions,
) -> Result<Motion, MocapError> {
    if !(options.blend_time.is_finite() && options.blend_time >= 0.0) {
        return Err(MocapError::argument(
            "blend_time",
            format!(
                "must be a non-negative number of seconds, got {}",
                options.blend_time
            ),
        ));
    }
    let (nf, nj) = (motion.num_frames(), motion.num_joints());
    if contacts.states.len() != nf * contacts.num_feet() {
        return Err(MocapError::argument(
            "contacts",
            "were detected on a motion with a different number of frames",
        ));
    }
    let blend = (options.blend_time / motion.frame_time()).max(1e-9);
    let nfeet = contacts.num_feet();
    // reference world poses of every frame
    let mut ref_pos = vec![Vector3::zeros(); nf * nj];
    let mut ref_rot = vec![UnitQuaternion::identity(); nf * nj];
    for k in 0..nf {
        let r = k * nj..(k + 1) * nj;
        forward_kinematics(
            motion.skeleton(),
            &motion.root_positions()[k],
            motion.frame_rotations(k),
            &mut ref_pos[r.clone()],
            &mut ref_rot[r],
        );
    }
    let mut out = motion.clone();
    let mut gpos = vec![Vector3::zeros(); nj];
    let mut grot = vec![UnitQuaternion::identity(); nj];
    for (f, foot) in contacts.feet.iter().enumerate() {
        let planted_z = |r: usize, p: &Vector3<f64>| {
            contacts.floor.height_at(p) + contacts.planted_height[f][r]
        };
        // 1. anchors of every marker in every frame it touches
        let mut anchor: Vec<[Option<Vector3<f64>>; 3]> = vec![[None; 3]; nf];
        for (r, j) in roles(foot) {
            for (a, b) in intervals((0..nf).map(|k| contacts.touching[k * nfeet + f][r])) {
                let mean =
                    (a..=b).map(|k| ref_pos[k * nj + j]).sum::<Vector3<f64>>() / (b - a + 1) as f64;
                let anchor_r = Vector3::new(mean.x, mean.y, planted_z(r, &mean));
                for item in anchor.iter_mut().take(b + 1).skip(a) {
                    item[r] = Some(anchor_r);
                }
            }
        }
        // 2. the foot pose that puts the touching markers on their anchors
        let mut fix: Vec<Option<FootCorrection>> = (0..nf)
            .map(|k| {
                let ankle = ref_pos[k * nj + foot.ankle];
                let held: Vec<(Vector3<f64>, Vector3<f64>)> = roles(foot)
                    .filter_map(|(r, j)| anchor[k][r].map(|a| (a, ref_pos[k * nj + j] - ankle)))
                    .collect();
                if held.is_empty() {
                    return None;
                }
                let turn = if held.len() >= 2 {
                    let (first, last) = (held[0], held[held.len() - 1]);
                    UnitQuaternion::rotation_between(&(last.1 - first.1), &(last.0 - first.0))
                        .unwrap_or_else(UnitQuaternion::identity)
                } else {
                    UnitQuaternion::identity()
                };
                let target = held.iter().map(|(a, u)| a - turn * u).sum::<Vector3<f64>>()
                    / held.len() as f64;
                Some(FootCorrection {
                    shift: target - ankle,
                    turn,
                })
            })
            .collect();
        // between contacts: fade out / interpolate
        let known: Vec<usize> = (0..nf).filter(|&k| fix[k].is_some()).collect();
        for k in 0..nf {
            if fix[k].is_some() {
                continue;
            }
            let prev = known.iter().rev().find(|&&i| i < k).copied();
            let next = known.iter().find(|&&i| i > k).copied();
            let get = |i: usize| fix[i].expect("known frame");
            let fade = |i: usize, dist: usize| get(i).scaled((1.0 - dist as f64 / blend).max(0.0));
            fix[k] = Some(match (prev, next) {
                (Some(a), Some(b)) if (b - a) as f64 <= 2.0 * blend => {
                    get(a).lerp(&get(b), (k - a) as f64 / (b - a) as f64)
                }
                (Some(a), Some(b)) => fade(a, k - a).then(&fade(b, b - k)),
                (Some(a), None) => fade(a, k - a),
                (None, Some(b)) => fade(b, b - k),
                (None, None) => FootCorrection::NONE,
            });
        }
        // 3. no marker below its planted height, then IK per frame
        for k in 0..nf {
            let mut c = fix[k].unwrap_or(FootCorrection::NONE);
            let ankle = ref_pos[k * nj + foot.ankle];
            for (r, j) in roles(foot) {
                let p = ankle + c.shift + c.turn * (ref_pos[k * nj + j] - ankle);
                c.shift.z += (planted_z(r, &p) - p.z).max(0.0);
            }
            if c.shift.norm() < 1e-12 && c.turn.angle() < 1e-12 {
                continue;
            }
            let rots = &mut out.rotations_mut()[k * nj..(k + 1) * nj];
            forward_kinematics(
                motion.skeleton(),
                &motion.root_positions()[k],
                rots,
                &mut gpos,
                &mut grot,
            );
            let foot_world = c.turn * ref_rot[k * nj + foot.ankle];
            let target = ankle + c.shift;
            let lateral = grot[0] * Vector3::y();
            let (hip_new, knee_new) = two_bone_ik(
                gpos[foot.hip],
                gpos[foot.knee],
                gpos[foot.ankle],
                target,
                grot[foot.hip],
                grot[foot.knee],
                lateral,
            );
            let hip_parent = motion
                .skeleton()
                .parent(foot.hip)
                .map_or(UnitQuaternion::identity(), |p| grot[p]);
            rots[foot.hip] = hip_parent.inverse() * hip_new;
            rots[foot.knee] = hip_new.inverse() * knee_new;
            rots[foot.ankle] = knee_new.inverse() * foot_world;
        }
    }
    out.refresh();
    Ok(out)
}

fn angle_between(a: &Vector3<f64>, b: &Vector3<f64>) -> f64 {
    a.normalize().dot(&b.normalize()).clamp(-1.0, 1.0).acos()
}

/// New world orientations of the hip and knee joints so that the ankle reaches `t` (or gets as
/// close as the leg allows). `a`, `b`, `c`: hip, knee, ankle positions; `fallback_axis`: the bend
/// axis for a straight leg.
pub(crate) fn two_bone_ik(
    a: Vector3<f64>,
    b: Vector3<f64>,
    c: Vector3<f64>,
    t: Vector3<f64>,
    a_rot: UnitQuaternion<f64>,
    b_rot: UnitQuaternion<f64>,
    fallback_axis: Vector3<f64>,
) -> (UnitQuaternion<f64>, UnitQuaternion<f64>) {
    let eps = 1e-6;
    let lab = (b - a).norm();
    let lcb = (b - c).norm();
    let lat = (t - a)
        .norm()
        .clamp((lab - lcb).abs() + eps, lab + lcb - eps);
    let (ac, ab, at) = (c - a, b - a, t - a);
    // interior angles now and at the target distance (law of cosines)
    let ac_ab_0 = angle_between(&ac, &ab);
    let ba_bc_0 = angle_between(&(a - b), &(c - b));
    let ac_ab_1 = ((lcb * lcb - lab * lab - lat * lat) / (-2.0 * lab * lat))
        .clamp(-1.0, 1.0)
        .acos();
    let ba_bc_1 = ((lat * lat - lab * lab - lcb * lcb) / (-2.0 * lab * lcb))
        .clamp(-1.0, 1.0)
        .acos();
    let bend = ac.cross(&ab);
    let axis0 = if bend.norm() > 1e-9 * lab * lcb {
        Unit::new_normalize(bend)
    } else {
        Unit::new_normalize(fallback_axis)
    };
    let r0 = UnitQuaternion::from_axis_angle(&axis0, ac_ab_1 - ac_ab_0);
    let r1 = UnitQuaternion::from_axis_angle(&axis0, ba_bc_1 - ba_bc_0);
    // swing the bent leg so the hip→ankle line points at the target
    let ac_new = r0 * ((b - a) + r1 * (c - b));
    let r2 =
        UnitQuaternion::rotation_between(&ac_new, &at).unwrap_or_else(UnitQuaternion::identity);
    let a_new = r2 * r0 * a_rot;
    let b_new = r2 * r0 * r1 * b_rot;
    (a_new, b_new)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn two_bone_ik_reaches_a_reachable_target_with_the_bone_lengths_kept() {
        // hip at origin, thigh 0.4 along −z, shin 0.4 bent forward
        let a = Vector3::zeros();
        let thigh = Vector3::new(0.0, 0.0, -0.4);
        let shin = UnitQuaternion::from_axis_angle(&Vector3::y_axis(), -0.5)
            * Vector3::new(0.0, 0.0, -0.4);
        let b = a + thigh;
        let c = b + shin;
        let (ra, rb) = (
            UnitQuaternion::identity(),
            UnitQuaternion::from_axis_angle(&Vector3::y_axis(), -0.5),
        );
        for t in [
            Vector3::new(0.1, 0.05, -0.7),
            Vector3::new(-0.2, 0.1, -0.5),
            c + Vector3::new(0.0, 0.0, 0.02),
        ] {
            let (na, nb) = two_bone_ik(a, b, c, t, ra, rb, Vector3::y());
            // the joints' bone vectors in their own frames are fixed: thigh = ra⁻¹·thigh etc.
            let knee = a + na * (ra.inverse() * thigh);
            let ankle = knee + nb * (rb.inverse() * shin);
            assert!((ankle - t).norm() < 1e-9, "target {t:?} reached {ankle:?}");
        }
    }

    #[test]
    fn intervals_are_the_runs_of_true() {
        let f = [false, true, true, false, true, false, false, true];
        assert_eq!(intervals(f.into_iter()), vec![(1, 2), (4, 4), (7, 7)]);
    }
}
