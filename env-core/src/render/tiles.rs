//! Screen-space binning: where on screen each prepared primitive can appear, and per 16×16 tile
//! the list of primitives to test there.
//!
//! A primitive's footprint is the rectangle bounding the projections of its two bounding spheres
//! and, when both are in front of the eye, a stadium (a disc swept along a segment, in image-plane
//! units) containing its projection: a long diagonal limb then visits the tiles along it instead
//! of every tile of its bounding rectangle.

use super::camera::Basis;
use super::geom::{BoundSphere, NEAR};

/// Side of a square tile, in pixels.
pub(crate) const TILE: usize = 16;
pub(crate) const TILE_PIXELS: usize = TILE * TILE;

/// Screen rectangle, half-open: columns `x0..x1`, rows `y0..y1`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct Rect {
    pub x0: usize,
    pub x1: usize,
    pub y0: usize,
    pub y1: usize,
}

/// The pixels a primitive can cover: its rectangle and, inside it, a stadium of image-plane points
/// (`x/z`, `y/z` in camera coordinates) within `radius` of the segment `a`–`b`.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Footprint {
    pub rect: Rect,
    pub stadium: Option<Stadium>,
}

#[derive(Clone, Copy, Debug)]
pub(crate) struct Stadium {
    pub a: [f64; 2],
    pub b: [f64; 2],
    pub radius: f64,
}

impl Footprint {
    /// The footprint of the convex hull of two spheres (camera-relative centres), or `None` when it
    /// is off screen or behind the eye.
    ///
    /// Each sphere projects to an ellipse inside the box of its tangent slopes, hence inside the
    /// disc circumscribing that box; the hull of the spheres projects to the hull of the ellipses
    /// (central projection keeps segments in front of the eye), which lies in the stadium of the
    /// larger disc swept between the two disc centres.
    pub fn of(
        spheres: &[BoundSphere; 2],
        basis: &Basis,
        focal: f64,
        width: usize,
        height: usize,
    ) -> Option<Self> {
        let mut boxes = [[0.0f64; 4]; 2];
        let mut unbounded = false;
        let mut any = false;
        for (k, (c, r)) in spheres.iter().enumerate() {
            let z = c.dot(&basis.forward);
            if z + r <= NEAR {
                // Wholly behind the eye: an empty box that the union ignores.
                boxes[k] = [
                    f64::INFINITY,
                    f64::NEG_INFINITY,
                    f64::INFINITY,
                    f64::NEG_INFINITY,
                ];
                continue;
            }
            any = true;
            if z - r <= NEAR {
                // Straddles the eye plane: its projection is unbounded.
                unbounded = true;
                continue;
            }
            let (xlo, xhi) = tangent_range(c.dot(&basis.right), z, *r);
            let (ylo, yhi) = tangent_range(c.dot(&basis.up), z, *r);
            boxes[k] = [xlo, xhi, ylo, yhi];
        }
        if !any {
            return None;
        }
        let (xlo, xhi, ylo, yhi) = if unbounded {
            (
                f64::NEG_INFINITY,
                f64::INFINITY,
                f64::NEG_INFINITY,
                f64::INFINITY,
            )
        } else {
            (
                boxes[0][0].min(boxes[1][0]),
                boxes[0][1].max(boxes[1][1]),
                boxes[0][2].min(boxes[1][2]),
                boxes[0][3].max(boxes[1][3]),
            )
        };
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
        let rect = Rect {
            x0: x0 as usize,
            x1: x1 as usize,
            y0: y0 as usize,
            y1: y1 as usize,
        };
        let stadium = if unbounded || boxes.iter().any(|b| b[0] > b[1]) {
            None // one sphere behind the eye: the rectangle alone bounds what is in front
        } else {
            let disc = |b: &[f64; 4]| {
                (
                    [0.5 * (b[0] + b[1]), 0.5 * (b[2] + b[3])],
                    0.5 * (b[1] - b[0]).hypot(b[3] - b[2]),
                )
            };
            let (a, ra) = disc(&boxes[0]);
            let (b, rb) = disc(&boxes[1]);
            Some(Stadium {
                a,
                b,
                radius: ra.max(rb),
            })
        };
        Some(Footprint { rect, stadium })
    }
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

/// The tile grid of a frame, with each tile column's and row's pixel-centre extent in image-plane
/// units (for the stadium test).
#[derive(Debug)]
pub(crate) struct Grid {
    pub width: usize,
    pub height: usize,
    pub cols: usize,
    pub rows: usize,
    /// Centre and half extent of each tile column's pixel-centre rays, `x/z`.
    col_span: Vec<(f64, f64)>,
    row_span: Vec<(f64, f64)>,
    /// One pixel of slack in image-plane units, plus float rounding.
    margin: f64,
}

impl Grid {
    pub fn new(width: usize, height: usize) -> Self {
        let cols = width.div_ceil(TILE);
        let rows = height.div_ceil(TILE);
        Grid {
            width,
            height,
            cols,
            rows,
            col_span: vec![(0.0, 0.0); cols],
            row_span: vec![(0.0, 0.0); rows],
            margin: 0.0,
        }
    }

    pub fn tiles(&self) -> usize {
        self.cols * self.rows
    }

    /// Pixel rectangle of tile `(tx, ty)`.
    pub fn tile_rect(&self, tx: usize, ty: usize) -> Rect {
        Rect {
            x0: tx * TILE,
            x1: ((tx + 1) * TILE).min(self.width),
            y0: ty * TILE,
            y1: ((ty + 1) * TILE).min(self.height),
        }
    }

