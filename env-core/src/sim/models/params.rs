//! Physical parameters of the simplified models, with the spec's chapter-3 defaults (§6).

use crate::env::{require_positive, EnvError};

/// Parameters shared by the flat-foot and geta-foot sagittal models (spec §1-2).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SagittalParams {
    /// Cylinder mass (kg) and inertia about its axis (kg m²).
    pub m0: f64,
    pub i0: f64,
    /// Foot mass and inertia; the foot's COM is at the ankle.
    pub m1: f64,
    pub i1: f64,
    /// Lump mass at the end of the telescopic link, and its inertia.
    pub m2: f64,
    pub i2: f64,
    /// Cylinder radius (m).
    pub r0: f64,
    /// Nominal link length from the ankle to the lump mass (m).
    pub l0: f64,
    /// Gravity (m/s²).
    pub g: f64,
}

impl Default for SagittalParams {
    fn default() -> Self {
        SagittalParams {
            m0: 157.0,
            i0: 20.0,
            m1: 4.0,
            i1: 0.05,
            m2: 61.0,
            i2: 12.0,
            r0: 0.5,
            l0: 0.8,
            g: 9.81,
        }
    }
}

impl SagittalParams {
    pub const FIELDS: [&'static str; 9] = ["m0", "I0", "m1", "I1", "m2", "I2", "radius", "l0", "g"];

    /// The field for a kwarg name (`radius` is r0; inertias are capitalised as in the spec).
    pub fn field_mut(&mut self, name: &str) -> Option<&mut f64> {
        Some(match name {
            "m0" => &mut self.m0,
            "I0" => &mut self.i0,
            "m1" => &mut self.m1,
            "I1" => &mut self.i1,
            "m2" => &mut self.m2,
            "I2" => &mut self.i2,
            "radius" => &mut self.r0,
            "l0" => &mut self.l0,
            "g" => &mut self.g,
            _ => return None,
        })
    }

    pub fn validate(&self) -> Result<(), EnvError> {
        let values = [
            self.m0, self.i0, self.m1, self.i1, self.m2, self.i2, self.r0, self.l0, self.g,
        ];
        for (name, v) in Self::FIELDS.iter().zip(values) {
            require_positive(name, v)?;
        }
        Ok(())
    }

    /// m2·g: the leg force that holds the lump mass against gravity when upright.
    pub fn gravity_compensation(&self) -> f64 {
        self.m2 * self.g
    }
}

/// Geometry of the geta foot (spec §2): two tooth edges at ±`a_t` along the sole touch the cylinder,
/// and the ankle sits `h_t` above the plane of the tooth tips (the COP plane).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GetaGeometry {
    pub a_t: f64,
    pub h_t: f64,
}

impl Default for GetaGeometry {
    fn default() -> Self {
        GetaGeometry { a_t: 0.1, h_t: 0.1 }
    }
}

impl GetaGeometry {
    /// Distance ρ from the cylinder axis to the ankle: the tooth tips lie on the circle, so their
    /// plane is √(r0² − a_t²) from the axis (spec §2 geometry).
    pub fn rho(&self, r0: f64) -> f64 {
        (r0 * r0 - self.a_t * self.a_t).sqrt() + self.h_t
    }

    pub fn validate(&self, r0: f64) -> Result<(), EnvError> {
        require_positive("tooth_half_spacing", self.a_t)?;
        require_positive("ankle_height", self.h_t)?;
        if self.a_t >= r0 {
            return Err(EnvError::config(
                "tooth_half_spacing",
                format!("must be smaller than the radius {r0}, got {}", self.a_t),
            ));
        }
        Ok(())
    }
}

/// Frontal cart-pendulum (spec §3): a base at the COP and a pendulum mass above it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FrontalParams {
    /// Base mass (the print's m1) and pendulum mass (m2), inertia (I) and length.
    pub m_b: f64,
    pub m_p: f64,
    pub i_p: f64,
    pub l0: f64,
    pub g: f64,
}

impl Default for FrontalParams {
    fn default() -> Self {
        // The base carries the feet (m1 of chapter 3); the pendulum is the body above them.
        FrontalParams {
            m_b: 4.0,
            m_p: 61.0,
            i_p: 12.0,
            l0: 0.8,
            g: 9.81,
        }
    }
}

impl FrontalParams {
    pub const FIELDS: [&'static str; 5] = ["m_b", "m_p", "I_p", "l0", "g"];

    pub fn field_mut(&mut self, name: &str) -> Option<&mut f64> {
        Some(match name {
            "m_b" => &mut self.m_b,
            "m_p" => &mut self.m_p,
            "I_p" => &mut self.i_p,
            "l0" => &mut self.l0,
            "g" => &mut self.g,
            _ => return None,
        })
    }

    pub fn validate(&self) -> Result<(), EnvError> {
        let values = [self.m_b, self.m_p, self.i_p, self.l0, self.g];
        for (name, v) in Self::FIELDS.iter().zip(values) {
            require_positive(name, v)?;
        }
        Ok(())
    }
}
