//! The CPU ray caster: owns its frame buffers and turns a [`Scene`] seen by a [`Camera`] into an
//! `H × W × 3` RGB frame.
//!
//! The frame is cut into 16×16 tiles. Each primitive is made camera-relative once per frame and
//! binned to the tiles its screen footprint can cover (see [`super::tiles`]). Each tile then runs
//! four passes on stack buffers that stay in the L1 cache, each pixel independent of the others
//! (so the result depends neither on the binning nor on the thread count):
//! 1. visibility: the ground's depth initialises the z-buffer, then each opaque primitive binned
//!    to the tile tests the pixels of its rectangle there and keeps the nearest hit and its id;
//! 2. the same for translucent primitives into a second buffer, in front of the opaque depth;
//! 3. contact shadows: each opaque primitive near the ground darkens the ground pixels around the
//!    projection of its bounding spheres along the light (a soft blob, not a cast shadow);
//! 4. shading: sky gradient, fogged ground checker, or Lambert + hemisphere-ambient on the visible
//!    primitive, with the nearest translucent surface blended over it.

use super::camera::{Basis, Camera};
use super::error::{check_size, RenderError};
use super::geom::{BoundSphere, Capsule, Cone, Cuboid, Cylinder, Sphere, NEAR};
use super::scene::{Ground, Lighting, Material, Rgb, Scene, Shape};
use super::tiles::{Bins, Footprint, Grid, Rect, TILE, TILE_PIXELS};
use nalgebra::{Point3, Vector3};
use rayon::prelude::*;

type V = Vector3<f64>;

const SKY: u32 = u32::MAX;
const GROUND: u32 = u32::MAX - 1;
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

/// A primitive made ready for one frame: camera-relative geometry, its screen footprint and the
/// index of the scene primitive it came from (an arrow gives two).
#[derive(Clone, Copy, Debug)]
struct Prepared {
    geom: Geom,
    footprint: Footprint,
    /// A lower bound on the depth of any hit: its bounding spheres' nearest depth along the view
    /// axis. A pixel already nearer than this skips the intersection test (exactly: the test could
    /// only have lost).
    near: f64,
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
    footprint: Footprint,
}

/// Darkest a contact shadow makes the ground (fraction of light removed).
const SHADOW_STRENGTH: f64 = 0.45;

/// Everything the passes read, fixed for one frame.
struct Frame<'a> {
    width: usize,
    grid: &'a Grid,
    basis: Basis,
    eye: Point3<f64>,
    xs: &'a [f64],
    ys: &'a [f64],
    ground: Option<Ground>,
    /// The checker's grid directions in the ground plane, and the eye's coordinates along them
    /// (relative to the ground's point): a ground hit at depth t along d is at
    /// `eye_uv + t (d·e1, d·e2)`, and d·e is affine in the pixel offsets.
    ground_axes: (V, V),
    eye_uv: (f64, f64),
    /// 1 / checker tile side, 1 / (fog end − fog start).
    inv_tile: f64,
    inv_fog_span: f64,
    /// The two checker colors lit once: the plane has one normal, so one Lambert factor.
    ground_colors: [Rgb; 2],
    lighting: Lighting,
    opaque: &'a [Prepared],
    translucent: &'a [Prepared],
    shadows: &'a [Shadow],
    opaque_bins: &'a Bins,
    translucent_bins: &'a Bins,
    shadow_bins: &'a Bins,
}

/// One tile's z-buffers, on the stack.
struct TileBuffers {
    depth: [f64; TILE_PIXELS],
    ids: [u32; TILE_PIXELS],
    ghost_depth: [f64; TILE_PIXELS],
    ghost_ids: [u32; TILE_PIXELS],
    /// Fraction of light reaching each ground pixel (contact shadows).
    light: [f64; TILE_PIXELS],
}

