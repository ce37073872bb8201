//! When tapes become machine code: in two tiers, on one background thread.
//!
//! A tape's first evaluation queues its `Quick` translation; once that is done its `Full`
//! one is queued behind every pending `Quick` one. Evaluation uses the best code ready and
//! interprets until there is some, so a solve never waits for the code generator, and a
//! short solve still gets quick code for all its tapes early. Every tier gives the same
//! results bit for bit (they differ only in register allocation).

use std::collections::VecDeque;
use std::panic::AssertUnwindSafe;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Condvar, Mutex, OnceLock, Weak};

use super::Tape;
use super::native::{NativeCode, Tier};

/// A tape's machine code, shared by the tape's clones (which are the same tape).
#[derive(Debug, Default)]
pub(super) struct NativeSlot {
    requested: AtomicBool,
    /// `None` inside if the translation failed (a warning said why).
    quick: OnceLock<Option<NativeCode>>,
    full: OnceLock<Option<NativeCode>>,
}

impl NativeSlot {
    /// The best code ready now; the first call queues the translation of `tape`.
    pub(super) fn ready(self: &Arc<Self>, tape: &Tape) -> Option<&NativeCode> {
        if let Some(code) = self.best_ready() {
            return Some(code);
        }
        if !self.requested.swap(true, Ordering::Relaxed) {
            queue(Tier::Quick, tape.clone_untranslated(), Arc::downgrade(self));
        }
        None
    }

    /// The best code ready now, without queueing anything.
    pub(super) fn best_ready(&self) -> Option<&NativeCode> {
        [&self.full, &self.quick]
            .into_iter()
            .find_map(|tier| tier.get().and_then(Option::as_ref))
    }

    /// The code of `tier`, translated now (or waited for, if the background thread is at
    /// it).
    pub(super) fn now(&self, tier: Tier, tape: &Tape) -> Option<&NativeCode> {
        let cell = match tier {
            Tier::Quick => &self.quick,
            Tier::Full => &self.full,
        };
        cell.get_or_init(|| {
            // The code generator may panic where it meets a host it cannot serve (e.g. no
            // executable memory): that too leaves the tape interpreted, with a warning.
            // Unwind-safe in fact: the tape is only read, and whatever the failed
            // translation built is dropped with it.
            std::panic::catch_unwind(AssertUnwindSafe(|| NativeCode::compile(tape, tier)))
                .unwrap_or_else(|panic| {
                    let what = panic
                        .downcast_ref::<&str>()
                        .map(|s| s.to_string())
                        .or_else(|| panic.downcast_ref::<String>().cloned())
                        .unwrap_or_default();
                    Err(format!("the code generator failed: {what}"))
                })
                .map_err(|e| {
                    eprintln!(
                        "warning: a tape of {} instructions stays interpreted: {e}",
                        tape.len()
                    )
                })
                .ok()
        })
        .as_ref()
    }
}

/// A queued translation. It holds the slot weakly: a tape dropped before its turn is not
/// translated.
struct Job {
    tier: Tier,
    tape: Tape,
    slot: Weak<NativeSlot>,
}

impl Job {
    fn run(self) {
        let Some(slot) = self.slot.upgrade() else {
            return;
        };
        match self.tier {
            // Quick code is pointless once full code exists (e.g. made by `prepare_native`).
            Tier::Quick if slot.full.get().is_some() => {}
            Tier::Quick => {
                if slot.now(Tier::Quick, &self.tape).is_some() {
                    queue(Tier::Full, self.tape, self.slot);
                }
            }
            Tier::Full => {
                slot.now(Tier::Full, &self.tape);
            }
        }
    }
}

/// Pending jobs, `Quick` ones first.
#[derive(Default)]
struct Pending {
    quick: VecDeque<Job>,
    full: VecDeque<Job>,
}

struct Queue {
    pending: Mutex<Pending>,
    wake: Condvar,
}

fn queue(tier: Tier, tape: Tape, slot: Weak<NativeSlot>) {
    static QUEUE: OnceLock<Option<Arc<Queue>>> = OnceLock::new();
    let queue = QUEUE.get_or_init(|| {
        let queue = Arc::new(Queue {
            pending: Mutex::new(Pending::default()),
            wake: Condvar::new(),
        });
        let worker = Arc::clone(&queue);
        let spawned = std::thread::Builder::new()
            .name("brace-native-code".into())
            .spawn(move || work(&worker));
        match spawned {
            Ok(_) => Some(queue),
            Err(e) => {
                eprintln!("warning: no thread for machine code ({e}); tapes stay interpreted");
                None
            }
        }
    });
    let Some(queue) = queue else { return };
    let job = Job { tier, tape, slot };
    // A poisoned lock means a job panicked; the tape then stays interpreted.
    if let Ok(mut pending) = queue.pending.lock() {
        match tier {
            Tier::Quick => pending.quick.push_back(job),
            Tier::Full => pending.full.push_back(job),
        }
        queue.wake.notify_one();
    }
}

/// The background thread: runs jobs, `Quick` ones first, for the life of the process.
fn work(queue: &Queue) {
    loop {
        let job = {
            let Ok(mut pending) = queue.pending.lock() else {
                return;
            };
            loop {
                if let Some(job) = pending
                    .quick
                    .pop_front()
                    .or_else(|| pending.full.pop_front())
                {
                    break job;
                }
                pending = match queue.wake.wait(pending) {
                    Ok(p) => p,
                    Err(_) => return,
                };
            }
        };
        job.run();
    }
}

/// Whether tapes may be translated to machine code (`BRACE_JIT` is not `0`, `off` or
/// `false`; read once per process).
pub fn native_enabled() -> bool {
    static ENABLED: OnceLock<bool> = OnceLock::new();
    *ENABLED.get_or_init(|| {
        !matches!(
            std::env::var("BRACE_JIT").as_deref(),
            Ok("0") | Ok("off") | Ok("false")
        )
    })
}
