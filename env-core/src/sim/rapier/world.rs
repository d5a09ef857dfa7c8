//! The rapier world of issue 4: a floor, a free-rolling cylinder with its axis along world y,
//! gravity along -z, scheduled pushes, and one physics step that resets the user forces.
//!
//! Frames: x forward, y left (the cylinder axis), z up. The floor's top surface is z = 0.

use rapier3d_f64::na::Unit;
use rapier3d_f64::prelude::*;

use super::contact_fix::CylinderContactDispatcher;
use super::push::Push;
use crate::env::{require_non_negative, require_positive, EnvError};

/// Physics step (s). At 1 ms with 4 substeps a rolling cylinder keeps its mechanical energy to
/// 1.4e-4 (half-space floor) and 7.8e-5 (box floor) of its kinetic energy over 10 s, and a spun
/// or slid one settles at the analytic rolling speed to 2e-4 (tests/rapier_world.rs). The notes
/// measured a 31-DOF humanoid at ~400 us/step there, ~115 us at 2 ms with 1 substep: cost scales
/// with substeps, so an env may trade them down once its controller is shown stable.
pub const DEFAULT_DT: f64 = 1.0e-3;
/// Solver substeps per physics step (rapier's `num_solver_iterations`).
pub const DEFAULT_SUBSTEPS: usize = 4;
/// Cylinder radius of the dissertation's experiments (spec, Ch. 2): 0.254 m.
pub const DEFAULT_CYLINDER_RADIUS: f64 = 0.254;

/// Softness of rapier's contact constraints: a contact's penetration is corrected like a
/// spring-damper of this natural frequency and damping ratio (rapier's `SpringCoefficients`).
/// Stiffer contacts sink less under load; the solver needs substeps to hold them (see
/// `geta/CylinderBalance-v0`'s module doc for the measurements).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ContactSoftness {
    /// Natural frequency (Hz).
    pub natural_frequency: f64,
    pub damping_ratio: f64,
}

impl ContactSoftness {
    /// Rapier's default for contacts between two moving bodies: 30 Hz, damping ratio 10.
    pub const RAPIER_DEFAULT: ContactSoftness = ContactSoftness {
        natural_frequency: 30.0,
        damping_ratio: 10.0,
    };
    /// Rapier's default for contacts with a fixed body (the floor): 60 Hz, damping ratio 10.
    pub const RAPIER_STATIC_DEFAULT: ContactSoftness = ContactSoftness {
        natural_frequency: 60.0,
        damping_ratio: 10.0,
    };

    /// Checks both coefficients, naming them after `field`.
    pub fn validate(&self, field: &str) -> Result<(), EnvError> {
        require_positive(
            &format!("{field}.natural_frequency"),
            self.natural_frequency,
        )?;
        require_positive(&format!("{field}.damping_ratio"), self.damping_ratio)
    }

    fn rapier(&self) -> SpringCoefficients<f64> {
        SpringCoefficients {
            natural_frequency: self.natural_frequency,
            damping_ratio: self.damping_ratio,
        }
    }
}

/// The shape of the floor; both have their top surface at z = 0.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum FloorShape {
    /// An infinite half-space z <= 0.
    HalfSpace,
    /// A box 100 m x 100 m x 1 m (a convex-convex pair with the cylinder, the case where parry's
    /// manifold reuse pumps energy without the contact fix).
    Box,
}

/// The floor: a fixed body.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FloorConfig {
    pub shape: FloorShape,
    /// Coulomb friction coefficient; a pair uses the mean of its two colliders' coefficients
    /// (rapier's default combine rule).
    pub friction: f64,
}

impl Default for FloorConfig {
    fn default() -> Self {
        Self {
            shape: FloorShape::HalfSpace,
            friction: 1.0,
        }
    }
}

/// The cylinder's rotational inertia.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum CylinderInertia {
    /// Uniform solid: axial m r²/2, transverse m (3 r² + L²)/12.
    Solid,
    /// Thin-walled tube: axial m r², transverse m (6 r² + L²)/12.
    ThinWalled,
    /// Explicit principal moments about the centre of mass (kg m²).
    Explicit { axial: f64, transverse: f64 },
}

/// The free-rolling cylinder, axis along world y, centre initially at (x, 0, radius).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CylinderConfig {
    pub radius: f64,
    /// Length along the axis (m).
    pub length: f64,
    pub mass: f64,
    pub inertia: CylinderInertia,
    pub friction: f64,
    /// Initial x of the axis (m).
    pub x: f64,
}

