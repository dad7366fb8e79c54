//! Thread configuration.
//!
//! Every parallel kernel of the crate asks [`par`] for its parallelism. Results depend only on the
//! inputs and on the configured thread count: work is split into chunks whose boundaries depend on
//! the problem size and the thread count, never on timing, so the same inputs and the same
//! [`set_threads`] value give bit-identical results.
//!
//! The crate's own parallel loops and its GEMMs run their parts on [`run_parts`]'s helper
//! threads, which spin between jobs ([`spin_team::Team`]): on the 2-core development VM a rayon
//! worker that had idled for 1-5 ms took 55-90 µs to join, and faer's rayon-parallel GEMM ran the
//! `cpu` preset's 256×200×200 imagination product at 1.1× and its 3840×230×200 head at 0.85× the
//! time of one thread, against 0.75× and 0.51× split over spinning helpers (docs/nn.md, "Two
//! threads").

use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Mutex, PoisonError, TryLockError};
use std::time::Duration;

use faer::Par;
use spin_team::Team;

static THREADS: AtomicUsize = AtomicUsize::new(0);

/// Sets the number of threads used by the crate's kernels; `0` means "all rayon threads".
///
/// The f32 products and the parallel loops split into that many parts on [`run_parts`]'s
/// helpers; the bf16 products, Adam and the tape's parameter-gradient sums run on the current
/// rayon pool (the global one unless the caller is inside `ThreadPool::install`), where a count
/// above that pool's size gives them no extra speed.
pub fn set_threads(n: usize) {
    THREADS.store(n, Ordering::Relaxed);
}

/// The number of threads kernels will use.
pub fn threads() -> usize {
    match THREADS.load(Ordering::Relaxed) {
        0 => rayon::current_num_threads().max(1),
        n => n,
    }
}

/// The faer parallelism matching [`threads`].
pub fn par() -> Par {
    match threads() {
        1 => Par::Seq,
        n => Par::rayon(n),
    }
}

/// Products below this many FLOPs run on one thread ([`par_for`]).
const PAR_MIN_FLOPS: usize = 1_000_000;

/// The parallelism to use for a kernel of about `flops` floating point operations: sequential below
/// a size where splitting costs more than it gains.
pub fn par_for(flops: usize) -> Par {
    // Handed to spinning helpers, even the `cpu` preset's 16×200×200 RSSM products (1.3 MFLOP,
    // 17 µs on one core) gain from a second thread (10 µs); with 8 MFLOP as the bound, as when
    // rayon's parked workers had to be woken, its update took 248–333 ms on two threads against
    // 238–262 ms (four alternating runs), and 0.3 MFLOP was no better.
    if flops < PAR_MIN_FLOPS {
        Par::Seq
    } else {
        par()
    }
}

/// How long the helpers spin for the next parallel job before they park: longer than the
/// sequential stretches between the large products of an update (an RSSM step's small ops), so
/// that those hand over without a wake-up.
const SPIN_BEFORE_PARK: Duration = Duration::from_millis(1);

/// The helpers of [`run_parts`], started on first use.
static TEAM: Mutex<Option<Team>> = Mutex::new(None);

/// Calls `f(part)` for every `part < parts`: part 0 on the calling thread, the others on helper
/// threads that spin between jobs, each in the caller's compute mode and floating-point
/// environment (subnormal flushing). Where the helpers are busy (a nested call from inside a
/// part, or another thread's job) or cannot be started, the parts run one after another on the
/// calling thread, computing the same numbers.
///
/// # Panics
/// If a part panicked (after every part has finished).
pub(crate) fn run_parts(parts: usize, f: &(dyn Fn(usize) + Sync)) {
    if parts <= 1 {
        if parts == 1 {
            f(0);
        }
        return;
    }
    let sequential = || (0..parts).for_each(f);
    let mut guard = match TEAM.try_lock() {
        Ok(guard) => guard,
        Err(TryLockError::Poisoned(p)) => p.into_inner(),
        Err(TryLockError::WouldBlock) => return sequential(),
    };
    // Every helper takes part in every job, so the team has as many parts as the configured
    // thread count (or as this job, if it asks for more).
    let want = parts.max(threads());
    if guard.as_ref().is_none_or(|t| t.parts() != want) {
        // Drop the old helpers first: they would spin beside the new ones.
        *guard = None;
        *guard = Team::with_spin(want - 1, SPIN_BEFORE_PARK, "nn").ok();
    }
    let Some(team) = guard.as_mut() else {
        return sequential();
    };
    let mode = crate::compute::requested();
    let csr = crate::subnormals::fp_environment();
    team.run(&|part| {
        if part == 0 {
            f(0);
        } else if part < parts {
            crate::subnormals::set_fp_environment(csr);
            crate::kernels::vzeroupper::clear_upper_state();
            crate::compute::with_compute(mode, || f(part));
        }
    });
}

