//! The CPU ray caster: owns its frame buffers and turns a [`Scene`] seen by a [`Camera`] into an
//! `H × W × 3` RGB frame.
//!
//! A frame is made in four passes over each band of rows, each pixel independent of the others
//! (so the result does not depend on how the rows are split or on the thread count):
//! 1. visibility: the ground's depth initialises the z-buffer, then each opaque primitive tests
//!    only the pixels inside its projected bounding rectangle and keeps the nearest hit and its id;
//! 2. the same for translucent primitives into a second buffer, in front of the opaque depth;
//! 3. contact shadows: each opaque primitive near the ground darkens the ground pixels around the
//!    projection of its bounding spheres along the light (a soft blob, not a cast shadow);
//! 4. shading: sky gradient, fogged ground checker, or Lambert + hemisphere-ambient on the visible
//!    primitive, with the nearest translucent surface blended over it.

use super::camera::{Basis, Camera};
use super::error::{check_size, RenderError};
use super::geom::{BoundSphere, Capsule, Cone, Cuboid, Cylinder, Sphere, NEAR};
use super::scene::{Ground, Lighting, Material, Rgb, Scene, Shape};
use nalgebra::{Point3, Vector3};
use rayon::prelude::*;

type V = Vector3<f64>;

const SKY: u32 = u32::MAX;
const GROUND: u32 = u32::MAX - 1;
/// Rows per band when the frame is split over threads.
const BAND_ROWS: usize = 16;
/// Brightness of a cylinder's dark stripes relative to its light ones.
const STRIPE_DARK: f64 = 0.55;

/// What a pixel shows, ignoring translucent primitives.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PixelHit {
    Sky,
    Ground,
    /// The index of the primitive in [`Scene::primitives`].
    Primitive(usize),
}

#[derive(Clone, Copy, Debug)]
enum Geom {
    Sphere(Sphere),
    Capsule(Capsule),
    Cuboid(Cuboid),
    Cylinder(Cylinder),
    Cone(Cone),
}

impl Geom {
    fn bounds(&self) -> [BoundSphere; 2] {
        match self {
            Geom::Sphere(g) => g.bounds(),
            Geom::Capsule(g) => g.bounds(),
            Geom::Cuboid(g) => g.bounds(),
            Geom::Cylinder(g) => g.bounds(),
            Geom::Cone(g) => g.bounds(),
        }
    }
}

/// Screen rectangle, half-open: columns `x0..x1`, rows `y0..y1`.
#[derive(Clone, Copy, Debug)]
struct Rect {
    x0: usize,
    x1: usize,
    y0: usize,
    y1: usize,
}

/// A primitive made ready for one frame: camera-relative geometry, its screen rectangle and the
/// index of the scene primitive it came from (an arrow gives two).
#[derive(Clone, Copy, Debug)]
struct Prepared {
    geom: Geom,
    rect: Rect,
    material: Material,
    source: usize,
}

/// A soft contact shadow on the ground: the segment `a`–`b` (camera-relative, in the ground
/// plane) is the light-direction projection of an opaque primitive's bounding spheres; the ground
/// within `radius` of it is darkened by up to `strength`.
#[derive(Clone, Copy, Debug)]
struct Shadow {
    a: V,
    b: V,
    radius: f64,
    strength: f64,
    rect: Rect,
}

/// Darkest a contact shadow makes the ground (fraction of light removed).
const SHADOW_STRENGTH: f64 = 0.45;

/// Everything the passes read, fixed for one frame.
struct Frame<'a> {
    width: usize,
    basis: Basis,
    eye: Point3<f64>,
    xs: &'a [f64],
    ys: &'a [f64],
    ground: Option<Ground>,
    /// The checker's grid directions in the ground plane.
    ground_axes: (V, V),
    /// The two checker colors lit once: the plane has one normal, so one Lambert factor.
    ground_colors: [Rgb; 2],
    lighting: Lighting,
    opaque: &'a [Prepared],
    translucent: &'a [Prepared],
    shadows: &'a [Shadow],
}

