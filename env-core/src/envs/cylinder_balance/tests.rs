//! The humanoid world against independent references: our FK and ABA (Featherstone), analytic
//! rolling, conservation of energy, the robot's weight; and the env's contract.

use super::*;
use crate::dynamics::{aba, forward_kinematics, link_pose, Data};
use crate::env::ConfigValue;
use crate::model::BASE_NV;
use crate::sim::rapier::{body_kinetic_energy, CylinderConfig, FloorShape, WorldConfig};

fn kw(pairs: &[(&str, ConfigValue)]) -> Vec<(String, ConfigValue)> {
    pairs
        .iter()
        .map(|(k, v)| (k.to_string(), v.clone()))
        .collect()
}

/// A world without floor contacts or gravity, one substep, for the alignment tests.
fn air_world(dt: f64) -> World {
    World::new(&WorldConfig {
        dt,
        substeps: 1,
        gravity: 0.0,
        cylinder: None,
        ..WorldConfig::default()
    })
    .unwrap()
}

/// A configuration with every joint moved (middle Euler angles included), high in the air.
fn bent_configuration(robot: &Robot) -> Vec<f64> {
    let mut q = robot.neutral();
    q[2] = 5.0;
    let r = nalgebra::UnitQuaternion::from_euler_angles(0.1, -0.2, 0.3);
    q[3..7].copy_from_slice(&[r.i, r.j, r.k, r.w]);
    for (j, joint) in robot.joints.iter().enumerate() {
        let (lo, hi) = (joint.limits.lower, joint.limits.upper);
        // A different fraction of each range, away from the limits.
        let f = 0.2 + 0.6 * ((j * 7) % 11) as f64 / 10.0;
        q[7 + j] = lo + f * (hi - lo);
    }
    q
}

#[test]
fn rapier_links_sit_where_our_kinematics_puts_them_and_read_back_the_joints() {
    for feet in [Feet::Flat, Feet::Geta] {
        let robot = humanoid(feet);
        let q = bent_configuration(&robot);
        let mut world = air_world(1e-3);
        let h = Humanoid::build(&mut world, &robot, &HumanoidConfig::default(), &q).unwrap();
        assert_eq!(h.ndofs(), 31);
        assert_eq!(h.built.bodies.len(), 12);
        let mut data = Data::new(&robot);
        forward_kinematics(&robot, &mut data, &q);
        let mut worst: f64 = 0.0;
        for link in (0..robot.links.len()).filter(|&l| !h.is_merged_link(l)) {
            let ours = link_pose(&robot, &data, link);
            let theirs = h.link_pose(&world, link);
            let t = theirs.translation;
            let dp = (nalgebra::Vector3::new(t.x, t.y, t.z) - ours.translation).norm();
            let rot_err = {
                let a = crate::sim::rapier::se3_to_pose(&ours).rotation;
                (1.0 - a.dot(theirs.rotation).abs()).abs()
            };
            if std::env::var("GETA_DEBUG").is_ok() {
                eprintln!("{}: dp {dp:.2e} drot {rot_err:.2e}", robot.links[link].name);
            }
            worst = worst.max(dp).max(rot_err);
        }
        eprintln!("{feet:?}: worst link pose error {worst:.1e}");
        assert!(worst < 1e-9, "{worst}");

        let (mut qs, mut vs) = (vec![0.0; robot.nq], vec![0.0; robot.nv]);
        h.state(&world, &mut qs, &mut vs);
        let dq = qs[7..]
            .iter()
            .zip(&q[7..])
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        assert!(dq < 1e-9, "joint angles read back to {dq}");
        assert!((qs[2] - 5.0).abs() < 1e-12);

        let rates: Vec<f64> = (0..25).map(|j| 0.3 * ((j % 5) as f64 - 2.0)).collect();
        h.set_joint_rates(&mut world, &rates).unwrap();
        h.state(&world, &mut qs, &mut vs);
        let dv = vs[BASE_NV..]
            .iter()
            .zip(&rates)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        assert!(dv < 1e-9, "joint rates read back to {dv}");
    }
}

