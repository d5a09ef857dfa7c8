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

use rapier3d_f64::geometry::{ContactData, ContactManifold, ContactManifoldData};
use rapier3d_f64::math::{Pose, Real, Vector};
use rapier3d_f64::parry::query::details::NormalConstraints;
use rapier3d_f64::parry::query::{
    ClosestPoints, Contact, ContactManifoldsWorkspace, DefaultQueryDispatcher,
    NonlinearRigidMotion, PersistentQueryDispatcher, QueryDispatcher, ShapeCastHit,
    ShapeCastOptions, ShapeDistance, ShapeIntersection, Unsupported,
};
use rapier3d_f64::parry::shape::{Shape, ShapeType};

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