/// A CPU renderer with fixed frame size. It owns all its buffers: after the first frame (and once
/// the scene has stopped growing) rendering allocates nothing.
#[derive(Debug)]
pub struct Renderer {
    width: usize,
    height: usize,
    parallel: bool,
    rgb: Vec<u8>,
    depth: Vec<f64>,
    ids: Vec<u32>,
    ghost_depth: Vec<f64>,
    ghost_ids: Vec<u32>,
    /// Fraction of light reaching each ground pixel (contact shadows).
    ground_light: Vec<f64>,
    /// Image-plane offsets of the pixel centres per column and per row (units of the focal length).
    xs: Vec<f64>,
    ys: Vec<f64>,
    opaque: Vec<Prepared>,
    translucent: Vec<Prepared>,
    shadows: Vec<Shadow>,
    /// Tests switch culling off to compare with every ray tested against every primitive.
    #[cfg(test)]
    cull: bool,
}

impl Renderer {
    /// The default frame side of the envs' `rgb_array` mode.
    pub const DEFAULT_SIZE: usize = 480;

    /// A renderer for `width × height` frames; each side must be in `1..=MAX_SIDE`.
    pub fn new(width: usize, height: usize) -> Result<Renderer, RenderError> {
        check_size(width, height)?;
        let n = width * height;
        Ok(Renderer {
            width,
            height,
            parallel: false,
            rgb: vec![0; n * 3],
            depth: vec![0.0; n],
            ids: vec![SKY; n],
            ghost_depth: vec![0.0; n],
            ghost_ids: vec![SKY; n],
            ground_light: vec![1.0; n],
            xs: vec![0.0; width],
            ys: vec![0.0; height],
            opaque: Vec::new(),
            translucent: Vec::new(),
            shadows: Vec::new(),
            #[cfg(test)]
            cull: true,
        })
    }

    pub fn width(&self) -> usize {
        self.width
    }

    pub fn height(&self) -> usize {
        self.height
    }

    /// Splits frames into bands of rows rendered on rayon's pool. The frame is bit-identical either
    /// way; off by default because vectorised envs already use the cores.
    pub fn set_parallel(&mut self, parallel: bool) {
        self.parallel = parallel;
    }

    #[cfg(test)]
    pub(super) fn set_culling(&mut self, cull: bool) {
        self.cull = cull;
    }

    /// Addresses and capacities of every buffer, to check that frames do not reallocate.
    #[cfg(test)]
    pub(super) fn buffer_fingerprint(&self) -> [(usize, usize); 11] {
        [
            (self.rgb.as_ptr() as usize, self.rgb.capacity()),
            (self.depth.as_ptr() as usize, self.depth.capacity()),
            (self.ids.as_ptr() as usize, self.ids.capacity()),
            (
                self.ghost_depth.as_ptr() as usize,
                self.ghost_depth.capacity(),
            ),
            (self.ghost_ids.as_ptr() as usize, self.ghost_ids.capacity()),
            (self.xs.as_ptr() as usize, self.xs.capacity()),
            (self.ys.as_ptr() as usize, self.ys.capacity()),
            (self.opaque.as_ptr() as usize, self.opaque.capacity()),
            (
                self.translucent.as_ptr() as usize,
                self.translucent.capacity(),
            ),
            (
                self.ground_light.as_ptr() as usize,
                self.ground_light.capacity(),
            ),
            (self.shadows.as_ptr() as usize, self.shadows.capacity()),
        ]
    }

    /// The last frame: row-major `height × width × 3` RGB.
    pub fn frame(&self) -> &[u8] {
        &self.rgb
    }

    /// What pixel (column `x`, row `y`) of the last frame shows, ignoring translucent primitives.
    pub fn pixel_hit(&self, x: usize, y: usize) -> Option<PixelHit> {
        if x >= self.width || y >= self.height {
            return None;
        }
        Some(match self.ids[y * self.width + x] {
            SKY => PixelHit::Sky,
            GROUND => PixelHit::Ground,
            k => PixelHit::Primitive(self.opaque[k as usize].source),
        })
    }

