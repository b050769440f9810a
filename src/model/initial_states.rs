//! Default initial states shared between builds: the cases of an ensemble that vary a buoy's
//! mass or a sea's seed start their lines from the same relaxed shape, so the shape is
//! computed once and copied into the other builds.

use crate::objects::SimObject;
use std::collections::HashMap;
use std::sync::Mutex;

/// At most this many states are kept; later ones are computed and not kept, so that cases
/// that vary a line itself (each its own shape) do not grow the memory with their number.
const CAPACITY: usize = 64;

/// Default initial states by the key their object gives
/// ([`SimObject::initial_state_key`]), shared by the builds of many models on many threads.
/// An object's key determines its default state entirely, so a state from the cache is the
/// state the object would compute, bit for bit: what a build gives does not depend on which
/// builds came before it.
#[derive(Debug, Default)]
pub struct InitialStateCache {
    states: Mutex<HashMap<(String, usize, String), Vec<f64>>>,
}

impl InitialStateCache {
    /// An empty cache.
    pub fn new() -> Self {
        Self::default()
    }

    /// The number of states kept.
    pub fn len(&self) -> usize {
        self.states.lock().map_or(0, |s| s.len())
    }

    /// Whether no state is kept.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// [`SimObject::default_initial_state`] of `obj`'s group `group` into `x0`, from the
    /// cache when an object with the same key computed it before.
    pub fn default_initial_state(&self, obj: &dyn SimObject, group: usize, x0: &mut [f64]) -> bool {
        let Some(key) = obj.initial_state_key(group) else { return obj.default_initial_state(group, x0) };
        let key = (obj.type_name().to_string(), group, key);
        if let Some(x) = self.states.lock().ok().and_then(|s| s.get(&key).cloned()) {
            if x.len() == x0.len() {
                x0.copy_from_slice(&x);
                return true;
            }
        }
        // Computed outside the lock: other threads' builds go on meanwhile.
        if !obj.default_initial_state(group, x0) {
            return false;
        }
        if let Ok(mut states) = self.states.lock() {
            if states.len() < CAPACITY {
                states.insert(key, x0.to_vec());
            }
        }
        true
    }
}
