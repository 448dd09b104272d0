//! A process-wide memo of expensive, deterministic intermediate results (a packing, a
//! tessellation, a stiffness) shared by the methods of one run.
//!
//! Keyed by a string that must encode everything the value depends on (typically the
//! JSON of the parameters). A caller asking for a key being computed by another thread
//! waits for it instead of recomputing. Failures are not cached.

use std::collections::HashMap;
use std::sync::{Arc, Mutex};

use crate::core::error::Result;

type Slot<V> = Arc<Mutex<Option<Arc<V>>>>;

/// A memo from keys to shared values.
pub struct Memo<V> {
    slots: Mutex<HashMap<String, Slot<V>>>,
}

impl<V> Default for Memo<V> {
    fn default() -> Self {
        Memo {
            slots: Mutex::new(HashMap::new()),
        }
    }
}

impl<V> Memo<V> {
    /// The value of `key`, computed by `compute` on first use.
    pub fn get_or_compute(&self, key: &str, compute: impl FnOnce() -> Result<V>) -> Result<Arc<V>> {
        let slot = {
            let mut slots = self.slots.lock().unwrap_or_else(|p| p.into_inner());
            slots.entry(key.to_string()).or_default().clone()
        };
        let mut value = slot.lock().unwrap_or_else(|p| p.into_inner());
        if let Some(v) = value.as_ref() {
            return Ok(v.clone());
        }
        let computed = Arc::new(compute()?);
        *value = Some(computed.clone());
        Ok(computed)
    }
}

/// The memo key of serializable parameters: their JSON text.
pub fn key_of<T: serde::Serialize>(parts: &T) -> String {
    serde_json::to_string(parts).unwrap_or_default()
}