/// A CPU renderer with fixed frame size. It owns all its buffers: after the first frame (and once
/// the scene has stopped growing) rendering allocates nothing.
#[derive(Debug)]
pub struct Renderer {
    width: usize,
    height: usize,
    parallel: bool,
    rgb: Vec<u8>,
    /// What each pixel of the last frame shows (for [`Renderer::pixel_hit`]).
    ids: Vec<u32>,
    /// Image-plane offsets of the pixel centres per column and per row (units of the focal length).
    xs: Vec<f64>,
    ys: Vec<f64>,
    grid: Grid,
    opaque: Vec<Prepared>,
    translucent: Vec<Prepared>,
    shadows: Vec<Shadow>,
    opaque_bins: Bins,
    translucent_bins: Bins,
    shadow_bins: Bins,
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
        let grid = Grid::new(width, height);
        let tiles = grid.tiles();
        Ok(Renderer {
            width,
            height,
            parallel: false,
            rgb: vec![0; n * 3],
            ids: vec![SKY; n],
            xs: vec![0.0; width],
            ys: vec![0.0; height],
            grid,
            opaque: Vec::new(),
            translucent: Vec::new(),
            shadows: Vec::new(),
            opaque_bins: Bins::new(tiles),
            translucent_bins: Bins::new(tiles),
            shadow_bins: Bins::new(tiles),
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

    /// Splits frames into bands of tile rows rendered on rayon's pool. The frame is bit-identical
    /// either way; off by default because vectorised envs already use the cores.
    pub fn set_parallel(&mut self, parallel: bool) {
        self.parallel = parallel;
    }

    #[cfg(test)]
    pub(super) fn set_culling(&mut self, cull: bool) {
        self.cull = cull;
    }

    /// Addresses and capacities of every buffer, to check that frames do not reallocate.
    #[cfg(test)]
    pub(super) fn buffer_fingerprint(&self) -> Vec<(usize, usize)> {
        let mut fp = vec![
            (self.rgb.as_ptr() as usize, self.rgb.capacity()),
            (self.ids.as_ptr() as usize, self.ids.capacity()),
            (self.xs.as_ptr() as usize, self.xs.capacity()),
            (self.ys.as_ptr() as usize, self.ys.capacity()),
            (self.opaque.as_ptr() as usize, self.opaque.capacity()),
            (
                self.translucent.as_ptr() as usize,
                self.translucent.capacity(),
            ),
            (self.shadows.as_ptr() as usize, self.shadows.capacity()),
        ];
        for b in [&self.opaque_bins, &self.translucent_bins, &self.shadow_bins] {
            fp.extend(b.fingerprint());
        }
        fp
    }

    /// (primitive, tile) pairs the last frame tested, opaque and translucent.
    #[cfg(test)]
    pub(super) fn binned_pairs(&self) -> usize {
        self.opaque_bins.pairs() + self.translucent_bins.pairs()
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
        self.grid.set_rays(&self.xs, &self.ys, focal);
        self.prepare(scene, camera.eye, &basis, focal);
        self.prepare_shadows(scene, camera.eye, &basis, focal);
        self.opaque_bins
            .build(&self.grid, self.opaque.iter().map(|p| &p.footprint));
        self.translucent_bins
            .build(&self.grid, self.translucent.iter().map(|p| &p.footprint));
        self.shadow_bins
            .build(&self.grid, self.shadows.iter().map(|s| &s.footprint));

        let ground_axes = scene
            .ground
            .map(|g| plane_axes(&g.normal))
            .unwrap_or((V::x(), V::y()));
        let frame = Frame {
            width: w,
            grid: &self.grid,
            basis,
            eye: camera.eye,
            xs: &self.xs,
            ys: &self.ys,
            ground: scene.ground,
            ground_axes,
            eye_uv: scene.ground.map_or((0.0, 0.0), |g| {
                let rel = camera.eye - g.point;
                (rel.dot(&ground_axes.0), rel.dot(&ground_axes.1))
            }),
            inv_tile: scene.ground.map_or(1.0, |g| 1.0 / g.tile),
            inv_fog_span: scene.ground.map_or(1.0, |g| 1.0 / (g.fog[1] - g.fog[0])),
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
            opaque_bins: &self.opaque_bins,
            translucent_bins: &self.translucent_bins,
            shadow_bins: &self.shadow_bins,
        };
        let band = TILE * w;
        if self.parallel {
            self.ids
                .par_chunks_mut(band)
                .zip(self.rgb.par_chunks_mut(band * 3))
                .enumerate()
                .for_each(|(ty, (ids, rgb))| frame.band(ty, ids, rgb));
        } else {
            for (ty, (ids, rgb)) in self
                .ids
                .chunks_mut(band)
                .zip(self.rgb.chunks_mut(band * 3))
                .enumerate()
            {
                frame.band(ty, ids, rgb);
            }
        }
        Ok(&self.rgb)
    }

    /// Whether primitives are binned by footprint (always, except in the brute-force reference).
    fn culls(&self) -> bool {
        #[cfg(test)]
        return self.cull;
        #[cfg(not(test))]
        true
    }

    /// Converts the scene's primitives to camera-relative form with their screen footprints,
    /// dropping those entirely off screen.
    fn prepare(&mut self, scene: &Scene, eye: Point3<f64>, basis: &Basis, focal: f64) {
        self.opaque.clear();
        self.translucent.clear();
        let rel = |p: &Point3<f64>| p - eye;
        let (w, h, cull) = (self.width, self.height, self.culls());
        for (source, prim) in scene.primitives.iter().enumerate() {
            let mut emit = |geom: Geom| {
                let bounds = geom.bounds();
                let Some(footprint) = footprint(&bounds, basis, focal, w, h, cull) else {
                    return;
                };
                let near = bounds
                    .iter()
                    .map(|(c, r)| c.dot(&basis.forward) - r)
                    .fold(f64::INFINITY, f64::min);
                let p = Prepared {
                    geom,
                    footprint,
                    near,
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
        let (w, h, cull) = (self.width, self.height, self.culls());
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
            let Some(footprint) = footprint(&[(a, radius), (b, radius)], basis, focal, w, h, cull)
            else {
                continue;
            };
            self.shadows.push(Shadow {
                a,
                b,
                radius,
                strength: SHADOW_STRENGTH * fade,
                footprint,
            });
        }
    }
}

/// The footprint of `bounds`, or every pixel for the brute-force reference (`cull` false).
fn footprint(
    bounds: &[BoundSphere; 2],
    basis: &Basis,
    focal: f64,
    width: usize,
    height: usize,
    cull: bool,
) -> Option<Footprint> {
    let f = Footprint::of(bounds, basis, focal, width, height)?;
    if cull {
        Some(f)
    } else {
        Some(Footprint {
            rect: Rect {
                x0: 0,
                x1: width,
                y0: 0,
                y1: height,
            },
            stadium: None,
        })
    }
}

impl Frame<'_> {
    #[inline(always)]
    fn ray(&self, i: usize, j: usize) -> (V, f64) {
        let (x, y) = (self.xs[i], self.ys[j]);
        let b = &self.basis;
        (b.forward + b.right * x + b.up * y, 1.0 + x * x + y * y)
    }

    /// Renders tile row `ty` into its band of rows of `ids` and `rgb`.
    fn band(&self, ty: usize, ids: &mut [u32], rgb: &mut [u8]) {
        let mut buf = TileBuffers {
            depth: [0.0; TILE_PIXELS],
            ids: [SKY; TILE_PIXELS],
            ghost_depth: [0.0; TILE_PIXELS],
            ghost_ids: [SKY; TILE_PIXELS],
            light: [1.0; TILE_PIXELS],
        };
        for tx in 0..self.grid.cols {
            let t = ty * self.grid.cols + tx;
            let tile = self.grid.tile_rect(tx, ty);
            self.tile(t, &tile, &mut buf, ids, rgb);
        }
    }

    /// The four passes over one tile; `ids` and `rgb` hold the tile's band of rows.
    fn tile(&self, t: usize, tile: &Rect, buf: &mut TileBuffers, ids: &mut [u32], rgb: &mut [u8]) {
        self.init_ground(tile, &mut buf.depth, &mut buf.ids);
        for &k in self.opaque_bins.tile(t) {
            let p = &self.opaque[k as usize];
            self.visibility(p, k, tile, &mut buf.depth, &mut buf.ids, None);
        }
        let shadows = self.shadow_bins.tile(t);
        if !shadows.is_empty() {
            buf.light.fill(1.0);
            for &s in shadows {
                self.shadow(
                    &self.shadows[s as usize],
                    tile,
                    &buf.depth,
                    &buf.ids,
                    &mut buf.light,
                );
            }
        }
        let ghosts = self.translucent_bins.tile(t);
        if !ghosts.is_empty() {
            buf.ghost_ids.fill(SKY);
            buf.ghost_depth.fill(f64::INFINITY);
            for &k in ghosts {
                let p = &self.translucent[k as usize];
                self.visibility(
                    p,
                    k,
                    tile,
                    &mut buf.ghost_depth,
                    &mut buf.ghost_ids,
                    Some(&buf.depth),
                );
            }
        }
        let w = self.width;
        let row0 = tile.y0 - tile.y0 % TILE;
        let b = &self.basis;
        let (e1, e2) = &self.ground_axes;
        let up = self.lighting.up.into_inner();
        // Along a row, d = rowd + x·right: every dot product with d is affine in x, so sky and
        // ground pixels (most of a frame) need a few multiply-adds instead of vector algebra.
        let (right_up, right_e1, right_e2) = (b.right.dot(&up), b.right.dot(e1), b.right.dot(e2));
        // The tile's column offsets, padded to a whole tile so that the per-row passes below run
        // over fixed-length arrays (the padding lanes are computed and ignored).
        let mut tile_xs = [0.0f64; TILE];
        tile_xs[..tile.x1 - tile.x0].copy_from_slice(&self.xs[tile.x0..tile.x1]);
        for j in tile.y0..tile.y1 {
            let y = self.ys[j];
            let rowd = b.forward + b.up * y;
            let (row_up, row_e1, row_e2) = (rowd.dot(&up), rowd.dot(e1), rowd.dot(e2));
            let local_row = (j - tile.y0) * TILE;
            let out = (j - row0) * w + tile.x0..(j - row0) * w + tile.x1;
            let (out_ids, out_rgb) = (&mut ids[out.clone()], &mut rgb[out.start * 3..out.end * 3]);
            // Colors of the row in f64 first, converted to bytes in one straight loop after it,
            // which the compiler vectorises (the per-pixel conversion was the hottest code).
            let mut row_rgb = [0.0f64; TILE * 3];
            let depth: &[f64; TILE] = buf.depth[local_row..local_row + TILE]
                .try_into()
                .expect("a tile row holds TILE pixels");
            // Each pass only for a row that shows its kind: most show the sky or the ground alone.
            let row_ids = &buf.ids[local_row..local_row + out_ids.len()];
            let sky = if row_ids.contains(&SKY) {
                self.sky_row(&tile_xs, y, row_up, right_up)
            } else {
                [0.0; TILE]
            };
            let odd = if row_ids.contains(&GROUND) {
                self.checker_row(&tile_xs, depth, [row_e1, right_e1], [row_e2, right_e2])
            } else {
                [0.0; TILE]
            };
            for (k, (out_id, px)) in out_ids
                .iter_mut()
                .zip(row_rgb.chunks_exact_mut(3))
                .enumerate()
            {
                let (i, local) = (tile.x0 + k, local_row + k);
                let id = buf.ids[local];
                let x = self.xs[i];
                let dd = 1.0 + x * x + y * y;
                let t = buf.depth[local];
                let mut c = match id {
                    SKY => {
                        let l = &self.lighting;
                        mix(l.sky_horizon, l.sky_zenith, sky[k])
                    }
                    GROUND => {
                        let light = if shadows.is_empty() {
                            1.0
                        } else {
                            buf.light[local]
                        };
                        self.ground_color(t, odd[k] > 0.5, dd, light)
                    }
                    k => self.surface(&self.opaque[k as usize], t, &(rowd + b.right * x)),
                };
                if !ghosts.is_empty() && buf.ghost_ids[local] != SKY {
                    let g = &self.translucent[buf.ghost_ids[local] as usize];
                    let gc = self.surface(g, buf.ghost_depth[local], &(rowd + b.right * x));
                    let a = g.material.alpha;
                    for ch in 0..3 {
                        c[ch] = a * gc[ch] + (1.0 - a) * c[ch];
                    }
                }
                *out_id = id;
                px.copy_from_slice(&c);
            }
            for (o, &c) in out_rgb.iter_mut().zip(&row_rgb) {
                *o = to_u8(c);
            }
        }
    }

    /// Darkens the tile's ground pixels within a shadow's radius of its segment.
    fn shadow(&self, s: &Shadow, tile: &Rect, depth: &[f64], ids: &[u32], light: &mut [f64]) {
        let r = clip(tile, &s.footprint.rect);
        let ab = s.b - s.a;
        let abab = ab.norm_squared().max(1e-300);
        let radius2 = s.radius * s.radius;
        for j in r.y0..r.y1 {
            for i in r.x0..r.x1 {
                let idx = (j - tile.y0) * TILE + (i - tile.x0);
                if ids[idx] != GROUND {
                    continue;
                }
                let (d, _) = self.ray(i, j);
                let q = d * depth[idx] - s.a;
                let u = (q.dot(&ab) / abab).clamp(0.0, 1.0);
                let off2 = (q - ab * u).norm_squared();
                if off2 >= radius2 {
                    continue; // outside the blob: no square root, no change
                }
                let x = off2.sqrt() / s.radius;
                // Full strength within half the radius, fading linearly to the rim.
                let f = ((1.0 - x) * 2.0).clamp(0.0, 1.0);
                light[idx] *= 1.0 - s.strength * f;
            }
        }
    }

    fn init_ground(&self, tile: &Rect, depth: &mut [f64], ids: &mut [u32]) {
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
        let xs = &self.xs[tile.x0..tile.x1];
        for j in tile.y0..tile.y1 {
            let rowdn = fn_ + un * self.ys[j];
            let row = (j - tile.y0) * TILE;
            let depth = &mut depth[row..row + xs.len()];
            let ids = &mut ids[row..row + xs.len()];
            // Depths first, then ids from them: two branch-free passes over plain f64 (then u32)
            // slices vectorise, one pass mixing both did not.
            for (d, &x) in depth.iter_mut().zip(xs) {
                let t = num / (rowdn + rn * x);
                *d = if t > NEAR && t < f64::INFINITY {
                    t
                } else {
                    f64::INFINITY
                };
            }
            for (id, &d) in ids.iter_mut().zip(depth.iter()) {
                *id = if d < f64::INFINITY { GROUND } else { SKY };
            }
        }
    }

    /// Z-buffers primitive `p` (id `k`) over its rectangle within the tile; with `limit`, only
    /// where it is also in front of that (opaque) depth.
    fn visibility(
        &self,
        p: &Prepared,
        k: u32,
        tile: &Rect,
        depth: &mut [f64],
        ids: &mut [u32],
        limit: Option<&[f64]>,
    ) {
        let (r, near) = (clip(tile, &p.footprint.rect), p.near);
        match &p.geom {
            Geom::Sphere(g) => {
                self.fill(&r, tile, k, near, depth, ids, limit, |d, dd| g.hit(d, dd))
            }
            Geom::Capsule(g) => {
                self.fill(&r, tile, k, near, depth, ids, limit, |d, dd| g.hit(d, dd))
            }
            Geom::Cuboid(g) => {
                self.fill(&r, tile, k, near, depth, ids, limit, |d, dd| g.hit(d, dd))
            }
            Geom::Cylinder(g) => {
                self.fill(&r, tile, k, near, depth, ids, limit, |d, dd| g.hit(d, dd))
            }
            Geom::Cone(g) => self.fill(&r, tile, k, near, depth, ids, limit, |d, dd| g.hit(d, dd)),
        }
    }

    #[inline(always)]
    fn fill(
        &self,
        r: &Rect,
        tile: &Rect,
        k: u32,
        near: f64,
        depth: &mut [f64],
        ids: &mut [u32],
        limit: Option<&[f64]>,
        hit: impl Fn(&V, f64) -> f64,
    ) {
        let b = &self.basis;
        for j in r.y0..r.y1 {
            let y = self.ys[j];
            let rowd = b.forward + b.up * y;
            let base = (j - tile.y0) * TILE;
            for i in r.x0..r.x1 {
                let idx = base + i - tile.x0;
                // The nearest of what is drawn here and of the limit (opaque depth), for early-z.
                let nearest = match limit {
                    Some(l) => depth[idx].min(l[idx]),
                    None => depth[idx],
                };
                if nearest <= near {
                    continue;
                }
                let x = self.xs[i];
                let d = rowd + b.right * x;
                let t = hit(&d, 1.0 + x * x + y * y);
                if t < nearest {
                    depth[idx] = t;
                    ids[idx] = k;
                }
            }
        }
    }

    /// The sky gradient's parameter for every pixel of a tile row (columns `xs`, row `y`, where
    /// d·up = `row_up` + x·`right_up`): the elevation's sine, square-rooted to widen the horizon
    /// band. A pass of its own over a fixed-length row, so that it vectorises (computed inline per
    /// sky pixel, its chain of square roots and a division was the hottest code of a frame).
    #[inline(always)]
    fn sky_row(&self, xs: &[f64; TILE], y: f64, row_up: f64, right_up: f64) -> [f64; TILE] {
        let mut s = [0.0f64; TILE];
        for k in 0..TILE {
            let x = xs[k];
            let dd = 1.0 + x * x + y * y;
            s[k] = ((row_up + right_up * x) / dd.sqrt()).clamp(0.0, 1.0).sqrt();
        }
        s
    }

    /// The parity (0 or 1) of the checker cell where each pixel of a tile row meets the ground at
    /// depth `depth[k]`, given d·e1 = `e1[0]` + x·`e1[1]` and d·e2 likewise; meaningless where the
    /// pixel does not show the ground. Float arithmetic alone, so that the pass vectorises.
    #[inline(always)]
    fn checker_row(
        &self,
        xs: &[f64; TILE],
        depth: &[f64; TILE],
        e1: [f64; 2],
        e2: [f64; 2],
    ) -> [f64; TILE] {
        let mut odd = [0.0f64; TILE];
        for k in 0..TILE {
            let (x, t) = (xs[k], depth[k]);
            let u = floor_f64((self.eye_uv.0 + t * (e1[0] + e1[1] * x)) * self.inv_tile);
            let v = floor_f64((self.eye_uv.1 + t * (e2[0] + e2[1] * x)) * self.inv_tile);
            let cells = u + v;
            odd[k] = cells - 2.0 * floor_f64(0.5 * cells);
        }
        odd
    }

    /// The fogged checker (cell color `odd` or not) where a ray with `|d|² = dd` meets the ground at
    /// depth `t`; `light` scales the color (its contact shadows).
    #[inline(always)]
    fn ground_color(&self, t: f64, odd: bool, dd: f64, light: f64) -> Rgb {
        let g = self
            .ground
            .as_ref()
            .expect("ground ids only come with a ground");
        let base = self.ground_colors[usize::from(odd)];
        let c = base.map(|x| x * light);
        let dist2 = t * t * dd;
        if dist2 <= g.fog[0] * g.fog[0] {
            return c;
        }
        let fog = ((dist2.sqrt() - g.fog[0]) * self.inv_fog_span).clamp(0.0, 1.0);
        mix(c, self.lighting.sky_horizon, fog)
    }

    /// The lit color of primitive `prim` where pixel ray `d` meets it at depth `t`.
    #[inline(always)]
    fn surface(&self, prim: &Prepared, t: f64, d: &V) -> Rgb {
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
        lit(prim.material.rgb, tex, &n, &self.lighting)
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

/// The part of rectangle `r` inside `tile` (possibly empty).
fn clip(tile: &Rect, r: &Rect) -> Rect {
    Rect {
        x0: r.x0.max(tile.x0),
        x1: r.x1.min(tile.x1),
        y0: r.y0.max(tile.y0),
        y1: r.y1.min(tile.y1),
    }
}

/// `floor(x)` in float arithmetic alone (x86-64's baseline has no rounding instruction, and an
/// integer conversion keeps a loop from vectorising): adding and subtracting 1.5·2⁵² rounds to the
/// nearest integer. Exact for |x| < 2⁵¹, which a ground point inside the fog distance always is.
#[inline(always)]
fn floor_f64(x: f64) -> f64 {
    const ROUND: f64 = 6_755_399_441_055_744.0;
    let r = (x + ROUND) - ROUND;
    if r > x {
        r - 1.0
    } else {
        r
    }
}

/// A channel in [0, 1] (NaN as 0) to a byte, rounding to nearest.
#[inline(always)]
fn to_u8(c: f64) -> u8 {
    // Not clamp: clamp keeps NaN, and the unchecked cast below must never see one.
    #[allow(clippy::manual_clamp)]
    let v = c.max(0.0).min(1.0) * 255.0 + 0.5;
    // SAFETY: v is in [0.5, 255.5], representable in u8 after truncation.
    unsafe { v.to_int_unchecked::<u8>() }
}