    /// Renders `scene` as seen by `camera` and returns the frame (see [`Renderer::frame`]).
    pub fn render(&mut self, scene: &Scene, camera: &Camera) -> Result<&[u8], RenderError> {
        scene.validate()?;
        let basis = camera.basis()?;
        let (w, h) = (self.width, self.height);
        // Focal length in pixels from the vertical field of view.
        let focal = 0.5 * h as f64 / (0.5 * camera.fovy).tan();
        for (i, x) in self.xs.iter_mut().enumerate() {
            *x = (i as f64 + 0.5 - 0.5 * w as f64) / focal;
        }
        for (j, y) in self.ys.iter_mut().enumerate() {
            *y = (0.5 * h as f64 - j as f64 - 0.5) / focal;
        }
        self.prepare(scene, camera.eye, &basis, focal);
        self.prepare_shadows(scene, camera.eye, &basis, focal);

        let frame = Frame {
            width: w,
            basis,
            eye: camera.eye,
            xs: &self.xs,
            ys: &self.ys,
            ground: scene.ground,
            ground_axes: scene
                .ground
                .map(|g| plane_axes(&g.normal))
                .unwrap_or((V::x(), V::y())),
            ground_colors: scene
                .ground
                .map(|g| {
                    // The side of the plane the eye is on is the side every ground hit faces.
                    let n = g.normal.into_inner();
                    let n = if (camera.eye - g.point).dot(&n) < 0.0 {
                        -n
                    } else {
                        n
                    };
                    g.colors.map(|c| lit(c, 1.0, &n, &scene.lighting))
                })
                .unwrap_or_default(),
            lighting: scene.lighting,
            opaque: &self.opaque,
            translucent: &self.translucent,
            shadows: &self.shadows,
        };
        let band = BAND_ROWS * w;
        if self.parallel {
            self.depth
                .par_chunks_mut(band)
                .zip(self.ids.par_chunks_mut(band))
                .zip(self.ghost_depth.par_chunks_mut(band))
                .zip(self.ghost_ids.par_chunks_mut(band))
                .zip(self.ground_light.par_chunks_mut(band))
                .zip(self.rgb.par_chunks_mut(band * 3))
                .enumerate()
                .for_each(|(k, (((((depth, ids), gd), gi), gl), rgb))| {
                    frame.band(k * BAND_ROWS, depth, ids, gd, gi, gl, rgb)
                });
        } else {
            frame.band(
                0,
                &mut self.depth,
                &mut self.ids,
                &mut self.ghost_depth,
                &mut self.ghost_ids,
                &mut self.ground_light,
                &mut self.rgb,
            );
        }
        Ok(&self.rgb)
    }

