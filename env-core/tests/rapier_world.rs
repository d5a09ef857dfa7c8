//! The rapier world against analytic mechanics: rolling cylinders (energy, rolling speed), contact
//! readout (weights, friction, moments), pushes (impulse) and determinism.
//! Run with `--nocapture` to see the measured figures.

use env_core::sim::rapier::*;
use rapier3d_f64::prelude::*;

const G: f64 = 9.81;

fn cylinder_world(floor: FloorShape, inertia: CylinderInertia, fix: bool) -> World {
    World::new(&WorldConfig {
        floor: FloorConfig {
            shape: floor,
            friction: 1.0,
        },
        cylinder: Some(CylinderConfig {
            inertia,
            ..CylinderConfig::default()
        }),
        cylinder_contact_fix: fix,
        ..WorldConfig::default()
    })
    .unwrap()
}

fn set_cylinder_velocity(world: &mut World, v: f64, w: f64) {
    let body = world.cylinder().unwrap().body;
    let rb = &mut world.physics.bodies[body];
    rb.set_linvel(Vector::new(v, 0.0, 0.0), true);
    rb.set_angvel(Vector::new(0.0, w, 0.0), true);
}

/// Relative change of mechanical energy over `seconds` of free rolling at 1 m/s.
fn rolling_energy_drift(floor: FloorShape, fix: bool, seconds: f64) -> f64 {
    let mut world = cylinder_world(floor, CylinderInertia::Solid, fix);
    // Let the contact settle before the energy reference is taken.
    for _ in 0..50 {
        world.step();
    }
    let r = world.cylinder().unwrap().radius;
    set_cylinder_velocity(&mut world, 1.0, 1.0 / r);
    // The contact takes ~0.15 s to settle to the rolling state (a one-off loss of ~1e-4 of the
    // kinetic energy as the penetration and the slip settle); measure the drift after it.
    for _ in 0..200 {
        world.step();
    }
    let e0 = world.mechanical_energy();
    let n = (seconds / world.dt()).round() as usize;
    for _ in 0..n {
        world.step();
    }
    (world.mechanical_energy() - e0) / world.kinetic_energy().max(1e-12)
}

#[test]
fn free_rolling_cylinder_keeps_its_energy() {
    for floor in [FloorShape::HalfSpace, FloorShape::Box] {
        let drift = rolling_energy_drift(floor, true, 10.0);
        eprintln!("energy change over 10 s of rolling, {floor:?} floor, with fix: {drift:+.3e}");
        assert!(drift.abs() < 1e-3, "{floor:?}: {drift}");
    }
}

#[test]
fn default_contacts_pump_energy_into_a_rolling_cylinder() {
    // The reason for the fix: without it, the box floor's reused manifold does positive work.
    let drift = rolling_energy_drift(FloorShape::Box, false, 10.0);
    eprintln!("energy change over 10 s of rolling, Box floor, no fix: {drift:+.3e}");
    assert!(drift > 1e-2, "{drift}");
}

/// The spun or slid cylinder keeps its angular momentum about the contact line (friction and
/// normal force act through it), so the rolling speed is v = (I w0 + m r v0) r / (I + m r²).
fn settled_speed(inertia: CylinderInertia, v0: f64, w0: f64) -> (f64, f64) {
    let mut world = cylinder_world(FloorShape::HalfSpace, inertia, true);
    for _ in 0..50 {
        world.step();
    }
    set_cylinder_velocity(&mut world, v0, w0);
    let c = *world.cylinder().unwrap();
    let cfg = CylinderConfig {
        inertia,
        ..CylinderConfig::default()
    };
    let (axial, _) = cfg.principal_inertia();
    let (m, r) = (cfg.mass, c.radius);
    let expected = (axial * w0 + m * r * v0) * r / (axial + m * r * r);
    // Sliding at mu g = 9.81 m/s² ends within 0.2 s; average the last 0.5 s of 2 s.
    let mut sum = 0.0;
    let mut count = 0;
    for i in 0..2000 {
        world.step();
        if i >= 1500 {
            sum += world.physics.bodies[c.body].linvel().x;
            count += 1;
        }
    }
    (sum / count as f64, expected)
}

