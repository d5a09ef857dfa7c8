//! The tracker as a `geta/MocapTrack-v0` policy: it decodes the observation into the true state
//! and reference time, and it tracks the start of a shipped clip without falling.

use baselines::tracking::policy::TrackerPolicy;
use baselines::tracking::TrackerConfig;
use env_core::env::{ConfigValue, Env};
use env_core::envs::MocapTrack;

fn kwargs(clip: &str) -> Vec<(String, ConfigValue)> {
    vec![
        ("clip".into(), ConfigValue::Str(clip.into())),
        ("start".into(), ConfigValue::Str("beginning".into())),
    ]
}

#[test]
fn actions_from_observations_equal_actions_from_the_true_state() {
    let mut env = MocapTrack::from_kwargs(&kwargs("cmu_02_05")).unwrap();
    let mut policy =
        TrackerPolicy::for_env(&kwargs("cmu_02_05"), 1, TrackerConfig::default()).unwrap();
    env.reset(Some(3)).unwrap();
    let mut obs = vec![0.0f32; env.spec().obs_dim()];
    let mut action = vec![0.0f32; 25];
    let mut tau = vec![0.0; 25];
    for _ in 0..20 {
        env.observe(&mut obs);
        policy.act(&obs, &mut action).unwrap();
        let (q, v) = env.robot_state();
        let (q, v) = (q.to_vec(), v.to_vec());
        policy
            .torques(0, &q, &v, env.reference_time(), &mut tau)
            .unwrap();
        let limits = env.ground().humanoid.torque_limits().to_vec();
        for j in 0..25 {
            let want = (tau[j] / limits[j]).clamp(-1.0, 1.0);
            assert!(
                (f64::from(action[j]) - want).abs() < 1e-3,
                "joint {j}: {} vs {want}",
                action[j]
            );
        }
        let a: Vec<f64> = action.iter().map(|x| f64::from(*x)).collect();
        env.step(&a).unwrap();
    }
}

#[test]
fn the_policy_tracks_the_start_of_a_clip() {
    let mut env = MocapTrack::from_kwargs(&kwargs("cmu_02_05")).unwrap();
    let mut policy =
        TrackerPolicy::for_env(&kwargs("cmu_02_05"), 1, TrackerConfig::default()).unwrap();
    env.reset(Some(0)).unwrap();
    let mut obs = vec![0.0f32; env.spec().obs_dim()];
    let mut action = vec![0.0f32; 25];
    let mut worst = 0.0f64;
    for _ in 0..250 {
        env.observe(&mut obs);
        policy.act(&obs, &mut action).unwrap();
        let a: Vec<f64> = action.iter().map(|x| f64::from(*x)).collect();
        let out = env.step(&a).unwrap();
        assert!(
            !out.terminated,
            "fell or lost the pose at t = {}",
            env.reference_time()
        );
        worst = worst.max((env.errors().pose_sq / 25.0).sqrt());
    }
    eprintln!("0.5 s of cmu_02_05: worst RMS joint error {worst:.3} rad");
    assert!(worst < 0.15, "{worst}");
}

#[test]
fn the_policy_needs_torque_control_and_the_state() {
    let mut kw = kwargs("cmu_02_05");
    kw.push(("control".into(), ConfigValue::Str("position".into())));
    let e = TrackerPolicy::for_env(&kw, 1, TrackerConfig::default())
        .err()
        .unwrap();
    assert!(e.to_string().contains("control"), "{e}");
    let e = TrackerPolicy::for_env(&kwargs("cmu_02_05"), 0, TrackerConfig::default())
        .err()
        .unwrap();
    assert!(e.to_string().contains("num_envs"), "{e}");
}
