//! What a frame shows: a reusable list of shaded primitives, a checkered ground plane, the sky and
//! the light.
//!
//! An env keeps one [`Scene`], calls [`Scene::clear`] each frame and pushes its primitives again;
//! the list keeps its capacity, so a frame allocates nothing once the scene has reached its size.

use nalgebra::{Isometry3, Point3, Unit, UnitQuaternion, Vector3};

/// Linear RGB in `[0, 1]` per channel.
pub type Rgb = [f64; 3];

/// Surface color and opacity. `alpha < 1` makes the primitive translucent: it is blended over the
/// opaque scene behind it (one layer: where translucent primitives overlap, the nearest one shows).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Material {
    pub rgb: Rgb,
    pub alpha: f64,
}

impl Material {
    pub const fn opaque(rgb: Rgb) -> Self {
        Material { rgb, alpha: 1.0 }
    }

    /// A see-through material, e.g. for a reference pose drawn as a ghost.
    pub const fn translucent(rgb: Rgb, alpha: f64) -> Self {
        Material { rgb, alpha }
    }

    pub(crate) fn is_translucent(&self) -> bool {
        self.alpha < 1.0
    }
}

/// The geometry of one primitive, in world coordinates (metres).
///
/// Axis conventions follow rapier's shapes: a cylinder's axis is its pose's local **y** axis.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Shape {
    Sphere {
        center: Point3<f64>,
        radius: f64,
    },
    /// The set of points within `radius` of the segment `a`–`b`.
    Capsule {
        a: Point3<f64>,
        b: Point3<f64>,
        radius: f64,
    },
    /// A box centred at the pose's origin with the given half extents along its local axes.
    Cuboid {
        pose: Isometry3<f64>,
        half_extents: Vector3<f64>,
    },
    /// A capped cylinder along the pose's local y axis, `2 * half_length` long.
    ///
    /// `stripes` alternating light and dark sectors in the angular coordinate (about the axis, on
    /// the side and on both caps) make its rotation visible; 0 draws it plain.
    Cylinder {
        pose: Isometry3<f64>,
        radius: f64,
        half_length: f64,
        stripes: u32,
    },
    /// An arrow from `from` to `to` (the tip): a shaft of `radius` and a cone head of twice that
    /// radius, e.g. for a push force.
    Arrow {
        from: Point3<f64>,
        to: Point3<f64>,
        radius: f64,
    },
}

/// One shaded primitive of a scene.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Primitive {
    pub shape: Shape,
    pub material: Material,
}

/// An infinite plane with a two-color checker, faded into the sky's horizon color with distance
/// (which also hides the checker's aliasing near the horizon).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ground {
    /// Any point of the plane.
    pub point: Point3<f64>,
    /// The side the camera is meant to be on.
    pub normal: Unit<Vector3<f64>>,
    /// Side of one checker square, in metres.
    pub tile: f64,
    pub colors: [Rgb; 2],
    /// Distances from the camera (metres) where the fog starts and where it hides the ground.
    pub fog: [f64; 2],
}

impl Ground {
    /// A grey checker of 0.5 m squares through `point` with the given up direction.
    pub fn checker(point: Point3<f64>, up: Vector3<f64>) -> Self {
        Ground {
            point,
            normal: Unit::new_normalize(up),
            tile: 0.5,
            colors: [[0.80, 0.80, 0.78], [0.58, 0.60, 0.62]],
            fog: [8.0, 40.0],
        }
    }
}

/// Sky gradient, directional light and ambient term.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Lighting {
    /// World up: orients the sky gradient and the hemisphere ambient.
    pub up: Unit<Vector3<f64>>,
    pub sky_zenith: Rgb,
    pub sky_horizon: Rgb,
    /// Direction *towards* the light.
    pub light: Unit<Vector3<f64>>,
    /// Fraction of a surface's color lit regardless of its orientation to the light, in `[0, 1]`.
    pub ambient: f64,
}