#[test]
fn spun_or_slid_cylinder_settles_at_the_rolling_speed() {
    let r = DEFAULT_CYLINDER_RADIUS;
    for inertia in [CylinderInertia::Solid, CylinderInertia::ThinWalled] {
        // Spun in place: w0 = 8 rad/s, v0 = 0 (v = w0 r / 3 solid, w0 r / 2 thin-walled).
        let (v, expected) = settled_speed(inertia, 0.0, 8.0);
        let ratio = match inertia {
            CylinderInertia::Solid => 1.0 / 3.0,
            _ => 0.5,
        };
        assert!((expected - ratio * 8.0 * r).abs() < 1e-12);
        eprintln!("{inertia:?} spun: {v:.5} m/s vs analytic {expected:.5}");
        assert!(
            (v / expected - 1.0).abs() < 5e-3,
            "{inertia:?} spun: {v} vs {expected}"
        );
        // Slid without spin: v0 = 2 m/s (v = 2 v0 / 3 solid, v0 / 2 thin-walled).
        let (v, expected) = settled_speed(inertia, 2.0, 0.0);
        eprintln!("{inertia:?} slid: {v:.5} m/s vs analytic {expected:.5}");
        assert!(
            (v / expected - 1.0).abs() < 5e-3,
            "{inertia:?} slid: {v} vs {expected}"
        );
    }
}

#[test]
fn cylinder_at_rest_stays_at_rest() {
    for floor in [FloorShape::HalfSpace, FloorShape::Box] {
        let mut world = cylinder_world(floor, CylinderInertia::Solid, true);
        for _ in 0..5000 {
            world.step();
        }
        let body = world.cylinder().unwrap().body;
        let rb = &world.physics.bodies[body];
        eprintln!(
            "{floor:?}: cylinder at rest after 5 s: x = {:+.2e} m, vx = {:+.2e} m/s",
            rb.translation().x,
            rb.linvel().x
        );
        assert!(rb.translation().x.abs() < 1e-4 && rb.linvel().x.abs() < 1e-4);
    }
}

fn floor_only() -> World {
    World::new(&WorldConfig {
        cylinder: None,
        ..WorldConfig::default()
    })
    .unwrap()
}

#[test]
fn box_on_the_floor_reads_its_weight_and_its_moment() {
    let mut world = floor_only();
    let m = 60.0;
    let x = 1.0;
    let (b, _) = world
        .add_box(
            Vector::new(0.15, 0.1, 0.05),
            m,
            Pose::from_translation(Vector::new(x, 0.0, 0.05)),
            1.0,
        )
        .unwrap();
    for _ in 0..500 {
        world.step();
    }
    let w = contact_wrench(&world.physics, b, Vector::ZERO, world.dt());
    eprintln!("box on floor: {:?} (weight {})", w.force, m * G);
    assert!((w.force.z / (m * G) - 1.0).abs() < 1e-3);
    assert!(w.force.x.abs() < 1e-3 * m * G && w.force.y.abs() < 1e-3 * m * G);
    assert!((w.normal_force / (m * G) - 1.0).abs() < 1e-3);
    // The support acts under the centre: moment about the origin (x,0,0) x (0,0,W) = (0,-xW,0).
    assert!(
        (w.torque.y + x * m * G).abs() < 1e-3 * x * m * G,
        "{:?}",
        w.torque
    );
    assert!(w.torque.x.abs() < 1e-2 && w.torque.z.abs() < 1e-2);
    // The floor reads the opposite force.
    let f = contact_wrench(&world.physics, world.floor_body(), Vector::ZERO, world.dt());
    assert!((f.force + w.force).length() < 1e-9 * m * G);
}

