//! Torque-pair actuation on reduced-coordinate multibodies against analytic dynamics: single and
//! double pendulum (revolute), a spherical joint, torque clipping, and the angular momentum of a
//! free-floating chain.

use env_core::sim::rapier::*;
use rapier3d_f64::prelude::*;

const G: f64 = 9.81;

/// A world without floor contact worries (bodies at z = 5, no colliders), one substep so that
/// one step from rest gives w = dt * qdd(q0) exactly.
fn empty_world(gravity: f64, substeps: usize) -> World {
    World::new(&WorldConfig {
        gravity,
        substeps,
        cylinder: None,
        ..WorldConfig::default()
    })
    .unwrap()
}

fn link(world: &mut World, mass: f64, inertia: Vector, at: Vector) -> RigidBodyHandle {
    let h = world.physics.insert_body(
        RigidBodyBuilder::dynamic()
            .translation(at)
            .additional_mass_properties(MassProperties::new(Vector::ZERO, mass, inertia))
            .can_sleep(false),
    );
    world.refresh();
    h
}

fn fixed_base(world: &mut World, pose: Pose) -> RigidBodyHandle {
    world
        .physics
        .insert_body(RigidBodyBuilder::fixed().pose(pose))
}

fn rot_y(angle: f64) -> Rotation {
    Rotation::from_axis_angle(Vector::Y, angle)
}

/// Rotation angle of `b` relative to `a` about y (both rotate about y only).
fn relative_angle_y(a: &Rotation, b: &Rotation) -> f64 {
    let q = a.inverse() * *b;
    2.0 * q.y.atan2(q.w)
}

/// A fixed base tilted by `theta` about y at 5 m, and an arm (mass `m`, inertia y `iy`) hanging
/// from it on a revolute joint about y at distance `l` above the arm's centre of mass, at rest at
/// zero angle: (base, arm, joint).
fn tilted_pendulum(
    world: &mut World,
    (m, l, iy): (f64, f64, f64),
    theta: f64,
    joint: RevoluteJointBuilder,
) -> (RigidBodyHandle, RigidBodyHandle, MultibodyJointHandle) {
    let base = fixed_base(
        world,
        Pose::from_parts(Vector::new(0.0, 0.0, 5.0), rot_y(theta)),
    );
    let arm = link(
        world,
        m,
        Vector::new(0.04, iy, 0.03),
        Vector::new(0.0, 0.0, 4.6),
    );
    let joint = world
        .insert_multibody_joint(base, arm, joint.local_anchor2(Vector::new(0.0, 0.0, l)))
        .unwrap();
    world.displace_multibody(joint, &[0.0]).unwrap();
    (base, arm, joint)
}

#[test]
fn pendulum_acceleration_from_rest_matches_the_analytic_value() {
    let (m, l, iy) = (2.0, 0.4, 0.05);
    let theta = 0.7;
    for (command, limit) in [(3.0, 100.0), (5.0, 1.0), (-5.0, 1.0)] {
        let mut world = empty_world(G, 1);
        let (base, arm, _) = tilted_pendulum(
            &mut world,
            (m, l, iy),
            theta,
            RevoluteJointBuilder::new(Vector::Y),
        );
        let mut actuators = Actuators::new();
        actuators
            .add(ActuatedAxis {
                parent: base,
                child: arm,
                local_axis: Vector::Y,
                limit,
            })
            .unwrap();
        let mut applied = [0.0];
        actuators
            .apply(&mut world.physics.bodies, &[command], &mut applied)
            .unwrap();
        assert_eq!(applied[0], f64::clamp(command, -limit, limit));
        world.step();
        let alpha = world.link_velocity(arm).unwrap().1.y / world.dt();
        let expected = (applied[0] - m * G * l * f64::sin(theta)) / (iy + m * l * l);
        eprintln!(
            "pendulum tau {}: alpha {alpha:.9} vs {expected:.9}",
            applied[0]
        );
        assert!(
            (alpha / expected - 1.0).abs() < 1e-6,
            "{alpha} vs {expected}"
        );
    }
}