    /// Converts the scene's primitives to camera-relative form with their screen rectangles,
    /// dropping those entirely off screen.
    fn prepare(&mut self, scene: &Scene, eye: Point3<f64>, basis: &Basis, focal: f64) {
        self.opaque.clear();
        self.translucent.clear();
        let rel = |p: &Point3<f64>| p - eye;
        for (source, prim) in scene.primitives.iter().enumerate() {
            let mut emit = |geom: Geom| {
                let Some(rect) = screen_rect(&geom.bounds(), basis, focal, self.width, self.height)
                else {
                    return;
                };
                #[cfg(test)]
                let rect = if self.cull {
                    rect
                } else {
                    Rect {
                        x0: 0,
                        x1: self.width,
                        y0: 0,
                        y1: self.height,
                    }
                };
                let p = Prepared {
                    geom,
                    rect,
                    material: prim.material,
                    source,
                };
                if prim.material.is_translucent() {
                    self.translucent.push(p);
                } else {
                    self.opaque.push(p);
                }
            };
            match &prim.shape {
                Shape::Sphere { center, radius } => {
                    emit(Geom::Sphere(Sphere::new(rel(center), *radius)))
                }
                Shape::Capsule { a, b, radius } => {
                    emit(Geom::Capsule(Capsule::new(rel(a), rel(b), *radius)))
                }
                Shape::Cuboid { pose, half_extents } => emit(Geom::Cuboid(Cuboid::new(
                    pose.translation.vector - eye.coords,
                    *pose.rotation.to_rotation_matrix().matrix(),
                    *half_extents,
                ))),
                Shape::Cylinder {
                    pose,
                    radius,
                    half_length,
                    stripes,
                } => {
                    let a = pose * Point3::new(0.0, -half_length, 0.0);
                    let b = pose * Point3::new(0.0, *half_length, 0.0);
                    emit(Geom::Cylinder(Cylinder::new(
                        rel(&a),
                        rel(&b),
                        *radius,
                        *pose.rotation.to_rotation_matrix().matrix(),
                        *stripes,
                    )))
                }
                Shape::Arrow { from, to, radius } => {
                    let axis = to - from;
                    let len = axis.norm();
                    if len < 1e-9 {
                        continue;
                    }
                    let w = axis / len;
                    let head = (5.0 * radius).min(0.4 * len);
                    let base = to - w * head;
                    if len - head > 1e-9 {
                        // The shaft needs no texture; its rotation is irrelevant.
                        emit(Geom::Cylinder(Cylinder::new(
                            rel(from),
                            rel(&base),
                            *radius,
                            nalgebra::Matrix3::identity(),
                            0,
                        )));
                    }
                    emit(Geom::Cone(Cone::new(rel(to), -w, head, 2.0 * radius)));
                }
            }
        }
    }
}

impl Renderer {
    /// One contact shadow per opaque primitive near the ground: its bounding spheres projected
    /// along the light onto the plane, fading out as the primitive rises above the ground.
    fn prepare_shadows(&mut self, scene: &Scene, eye: Point3<f64>, basis: &Basis, focal: f64) {
        self.shadows.clear();
        let Some(g) = &scene.ground else {
            return;
        };
        let n = g.normal.into_inner();
        let l = scene.lighting.light.into_inner();
        let ln = l.dot(&n);
        if ln < 0.05 {
            return; // light at or below the horizon: shadows would stretch to infinity
        }
        let p0 = g.point - eye;
        for p in &self.opaque {
            let [(c1, r1), (c2, r2)] = p.geom.bounds();
            let r = r1.max(r2);
            let (h1, h2) = ((c1 - p0).dot(&n), (c2 - p0).dot(&n));
            // Gap between the primitive's lowest bounding point and the ground.
            let gap = (h1 - r1).min(h2 - r2).max(0.0);
            let fade = 1.0 - gap / (4.0 * r + 0.3);
            if fade <= 0.0 || h1.max(h2) < 0.0 {
                continue;
            }
            let a = c1 - l * (h1 / ln);
            let b = c2 - l * (h2 / ln);
            let radius = 1.3 * r + 0.3 * gap;
            let Some(rect) = screen_rect(
                &[(a, radius), (b, radius)],
                basis,
                focal,
                self.width,
                self.height,
            ) else {
                continue;
            };
            #[cfg(test)]
            let rect = if self.cull {
                rect
            } else {
                Rect {
                    x0: 0,
                    x1: self.width,
                    y0: 0,
                    y1: self.height,
                }
            };
            self.shadows.push(Shadow {
                a,
                b,
                radius,
                strength: SHADOW_STRENGTH * fade,
                rect,
            });
        }
    }
}

