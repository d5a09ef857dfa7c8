//! The sagittal foot state machine of the static gait (dissertation §3.3.2, Figs. 3.2-3.3, spec §7.1).
//!
//! S is the swing foot, P the support foot. A step starts with S on top of the cylinder and P α
//! behind it; the states follow in a fixed order, so each tick only checks the exit of the current
//! one (a foot is "in support" when its force/torque sensor's normal force exceeds a threshold):
//!
//! | state | S does | exit |
//! |---|---|---|
//! | a `Roll` | rotates with P, rolling the cylinder α | rolled α and both feet at their targets |
//! | b `Shift` | holds its pose while the COP moves under P | S's normal force below the threshold |
//! | c `Lift` | lifts | its height reached [A] |
//! | d `Swing` | swings to P's pose rotated −α about the axis | above the target [A] |
//! | e `TouchDown` | descends | S in support for `settle_time` (stable contact) |
//!
//! After e, S and P swap and the next step starts in a.

use crate::control::ControlError;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FootPhase {
    Roll,
    Shift,
    Lift,
    Swing,
    TouchDown,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Foot {
    Left,
    Right,
}

impl Foot {
    pub fn other(self) -> Foot {
        match self {
            Foot::Left => Foot::Right,
            Foot::Right => Foot::Left,
        }
    }
}

/// The triggers' thresholds.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepThresholds {
    /// Cylinder roll per step α (rad).
    pub alpha: f64,
    /// Roll error and foot pose error (m or rad) accepted as "at the target".
    pub roll_tol: f64,
    pub pose_tol: f64,
    /// Normal force (N) above which a foot is in support.
    pub contact_force: f64,
    /// Lift height of S above the cylinder (m), and how close to it (or above the touchdown
    /// target, horizontally) counts as reached.
    pub lift_height: f64,
    pub reach_tol: f64,
    /// How long S must stay in support to end the touchdown (s).
    pub settle_time: f64,
}

impl Default for StepThresholds {
    fn default() -> Self {
        StepThresholds {
            alpha: 0.1,
            roll_tol: 0.005,
            pose_tol: 0.01,
            contact_force: 20.0,
            lift_height: 0.03,
            reach_tol: 0.005,
            settle_time: 0.1,
        }
    }
}

impl StepThresholds {
    pub fn validate(&self) -> Result<(), ControlError> {
        for (name, v) in [
            ("alpha", self.alpha),
            ("roll_tol", self.roll_tol),
            ("pose_tol", self.pose_tol),
            ("contact_force", self.contact_force),
            ("lift_height", self.lift_height),
            ("reach_tol", self.reach_tol),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(ControlError::InvalidValue {
                    name,
                    reason: format!("must be a finite number > 0, got {v}"),
                });
            }
        }
        if !(self.settle_time.is_finite() && self.settle_time >= 0.0) {
            return Err(ControlError::InvalidValue {
                name: "settle_time",
                reason: format!("must be a finite time >= 0 (s), got {}", self.settle_time),
            });
        }
        Ok(())
    }
}

/// What the machine reads each tick.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct StepSensors {
    /// Cylinder roll since the step started (rad, forward positive).
    pub roll: f64,
    /// Pose errors of P and S from their state-a targets (m or rad, the larger of position and
    /// orientation).
    pub support_pose_error: f64,
    pub swing_pose_error: f64,
    /// Normal force on S from its force/torque sensor (N).
    pub swing_force: f64,
    /// Height of S's sole above the cylinder (m).
    pub swing_height: f64,
    /// Horizontal distance of S from its touchdown target (m).
    pub swing_target_distance: f64,
}

#[derive(Clone, Debug)]
pub struct StepMachine {
    pub thresholds: StepThresholds,
    pub phase: FootPhase,
    pub swing: Foot,
    /// Completed steps.
    pub steps: usize,
    /// Time S has been in support during the touchdown (s).
    settled: f64,
}

impl StepMachine {
    /// A machine at the start of a step (state a) with `swing` as S.
    pub fn new(thresholds: StepThresholds, swing: Foot) -> Result<Self, ControlError> {
        thresholds.validate()?;
        Ok(StepMachine {
            thresholds,
            phase: FootPhase::Roll,
            swing,
            steps: 0,
            settled: 0.0,
        })
    }

    pub fn support(&self) -> Foot {
        self.swing.other()
    }