impl Lighting {
    /// A light blue sky and a light from above, slightly in front and to the side.
    pub fn daylight(up: Vector3<f64>) -> Self {
        let up = Unit::new_normalize(up);
        // Any fixed direction not parallel to `up` gives the light its tilt.
        let side = if up.x.abs() < 0.9 {
            Vector3::x()
        } else {
            Vector3::y()
        };
        let tilt = up.cross(&side);
        Lighting {
            up,
            sky_zenith: [0.36, 0.55, 0.82],
            sky_horizon: [0.82, 0.88, 0.94],
            light: Unit::new_normalize(up.into_inner() * 1.0 + side * 0.45 + tilt * 0.35),
            ambient: 0.35,
        }
    }
}

/// A list of primitives plus ground and lighting.
#[derive(Clone, Debug)]
pub struct Scene {
    pub primitives: Vec<Primitive>,
    pub ground: Option<Ground>,
    pub lighting: Lighting,
}

impl Scene {
    /// An empty scene with a checkered ground through the origin and daylight, for the world up
    /// direction `up` (e.g. `Vector3::y()` for y-up worlds).
    pub fn new(up: Vector3<f64>) -> Self {
        Scene {
            primitives: Vec::new(),
            ground: Some(Ground::checker(Point3::origin(), up)),
            lighting: Lighting::daylight(up),
        }
    }

    /// Removes the primitives, keeping the capacity, ground and lighting.
    pub fn clear(&mut self) {
        self.primitives.clear();
    }

    pub fn push(&mut self, shape: Shape, material: Material) {
        self.primitives.push(Primitive { shape, material });
    }

    pub fn sphere(&mut self, center: Point3<f64>, radius: f64, material: Material) {
        self.push(Shape::Sphere { center, radius }, material);
    }

    pub fn capsule(&mut self, a: Point3<f64>, b: Point3<f64>, radius: f64, material: Material) {
        self.push(Shape::Capsule { a, b, radius }, material);
    }

    /// A capsule given rapier's way: centred at the pose, its segment along the local y axis.
    pub fn capsule_pose(
        &mut self,
        pose: &Isometry3<f64>,
        half_height: f64,
        radius: f64,
        material: Material,
    ) {
        let a = pose * Point3::new(0.0, -half_height, 0.0);
        let b = pose * Point3::new(0.0, half_height, 0.0);
        self.capsule(a, b, radius, material);
    }

    pub fn cuboid(&mut self, pose: Isometry3<f64>, half_extents: Vector3<f64>, material: Material) {
        self.push(Shape::Cuboid { pose, half_extents }, material);
    }

    pub fn cylinder(
        &mut self,
        pose: Isometry3<f64>,
        radius: f64,
        half_length: f64,
        stripes: u32,
        material: Material,
    ) {
        self.push(
            Shape::Cylinder {
                pose,
                radius,
                half_length,
                stripes,
            },
            material,
        );
    }

    pub fn arrow(&mut self, from: Point3<f64>, to: Point3<f64>, radius: f64, material: Material) {
        self.push(Shape::Arrow { from, to, radius }, material);
    }