#[test]
fn double_pendulum_acceleration_from_rest_matches_the_analytic_value() {
    let (m1, l1, lc1, i1) = (3.0, 0.5, 0.2, 0.08);
    let (m2, lc2, i2) = (1.5, 0.3, 0.03);
    let theta1 = 0.4;
    let mut world = empty_world(G, 1);
    let base = fixed_base(
        &mut world,
        Pose::from_parts(Vector::new(0.0, 0.0, 5.0), rot_y(theta1)),
    );
    let a = link(
        &mut world,
        m1,
        Vector::new(0.1, i1, 0.1),
        Vector::new(0.0, 0.0, 4.8),
    );
    let b = link(
        &mut world,
        m2,
        Vector::new(0.02, i2, 0.02),
        Vector::new(0.0, 0.0, 4.2),
    );
    world
        .insert_multibody_joint(
            base,
            a,
            RevoluteJointBuilder::new(Vector::Y).local_anchor2(Vector::new(0.0, 0.0, lc1)),
        )
        .unwrap();
    let j2 = world
        .insert_multibody_joint(
            a,
            b,
            RevoluteJointBuilder::new(Vector::Y)
                .local_anchor1(Vector::new(0.0, 0.0, -(l1 - lc1)))
                .local_anchor2(Vector::new(0.0, 0.0, lc2)),
        )
        .unwrap();
    world.displace_multibody(j2, &[0.0, -0.9]).unwrap();
    let bodies = &world.physics.bodies;
    let t1 = relative_angle_y(&Rotation::IDENTITY, bodies[a].rotation());
    let t2 = relative_angle_y(bodies[a].rotation(), bodies[b].rotation());
    assert!((t1 - theta1).abs() < 1e-12 && t2.abs() > 0.5, "{t1} {t2}");

    let tau = [2.0, -1.5];
    apply_joint_torque(&mut world.physics.bodies, base, a, Vector::Y, tau[0]);
    apply_joint_torque(&mut world.physics.bodies, a, b, Vector::Y, tau[1]);
    world.step();
    let qdd1 = world.link_velocity(a).unwrap().1.y / world.dt();
    let qdd2 = world.link_velocity(b).unwrap().1.y / world.dt() - qdd1;

    // Textbook planar double pendulum (angles about +y from hanging down), at rest.
    let c2 = t2.cos();
    let m11 = i1 + i2 + m1 * lc1 * lc1 + m2 * (l1 * l1 + lc2 * lc2 + 2.0 * l1 * lc2 * c2);
    let m12 = i2 + m2 * (lc2 * lc2 + l1 * lc2 * c2);
    let m22 = i2 + m2 * lc2 * lc2;
    let g1 = m1 * G * lc1 * t1.sin() + m2 * G * (l1 * t1.sin() + lc2 * (t1 + t2).sin());
    let g2 = m2 * G * lc2 * (t1 + t2).sin();
    let (r1, r2) = (tau[0] - g1, tau[1] - g2);
    let det = m11 * m22 - m12 * m12;
    let e1 = (m22 * r1 - m12 * r2) / det;
    let e2 = (m11 * r2 - m12 * r1) / det;
    eprintln!("double pendulum: qdd ({qdd1:.9}, {qdd2:.9}) vs ({e1:.9}, {e2:.9})");
    assert!((qdd1 - e1).abs() < 1e-6 * e1.abs().max(e2.abs()));
    assert!((qdd2 - e2).abs() < 1e-6 * e1.abs().max(e2.abs()));
}

