//! The observer-based LQR balance loops of spec §2.4 and §4: sagittal (2.4)–(2.6) for flat and geta
//! feet, frontal (2.9)–(2.10) for the cart-pendulum.
//!
//! Each control step: u = clip(−K(x̂ − x*)) (x* = 0 sagittal, x* = T y_ref frontal), then the observer
//! advances with the applied u and the measurement (spec §4 form that stays right under saturation,
//! see [`crate::control::DiscreteObserver`]). All buffers are preallocated: `act` does not allocate.

use crate::control::{discretize_zoh, kalman_gain, lqr, ControlError, DiscreteObserver};
use env_core::sim::models::{FlatFoot, Frontal, GetaFoot, PlanarModel};
use nalgebra::{DMatrix, DVector};

/// Weights, rate and actuator limits of one balance loop.
#[derive(Clone, Debug)]
pub struct BalanceConfig {
    /// State weight Q (n × n, PSD).
    pub q: DMatrix<f64>,
    /// Input weight R (m × m, PD).
    pub r: DMatrix<f64>,
    /// Observer process-noise intensity Q_o (n × n, PSD).
    pub q_o: DMatrix<f64>,
    /// Observer measurement-noise intensity R_o (p × p, PD).
    pub r_o: DMatrix<f64>,
    /// Control period in seconds.
    pub dt: f64,
    /// Symmetric actuator limits |u_i| ≤ u_limit[i] (may be +inf).
    pub u_limit: Vec<f64>,
}

/// Which loop: decides the measurement map and the shape checks.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BalancePlane {
    /// q = [θ0, θ1, θ2, l], u = [τ, f], y = q.
    SagittalFlat,
    /// q = [θ0, θ2, l], u = [τ, f], y = q.
    SagittalGeta,
    /// q = [y, θ], u = [f_y], y = [y_COP, y_COM] mapped by U (spec §3).
    Frontal,
}

impl BalancePlane {
    fn dofs(self) -> usize {
        match self {
            BalancePlane::SagittalFlat => 4,
            BalancePlane::SagittalGeta => 3,
            BalancePlane::Frontal => 2,
        }
    }

    fn inputs(self) -> usize {
        match self {
            BalancePlane::Frontal => 1,
            _ => 2,
        }
    }
}

/// Default measurement-noise intensity of the observer, R_o = 1e-4·I. With the default process
/// noise Q_o = blkdiag(0, I) (unknown forces at the acceleration level, the classical choice) each
/// measured coordinate gets a √2-damped observer of bandwidth (1/R_o)^¼ = 10 rad/s, faster than the
/// plant's unstable modes (4.1 rad/s). Q_o = I instead leaves velocity-estimate poles at −1 rad/s,
/// and R_o = 1e-6 (32 rad/s) makes the sampled flat-foot loop unstable at 500 Hz (spectral radius
/// 1.014, it couples with the 80 rad/s foot mode).
pub const DEFAULT_R_O: f64 = 1e-4;

/// Default state weight on the leg length l: 1 cm of leg-length error costs as much as 1 rad of
/// tilt. With Q = I the decoupled l double integrator gets a 10 N/m spring (any model error in m2
/// would make the leg sag by metres); this gives 1000 N/m and poles at −2.9 ± 2.9j.
pub const DEFAULT_Q_LEG: f64 = 1e4;

/// Default weight of the frontal COP position y: 1 cm of COP error weighs like 0.1 rad of tilt, so
/// the COP settles on its reference in about 2 s instead of 8 s with Q = I.
pub const DEFAULT_Q_COP: f64 = 100.0;

impl BalanceConfig {
    fn with(plane: BalancePlane, r: f64, u_limit: Vec<f64>, dt: f64) -> Self {
        let k = plane.dofs();
        let m = plane.inputs();
        let mut q = DMatrix::identity(2 * k, 2 * k);
        match plane {
            BalancePlane::SagittalFlat | BalancePlane::SagittalGeta => {
                q[(k - 1, k - 1)] = DEFAULT_Q_LEG
            }
            BalancePlane::Frontal => q[(0, 0)] = DEFAULT_Q_COP,
        }
        let mut q_o = DMatrix::zeros(2 * k, 2 * k);
        q_o.view_mut((k, k), (k, k)).fill_with_identity();
        BalanceConfig {
            q,
            r: DMatrix::identity(m, m) * r,
            q_o,
            r_o: DMatrix::identity(k, k) * DEFAULT_R_O,
            dt,
            u_limit,
        }
    }

