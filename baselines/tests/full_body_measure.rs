//! Measurements of the full-body controller against independent references: the COP of known point
//! contact forces, the simplified configuration a pose was built from (spec §1–2 geometry), and the
//! floating-base and cylinder states of a known rolling motion.

mod full_body_support;

use baselines::balance::full_body::{
    measure_cop, CopPlane, CylinderParams, FootWrench, HumanoidGeometry, Observation,
    SimplifiedModels, StateEstimate,
};
use env_core::dynamics::Data;
use env_core::model::humanoid::Feet;
use env_core::model::spatial::Se3;
use env_core::rng::Rng;
use full_body_support::*;
use nalgebra::Vector3;

#[test]
fn cop_of_random_point_contacts_is_the_normal_force_weighted_mean() {
    let mut rng = Rng::new(7);
    for _ in 0..200 {
        let plane = CopPlane {
            p0: Vector3::new(
                rng.uniform_in(-1.0, 1.0),
                rng.uniform_in(-1.0, 1.0),
                rng.uniform_in(0.2, 0.6),
            ),
            alpha: rng.uniform_in(-0.5, 0.5),
        };
        let (t, nrm) = (plane.tangent(), plane.normal());
        let mut wrenches = Vec::new();
        let (mut weighted, mut total) = (Vector3::zeros(), 0.0);
        for _foot in 0..2 {
            let ankle = plane.p0
                + t * rng.uniform_in(-0.2, 0.2)
                + Vector3::y() * rng.uniform_in(-0.2, 0.2)
                + nrm * rng.uniform_in(0.0, 0.1);
            let mut w = FootWrench {
                point: ankle,
                ..Default::default()
            };
            for _ in 0..4 {
                let p = plane.p0
                    + t * rng.uniform_in(-0.3, 0.3)
                    + Vector3::y() * rng.uniform_in(-0.3, 0.3);
                let f_n = rng.uniform_in(1.0, 300.0);
                let f = nrm * f_n
                    + t * rng.uniform_in(-100.0, 100.0)
                    + Vector3::y() * rng.uniform_in(-100.0, 100.0);
                w.force += f;
                w.moment += (p - ankle).cross(&f);
                weighted += p * f_n;
                total += f_n;
            }
            wrenches.push(w);
        }
        let expected = weighted / total;
        let cop = measure_cop(&plane, &wrenches, 1.0).unwrap();
        assert!((cop - expected).norm() < 1e-12, "{cop} vs {expected}");
    }
}

#[test]
fn cop_needs_a_normal_load() {
    let plane = CopPlane {
        p0: Vector3::zeros(),
        alpha: 0.0,
    };
    let pull = FootWrench {
        force: Vector3::new(0.0, 0.0, -5.0),
        ..Default::default()
    };
    let err = measure_cop(&plane, &[pull], 1.0).unwrap_err().to_string();
    assert!(err.contains("normal force"), "{err}");
}

fn measured(feet: Feet, config: &[f64], rates: Option<f64>) -> (StateEstimate, Pose) {
    let g = HumanoidGeometry::humanoid(feet);
    let cylinder = CylinderParams::solid(0.254, 157.0).unwrap();
    let models = SimplifiedModels::derive(&g, &cylinder, 9.81);
    let pose = pose_from_configuration(&g, &models, config);
    let nv = g.robot.nv;
    let mut v = vec![0.0; nv];
    let omega = rates.unwrap_or(0.0);
    // A rigid roll of robot and cylinder: every point moves with the cylinder's velocity field.
    let rot = Se3::from_quat_xyzw(
        Vector3::zeros(),
        [pose.q[3], pose.q[4], pose.q[5], pose.q[6]],
    )
    .rotation;
    let base = Vector3::new(pose.q[0], pose.q[1], pose.q[2]);
    let r = base - pose.centre;
    let v_base = Vector3::new(omega * (0.254 + r.z), 0.0, -omega * r.x);
    let lin = rot.transpose() * v_base;
    let ang = rot.transpose() * Vector3::new(0.0, omega, 0.0);
    v[..3].copy_from_slice(lin.as_slice());
    v[3..6].copy_from_slice(ang.as_slice());
    let forces: Vec<Vector3<f64>> = pose
        .contacts
        .iter()
        .enumerate()
        .map(|(k, _)| Vector3::new(0.0, 0.0, 100.0 + 10.0 * k as f64))
        .collect();
    let row = observation(&g, &pose.q, &v, &pose.contacts, &forces);
    let mut obs = Observation::default();
    obs.parse(&row).unwrap();
    let mut est = StateEstimate::new(&g);
    let mut data = Data::new(&g.robot);
    est.measure(&g, &cylinder, models.sagittal.l0, 20.0, &mut data, &obs);
    est.estimate_velocity(&g, &cylinder, &mut data, &obs, None);
    (est, pose)
}