#[test]
fn spherical_joint_torque_vector_matches_euler_equation() {
    let (m, l) = (2.5, 0.35);
    let inertia_c = Vector::new(0.09, 0.06, 0.03);
    let mut world = empty_world(G, 1);
    let base_rot = Rotation::from_axis_angle(Vector::new(1.0, 2.0, 3.0).normalize(), 0.6);
    let base = fixed_base(
        &mut world,
        Pose::from_parts(Vector::new(0.0, 0.0, 5.0), base_rot),
    );
    let arm = link(&mut world, m, inertia_c, Vector::new(0.0, 0.0, 4.6));
    let joint = world
        .insert_multibody_joint(
            base,
            arm,
            SphericalJointBuilder::new().local_anchor2(Vector::new(0.0, 0.0, l)),
        )
        .unwrap();
    world.displace_multibody(joint, &[0.0, 0.0, 0.0]).unwrap();
    let mut actuators = Actuators::new();
    for axis in [Vector::X, Vector::Y, Vector::Z] {
        actuators
            .add(ActuatedAxis {
                parent: base,
                child: arm,
                local_axis: axis,
                limit: 50.0,
            })
            .unwrap();
    }
    let tau_local = [1.0, -2.0, 0.5];
    let mut applied = [0.0; 3];
    actuators
        .apply(&mut world.physics.bodies, &tau_local, &mut applied)
        .unwrap();

    // Euler about the fixed pivot, at rest: I_p alpha = tau + r x m g.
    let rb = &world.physics.bodies[arm];
    let pivot = Vector::new(0.0, 0.0, 5.0);
    let r = rb.center_of_mass() - pivot;
    let i_p = world_inertia(rb) + m * (Matrix::IDENTITY * r.dot(r) - outer(r, r));
    let tau = base_rot * Vector::new(tau_local[0], tau_local[1], tau_local[2]);
    let expected = i_p.inverse() * (tau + r.cross(Vector::new(0.0, 0.0, -m * G)));
    world.step();
    let alpha = world.link_velocity(arm).unwrap().1 / world.dt();
    eprintln!("spherical: alpha {alpha:?} vs {expected:?}");
    assert!((alpha - expected).length() < 1e-6 * expected.length());
}

fn outer(a: Vector, b: Vector) -> Matrix {
    Matrix::from_cols(a * b.x, a * b.y, a * b.z)
}

/// Total angular momentum (about the origin) and linear momentum of a free pair after 0.3 s of
/// a joint torque 2 cos(7 t) N m, and the largest body |I w| seen.
fn free_pair_momenta(substeps: usize) -> (f64, f64, f64) {
    let mut world = empty_world(0.0, substeps);
    let root = link(
        &mut world,
        5.0,
        Vector::new(0.2, 0.3, 0.25),
        Vector::new(0.0, 0.0, 5.0),
    );
    let tip = link(
        &mut world,
        2.0,
        Vector::new(0.05, 0.04, 0.02),
        Vector::new(0.0, 0.0, 4.6),
    );
    let j = world
        .insert_multibody_joint(
            root,
            tip,
            RevoluteJointBuilder::new(Vector::Y)
                .local_anchor1(Vector::new(0.0, 0.0, -0.2))
                .local_anchor2(Vector::new(0.0, 0.0, 0.2)),
        )
        .unwrap();
    let (mb, _) = world.physics.multibody_joints.get(j).unwrap();
    assert_eq!(mb.ndofs(), 6 + 1);
    assert!(mb.damping().iter().all(|&d| d == 0.0), "{:?}", mb.damping());
    let mut scale: f64 = 0.0;
    for k in 0..300 {
        let t = k as f64 * world.dt();
        let axis = world.physics.bodies[root].rotation() * Vector::Y;
        apply_joint_torque(
            &mut world.physics.bodies,
            root,
            tip,
            axis,
            2.0 * (7.0 * t).cos(),
        );
        world.step();
        for h in [root, tip] {
            let rb = &world.physics.bodies[h];
            scale = scale.max((world_inertia(rb) * rb.angvel()).length());
        }
    }
    let (mut l, mut p) = (Vector::ZERO, Vector::ZERO);
    for h in [root, tip] {
        let rb = &world.physics.bodies[h];
        l += body_angular_momentum(rb, Vector::ZERO);
        p += rb.linvel() * rb.mass();
    }
    (l.length(), p.length(), scale)
}