#[test]
fn friction_readout_balances_a_sustained_horizontal_push() {
    let mut world = floor_only();
    let m = 20.0;
    let h = 0.05;
    let (b, _) = world
        .add_box(
            Vector::new(0.2, 0.2, h),
            m,
            Pose::from_translation(Vector::new(0.0, 0.0, h)),
            1.0,
        )
        .unwrap();
    for _ in 0..200 {
        world.step();
    }
    // 50 N along (x, y) = (0.8, 0.6), below the friction limit mu m g = 196 N, at the centre.
    let push = Vector::new(40.0, 30.0, 0.0);
    world
        .add_push(Push {
            body: b,
            local_point: Vector::ZERO,
            force: push,
            start: world.time(),
            duration: 10.0,
        })
        .unwrap();
    for _ in 0..500 {
        world.step();
    }
    let c = world.physics.bodies[b].center_of_mass();
    let w = contact_wrench(&world.physics, b, c, world.dt());
    eprintln!(
        "pushed box: contact force {:?} vs -push {:?}",
        w.force, -push
    );
    let v = world.physics.bodies[b].linvel().length();
    assert!(v < 1e-4, "the box should stick, v = {v}");
    assert!(
        (w.force.x + push.x).abs() < 0.01 * push.length(),
        "{:?}",
        w.force
    );
    assert!(
        (w.force.y + push.y).abs() < 0.01 * push.length(),
        "{:?}",
        w.force
    );
    assert!((w.force.z / (m * G) - 1.0).abs() < 1e-3);
    // About the centre of mass the contact moment cancels nothing but itself: the push passes
    // through the centre, so the contact moment about it must vanish.
    assert!(
        w.torque.length() < 0.01 * push.length() * h,
        "{:?}",
        w.torque
    );
}

#[test]
fn box_resting_on_the_cylinder_reads_its_weight() {
    let mut world = World::new(&WorldConfig::default()).unwrap();
    let c = *world.cylinder().unwrap();
    let m = 60.0;
    let hz = 0.05;
    let (b, _) = world
        .add_box(
            Vector::new(0.2, 0.2, hz),
            m,
            Pose::from_translation(Vector::new(0.0, 0.0, 2.0 * c.radius + hz)),
            1.0,
        )
        .unwrap();
    // The box on top is an inverted pendulum (it falls off in seconds, as it must); read the
    // force while it still rests, after the contact has settled. The face-on-line manifold
    // alternates between 3 and 4 points from step to step (it is recomputed every step), so
    // single readings scatter by ~2% (sd ~12 N); their mean over 0.2 s is the weight.
    let mut readings = Vec::new();
    let mut floor_readings = Vec::new();
    let floor = world.floor_body();
    for i in 0..400 {
        world.step();
        if i >= 200 {
            let dt = world.dt();
            readings.push(contact_wrench_between(
                &world.physics,
                b,
                c.body,
                Vector::ZERO,
                dt,
            ));
            let on_floor = contact_wrench_between(&world.physics, c.body, floor, Vector::ZERO, dt);
            floor_readings.push(on_floor.force.z);
        }
    }
    let n = readings.len() as f64;
    let mean = readings.iter().map(|w| w.force.z).sum::<f64>() / n;
    let sd = (readings
        .iter()
        .map(|w| (w.force.z - mean).powi(2))
        .sum::<f64>()
        / n)
        .sqrt();
    let mean_x = readings.iter().map(|w| w.force.x).sum::<f64>() / n;
    eprintln!(
        "box on cylinder: mean {mean:.3} N (sd {sd:.2}) vs weight {:.3} N",
        m * G
    );
    assert!((mean / (m * G) - 1.0).abs() < 1e-3);
    assert!(sd < 0.05 * m * G);
    assert!(mean_x.abs() < 1e-3 * m * G);
    // The floor carries both, on average over the same window.
    let total = (m + CylinderConfig::default().mass) * G;
    let floor_mean = floor_readings.iter().sum::<f64>() / n;
    eprintln!("cylinder on floor: mean {floor_mean:.3} N vs {total:.3} N");
    assert!(
        (floor_mean / total - 1.0).abs() < 1e-3,
        "{floor_mean} vs {total}"
    );
}

