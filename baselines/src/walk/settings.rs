//! [`WalkSettings`]: the tuning of [`super::StaticWalk`], every field settable by name.
//!
//! The defaults were measured on the default `geta/CylinderWalk-v0` (geta feet, position control,
//! seed 0) with `cargo test -p baselines --test walk_closed_loop -- --ignored --nocapture`.

use crate::control::ControlError;

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WalkSettings {
    /// How long the start pose is held before the walk starts (s): the ankle F/T read zero before
    /// the first physics step.
    pub settle_time: f64,
    /// Time constant of the F/T normal-force filter the triggers read (s).
    pub force_filter_time: f64,
    /// PD gains (1, s) and bound (m) of the lateral COM correction of the IK's COM target. Shift
    /// ratio 0.7: without it the half step fell sideways in 1.3-1.8 s, with K_p = 1, K_d = 0.1 in
    /// 1.8 s, with K_p = 2, K_d = 0.2 at 7.4 s.
    pub com_kp: f64,
    pub com_kd: f64,
    pub max_com_offset: f64,
    /// The frontal shift (s), how far toward P's centre it goes
    /// ([`super::WalkParams::shift_ratio`]) and how far S's target rises meanwhile
    /// ([`super::WalkParams::unload_height`], m). With the lateral ankle PID on in double support,
    /// ratio 0.5-0.6 stood 40 s with S loaded, 0.7-1.0 fell sideways; with it off there, ratio 0.8
    /// and 2 cm unloaded S after ~4.7 s.
    pub shift_time: f64,
    pub shift_ratio: f64,
    pub unload_height: f64,
    /// The roll of state a (s).
    pub roll_time: f64,
    /// S's lift target (m) and how close to it counts as lifted: the servos leave the measured
    /// foot about half the target (a 3 cm target never reached the 2.5 cm trigger).
    pub lift_height: f64,
    pub lift_reach: f64,
}

impl Default for WalkSettings {
    fn default() -> Self {
        WalkSettings {
            settle_time: 0.3,
            force_filter_time: 0.05,
            com_kp: 2.0,
            com_kd: 0.2,
            max_com_offset: 0.05,
            shift_time: 1.0,
            shift_ratio: 0.8,
            unload_height: 0.02,
            roll_time: 0.6,
            lift_height: 0.06,
            lift_reach: 0.03,
        }
    }
}

impl WalkSettings {
    pub const KEYS: [&'static str; 11] = [
        "settle_time",
        "force_filter_time",
        "com_kp",
        "com_kd",
        "max_com_offset",
        "shift_time",
        "shift_ratio",
        "unload_height",
        "roll_time",
        "lift_height",
        "lift_reach",
    ];

    /// Sets the field `key`; an unknown key lists the known ones.
    pub fn set(&mut self, key: &str, value: f64) -> Result<(), ControlError> {
        let field = match key {
            "settle_time" => &mut self.settle_time,
            "force_filter_time" => &mut self.force_filter_time,
            "com_kp" => &mut self.com_kp,
            "com_kd" => &mut self.com_kd,
            "max_com_offset" => &mut self.max_com_offset,
            "shift_time" => &mut self.shift_time,
            "shift_ratio" => &mut self.shift_ratio,
            "unload_height" => &mut self.unload_height,
            "roll_time" => &mut self.roll_time,
            "lift_height" => &mut self.lift_height,
            "lift_reach" => &mut self.lift_reach,
            _ => {
                return Err(ControlError::InvalidValue {
                    name: "settings",
                    reason: format!("unknown key {key:?}; known: {}", Self::KEYS.join(", ")),
                })
            }
        };
        *field = value;
        Ok(())
    }

    /// Every field finite and ≥ 0; the times and the filter > 0.
    pub fn validate(&self) -> Result<(), ControlError> {
        for (name, v, positive) in [
            ("settle_time", self.settle_time, false),
            ("force_filter_time", self.force_filter_time, true),
            ("com_kp", self.com_kp, false),
            ("com_kd", self.com_kd, false),
            ("max_com_offset", self.max_com_offset, false),
            ("shift_time", self.shift_time, true),
            ("shift_ratio", self.shift_ratio, true),
            ("unload_height", self.unload_height, false),
            ("roll_time", self.roll_time, true),
            ("lift_height", self.lift_height, true),
            ("lift_reach", self.lift_reach, true),
        ] {
            if !(v.is_finite() && (v > 0.0 || (!positive && v == 0.0))) {
                let bound = if positive { "> 0" } else { ">= 0" };
                return Err(ControlError::InvalidValue {
                    name,
                    reason: format!("must be a finite number {bound}, got {v}"),
                });
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_key_sets_its_field_and_bad_values_name_it() {
        for (i, key) in WalkSettings::KEYS.iter().enumerate() {
            let mut s = WalkSettings::default();
            let v = 1.0 + i as f64;
            s.set(key, v).unwrap();
            assert_ne!(s, WalkSettings::default(), "{key}");
            s.set(key, f64::NAN).unwrap();
            let e = s.validate().unwrap_err().to_string();
            assert!(e.contains(key), "{e}");
        }
        let e = WalkSettings::default()
            .set("gain", 1.0)
            .unwrap_err()
            .to_string();
        assert!(e.contains("shift_ratio"), "{e}");
    }
}
