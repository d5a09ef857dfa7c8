//! The clips shipped with geta, embedded in the library from `env-core/assets/mocap/` (one source
//! of truth; nothing is read from disk at run time). See `assets/mocap/README.md` for sources,
//! attribution and how the CMU clips were trimmed.

use super::bvh::{self, BvhOptions};
use super::deepmimic;
use super::error::MocapError;
use super::motion::Motion;

/// A shipped clip: its name, what it is, and its embedded text.
pub struct Clip {
    pub name: &'static str,
    pub description: &'static str,
    format: Format,
    text: &'static str,
}

#[derive(Clone, Copy)]
enum Format {
    Bvh,
    DeepMimic,
}

macro_rules! asset {
    ($path:literal) => {
        include_str!(concat!("../../assets/mocap/", $path))
    };
}

/// Every shipped clip.
pub const CLIPS: [Clip; 8] = [
    Clip {
        name: "cmu_02_05",
        description: "CMU 02_05 punch/strike, in place, both feet planted (iClone BVH, 60 fps)",
        format: Format::Bvh,
        text: asset!("cmu/02_05.bvh"),
    },
    Clip {
        name: "cmu_05_12",
        description: "CMU 05_12 dance: arms held high, pointe tendue, upper body rotation; nearly in place (iClone BVH, 60 fps)",
        format: Format::Bvh,
        text: asset!("cmu/05_12.bvh"),
    },
    Clip {
        name: "cmu_07_02",
        description: "CMU 07_02 walk, 4.15 m forward (iClone BVH, 60 fps)",
        format: Format::Bvh,
        text: asset!("cmu/07_02.bvh"),
    },
    Clip {
        name: "deepmimic_walk",
        description: "DeepMimic humanoid walk (30 Hz, loops)",
        format: Format::DeepMimic,
        text: asset!("deepmimic/humanoid3d_walk.txt"),
    },
    Clip {
        name: "deepmimic_punch",
        description: "DeepMimic humanoid punch (30 Hz)",
        format: Format::DeepMimic,
        text: asset!("deepmimic/humanoid3d_punch.txt"),
    },
    Clip {
        name: "deepmimic_run",
        description: "DeepMimic humanoid run (30 Hz, loops)",
        format: Format::DeepMimic,
        text: asset!("deepmimic/humanoid3d_run.txt"),
    },
    Clip {
        name: "deepmimic_kick",
        description: "DeepMimic humanoid kick (30 Hz)",
        format: Format::DeepMimic,
        text: asset!("deepmimic/humanoid3d_kick.txt"),
    },
    Clip {
        name: "deepmimic_dance_a",
        description: "DeepMimic humanoid dance A (60 Hz, loops)",
        format: Format::DeepMimic,
        text: asset!("deepmimic/humanoid3d_dance_a.txt"),
    },
];

/// Names of the shipped clips.
pub fn names() -> impl Iterator<Item = &'static str> {
    CLIPS.iter().map(|c| c.name)
}

/// Loads a shipped clip by name.
pub fn load(name: &str) -> Result<Motion, MocapError> {
    let clip = CLIPS.iter().find(|c| c.name == name).ok_or_else(|| {
        MocapError::argument(
            "clip name",
            format!(
                "no shipped clip {name:?}; shipped: {}",
                names().collect::<Vec<_>>().join(", ")
            ),
        )
    })?;
    match clip.format {
        Format::Bvh => bvh::parse(clip.name, clip.text, BvhOptions::default()),
        Format::DeepMimic => deepmimic::parse(clip.name, clip.text),
    }
}
