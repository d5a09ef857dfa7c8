//! Kinematic correction of planted feet: no sliding, no sinking below the planted height.
//!
//! Method, per foot:
//! 1. Every contact of every sole marker (a run of frames in which it touches, from
//!    [`super::contact::detect`]) gets an **anchor**, set in time order: a marker that lands while
//!    another marker of the foot is held is anchored where the held foot puts it (so anchors are
//!    rigidly consistent); the first marker of a contact is anchored at its mean horizontal position
//!    over its contact, at its planted height above the floor.
//! 2. In each frame with touching markers the foot is moved rigidly: shifted so the earliest-anchored
//!    marker sits exactly on its anchor, and turned by the smallest rotation that points it at the
//!    farthest other anchored marker's anchor. One touching marker: shift only, the foot rolls
//!    about it as in the reference. Between contacts the
//!    correction fades to none within `blend_time` of the neighbouring contacts (or is interpolated
//!    across gaps shorter than twice that), so the swing stays smooth. The shift is then raised
//!    where needed so that no marker is below its planted height.
//! 3. The leg reaches the moved ankle by analytic **two-bone IK** (hip and knee rotations; the bend
//!    stays in the leg's own plane, so a hinge knee stays a hinge), and the ankle's local rotation is
//!    recomputed so the foot takes its corrected world orientation. A touching toe marker on a toe
//!    joint is then held too, by bending the toe joint (the ball) onto its anchor. The root and the upper body are
//!    unchanged, except where a target is beyond the leg's reach: there the root moves toward the
//!    target by the shortfall (faded in and out over `blend_time` like the foot correction).

use nalgebra::{Unit, UnitQuaternion, Vector3};

use super::contact::{roles, Contacts, Foot};
use super::error::MocapError;
use super::motion::{forward_kinematics, Motion};
use super::quat;
use super::skeleton::Skeleton;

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
    let mut fixes: Vec<Vec<FootCorrection>> = Vec::with_capacity(contacts.num_feet());
    // where each foot's toe marker is held, per frame (None: not touching)
    let mut toe_anchors: Vec<Vec<Option<Vector3<f64>>>> = Vec::with_capacity(contacts.num_feet());
    for (f, foot) in contacts.feet.iter().enumerate() {
        let planted_z = |r: usize, p: &Vector3<f64>| {
            contacts.floor.height_at(p) + contacts.planted_height[f][r]
        };
        // 1-2. anchors, in time order, and the foot pose that holds them
        let touching = |k: usize, r: usize| contacts.touching[k * nfeet + f][r];
        let mut anchor: [Option<(Vector3<f64>, usize)>; 3] = [None; 3];
        let mut fix: Vec<Option<FootCorrection>> = vec![None; nf];
        let mut toe_anchor: Vec<Option<Vector3<f64>>> = vec![None; nf];
        for k in 0..nf {
            let ankle = ref_pos[k * nj + foot.ankle];
            let u = |j: usize| ref_pos[k * nj + j] - ankle;
            for (r, a) in anchor.iter_mut().enumerate() {
                if !touching(k, r) {
                    *a = None;
                }
            }
            for (r, j) in roles(foot) {
                if !touching(k, r) || anchor[r].is_some() {
                    continue;
                }
                let a = match hold(motion.skeleton(), foot, &anchor, &u, ankle) {
                    // a marker landing on a held foot: where the held foot puts it, kept
                    // rigidly consistent (only lifted if it would be below its planted height)
                    Some(c) => {
                        let a = ankle + c.shift + c.turn * u(j);
                        Vector3::new(a.x, a.y, a.z.max(planted_z(r, &a)))
                    }
                    // the first marker of a contact: its mean position over its contact, at
                    // its planted height
                    None => {
                        let end = (k..nf).take_while(|&i| touching(i, r)).last().unwrap_or(k);
                        let mean = (k..=end).map(|i| ref_pos[i * nj + j]).sum::<Vector3<f64>>()
                            / (end - k + 1) as f64;
                        Vector3::new(mean.x, mean.y, planted_z(r, &mean))
                    }
                };
                anchor[r] = Some((a, k));
            }
            fix[k] = hold(motion.skeleton(), foot, &anchor, &u, ankle);
            toe_anchor[k] = anchor[2].map(|a| a.0);
        }
        fill_gaps(&mut fix, blend);
        // no marker below its planted height
        let fix: Vec<FootCorrection> = (0..nf)
            .map(|k| {
                let mut c = fix[k].unwrap_or(FootCorrection::NONE);
                let ankle = ref_pos[k * nj + foot.ankle];
                for (r, j) in roles(foot) {
                    let p = ankle + c.shift + c.turn * (ref_pos[k * nj + j] - ankle);
                    c.shift.z += (planted_z(r, &p) - p.z).max(0.0);
                }
                c
            })
            .collect();
        fixes.push(fix);
        toe_anchors.push(toe_anchor);
    }
    // the root moves where a leg cannot reach its target, by the shortfall, faded in and out
    let mut root_fix: Vec<Option<FootCorrection>> = (0..nf)
        .map(|k| {
            let mut worst: Option<Vector3<f64>> = None;
            for (f, foot) in contacts.feet.iter().enumerate() {
                let reach = (motion.skeleton().bone_length(foot.knee)
                    + motion.skeleton().bone_length(foot.ankle))
                    * (1.0 - 1e-4);
                let to_target =
                    ref_pos[k * nj + foot.ankle] + fixes[f][k].shift - ref_pos[k * nj + foot.hip];
                let short = to_target.norm() - reach;
                if short > 0.0 && worst.is_none_or(|w| w.norm() < short) {
                    worst = Some(to_target.normalize() * short);
                }
            }
            worst.map(|shift| FootCorrection {
                shift,
                turn: UnitQuaternion::identity(),
            })
        })
        .collect();
    if root_fix.iter().any(Option::is_some) {
        fill_gaps(&mut root_fix, blend);
        for (k, r) in out.root_positions_mut().iter_mut().enumerate() {
            *r += root_fix[k].map_or(Vector3::zeros(), |c| c.shift);
        }
    }
    // the legs reach their targets by two-bone IK
    for (f, foot) in contacts.feet.iter().enumerate() {
        for k in 0..nf {
            let c = fixes[f][k];
            let moved_root = root_fix[k].is_some_and(|r| r.shift.norm() > 1e-12);
            if c.shift.norm() < 1e-12 && c.turn.angle() < 1e-12 && !moved_root {
                continue;
            }
            let ankle = ref_pos[k * nj + foot.ankle];
            let root = out.root_positions()[k];
            let rots = &mut out.rotations_mut()[k * nj..(k + 1) * nj];
            forward_kinematics(motion.skeleton(), &root, rots, &mut gpos, &mut grot);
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
            // a touching toe on a toe joint (the ball): bend the toes onto the toe's anchor, since
            // the reference toes flex while the foot is held
            let toe_joint = motion.skeleton().parent(foot.toe);
            if let (Some(anchor), Some(ball), true) =
                (toe_anchors[f][k], foot.ball, toe_joint == foot.ball)
            {
                forward_kinematics(motion.skeleton(), &root, rots, &mut gpos, &mut grot);
                let bend = UnitQuaternion::rotation_between(
                    &(gpos[foot.toe] - gpos[ball]),
                    &(anchor - gpos[ball]),
                );
                if let Some(bend) = bend.filter(|b| b.angle() < 0.5) {
                    let parent = motion
                        .skeleton()
                        .parent(ball)
                        .map_or(UnitQuaternion::identity(), |p| grot[p]);
                    rots[ball] = parent.inverse() * bend * grot[ball];
                }
            }
        }
    }
    out.refresh();
    Ok(out)
}