#[test]
fn a_push_delivers_force_times_duration() {
    // No gravity and no contact: the momentum change is the push impulse alone, even with a
    // window that starts and ends between steps.
    let mut world = World::new(&WorldConfig {
        gravity: 0.0,
        cylinder: None,
        ..WorldConfig::default()
    })
    .unwrap();
    let (b, _) = world
        .add_box(
            Vector::new(0.1, 0.1, 0.1),
            10.0,
            Pose::from_translation(Vector::new(0.0, 0.0, 3.0)),
            1.0,
        )
        .unwrap();
    let force = Vector::new(20.0, 0.0, 0.0);
    let duration = 0.1;
    world
        .add_push(Push {
            body: b,
            local_point: Vector::new(0.0, 0.0, 0.05),
            force,
            start: 0.01055,
            duration,
        })
        .unwrap();
    for _ in 0..300 {
        world.step();
    }
    assert!(world.pushes().is_empty());
    let rb = &world.physics.bodies[b];
    let p = rb.linvel() * rb.mass();
    eprintln!("push impulse: {:?} vs {:?}", p, force * duration);
    assert!((p - force * duration).length() < 1e-9);
    // Angular impulse r x F about the centre, to first order in the small rotation.
    let l = world_inertia(rb) * rb.angvel();
    let expected = Vector::new(0.0, 0.0, 0.05).cross(force) * duration;
    assert!(
        (l - expected).length() < 0.02 * expected.length(),
        "{l:?} vs {expected:?}"
    );
}

#[test]
fn same_inputs_give_bit_identical_states() {
    let run = || {
        let mut world = World::new(&WorldConfig::default()).unwrap();
        let c = *world.cylinder().unwrap();
        let (b, _) = world
            .add_box(
                Vector::new(0.2, 0.2, 0.05),
                60.0,
                Pose::from_translation(Vector::new(0.01, 0.0, 2.0 * c.radius + 0.05)),
                1.0,
            )
            .unwrap();
        world
            .add_push(Push {
                body: b,
                local_point: Vector::ZERO,
                force: Vector::new(30.0, 5.0, 0.0),
                start: 0.2,
                duration: 0.1,
            })
            .unwrap();
        for _ in 0..1500 {
            world.step();
        }
        let mut state = Vec::new();
        for h in [c.body, b] {
            let rb = &world.physics.bodies[h];
            let q = rb.rotation();
            for v in [rb.translation(), rb.linvel(), rb.angvel()] {
                state.extend([v.x, v.y, v.z]);
            }
            state.extend([q.x, q.y, q.z, q.w]);
        }
        state.into_iter().map(f64::to_bits).collect::<Vec<_>>()
    };
    assert_eq!(run(), run());
}

#[test]
fn bad_configuration_names_the_parameter() {
    let bad = |c: WorldConfig| World::new(&c).err().unwrap().to_string();
    let e = bad(WorldConfig {
        dt: -1.0,
        ..WorldConfig::default()
    });
    assert!(e.contains("dt"), "{e}");
    let e = bad(WorldConfig {
        substeps: 0,
        ..WorldConfig::default()
    });
    assert!(e.contains("substeps"), "{e}");
    let e = bad(WorldConfig {
        cylinder: Some(CylinderConfig {
            radius: f64::NAN,
            ..CylinderConfig::default()
        }),
        ..WorldConfig::default()
    });
    assert!(e.contains("cylinder.radius"), "{e}");
    let e = bad(WorldConfig {
        cylinder: Some(CylinderConfig {
            inertia: CylinderInertia::Explicit {
                axial: 10.0,
                transverse: 1.0,
            },
            ..CylinderConfig::default()
        }),
        ..WorldConfig::default()
    });
    assert!(e.contains("cylinder.inertia"), "{e}");
    let e = bad(WorldConfig {
        mass_matrix_interval: 0,
        ..WorldConfig::default()
    });
    assert!(e.contains("mass_matrix_interval"), "{e}");
    let mut world = floor_only();
    let e = world
        .add_push(Push {
            body: world.floor_body(),
            local_point: Vector::ZERO,
            force: Vector::X,
            start: 0.0,
            duration: 0.0,
        })
        .unwrap_err()
        .to_string();
    assert!(e.contains("push.duration"), "{e}");
}