/// The robot with each spherical joint's middle links' inertia moved into the child, as rapier
/// simulates it (the middles keep a negligible 1e-9 kg so that the tree stays valid).
fn merged_robot(robot: &Robot, h: &Humanoid) -> Robot {
    let mut r = robot.clone();
    for joint in h.rapier_joints() {
        if let crate::sim::rapier::RapierJoint::Spherical { joints, .. } = *joint {
            let [b1, b2, b3] = joints.map(|j| j + 1);
            let merged = r.bodies[b3]
                .inertia
                .add(&r.bodies[b1].inertia)
                .add(&r.bodies[b2].inertia);
            r.bodies[b3].inertia = merged;
            for b in [b1, b2] {
                r.bodies[b].inertia = crate::model::spatial::Inertia {
                    mass: 1e-9,
                    com: nalgebra::Vector3::zeros(),
                    inertia_com: nalgebra::Matrix3::identity() * 1e-12,
                };
            }
        }
    }
    r
}

/// One rapier step from rest under joint torques against our ABA, from the same state; with
/// `merged`, against the robot whose middle links' inertia is merged as in rapier.
fn alignment_residual(scale_torque: f64, merged: bool, standing: bool) -> (f64, f64, f64) {
    let robot = humanoid(Feet::Flat);
    let mut q = if standing {
        pose::standing_pose(&robot, Feet::Flat, 0.254).unwrap()
    } else {
        bent_configuration(&robot)
    };
    q[2] += 5.0;
    let dt = 1e-4;
    let mut world = air_world(dt);
    let h = Humanoid::build(&mut world, &robot, &HumanoidConfig::default(), &q).unwrap();
    let tau: Vec<f64> = robot
        .joints
        .iter()
        .enumerate()
        .map(|(j, joint)| scale_torque * joint.limits.effort * (((j * 5) % 9) as f64 / 4.0 - 1.0))
        .collect();
    let mut applied = vec![0.0; 25];
    h.apply_torques(&mut world, &tau, &mut applied).unwrap();
    world.step();
    let (mut qs, mut vs) = (vec![0.0; robot.nq], vec![0.0; robot.nv]);
    h.state(&world, &mut qs, &mut vs);
    let robot = if merged {
        merged_robot(&robot, &h)
    } else {
        robot
    };
    let mut data = Data::new(&robot);
    data.gravity = nalgebra::Vector3::zeros();
    let mut gen = vec![0.0; robot.nv];
    gen[BASE_NV..].copy_from_slice(&applied);
    let v0 = vec![0.0; robot.nv];
    let qdd = aba(&robot, &mut data, &q, &v0, &gen).clone();
    let (mut joint_err, mut joint_ref, mut base_err) = (0.0f64, 0.0f64, 0.0f64);
    for i in 0..robot.nv {
        let expected = qdd[i] * dt;
        let err = (vs[i] - expected).abs();
        if std::env::var("GETA_DEBUG").is_ok() {
            let name = if i >= BASE_NV {
                robot.joints[i - BASE_NV].name.as_str()
            } else {
                "base"
            };
            eprintln!("v[{i}] {name}: rapier {:.5e} aba {:.5e}", vs[i], expected);
        }
        if i < BASE_NV {
            base_err = base_err.max(err);
        } else {
            joint_err = joint_err.max(err);
            joint_ref = joint_ref.max(expected.abs());
        }
    }
    (joint_err, joint_ref, base_err)
}