    /// Flat feet: Q = I8 but Q_ll = 1e4, R = 1e-2·I2, limits ±400 N·m ankle torque, ±600 N leg force, 500 Hz.
    pub fn sagittal_flat_default() -> Self {
        Self::with(BalancePlane::SagittalFlat, 1e-2, vec![400.0, 600.0], 0.002)
    }

    /// Geta feet: Q = I6 but Q_ll = 1e4, R = 1e-3·I2, limits ±400 N·m, ±600 N, 500 Hz.
    pub fn sagittal_geta_default() -> Self {
        Self::with(BalancePlane::SagittalGeta, 1e-3, vec![400.0, 600.0], 0.002)
    }

    /// Frontal: Q = diag(100, 1, 1, 1), R = 1e-3, limit ±600 N lateral force, 500 Hz.
    pub fn frontal_default() -> Self {
        Self::with(BalancePlane::Frontal, 1e-3, vec![600.0], 0.002)
    }

    pub fn default_for(plane: BalancePlane) -> Self {
        match plane {
            BalancePlane::SagittalFlat => Self::sagittal_flat_default(),
            BalancePlane::SagittalGeta => Self::sagittal_geta_default(),
            BalancePlane::Frontal => Self::frontal_default(),
        }
    }
}

/// Spectral radius of the sampled loop [x; x̂]ₖ₊₁ = T [x; x̂]ₖ: plant x⁺ = Φx + Γu, observer
/// x̂⁺ = Φ_o x̂ + Γ_u u + Γ_y Cx, u = −Kx̂ (no saturation).
fn sampled_spectral_radius(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    c: &DMatrix<f64>,
    k: &DMatrix<f64>,
    observer: &DiscreteObserver,
    dt: f64,
) -> Result<f64, ControlError> {
    let n = a.nrows();
    let (phi, gamma) = discretize_zoh(a, b, dt)?;
    let mut t = DMatrix::zeros(2 * n, 2 * n);
    t.view_mut((0, 0), (n, n)).copy_from(&phi);
    t.view_mut((0, n), (n, n)).copy_from(&(-&gamma * k));
    t.view_mut((n, 0), (n, n))
        .copy_from(&(&observer.gamma_y * c));
    t.view_mut((n, n), (n, n))
        .copy_from(&(&observer.phi - &observer.gamma_u * k));
    Ok(t.complex_eigenvalues()
        .iter()
        .fold(0.0, |acc, l| acc.max(l.norm())))
}

/// Observer-based LQR balance controller for one plane.
#[derive(Clone, Debug)]
pub struct LqrBalance {
    plane: BalancePlane,
    a: DMatrix<f64>,
    b: DMatrix<f64>,
    k: DMatrix<f64>,
    f: DMatrix<f64>,
    observer: DiscreteObserver,
    /// Frontal measurement map U (spec §3) from [y_COP, y_COM] to [y, θ]; identity otherwise.
    measurement_map: DMatrix<f64>,
    u_limit: Vec<f64>,
    dt: f64,
    target: DVector<f64>,
    x_hat: DVector<f64>,
    x_applied: DVector<f64>,
    x_rate: DVector<f64>,
    // Scratch buffers of `act`.
    err: DVector<f64>,
    u: DVector<f64>,
    y_raw: DVector<f64>,
    y: DVector<f64>,
    innovation: DVector<f64>,
}

impl LqrBalance {
    /// The sagittal flat-foot loop from the model's exact linearization (spec §1).
    pub fn flat(model: &FlatFoot, config: &BalanceConfig) -> Result<Self, ControlError> {
        let (a, b) = model.state_space();
        Self::new(BalancePlane::SagittalFlat, &a, &b, config, 0.0)
    }

    /// The sagittal geta-foot loop from the model's exact linearization (spec §2).
    pub fn geta(model: &GetaFoot, config: &BalanceConfig) -> Result<Self, ControlError> {
        let (a, b) = model.state_space();
        Self::new(BalancePlane::SagittalGeta, &a, &b, config, 0.0)
    }

    /// The frontal loop (spec §3) with the measurement map U of its pendulum length.
    pub fn frontal(model: &Frontal, config: &BalanceConfig) -> Result<Self, ControlError> {
        let (a, b) = model.state_space();
        Self::new(BalancePlane::Frontal, &a, &b, config, model.params.l0)
    }

