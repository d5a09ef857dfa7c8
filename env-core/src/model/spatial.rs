//! Featherstone spatial algebra on 3-vector pairs.
//!
//! Motions and forces are kept as (linear, angular) pairs of 3-vectors rather than 6-vectors, so
//! that no code depends on an ordering; where a 6-vector is needed (Jacobian columns, momenta) the
//! order is linear first, as in Pinocchio.

use nalgebra::{Matrix3, Quaternion, UnitQuaternion, Vector3};

/// Skew-symmetric matrix of `v`, so that `skew(v) * w = v x w`.
#[inline]
pub fn skew(v: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -v.z, v.y, v.z, 0.0, -v.x, -v.y, v.x, 0.0)
}

/// A rigid transform `M = (R, p)` from a child frame to its parent: `x_parent = R x_child + p`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Se3 {
    pub rotation: Matrix3<f64>,
    pub translation: Vector3<f64>,
}

impl Default for Se3 {
    fn default() -> Self {
        Self::identity()
    }
}

impl Se3 {
    pub fn identity() -> Self {
        Self {
            rotation: Matrix3::identity(),
            translation: Vector3::zeros(),
        }
    }

    pub fn new(rotation: Matrix3<f64>, translation: Vector3<f64>) -> Self {
        Self {
            rotation,
            translation,
        }
    }

    /// URDF `<origin xyz rpy>`: the rotation is `Rz(yaw) Ry(pitch) Rx(roll)` (fixed axes x, y, z).
    pub fn from_xyz_rpy(xyz: [f64; 3], rpy: [f64; 3]) -> Self {
        let r = UnitQuaternion::from_euler_angles(rpy[0], rpy[1], rpy[2]);
        Self::new(*r.to_rotation_matrix().matrix(), Vector3::from(xyz))
    }

    /// From a unit quaternion given as (x, y, z, w); the caller normalises it.
    pub fn from_quat_xyzw(p: Vector3<f64>, q: [f64; 4]) -> Self {
        let uq = UnitQuaternion::new_unchecked(Quaternion::new(q[3], q[0], q[1], q[2]));
        Self::new(*uq.to_rotation_matrix().matrix(), p)
    }

    /// `self * other`: first `other`, then `self` (frames compose parent-to-child left to right).
    #[inline]
    pub fn compose(&self, other: &Se3) -> Se3 {
        Se3 {
            rotation: self.rotation * other.rotation,
            translation: self.rotation * other.translation + self.translation,
        }
    }

    #[inline]
    pub fn inverse(&self) -> Se3 {
        let rt = self.rotation.transpose();
        Se3 {
            rotation: rt,
            translation: -(rt * self.translation),
        }
    }

    #[inline]
    pub fn act_point(&self, x: &Vector3<f64>) -> Vector3<f64> {
        self.rotation * x + self.translation
    }

    /// Expresses a child-frame motion in the parent frame.
    #[inline]
    pub fn act_motion(&self, m: &Motion) -> Motion {
        let ang = self.rotation * m.ang;
        Motion {
            lin: self.rotation * m.lin + self.translation.cross(&ang),
            ang,
        }
    }

    /// Expresses a parent-frame motion in the child frame.
    #[inline]
    pub fn inv_act_motion(&self, m: &Motion) -> Motion {
        let rt = self.rotation.transpose();
        Motion {
            lin: rt * (m.lin - self.translation.cross(&m.ang)),
            ang: rt * m.ang,
        }
    }

    /// Expresses a child-frame force in the parent frame.
    #[inline]
    pub fn act_force(&self, f: &Force) -> Force {
        let lin = self.rotation * f.lin;
        Force {
            lin,
            ang: self.rotation * f.ang + self.translation.cross(&lin),
        }
    }

    /// Expresses a child-frame rigid-body inertia in the parent frame.
    #[inline]
    pub fn act_inertia(&self, i: &Inertia) -> Inertia {
        Inertia {
            mass: i.mass,
            com: self.act_point(&i.com),
            inertia_com: self.rotation * i.inertia_com * self.rotation.transpose(),
        }
    }
}

/// A spatial motion (twist or acceleration): linear part at the frame origin, angular part.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Motion {
    pub lin: Vector3<f64>,
    pub ang: Vector3<f64>,
}

