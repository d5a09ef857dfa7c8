//! Parsers against the facts of `../shared/data/mocap/README.md` (frame counts, frame times, hip
//! heights, bone lengths), and the ASF/AMC and BVH versions of CMU 01_01 against each other.
//! The data set lives outside the repo; each test skips (with a note) when it is absent.

use std::path::PathBuf;

use env_core::mocap::{self, asf, bvh, ContactOptions, ContactState, CorrectionOptions, Motion};

fn shared(file: &str) -> Option<PathBuf> {
    let p = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../shared/data/mocap")
        .join(file);
    if p.is_file() {
        Some(p)
    } else {
        eprintln!("skipped: {} not found", p.display());
        None
    }
}

fn root_height_range(m: &Motion) -> (f64, f64) {
    m.root_positions()
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| {
            (lo.min(p.z), hi.max(p.z))
        })
}

fn bone(m: &Motion, joint: &str) -> f64 {
    m.skeleton().bone_length(m.skeleton().index(joint).unwrap())
}

#[test]
fn iclone_clips_match_the_readme() {
    // (file, frames, hip height min, max)
    let facts = [
        ("cmu/02_05_iclone.bvh", 927, 0.894, 1.108),
        ("cmu/05_12_iclone.bvh", 677, 1.017, 1.087),
        ("cmu/07_02_iclone.bvh", 164, 0.999, 1.110),
    ];
    for (file, frames, lo, hi) in facts {
        let Some(p) = shared(file) else { return };
        let m = mocap::load(&p).unwrap();
        assert_eq!(m.num_frames(), frames, "{file}");
        assert!((m.frame_time() - 0.016667).abs() < 1e-9, "{file}");
        assert_eq!(
            m.skeleton()
                .joints
                .iter()
                .filter(|j| !j.name.ends_with("_End"))
                .count(),
            100
        );
        let (h0, h1) = root_height_range(&m);
        assert!(
            (h0 - lo).abs() < 0.0015 && (h1 - hi).abs() < 0.0015,
            "{file}: hip height {h0}..{h1}"
        );
        assert!((bone(&m, "CC_Base_L_Calf") - 0.4767).abs() < 2e-4, "thigh");
        assert!((bone(&m, "CC_Base_L_Foot") - 0.498).abs() < 5e-4, "shin");
    }
}

#[test]
fn iclone_walk_goes_forward_along_geta_x() {
    let Some(p) = shared("cmu/07_02_iclone.bvh") else {
        return;
    };
    let m = mocap::load(&p).unwrap();
    let r = m.root_positions();
    let d = r[r.len() - 1] - r[0];
    // README: 4.15 m along +Z of the file, which is geta's forward x
    assert!((d.x - 4.15).abs() < 0.03 && d.y.abs() < 0.3, "travel {d:?}");
    // the left hip is on geta's left (+y of the pelvis frame at rest heading)
    let pos = m.positions(0.0).unwrap();
    let (l, rr) = (
        m.skeleton().index("CC_Base_L_Thigh").unwrap(),
        m.skeleton().index("CC_Base_R_Thigh").unwrap(),
    );
    assert!(pos[l].y > pos[rr].y + 0.1);
}

#[test]
fn cgspeed_bvh_matches_the_readme() {
    let Some(p) = shared("cmu/01_01_cgspeed.bvh") else {
        return;
    };
    let m = mocap::load(&p).unwrap();
    // the T-pose frame 0 is dropped: 2752 − 1 motion frames
    assert_eq!(m.num_frames(), 2751);
    assert!((m.frame_time() - 0.0083333).abs() < 1e-9);
    assert_eq!(
        m.skeleton()
            .joints
            .iter()
            .filter(|j| !j.name.ends_with("_End"))
            .count(),
        31
    );
    let (h0, h1) = root_height_range(&m);
    assert!(
        (h0 - 14.47 * bvh::CMU_UNIT_M).abs() < 0.001
            && (h1 - 22.77 * bvh::CMU_UNIT_M).abs() < 0.001,
        "{h0}..{h1}"
    );
    assert!((bone(&m, "LeftLeg") - 7.158 * bvh::CMU_UNIT_M).abs() < 1e-4);
    assert!((bone(&m, "LeftLeg") - 0.404).abs() < 1e-3);
    // with the T-pose kept, frame 0 has the legs splayed 17° and no other rotation
    let raw = bvh::load(
        &p,
        bvh::BvhOptions {
            drop_first_frame: Some(false),
            ..Default::default()
        },
    )
    .unwrap();
    assert_eq!(raw.num_frames(), 2752);
    let up_leg = raw.skeleton().index("LeftUpLeg").unwrap();
    assert!((raw.frame_rotations(0)[up_leg].angle().to_degrees() - 17.0).abs() < 1e-9);
    assert!(raw.frame_rotations(0)[0].angle() < 1e-12);
}