#[test]
fn one_step_under_joint_torques_matches_our_articulated_body_algorithm() {
    let (joint_err, joint_ref, base_err) = alignment_residual(0.05, true, false);
    eprintln!(
        "alignment (merged model): joint rate error {joint_err:.2e} of {joint_ref:.2e} ({:.1e} relative), base {base_err:.2e}",
        joint_err / joint_ref
    );
    // Against the model rapier simulates the mapping is exact up to O(dt) integration terms.
    assert!(joint_err < 1e-3 * joint_ref, "{joint_err} vs {joint_ref}");
    assert!(base_err < 1e-6 * joint_ref);
    // Against the URDF's own tree the difference is the merge itself: the middle links' 2e-5 to
    // 8e-5 kg m² turn with the child. Tiny as they are, the joint-space mass matrix of this
    // configuration has eigenvalues down to 3e-5 (axial turns of the light hands and feet, the
    // near-aligned shoulder axes at roll -1.94 rad), so in those directions they matter.
    let (joint_err, joint_ref, base_err) = alignment_residual(0.05, false, false);
    eprintln!(
        "alignment (URDF tree, bent): joint rate error {joint_err:.2e} of {joint_ref:.2e}, base {base_err:.2e}"
    );
    // In the standing crouch (middle angles 0, arms down) the merge is a small model error.
    let (joint_err, joint_ref, base_err) = alignment_residual(0.05, false, true);
    eprintln!(
        "alignment (URDF tree, standing): joint rate error {joint_err:.2e} of {joint_ref:.2e}, base {base_err:.2e}"
    );
    let (joint_err, joint_ref, _) = alignment_residual(0.05, true, true);
    assert!(joint_err < 1e-3 * joint_ref, "{joint_err} vs {joint_ref}");
}

#[test]
fn the_cylinder_alone_keeps_its_energy_and_rolls_at_the_analytic_speed_at_the_env_step() {
    // The world of each control mode's default substeps and contact softness.
    for control in [Control::Torque, Control::Position] {
        let env = CylinderBalanceConfig {
            control,
            ..CylinderBalanceConfig::default()
        };
        let config = WorldConfig {
            floor: crate::sim::rapier::FloorConfig {
                shape: FloorShape::HalfSpace,
                friction: 1.0,
            },
            ..env.world()
        };
        cylinder_energy_and_rolling_speed(&config);
    }
}

fn cylinder_energy_and_rolling_speed(config: &WorldConfig) {
    let r = 0.254;
    // Free rolling at 1 m/s for 10 s.
    let mut world = World::new(config).unwrap();
    let c = world.cylinder().unwrap().body;
    // The contact settles (penetration ~0.1 mm) before the energy reference is taken.
    for _ in 0..50 {
        world.step();
    }
    {
        let rb = world.physics.bodies.get_mut(c).unwrap();
        rb.set_linvel(Vector::new(1.0, 0.0, 0.0), true);
        rb.set_angvel(Vector::new(0.0, 1.0 / r, 0.0), true);
    }
    for _ in 0..100 {
        world.step();
    }
    let e0 = world.mechanical_energy();
    let ke0 = body_kinetic_energy(&world.physics.bodies[c]);
    for _ in 0..5000 {
        world.step();
    }
    let drift = (world.mechanical_energy() - e0) / ke0;
    eprintln!(
        "cylinder at {} substeps, {:?}: energy drift {drift:.2e} of the kinetic energy in 10 s",
        config.substeps, config.contact_softness
    );
    assert!(drift.abs() < 1e-3, "{drift}");

    // Spun in place at 6 rad/s: friction brings it to v = w0 r I / (I + m r²) = w0 r / 3.
    let mut world = World::new(config).unwrap();
    let w0 = 6.0;
    world
        .physics
        .bodies
        .get_mut(c)
        .unwrap()
        .set_angvel(Vector::new(0.0, w0, 0.0), true);
    for _ in 0..2500 {
        world.step();
    }
    let rb = &world.physics.bodies[c];
    let expected = w0 * r / 3.0;
    let v = rb.linvel().x;
    eprintln!(
        "spun cylinder: {v:.5} m/s vs {expected:.5} analytic, slip {:.1e}",
        v - rb.angvel().y * r
    );
    assert!((v - expected).abs() < 5e-3 * expected, "{v} vs {expected}");
}

/// What the sensors read on average over the last 0.5 s of a PD posture hold.
struct HoldReadings {
    /// Vertical (world) force of both ankle F/T sensors (N).
    support: f64,
    /// IMU specific force in world axes (m/s²).
    specific_force: [f64; 3],
    max_rate: f64,
    tilt: f64,
}