impl Motion {
    pub const ZERO: Motion = Motion {
        lin: Vector3::new(0.0, 0.0, 0.0),
        ang: Vector3::new(0.0, 0.0, 0.0),
    };

    #[inline]
    pub fn new(lin: Vector3<f64>, ang: Vector3<f64>) -> Self {
        Self { lin, ang }
    }

    /// Motion cross product `self x m`.
    #[inline]
    pub fn cross_motion(&self, m: &Motion) -> Motion {
        Motion {
            lin: self.ang.cross(&m.lin) + self.lin.cross(&m.ang),
            ang: self.ang.cross(&m.ang),
        }
    }

    /// Force cross product `self x* f`.
    #[inline]
    pub fn cross_force(&self, f: &Force) -> Force {
        Force {
            lin: self.ang.cross(&f.lin),
            ang: self.ang.cross(&f.ang) + self.lin.cross(&f.lin),
        }
    }

    #[inline]
    pub fn dot(&self, f: &Force) -> f64 {
        self.lin.dot(&f.lin) + self.ang.dot(&f.ang)
    }

    #[inline]
    pub fn scale(&self, s: f64) -> Motion {
        Motion {
            lin: self.lin * s,
            ang: self.ang * s,
        }
    }
}

impl std::ops::Add for Motion {
    type Output = Motion;
    #[inline]
    fn add(self, o: Motion) -> Motion {
        Motion {
            lin: self.lin + o.lin,
            ang: self.ang + o.ang,
        }
    }
}

impl std::ops::AddAssign for Motion {
    #[inline]
    fn add_assign(&mut self, o: Motion) {
        self.lin += o.lin;
        self.ang += o.ang;
    }
}

/// A spatial force (wrench or momentum): force, and moment about the frame origin.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Force {
    pub lin: Vector3<f64>,
    pub ang: Vector3<f64>,
}

impl Force {
    pub const ZERO: Force = Force {
        lin: Vector3::new(0.0, 0.0, 0.0),
        ang: Vector3::new(0.0, 0.0, 0.0),
    };
}

impl std::ops::Add for Force {
    type Output = Force;
    #[inline]
    fn add(self, o: Force) -> Force {
        Force {
            lin: self.lin + o.lin,
            ang: self.ang + o.ang,
        }
    }
}

impl std::ops::AddAssign for Force {
    #[inline]
    fn add_assign(&mut self, o: Force) {
        self.lin += o.lin;
        self.ang += o.ang;
    }
}

impl std::ops::Sub for Force {
    type Output = Force;
    #[inline]
    fn sub(self, o: Force) -> Force {
        Force {
            lin: self.lin - o.lin,
            ang: self.ang - o.ang,
        }
    }
}

/// A rigid-body inertia: mass, centre of mass and rotational inertia about the centre of mass,
/// all in the frame the inertia is expressed in.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Inertia {
    pub mass: f64,
    pub com: Vector3<f64>,
    pub inertia_com: Matrix3<f64>,
}

impl Default for Inertia {
    fn default() -> Self {
        Self::ZERO
    }
}

impl Inertia {
    pub const ZERO: Inertia = Inertia {
        mass: 0.0,
        com: Vector3::new(0.0, 0.0, 0.0),
        inertia_com: Matrix3::new(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0),
    };

    /// Momentum of the body moving with twist `v`.
    #[inline]
    pub fn mul_motion(&self, v: &Motion) -> Force {
        let lin = (v.lin - self.com.cross(&v.ang)) * self.mass;
        Force {
            lin,
            ang: self.inertia_com * v.ang + self.com.cross(&lin),
        }
    }

    /// Combined inertia of two bodies expressed in the same frame.
    pub fn add(&self, o: &Inertia) -> Inertia {
        let mass = self.mass + o.mass;
        if mass <= 0.0 {
            return Inertia::ZERO;
        }
        let com = (self.com * self.mass + o.com * o.mass) / mass;
        let d1 = self.com - com;
        let d2 = o.com - com;
        let s1 = skew(&d1);
        let s2 = skew(&d2);
        Inertia {
            mass,
            com,
            inertia_com: self.inertia_com + o.inertia_com - s1 * s1 * self.mass - s2 * s2 * o.mass,
        }
    }

