//! The skeleton of a motion: named joints in a tree, with rest offsets in geta's world axes.
//!
//! Every format is converted on load to geta's axes (x forward, y left, z up) and to metres. The
//! rest pose is the pose with every local rotation at identity; a joint's frame is then parallel
//! to the world frame (BVH and ASF/AMC define it so, and the DeepMimic URDF has all joint `rpy` at 0).
//! Rest poses differ between sources (the CMU skeletons rest in a T-pose, the iClone dummy has its
//! limbs pointing up), so consumers must use the frame data, never assume identity means standing.

use nalgebra::{UnitQuaternion, Vector3};

/// What a joint can do in its source file. Rotations are always stored as full quaternions in
/// [`super::Motion`]; this records the source's parameterisation for a retargeter.
#[derive(Clone, Debug, PartialEq)]
pub enum JointDof {
    /// The root: 3 translations and 3 rotations.
    Free,
    /// Three rotation channels, composed in `order` (source axis letters, applied left to right
    /// as `R = R_a R_b R_c` for BVH's "Zrotation Yrotation Xrotation" = "ZYX").
    Ball { order: String },
    /// Rotation channels about a subset of the source axes (ASF `dof rx rz`).
    Partial { axes: String },
    /// One rotation about a fixed axis, given in geta axes (DeepMimic knees and elbows).
    Hinge { axis: Vector3<f64> },
    /// No motion: ASF bones without dof, BVH end sites, shipped marker sites.
    Fixed,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Joint {
    pub name: String,
    /// Index of the parent joint; `None` only for the root (index 0).
    pub parent: Option<usize>,
    /// Position of this joint in its parent's frame at rest, in metres, geta axes.
    pub offset: Vector3<f64>,
    pub dof: JointDof,
}

/// Joints in topological order: index 0 is the root and every parent precedes its children.
#[derive(Clone, Debug, PartialEq)]
pub struct Skeleton {
    pub joints: Vec<Joint>,
}

impl Skeleton {
    pub fn len(&self) -> usize {
        self.joints.len()
    }

    pub fn is_empty(&self) -> bool {
        self.joints.is_empty()
    }

    pub fn index(&self, name: &str) -> Option<usize> {
        self.joints.iter().position(|j| j.name == name)
    }

    pub fn names(&self) -> impl Iterator<Item = &str> {
        self.joints.iter().map(|j| j.name.as_str())
    }

    pub fn parent(&self, joint: usize) -> Option<usize> {
        self.joints[joint].parent
    }

    /// Distance from a joint to its parent at rest: the length of the parent's bone.
    pub fn bone_length(&self, joint: usize) -> f64 {
        self.joints[joint].offset.norm()
    }

    /// Whether `ancestor` is on the path from `joint` to the root (a joint is its own ancestor).
    pub fn is_ancestor(&self, ancestor: usize, joint: usize) -> bool {
        let mut j = Some(joint);
        while let Some(k) = j {
            if k == ancestor {
                return true;
            }
            j = self.joints[k].parent;
        }
        false
    }
}

/// The change of axes from a source format to geta's (x forward, y left, z up), as a rotation
/// `C`: a vector is converted by `C v`, a rotation by `C R Cᵀ`.
#[derive(Clone, Copy, Debug)]
pub struct AxesConversion {
    c: UnitQuaternion<f64>,
}

impl AxesConversion {
    /// CMU data (BVH and ASF/AMC, both variants): +Y up, the subject faces +Z, its left is +X.
    /// geta (x, y, z) = source (z, x, y).
    pub fn y_up_z_forward() -> Self {
        Self::from_columns(
            Vector3::new(0.0, 1.0, 0.0),
            Vector3::new(0.0, 0.0, 1.0),
            Vector3::new(1.0, 0.0, 0.0),
        )
    }

    /// DeepMimic: +Y up, forward +X, the character's right +Z. geta (x, y, z) = source (x, −z, y).
    pub fn y_up_x_forward() -> Self {
        Self::from_columns(
            Vector3::new(1.0, 0.0, 0.0),
            Vector3::new(0.0, 0.0, 1.0),
            Vector3::new(0.0, -1.0, 0.0),
        )
    }

    /// `cx, cy, cz`: the geta-axes images of the source's x, y and z unit vectors.
    fn from_columns(cx: Vector3<f64>, cy: Vector3<f64>, cz: Vector3<f64>) -> Self {
        let m = nalgebra::Matrix3::from_columns(&[cx, cy, cz]);
        let r = nalgebra::Rotation3::from_matrix_unchecked(m);
        AxesConversion {
            c: UnitQuaternion::from_rotation_matrix(&r),
        }
    }

    pub fn vector(&self, v: Vector3<f64>) -> Vector3<f64> {
        self.c * v
    }

    pub fn rotation(&self, r: UnitQuaternion<f64>) -> UnitQuaternion<f64> {
        self.c * r * self.c.inverse()
    }
}

/// Rotation about one source axis letter (`'X'`, `'Y'` or `'Z'`, case-insensitive) by `angle` rad.
pub(crate) fn axis_rotation(axis: char, angle: f64) -> Option<UnitQuaternion<f64>> {
    let a = match axis.to_ascii_uppercase() {
        'X' => Vector3::x_axis(),
        'Y' => Vector3::y_axis(),
        'Z' => Vector3::z_axis(),
        _ => return None,
    };
    Some(UnitQuaternion::from_axis_angle(&a, angle))
}
