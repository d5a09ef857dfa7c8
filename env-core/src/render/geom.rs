//! Exact ray–primitive intersections, in the camera-relative frame the renderer works in.
//!
//! Every ray starts at the eye (the origin here) and runs along `d = forward + x·right + y·up`
//! for the pixel's image-plane offsets `(x, y)`; `d` is not normalized, so a hit's parameter `t`
//! is its depth along the view axis and one z-buffer serves every primitive. Each shape is
//! prepared once per frame with everything that depends only on the eye, leaving a few dot
//! products per pixel. `hit` returns the nearest `t > NEAR` or `f64::INFINITY`.

use nalgebra::{Matrix3, Vector3};

type V = Vector3<f64>;

/// Closest accepted depth (metres along the view axis): hits behind or at the eye are ignored.
pub(crate) const NEAR: f64 = 1e-3;

/// A bounding sphere (camera-relative centre, radius): the screen rectangle of a primitive is
/// that of the union of at most two such spheres, which contains the primitive's convex hull.
pub(crate) type BoundSphere = (V, f64);

/// Smallest root `t > NEAR` of `a t² + 2 b t + c = 0` (a > 0), or infinity.
#[inline(always)]
fn nearest_root(a: f64, b: f64, c: f64) -> f64 {
    let disc = b * b - a * c;
    if disc < 0.0 {
        return f64::INFINITY;
    }
    let s = disc.sqrt();
    let t0 = (-b - s) / a;
    if t0 > NEAR {
        return t0;
    }
    let t1 = (-b + s) / a;
    if t1 > NEAR {
        t1
    } else {
        f64::INFINITY
    }
}

/// Depth of the ray's hit on the sphere `|p - c| = r`, given `cc = |c|² - r²`.
#[inline(always)]
fn sphere_hit(c: &V, cc: f64, d: &V, dd: f64) -> f64 {
    nearest_root(dd, -c.dot(d), cc)
}

#[derive(Clone, Copy, Debug)]
pub(crate) struct Sphere {
    c: V,
    cc: f64,
}

impl Sphere {
    pub fn new(center: V, radius: f64) -> Self {
        Sphere {
            c: center,
            cc: center.norm_squared() - radius * radius,
        }
    }

    #[inline(always)]
    pub fn hit(&self, d: &V, dd: f64) -> f64 {
        sphere_hit(&self.c, self.cc, d, dd)
    }

    pub fn normal(&self, p: &V) -> V {
        (p - self.c).normalize()
    }

    pub fn bounds(&self) -> [BoundSphere; 2] {
        let r = (self.c.norm_squared() - self.cc).sqrt();
        [(self.c, r), (self.c, r)]
    }
}

/// Segment `pa`–`pb` swept by a sphere of radius `r`.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Capsule {
    pa: V,
    pb: V,
    ba: V,
    r: f64,
    baba: f64,
    /// `ba · (eye - pa)` and the constant term of the body quadratic.
    baoa: f64,
    k0: f64,
    /// Constant terms of the two end spheres.
    ca: f64,
    cb: f64,
}

impl Capsule {
    pub fn new(pa: V, pb: V, r: f64) -> Self {
        let ba = pb - pa;
        let baba = ba.norm_squared();
        let oa = -pa;
        let baoa = ba.dot(&oa);
        Capsule {
            pa,
            pb,
            ba,
            r,
            baba,
            baoa,
            k0: baba * oa.norm_squared() - baoa * baoa - r * r * baba,
            ca: pa.norm_squared() - r * r,
            cb: pb.norm_squared() - r * r,
        }
    }