impl Default for CylinderConfig {
    /// r = 0.254 m (the dissertation's), m = 157 kg (its Ch. 3 model's m0), 1 m long, solid.
    fn default() -> Self {
        Self {
            radius: DEFAULT_CYLINDER_RADIUS,
            length: 1.0,
            mass: 157.0,
            inertia: CylinderInertia::Solid,
            friction: 1.0,
            x: 0.0,
        }
    }
}

impl CylinderConfig {
    /// (axial, transverse) principal moments about the centre of mass.
    pub fn principal_inertia(&self) -> (f64, f64) {
        let (m, r, l) = (self.mass, self.radius, self.length);
        match self.inertia {
            CylinderInertia::Solid => (0.5 * m * r * r, m * (3.0 * r * r + l * l) / 12.0),
            CylinderInertia::ThinWalled => (m * r * r, m * (6.0 * r * r + l * l) / 12.0),
            CylinderInertia::Explicit { axial, transverse } => (axial, transverse),
        }
    }

    fn validate(&self) -> Result<(), EnvError> {
        require_positive("cylinder.radius", self.radius)?;
        require_positive("cylinder.length", self.length)?;
        require_positive("cylinder.mass", self.mass)?;
        require_non_negative("cylinder.friction", self.friction)?;
        if !self.x.is_finite() {
            return Err(EnvError::config("cylinder.x", "must be finite"));
        }
        if let CylinderInertia::Explicit { axial, transverse } = self.inertia {
            require_positive("cylinder.inertia.axial", axial)?;
            require_positive("cylinder.inertia.transverse", transverse)?;
            // A rigid body's principal moments obey the triangle inequality; the axial one is
            // the sum of two second moments of which each transverse moment holds one.
            if axial > 2.0 * transverse {
                return Err(EnvError::config(
                    "cylinder.inertia",
                    format!("axial {axial} > 2 x transverse {transverse} is not a rigid body"),
                ));
            }
        }
        Ok(())
    }
}

/// Everything [`World::new`] needs.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WorldConfig {
    /// Physics step (s).
    pub dt: f64,
    /// Solver substeps per step.
    pub substeps: usize,
    /// Softness of contacts between two moving bodies (the feet on the cylinder).
    pub contact_softness: ContactSoftness,
    /// Softness of contacts with a fixed body (anything on the floor).
    pub static_contact_softness: ContactSoftness,
    /// Magnitude of gravity (m/s²), along -z.
    pub gravity: f64,
    pub floor: FloorConfig,
    /// `None` builds a world with only the floor.
    pub cylinder: Option<CylinderConfig>,
    /// Recompute the manifolds of cylinder pairs every step ([`CylinderContactDispatcher`]).
    /// Only a test that demonstrates the energy pump should turn it off.
    pub cylinder_contact_fix: bool,
    /// Solver substeps between rebuilds of the multibody mass matrix: 1 rebuilds it at every
    /// substep (rapier's behaviour), `k` at the step's start and every `k` substeps, the substeps
    /// between reusing it (the vendored rapier's `multibody_mass_matrix_interval`,
    /// `vendor/README.md`). The rebuild is most of a multi-substep step's cost.
    pub mass_matrix_interval: usize,
}

impl Default for WorldConfig {
    fn default() -> Self {
        Self {
            dt: DEFAULT_DT,
            substeps: DEFAULT_SUBSTEPS,
            contact_softness: ContactSoftness::RAPIER_DEFAULT,
            static_contact_softness: ContactSoftness::RAPIER_STATIC_DEFAULT,
            gravity: 9.81,
            floor: FloorConfig::default(),
            cylinder: Some(CylinderConfig::default()),
            cylinder_contact_fix: true,
            mass_matrix_interval: 1,
        }
    }
}

impl WorldConfig {
    pub fn validate(&self) -> Result<(), EnvError> {
        require_positive("dt", self.dt)?;
        if self.dt > 0.02 {
            return Err(EnvError::config(
                "dt",
                format!("must be <= 0.02 s for stable contacts, got {}", self.dt),
            ));
        }
        if self.substeps == 0 || self.substeps > 64 {
            return Err(EnvError::config(
                "substeps",
                format!("must be in 1..=64, got {}", self.substeps),
            ));
        }
        if self.mass_matrix_interval == 0 {
            return Err(EnvError::config(
                "mass_matrix_interval",
                "must be >= 1 (substeps between mass-matrix rebuilds), got 0",
            ));
        }
        self.contact_softness.validate("contact_softness")?;
        self.static_contact_softness
            .validate("static_contact_softness")?;
        require_non_negative("gravity", self.gravity)?;
        require_non_negative("floor.friction", self.floor.friction)?;
        if let Some(c) = &self.cylinder {
            c.validate()?;
        }
        Ok(())
    }
}