/// The pixels whose rays can meet the union of the bounding spheres, or `None` if off screen.
fn screen_rect(
    spheres: &[BoundSphere; 2],
    basis: &Basis,
    focal: f64,
    width: usize,
    height: usize,
) -> Option<Rect> {
    let (mut xlo, mut xhi, mut ylo, mut yhi) = (
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
    );
    for (c, r) in spheres {
        let z = c.dot(&basis.forward);
        if z + r <= NEAR {
            continue; // wholly behind the eye
        }
        if z - r <= NEAR {
            // Straddles the eye plane: its projection is unbounded.
            xlo = f64::NEG_INFINITY;
            xhi = f64::INFINITY;
            ylo = f64::NEG_INFINITY;
            yhi = f64::INFINITY;
            continue;
        }
        let (lo, hi) = tangent_range(c.dot(&basis.right), z, *r);
        xlo = xlo.min(lo);
        xhi = xhi.max(hi);
        let (lo, hi) = tangent_range(c.dot(&basis.up), z, *r);
        ylo = ylo.min(lo);
        yhi = yhi.max(hi);
    }
    if xlo > xhi {
        return None;
    }
    // Pixel i's ray has x' = (i + 0.5 - W/2)/f; one pixel of margin absorbs rounding.
    let (w, h) = (width as f64, height as f64);
    let col = |x: f64| x * focal + 0.5 * w - 0.5;
    let row = |y: f64| 0.5 * h - 0.5 - y * focal;
    let x0 = (col(xlo).ceil() - 1.0).clamp(0.0, w);
    let x1 = (col(xhi).floor() + 2.0).clamp(0.0, w);
    let y0 = (row(yhi).ceil() - 1.0).clamp(0.0, h);
    let y1 = (row(ylo).floor() + 2.0).clamp(0.0, h);
    if x0 >= x1 || y0 >= y1 {
        return None;
    }
    Some(Rect {
        x0: x0 as usize,
        x1: x1 as usize,
        y0: y0 as usize,
        y1: y1 as usize,
    })
}

/// The range of `x/z` over a circle of radius `r` centred at `(x, z)`, `z > r`: the slopes of its
/// two tangents through the origin.
fn tangent_range(x: f64, z: f64, r: f64) -> (f64, f64) {
    let s = (x * x + z * z - r * r).max(0.0).sqrt();
    (
        (x * s - r * z) / (z * s + x * r),
        (x * s + r * z) / (z * s - x * r),
    )
}