    /// Checks every number the renderer will use; the error names the primitive by index.
    pub(crate) fn validate(&self) -> Result<(), crate::render::RenderError> {
        use crate::render::RenderError;
        let finite_p = |p: &Point3<f64>| p.iter().all(|v| v.is_finite());
        let finite_pose = |q: &Isometry3<f64>| {
            q.translation.vector.iter().all(|v| v.is_finite())
                && q.rotation.coords.iter().all(|v| v.is_finite())
        };
        for (i, prim) in self.primitives.iter().enumerate() {
            let name = |field: &str| format!("primitives[{i}].{field}");
            let m = &prim.material;
            if !m.rgb.iter().all(|c| (0.0..=1.0).contains(c)) {
                return Err(RenderError::param(
                    name("material.rgb"),
                    format!("must be in [0, 1], got {:?}", m.rgb),
                ));
            }
            if !(m.alpha > 0.0 && m.alpha <= 1.0) {
                return Err(RenderError::param(
                    name("material.alpha"),
                    format!("must be in (0, 1], got {}", m.alpha),
                ));
            }
            let positive = |field: &str, v: f64| {
                if v.is_finite() && v > 0.0 {
                    Ok(())
                } else {
                    Err(RenderError::param(
                        name(field),
                        format!("must be finite and > 0, got {v}"),
                    ))
                }
            };
            let finite = |field: &str, ok: bool| {
                if ok {
                    Ok(())
                } else {
                    Err(RenderError::param(name(field), "must be finite"))
                }
            };
            match &prim.shape {
                Shape::Sphere { center, radius } => {
                    finite("center", finite_p(center))?;
                    positive("radius", *radius)?;
                }
                Shape::Capsule { a, b, radius } => {
                    finite("a", finite_p(a))?;
                    finite("b", finite_p(b))?;
                    positive("radius", *radius)?;
                }
                Shape::Cuboid { pose, half_extents } => {
                    finite("pose", finite_pose(pose))?;
                    for k in 0..3 {
                        positive("half_extents", half_extents[k])?;
                    }
                }
                Shape::Cylinder {
                    pose,
                    radius,
                    half_length,
                    ..
                } => {
                    finite("pose", finite_pose(pose))?;
                    positive("radius", *radius)?;
                    positive("half_length", *half_length)?;
                }
                Shape::Arrow { from, to, radius } => {
                    finite("from", finite_p(from))?;
                    finite("to", finite_p(to))?;
                    positive("radius", *radius)?;
                }
            }
        }
        if let Some(g) = &self.ground {
            if !(finite_p(&g.point) && g.normal.iter().all(|v| v.is_finite())) {
                return Err(RenderError::param(
                    "ground",
                    "point and normal must be finite",
                ));
            }
            if !(g.tile.is_finite() && g.tile > 0.0) {
                return Err(RenderError::param(
                    "ground.tile",
                    format!("must be finite and > 0, got {}", g.tile),
                ));
            }
            if !(g.fog[0] >= 0.0 && g.fog[1] > g.fog[0] && g.fog[1].is_finite()) {
                return Err(RenderError::param(
                    "ground.fog",
                    format!("must satisfy 0 <= start < end < inf, got {:?}", g.fog),
                ));
            }
        }
        let l = &self.lighting;
        if !(0.0..=1.0).contains(&l.ambient) {
            return Err(RenderError::param(
                "lighting.ambient",
                format!("must be in [0, 1], got {}", l.ambient),
            ));
        }
        if !(l.up.iter().all(|v| v.is_finite()) && l.light.iter().all(|v| v.is_finite())) {
            return Err(RenderError::param(
                "lighting",
                "up and light must be finite",
            ));
        }
        Ok(())
    }
}

/// Floats per primitive in [`Scene::export`]: the scene as plain data for viewers and recordings.
pub const EXPORT_ROW: usize = 15;

/// Primitive kinds in column 0 of an exported row.
pub mod export_kind {
    pub const SPHERE: f64 = 0.0;
    pub const CAPSULE: f64 = 1.0;
    pub const CUBOID: f64 = 2.0;
    pub const CYLINDER: f64 = 3.0;
    pub const ARROW: f64 = 4.0;
}