#[test]
fn free_floating_pair_torque_adds_no_momentum_beyond_integration_error() {
    // An internal torque pair leaves the momenta at zero; what remains is rapier's first-order
    // multibody integration error (measured: |L| 6.5e-3, 1.6e-3, 4.1e-4 at 1, 4, 16 substeps
    // of 1 ms), so it must shrink 4x with a 4x finer substep. An external torque would not.
    let (l4, p4, scale) = free_pair_momenta(4);
    let (l16, p16, _) = free_pair_momenta(16);
    eprintln!(
        "free pair: |L| {l4:.2e} (4 substeps), {l16:.2e} (16); |p| {p4:.2e}, {p16:.2e}; body |I w| up to {scale:.3}"
    );
    assert!(scale > 0.1, "the torque should have moved the pair");
    assert!(l4 < 1e-2 * scale, "{l4} vs {scale}");
    assert!((l16 / l4 - 0.25).abs() < 0.03, "{l16} / {l4}");
    assert!(p4 < 1e-3 && p16 < 1e-3, "{p4} {p16}");
}

#[test]
fn bad_actuation_input_is_rejected_with_the_parameter_named() {
    let mut world = empty_world(G, 1);
    let a = link(
        &mut world,
        1.0,
        Vector::splat(0.1),
        Vector::new(0.0, 0.0, 5.0),
    );
    let b = link(
        &mut world,
        1.0,
        Vector::splat(0.1),
        Vector::new(0.0, 0.0, 4.5),
    );
    let j = world
        .insert_multibody_joint(a, b, RevoluteJointBuilder::new(Vector::Y))
        .unwrap();
    let mut actuators = Actuators::new();
    let e = actuators
        .add(ActuatedAxis {
            parent: a,
            child: b,
            local_axis: Vector::ZERO,
            limit: 1.0,
        })
        .unwrap_err();
    assert!(e.to_string().contains("local_axis"), "{e}");
    let e = actuators
        .add(ActuatedAxis {
            parent: a,
            child: b,
            local_axis: Vector::Y,
            limit: 0.0,
        })
        .unwrap_err();
    assert!(e.to_string().contains("limit"), "{e}");
    actuators
        .add(ActuatedAxis {
            parent: a,
            child: b,
            local_axis: Vector::Y,
            limit: 1.0,
        })
        .unwrap();
    let mut out = [0.0; 1];
    let e = actuators
        .apply(&mut world.physics.bodies, &[1.0, 2.0], &mut out)
        .unwrap_err();
    assert!(e.to_string().contains("torques"), "{e}");
    let e = actuators
        .apply(&mut world.physics.bodies, &[f64::NAN], &mut out)
        .unwrap_err();
    assert!(e.to_string().contains("torques[0]"), "{e}");
    let e = world.displace_multibody(j, &[0.0]).unwrap_err();
    assert!(e.to_string().contains("displacement"), "{e}");
}

fn spec_link(
    name: &str,
    parent: Option<usize>,
    joint: JointSpec,
    parent_to_joint: Pose,
) -> LinkSpec {
    LinkSpec {
        name: name.to_string(),
        parent,
        joint,
        parent_to_joint,
        mass: 1.5,
        com: Vector::new(0.01, -0.02, -0.1),
        inertia: Matrix::from_cols(
            Vector::new(0.03, 0.001, 0.0),
            Vector::new(0.001, 0.02, 0.002),
            Vector::new(0.0, 0.002, 0.01),
        ),
        colliders: vec![ColliderSpec {
            shape: SharedShape::cuboid(0.03, 0.03, 0.1),
            pose: Pose::from_translation(Vector::new(0.0, 0.0, -0.1)),
            friction: 1.0,
        }],
    }
}