#[test]
fn flat_configuration_inverts_the_model_geometry() {
    for config in [
        [0.0, 0.0, 0.0, -0.01],
        [0.05, -0.02, 0.03, -0.02],
        [-0.08, 0.03, -0.05, -0.005],
    ] {
        let (est, pose) = measured(Feet::Flat, &config, None);
        let c = est.config;
        let got = [c.theta0, c.theta1, c.theta2, c.l];
        for k in 0..4 {
            assert!((got[k] - config[k]).abs() < 1e-9, "{got:?} vs {config:?}");
        }
        // The state estimate puts the pelvis and the cylinder where the pose has them.
        for k in 0..3 {
            assert!(
                (est.q[k] - pose.q[k]).abs() < 1e-9,
                "base {:?}",
                &est.q[..3]
            );
        }
        assert!((est.cylinder.centre - pose.centre).norm() < 1e-9);
    }
}

#[test]
fn geta_configuration_inverts_the_model_geometry() {
    for config in [[0.0, 0.0, -0.01], [0.06, -0.04, -0.02], [-0.1, 0.05, -0.02]] {
        let (est, pose) = measured(Feet::Geta, &config, None);
        let c = est.config;
        let got = [c.theta0, c.theta2, c.l];
        for k in 0..3 {
            assert!((got[k] - config[k]).abs() < 1e-9, "{got:?} vs {config:?}");
        }
        for k in 0..3 {
            assert!(
                (est.q[k] - pose.q[k]).abs() < 1e-9,
                "base {:?}",
                &est.q[..3]
            );
        }
        assert!((est.cylinder.centre - pose.centre).norm() < 1e-9);
    }
}

#[test]
fn rolling_velocities_are_recovered_from_the_sensors() {
    for feet in [Feet::Flat, Feet::Geta] {
        let config: &[f64] = match feet {
            Feet::Flat => &[0.04, 0.0, 0.02, -0.01],
            Feet::Geta => &[0.04, 0.02, -0.01],
        };
        let omega = 0.7;
        let (est, pose) = measured(feet, config, Some(omega));
        assert!(
            (est.cylinder.omega - omega).abs() < 1e-9,
            "{}",
            est.cylinder.omega
        );
        assert!((est.cylinder.velocity.x - 0.254 * omega).abs() < 1e-9);
        // Pelvis velocity (world) from the rolling field at the pelvis origin.
        let rot = Se3::from_quat_xyzw(
            Vector3::zeros(),
            [pose.q[3], pose.q[4], pose.q[5], pose.q[6]],
        )
        .rotation;
        let r = Vector3::new(pose.q[0], pose.q[1], pose.q[2]) - pose.centre;
        let want = Vector3::new(omega * (0.254 + r.z), 0.0, -omega * r.x);
        let got = rot * Vector3::new(est.v[0], est.v[1], est.v[2]);
        assert!((got - want).norm() < 1e-9, "{feet:?}: {got} vs {want}");
    }
}