    /// Builds the loop for `plane` from the model's (A, B) (spec §4 state space, x = [q; q̇]).
    /// `l0` is the pendulum length of the frontal measurement map and is ignored otherwise.
    pub fn new(
        plane: BalancePlane,
        a: &DMatrix<f64>,
        b: &DMatrix<f64>,
        config: &BalanceConfig,
        frontal_l0: f64,
    ) -> Result<Self, ControlError> {
        let k_dofs = plane.dofs();
        let n = 2 * k_dofs;
        let m = plane.inputs();
        if a.shape() != (n, n) {
            return Err(ControlError::Shape {
                name: "A",
                expected: format!("({n}, {n}) for {plane:?}"),
                got: a.shape(),
            });
        }
        if b.shape() != (n, m) {
            return Err(ControlError::Shape {
                name: "B",
                expected: format!("({n}, {m}) for {plane:?}"),
                got: b.shape(),
            });
        }
        if config.u_limit.len() != m || config.u_limit.iter().any(|&l| l.is_nan() || l <= 0.0) {
            return Err(ControlError::InvalidValue {
                name: "u_limit",
                reason: format!(
                    "must hold {m} limits > 0 (may be inf) for {plane:?}, got {:?}",
                    config.u_limit
                ),
            });
        }
        let measurement_map = if plane == BalancePlane::Frontal {
            if !(frontal_l0.is_finite() && frontal_l0 > 0.0) {
                return Err(ControlError::InvalidValue {
                    name: "l0",
                    reason: format!("must be a finite length > 0, got {frontal_l0}"),
                });
            }
            DMatrix::from_row_slice(2, 2, &[1.0, 0.0, -1.0 / frontal_l0, 1.0 / frontal_l0])
        } else {
            DMatrix::identity(k_dofs, k_dofs)
        };
        let mut c = DMatrix::zeros(k_dofs, n);
        c.view_mut((0, 0), (k_dofs, k_dofs)).fill_with_identity();
        let k = lqr(a, b, &config.q, &config.r)?.k;
        let f = kalman_gain(a, &c, &config.q_o, &config.r_o)?;
        let observer = DiscreteObserver::new(a, b, &c, &f, config.dt)?;
        let rho = sampled_spectral_radius(a, b, &c, &k, &observer, config.dt)?;
        if rho >= 1.0 {
            return Err(ControlError::InvalidValue {
                name: "dt",
                reason: format!(
                    "the gains are stable in continuous time, but the sampled loop (plant with ZOH \
                     input, observer and controller at dt = {} s) has spectral radius {rho:.6} >= 1; \
                     use a smaller dt, a larger R or a slower observer (larger R_o)",
                    config.dt
                ),
            });
        }
        Ok(LqrBalance {
            plane,
            a: a.clone(),
            b: b.clone(),
            k,
            f,
            observer,
            measurement_map,
            u_limit: config.u_limit.clone(),
            dt: config.dt,
            target: DVector::zeros(n),
            x_hat: DVector::zeros(n),
            x_applied: DVector::zeros(n),
            x_rate: DVector::zeros(n),
            err: DVector::zeros(n),
            u: DVector::zeros(m),
            y_raw: DVector::zeros(k_dofs),
            y: DVector::zeros(k_dofs),
            innovation: DVector::zeros(k_dofs),
        })
    }

    /// Sets x̂ to `x0` (zero if `None`) and clears the last-step records.
    pub fn reset(&mut self, x0: Option<&[f64]>) -> Result<(), ControlError> {
        match x0 {
            Some(x) => {
                self.check_len("x0", x, self.x_hat.len())?;
                self.x_hat.copy_from_slice(x);
            }
            None => self.x_hat.fill(0.0),
        }
        self.x_applied.copy_from(&self.x_hat);
        self.x_rate.fill(0.0);
        self.u.fill(0.0);
        Ok(())
    }