#[test]
fn multibody_from_a_link_description_matches_independent_forward_kinematics() {
    let j1 = Pose::from_parts(
        Vector::new(0.0, 0.1, -0.2),
        Rotation::from_axis_angle(Vector::X, 0.2),
    );
    let j2 = Pose::from_translation(Vector::new(0.0, 0.0, -0.3));
    let axis3 = Vector::new(1.0, 0.0, 1.0).normalize();
    let j3 = Pose::from_parts(
        Vector::new(0.05, 0.0, -0.25),
        Rotation::from_axis_angle(Vector::Z, -0.4),
    );
    let j4 = Pose::from_translation(Vector::new(0.0, -0.1, -0.2));
    let spec = MultibodySpec {
        links: vec![
            spec_link("root", None, JointSpec::Fixed, Pose::IDENTITY),
            spec_link("a", Some(0), JointSpec::Revolute { axis: Vector::Y }, j1),
            spec_link("b", Some(1), JointSpec::Spherical, j2),
            spec_link("c", Some(2), JointSpec::Revolute { axis: axis3 }, j3),
            spec_link("d", Some(0), JointSpec::Fixed, j4),
        ],
    };
    let mut world = empty_world(G, 1);
    let p0 = Pose::from_parts(
        Vector::new(0.1, 0.2, 1.5),
        Rotation::from_axis_angle(Vector::Z, 0.3),
    );
    let built = spec.build(&mut world, p0, true).unwrap();
    let (q1, q3) = (0.7, -1.1);
    world
        .displace_multibody(built.joints[1].unwrap(), &[q1, 0.0, 0.0, 0.0, q3])
        .unwrap();
    // Independent forward kinematics: T_child = T_parent * joint origin * rotation about the axis.
    let t1 = p0 * j1 * Pose::from_rotation(Rotation::from_axis_angle(Vector::Y, q1));
    let t2 = t1 * j2;
    let t3 = t2 * j3 * Pose::from_rotation(Rotation::from_axis_angle(axis3, q3));
    let t4 = p0 * j4;
    let mut worst: f64 = 0.0;
    for (i, t) in [p0, t1, t2, t3, t4].iter().enumerate() {
        let rb = &world.physics.bodies[built.bodies[i]];
        let pos = rb.position();
        let dq = 1.0 - pos.rotation.dot(t.rotation).abs();
        worst = worst
            .max((pos.translation - t.translation).length())
            .max(dq);
        let com = t.transform_point(spec.links[i].com);
        assert!((rb.center_of_mass() - com).length() < 1e-9, "link {i}");
        assert!((rb.mass() - 1.5).abs() < 1e-12);
    }
    eprintln!("multibody FK: worst pose error {worst:.1e}");
    assert!(worst < 1e-9, "{worst}");
    let bad = MultibodySpec {
        links: vec![
            spec_link("root", None, JointSpec::Fixed, Pose::IDENTITY),
            spec_link("a", Some(3), JointSpec::Spherical, j2),
        ],
    };
    let e = bad.build(&mut world, p0, true).unwrap_err().to_string();
    assert!(e.contains("links[1] (a).parent"), "{e}");
}

/// Pins the vendored rapier's inert-limit shortcut (`vendor/README.md`, item 3): a limited
/// multibody joint inside its limits skips the limit's solve, so the joint must move as if it had
/// no limit there, and the limit must still catch the joint once it is past it.
#[test]
fn a_joint_inside_its_limits_moves_freely_and_is_stopped_at_them() {
    let (m, l, iy) = (2.0, 0.4, 0.05);
    let (theta, limit) = (0.7, 0.2);
    let mut world = empty_world(G, 1);
    let tilt = rot_y(theta);
    let (_, arm, _) = tilted_pendulum(
        &mut world,
        (m, l, iy),
        theta,
        RevoluteJointBuilder::new(Vector::Y).limits([-limit, limit]),
    );
    world.step();
    let alpha = world.link_velocity(arm).unwrap().1.y / world.dt();
    let free = -m * G * l * f64::sin(theta) / (iy + m * l * l);
    assert!((alpha / free - 1.0).abs() < 1e-6, "{alpha} vs {free}");

    // Unlimited, gravity would swing the arm to about -2 theta; the limit holds it at -limit.
    let mut lowest = f64::INFINITY;
    for _ in 0..2000 {
        world.step();
        let angle = relative_angle_y(&tilt, world.physics.bodies[arm].rotation());
        lowest = lowest.min(angle);
    }
    let rest = relative_angle_y(&tilt, world.physics.bodies[arm].rotation());
    eprintln!("limited pendulum: lowest {lowest:.4} rad, after 2 s {rest:.4} rad");
    assert!(
        lowest > -limit - 0.05,
        "swung to {lowest} past the limit {limit}"
    );
    assert!(
        (rest + limit).abs() < 0.01,
        "rests at {rest}, not at -{limit}"
    );
}
