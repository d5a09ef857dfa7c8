use super::*;
use crate::env::ConfigValue;

fn kw(pairs: &[(&str, ConfigValue)]) -> Vec<(String, ConfigValue)> {
    pairs
        .iter()
        .map(|(k, v)| (k.to_string(), v.clone()))
        .collect()
}

fn env(pairs: &[(&str, ConfigValue)]) -> MocapTrack {
    MocapTrack::from_kwargs(&kw(pairs)).expect("env")
}

#[test]
fn a_reset_puts_the_robot_in_the_reference_state() {
    for start in ["beginning", "random"] {
        let mut e = env(&[
            ("clip", ConfigValue::Str("deepmimic_walk".into())),
            ("start", ConfigValue::Str(start.into())),
        ]);
        e.reset(Some(3)).unwrap();
        let t = e.reference_time();
        if start == "beginning" {
            assert_eq!(t, 0.0);
        }
        let (q_ref, v_ref, _) = e.reference().sample(t);
        let (q, v) = e.robot_state();
        for i in (0..3).chain(BASE_NQ..q.len()) {
            assert!((q[i] - q_ref[i]).abs() < 1e-9, "{start}: q[{i}]");
        }
        for i in 0..v.len() {
            assert!((v[i] - v_ref[i]).abs() < 1e-8, "{start}: v[{i}]");
        }
        assert!(e.errors().mean_position < 1e-9);
        // Zero errors: every reward term is at its weight, summing to 1.
        let mut info = vec![0.0; INFO_KEYS.len()];
        let out = e.step(&vec![0.0; e.spec().action_dim]).unwrap();
        e.info(&mut info);
        assert!(out.reward > 0.5 && out.reward <= 1.0, "{}", out.reward);
    }
}

#[test]
fn random_starts_cover_the_clip_and_the_clip_end_truncates() {
    let mut e = env(&[
        ("clip", ConfigValue::Str("deepmimic_punch".into())),
        ("end_on_fall", ConfigValue::Bool(false)),
        ("max_pose_error", ConfigValue::Float(1e6)),
    ]);
    let d = e.reference().duration();
    let starts: Vec<f64> = (0..20)
        .map(|s| {
            e.reset(Some(s)).unwrap();
            e.reference_time()
        })
        .collect();
    assert!(starts.iter().all(|&t| (0.0..d).contains(&t)));
    assert!(starts.iter().cloned().fold(0.0, f64::max) > 0.5 * d);
    // From the last start, the episode runs to the clip's end and is truncated there.
    let n = e.spec().action_dim;
    let mut steps = 0;
    loop {
        let out = e.step(&vec![0.0; n]).unwrap();
        steps += 1;
        if out.truncated || out.terminated {
            assert!(out.truncated && !out.terminated);
            assert!(e.reference_time() >= d - 1e-9);
            break;
        }
        assert!(steps < 5000);
    }
    assert!(
        e.step(&vec![0.0; n]).is_err(),
        "stepping after the end needs a reset"
    );
}

#[test]
fn without_torques_the_robot_falls_and_the_episode_terminates() {
    let mut e = env(&[
        ("clip", ConfigValue::Str("cmu_02_05".into())),
        ("start", ConfigValue::Str("beginning".into())),
    ]);
    e.reset(Some(0)).unwrap();
    let n = e.spec().action_dim;
    let mut info = vec![0.0; INFO_KEYS.len()];
    let mut ended = None;
    for k in 0..1500 {
        let out = e.step(&vec![0.0; n]).unwrap();
        if out.terminated {
            ended = Some(k);
            break;
        }
    }
    let k = ended.expect("a limp robot must fall within 3 s");
    e.info(&mut info);
    let fallen = info[INFO_KEYS.iter().position(|&s| s == "fallen").unwrap()];
    let error = info[INFO_KEYS.iter().position(|&s| s == "pose_error").unwrap()];
    assert!(
        fallen == 1.0 || error > 0.5,
        "step {k}: fallen {fallen}, pose error {error}"
    );
}

/// Regression: rapier stopped only the revolute joints, and the SOCP tracker took cmu_05_12's left
/// ankle yaw to 2.1 rad against its ±0.4 rad range. A spherical ankle driven by its full yaw torque
/// now rests on its stop, and the stop's soft overshoot shows in `info["limit_violation"]`.
#[test]
fn an_ankle_driven_into_its_stop_rests_there_and_reports_the_overshoot() {
    let mut e = env(&[
        ("clip", ConfigValue::Str("cmu_02_05".into())),
        ("start", ConfigValue::Str("beginning".into())),
    ]);
    e.reset(Some(0)).unwrap();
    let key = INFO_KEYS
        .iter()
        .position(|&s| s == "limit_violation")
        .unwrap();
    let mut info = vec![0.0; INFO_KEYS.len()];
    e.info(&mut info);
    assert!(
        info[key] < 1e-6,
        "the clip's first frame is inside the ranges: {}",
        info[key]
    );
    let yaw = e
        .robot()
        .joints
        .iter()
        .position(|j| j.name == "l_ankle_yaw")
        .unwrap();
    let (lo, hi) = {
        let l = e.robot().joints[yaw].limits;
        (l.lower, l.upper)
    };
    let mut action = vec![0.0; e.spec().action_dim];
    action[yaw] = 1.0;
    for _ in 0..100 {
        e.step(&action).unwrap();
    }
    e.info(&mut info);
    let (q, _) = e.robot_state();
    let angle = q[crate::model::BASE_NQ + yaw];
    let past = (angle - hi).max(lo - angle);
    assert!(
        (0.0..0.01).contains(&past),
        "full yaw torque for 0.2 s left the ankle at {angle}, its stop at {hi}"
    );
    assert!(info[key] >= past - 1e-12, "{} < {past}", info[key]);
    assert!(info[key] < 0.02, "joints past their stops by {}", info[key]);
}