/// The foot correction that holds the anchored markers: the earliest-anchored one exactly, and
/// the direction from it to the farthest other anchored one. `u(j)`: marker `j` relative to the
/// ankle in the reference pose.
fn hold(
    skeleton: &Skeleton,
    foot: &Foot,
    anchor: &[Option<(Vector3<f64>, usize)>; 3],
    u: &dyn Fn(usize) -> Vector3<f64>,
    ankle: Vector3<f64>,
) -> Option<FootCorrection> {
    let mut held: Vec<(usize, Vector3<f64>, Vector3<f64>, usize)> = roles(foot)
        .filter_map(|(r, j)| anchor[r].map(|(a, since)| (since, a, u(j), j)))
        .collect();
    held.sort_by_key(|h| h.0);
    let (_, pin_a, pin_u, _) = *held.first()?;
    // prefer a marker on the foot's own rigid body (the ankle or its child): the toe tip moves
    // with the toe joint, and aligning to it would turn the foot by the toes' flexion
    let rigid = |j: usize| j == foot.ankle || skeleton.parent(j) == Some(foot.ankle);
    let dist = |h: &&(usize, Vector3<f64>, Vector3<f64>, usize)| (h.2 - pin_u).norm();
    let far = held
        .iter()
        .skip(1)
        .filter(|h| rigid(h.3))
        .max_by(|x, y| dist(x).total_cmp(&dist(y)))
        .or_else(|| {
            held.iter()
                .skip(1)
                .max_by(|x, y| dist(x).total_cmp(&dist(y)))
        });
    let turn = far
        .and_then(|(_, a, v, _)| UnitQuaternion::rotation_between(&(v - pin_u), &(a - pin_a)))
        .unwrap_or_else(UnitQuaternion::identity);
    Some(FootCorrection {
        shift: pin_a - turn * pin_u - ankle,
        turn,
    })
}

/// Fills the frames without a correction: it fades to none within `blend` frames of the
/// neighbouring corrected frames, or is interpolated across gaps shorter than `2 blend`.
fn fill_gaps(fix: &mut [Option<FootCorrection>], blend: f64) {
    let known: Vec<usize> = (0..fix.len()).filter(|&k| fix[k].is_some()).collect();
    for k in 0..fix.len() {
        if fix[k].is_some() {
            continue;
        }
        let at = known.partition_point(|&i| i < k);
        let prev = at.checked_sub(1).map(|i| known[i]);
        let next = known.get(at).copied();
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
}