impl Primitive {
    /// One row `[kind, x, y, z, qw, qx, qy, qz, s0, s1, s2, r, g, b, alpha]`: a pose (position and
    /// unit quaternion, world frame) and sizes in the pose's frame, rapier's axis conventions:
    ///
    /// | kind | position | local y axis | s0, s1, s2 |
    /// |---|---|---|---|
    /// | 0 sphere | centre | — (identity) | radius, 0, 0 |
    /// | 1 capsule | segment midpoint | along `a → b` | radius, half segment length, 0 |
    /// | 2 cuboid | centre | pose | half extents |
    /// | 3 cylinder | centre | the axis | radius, half length, stripes |
    /// | 4 arrow | tail `from` | towards the tip | shaft radius, length, 0 |
    pub fn export_row(&self) -> [f64; EXPORT_ROW] {
        use export_kind::*;
        let (kind, p, q, s) = match &self.shape {
            Shape::Sphere { center, radius } => (
                SPHERE,
                *center,
                UnitQuaternion::identity(),
                [*radius, 0.0, 0.0],
            ),
            Shape::Capsule { a, b, radius } => (
                CAPSULE,
                nalgebra::center(a, b),
                y_towards(&(b - a)),
                [*radius, 0.5 * (b - a).norm(), 0.0],
            ),
            Shape::Cuboid { pose, half_extents } => (
                CUBOID,
                pose.translation.vector.into(),
                pose.rotation,
                [half_extents.x, half_extents.y, half_extents.z],
            ),
            Shape::Cylinder {
                pose,
                radius,
                half_length,
                stripes,
            } => (
                CYLINDER,
                pose.translation.vector.into(),
                pose.rotation,
                [*radius, *half_length, *stripes as f64],
            ),
            Shape::Arrow { from, to, radius } => (
                ARROW,
                *from,
                y_towards(&(to - from)),
                [*radius, (to - from).norm(), 0.0],
            ),
        };
        let m = &self.material;
        [
            kind, p.x, p.y, p.z, q.w, q.i, q.j, q.k, s[0], s[1], s[2], m.rgb[0], m.rgb[1],
            m.rgb[2], m.alpha,
        ]
    }
}

/// The rotation taking local y to `dir` (identity for a zero direction).
fn y_towards(dir: &Vector3<f64>) -> UnitQuaternion<f64> {
    UnitQuaternion::rotation_between(&Vector3::y(), dir).unwrap_or_else(|| {
        if dir.y < 0.0 {
            // Antiparallel: any half turn about an axis normal to y.
            UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI)
        } else {
            UnitQuaternion::identity()
        }
    })
}

impl Scene {
    /// Appends one [`Primitive::export_row`] per primitive to `out` (row-major, `EXPORT_ROW`
    /// floats each), in scene order.
    pub fn export(&self, out: &mut Vec<f64>) {
        out.reserve(self.primitives.len() * EXPORT_ROW);
        for p in &self.primitives {
            out.extend_from_slice(&p.export_row());
        }
    }
}

impl Primitive {
    /// The primitive an [`Primitive::export_row`] describes (a recorded episode played back); the
    /// error names the row's bad column.
    pub fn from_row(row: &[f64]) -> Result<Primitive, crate::render::RenderError> {
        use crate::render::RenderError;
        use export_kind::*;
        if row.len() != EXPORT_ROW {
            return Err(RenderError::param(
                "row",
                format!("must have {EXPORT_ROW} floats, got {}", row.len()),
            ));
        }
        if !row.iter().all(|v| v.is_finite()) {
            return Err(RenderError::param("row", "must be finite"));
        }
        let p = Point3::new(row[1], row[2], row[3]);
        let q = nalgebra::Quaternion::new(row[4], row[5], row[6], row[7]);
        if (q.norm() - 1.0).abs() > 1e-6 {
            return Err(RenderError::param(
                "row[4..8]",
                format!("must be a unit quaternion (w, x, y, z), norm {}", q.norm()),
            ));
        }
        let q = UnitQuaternion::from_quaternion(q);
        let pose = Isometry3::from_parts(p.coords.into(), q);
        let axis = q * Vector3::new(0.0, row[9], 0.0);
        let shape = match row[0] {
            SPHERE => Shape::Sphere {
                center: p,
                radius: row[8],
            },
            CAPSULE => Shape::Capsule {
                a: p - axis,
                b: p + axis,
                radius: row[8],
            },
            CUBOID => Shape::Cuboid {
                pose,
                half_extents: Vector3::new(row[8], row[9], row[10]),
            },
            CYLINDER => Shape::Cylinder {
                pose,
                radius: row[8],
                half_length: row[9],
                stripes: row[10].clamp(0.0, u32::MAX as f64) as u32,
            },
            ARROW => Shape::Arrow {
                from: p,
                to: p + axis,
                radius: row[8],
            },
            k => {
                return Err(RenderError::param(
                    "row[0]",
                    format!("must be a primitive kind 0..=4, got {k}"),
                ))
            }
        };
        Ok(Primitive {
            shape,
            material: Material {
                rgb: [row[11], row[12], row[13]],
                alpha: row[14],
            },
        })
    }
}