/// Holds the pose `q` with PD servos (explicit P, implicit D) for `seconds`.
fn hold(
    world: &mut World,
    h: &Humanoid,
    q: &[f64],
    seconds: f64,
    feet: [usize; 2],
) -> HoldReadings {
    // Stiffer than the env's servos, so the posture does not sag off the heel.
    let kp: Vec<f64> = h.torque_limits().iter().map(|l| 20.0 * l).collect();
    let kd: Vec<f64> = kp.iter().map(|k| KD_PER_KP * k).collect();
    h.set_joint_damping(world, &kd).unwrap();
    let mut sensors = Sensors::new(feet, 25, &SensorNoise::NONE, 9.81).unwrap();
    let mut rng = Rng::new(0);
    sensors.reset(&mut rng);
    let mut r = SensorReadings::new(25);
    let mut tau = vec![0.0; 25];
    let mut applied = vec![0.0; 25];
    let steps = (seconds / world.dt()).round() as usize;
    let window = (0.5 / world.dt()).round() as usize;
    let mut out = HoldReadings {
        support: 0.0,
        specific_force: [0.0; 3],
        max_rate: 0.0,
        tilt: 0.0,
    };
    for k in 0..steps {
        for j in 0..25 {
            tau[j] = kp[j] * (q[7 + j] - r.joint_angles[j]);
        }
        h.apply_torques(world, &tau, &mut applied).unwrap();
        world.step();
        sensors.read(world, h, &mut rng, &mut r);
        if std::env::var("GETA_DEBUG").is_ok() && k % 500 == 0 {
            let p = h.base_pose(world);
            let o = r.orientation;
            let tilt = (Rotation::from_xyzw(o[0], o[1], o[2], o[3]) * Vector::Z)
                .z
                .acos();
            let fz: Vec<f64> = r.ankle_wrench.iter().map(|w| w[2]).collect();
            eprintln!(
                "t {:.1}: pelvis {:?} tilt {tilt:.4} fz {fz:?}",
                k as f64 * world.dt(),
                p.translation
            );
        }
        if k + window >= steps {
            let w = 1.0 / window as f64;
            out.support += w * feet
                .iter()
                .zip(&r.ankle_wrench)
                .map(|(&link, f)| {
                    (h.link_pose(world, link).rotation * Vector::new(f[0], f[1], f[2])).z
                })
                .sum::<f64>();
            // In world axes (the IMU's orientation, exact without noise): +g at rest whatever
            // the pelvis tilt (the geta hold creeps to ~0.01 rad).
            let o = r.orientation;
            let f = r.specific_force;
            let f = Rotation::from_xyzw(o[0], o[1], o[2], o[3]) * Vector::new(f[0], f[1], f[2]);
            for i in 0..3 {
                out.specific_force[i] += w * f[i];
                out.max_rate = out.max_rate.max(r.angular_velocity[i].abs());
            }
        }
    }
    let o = r.orientation;
    out.tilt = (Rotation::from_xyzw(o[0], o[1], o[2], o[3]) * Vector::Z)
        .z
        .acos();
    out
}