    /// One control step: `y` is the measured configuration (sagittal: q; frontal: [y_COP, y_COM]);
    /// `out` receives the clipped input u (sagittal [τ, f] with f the force on top of m2·g gravity
    /// compensation; frontal [f_y]). The observer advances with that u.
    pub fn act(&mut self, y: &[f64], out: &mut [f64]) -> Result<(), ControlError> {
        self.check_len("y", y, self.y.len())?;
        self.check_len("out", out, self.u.len())?;
        if y.iter().any(|v| !v.is_finite()) {
            return Err(ControlError::InvalidValue {
                name: "y",
                reason: format!("measurements must be finite, got {y:?}"),
            });
        }
        self.y_raw.copy_from_slice(y);
        self.y.gemv(1.0, &self.measurement_map, &self.y_raw, 0.0);

        self.err.copy_from(&self.x_hat);
        self.err -= &self.target;
        self.u.gemv(-1.0, &self.k, &self.err, 0.0);
        for (u, &lim) in self.u.iter_mut().zip(&self.u_limit) {
            *u = u.clamp(-lim, lim);
        }
        out.copy_from_slice(self.u.as_slice());

        // x̂̇ = A x̂ + B u + F (y − C x̂), the rate (2.6) whose lower half the geta COP uses.
        self.x_applied.copy_from(&self.x_hat);
        for (i, e) in self.innovation.iter_mut().enumerate() {
            *e = self.y[i] - self.x_hat[i];
        }
        self.x_rate.gemv(1.0, &self.a, &self.x_hat, 0.0);
        self.x_rate.gemv(1.0, &self.b, &self.u, 1.0);
        self.x_rate.gemv(1.0, &self.f, &self.innovation, 1.0);

        self.observer
            .step_into(&self.x_applied, &self.u, &self.y, &mut self.x_hat);
        Ok(())
    }

    /// Frontal (2.9): u = K(T y_ref − x̂), i.e. the target x* = [y_ref, 0, 0, 0]. Sagittal: error.
    pub fn set_cop_reference(&mut self, y_ref: f64) -> Result<(), ControlError> {
        if self.plane != BalancePlane::Frontal || !y_ref.is_finite() {
            return Err(ControlError::InvalidValue {
                name: "y_ref",
                reason: "a finite COP reference is only defined for the frontal loop".into(),
            });
        }
        self.target.fill(0.0);
        self.target[0] = y_ref;
        Ok(())
    }

    fn check_len(&self, name: &'static str, v: &[f64], want: usize) -> Result<(), ControlError> {
        if v.len() == want {
            Ok(())
        } else {
            Err(ControlError::Shape {
                name,
                expected: format!("({want},) for {:?}", self.plane),
                got: (v.len(), 1),
            })
        }
    }

    /// x̂ for the next step (after `act`: the prediction x̂ₖ₊₁).
    pub fn estimate(&self) -> &[f64] {
        self.x_hat.as_slice()
    }

    /// x̂ₖ that produced the last action.
    pub fn applied_estimate(&self) -> &[f64] {
        self.x_applied.as_slice()
    }

    /// x̂̇ at the last step (continuous observer rate, spec (2.6)); its lower half is θ̂̈.
    pub fn estimate_rate(&self) -> &[f64] {
        self.x_rate.as_slice()
    }

    /// Frontal desired COP y_COP^d = x̂₁ (spec §3) of the estimate behind the last action.
    pub fn frontal_desired_cop(&self) -> Option<f64> {
        (self.plane == BalancePlane::Frontal).then(|| self.x_applied[0])
    }

    /// The state target x* of u = −K(x̂ − x*).
    pub fn target(&self) -> &[f64] {
        self.target.as_slice()
    }

    /// The clipped input of the last `act`.
    pub fn last_input(&self) -> &[f64] {
        self.u.as_slice()
    }

    pub fn plane(&self) -> BalancePlane {
        self.plane
    }

    pub fn gain(&self) -> &DMatrix<f64> {
        &self.k
    }

    pub fn observer_gain(&self) -> &DMatrix<f64> {
        &self.f
    }

    pub fn observer(&self) -> &DiscreteObserver {
        &self.observer
    }

    pub fn u_limit(&self) -> &[f64] {
        &self.u_limit
    }

    pub fn dt(&self) -> f64 {
        self.dt
    }

    pub fn measurement_map(&self) -> &DMatrix<f64> {
        &self.measurement_map
    }

    pub fn state_dim(&self) -> usize {
        self.x_hat.len()
    }

    pub fn input_dim(&self) -> usize {
        self.u.len()
    }

    pub fn measurement_dim(&self) -> usize {
        self.y.len()
    }
}
