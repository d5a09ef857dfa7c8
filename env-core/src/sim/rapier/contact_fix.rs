//! The cylinder contact fix: a query dispatcher that recomputes every contact manifold of a pair
//! involving a cylinder at every step.
//!
//! Parry reuses a convex-convex manifold while its points drift less than 1 mm and its normal turns
//! less than 1 degree. On a rolling cylinder the reused contact lags 1-3 mm behind the axis, and the
//! normal force through that stale point does positive work: a free cylinder gains ~12% kinetic
//! energy in 10 s and one at rest starts rolling by itself (see `shared/notes/rapier.md`). Forcing a
//! fresh manifold removes the pump; the old points are kept so warm-start impulses still transfer.
//!
//! Rapier's own pose-level contact recycling (`IntegrationParameters::contact_recycling`) skips the
//! dispatcher altogether, so [`super::World`] turns it off as well.
//!
//! Box edges on the cylinder (the geta teeth). A rounded box touching the cylinder along one of its
//! rounded edges (the tooth's lower inner edge, normal ~20 degrees off the bottom face) is clipped
//! by parry as the box's bottom FACE against the cylinder's side line. The line then sits on the
//! face's border, and a micro-radian of yaw decides which part of it survives the clipping: the
//! tooth's 10 cm line contact collapses to one end point, and the end that survives flips between
//! steps. Seed 38 of the geta torque run (issue 4) stood on the heel tooth's inner end and the toe
//! tooth's outer end (a diagonal), and one 2 ms step spun the 0.8 kg foot to -75 rad/s about its
//! roll axis. [`EdgeFeatureCuboid`] gives the solver the edge itself, so parallel edge-line clipping
//! keeps both ends of the line contact.

use rapier3d_f64::geometry::{ContactData, ContactManifold, ContactManifoldData};
use rapier3d_f64::math::{Pose, Real, Vector};
use rapier3d_f64::parry::query::details::{contact_manifold_pfm_pfm, NormalConstraints};
use rapier3d_f64::parry::query::{
    ClosestPoints, Contact, ContactManifoldsWorkspace, DefaultQueryDispatcher,
    NonlinearRigidMotion, PersistentQueryDispatcher, QueryDispatcher, ShapeCastHit,
    ShapeCastOptions, ShapeDistance, ShapeIntersection, Unsupported,
};
use rapier3d_f64::parry::shape::{
    Cuboid, PackedFeatureId, PolygonalFeature, PolygonalFeatureMap, Shape, ShapeType, SupportMap,
};

type Manifold = ContactManifold;

/// Parry's default dispatcher, except that manifolds of pairs with a cylinder are never reused.
#[derive(Clone, Copy, Debug, Default)]
pub struct CylinderContactDispatcher;

fn is_cylinder(shape: &dyn Shape) -> bool {
    matches!(
        shape.shape_type(),
        ShapeType::Cylinder | ShapeType::RoundCylinder
    )
}

/// A cuboid whose support feature toward a contact on one of its edges is that edge, not a face.
///
/// Parry's cuboid always answers with the face most aligned with the normal (`Cuboid::support_face`).
/// Here the closest point found by GJK (`hint`) and the normal tell where the contact really is:
/// on a face (the normal along one axis), or on a rounded edge (the point on two bounds and the
/// normal leaning out of both). At a vertex the edge kept is the one most perpendicular to the
/// normal.
struct EdgeFeatureCuboid<'a> {
    cuboid: &'a Cuboid,
    /// The cylinder's axis in the cuboid's frame: only an edge along it makes a line contact;
    /// an edge across it touches at one point, where the face's clipping (with its speculative
    /// points) is the better feature.
    cylinder_axis: Vector,
}

/// Relative tolerance for "on the bound": GJK's witness points are convex combinations of the
/// cuboid's vertices, exact to rounding.
const ON_BOUND_TOL: Real = 1.0e-9;
/// Smallest normal component (unit normal) along a face's axis for a contact to count as on the
/// rounded edge beyond that face (1e-4 rad); below it the face's own clipping is exact.
const EDGE_NORMAL_MIN: Real = 1.0e-4;
/// Cosine of the largest angle (25 degrees) between an edge and the cylinder's axis for the edge to
/// be clipped as a line contact.
const EDGE_ALONG_AXIS_MIN: Real = 0.9;

