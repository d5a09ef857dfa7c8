//! The support polygon in the floor plane: the convex hull of the sole corners that touch it,
//! with the signed distance of a centre of pressure to it and the nearest point inside it.

use nalgebra::Vector2;

/// A convex polygon, counter-clockwise; one or two vertices for a point or a line contact.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Polygon {
    vertices: Vec<Vector2<f64>>,
}

fn cross(o: &Vector2<f64>, a: &Vector2<f64>, b: &Vector2<f64>) -> f64 {
    (a - o).perp(&(b - o))
}

/// Andrew's monotone chain over `sorted` (by x, then y): the convex hull's vertices,
/// counter-clockwise and without collinear ones, written to `out` (room for `2 * sorted.len()`);
/// returns how many. Fewer than three points are copied as they are. It allocates nothing, so
/// the tracker can take its support polygon every control step.
pub fn monotone_chain(sorted: &[Vector2<f64>], out: &mut [Vector2<f64>]) -> usize {
    let n = sorted.len();
    if n < 3 {
        out[..n].copy_from_slice(sorted);
        return n;
    }
    let mut k = 0;
    for p in sorted {
        while k >= 2 && cross(&out[k - 2], &out[k - 1], p) <= 0.0 {
            k -= 1;
        }
        out[k] = *p;
        k += 1;
    }
    // The upper chain may pop back to the last point, not past it.
    let lower = k + 1;
    for p in sorted[..n - 1].iter().rev() {
        while k >= lower && cross(&out[k - 2], &out[k - 1], p) <= 0.0 {
            k -= 1;
        }
        out[k] = *p;
        k += 1;
    }
    // The chain ends where it began.
    k - 1
}

impl Polygon {
    /// The convex hull of `points` (Andrew's monotone chain; collinear points dropped).
    pub fn hull(points: &[Vector2<f64>]) -> Polygon {
        let mut s = points.to_vec();
        s.sort_by(|a, b| a.x.total_cmp(&b.x).then(a.y.total_cmp(&b.y)));
        s.dedup_by(|a, b| (*a - *b).norm() < 1e-12);
        let mut vertices = vec![Vector2::zeros(); 2 * s.len()];
        let len = monotone_chain(&s, &mut vertices);
        vertices.truncate(len);
        Polygon { vertices }
    }

    pub fn vertices(&self) -> &[Vector2<f64>] {
        &self.vertices
    }

    pub fn is_empty(&self) -> bool {
        self.vertices.is_empty()
    }

    fn edges(&self) -> impl Iterator<Item = (&Vector2<f64>, &Vector2<f64>)> {
        let n = self.vertices.len();
        // A segment's one edge, not its two (there and back).
        let count = if n == 2 { 1 } else { n };
        (0..count).map(move |i| (&self.vertices[i], &self.vertices[(i + 1) % n]))
    }

    fn contains(&self, p: &Vector2<f64>) -> bool {
        self.vertices.len() >= 3 && self.edges().all(|(a, b)| cross(a, b, p) >= 0.0)
    }

    /// The point of the polygon nearest `p` (`p` itself inside); `None` when empty.
    pub fn nearest(&self, p: &Vector2<f64>) -> Option<Vector2<f64>> {
        match self.vertices.len() {
            0 => None,
            1 => Some(self.vertices[0]),
            _ if self.contains(p) => Some(*p),
            _ => self
                .edges()
                .map(|(a, b)| {
                    let ab = b - a;
                    let t = ((p - a).dot(&ab) / ab.norm_squared()).clamp(0.0, 1.0);
                    a + ab * t
                })
                .min_by(|x, y| (x - p).norm().total_cmp(&(y - p).norm())),
        }
    }

    /// The distance from `p` to the boundary, negative inside (+inf when empty).
    pub fn signed_distance(&self, p: &Vector2<f64>) -> f64 {
        let Some(near) = self.nearest(p) else {
            return f64::INFINITY;
        };
        if near != *p || !self.contains(p) {
            return (near - p).norm();
        }
        -self
            .edges()
            .map(|(a, b)| cross(a, b, p) / (b - a).norm())
            .fold(f64::INFINITY, f64::min)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn v(x: f64, y: f64) -> Vector2<f64> {
        Vector2::new(x, y)
    }

    fn near(a: Option<Vector2<f64>>, b: Vector2<f64>) -> bool {
        a.is_some_and(|a| (a - b).norm() < 1e-12)
    }

    #[test]
    fn the_hull_of_two_soles_is_their_outline_and_measures_distance_with_its_sign() {
        // Two 0.2 x 0.1 soles 0.2 m apart, with an inner point of each that is no vertex.
        let mut pts = Vec::new();
        for y in [0.1, -0.1] {
            for (x, dy) in [
                (0.1, 0.05),
                (-0.1, 0.05),
                (-0.1, -0.05),
                (0.1, -0.05),
                (0.0, 0.0),
            ] {
                pts.push(v(x, y + dy));
            }
        }
        let poly = Polygon::hull(&pts);
        assert_eq!(poly.vertices().len(), 4);
        assert!((poly.signed_distance(&v(0.0, 0.0)) + 0.1).abs() < 1e-12);
        assert!((poly.signed_distance(&v(0.3, 0.0)) - 0.2).abs() < 1e-12);
        assert!((poly.signed_distance(&v(0.13, 0.19)) - 0.05).abs() < 1e-12);
        assert!(near(poly.nearest(&v(0.3, 0.05)), v(0.1, 0.05)));
        assert!(near(poly.nearest(&v(0.01, 0.02)), v(0.01, 0.02)));
    }

    #[test]
    fn a_line_contact_has_no_inside_and_an_empty_support_no_nearest_point() {
        let line = Polygon::hull(&[v(0.1, 0.0), v(-0.1, 0.0), v(0.0, 0.0)]);
        assert_eq!(line.vertices().len(), 2);
        assert!(near(line.nearest(&v(0.05, 0.3)), v(0.05, 0.0)));
        assert!((line.signed_distance(&v(0.05, 0.0))).abs() < 1e-12);
        assert!((line.signed_distance(&v(0.2, 0.0)) - 0.1).abs() < 1e-12);
        let none = Polygon::hull(&[]);
        assert_eq!(none.nearest(&v(0.0, 0.0)), None);
        assert_eq!(none.signed_distance(&v(0.0, 0.0)), f64::INFINITY);
    }
}