    /// Advances over one tick of `dt` seconds; returns the (possibly new) state.
    pub fn update(&mut self, s: &StepSensors, dt: f64) -> FootPhase {
        let t = &self.thresholds;
        let in_support = s.swing_force > t.contact_force;
        self.phase = match self.phase {
            FootPhase::Roll
                if (s.roll - t.alpha).abs() <= t.roll_tol
                    && s.support_pose_error <= t.pose_tol
                    && s.swing_pose_error <= t.pose_tol =>
            {
                FootPhase::Shift
            }
            FootPhase::Shift if !in_support => FootPhase::Lift,
            FootPhase::Lift if s.swing_height >= t.lift_height - t.reach_tol => FootPhase::Swing,
            FootPhase::Swing if s.swing_target_distance <= t.reach_tol => {
                self.settled = 0.0;
                FootPhase::TouchDown
            }
            FootPhase::TouchDown => {
                // A bouncing foot restarts the count: the contact must be stable.
                self.settled = if in_support { self.settled + dt } else { 0.0 };
                // Within half a tick, so that a settle time of whole ticks is not lost to rounding.
                if in_support && self.settled >= t.settle_time - 0.5 * dt {
                    self.swing = self.swing.other();
                    self.steps += 1;
                    FootPhase::Roll
                } else {
                    FootPhase::TouchDown
                }
            }
            phase => phase,
        };
        self.phase
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn machine() -> StepMachine {
        StepMachine::new(StepThresholds::default(), Foot::Left).unwrap()
    }

    /// Both feet loaded, nothing at its target yet.
    fn loaded() -> StepSensors {
        StepSensors {
            roll: 0.0,
            support_pose_error: 0.05,
            swing_pose_error: 0.05,
            swing_force: 300.0,
            swing_height: 0.0,
            swing_target_distance: 0.2,
        }
    }

    #[test]
    fn a_step_runs_a_to_e_and_swaps_the_feet() {
        let mut m = machine();
        let dt = 0.002;
        let mut s = loaded();
        // a: neither half the roll nor the feet at their targets keeps rolling.
        s.roll = 0.05;
        assert_eq!(m.update(&s, dt), FootPhase::Roll);
        s.roll = 0.1;
        assert_eq!(m.update(&s, dt), FootPhase::Roll);
        s.support_pose_error = 0.0;
        s.swing_pose_error = 0.0;
        assert_eq!(m.update(&s, dt), FootPhase::Shift);
        // b: S still carries weight.
        assert_eq!(m.update(&s, dt), FootPhase::Shift);
        s.swing_force = 5.0;
        assert_eq!(m.update(&s, dt), FootPhase::Lift);
        // c, d.
        s.swing_height = 0.01;
        assert_eq!(m.update(&s, dt), FootPhase::Lift);
        s.swing_height = 0.03;
        assert_eq!(m.update(&s, dt), FootPhase::Swing);
        s.swing_target_distance = 0.004;
        assert_eq!(m.update(&s, dt), FootPhase::TouchDown);
        // e: the contact must hold for settle_time = 0.1 s = 50 ticks.
        s.swing_force = 300.0;
        for _ in 0..49 {
            assert_eq!(m.update(&s, dt), FootPhase::TouchDown);
        }
        assert_eq!(m.update(&s, dt), FootPhase::Roll);
        assert_eq!(
            (m.steps, m.swing, m.support()),
            (1, Foot::Right, Foot::Left)
        );
    }

    #[test]
    fn states_never_skip_ahead() {
        // Every later trigger already holds, but a only exits on its own condition, one state per tick.
        let mut m = machine();
        let s = StepSensors {
            roll: 0.0,
            swing_force: 0.0,
            swing_height: 1.0,
            swing_target_distance: 0.0,
            ..StepSensors::default()
        };
        for _ in 0..10 {
            assert_eq!(m.update(&s, 0.002), FootPhase::Roll);
        }
        let rolled = StepSensors { roll: 0.1, ..s };
        let seen: Vec<_> = (0..4).map(|_| m.update(&rolled, 0.002)).collect();
        assert_eq!(
            seen,
            [
                FootPhase::Shift,
                FootPhase::Lift,
                FootPhase::Swing,
                FootPhase::TouchDown
            ]
        );
    }

    #[test]
    fn a_bouncing_touchdown_restarts_the_settling() {
        let mut m = machine();
        m.phase = FootPhase::TouchDown;
        let on = StepSensors {
            swing_force: 300.0,
            ..StepSensors::default()
        };
        let off = StepSensors::default();
        for _ in 0..40 {
            m.update(&on, 0.002);
        }
        m.update(&off, 0.002);
        for _ in 0..49 {
            assert_eq!(m.update(&on, 0.002), FootPhase::TouchDown);
        }
        assert_eq!(m.update(&on, 0.002), FootPhase::Roll);
    }

    #[test]
    fn bad_thresholds_name_the_parameter() {
        for (t, name) in [
            (
                StepThresholds {
                    alpha: 0.0,
                    ..StepThresholds::default()
                },
                "alpha",
            ),
            (
                StepThresholds {
                    contact_force: f64::NAN,
                    ..StepThresholds::default()
                },
                "contact_force",
            ),
            (
                StepThresholds {
                    settle_time: -1.0,
                    ..StepThresholds::default()
                },
                "settle_time",
            ),
        ] {
            let e = StepMachine::new(t, Foot::Left).unwrap_err().to_string();
            assert!(e.starts_with(&format!("invalid {name}:")), "{e}");
        }
    }
}