    #[inline(always)]
    pub fn hit(&self, d: &V, dd: f64) -> f64 {
        let bard = self.ba.dot(d);
        let k2 = self.baba * dd - bard * bard;
        // The body: distance to the axis line equals r (multiplied through by |ba|²).
        let k1 = -self.baba * self.pa.dot(d) - self.baoa * bard;
        let h = k1 * k1 - k2 * self.k0;
        if h < 0.0 {
            // Misses the infinite cylinder, hence both end spheres inside it.
            return f64::INFINITY;
        }
        if k2 > 1e-12 * self.baba * dd {
            let t = (-k1 - h.sqrt()) / k2;
            let y = self.baoa + t * bard;
            if t > NEAR && y > 0.0 && y < self.baba {
                return t;
            }
        }
        sphere_hit(&self.pa, self.ca, d, dd).min(sphere_hit(&self.pb, self.cb, d, dd))
    }

    pub fn normal(&self, p: &V) -> V {
        let s = ((p - self.pa).dot(&self.ba) / self.baba).clamp(0.0, 1.0);
        (p - (self.pa + self.ba * s)).normalize()
    }

    pub fn bounds(&self) -> [BoundSphere; 2] {
        [(self.pa, self.r), (self.pb, self.r)]
    }
}

/// An oriented box: `rt` maps camera-relative offsets into the box frame.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Cuboid {
    center: V,
    rt: Matrix3<f64>,
    /// The eye in the box frame.
    o: V,
    half: V,
}

impl Cuboid {
    pub fn new(center: V, rotation: Matrix3<f64>, half: V) -> Self {
        let rt = rotation.transpose();
        Cuboid {
            center,
            rt,
            o: rt * (-center),
            half,
        }
    }

    #[inline(always)]
    pub fn hit(&self, d: &V, _dd: f64) -> f64 {
        // Slab test; a zero direction component gives ±inf slabs, which the min/max handle.
        let dl = self.rt * d;
        let mut tmin = f64::NEG_INFINITY;
        let mut tmax = f64::INFINITY;
        for k in 0..3 {
            let inv = 1.0 / dl[k];
            let t1 = (-self.half[k] - self.o[k]) * inv;
            let t2 = (self.half[k] - self.o[k]) * inv;
            tmin = tmin.max(t1.min(t2));
            tmax = tmax.min(t1.max(t2));
        }
        if tmax >= tmin && tmax > NEAR {
            if tmin > NEAR {
                tmin
            } else {
                tmax
            }
        } else {
            f64::INFINITY
        }
    }

    pub fn normal(&self, p: &V) -> V {
        let l = self.rt * (p - self.center);
        let mut k = 0;
        let mut best = f64::NEG_INFINITY;
        for i in 0..3 {
            let v = l[i].abs() / self.half[i];
            if v > best {
                best = v;
                k = i;
            }
        }
        // Row k of rt is the box's axis k in camera-relative (world-aligned) coordinates.
        let axis = self.rt.row(k).transpose();
        axis * l[k].signum()
    }

    pub fn bounds(&self) -> [BoundSphere; 2] {
        let r = self.half.norm();
        [(self.center, r), (self.center, r)]
    }
}

/// A capped cylinder from `pa` to `pb`; `rt` (world → local, axis = local y) orients its stripes.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Cylinder {
    pa: V,
    pb: V,
    ba: V,
    r: f64,
    baba: f64,
    baoc: f64,
    k0: f64,
    center: V,
    rt: Matrix3<f64>,
    stripes: u32,
    /// For an even number of stripes up to `2 * MAX_STRIPE_LINES`: the directions (cos φ, sin φ) of
    /// the lines φ = 2πm/stripes (m < stripes/2) that carry the sector boundaries, in pairs. A point
    /// counter-clockwise of an odd number of them lies in an even (light) sector, so the texture
    /// needs no atan2 per pixel (it was a tenth of a full-body frame). Empty otherwise.
    lines: [[f64; 2]; MAX_STRIPE_LINES],
    n_lines: usize,
}

/// Boundary lines the atan2-free stripe test handles (16 stripes).
const MAX_STRIPE_LINES: usize = 8;