impl SupportMap for EdgeFeatureCuboid<'_> {
    fn local_support_point(&self, dir: Vector) -> Vector {
        self.cuboid.local_support_point(dir)
    }
}

impl PolygonalFeatureMap for EdgeFeatureCuboid<'_> {
    fn local_support_feature(&self, dir: Vector, out: &mut PolygonalFeature) {
        self.cuboid.local_support_feature(dir, out);
    }

    fn local_support_feature_toward(&self, dir: Vector, hint: Vector, out: &mut PolygonalFeature) {
        let he = self.cuboid.half_extents;
        let tol = ON_BOUND_TOL * he.max_element();
        // An axis bounds the contact if the point is on that bound and the normal leans out of
        // it: a flat face on the cylinder has its normal exactly along the face's axis, wherever
        // on the face GJK put the point (possibly on its border).
        let bounding = [0, 1, 2]
            .map(|i| hint[i].abs() >= he[i] - tol && dir[i] * hint[i].signum() > EDGE_NORMAL_MIN);
        if bounding.iter().filter(|&&b| b).count() < 2 {
            *out = self.cuboid.support_face(dir);
            return;
        }
        // The free axis: the one not bounding, or at a vertex the one most perpendicular to the
        // normal.
        let free = if bounding.iter().all(|&b| b) {
            (0..3)
                .min_by(|&a, &b| dir[a].abs().total_cmp(&dir[b].abs()))
                .unwrap_or(0)
        } else {
            (0..3).find(|&i| !bounding[i]).unwrap_or(0)
        };
        if self.cylinder_axis[free].abs() < EDGE_ALONG_AXIS_MIN {
            *out = self.cuboid.support_face(dir);
            return;
        }
        let mut a = Vector::new(
            he.x.copysign(hint.x),
            he.y.copysign(hint.y),
            he.z.copysign(hint.z),
        );
        let mut b = a;
        a[free] = -he[free];
        b[free] = he[free];
        // Ids in the cuboid's scheme (one bit per negative coordinate: x bit 2, y bit 1, z bit 0;
        // vertex ids even), so that matching with the previous step's points keeps warm starts.
        let bits = |v: Vector| {
            (u32::from(v.x < 0.0) << 2) | (u32::from(v.y < 0.0) << 1) | u32::from(v.z < 0.0)
        };
        let (va, vb) = (bits(a) * 2, bits(b) * 2);
        let edge = PackedFeatureId::edge((va.max(vb) << 4) | va.min(vb));
        *out = PolygonalFeature {
            vertices: [a, b, b, b],
            vids: [
                PackedFeatureId::vertex(va),
                PackedFeatureId::vertex(vb),
                PackedFeatureId::vertex(vb),
                PackedFeatureId::vertex(vb),
            ],
            eids: [edge; 4],
            fid: edge,
            num_vertices: 2,
        };
    }
}

/// The cuboid (inner shape and border radius) of a box or rounded box.
fn as_box(shape: &dyn Shape) -> Option<(&Cuboid, Real)> {
    shape.as_cuboid().map(|c| (c, 0.0)).or_else(|| {
        shape
            .as_round_cuboid()
            .map(|r| (&r.inner_shape, r.border_radius))
    })
}

/// The box-cylinder manifold with [`EdgeFeatureCuboid`], or `None` if the pair is not a box and
/// a (plain) cylinder.
fn box_cylinder_manifold(
    pos12: &Pose,
    g1: &dyn Shape,
    g2: &dyn Shape,
    nc1: Option<&dyn NormalConstraints>,
    nc2: Option<&dyn NormalConstraints>,
    prediction: Real,
    manifold: &mut Manifold,
) -> Option<()> {
    // Parry's cylinder runs along its local y.
    if let (Some((c, r)), Some(cy)) = (as_box(g1), g2.as_cylinder()) {
        let f = EdgeFeatureCuboid {
            cuboid: c,
            cylinder_axis: pos12.rotation * Vector::Y,
        };
        contact_manifold_pfm_pfm(pos12, &f, r, nc1, cy, 0.0, nc2, prediction, manifold);
        return Some(());
    }
    let (cy, (c, r)) = (g1.as_cylinder()?, as_box(g2)?);
    let f = EdgeFeatureCuboid {
        cuboid: c,
        cylinder_axis: pos12.rotation.inverse() * Vector::Y,
    };
    contact_manifold_pfm_pfm(pos12, cy, 0.0, nc1, &f, r, nc2, prediction, manifold);
    Some(())
}