/// Handles and geometry of the world's cylinder.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Cylinder {
    pub body: RigidBodyHandle,
    pub collider: ColliderHandle,
    pub radius: f64,
    pub length: f64,
}

/// A rapier world with the floor, the optional cylinder and the push schedule.
///
/// One [`World::step`] advances `dt`: it applies the pushes active during the step, integrates,
/// then clears every user force and torque, so actuation (see [`super::Actuators`]) is applied anew
/// before each step. All bodies built through this type never sleep.
///
/// The rapier state is public in [`World::physics`] for building robots on it (multibodies via
/// [`World::insert_multibody_joint`], which zeroes rapier's default joint damping).
///
/// Determinism: single-threaded rapier with the same inputs gives bit-identical states.
pub struct World {
    /// The rapier state. Its query dispatcher and integration parameters are set by [`World::new`]:
    /// change them only knowingly.
    pub physics: PhysicsWorld,
    floor_body: RigidBodyHandle,
    floor_collider: ColliderHandle,
    cylinder: Option<Cylinder>,
    pushes: Vec<Push>,
    time: f64,
    /// Bodies holding user forces after a step (workspace, to avoid an allocation per step).
    loaded: Vec<RigidBodyHandle>,
}

impl World {
    pub fn new(config: &WorldConfig) -> Result<Self, EnvError> {
        config.validate()?;
        let mut physics = PhysicsWorld::new();
        physics.gravity = Vector::new(0.0, 0.0, -config.gravity);
        let p = &mut physics.integration_parameters;
        p.dt = config.dt;
        p.num_solver_iterations = config.substeps;
        p.multibody_mass_matrix_interval = config.mass_matrix_interval;
        p.contact_softness = config.contact_softness.rapier();
        p.static_contact_softness = config.static_contact_softness.rapier();
        // Per-point Coulomb friction stores a tangent impulse per contact, which the contact
        // readout needs (the default simplified model keeps one per manifold); multibody
        // contacts use Coulomb whatever this says.
        p.friction_model = FrictionModel::Coulomb;
        if config.cylinder_contact_fix {
            // Recycling would skip the dispatcher and freeze the contact anchors for up to 5 cm
            // of rolling, the very staleness the fix removes.
            p.contact_recycling = false;
            physics
                .narrow_phase
                .set_query_dispatcher(CylinderContactDispatcher);
        }

        let (floor_body, floor_collider) = match config.floor.shape {
            FloorShape::HalfSpace => physics.insert(
                RigidBodyBuilder::fixed(),
                ColliderBuilder::halfspace(Unit::new_unchecked(Vector::Z))
                    .friction(config.floor.friction),
            ),
            FloorShape::Box => physics.insert(
                RigidBodyBuilder::fixed().translation(Vector::new(0.0, 0.0, -0.5)),
                ColliderBuilder::cuboid(50.0, 50.0, 0.5).friction(config.floor.friction),
            ),
        };

        let cylinder = config.cylinder.map(|c| {
            let (axial, transverse) = c.principal_inertia();
            // Parry's cylinder axis is its local y, which is the world y we want.
            let mprops = MassProperties::new(
                Vector::ZERO,
                c.mass,
                Vector::new(transverse, axial, transverse),
            );
            let (body, collider) = physics.insert(
                RigidBodyBuilder::dynamic()
                    .translation(Vector::new(c.x, 0.0, c.radius))
                    .can_sleep(false),
                ColliderBuilder::cylinder(0.5 * c.length, c.radius)
                    .friction(c.friction)
                    .mass_properties(mprops),
            );
            Cylinder {
                body,
                collider,
                radius: c.radius,
                length: c.length,
            }
        });

        let mut world = Self {
            physics,
            floor_body,
            floor_collider,
            cylinder,
            pushes: Vec::new(),
            time: 0.0,
            loaded: Vec::new(),
        };
        world.refresh();
        Ok(world)
    }

    /// Physics step (s).
    pub fn dt(&self) -> f64 {
        self.physics.integration_parameters.dt
    }