impl Cylinder {
    pub fn new(pa: V, pb: V, r: f64, rotation: Matrix3<f64>, stripes: u32) -> Self {
        let ba = pb - pa;
        let baba = ba.norm_squared();
        let oc = -pa;
        let baoc = ba.dot(&oc);
        let mut lines = [[0.0; 2]; MAX_STRIPE_LINES];
        let n_lines = if stripes % 2 == 0 && stripes as usize <= 2 * MAX_STRIPE_LINES {
            stripes as usize / 2
        } else {
            0
        };
        for (m, line) in lines.iter_mut().take(n_lines).enumerate() {
            let phi = std::f64::consts::TAU * m as f64 / stripes as f64;
            *line = [phi.cos(), phi.sin()];
        }
        Cylinder {
            pa,
            pb,
            ba,
            r,
            baba,
            baoc,
            k0: baba * oc.norm_squared() - baoc * baoc - r * r * baba,
            center: (pa + pb) * 0.5,
            rt: rotation.transpose(),
            stripes,
            lines,
            n_lines,
        }
    }

    #[inline(always)]
    pub fn hit(&self, d: &V, dd: f64) -> f64 {
        let bard = self.ba.dot(d);
        let k2 = self.baba * dd - bard * bard;
        let k1 = -self.baba * self.pa.dot(d) - self.baoc * bard;
        let h = k1 * k1 - k2 * self.k0;
        if h < 0.0 {
            return f64::INFINITY;
        }
        if k2 > 1e-12 * self.baba * dd {
            let t = (-k1 - h.sqrt()) / k2;
            let y = self.baoc + t * bard;
            if t > NEAR && y > 0.0 && y < self.baba {
                return t;
            }
        }
        // The caps: planes y = 0 and y = |ba|², inside radius r.
        if bard.abs() < 1e-300 {
            return f64::INFINITY;
        }
        let mut best = f64::INFINITY;
        for cap in [0.0, self.baba] {
            let t = (cap - self.baoc) / bard;
            if t > NEAR && t < best {
                let q = d * t - self.pa;
                let radial2 = q.norm_squared() - cap * cap / self.baba;
                if radial2 <= self.r * self.r {
                    best = t;
                }
            }
        }
        best
    }

    #[inline]
    pub fn normal(&self, p: &V) -> V {
        let q = p - self.pa;
        let s = q.dot(&self.ba) / self.baba;
        let radial = q - self.ba * s;
        let rn = radial.norm();
        // On a cap the point is strictly inside the rim; on the side it is at radius r.
        if rn < self.r * (1.0 - 1e-6) || !(0.0..=1.0).contains(&s) {
            let axis = self.ba / self.baba.sqrt();
            if s < 0.5 {
                -axis
            } else {
                axis
            }
        } else {
            radial / rn
        }
    }

    /// 1 on light sectors, `dark` on the others (angle about the local y axis).
    #[inline]
    pub fn texture(&self, p: &V, dark: f64) -> f64 {
        if self.stripes == 0 {
            return 1.0;
        }
        let l = self.rt * (p - self.center);
        if self.n_lines > 0 {
            // Sector k of angle θ = atan2(z, x) is even iff θ is within (φ, φ + π) of an odd
            // number of boundary lines φ: each line adds its two boundaries below θ, or one.
            let mut even = false;
            for [c, s] in &self.lines[..self.n_lines] {
                even ^= l.z * c - l.x * s > 0.0;
            }
            return if even { 1.0 } else { dark };
        }
        let turns = (l.z.atan2(l.x) / std::f64::consts::TAU).rem_euclid(1.0);
        let sector = (turns * self.stripes as f64) as u32;
        if sector % 2 == 0 {
            1.0
        } else {
            dark
        }
    }

    pub fn bounds(&self) -> [BoundSphere; 2] {
        [(self.pa, self.r), (self.pb, self.r)]
    }
}

