//! Motion capture: parsers for BVH (both CMU conversions), ASF/AMC and DeepMimic clips, the
//! [`Motion`] reference they all load into, floor and foot-contact detection, kinematic correction
//! of planted feet, and the clips shipped with geta.
//!
//! Every format is converted on load to SI units and geta's world axes (x forward, y left, z up);
//! each parser module documents its source conventions and conversion. A [`Motion`] stores, per
//! frame, the root position and every joint's rotation **in its parent's frame** (the root's in the
//! world), over a [`Skeleton`] of named joints with rest offsets: what a retargeter needs, together
//! with the global joint positions of [`Motion::positions`].

pub mod asf;
pub mod balance;
pub mod bvh;
pub mod clips;
pub mod contact;
pub mod correction;
pub mod deepmimic;
mod error;
mod motion;
mod polygon;
pub mod quat;
mod reach;
pub mod retarget;
mod skeleton;
mod smooth;

use std::path::Path;

pub use balance::{BalanceOptions, Demand};
pub use contact::{ContactOptions, ContactState, Contacts, Foot};
pub use correction::CorrectionOptions;
pub use error::MocapError;
pub use motion::{forward_kinematics, Motion, Pose, PoseRates};
pub use polygon::{monotone_chain, Polygon};
pub use retarget::{retarget, JointMap, Reference, RetargetOptions};
pub use skeleton::{AxesConversion, Joint, JointDof, Skeleton};

impl Motion {
    /// Floor height and per-frame contact states of the feet; see [`contact`].
    pub fn contacts(&self, options: &ContactOptions) -> Result<Contacts, MocapError> {
        contact::detect(self, options)
    }

    /// A copy whose planted feet neither slide nor sink; see [`correction`].
    pub fn correct_feet(
        &self,
        contacts: &Contacts,
        options: &CorrectionOptions,
    ) -> Result<Motion, MocapError> {
        correction::correct_feet(self, contacts, options)
    }
}

/// Format options of [`load_with`]; each applies to its format only.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct LoadOptions {
    pub bvh: bvh::BvhOptions,
    pub amc: asf::AmcOptions,
}

/// Loads a motion file by its extension with default options; see [`load_with`].
pub fn load(path: &Path) -> Result<Motion, MocapError> {
    load_with(path, &LoadOptions::default())
}

/// Loads a motion file by its extension: `.bvh` (CMU iClone or cgspeed), `.txt`/`.json`
/// (DeepMimic), or `.amc` with its skeleton found CMU-style as `<subject>.asf` next to it
/// (`01_01.amc` → `01.asf`).
pub fn load_with(path: &Path, options: &LoadOptions) -> Result<Motion, MocapError> {
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(|e| e.to_ascii_lowercase());
    match ext.as_deref() {
        Some("bvh") => bvh::load(path, options.bvh),
        Some("txt" | "json") => deepmimic::load(path),
        Some("amc") => {
            let stem = path.file_stem().and_then(|s| s.to_str()).unwrap_or_default();
            let subject = stem.split('_').next().unwrap_or(stem);
            let asf = path.with_file_name(format!("{subject}.asf"));
            asf::load(&asf, path, options.amc)
        }
        _ => Err(MocapError::new(
            &path.display().to_string(),
            None,
            "unknown motion format; expected a .bvh, .amc (with its .asf) or DeepMimic .txt/.json file",
        )),
    }
}
