//! Contact candidate links (the feet) and their contact vertices (spec §8.1): the reference gives
//! each link's contact state, the measured pose gives the vertices ("use the actual vertex
//! positions with the reference contact states, so that touchdown is forced"). The ground is the
//! plane z = 0 with normal +z, so every vertex's contact frame is E = [e_z, e_x, e_y].

use env_core::mocap::ContactState;
use env_core::model::{Robot, Sole};
use nalgebra::{DMatrix, Matrix6, Vector3, Vector6};

use super::ContactError;

/// Most vertices one link contributes (a face contact uses the four sole corners).
pub const MAX_VERTICES: usize = 4;

/// The contact frame [n, t1, t2] of a vertex on the flat ground.
pub const GROUND_FRAME: [Vector3<f64>; 3] = [
    Vector3::new(0.0, 0.0, 1.0),
    Vector3::new(1.0, 0.0, 0.0),
    Vector3::new(0.0, 1.0, 0.0),
];

/// A contact candidate link: a link with a box sole, its corners in the link frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ContactLink {
    pub link: usize,
    /// The sole with its corners moved inward by the margin: the contact vertices.
    pub sole: Sole,
    /// The sole's real corners, in the same order: what touches the floor.
    pub edges: [Vector3<f64>; 4],
}

impl ContactLink {
    /// The link named `name` of `robot`, which must have a box sole, with its corners moved
    /// `margin` (m) inward along both sole axes: the optimized centre of pressure then keeps that
    /// far from the real edge, where the foot would tip at the least model error.
    pub fn new(robot: &Robot, name: &str, margin: f64) -> Result<Self, ContactError> {
        let link = robot
            .link_index(name)
            .map_err(|e| ContactError::value("contact_links", e.to_string()))?;
        let sole = robot.sole(link).ok_or_else(|| {
            ContactError::value(
                "contact_links",
                format!("link {name:?} has no box collision to make a sole of"),
            )
        })?;
        let edges = sole.corners;
        let mut sole = sole;
        let c = sole.corners;
        let half_x = 0.5 * (c[2].x - c[0].x);
        let half_y = 0.5 * (c[1].y - c[0].y);
        if !(margin.is_finite() && margin >= 0.0 && margin < half_x.min(half_y)) {
            return Err(ContactError::value(
                "sole_margin",
                format!(
                    "must be in [0, {}) m for link {name:?}, got {margin}",
                    half_x.min(half_y)
                ),
            ));
        }
        let center = (c[0] + c[2]) * 0.5;
        for p in &mut sole.corners {
            p.x -= margin * (p.x - center.x).signum();
            p.y -= margin * (p.y - center.y).signum();
        }
        Ok(ContactLink { link, sole, edges })
    }
}

/// The contact vertices of one link in one control step, relative to the link origin (world axes).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Vertices {
    pub rel: [Vector3<f64>; MAX_VERTICES],
    /// The sole corner (0-3) each vertex is.
    pub corner: [usize; MAX_VERTICES],
    pub len: usize,
}

impl Vertices {
    pub fn as_slice(&self) -> &[Vector3<f64>] {
        &self.rel[..self.len]
    }
}

/// The vertices of a state from the sole corners `world` (world frame) of a link at `origin`:
/// face, all corners; edge, the sole edge lowest above the ground (heel strike or toe-off); point,
/// the lowest corner; none, no vertex.
pub fn select_vertices(
    state: ContactState,
    world: &[Vector3<f64>; 4],
    origin: &Vector3<f64>,
) -> Vertices {
    let mut out = Vertices::default();
    let mut push = |k: usize| {
        out.rel[out.len] = world[k] - origin;
        out.corner[out.len] = k;
        out.len += 1;
    };
    match state {
        ContactState::None => {}
        ContactState::Face => (0..4).for_each(&mut push),
        ContactState::Edge => {
            // Corners run around the sole, so (k, k+1) are its four edges.
            let k = (0..4)
                .min_by(|&a, &b| {
                    let ha = world[a].z + world[(a + 1) % 4].z;
                    let hb = world[b].z + world[(b + 1) % 4].z;
                    ha.total_cmp(&hb)
                })
                .unwrap_or(0);
            push(k);
            push((k + 1) % 4);
        }
        ContactState::Point => {
            let k = (0..4)
                .min_by(|&a, &b| world[a].z.total_cmp(&world[b].z))
                .unwrap_or(0);
            push(k);
        }
    }
    out
}

/// Keeps the vertices whose real sole corner (`edges`, world frame, corner order) is lower than
/// `height` above the floor: a planted vertex of the reference carries force only where the
/// robot's sole is. The corner, not the vertex the margin moved inward, which stands higher on a
/// tilted sole (6.5 mm at cmu_05_12's toe stand, so the toe never counted).
pub fn gate_vertices(verts: &mut Vertices, edges: &[Vector3<f64>; 4], height: f64) {
    let mut kept = 0;
    for v in 0..verts.len {
        if edges[verts.corner[v]].z < height {
            verts.rel[kept] = verts.rel[v];
            verts.corner[kept] = verts.corner[v];
            kept += 1;
        }
    }
    verts.len = kept;
}

/// Writes the G columns of the vertices of one link from column `3 * first` on:
/// G_i = J_Ci[:, 0:6]ᵀ R_i with R_ij = [E; [p_ij×]E] (§4.4.2.1, (4.7) and (4.13)).
pub fn write_g_columns(
    g: &mut DMatrix<f64>,
    first: usize,
    j_base: &Matrix6<f64>,
    vertices: &Vertices,
) {
    for (i, p) in vertices.as_slice().iter().enumerate() {
        for (k, e) in GROUND_FRAME.iter().enumerate() {
            let m = p.cross(e);
            let r = Vector6::new(e.x, e.y, e.z, m.x, m.y, m.z);
            g.column_mut(3 * (first + i) + k)
                .copy_from(&j_base.tr_mul(&r));
        }
    }
}

/// The wrench about the link origin (world axes) of vertex forces `f` (3 per vertex, contact
/// frame): w_i = Σ_j R_ij f_ij (4.7).
pub fn link_wrench(vertices: &Vertices, f: &[f64]) -> Vector6<f64> {
    let mut w = Vector6::zeros();
    for (p, fj) in vertices.as_slice().iter().zip(f.chunks_exact(3)) {
        let force = GROUND_FRAME[0] * fj[0] + GROUND_FRAME[1] * fj[1] + GROUND_FRAME[2] * fj[2];
        let m = p.cross(&force);
        w += Vector6::new(force.x, force.y, force.z, m.x, m.y, m.z);
    }
    w
}