#[test]
fn standing_still_the_ankle_sensors_carry_the_weight_and_the_imu_reads_plus_g() {
    // Flat feet on the floor, and geta feet on a blocked cylinder.
    for feet in [Feet::Flat, Feet::Geta] {
        let robot = humanoid(feet);
        let mut q = pose::standing_pose(&robot, feet, 0.254).unwrap();
        // The PD servos' world (position control's contacts): at rest there. Under torque
        // control's stiffer contacts this stiff hold creeps on the geta teeth (tilt 0.044 rad
        // after 3 s), see the module doc.
        let servo_world = CylinderBalanceConfig {
            control: Control::Position,
            ..CylinderBalanceConfig::default()
        }
        .world();
        let mut world = World::new(&WorldConfig {
            cylinder: (feet == Feet::Geta).then(CylinderConfig::default),
            ..servo_world
        })
        .unwrap();
        if feet == Feet::Flat {
            // Soles on the floor: the flat pose stands 2 r above it.
            q[2] -= 2.0 * 0.254;
        } else {
            let c = world.cylinder().unwrap().body;
            world
                .physics
                .bodies
                .get_mut(c)
                .unwrap()
                .set_body_type(RigidBodyType::Fixed, true);
        }
        let h = Humanoid::build(&mut world, &robot, &HumanoidConfig::default(), &q).unwrap();
        if feet == Feet::Geta {
            CylinderBalance::rest_on_cylinder(&mut world, &h, &q).unwrap();
        }
        let links = [
            robot.link_index("l_foot").unwrap(),
            robot.link_index("r_foot").unwrap(),
        ];
        let secs = std::env::var("GETA_HOLD").map_or(3.0, |s| s.parse().unwrap());
        let r = hold(&mut world, &h, &q, secs, links);
        let weight = robot.total_mass() * 9.81;
        eprintln!(
            "{feet:?}: ankle F/T vertical sum {:.3} N vs weight {weight:.3} N; specific force {:?}, max gyro {:.1e}, tilt {:.1e}",
            r.support, r.specific_force, r.max_rate, r.tilt
        );
        // The contact forces on the feet carry the whole robot, feet included.
        assert!(
            (r.support - weight).abs() < 0.005 * weight,
            "{} vs {weight}",
            r.support
        );
        let f = r.specific_force;
        assert!(
            (f[2] - 9.81).abs() < 0.05 && f[0].abs() < 0.1 && f[1].abs() < 0.1,
            "{f:?}"
        );
        assert!(r.max_rate < 0.05, "{}", r.max_rate);
        assert!(r.tilt < 0.05, "pelvis tilted {} rad", r.tilt);
    }
}

fn hold_action(env: &CylinderBalance) -> Vec<f64> {
    let q0 = env.initial_configuration();
    (0..25)
        .map(|j| (q0[7 + j] - env.mid[j]) / env.half[j])
        .collect()
}

#[test]
fn same_seed_gives_bit_identical_observations() {
    let run = || {
        let mut env = CylinderBalance::from_kwargs(&kw(&[
            ("control", ConfigValue::Str("position".into())),
            ("sensor_noise", ConfigValue::Float(1.0)),
            ("push_time", ConfigValue::Float(0.1)),
            ("observe", ConfigValue::Str("privileged".into())),
        ]))
        .unwrap();
        env.reset(Some(11)).unwrap();
        let a = hold_action(&env);
        let mut obs = vec![0.0f32; env.spec().obs_dim()];
        let mut all = Vec::new();
        for _ in 0..200 {
            let out = env.step(&a).unwrap();
            env.observe(&mut obs);
            all.extend(obs.iter().map(|x| x.to_bits()));
            if out.terminated || out.truncated {
                break;
            }
        }
        all
    };
    let (a, b) = (run(), run());
    assert_eq!(a.len(), 200 * 91);
    assert!(
        a == b,
        "observations differ between two runs with the same seed"
    );
}

#[test]
fn an_absurd_torque_diverges_into_a_truncation() {
    let mut env =
        CylinderBalance::from_kwargs(&kw(&[("torque_limit_scale", ConfigValue::Float(1e9))]))
            .unwrap();
    env.reset(Some(0)).unwrap();
    let a = vec![1.0; 25];
    let mut info = vec![0.0; INFO_KEYS.len()];
    let mut ended = None;
    for k in 0..500 {
        let out = env.step(&a).unwrap();
        if out.terminated || out.truncated {
            ended = Some((k, out));
            break;
        }
    }
    let (k, out) = ended.expect("the episode ends");
    env.info(&mut info);
    eprintln!("absurd torque: ended after {} steps: {out:?}", k + 1);
    assert!(out.truncated && !out.terminated);
    assert_eq!(info[INFO_KEYS.len() - 1], 1.0, "info diverged");
    let mut obs = vec![0.0f32; env.spec().obs_dim()];
    env.observe(&mut obs);
    assert!(
        obs.iter().all(|x| x.is_finite()),
        "the last observation stays finite"
    );
    assert!(env.step(&a).is_err(), "a diverged episode needs a reset");
}

