//! Cores for work, not for waiting: a process-wide gate that lets many episodes be in flight
//! against a model server while only as many as there are cores compute at once.
//!
//! An evaluation that talks to a server installs the gate with one permit per core
//! ([`install`]) and runs each episode on a thread of its own holding a permit
//! ([`hold`]). The HTTP clients wrap every request in [`waiting`], which hands the thread's
//! permit back while it waits for the server, so a thread blocked on the network holds no
//! core and another episode computes meanwhile. Without an installed gate every call here
//! does nothing. Results never depend on the gate: it only decides who computes when.

use std::cell::Cell;
use std::sync::atomic::{AtomicU64, AtomicUsize, Ordering};
use std::sync::{Arc, Condvar, Mutex};

/// A counting semaphore.
struct Gate {
    free: Mutex<usize>,
    freed: Condvar,
}

impl Gate {
    fn acquire(&self) {
        let mut n = self.free.lock().unwrap_or_else(|p| p.into_inner());
        while *n == 0 {
            n = self.freed.wait(n).unwrap_or_else(|p| p.into_inner());
        }
        *n -= 1;
    }

    fn release(&self) {
        *self.free.lock().unwrap_or_else(|p| p.into_inner()) += 1;
        self.freed.notify_one();
    }
}

static GATE: Mutex<Option<Arc<Gate>>> = Mutex::new(None);
static IN_FLIGHT: AtomicUsize = AtomicUsize::new(0);
static CALLS: AtomicU64 = AtomicU64::new(0);

thread_local! {
    /// Whether this thread holds a permit (and of which gate).
    static HELD: Cell<bool> = const { Cell::new(false) };
}

fn current() -> Option<Arc<Gate>> {
    GATE.lock().unwrap_or_else(|p| p.into_inner()).clone()
}

/// Installs a gate of `cores` permits (at least 1) for the threads that [`hold`] one from
/// now on; `None` removes it.
pub fn install(cores: Option<usize>) {
    *GATE.lock().unwrap_or_else(|p| p.into_inner()) =
        cores.map(|n| Arc::new(Gate { free: Mutex::new(n.max(1)), freed: Condvar::new() }));
}

/// This thread's permit, held until dropped.
pub struct Permit(Option<Arc<Gate>>);

impl Drop for Permit {
    fn drop(&mut self) {
        if let Some(g) = self.0.take() {
            HELD.with(|h| h.set(false));
            g.release();
        }
    }
}

/// Waits for a permit to compute (at once when no gate is installed or this thread holds
/// one already).
pub fn hold() -> Permit {
    match current() {
        Some(g) if !HELD.with(Cell::get) => {
            g.acquire();
            HELD.with(|h| h.set(true));
            Permit(Some(g))
        }
        _ => Permit(None),
    }
}

/// Runs `f`, a wait on a server, with this thread's permit handed back meanwhile, and
/// counts it as a call in flight.
pub fn waiting<R>(f: impl FnOnce() -> R) -> R {
    CALLS.fetch_add(1, Ordering::Relaxed);
    IN_FLIGHT.fetch_add(1, Ordering::Relaxed);
    let gate = current().filter(|_| HELD.with(Cell::get));
    if let Some(g) = &gate {
        g.release();
    }
    let r = f();
    if let Some(g) = &gate {
        g.acquire();
    }
    IN_FLIGHT.fetch_sub(1, Ordering::Relaxed);
    r
}

/// Server calls waiting for their answer right now, in this process.
pub fn in_flight() -> usize {
    IN_FLIGHT.load(Ordering::Relaxed)
}

/// Server calls made so far, in this process.
pub fn calls() -> u64 {
    CALLS.load(Ordering::Relaxed)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::time::{Duration, Instant};

    #[test]
    fn a_thread_waiting_on_a_server_lets_another_compute() {
        // One permit, two threads: each takes the permit, then "waits on the server" until
        // both are waiting at once (or 10 s pass). That can only happen when the first
        // handed its permit back while waiting: else the second could not take it.
        install(Some(1));
        let (arrived, together) = (Arc::new(AtomicUsize::new(0)), Arc::new(AtomicUsize::new(0)));
        let handles: Vec<_> = (0..2)
            .map(|_| {
                let (arrived, together) = (arrived.clone(), together.clone());
                std::thread::spawn(move || {
                    let _p = hold();
                    waiting(|| {
                        arrived.fetch_add(1, Ordering::SeqCst);
                        let t = Instant::now();
                        while arrived.load(Ordering::SeqCst) < 2 && t.elapsed() < Duration::from_secs(10) {
                            std::thread::sleep(Duration::from_millis(1));
                        }
                        // Still waiting when the other arrived.
                        together.fetch_add(usize::from(arrived.load(Ordering::SeqCst) == 2), Ordering::SeqCst);
                    });
                })
            })
            .collect();
        for h in handles {
            h.join().unwrap();
        }
        install(None);
        assert_eq!(together.load(Ordering::SeqCst), 2);
        // Without a gate, hold and waiting change nothing.
        let _p = hold();
        assert_eq!(waiting(|| 7), 7);
    }
}