/// A solid cone: apex, unit axis `w` towards the base disc at distance `h`, base radius `r`.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Cone {
    apex: V,
    w: V,
    h: f64,
    r: f64,
    cos2: f64,
    /// `w · (eye - apex)`, and the constant term `ov² - cos² |eye - apex|²`.
    ov: f64,
    c0: f64,
}

impl Cone {
    pub fn new(apex: V, w: V, h: f64, r: f64) -> Self {
        let v0 = -apex;
        let cos2 = h * h / (h * h + r * r);
        let ov = v0.dot(&w);
        Cone {
            apex,
            w,
            h,
            r,
            cos2,
            ov,
            c0: ov * ov - cos2 * v0.norm_squared(),
        }
    }

    #[inline(always)]
    pub fn hit(&self, d: &V, dd: f64) -> f64 {
        let dv = d.dot(&self.w);
        let a = dv * dv - self.cos2 * dd;
        let b = dv * self.ov + self.cos2 * d.dot(&self.apex);
        let mut best = f64::INFINITY;
        let disc = b * b - a * self.c0;
        if disc >= 0.0 && a.abs() > 1e-15 * dd {
            let s = disc.sqrt();
            for t in [(-b - s) / a, (-b + s) / a] {
                let y = self.ov + t * dv;
                // y in [0, h] keeps the nappe that opens towards the base.
                if t > NEAR && t < best && (0.0..=self.h).contains(&y) {
                    best = t;
                }
            }
        }
        if dv.abs() > 1e-300 {
            let t = (self.h - self.ov) / dv;
            if t > NEAR && t < best {
                let q = d * t - self.apex;
                if q.norm_squared() - self.h * self.h <= self.r * self.r {
                    best = t;
                }
            }
        }
        best
    }

    pub fn normal(&self, p: &V) -> V {
        let v = p - self.apex;
        let y = v.dot(&self.w);
        if y >= self.h * (1.0 - 1e-9) {
            return self.w;
        }
        // Gradient of (v·w)² − cos²|v|², pointing out of the cone.
        (v * self.cos2 - self.w * y).normalize()
    }