/// (cgspeed BVH joint, ASF joint) pairs: the same points of subject 01. The first 12 are the legs
/// and the spine up to the thorax; for the rest (neck, head, arms) the cgspeed conversion attaches
/// the neck and clavicles at the thorax's start where the ASF attaches them at its end, so those
/// joints differ by exactly the thorax bone vector.
const LOWER_BODY: usize = 12;
const BVH_TO_ASF: [(&str, &str); 18] = [
    ("Hips", "root"),
    ("LeftUpLeg", "lfemur"),
    ("LeftLeg", "ltibia"),
    ("LeftFoot", "lfoot"),
    ("LeftToeBase", "ltoes"),
    ("LeftToeBase_End", "ltoes_End"),
    ("RightUpLeg", "rfemur"),
    ("RightLeg", "rtibia"),
    ("RightFoot", "rfoot"),
    ("RightToeBase", "rtoes"),
    ("LowerBack", "lowerback"),
    ("Spine1", "thorax"),
    ("Neck", "lowerneck"),
    ("Head", "head"),
    ("LeftArm", "lhumerus"),
    ("LeftForeArm", "lradius"),
    ("RightArm", "rhumerus"),
    ("RightHand", "rwrist"),
];

#[test]
fn asf_amc_and_bvh_of_01_01_agree_on_bones_and_pose() {
    let (Some(a), Some(c), Some(b)) = (
        shared("cmu/01.asf"),
        shared("cmu/01_01.amc"),
        shared("cmu/01_01_cgspeed.bvh"),
    ) else {
        return;
    };
    let amc = asf::load(&a, &c, asf::AmcOptions::default()).unwrap();
    let bvh = mocap::load(&b).unwrap();
    assert_eq!(amc.num_frames(), 2751);
    assert!((amc.duration() - 2750.0 / 120.0).abs() < 1e-12);
    // README: lfemur length 7.1578 units = 0.404 m; the BVH's LeftLeg offset is the same bone
    assert!((bone(&amc, "ltibia") - 7.1578 * bvh::CMU_UNIT_M).abs() < 1e-6);
    for (bj, aj) in [
        ("LeftLeg", "ltibia"),
        ("LeftFoot", "lfoot"),
        ("RightLeg", "rtibia"),
        ("RightFoot", "rfoot"),
    ] {
        let (lb, la) = (bone(&bvh, bj), bone(&amc, aj));
        assert!(
            (lb - la).abs() < 1e-5 * bvh::CMU_UNIT_M * 10.0,
            "{bj}: {lb} vs {aj}: {la}"
        );
    }
    let (bp, ap) = (bvh.frame_positions(), amc.frame_positions());
    let (nb, na) = (bvh.num_joints(), amc.num_joints());
    let pairs: Vec<(usize, usize)> = BVH_TO_ASF
        .iter()
        .map(|(b, a)| {
            (
                bvh.skeleton().index(b).unwrap(),
                amc.skeleton().index(a).unwrap(),
            )
        })
        .collect();
    let (thorax, lowerneck) = (
        amc.skeleton().index("thorax").unwrap(),
        amc.skeleton().index("lowerneck").unwrap(),
    );
    let (mut worst, mut worst_upper): (f64, f64) = (0.0, 0.0);
    for k in 0..amc.num_frames() {
        let thorax_vec = ap[k * na + lowerneck] - ap[k * na + thorax];
        for (i, &(jb, ja)) in pairs.iter().enumerate() {
            let d = ap[k * na + ja] - bp[k * nb + jb];
            if i < LOWER_BODY {
                worst = worst.max(d.norm());
            } else {
                worst_upper = worst_upper.max((d - thorax_vec).norm());
            }
        }
    }
    eprintln!("01_01 ASF/AMC vs cgspeed BVH, all 2751 frames: legs/spine worst {worst:.2e} m, upper body (less the thorax vector) {worst_upper:.2e} m");
    // the BVH stores offsets to 5 decimals of a CMU unit (0.6 µm) and angles to 4-6 digits
    assert!(worst < 1e-4 && worst_upper < 1e-4, "{worst} {worst_upper}");
}