impl QueryDispatcher for CylinderContactDispatcher {
    fn intersection_test(
        &self,
        pos12: &Pose,
        g1: &dyn Shape,
        g2: &dyn Shape,
    ) -> Result<ShapeIntersection, Unsupported> {
        DefaultQueryDispatcher.intersection_test(pos12, g1, g2)
    }

    fn distance(
        &self,
        pos12: &Pose,
        g1: &dyn Shape,
        g2: &dyn Shape,
    ) -> Result<ShapeDistance, Unsupported> {
        DefaultQueryDispatcher.distance(pos12, g1, g2)
    }

    fn contact(
        &self,
        pos12: &Pose,
        g1: &dyn Shape,
        g2: &dyn Shape,
        prediction: Real,
    ) -> Result<Option<Contact>, Unsupported> {
        DefaultQueryDispatcher.contact(pos12, g1, g2, prediction)
    }

    fn closest_points(
        &self,
        pos12: &Pose,
        g1: &dyn Shape,
        g2: &dyn Shape,
        max_dist: Real,
    ) -> Result<ClosestPoints, Unsupported> {
        DefaultQueryDispatcher.closest_points(pos12, g1, g2, max_dist)
    }

    fn cast_shapes(
        &self,
        pos12: &Pose,
        local_vel12: Vector,
        g1: &dyn Shape,
        g2: &dyn Shape,
        options: ShapeCastOptions,
    ) -> Result<Option<ShapeCastHit>, Unsupported> {
        DefaultQueryDispatcher.cast_shapes(pos12, local_vel12, g1, g2, options)
    }

    fn cast_shapes_nonlinear(
        &self,
        motion1: &NonlinearRigidMotion,
        g1: &dyn Shape,
        motion2: &NonlinearRigidMotion,
        g2: &dyn Shape,
        start_time: Real,
        end_time: Real,
        stop_at_penetration: bool,
    ) -> Result<Option<ShapeCastHit>, Unsupported> {
        DefaultQueryDispatcher.cast_shapes_nonlinear(
            motion1,
            g1,
            motion2,
            g2,
            start_time,
            end_time,
            stop_at_penetration,
        )
    }
}

impl PersistentQueryDispatcher<ContactManifoldData, ContactData> for CylinderContactDispatcher {
    fn contact_manifolds(
        &self,
        pos12: &Pose,
        g1: &dyn Shape,
        g2: &dyn Shape,
        prediction: Real,
        manifolds: &mut Vec<Manifold>,
        workspace: &mut Option<ContactManifoldsWorkspace>,
    ) -> Result<(), Unsupported> {
        if g1.is_convex() && g2.is_convex() && (is_cylinder(g1) || is_cylinder(g2)) {
            if manifolds.is_empty() {
                manifolds.push(Manifold::new());
            }
            return self.contact_manifold_convex_convex(
                pos12,
                g1,
                g2,
                None,
                None,
                prediction,
                &mut manifolds[0],
            );
        }
        if is_cylinder(g1) || is_cylinder(g2) {
            // Also covers the sub-manifolds of a composite partner (mesh floor, compound foot):
            // the default dispatcher recomputes each through its own convex-convex path.
            manifolds
                .iter_mut()
                .for_each(Manifold::mark_shapes_deformed);
        }
        DefaultQueryDispatcher.contact_manifolds(pos12, g1, g2, prediction, manifolds, workspace)
    }

    fn contact_manifold_convex_convex(
        &self,
        pos12: &Pose,
        g1: &dyn Shape,
        g2: &dyn Shape,
        normal_constraints1: Option<&dyn NormalConstraints>,
        normal_constraints2: Option<&dyn NormalConstraints>,
        prediction: Real,
        manifold: &mut Manifold,
    ) -> Result<(), Unsupported> {
        if is_cylinder(g1) || is_cylinder(g2) {
            manifold.mark_shapes_deformed();
            let (nc1, nc2) = (normal_constraints1, normal_constraints2);
            if box_cylinder_manifold(pos12, g1, g2, nc1, nc2, prediction, manifold).is_some() {
                return Ok(());
            }
        }
        DefaultQueryDispatcher.contact_manifold_convex_convex(
            pos12,
            g1,
            g2,
            normal_constraints1,
            normal_constraints2,
            prediction,
            manifold,
        )
    }
}
