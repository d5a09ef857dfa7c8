//! Random step-1 problems for tests and benchmarks: contact points at the corners of one or two
//! foot soles at random poses (normals near vertical, targets around body weight), and random G.

use env_core::rng::Rng;
use nalgebra::{DMatrix, Matrix3, Rotation3, Vector3, Vector6};

/// Body mass of the targets (kg) and gravity (m/s²).
pub const MASS: f64 = 65.0;
const GRAVITY: f64 = 9.81;

/// One problem: G (6 × 3N), friction coefficient and target wrench.
#[derive(Clone, Debug)]
pub struct Problem {
    pub g: DMatrix<f64>,
    pub mu: f64,
    pub w: Vector6<f64>,
}

/// G columns of one contact point: [E; [p×]E] with E = [n, t1, t2] (spec §8.1; the base frame's
/// wrench about its origin, so J_C[:, 0:6]ᵀ is the identity here).
pub fn point_columns(g: &mut DMatrix<f64>, i: usize, p: &Vector3<f64>, frame: &Matrix3<f64>) {
    for k in 0..3 {
        let e = frame.column(k);
        let m = p.cross(&e.into_owned());
        for r in 0..3 {
            g[(r, 3 * i + k)] = e[r];
            g[(3 + r, 3 * i + k)] = m[r];
        }
    }
}

/// An orthonormal contact frame [n, t1, t2] with normal `n`.
pub fn contact_frame(n: &Vector3<f64>) -> Matrix3<f64> {
    let n = n.normalize();
    let helper = if n.x.abs() < 0.9 {
        Vector3::x()
    } else {
        Vector3::y()
    };
    let t1 = n.cross(&helper).normalize();
    let t2 = n.cross(&t1);
    Matrix3::from_columns(&[n, t1, t2])
}

/// G of `feet` (1 or 2) soles, 4 corners each (0.22 m × 0.10 m), about a base 0.9 m above the
/// ground; each sole is yawed at random and tilted by up to ~8°, and the feet stand apart.
pub fn foot_soles(rng: &mut Rng, feet: usize) -> DMatrix<f64> {
    let mut g = DMatrix::zeros(6, 12 * feet);
    for foot in 0..feet {
        let side = if feet == 1 {
            0.0
        } else if foot == 0 {
            0.1
        } else {
            -0.1
        };
        let center = Vector3::new(
            rng.uniform_in(-0.15, 0.15),
            side + rng.uniform_in(-0.05, 0.05),
            -0.9 + rng.uniform_in(-0.05, 0.05),
        );
        let tilt = Rotation3::from_euler_angles(
            rng.uniform_in(-0.14, 0.14),
            rng.uniform_in(-0.14, 0.14),
            rng.uniform_in(-0.5, 0.5),
        );
        let frame = contact_frame(&(tilt * Vector3::z()));
        for (c, (dx, dy)) in [(0.13, 0.05), (0.13, -0.05), (-0.09, 0.05), (-0.09, -0.05)]
            .into_iter()
            .enumerate()
        {
            let p = center + tilt * Vector3::new(dx, dy, 0.0);
            point_columns(&mut g, 4 * foot + c, &p, &frame);
        }
    }
    g
}

/// G of `n` contact points at random positions (within 0.5 m) with random normals.
pub fn random_points(rng: &mut Rng, n: usize) -> DMatrix<f64> {
    let mut g = DMatrix::zeros(6, 3 * n);
    for i in 0..n {
        let p = Vector3::from_fn(|_, _| rng.uniform_in(-0.5, 0.5));
        let normal = Vector3::from_fn(|_, _| rng.normal());
        point_columns(&mut g, i, &p, &contact_frame(&normal));
    }
    g
}

/// A random point of the friction cone with normal force in [0, f_max).
pub fn cone_force(rng: &mut Rng, mu: f64, f_max: f64) -> [f64; 3] {
    let f1 = rng.uniform_in(0.0, f_max);
    let r = mu * f1 * rng.uniform().sqrt();
    let phi = rng.uniform_in(0.0, std::f64::consts::TAU);
    [f1, r * phi.cos(), r * phi.sin()]
}

/// Body weight plus a random acceleration (up to ~0.5 g) and moment: often reachable, often not.
pub fn weight_wrench(rng: &mut Rng) -> Vector6<f64> {
    let a = Vector3::from_fn(|_, _| rng.uniform_in(-5.0, 5.0));
    let force = MASS * (a + Vector3::new(0.0, 0.0, GRAVITY));
    let moment = Vector3::from_fn(|_, _| rng.uniform_in(-60.0, 60.0));
    Vector6::new(force.x, force.y, force.z, moment.x, moment.y, moment.z)
}

/// G f for random cone forces of total about body weight: a reachable target.
pub fn reachable_wrench(rng: &mut Rng, g: &DMatrix<f64>, mu: f64) -> Vector6<f64> {
    let n = g.ncols() / 3;
    let f_max = 2.0 * MASS * GRAVITY / n as f64;
    let mut w = Vector6::zeros();
    for i in 0..n {
        let f = cone_force(rng, mu, f_max);
        for k in 0..3 {
            w += Vector6::from_iterator(g.column(3 * i + k).iter().copied()) * f[k];
        }
    }
    w
}

/// The test mix, by index: foot soles (one or two feet, 4 or 8 points) and random points (2 to 8),
/// with reachable, weight-like and Gaussian targets.
pub fn mixed(rng: &mut Rng, index: usize) -> Problem {
    let mu = rng.uniform_in(0.3, 1.0);
    let g = match index % 4 {
        0 => foot_soles(rng, 1),
        1 => foot_soles(rng, 2),
        _ => random_points(rng, 2 + (index / 4) % 7),
    };
    let w = match (index / 2) % 3 {
        0 => reachable_wrench(rng, &g, mu),
        1 => weight_wrench(rng),
        _ => Vector6::from_fn(|_, _| rng.normal()) * MASS * GRAVITY,
    };
    Problem { g, mu, w }
}