#[test]
fn observation_layout_follows_the_contract() {
    let mut env = CylinderBalance::from_kwargs(&kw(&[
        ("observe", ConfigValue::Str("privileged".into())),
        ("push_force", ConfigValue::Float(0.0)),
    ]))
    .unwrap();
    env.reset(Some(0)).unwrap();
    let mut obs = vec![0.0f32; env.spec().obs_dim()];
    assert_eq!(obs.len(), 91);
    env.observe(&mut obs);
    let q0 = env.initial_configuration().to_vec();
    // Upright pelvis, joints at the initial pose up to the reset noise.
    assert!((obs[3] - 1.0).abs() < 1e-6);
    for j in 0..25 {
        assert!((obs[10 + j] as f64 - q0[7 + j]).abs() < 0.006);
    }
    // Privileged: pelvis position, cylinder centre at (0, 0, r), upright cylinder quaternion.
    assert!((obs[72] as f64 - q0[0]).abs() < 1e-3 && (obs[74] as f64 - q0[2]).abs() < 1e-3);
    assert!((obs[80] as f64 - 0.254).abs() < 1e-4 && (obs[84] - 1.0).abs() < 1e-6);
    assert_eq!(env.robot().joints.len(), 25);
    assert_eq!(env.cylinder_radius(), 0.254);
    assert_eq!(env.feet(), Feet::Flat);
    // One step: the F/T sensors see the feet loaded.
    env.step(&[0.0; 25]).unwrap();
    env.observe(&mut obs);
    let fz = obs[62] + obs[68];
    assert!(fz > 100.0, "feet loaded: {fz}");
}

#[test]
fn without_control_the_robot_falls() {
    let mut env =
        CylinderBalance::from_kwargs(&kw(&[("push_force", ConfigValue::Float(0.0))])).unwrap();
    env.reset(Some(0)).unwrap();
    let a = vec![0.0; 25];
    let mut steps = 0;
    while steps < 10_000 {
        steps += 1;
        let out = env.step(&a).unwrap();
        if out.terminated {
            break;
        }
    }
    eprintln!(
        "zero torque: terminated after {:.3} s",
        steps as f64 * PHYSICS_DT
    );
    assert!(steps < 10_000, "a limp robot must fall");
}

#[test]
fn bad_kwargs_name_the_parameter() {
    let cases: Vec<(&str, ConfigValue, &str)> = vec![
        ("feet", ConfigValue::Str("skis".into()), "feet"),
        (
            "cylinder_radius",
            ConfigValue::Float(-1.0),
            "cylinder_radius",
        ),
        ("cylinder_mass", ConfigValue::Float(0.0), "cylinder_mass"),
        (
            "push_direction",
            ConfigValue::Str("up".into()),
            "push_direction",
        ),
        ("control", ConfigValue::Str("velocity".into()), "control"),
        ("observe", ConfigValue::Str("all".into()), "observe"),
        ("frame_skip", ConfigValue::Int(0), "frame_skip"),
        ("substeps", ConfigValue::Int(0), "substeps"),
        (
            "contact_frequency",
            ConfigValue::Float(-5.0),
            "contact_frequency",
        ),
        (
            "contact_damping_ratio",
            ConfigValue::Float(f64::NAN),
            "contact_damping_ratio",
        ),
        ("sensor_noise", ConfigValue::Float(-0.1), "sensor_noise"),
        ("mass_scale", ConfigValue::Float(f64::NAN), "mass_scale"),
        (
            "torque_limit_scale",
            ConfigValue::Float(0.0),
            "torque_limit_scale",
        ),
        ("settle_time", ConfigValue::Float(-0.1), "settle_time"),
        ("settle_time", ConfigValue::Float(5.0), "settle_time"),
        ("no_such_kwarg", ConfigValue::Float(0.0), "no_such_kwarg"),
    ];
    for (k, v, name) in cases {
        let e = match CylinderBalance::from_kwargs(&kw(&[(k, v)])) {
            Ok(_) => panic!("{k} accepted"),
            Err(e) => e.to_string(),
        };
        assert!(e.contains(name), "{k}: {e}");
    }
    let mut env = CylinderBalance::from_kwargs(&[]).unwrap();
    assert!(env.step(&[0.0; 25]).is_err(), "step before reset");
    env.reset(Some(0)).unwrap();
    assert!(env.step(&[0.0; 3]).is_err());
    assert!(env.step(&[f64::NAN; 25]).is_err());
}

