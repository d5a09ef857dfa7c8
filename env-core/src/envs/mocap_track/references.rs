//! One retargeted reference per clip, robot and filter setting in a process, shared by every
//! [`super::MocapTrack`] built with them: retargeting with the balance filter takes ~0.5 s a
//! clip, and a batch of 256 envs retargeted it 256 times. A file (a clip or URDF path) is keyed
//! by its length and modification time too, so an edited file is retargeted again.

use std::collections::HashMap;
use std::sync::{Arc, Mutex, OnceLock};
use std::time::SystemTime;

use super::MocapTrackConfig;
use crate::env::EnvError;
use crate::mocap::Reference;

#[derive(Clone, Debug, PartialEq, Eq, Hash)]
struct Key {
    clip: String,
    robot: String,
    balance: bool,
    files: [Option<(u64, SystemTime)>; 2],
}

fn stamp(path: &str) -> Option<(u64, SystemTime)> {
    let m = std::fs::metadata(path).ok()?;
    Some((m.len(), m.modified().ok()?))
}

/// The reference of `config`, built by `retarget` on its first use in this process.
pub(super) fn shared(
    config: &MocapTrackConfig,
    retarget: impl FnOnce() -> Result<Reference, EnvError>,
) -> Result<Arc<Reference>, EnvError> {
    static CACHE: OnceLock<Mutex<HashMap<Key, Arc<Reference>>>> = OnceLock::new();
    let key = Key {
        clip: config.clip.clone(),
        robot: config.robot.clone(),
        balance: config.balance_reference,
        files: [stamp(&config.clip), stamp(&config.robot)],
    };
    // Held while retargeting, so envs built at once in threads retarget once; a panic in
    // another builder leaves no half-made entry, so the poison is harmless.
    let mut cache = CACHE
        .get_or_init(Default::default)
        .lock()
        .unwrap_or_else(|e| e.into_inner());
    if let Some(r) = cache.get(&key) {
        return Ok(r.clone());
    }
    let r = Arc::new(retarget()?);
    cache.insert(key, r.clone());
    Ok(r)
}