    /// Simulated time since construction (s), as the sum of the steps taken.
    pub fn time(&self) -> f64 {
        self.time
    }

    pub fn cylinder(&self) -> Option<&Cylinder> {
        self.cylinder.as_ref()
    }

    pub fn floor_body(&self) -> RigidBodyHandle {
        self.floor_body
    }

    pub fn floor_collider(&self) -> ColliderHandle {
        self.floor_collider
    }

    /// Schedules a push (see [`Push`]); pushes already over are dropped at the next step.
    pub fn add_push(&mut self, push: Push) -> Result<(), EnvError> {
        push.validate()?;
        if !self.physics.bodies.contains(push.body) {
            return Err(EnvError::config("push.body", "is not a body of this world"));
        }
        self.pushes.push(push);
        Ok(())
    }

    /// The scheduled pushes not yet over.
    pub fn pushes(&self) -> &[Push] {
        &self.pushes
    }

    pub fn clear_pushes(&mut self) {
        self.pushes.clear();
    }

    /// Adds a dynamic box that never sleeps, with explicit mass (uniform density inertia).
    pub fn add_box(
        &mut self,
        half_extents: Vector,
        mass: f64,
        pose: Pose,
        friction: f64,
    ) -> Result<(RigidBodyHandle, ColliderHandle), EnvError> {
        require_positive("box.half_extents.x", half_extents.x)?;
        require_positive("box.half_extents.y", half_extents.y)?;
        require_positive("box.half_extents.z", half_extents.z)?;
        require_positive("box.mass", mass)?;
        require_non_negative("box.friction", friction)?;
        let collider = ColliderBuilder::cuboid(half_extents.x, half_extents.y, half_extents.z)
            .friction(friction)
            .mass(mass);
        let handles = self.physics.insert(
            RigidBodyBuilder::dynamic().pose(pose).can_sleep(false),
            collider,
        );
        self.refresh();
        Ok(handles)
    }

    /// Joins `child` to `parent` with a reduced-coordinate multibody joint and zeroes the
    /// default angular damping (0.1 per DOF) rapier gives every DOF of the multibody, the free
    /// root's included. Set any wanted damping after the whole multibody is built.
    pub fn insert_multibody_joint(
        &mut self,
        parent: RigidBodyHandle,
        child: RigidBodyHandle,
        joint: impl Into<GenericJoint>,
    ) -> Result<MultibodyJointHandle, EnvError> {
        let handle = self
            .physics
            .insert_multibody_joint(parent, child, joint)
            .ok_or_else(|| {
                EnvError::config(
                    "multibody joint",
                    "rapier refused it (it would close a kinematic loop or join a body twice)",
                )
            })?;
        if let Some((mb, _)) = self.physics.multibody_joints.get_mut(handle) {
            mb.damping_mut().fill(0.0);
        }
        self.refresh();
        Ok(handle)
    }

    /// Adds `displacement` (one value per DOF of the multibody holding `joint`, in rapier's
    /// generalized coordinates: the free root's 6 first if the root is dynamic) to the multibody's
    /// coordinates and moves its link bodies there (forward kinematics). Use it to pose a robot
    /// before the first step.
    pub fn displace_multibody(
        &mut self,
        joint: MultibodyJointHandle,
        displacement: &[f64],
    ) -> Result<(), EnvError> {
        let (mb, _) = self
            .physics
            .multibody_joints
            .get_mut(joint)
            .ok_or_else(|| EnvError::config("joint", "is not a multibody joint of this world"))?;
        // A fresh multibody learns whether its root is fixed (no root DOFs) or dynamic (a free
        // joint) at its first forward kinematics, taken here from the bodies' poses.
        mb.forward_kinematics(&self.physics.bodies, true);
        if displacement.len() != mb.ndofs() {
            return Err(EnvError::config(
                "displacement",
                format!(
                    "expected {} values (the multibody's DOFs), got {}",
                    mb.ndofs(),
                    displacement.len()
                ),
            ));
        }
        if displacement.iter().any(|d| !d.is_finite()) {
            return Err(EnvError::config("displacement", "values must be finite"));
        }
        mb.apply_displacements(displacement);
        mb.forward_kinematics(&self.physics.bodies, false);
        mb.update_rigid_bodies(&mut self.physics.bodies, true);
        self.refresh();
        Ok(())
    }