#[test]
#[ignore = "measurement: prints the cost and stability per substeps; run with --release --ignored"]
fn cylinder_balance_measurements() {
    use std::time::Instant;
    for (feet, substeps) in [("flat", 1), ("flat", 2), ("flat", 4), ("geta", 1)] {
        let mut env = CylinderBalance::from_kwargs(&kw(&[
            ("feet", ConfigValue::Str(feet.into())),
            ("control", ConfigValue::Str("position".into())),
            ("substeps", ConfigValue::Int(substeps)),
            ("push_force", ConfigValue::Float(0.0)),
        ]))
        .unwrap();
        env.reset(Some(0)).unwrap();
        let a = hold_action(&env);
        let t0 = Instant::now();
        let mut n = 0;
        for _ in 0..2500 {
            n += 1;
            if env.step(&a).unwrap().terminated {
                break;
            }
        }
        let us = t0.elapsed().as_secs_f64() * 1e6 / n as f64;
        eprintln!(
            "{feet} substeps {substeps}: {us:.1} us/env step; PD hold on the free cylinder lasted {:.2} s",
            n as f64 * PHYSICS_DT
        );
    }
    // Stability: a stiff PD posture hold for 20 s, flat feet on the floor, geta on a blocked cylinder.
    for (feet, substeps) in [(Feet::Flat, 1), (Feet::Geta, 1), (Feet::Flat, 2)] {
        let robot = humanoid(feet);
        let mut q = pose::standing_pose(&robot, feet, 0.254).unwrap();
        let mut world = World::new(&WorldConfig {
            substeps,
            cylinder: (feet == Feet::Geta).then(CylinderConfig::default),
            ..CylinderBalanceConfig::default().world()
        })
        .unwrap();
        if feet == Feet::Flat {
            q[2] -= 2.0 * 0.254;
        } else {
            let c = world.cylinder().unwrap().body;
            let rb = world.physics.bodies.get_mut(c).unwrap();
            rb.set_body_type(RigidBodyType::Fixed, true);
        }
        let h = Humanoid::build(&mut world, &robot, &HumanoidConfig::default(), &q).unwrap();
        let links = [
            robot.link_index("l_foot").unwrap(),
            robot.link_index("r_foot").unwrap(),
        ];
        let r = hold(&mut world, &h, &q, 20.0, links);
        eprintln!(
            "{feet:?} substeps {substeps}: after a 20 s PD hold tilt {:.1e} rad, support {:.2} N of {:.2} N, max gyro {:.1e}",
            r.tilt,
            r.support,
            robot.total_mass() * 9.81,
            r.max_rate
        );
    }
    // Where a step's time goes: torque pairs, rapier (its stages from its counters), sensors.
    let mut env = CylinderBalance::from_kwargs(&kw(&[
        ("control", ConfigValue::Str("position".into())),
        ("push_force", ConfigValue::Float(0.0)),
        ("fall_angle", ConfigValue::Float(4.0)),
        ("fall_height", ConfigValue::Float(10.0)),
        ("foot_off_time", ConfigValue::Float(1e3)),
    ]))
    .unwrap();
    env.reset(Some(0)).unwrap();
    let a = hold_action(&env);
    env.action.copy_from_slice(&a);
    let (mut t_torque, mut t_world, mut t_sense) = (0.0, 0.0, 0.0);
    let steps = 2000;
    for _ in 0..steps {
        let t = Instant::now();
        env.servo_torques();
        env.humanoid
            .apply_torques(&mut env.world, &env.tau, &mut env.applied)
            .unwrap();
        let t1 = Instant::now();
        env.world.step();
        let t2 = Instant::now();
        env.sense();
        let t3 = Instant::now();
        t_torque += (t1 - t).as_secs_f64();
        t_world += (t2 - t1).as_secs_f64();
        t_sense += (t3 - t2).as_secs_f64();
    }
    let us = |t: f64| 1e6 * t / steps as f64;
    eprintln!(
        "per step: servo + torque pairs {:.1} us, rapier step {:.1} us, state + sensors {:.1} us",
        us(t_torque),
        us(t_world),
        us(t_sense)
    );
}