/// `f(k, items[k])` for every item, each on its own part of [`run_parts`] (so `items` holds at
/// most one item per thread), returning the results in item order.
///
/// # Panics
/// As [`run_parts`].
pub(crate) fn map_parts<T: Send, R: Send>(
    items: Vec<T>,
    f: impl Fn(usize, T) -> R + Sync,
) -> Vec<R> {
    // Each part takes its item out of its slot and puts its result into another: every slot is
    // locked once, never contended.
    let slots: Vec<Mutex<Option<T>>> = items.into_iter().map(|t| Mutex::new(Some(t))).collect();
    let results: Vec<Mutex<Option<R>>> = slots.iter().map(|_| Mutex::new(None)).collect();
    run_parts(slots.len(), &|part| {
        let item = slots[part]
            .lock()
            .unwrap_or_else(PoisonError::into_inner)
            .take();
        if let Some(item) = item {
            let result = f(part, item);
            *results[part].lock().unwrap_or_else(PoisonError::into_inner) = Some(result);
        }
    });
    results
        .into_iter()
        .map(|r| {
            r.into_inner()
                .unwrap_or_else(PoisonError::into_inner)
                .expect("every part ran")
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::atomic::AtomicU32;

    #[test]
    fn every_part_runs_once_also_nested_and_from_several_threads() {
        let run = || {
            let counts: Vec<AtomicU32> = (0..3 * 4).map(|_| AtomicU32::new(0)).collect();
            run_parts(3, &|outer| {
                // A nested job finds the helpers busy and runs its parts on this thread.
                run_parts(4, &|inner| {
                    counts[outer * 4 + inner].fetch_add(1, Ordering::Relaxed);
                });
            });
            counts.iter().all(|c| c.load(Ordering::Relaxed) == 1)
        };
        assert!(run());
        // Two callers at once: one gets the helpers, the other runs alone.
        let both = std::thread::scope(|s| {
            let a = s.spawn(run);
            let b = s.spawn(run);
            a.join().unwrap() && b.join().unwrap()
        });
        assert!(both);
    }

    #[test]
    fn helper_parts_compute_in_the_callers_mode_and_floating_point_environment() {
        std::thread::spawn(|| {
            crate::subnormals::flush_subnormals();
            let flushed = crate::subnormals::flushed_on_this_thread();
            let modes: Vec<Mutex<Option<(crate::Compute, bool)>>> =
                (0..2).map(|_| Mutex::new(None)).collect();
            crate::compute::with_compute(crate::Compute::Bf16, || {
                run_parts(2, &|part| {
                    let seen = (
                        crate::compute::requested(),
                        crate::subnormals::flushed_on_this_thread(),
                    );
                    *modes[part].lock().unwrap() = Some(seen);
                });
            });
            for m in &modes {
                assert_eq!(*m.lock().unwrap(), Some((crate::Compute::Bf16, flushed)));
            }
        })
        .join()
        .unwrap();
    }

    #[test]
    fn a_panicking_part_reaches_the_caller_and_the_helpers_keep_working() {
        let r = std::panic::catch_unwind(|| run_parts(2, &|part| assert_ne!(part, 1)));
        assert!(r.is_err());
        let ran = AtomicU32::new(0);
        run_parts(2, &|_| {
            ran.fetch_add(1, Ordering::Relaxed);
        });
        assert_eq!(ran.load(Ordering::Relaxed), 2);
    }
}
