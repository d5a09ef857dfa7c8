//! Behaviour every simplified-model env must show: determinism, clear errors, divergence handling.

use env_core::env::{ConfigValue, Env, EnvError};
use env_core::envs::{make, ENV_IDS};

fn kw(pairs: &[(&str, ConfigValue)]) -> Vec<(String, ConfigValue)> {
    pairs
        .iter()
        .map(|(k, v)| (k.to_string(), v.clone()))
        .collect()
}

fn rollout(env: &mut dyn Env, seed: u64, steps: usize) -> Vec<f32> {
    env.reset(Some(seed)).unwrap();
    let n = env.spec().obs_dim();
    let dim = env.spec().action_dim;
    let mut obs = vec![0.0; n];
    let mut trace = Vec::new();
    for k in 0..steps {
        let a: Vec<f64> = (0..dim)
            .map(|i| 0.01 * ((k + i) as f64 * 0.37).sin())
            .collect();
        let out = env.step(&a).unwrap();
        env.observe(&mut obs);
        trace.extend_from_slice(&obs);
        if out.terminated || out.truncated {
            break;
        }
    }
    trace
}

fn variants() -> Vec<(&'static str, Vec<(String, ConfigValue)>)> {
    vec![
        (
            ENV_IDS[0],
            kw(&[
                ("feet", ConfigValue::Str("flat".into())),
                ("obs_noise", ConfigValue::Float(0.01)),
            ]),
        ),
        (
            ENV_IDS[0],
            kw(&[
                ("feet", ConfigValue::Str("geta".into())),
                ("observe", ConfigValue::Str("measured".into())),
            ]),
        ),
        (ENV_IDS[1], kw(&[("obs_noise", ConfigValue::Float(0.01))])),
    ]
}

#[test]
fn same_seed_gives_bit_identical_rollouts() {
    for (id, kwargs) in variants() {
        let mut a = make(id, &kwargs).unwrap();
        let mut b = make(id, &kwargs).unwrap();
        let ta = rollout(a.as_mut(), 3, 300);
        assert_eq!(ta, rollout(b.as_mut(), 3, 300), "{id}");
        // A second reset with the same seed repeats the episode; another seed differs.
        assert_eq!(ta, rollout(a.as_mut(), 3, 300), "{id}");
        assert_ne!(ta, rollout(a.as_mut(), 4, 300), "{id}");
    }
}

#[test]
fn bad_kwargs_name_the_parameter() {
    let cases: Vec<(&str, &str, ConfigValue, &str)> = vec![
        (ENV_IDS[0], "feet", ConfigValue::Str("spiky".into()), "feet"),
        (ENV_IDS[0], "radius", ConfigValue::Float(-0.5), "radius"),
        (ENV_IDS[0], "m2", ConfigValue::Float(0.0), "m2"),
        (ENV_IDS[0], "I0", ConfigValue::Float(f64::NAN), "I0"),
        (ENV_IDS[0], "dt", ConfigValue::Str("fast".into()), "dt"),
        (ENV_IDS[0], "substeps", ConfigValue::Int(0), "substeps"),
        (
            ENV_IDS[0],
            "observe",
            ConfigValue::Str("everything".into()),
            "observe",
        ),
        (ENV_IDS[1], "m_p", ConfigValue::Float(-1.0), "m_p"),
        (
            ENV_IDS[1],
            "feet",
            ConfigValue::Str("flat".into()),
            "known:",
        ),
    ];
    for (id, key, value, needle) in cases {
        let err = make(id, &kw(&[(key, value)])).err().expect("must fail");
        assert!(err.to_string().contains(needle), "{id} {key}: {err}");
    }
    let err = make(ENV_IDS[0], &kw(&[("wheels", ConfigValue::Int(3))]))
        .err()
        .unwrap();
    assert!(matches!(err, EnvError::UnknownKwarg { .. }) && err.to_string().contains("feet"));
}

#[test]
fn stepping_needs_a_reset_and_valid_actions() {
    for (id, kwargs) in variants() {
        let mut env = make(id, &kwargs).unwrap();
        let dim = env.spec().action_dim;
        assert!(matches!(
            env.step(&vec![0.0; dim]),
            Err(EnvError::NeedsReset { .. })
        ));
        env.reset(Some(0)).unwrap();
        assert!(matches!(
            env.step(&vec![0.0; dim + 1]),
            Err(EnvError::ActionShape { .. })
        ));
        let mut nan = vec![0.0; dim];
        nan[dim - 1] = f64::NAN;
        assert!(matches!(
            env.step(&nan),
            Err(EnvError::InvalidAction { .. })
        ));
        // A rejected action leaves the env usable.
        assert!(env.step(&vec![0.0; dim]).is_ok());
    }
}

#[test]
fn a_diverging_simulation_truncates_and_keeps_a_finite_state() {
    // A 0.2 s RK4 step cannot resolve the 79.9 rad/s foot mode: the integration blows up.
    let wide = ConfigValue::Float(1e9);
    let mut env = make(
        ENV_IDS[0],
        &kw(&[
            ("dt", ConfigValue::Float(0.2)),
            ("fall_angle", wide.clone()),
            ("max_leg_travel", wide.clone()),
            ("toe_length", wide.clone()),
            ("heel_length", wide),
        ]),
    )
    .unwrap();
    env.reset(Some(1)).unwrap();
    let keys = env.spec().info_keys.clone();
    let diverged = keys.iter().position(|k| *k == "diverged").unwrap();
    let mut info = vec![0.0; keys.len()];
    let mut obs = vec![0.0; env.spec().obs_dim()];
    for _ in 0..1000 {
        let out = env.step(&[1.0, -1.0]).unwrap();
        if out.truncated {
            env.info(&mut info);
            assert_eq!(info[diverged], 1.0);
            env.observe(&mut obs);
            assert!(obs.iter().all(|v| v.is_finite()));
            assert!(matches!(
                env.step(&[0.0, 0.0]),
                Err(EnvError::NeedsReset { .. })
            ));
            return;
        }
        if out.terminated {
            // Contact loss may end the episode first; restart until the integration diverges.
            env.reset(None).unwrap();
        }
    }
    panic!("the simulation never diverged");
}