    /// Records the image-plane extent of every tile from the pixel-centre offsets `xs`, `ys`.
    pub fn set_rays(&mut self, xs: &[f64], ys: &[f64], focal: f64) {
        let span = |v: &[f64], lo: usize, hi: usize| {
            let (a, b) = (v[lo], v[hi - 1]);
            (0.5 * (a + b), 0.5 * (a - b).abs())
        };
        for tx in 0..self.cols {
            let r = self.tile_rect(tx, 0);
            self.col_span[tx] = span(xs, r.x0, r.x1);
        }
        for ty in 0..self.rows {
            let r = self.tile_rect(0, ty);
            self.row_span[ty] = span(ys, r.y0, r.y1);
        }
        self.margin = 1.5 / focal;
    }

    /// Whether tile `(tx, ty)` (inside the footprint's rectangle) can show the footprint.
    fn overlaps(&self, f: &Footprint, tx: usize, ty: usize) -> bool {
        let Some(s) = &f.stadium else {
            return true;
        };
        let (cx, hx) = self.col_span[tx];
        let (cy, hy) = self.row_span[ty];
        // Any pixel centre of the tile is within its half diagonal of the tile centre.
        let reach = s.radius + hx.hypot(hy) + self.margin;
        segment_distance2([cx, cy], s.a, s.b) <= reach * reach
    }
}

fn segment_distance2(p: [f64; 2], a: [f64; 2], b: [f64; 2]) -> f64 {
    let ab = [b[0] - a[0], b[1] - a[1]];
    let ap = [p[0] - a[0], p[1] - a[1]];
    let abab = ab[0] * ab[0] + ab[1] * ab[1];
    let u = if abab > 0.0 {
        ((ap[0] * ab[0] + ap[1] * ab[1]) / abab).clamp(0.0, 1.0)
    } else {
        0.0
    };
    let d = [ap[0] - ab[0] * u, ap[1] - ab[1] * u];
    d[0] * d[0] + d[1] * d[1]
}

/// Per-tile lists of indices into a footprint slice, kept in ascending order (so the z-buffer
/// sees primitives in scene order, as an unbinned pass would), stored flat: tile `t`'s list is
/// `items[start[t]..start[t + 1]]`. Reused across frames without reallocating once grown.
#[derive(Debug, Default)]
pub(crate) struct Bins {
    start: Vec<u32>,
    cursor: Vec<u32>,
    items: Vec<u32>,
}

impl Bins {
    pub fn new(tiles: usize) -> Self {
        Bins {
            start: vec![0; tiles + 1],
            cursor: vec![0; tiles],
            items: Vec::new(),
        }
    }

    pub fn build<'a>(
        &mut self,
        grid: &Grid,
        footprints: impl Iterator<Item = &'a Footprint> + Clone,
    ) {
        self.start.fill(0);
        self.for_each_pair(grid, footprints.clone(), |bins, t, _| {
            bins.start[t + 1] += 1
        });
        for t in 0..grid.tiles() {
            self.start[t + 1] += self.start[t];
        }
        self.items.clear();
        self.items.resize(self.start[grid.tiles()] as usize, 0);
        self.cursor.copy_from_slice(&self.start[..grid.tiles()]);
        self.for_each_pair(grid, footprints, |bins, t, k| {
            bins.items[bins.cursor[t] as usize] = k;
            bins.cursor[t] += 1;
        });
    }

    fn for_each_pair<'a>(
        &mut self,
        grid: &Grid,
        footprints: impl Iterator<Item = &'a Footprint>,
        mut f: impl FnMut(&mut Self, usize, u32),
    ) {
        for (k, fp) in footprints.enumerate() {
            let r = &fp.rect;
            for ty in r.y0 / TILE..r.y1.div_ceil(TILE) {
                for tx in r.x0 / TILE..r.x1.div_ceil(TILE) {
                    if grid.overlaps(fp, tx, ty) {
                        f(self, ty * grid.cols + tx, k as u32);
                    }
                }
            }
        }
    }

    pub fn tile(&self, t: usize) -> &[u32] {
        &self.items[self.start[t] as usize..self.start[t + 1] as usize]
    }

    #[cfg(test)]
    pub fn fingerprint(&self) -> [(usize, usize); 3] {
        [
            (self.start.as_ptr() as usize, self.start.capacity()),
            (self.cursor.as_ptr() as usize, self.cursor.capacity()),
            (self.items.as_ptr() as usize, self.items.capacity()),
        ]
    }

    /// How many (primitive, tile) pairs the frame tests: the work the binning saves shows here.
    #[cfg(test)]
    pub fn pairs(&self) -> usize {
        self.items.len()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn segment_distance_is_euclidean() {
        assert_eq!(segment_distance2([0.0, 1.0], [-1.0, 0.0], [1.0, 0.0]), 1.0);
        assert_eq!(segment_distance2([3.0, 0.0], [-1.0, 0.0], [1.0, 0.0]), 4.0);
        assert_eq!(segment_distance2([2.0, 2.0], [1.0, 1.0], [1.0, 1.0]), 2.0);
    }

    #[test]
    fn tangent_slopes_touch_the_circle() {
        // Circle at (1, 5) radius 0.5: each slope's line y = m x... here x = m z is tangent, i.e.
        // its distance to the centre equals the radius.
        let (lo, hi) = tangent_range(1.0, 5.0, 0.5);
        for m in [lo, hi] {
            let dist = (1.0 - m * 5.0).abs() / (1.0 + m * m).sqrt();
            assert!((dist - 0.5).abs() < 1e-12, "{m}: {dist}");
        }
        assert!(lo < 0.2 && hi > 0.2);
    }
}
