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
//! Safe under rayon: a rayon worker never blocks on a value another thread is
//! computing. Through work stealing, the request may sit on top of a job the owner's
//! nested parallel loop is waiting for, so the worker computes the value itself and the
//! first finished value is kept (the same inputs give the same bits). Threads outside
//! rayon wait for the owner.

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

/// Clears the owner of a slot when its computation ends, even by a panic.
struct Release<'a>(&'a SlotState);

impl Drop for Release<'_> {
    fn drop(&mut self) {
        *self
            .0
            .computing
            .lock()
            .unwrap_or_else(|poisoned| poisoned.into_inner()) = None;
    }
}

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
        if let Some(outcome) = slot.value.get() {
            return self.finish(&slot_key, &slot, outcome);
        }
        let me = std::thread::current().id();
        let owner = {
            let mut computing = slot
                .computing
                .lock()
                .unwrap_or_else(|poisoned| poisoned.into_inner());
            let owner = *computing;
            if owner.is_none() {
                *computing = Some(me);
            }
            owner
        };
        let outcome = match owner {
            None => {
                // This thread owns the computation (unless the previous owner finished
                // between the check above and the claim).
                let _release = Release(&slot);
                if slot.value.get().is_none() {
                    let value = compute().map(|v| Arc::new(v) as Value);
                    let _ = slot.value.set(value);
                }
                slot.value.get().expect("the owner has filled the slot")
            }
            // On the owner's own stack, or on a rayon worker: compute here rather than
            // wait. A rayon worker must never block on a value computed under rayon,
            // since the owner may be waiting for a job that sits below this request on
            // the worker's stack. The first finished value is kept; the same inputs
            // give the same bits.
            Some(id) if id == me || rayon::current_thread_index().is_some() => {
                let value = compute().map(|v| Arc::new(v) as Value);
                let _ = slot.value.set(value);
                slot.value.get().expect("the slot has been filled")
            }
            // Any other thread holds no rayon job and can wait for the owner, and takes
            // over if the owner gave up (a panic).
            Some(_) => loop {
                if let Some(outcome) = slot.value.get() {
                    break outcome;
                }
                let abandoned = slot
                    .computing
                    .lock()
                    .unwrap_or_else(|poisoned| poisoned.into_inner())
                    .is_none();
                if abandoned && slot.value.get().is_none() {
                    return self.get_or_compute(key, compute);
                }
                std::thread::sleep(std::time::Duration::from_millis(1));
            },
        };
        self.finish(&slot_key, &slot, outcome)
    }

    /// The typed value of a filled slot; a failure also empties the slot, so that a
    /// later request tries again.
    fn finish<T: Any + Send + Sync>(
        &self,
        slot_key: &SlotKey,
        slot: &Slot,
        outcome: &Result<Value>,
    ) -> Result<Arc<T>> {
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
                if slots.get(slot_key).is_some_and(|s| Arc::ptr_eq(s, slot)) {
                    slots.remove(slot_key);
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

    /// The owner's nested join waits for a job that a second worker stole and that asks
    /// for the same value: the worker must compute it rather than wait (which would
    /// block both threads for ever).
    #[test]
    fn a_stolen_job_asking_for_the_value_being_computed_does_not_deadlock() {
        use std::sync::atomic::AtomicBool;
        let (done, outcome) = std::sync::mpsc::channel();
        std::thread::spawn(move || {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(2)
                .build()
                .expect("a pool of two threads");
            let ctx = RunContext::default();
            let value = pool.install(|| {
                ctx.get_or_compute("v", || {
                    let stolen = AtomicBool::new(false);
                    // The first half spins until the second half has been stolen by the
                    // other worker, which then asks for the value being computed.
                    let ((), inner) = rayon::join(
                        || {
                            while !stolen.load(Ordering::SeqCst) {
                                std::hint::spin_loop();
                            }
                        },
                        || {
                            stolen.store(true, Ordering::SeqCst);
                            *ctx.get_or_compute("v", || Ok(5_u32)).unwrap()
                        },
                    );
                    Ok(inner)
                })
            });
            let _ = done.send(value.map(|v| *v));
        });
        let value = outcome
            .recv_timeout(std::time::Duration::from_secs(60))
            .expect("the request finished within a minute (no deadlock)");
        assert_eq!(value.unwrap(), 5);
    }
}
