//! The shipped clips (`env-core/assets/mocap/`) against the data set they were made from.
//!
//! The CMU iClone clips are shipped trimmed: only the body joints in [`ICLONE_KEEP`] (and their
//! ancestors) are kept — the dropped ones are leaves (face, fingers, twist and share bones) that no
//! kept joint depends on — and values are rounded to 4 decimals. `regenerate_shipped_clips`
//! (ignored) rewrites them from `../shared`; the other tests check that they still match.

use std::path::PathBuf;

use env_core::mocap::{bvh, clips, deepmimic};

/// Where the source data set lives (outside the repo; tests skip when it is absent).
fn shared() -> Option<PathBuf> {
    let p = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../shared/data/mocap");
    p.is_dir().then_some(p)
}

const ICLONE_KEEP: [&str; 16] = [
    "CC_Base_L_MidToe1",
    "CC_Base_R_MidToe1",
    "CC_Base_L_Mid1",
    "CC_Base_R_Mid1",
    "CC_Base_Head",
    "CC_Base_L_Foot",
    "CC_Base_R_Foot",
    "CC_Base_L_ToeBase",
    "CC_Base_R_ToeBase",
    "CC_Base_L_Hand",
    "CC_Base_R_Hand",
    "CC_Base_Spine02",
    "CC_Base_L_Clavicle",
    "CC_Base_R_Clavicle",
    "CC_Base_Pelvis",
    "CC_Base_Hip",
];

/// (shipped file, source file) pairs of the trimmed CMU clips.
const TRIMMED: [(&str, &str); 3] = [
    ("cmu/02_05.bvh", "cmu/02_05_iclone.bvh"),
    ("cmu/05_12.bvh", "cmu/05_12_iclone.bvh"),
    ("cmu/07_02.bvh", "cmu/07_02_iclone.bvh"),
];

fn assets() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("assets/mocap")
}

#[test]
#[ignore = "rewrites env-core/assets/mocap from ../shared"]
fn regenerate_shipped_clips() {
    let src = shared().expect("../shared/data/mocap is needed to regenerate the clips");
    for (dst, from) in TRIMMED {
        let text = std::fs::read_to_string(src.join(from)).unwrap();
        let out = bvh::trim(from, &text, &ICLONE_KEEP, 0, 4).unwrap();
        std::fs::write(assets().join(dst), out).unwrap();
    }
}

#[test]
fn trimmed_clips_reproduce_the_originals() {
    let Some(src) = shared() else {
        eprintln!("skipped: ../shared/data/mocap not found");
        return;
    };
    for (name, (_, from)) in ["cmu_02_05", "cmu_05_12", "cmu_07_02"].iter().zip(TRIMMED) {
        let shipped = clips::load(name).unwrap();
        let original = bvh::load(&src.join(from), bvh::BvhOptions::default()).unwrap();
        assert_eq!(shipped.num_frames(), original.num_frames());
        assert_eq!(shipped.frame_time(), original.frame_time());
        let (ps, po) = (shipped.frame_positions(), original.frame_positions());
        let (ns, no) = (shipped.num_joints(), original.num_joints());
        let map: Vec<(usize, usize)> = shipped
            .skeleton()
            .names()
            .enumerate()
            .map(|(i, n)| (i, original.skeleton().index(n).unwrap()))
            .collect();
        let mut worst: f64 = 0.0;
        for k in 0..shipped.num_frames() {
            for &(i, j) in &map {
                worst = worst.max((ps[k * ns + i] - po[k * no + j]).norm());
            }
        }
        eprintln!("{name}: {ns} of {no} joints kept, worst position difference {worst:.2e} m");
        assert!(worst < 1e-5, "{name}: {worst}");
        assert_eq!(shipped.feet().len(), 2, "{name} keeps both feet's markers");
    }
}

#[test]
fn deepmimic_clips_are_byte_copies() {
    let Some(src) = shared() else { return };
    for clip in ["walk", "punch", "run", "kick", "dance_a"] {
        let file = format!("deepmimic/humanoid3d_{clip}.txt");
        assert_eq!(
            std::fs::read(assets().join(&file)).unwrap(),
            std::fs::read(src.join(&file)).unwrap(),
            "{file}"
        );
    }
    let urdf = std::fs::read_to_string(src.join("../models/deepmimic_humanoid.urdf")).unwrap();
    assert_eq!(deepmimic::HUMANOID_URDF, urdf);
}

#[test]
fn every_shipped_clip_loads_and_the_total_stays_small() {
    let mut bytes = 0;
    for c in &clips::CLIPS {
        let m = clips::load(c.name).unwrap();
        assert!(m.num_frames() > 10 && m.feet().len() == 2, "{}", c.name);
        bytes += std::fs::metadata(assets().join(match c.name {
            n if n.starts_with("cmu_") => format!("cmu/{}.bvh", &n[4..]),
            n => format!("deepmimic/humanoid3d_{}.txt", &n[10..]),
        }))
        .unwrap()
        .len();
    }
    eprintln!("shipped clips: {bytes} bytes");
    assert!(bytes < 3_000_000);
    assert!(clips::load("nope")
        .unwrap_err()
        .to_string()
        .contains("cmu_02_05"));
}