/// The build's contacts were those of the colliders at the zero-joint pose (soles 9.5 mm and geta
/// teeth 27 mm deep in the cylinder) and the geta teeth's rounded edges started 0.6 mm above it:
/// the first steps kicked the feet with 5.6x (flat) and 2.4x (geta) the robot's weight and then
/// lost the cylinder for 14-16 ms.
#[test]
fn the_robot_starts_resting_on_the_cylinder_without_a_kick() {
    for feet in ["flat", "geta"] {
        let mut env = CylinderBalance::from_kwargs(&kw(&[
            ("feet", ConfigValue::Str(feet.into())),
            ("push_force", ConfigValue::Float(0.0)),
        ]))
        .unwrap();
        env.reset(Some(0)).unwrap();
        let weight = env.humanoid.mass() * 9.81;
        let (mut peak, mut lost) = (0.0f64, 0);
        for _ in 0..20 {
            env.step(&[0.0; 25]).unwrap();
            let n = env.contact[0] + env.contact[1];
            peak = peak.max(n);
            lost += usize::from(n == 0.0);
        }
        eprintln!("{feet}: peak foot normal force {peak:.0} N (weight {weight:.0} N), {lost} steps without contact");
        assert!(peak < 1.5 * weight, "{feet}: {peak} N");
        assert!(lost <= 1, "{feet}: {lost} steps off the cylinder");
    }
}

/// The unloaded start (issue 4): reset built the robot resting on the cylinder but with no contact
/// solved, so the first observation's ankle F/T read 0 N and the soles seated under the
/// controller (flat seeds 11 and 15 fell in the first 0.11 s). Reset now holds the robot on the
/// locked cylinder for `settle_time`: the first observation carries the static contact force (the
/// F/T vertical sum is the robot's weight) at the reset joint angles, with the robot still. Geta
/// feet are not seated by default (see the `settle` module).
#[test]
fn the_episode_starts_seated_with_the_feet_carrying_the_weight() {
    for (feet, settle) in [("flat", None), ("flat", Some(0.0)), ("geta", None)] {
        let mut pairs = vec![("feet", ConfigValue::Str(feet.into()))];
        if let Some(t) = settle {
            pairs.push(("settle_time", ConfigValue::Float(t)));
        }
        let mut env = CylinderBalance::from_kwargs(&kw(&pairs)).unwrap();
        env.reset(Some(11)).unwrap();
        let weight = env.humanoid.mass() * 9.81;
        let r = env.readings();
        let support: f64 = env
            .feet_links
            .iter()
            .zip(&r.ankle_wrench)
            .map(|(&link, f)| {
                let rot = env.humanoid.link_pose(&env.world, link).rotation;
                (rot * Vector::new(f[0], f[1], f[2])).z
            })
            .sum();
        let (q, v) = env.robot_state();
        let sag = q[crate::model::BASE_NQ..]
            .iter()
            .zip(&env.q0[crate::model::BASE_NQ..])
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        let speed = v.iter().map(|x| x.abs()).fold(0.0, f64::max);
        let roll = env.cylinder().angvel().y;
        eprintln!(
            "{feet} settle {settle:?}: F/T vertical sum {support:.1} N (weight {weight:.1}), \
             joints {sag:.4} rad from the noise-free pose, max |v| {speed:.4}, roll rate {roll:.2e}"
        );
        assert_eq!(env.time(), 0.0);
        if settle == Some(0.0) || feet == "geta" {
            assert!(
                support.abs() < 1e-9,
                "{feet}: unseated start read {support} N"
            );
            continue;
        }
        assert!(
            (support - weight).abs() < 0.02 * weight,
            "{feet}: {support} N vs weight {weight} N"
        );
        // Within the reset noise (0.005 rad) plus the hold's sag.
        assert!(sag < 0.01, "{feet}: joints moved {sag} rad");
        assert!(speed < 0.05, "{feet}: still moving at {speed}");
        assert!(
            roll.abs() < 1e-3,
            "{feet}: cylinder rolling at {roll} rad/s"
        );
    }
}