    /// Rotational inertia about the frame origin.
    pub fn inertia_origin(&self) -> Matrix3<f64> {
        let s = skew(&self.com);
        self.inertia_com - s * s * self.mass
    }

    /// Kinetic energy `v' I v / 2` of the body moving with twist `v`.
    #[inline]
    pub fn kinetic_energy(&self, v: &Motion) -> f64 {
        0.5 * v.dot(&self.mul_motion(v))
    }
}

/// A rigid-body inertia about the frame origin: mass `m`, first moment `h = m c` and rotational
/// inertia `I_o = I_c - m [c]^2` (Featherstone's form). Subtrees in one frame combine by plain
/// sums, so composite-inertia passes need no centre-of-mass shifts or divisions.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct InertiaAtOrigin {
    pub mass: f64,
    pub first_moment: Vector3<f64>,
    pub rotational: Matrix3<f64>,
}

impl Default for InertiaAtOrigin {
    fn default() -> Self {
        Self::ZERO
    }
}

impl InertiaAtOrigin {
    pub const ZERO: InertiaAtOrigin = InertiaAtOrigin {
        mass: 0.0,
        first_moment: Vector3::new(0.0, 0.0, 0.0),
        rotational: Matrix3::new(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0),
    };

    /// The child-frame inertia `i` expressed about the origin of the parent frame of `m`.
    #[inline]
    pub fn from_inertia(m: &Se3, i: &Inertia) -> InertiaAtOrigin {
        let c = m.act_point(&i.com);
        let r = &m.rotation;
        let j = &i.inertia_com;
        // R J R^T, symmetric: only the upper triangle is formed. URDF inertias are mostly given
        // in principal axes, where R J is a column scaling.
        let rj = if j.m12 == 0.0 && j.m13 == 0.0 && j.m23 == 0.0 {
            let mut rj = *r;
            rj.column_mut(0).scale_mut(j.m11);
            rj.column_mut(1).scale_mut(j.m22);
            rj.column_mut(2).scale_mut(j.m33);
            rj
        } else {
            r * j
        };
        let e = |a: usize, b: usize| rj.row(a).dot(&r.row(b));
        let (xx, yy, zz) = (e(0, 0), e(1, 1), e(2, 2));
        let (xy, xz, yz) = (e(0, 1), e(0, 2), e(1, 2));
        // Shifted to the origin: -m [c]^2 = m (|c|^2 1 - c c^T).
        let (mc, d) = (c * i.mass, i.mass * c.norm_squared());
        let rotational = Matrix3::new(
            xx + d - mc.x * c.x,
            xy - mc.x * c.y,
            xz - mc.x * c.z,
            xy - mc.x * c.y,
            yy + d - mc.y * c.y,
            yz - mc.y * c.z,
            xz - mc.x * c.z,
            yz - mc.y * c.z,
            zz + d - mc.z * c.z,
        );
        InertiaAtOrigin {
            mass: i.mass,
            first_moment: mc,
            rotational,
        }
    }

    /// The centre of mass, or the origin for a massless inertia.
    #[inline]
    pub fn com(&self) -> Vector3<f64> {
        if self.mass > 0.0 {
            self.first_moment / self.mass
        } else {
            Vector3::zeros()
        }
    }

    /// Momentum of the body moving with twist `v`.
    #[inline]
    pub fn mul_motion(&self, v: &Motion) -> Force {
        Force {
            lin: v.lin * self.mass - self.first_moment.cross(&v.ang),
            ang: self.rotational * v.ang + self.first_moment.cross(&v.lin),
        }
    }

    /// The same inertia as an [`Inertia`] (about its centre of mass).
    pub fn to_inertia(&self) -> Inertia {
        let c = self.com();
        let s = skew(&c);
        Inertia {
            mass: self.mass,
            com: c,
            inertia_com: self.rotational + s * s * self.mass,
        }
    }
}

impl std::ops::AddAssign for InertiaAtOrigin {
    #[inline]
    fn add_assign(&mut self, o: InertiaAtOrigin) {
        self.mass += o.mass;
        self.first_moment += o.first_moment;
        self.rotational += o.rotational;
    }
}