    pub fn bounds(&self) -> [BoundSphere; 2] {
        [(self.apex, 0.0), (self.apex + self.w * self.h, self.r)]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Rotation3;

    fn ray(x: f64, y: f64) -> (V, f64) {
        let d = V::new(x, y, 1.0);
        (d, d.norm_squared())
    }

    #[test]
    fn sphere_depth_is_analytic() {
        // Eye at origin, unit sphere 5 m ahead: the central ray enters at z = 4.
        let s = Sphere::new(V::new(0.0, 0.0, 5.0), 1.0);
        let (d, dd) = ray(0.0, 0.0);
        assert!((s.hit(&d, dd) - 4.0).abs() < 1e-12);
        // A ray through the tangent direction at half-angle asin(1/5) just misses outside it.
        let tan = (1.0f64 / 24.0).sqrt();
        let (d, dd) = ray(tan * 1.001, 0.0);
        assert_eq!(s.hit(&d, dd), f64::INFINITY);
        let (d, dd) = ray(tan * 0.999, 0.0);
        assert!(s.hit(&d, dd).is_finite());
    }

    #[test]
    fn capsule_body_and_caps() {
        // Horizontal capsule along x at z = 5, radius 0.5, from x = -1 to 1.
        let c = Capsule::new(V::new(-1.0, 0.0, 5.0), V::new(1.0, 0.0, 5.0), 0.5);
        let (d, dd) = ray(0.0, 0.0);
        assert!((c.hit(&d, dd) - 4.5).abs() < 1e-12);
        // Past the end (ray x = 0.26 z meets the infinite body at x = 1.17): the end sphere,
        // |(0.26 t - 1, 0, t - 5)|² = 0.25, i.e. 1.0676 t² - 10.52 t + 25.75 = 0.
        let (d, dd) = ray(0.26, 0.0);
        let t = c.hit(&d, dd);
        let expected = (5.26 - (5.26f64 * 5.26 - 1.0676 * 25.75).sqrt()) / 1.0676;
        assert!((t - expected).abs() < 1e-12, "{t} vs {expected}");
        // Near the end but over the segment, the body is in front of the end sphere.
        let (d, dd) = ray(0.2, 0.0);
        assert!((c.hit(&d, dd) - 4.5).abs() < 1e-12);
        // An axis-aligned capsule seen end-on: the near end sphere.
        let c = Capsule::new(V::new(0.0, 0.0, 5.0), V::new(0.0, 0.0, 8.0), 0.5);
        assert!((c.hit(&V::new(0.0, 0.0, 1.0), 1.0) - 4.5).abs() < 1e-12);
        let p = V::new(0.0, 0.0, 4.5);
        assert!((c.normal(&p) - V::new(0.0, 0.0, -1.0)).norm() < 1e-12);
    }

    #[test]
    fn cuboid_face_and_normal() {
        let rot = Rotation3::from_axis_angle(&V::y_axis(), 0.3).into_inner();
        let b = Cuboid::new(V::new(0.0, 0.0, 5.0), rot, V::new(1.0, 0.5, 0.25));
        let (d, dd) = ray(0.0, 0.0);
        let t = b.hit(&d, dd);
        // The face z_local = -0.25 tilted by 0.3 rad about y: hit where (p - c)·n = -0.25.
        let n = rot * V::z();
        let expected = 5.0 - 0.25 / n.z;
        assert!((t - expected).abs() < 1e-12, "{t} vs {expected}");
        assert!((b.normal(&(d * t)) + n).norm() < 1e-9);
    }

    #[test]
    fn cylinder_side_and_cap() {
        // Axis along z (looking down the axis): the near cap at z = 4.
        let c = Cylinder::new(
            V::new(0.0, 0.0, 4.0),
            V::new(0.0, 0.0, 6.0),
            1.0,
            Matrix3::identity(),
            0,
        );
        assert!((c.hit(&V::new(0.0, 0.0, 1.0), 1.0) - 4.0).abs() < 1e-12);
        let (d, dd) = ray(0.2, 0.1);
        assert!((c.hit(&d, dd) - 4.0).abs() < 1e-12);
        assert!((c.normal(&(d * 4.0)) - V::new(0.0, 0.0, -1.0)).norm() < 1e-12);
        // Axis along x at z = 5: the side at z = 4 in the middle, nothing past the end.
        let c = Cylinder::new(
            V::new(-1.0, 0.0, 5.0),
            V::new(1.0, 0.0, 5.0),
            1.0,
            Matrix3::identity(),
            4,
        );
        let (d, dd) = ray(0.0, 0.0);
        assert!((c.hit(&d, dd) - 4.0).abs() < 1e-12);
        let (d, dd) = ray(0.3, 0.0);
        assert_eq!(c.hit(&d, dd), f64::INFINITY);
    }

    #[test]
    fn cone_tip_and_base() {
        // Apex at z = 4, opening away from the eye, base at z = 6 radius 1: the surface is at
        // radius (z - 4)/2, so the ray x = k z meets it at z = 4 / (1 - 2k).
        let c = Cone::new(V::new(0.0, 0.0, 4.0), V::z(), 2.0, 1.0);
        for k in [0.05, 0.1, -0.15] {
            let (d, dd) = ray(k, 0.0);
            let t = c.hit(&d, dd);
            assert!(
                (t - 4.0 / (1.0 - 2.0 * f64::abs(k))).abs() < 1e-9,
                "{k}: {t}"
            );
        }
        // Pointing at the eye: the base disc is first.
        let c = Cone::new(V::new(0.0, 0.0, 6.0), -V::z(), 2.0, 1.0);
        assert!((c.hit(&V::new(0.0, 0.0, 1.0), 1.0) - 4.0).abs() < 1e-12);
    }
}