impl Frame<'_> {
    #[inline(always)]
    fn ray(&self, i: usize, j: usize) -> (V, f64) {
        let (x, y) = (self.xs[i], self.ys[j]);
        let b = &self.basis;
        (b.forward + b.right * x + b.up * y, 1.0 + x * x + y * y)
    }

    /// Renders rows `row0..` (as many as `depth` holds) into the band's slices.
    fn band(
        &self,
        row0: usize,
        depth: &mut [f64],
        ids: &mut [u32],
        ghost_depth: &mut [f64],
        ghost_ids: &mut [u32],
        ground_light: &mut [f64],
        rgb: &mut [u8],
    ) {
        let w = self.width;
        let rows = depth.len() / w;
        self.init_ground(row0, rows, depth, ids);
        for (k, p) in self.opaque.iter().enumerate() {
            self.visibility(p, k as u32, row0, rows, depth, ids, None);
        }
        ground_light.fill(1.0);
        for s in self.shadows {
            self.shadow(s, row0, rows, depth, ids, ground_light);
        }
        let ghosts = !self.translucent.is_empty();
        if ghosts {
            ghost_ids.fill(SKY);
            ghost_depth.fill(f64::INFINITY);
            for (k, p) in self.translucent.iter().enumerate() {
                self.visibility(
                    p,
                    k as u32,
                    row0,
                    rows,
                    ghost_depth,
                    ghost_ids,
                    Some(&*depth),
                );
            }
        }
        for jj in 0..rows {
            let j = row0 + jj;
            for i in 0..w {
                let idx = jj * w + i;
                let (d, dd) = self.ray(i, j);
                let mut c =
                    self.shade(ids[idx], self.opaque, depth[idx], &d, dd, ground_light[idx]);
                if ghosts && ghost_ids[idx] != SKY {
                    let g = &self.translucent[ghost_ids[idx] as usize];
                    let gc = self.shade(
                        ghost_ids[idx],
                        self.translucent,
                        ghost_depth[idx],
                        &d,
                        dd,
                        1.0,
                    );
                    let a = g.material.alpha;
                    for ch in 0..3 {
                        c[ch] = a * gc[ch] + (1.0 - a) * c[ch];
                    }
                }
                let px = &mut rgb[idx * 3..idx * 3 + 3];
                for ch in 0..3 {
                    px[ch] = (c[ch].clamp(0.0, 1.0) * 255.0 + 0.5) as u8;
                }
            }
        }
    }

    /// Darkens the ground pixels of this band within a shadow's radius of its segment.
    fn shadow(
        &self,
        s: &Shadow,
        row0: usize,
        rows: usize,
        depth: &[f64],
        ids: &[u32],
        light: &mut [f64],
    ) {
        let j0 = s.rect.y0.max(row0);
        let j1 = s.rect.y1.min(row0 + rows);
        let ab = s.b - s.a;
        let abab = ab.norm_squared().max(1e-300);
        let w = self.width;
        for j in j0..j1 {
            for i in s.rect.x0..s.rect.x1 {
                let idx = (j - row0) * w + i;
                if ids[idx] != GROUND {
                    continue;
                }
                let (d, _) = self.ray(i, j);
                let q = d * depth[idx] - s.a;
                let u = (q.dot(&ab) / abab).clamp(0.0, 1.0);
                let x = (q - ab * u).norm() / s.radius;
                // Full strength within half the radius, fading linearly to the rim.
                let f = ((1.0 - x) * 2.0).clamp(0.0, 1.0);
                light[idx] *= 1.0 - s.strength * f;
            }
        }
    }

    fn init_ground(&self, row0: usize, rows: usize, depth: &mut [f64], ids: &mut [u32]) {
        let w = self.width;
        let Some(g) = &self.ground else {
            depth.fill(f64::INFINITY);
            ids.fill(SKY);
            return;
        };
        let n = g.normal.into_inner();
        // Depth to the plane along d: t = ((P0 − eye)·n) / (d·n), and d·n is affine in (x, y).
        let num = (g.point - self.eye).dot(&n);
        let (fn_, rn, un) = (
            self.basis.forward.dot(&n),
            self.basis.right.dot(&n),
            self.basis.up.dot(&n),
        );
        for jj in 0..rows {
            let rowdn = fn_ + un * self.ys[row0 + jj];
            for i in 0..w {
                let t = num / (rowdn + rn * self.xs[i]);
                let idx = jj * w + i;
                if t > NEAR && t.is_finite() {
                    depth[idx] = t;
                    ids[idx] = GROUND;
                } else {
                    depth[idx] = f64::INFINITY;
                    ids[idx] = SKY;
                }
            }
        }
    }

    /// Z-buffers primitive `p` (id `k`) over its rectangle within this band; with `limit`, only
    /// where it is also in front of that (opaque) depth.
    fn visibility(
        &self,
        p: &Prepared,
        k: u32,
        row0: usize,
        rows: usize,
        depth: &mut [f64],
        ids: &mut [u32],
        limit: Option<&[f64]>,
    ) {
        let j0 = p.rect.y0.max(row0);
        let j1 = p.rect.y1.min(row0 + rows);
        if j0 >= j1 {
            return;
        }
        match &p.geom {
            Geom::Sphere(g) => self.fill(&p.rect, j0, j1, row0, k, depth, ids, limit, |d, dd| {
                g.hit(d, dd)
            }),
            Geom::Capsule(g) => self.fill(&p.rect, j0, j1, row0, k, depth, ids, limit, |d, dd| {
                g.hit(d, dd)
            }),
            Geom::Cuboid(g) => self.fill(&p.rect, j0, j1, row0, k, depth, ids, limit, |d, dd| {
                g.hit(d, dd)
            }),
            Geom::Cylinder(g) => self.fill(&p.rect, j0, j1, row0, k, depth, ids, limit, |d, dd| {
                g.hit(d, dd)
            }),
            Geom::Cone(g) => self.fill(&p.rect, j0, j1, row0, k, depth, ids, limit, |d, dd| {
                g.hit(d, dd)
            }),
        }
    }

    #[inline(always)]
    fn fill(
        &self,
        rect: &Rect,
        j0: usize,
        j1: usize,
        row0: usize,
        k: u32,
        depth: &mut [f64],
        ids: &mut [u32],
        limit: Option<&[f64]>,
        hit: impl Fn(&V, f64) -> f64,
    ) {
        let w = self.width;
        for j in j0..j1 {
            let y = self.ys[j];
            let b = &self.basis;
            let rowd = b.forward + b.up * y;
            let base = (j - row0) * w;
            for i in rect.x0..rect.x1 {
                let x = self.xs[i];
                let d = rowd + b.right * x;
                let t = hit(&d, 1.0 + x * x + y * y);
                let idx = base + i;
                let front = match limit {
                    Some(l) => t < l[idx],
                    None => true,
                };
                if t < depth[idx] && front {
                    depth[idx] = t;
                    ids[idx] = k;
                }
            }
        }
    }

    /// The color of what pixel ray `d` meets at depth `t` (`id` into `prims`, or sky/ground).
    /// `ground_light` scales the ground's color (its contact shadows).
    fn shade(&self, id: u32, prims: &[Prepared], t: f64, d: &V, dd: f64, ground_light: f64) -> Rgb {
        let l = &self.lighting;
        match id {
            SKY => {
                let s = (d.dot(&l.up) / dd.sqrt()).clamp(0.0, 1.0).sqrt();
                mix(l.sky_horizon, l.sky_zenith, s)
            }
            GROUND => {
                let g = self
                    .ground
                    .as_ref()
                    .expect("ground ids only come with a ground");
                let p = self.eye + d * t;
                let rel = p - g.point;
                let (e1, e2) = &self.ground_axes;
                let u = (rel.dot(e1) / g.tile).floor() as i64;
                let v = (rel.dot(e2) / g.tile).floor() as i64;
                let base = self.ground_colors[((u + v) & 1) as usize];
                let c = base.map(|x| x * ground_light);
                let dist2 = t * t * dd;
                if dist2 <= g.fog[0] * g.fog[0] {
                    return c;
                }
                let fog = ((dist2.sqrt() - g.fog[0]) / (g.fog[1] - g.fog[0])).clamp(0.0, 1.0);
                mix(c, l.sky_horizon, fog)
            }
            k => {
                let prim = &prims[k as usize];
                let p = d * t;
                let (mut n, tex) = match &prim.geom {
                    Geom::Sphere(g) => (g.normal(&p), 1.0),
                    Geom::Capsule(g) => (g.normal(&p), 1.0),
                    Geom::Cuboid(g) => (g.normal(&p), 1.0),
                    Geom::Cylinder(g) => (g.normal(&p), g.texture(&p, STRIPE_DARK)),
                    Geom::Cone(g) => (g.normal(&p), 1.0),
                };
                if n.dot(d) > 0.0 {
                    n = -n;
                }
                lit(prim.material.rgb, tex, &n, l)
            }
        }
    }
}

/// Lambert + hemisphere ambient (surfaces facing up get more of the sky).
#[inline(always)]
fn lit(rgb: Rgb, tex: f64, n: &V, l: &Lighting) -> Rgb {
    let diffuse = n.dot(&l.light).max(0.0);
    let hemi = 0.75 + 0.25 * n.dot(&l.up);
    let k = tex * (l.ambient * hemi + (1.0 - l.ambient) * diffuse);
    [rgb[0] * k, rgb[1] * k, rgb[2] * k]
}

#[inline(always)]
fn mix(a: Rgb, b: Rgb, s: f64) -> Rgb {
    [
        a[0] + (b[0] - a[0]) * s,
        a[1] + (b[1] - a[1]) * s,
        a[2] + (b[2] - a[2]) * s,
    ]
}

/// Two unit axes spanning the plane with normal `n` (the checker's grid directions).
fn plane_axes(n: &V) -> (V, V) {
    let helper = if n.x.abs() < 0.9 { V::x() } else { V::y() };
    let e1 = n.cross(&helper).normalize();
    (e1, n.cross(&e1))
}