#[test]
fn deepmimic_clips_match_the_readme() {
    // (file, frames, frame time, length, root height min, max, net travel forward)
    let facts = [
        (
            "deepmimic/humanoid3d_walk.txt",
            39,
            0.033332,
            1.267,
            0.847,
            0.874,
            1.24,
        ),
        (
            "deepmimic/humanoid3d_punch.txt",
            65,
            0.033333,
            2.133,
            0.696,
            0.814,
            1.25,
        ),
        (
            "deepmimic/humanoid3d_dance_a.txt",
            98,
            0.016666,
            1.617,
            0.748,
            0.941,
            0.20,
        ),
        (
            "deepmimic/humanoid3d_kick.txt",
            47,
            0.033333,
            1.533,
            0.753,
            0.943,
            0.98,
        ),
        (
            "deepmimic/humanoid3d_run.txt",
            25,
            0.033332,
            0.800,
            0.769,
            0.890,
            2.85,
        ),
    ];
    for (file, frames, dt, len, lo, hi, fwd) in facts {
        let Some(p) = shared(file) else { return };
        let m = mocap::load(&p).unwrap();
        assert_eq!(m.num_frames(), frames, "{file}");
        assert!((m.frame_time() - dt).abs() < 1e-6, "{file}");
        assert!(
            (m.duration() - len).abs() < 1e-3,
            "{file}: {}",
            m.duration()
        );
        let (h0, h1) = root_height_range(&m);
        assert!(
            (h0 - lo).abs() < 1e-3 && (h1 - hi).abs() < 1e-3,
            "{file}: {h0}..{h1}"
        );
        let r = m.root_positions();
        assert!((r[r.len() - 1].x - r[0].x - fwd).abs() < 0.01, "{file}");
        // every stored rotation is unit, including kick's and punch's non-unit inputs
        assert!(m.rotations().iter().all(|q| (q.norm() - 1.0).abs() < 1e-12));
        // README: thigh 1.686 → 0.42 m, shin 1.639 → 0.41 m at the 0.25 scale
        assert!(
            (bone(&m, "left_knee") - 0.4215).abs() < 1e-3
                && (bone(&m, "left_ankle") - 0.4099).abs() < 1e-3
        );
    }
}

/// Largest horizontal step of a touching marker between two frames in which it touches (m).
fn worst_slide(m: &Motion, c: &mocap::Contacts) -> f64 {
    worst_slide_at(m, c, false).0
}

/// `face_only`: count only steps between two frames of face contact (a planted, flat foot).
fn worst_slide_at(m: &Motion, c: &mocap::Contacts, face_only: bool) -> (f64, usize, usize, usize) {
    let pos = m.frame_positions();
    let nj = m.num_joints();
    let nfeet = c.num_feet();
    let mut worst = (0.0, 0, 0, 0);
    for k in 1..m.num_frames() {
        for (f, foot) in c.feet.iter().enumerate() {
            let markers = [Some(foot.heel), foot.ball, Some(foot.toe)];
            for (r, j) in markers.iter().enumerate() {
                let Some(j) = j else { continue };
                let flat =
                    c.state(k, f) == ContactState::Face && c.state(k - 1, f) == ContactState::Face;
                if c.touching[k * nfeet + f][r]
                    && c.touching[(k - 1) * nfeet + f][r]
                    && (flat || !face_only)
                {
                    let d = pos[k * nj + j] - pos[(k - 1) * nj + j];
                    if d.xy().norm() > worst.0 {
                        worst = (d.xy().norm(), k, f, r);
                    }
                }
            }
        }
    }
    worst
}

#[test]
fn standing_clip_has_both_feet_flat_and_a_walk_alternates() {
    let Some(p) = shared("cmu/02_05_iclone.bvh") else {
        return;
    };
    let m = mocap::load(&p).unwrap();
    let c = m.contacts(&ContactOptions::default()).unwrap();
    assert_eq!(c.num_feet(), 2);
    let face = |f: usize| {
        (0..m.num_frames())
            .filter(|&k| c.state(k, f) == ContactState::Face)
            .count() as f64
            / m.num_frames() as f64
    };
    eprintln!(
        "02_05 face fraction: left {:.3}, right {:.3}, floor {:.3} m",
        face(0),
        face(1),
        c.floor_height
    );
    assert!(face(0) > 0.9 && face(1) > 0.9);
    // README: the lowest toes sit 9–10 cm above y = 0
    assert!(
        c.floor_height > 0.08 && c.floor_height < 0.11,
        "floor {}",
        c.floor_height
    );

    let Some(p) = shared("cmu/07_02_iclone.bvh") else {
        return;
    };
    let w = mocap::load(&p).unwrap();
    let c = w.contacts(&ContactOptions::default()).unwrap();
    for f in 0..2 {
        let swing = (0..w.num_frames())
            .filter(|&k| c.state(k, f) == ContactState::None)
            .count() as f64
            / w.num_frames() as f64;
        eprintln!("07_02 foot {f}: swing fraction {swing:.3}");
        // normal gait: each foot swings about 40 % of the cycle
        assert!(swing > 0.2 && swing < 0.6, "foot {f} swing {swing}");
    }
    let flight = (0..w.num_frames())
        .filter(|&k| c.state(k, 0) == ContactState::None && c.state(k, 1) == ContactState::None)
        .count();
    assert!(
        flight as f64 / (w.num_frames() as f64) < 0.1,
        "a walk has (almost) no flight phase: {flight} frames"
    );
}