#[test]
fn the_observation_holds_state_phase_and_future_frames() {
    let mut e = env(&[
        ("clip", ConfigValue::Str("deepmimic_walk".into())),
        ("start", ConfigValue::Str("beginning".into())),
        ("future_frames", ConfigValue::Int(3)),
    ]);
    let (nq, nv) = (e.robot().nq, e.robot().nv);
    assert_eq!(e.spec().obs_dim(), nq - 2 + nv + 1 + 3 * nq);
    e.reset(Some(0)).unwrap();
    let mut obs = vec![0.0f32; e.spec().obs_dim()];
    e.observe(&mut obs);
    let (q, _) = e.robot_state();
    assert_eq!(obs[0], q[2] as f32);
    let phase = obs[nq - 2 + nv];
    assert_eq!(phase, 0.0);
    let (q_next, _, _) = e.reference().sample(2.0 / 30.0);
    let f = nq - 2 + nv + 1 + nq;
    assert!((obs[f + 2] - q_next[2] as f32).abs() < 1e-6);
    assert!((obs[f + 10] - q_next[10] as f32).abs() < 1e-6);
}

#[test]
fn bad_kwargs_and_clips_name_the_problem() {
    let err = |pairs: &[(&str, ConfigValue)]| match MocapTrack::from_kwargs(&kw(pairs)) {
        Err(e) => e.to_string(),
        Ok(_) => panic!("accepted {pairs:?}"),
    };
    let e = err(&[("clip", ConfigValue::Str("no_such_clip".into()))]);
    assert!(e.contains("clip") && e.contains("cmu_02_05"), "{e}");
    let e = err(&[("start", ConfigValue::Str("middle".into()))]);
    assert!(e.contains("start") && e.contains("\"random\""), "{e}");
    let e = err(&[("robot", ConfigValue::Str("/nonexistent.urdf".into()))]);
    assert!(e.contains("robot"), "{e}");
    // A malformed BVH: the error names the file, the line and the problem.
    let dir = std::env::temp_dir().join(format!("geta_track_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("broken.bvh");
    std::fs::write(
        &path,
        "HIERARCHY\nROOT Hips\n{\n  OFFSET 0 0 0\n  CHANNELS 6 Xposition Yposition Zposition Zrotation Yrotation Xrotation\n  End Site\n  {\n    OFFSET 0 1 0\n  }\n}\nMOTION\nFrames: 1\nFrame Time: 0.01\n0 0 0 0 zero 0\n",
    )
    .unwrap();
    let e = err(&[("clip", ConfigValue::Str(path.display().to_string()))]);
    assert!(e.contains("broken.bvh:14"), "{e}");
    // A clip without the mapped joints: they are listed.
    let path = dir.join("legless.bvh");
    std::fs::write(
        &path,
        "HIERARCHY\nROOT CC_Base_Hip\n{\n  OFFSET 0 0 0\n  CHANNELS 6 Xposition Yposition Zposition Zrotation Yrotation Xrotation\n  JOINT CC_Base_L_Thigh\n  {\n    OFFSET 1 0 0\n    CHANNELS 3 Zrotation Yrotation Xrotation\n    End Site\n    {\n      OFFSET 0 1 0\n    }\n  }\n}\nMOTION\nFrames: 2\nFrame Time: 0.01\n0 0 0 0 0 0 0 0 0\n0 0 0 0 0 0 0 0 0\n",
    )
    .unwrap();
    let e = err(&[("clip", ConfigValue::Str(path.display().to_string()))]);
    std::fs::remove_dir_all(&dir).ok();
    assert!(
        e.contains("lacks joints") && e.contains("l_knee (one of") && !e.contains("l_hip ("),
        "{e}"
    );
}

#[test]
fn envs_of_one_clip_share_one_retarget_and_an_edited_clip_file_is_retargeted_again() {
    let clip = ("clip", ConfigValue::Str("deepmimic_walk".into()));
    let (a, b) = (
        env(std::slice::from_ref(&clip)),
        env(std::slice::from_ref(&clip)),
    );
    assert!(Arc::ptr_eq(&a.reference, &b.reference));
    let raw = env(&[clip, ("balance_reference", ConfigValue::Bool(false))]);
    assert!(!Arc::ptr_eq(&a.reference, &raw.reference));
    // A clip file is keyed by its length and modification time too.
    let dir = std::env::temp_dir().join(format!("geta_clip_cache_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("walk.txt");
    let shipped = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/assets/mocap/deepmimic/humanoid3d_walk.txt"
    );
    std::fs::copy(shipped, &path).unwrap();
    let from_file = || env(&[("clip", ConfigValue::Str(path.display().to_string()))]);
    let (c, d) = (from_file(), from_file());
    assert!(Arc::ptr_eq(&c.reference, &d.reference));
    let text = std::fs::read_to_string(&path).unwrap();
    std::fs::write(&path, format!("{text}\n")).unwrap();
    assert!(!Arc::ptr_eq(&c.reference, &from_file().reference));
    std::fs::remove_dir_all(&dir).unwrap();
}
