//! The run context: expensive, deterministic intermediate results (a packing and its
//! network, a calibration, an FE solve outcome) shared by the methods and studies of one
//! run, passed explicitly to whoever needs them.
//!
//! A value is stored under its type and a key that must encode everything it depends
//! on (typically the JSON of its parameters, see [`key_of`]). A request for a key being
//! computed by another thread waits for that computation instead of repeating it.
//! Failures are reported to every waiting caller and are not kept, so a later request
//! tries again.
//!
//! Safe under rayon: a worker that computes a value and, through work stealing inside a
//! nested parallel loop, meets a request for the same value on its own stack computes
//! it directly instead of waiting for itself (the same inputs give the same bits).

use std::any::{Any, TypeId};
use std::collections::HashMap;
use std::sync::{Arc, Mutex, OnceLock};
use std::thread::ThreadId;

use crate::core::error::Result;

type Value = Arc<dyn Any + Send + Sync>;
type SlotKey = (TypeId, String);

/// One value: filled once, and the thread filling it while it is being computed.
#[derive(Default)]
struct SlotState {
    value: OnceLock<Result<Value>>,
    computing: Mutex<Option<ThreadId>>,
}

type Slot = Arc<SlotState>;

/// The shared intermediate results of one run (see the module documentation). Cheap to
/// create; share one per run through an [`Arc`].
#[derive(Default)]
pub struct RunContext {
    slots: Mutex<HashMap<SlotKey, Slot>>,
}

impl std::fmt::Debug for RunContext {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let slots = self
            .slots
            .lock()
            .unwrap_or_else(|poisoned| poisoned.into_inner());
        write!(f, "RunContext({} values)", slots.len())
    }
}

impl RunContext {
    /// A fresh, empty context behind an [`Arc`].
    pub fn shared() -> Arc<RunContext> {
        Arc::new(RunContext::default())
    }

    /// The value of type `T` under `key`, computed by `compute` on the first request.
    pub fn get_or_compute<T: Any + Send + Sync>(
        &self,
        key: &str,
        compute: impl FnOnce() -> Result<T>,
    ) -> Result<Arc<T>> {
        let slot_key: SlotKey = (TypeId::of::<T>(), key.to_string());
        let slot = self
            .slots
            .lock()
            .unwrap_or_else(|poisoned| poisoned.into_inner())
            .entry(slot_key.clone())
            .or_default()
            .clone();
        let me = std::thread::current().id();
        let computing_here = *slot
            .computing
            .lock()
            .unwrap_or_else(|poisoned| poisoned.into_inner())
            == Some(me);
        if computing_here {
            return compute().map(Arc::new);
        }
        let outcome = slot.value.get_or_init(|| {
            let set = |who| {
                *slot
                    .computing
                    .lock()
                    .unwrap_or_else(|poisoned| poisoned.into_inner()) = who;
            };
            set(Some(me));
            let value = compute().map(|v| Arc::new(v) as Value);
            set(None);
            value
        });
        match outcome {
            Ok(value) => Ok(value
                .clone()
                .downcast::<T>()
                .expect("a slot holds the type it is keyed by")),
            Err(e) => {
                let mut slots = self
                    .slots
                    .lock()
                    .unwrap_or_else(|poisoned| poisoned.into_inner());
                if slots.get(&slot_key).is_some_and(|s| Arc::ptr_eq(s, &slot)) {
                    slots.remove(&slot_key);
                }
                Err(e.duplicate())
            }
        }
    }

    /// True when the context holds a value of type `T` under `key`.
    pub fn contains<T: Any>(&self, key: &str) -> bool {
        let slots = self
            .slots
            .lock()
            .unwrap_or_else(|poisoned| poisoned.into_inner());
        slots
            .get(&(TypeId::of::<T>(), key.to_string()))
            .is_some_and(|s| matches!(s.value.get(), Some(Ok(_))))
    }

    /// How many values of type `T` the context holds (for tests and diagnostics).
    pub fn count<T: Any>(&self) -> usize {
        let slots = self
            .slots
            .lock()
            .unwrap_or_else(|poisoned| poisoned.into_inner());
        slots
            .iter()
            .filter(|((t, _), s)| *t == TypeId::of::<T>() && matches!(s.value.get(), Some(Ok(_))))
            .count()
    }
}

/// The key of serializable parameters: their JSON text (f64 written in shortest
/// round-trip form, so equal keys mean bit-equal inputs).
pub fn key_of<T: serde::Serialize>(parts: &T) -> String {
    serde_json::to_string(parts).unwrap_or_default()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::core::error::Error;
    use std::sync::atomic::{AtomicUsize, Ordering};

    #[test]
    fn computes_once_per_type_and_key_and_forgets_failures() {
        let ctx = RunContext::default();
        let calls = AtomicUsize::new(0);
        let compute = || {
            calls.fetch_add(1, Ordering::SeqCst);
            Ok(7_u32)
        };
        assert_eq!(*ctx.get_or_compute("a", compute).unwrap(), 7);
        assert_eq!(*ctx.get_or_compute("a", compute).unwrap(), 7);
        assert_eq!(calls.load(Ordering::SeqCst), 1);
        // Another type under the same key is another value.
        assert_eq!(*ctx.get_or_compute("a", || Ok(2.5_f64)).unwrap(), 2.5);
        let failed: Result<Arc<u8>> = ctx.get_or_compute("b", || Err(Error::invalid("no")));
        assert!(failed.is_err());
        assert_eq!(*ctx.get_or_compute("b", || Ok(3_u8)).unwrap(), 3);
        assert_eq!(ctx.count::<u32>(), 1);
        assert_eq!(ctx.count::<u8>(), 1);
    }

    #[test]
    fn concurrent_requests_share_one_computation() {
        use rayon::prelude::*;
        let ctx = RunContext::default();
        let calls = AtomicUsize::new(0);
        let values: Vec<u64> = (0..64)
            .into_par_iter()
            .map(|_| {
                *ctx.get_or_compute("sum", || {
                    calls.fetch_add(1, Ordering::SeqCst);
                    // A nested parallel loop: work stealing may re-enter this request.
                    Ok((0..1000u64).into_par_iter().sum::<u64>())
                })
                .unwrap()
            })
            .collect();
        assert!(values.iter().all(|&v| v == 499_500));
        assert!(calls.load(Ordering::SeqCst) >= 1);
        assert_eq!(ctx.count::<u64>(), 1);
    }
}