#[test]
fn corrected_planted_feet_do_not_slide_or_sink() {
    // (05_12, the dance, is not held yet: 4.9 mm before and after, see the mocap report)
    for file in ["cmu/07_02_iclone.bvh", "deepmimic/humanoid3d_walk.txt"] {
        let Some(p) = shared(file) else { return };
        let m = mocap::load(&p).unwrap();
        let c = m.contacts(&ContactOptions::default()).unwrap();
        let fixed = m.correct_feet(&c, &CorrectionOptions::default()).unwrap();
        let (before, after) = (worst_slide(&m, &c), worst_slide(&fixed, &c));
        let at = worst_slide_at(&fixed, &c, false);
        let (face_before, face_after) = (
            worst_slide_at(&m, &c, true).0,
            worst_slide_at(&fixed, &c, true).0,
        );
        eprintln!(
            "{file}: flat (face-contact) feet: {:.2} mm -> {:.3} mm",
            face_before * 1e3,
            face_after * 1e3
        );
        assert!(
            face_after < 1e-3,
            "{file}: flat-foot slide {face_after} m after correction"
        );
        eprintln!(
            "worst at frame {} foot {} marker {}: touching {:?} {:?}",
            at.1,
            at.2,
            at.3,
            c.touching[(at.1 - 1) * 2 + at.2],
            c.touching[at.1 * 2 + at.2]
        );
        eprintln!(
            "{file}: worst planted-marker slide per frame {:.2} mm -> {:.3} mm",
            before * 1e3,
            after * 1e3
        );
        // rolling contacts (heel strike, toe-off) at full leg extension are held less tightly
        assert!(after < 2.5e-3, "{file}: slide {after} m after correction");
        assert!(after < before);
        // no marker below its planted height
        let pos = fixed.frame_positions();
        let nj = fixed.num_joints();
        for k in 0..fixed.num_frames() {
            for (f, foot) in c.feet.iter().enumerate() {
                for (r, j) in [(0, Some(foot.heel)), (1, foot.ball), (2, Some(foot.toe))] {
                    let Some(j) = j else { continue };
                    let floor = c.floor.height_at(&pos[k * nj + j]) + c.planted_height[f][r];
                    assert!(
                        pos[k * nj + j].z > floor - 1e-6,
                        "{file} frame {k}: marker sinks"
                    );
                }
            }
        }
        // only the legs' hip, knee, ankle and toe-joint rotations change
        let legs: Vec<usize> = c
            .feet
            .iter()
            .flat_map(|f| [Some(f.hip), Some(f.knee), Some(f.ankle), f.ball])
            .flatten()
            .collect();
        let nj = m.num_joints();
        for (i, (a, b)) in m.rotations().iter().zip(fixed.rotations()).enumerate() {
            assert!(
                legs.contains(&(i % nj)) || a == b,
                "{file}: joint {i} changed"
            );
        }
    }
}

/// The same CMU trial in two formats (ASF/AMC and cgspeed BVH, whose frame k + 1 is AMC frame k)
/// retargets to the same joint angles: a check of the joint map's names and of the conventions.
#[test]
fn asf_amc_and_bvh_of_01_01_retarget_to_the_same_robot_motion() {
    let (Some(a), Some(c), Some(b)) = (
        shared("cmu/01.asf"),
        shared("cmu/01_01.amc"),
        shared("cmu/01_01_cgspeed.bvh"),
    ) else {
        return;
    };
    let dt = 1.0 / 120.0;
    // 3 s of jumps; the BVH's T-pose frame 0 dropped.
    let amc = asf::load(&a, &c, asf::AmcOptions::default())
        .unwrap()
        .subclip(0.0, 3.0)
        .unwrap();
    let bvh = mocap::load(&b).unwrap().subclip(dt, 3.0 + dt).unwrap();
    let robot = env_core::model::humanoid::humanoid(env_core::model::humanoid::Feet::Flat);
    let map = mocap::JointMap::geta();
    let options = mocap::RetargetOptions::default();
    let ra = mocap::retarget(&amc, &robot, &map, &options).unwrap();
    let rb = mocap::retarget(&bvh, &robot, &map, &options).unwrap();
    assert_eq!(ra.num_frames(), rb.num_frames());
    let (mut sum, mut n) = (0.0, 0);
    for k in 0..ra.num_frames() {
        let (qa, _, _) = ra.frame(k);
        let (qb, _, _) = rb.frame(k);
        for j in 7..robot.nq {
            sum += (qa[j] - qb[j]).powi(2);
            n += 1;
        }
    }
    let rms = (sum / n as f64).sqrt();
    eprintln!("01_01 ASF/AMC vs BVH retargeted: joint-angle RMS difference {rms} rad");
    assert!(rms < 0.03, "joint angles differ by {rms} rad RMS");
}