/// The contact manifold of a rounded box edge (a geta tooth: 3 x 10 x 3 cm, edges rounded 2 mm)
/// resting along the side of the cylinder, the normal `phi` off the box's bottom face, the box
/// yawed by `yaw` about its vertical axis, sunk 0.1 mm. Returns the contact points' span along
/// the edge (m) and their deepest and shallowest depths (m).
fn box_edge_manifold(phi: f64, yaw: f64) -> (f64, f64, f64) {
    use rapier3d_f64::parry::query::PersistentQueryDispatcher;
    use rapier3d_f64::parry::shape::{Cylinder as ParryCylinder, RoundCuboid, RoundShape};
    let (radius, border, sink) = (DEFAULT_CYLINDER_RADIUS, 0.002, 1.0e-4);
    let he = Vector::new(0.013, 0.048, 0.013);
    let tooth = RoundShape {
        inner_shape: rapier3d_f64::parry::shape::Cuboid::new(he),
        border_radius: border,
    };
    let tooth: &RoundCuboid = &tooth;
    // Parry's cylinder runs along its local y: the cross-section is the xz plane.
    let cylinder = ParryCylinder::new(0.25, radius);
    let n = Vector::new(phi.sin(), 0.0, phi.cos());
    // The rounded edge at (-he.x, -he.z) of the box, its centre line at radius + border - sink.
    let edge_centre = n * (radius + border - sink);
    let centre = edge_centre + Vector::new(he.x, 0.0, he.z);
    let box_pose = Pose::from_parts(centre, Rotation::from_rotation_z(yaw));
    let pos12 = box_pose.inverse();
    let mut manifolds = vec![];
    let mut workspace = None;
    CylinderContactDispatcher
        .contact_manifolds(
            &pos12,
            tooth,
            &cylinder,
            0.002,
            &mut manifolds,
            &mut workspace,
        )
        .unwrap();
    let pts: Vec<_> = manifolds.iter().flat_map(|m| m.points.iter()).collect();
    assert!(!pts.is_empty(), "no contact at phi {phi} yaw {yaw}");
    let ys = pts.iter().map(|p| p.local_p1.y);
    let span = ys.clone().fold(f64::MIN, f64::max) - ys.fold(f64::MAX, f64::min);
    let deepest = pts.iter().map(|p| -p.dist).fold(f64::MIN, f64::max);
    let shallowest = pts.iter().map(|p| -p.dist).fold(f64::MAX, f64::min);
    (span, deepest, shallowest)
}

/// Issue 4's "divergence at benign states": a geta tooth on the cylinder touches it along its
/// rounded lower edge, a 10 cm line contact. Parry clipped the cylinder's line against the box's
/// bottom face, on whose border the line lies, so a micro-radian of yaw reduced the contact to
/// one end of the tooth (which end flipping from step to step), and a diagonal pair of tooth ends
/// let one 2 ms step spin the foot to -75 rad/s. The contact must keep both ends of the edge
/// (span = the edge's straight length 2 * 0.048 m), at the depth the geometry gives.
#[test]
fn box_edge_on_the_cylinder_keeps_a_line_contact() {
    for phi in [0.1_f64, 0.2, 0.33, 0.6] {
        for yaw in [-1.0e-3, -1.0e-5, 0.0, 1.0e-6, 1.0e-4, 1.0e-3] {
            let (span, deepest, shallowest) = box_edge_manifold(phi, yaw);
            // A yaw of 1e-3 rad tilts the edge's ends by ~1e-3 * 0.048 m * sin(phi) off the
            // cylinder along the normal: depths stay within 0.1 mm +- 0.05 mm.
            assert!(
                span > 0.095,
                "phi {phi} yaw {yaw}: contact spans {span} m of the 0.096 m edge"
            );
            assert!(
                (deepest - 1.0e-4).abs() < 5.0e-5 && (shallowest - 1.0e-4).abs() < 5.0e-5,
                "phi {phi} yaw {yaw}: depths {shallowest}..{deepest} m, expected 1e-4 m"
            );
        }
    }
}