    /// Commits changes made to the rapier state without advancing time: mass properties of new
    /// bodies and colliders, multibody root types, contacts (a rapier step with dt = 0).
    ///
    /// Rapier computes a new body's mass only inside a step, and the step that does so integrates
    /// the multibody with the old (zero) masses, losing that step's dynamics. The builders of
    /// this type call it; call it yourself after inserting bodies through [`World::physics`].
    pub fn refresh(&mut self) {
        let dt = self.physics.integration_parameters.dt;
        self.physics.integration_parameters.dt = 0.0;
        self.physics.step();
        self.physics.integration_parameters.dt = dt;
    }

    /// World-frame (linear, angular) velocity of a multibody link's centre of mass of a multibody link, from the multibody's generalized velocities.
    ///
    /// Read link velocities here, not from the link's `RigidBody`: in rapier 0.36.1 a link body's
    /// stored velocity lags the multibody's by one step (measured: a torque applied before step k
    /// shows in `RigidBody::angvel` after step k + 1, while the pose has already moved).
    /// `None` if `body` is not a multibody link.
    ///
    /// Checked against analytic accelerations for fixed-root chains (revolute and spherical); on a
    /// free-floating pair its momenta agree with those of the link bodies to the integration error.
    pub fn link_velocity(&self, body: RigidBodyHandle) -> Option<(Vector, Vector)> {
        let id = self.physics.multibody_joints.rigid_body_link(body)?;
        let mb = self.physics.multibody_joints.get_multibody(id.multibody)?;
        let v = mb.body_jacobian(id.id) * mb.generalized_velocity();
        Some((Vector::new(v[0], v[1], v[2]), Vector::new(v[3], v[4], v[5])))
    }

    /// Advances one physics step: scheduled pushes, integration, then a reset of all user forces.
    pub fn step(&mut self) {
        let dt = self.dt();
        let (t0, t1) = (self.time, self.time + dt);
        for push in &self.pushes {
            push.apply(&mut self.physics.bodies, t0, t1);
        }
        self.pushes.retain(|p| p.end() > t1);
        self.physics.step();
        // Only the loaded bodies are touched: a mutable access flags a body as modified by the
        // user, which rapier then reprocesses at the next step.
        self.loaded.clear();
        self.loaded.extend(
            self.physics
                .bodies
                .iter()
                .filter(|(_, rb)| {
                    rb.user_force() != Vector::ZERO || rb.user_torque() != Vector::ZERO
                })
                .map(|(h, _)| h),
        );
        for &h in &self.loaded {
            if let Some(rb) = self.physics.bodies.get_mut(h) {
                rb.reset_forces(false);
                rb.reset_torques(false);
            }
        }
        self.time = t1;
    }

    /// Kinetic energy of all dynamic bodies (J).
    pub fn kinetic_energy(&self) -> f64 {
        self.physics
            .bodies
            .iter()
            .filter(|(_, rb)| rb.is_dynamic())
            .map(|(_, rb)| body_kinetic_energy(rb))
            .sum()
    }

    /// Gravitational potential energy of all dynamic bodies (J), zero at z = 0.
    pub fn potential_energy(&self) -> f64 {
        let g = self.physics.gravity;
        self.physics
            .bodies
            .iter()
            .filter(|(_, rb)| rb.is_dynamic())
            .map(|(_, rb)| -rb.mass() * g.dot(rb.center_of_mass()))
            .sum()
    }

    /// Kinetic plus potential energy (J).
    pub fn mechanical_energy(&self) -> f64 {
        self.kinetic_energy() + self.potential_energy()
    }
}

/// ½ m v·v + ½ ω·I ω with the world-frame inertia of the body's current pose.
pub fn body_kinetic_energy(rb: &RigidBody) -> f64 {
    let v = rb.linvel();
    let w = rb.angvel();
    let iw = world_inertia(rb) * w;
    0.5 * rb.mass() * v.dot(v) + 0.5 * w.dot(iw)
}

/// The body's inertia tensor about its centre of mass, in world axes.
pub fn world_inertia(rb: &RigidBody) -> Matrix {
    let local = rb
        .mass_properties()
        .local_mprops
        .reconstruct_inertia_matrix();
    let r = Matrix::from_quat(*rb.rotation());
    r * local * r.transpose()
}

/// Angular momentum of a body about `point` (world frame): m (c - p) x v + I ω.
pub fn body_angular_momentum(rb: &RigidBody, point: Vector) -> Vector {
    let c = rb.center_of_mass();
    rb.mass() * (c - point).cross(rb.linvel()) + world_inertia(rb) * rb.angvel()
}
