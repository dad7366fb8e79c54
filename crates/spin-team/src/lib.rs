//! Helper threads that stay awake between jobs: used by racing-sim's `VecEnv`, the Python
//! package's batched environments and the parallel kernels of `nn`.
//!
//! An agent step of one environment takes about 35 µs, the same order as waking a sleeping thread
//! on a virtual machine (a `rayon::join` after 1–5 ms of idling took 55–90 µs on the 2-core
//! development VM). A work-stealing pool (rayon) that parks its workers between steps hands
//! the second half of a step to a thread that is still waking up, and the caller, done with its
//! own half, steals it back: two threads stepped 2 environments at 0.8× one thread, and faer's
//! rayon-parallel GEMM ran a 256×200×200 product of an imagination step at 1.1–1.2× the time of
//! one thread. Each helper here owns a fixed part of every job and spins for the next one (for
//! [`SPIN_BEFORE_PARK`] unless [`Team::with_spin`] says otherwise) before it parks, so
//! back-to-back jobs never wait for a wake-up. While it spins it yields its core every 64 spins,
//! so that a thread with real work (more runnable threads than cores) is not held up by it.
//!
//! A job is the caller's closure, called with the part index (0 on the caller, `k` on helper
//! `k − 1`). It is shared with the helpers as a lifetime-erased reference; [`Team::run`] does not
//! return (nor unwind) before every helper has finished with it, which is what makes that sound.

use std::cell::UnsafeCell;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex, PoisonError};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// How long an idle helper spins for the next job before it parks, by default. Longer than the
/// gap between the steps of a tight loop (the caller collecting observations, a small policy),
/// short enough that a caller busy with something else (a gradient update) loses little of the
/// helper's core.
pub const SPIN_BEFORE_PARK: Duration = Duration::from_micros(200);

/// How long the caller spins for a helper to finish before it yields its core between checks
/// (when the machine has more runnable threads than cores, the helper may need it).
const SPIN_BEFORE_YIELD: Duration = Duration::from_micros(500);

/// Spin iterations between clock reads.
const SPINS_PER_CLOCK_READ: u32 = 64;

type Job<'a> = dyn Fn(usize) + Sync + 'a;

/// One helper's flags, on its own cache lines so that the helpers do not slow each other down.
#[repr(align(128))]
#[derive(Default)]
struct HelperState {
    /// The last generation this helper finished.
    done: AtomicU64,
    /// Set while the helper is parked (or about to park).
    sleeping: AtomicBool,
    /// Set when a job panicked on this helper.
    panicked: AtomicBool,
}

struct Shared {
    /// How long an idle helper spins before it parks.
    spin: Duration,
    /// Incremented once per published job.
    generation: AtomicU64,
    stop: AtomicBool,
    /// The current job. Written only by [`Team::run`] before it publishes a generation (Release)
    /// and read by the helpers only after they observe that generation (Acquire); `run` waits for
    /// every helper's `done` (Acquire) before it writes it again or returns.
    job: UnsafeCell<Option<&'static Job<'static>>>,
    helpers: Box<[HelperState]>,
}

// SAFETY: the only non-`Sync` field is `job`, whose accesses are ordered by `generation` and
// `done` as its documentation describes, so no two of them race.
unsafe impl Sync for Shared {}

/// `helpers` threads that run parts `1..=helpers` of every job while the caller runs part 0.
pub struct Team {
    shared: Arc<Shared>,
    threads: Vec<JoinHandle<()>>,
}

impl Team {
    /// Starts `helpers` threads (none for a team of one) named `vec-env-1`, `vec-env-2`, …,
    /// which spin for [`SPIN_BEFORE_PARK`] between jobs.
    ///
    /// # Errors
    /// When the operating system cannot start a thread.
    pub fn new(helpers: usize) -> std::io::Result<Self> {
        Self::with_spin(helpers, SPIN_BEFORE_PARK, "vec-env")
    }

    /// Starts `helpers` threads named `{name}-1`, `{name}-2`, … that spin for `spin` between jobs
    /// before they park.
    ///
    /// # Errors
    /// When the operating system cannot start a thread.
    pub fn with_spin(helpers: usize, spin: Duration, name: &str) -> std::io::Result<Self> {
        let shared = Arc::new(Shared {
            spin,
            generation: AtomicU64::new(0),
            stop: AtomicBool::new(false),
            job: UnsafeCell::new(None),
            helpers: (0..helpers).map(|_| HelperState::default()).collect(),
        });
        let threads = (0..helpers)
            .map(|index| {
                let shared = shared.clone();
                std::thread::Builder::new()
                    .name(format!("{name}-{}", index + 1))
                    .spawn(move || helper_loop(&shared, index))
            })
            .collect::<std::io::Result<Vec<_>>>()?;
        Ok(Self { shared, threads })
    }

    /// Parts a job is split into: the helpers and the caller.
    pub fn parts(&self) -> usize {
        self.threads.len() + 1
    }

    /// Calls `job(k)` for every part `k`, part 0 on the calling thread, and returns when all are
    /// done.
    ///
    /// # Panics
    /// If the job panicked, on the caller or on a helper (after every part has finished).
    pub fn run<'a>(&mut self, job: &'a Job<'a>) {
        if self.threads.is_empty() {
            job(0);
            return;
        }
        // SAFETY: the reference is used by the helpers only until they store `done` for this
        // generation, and `WaitForHelpers` (dropped on return and on unwinding) waits for that,
        // so it never outlives `'a`.
        let job: &'static Job<'static> = unsafe { std::mem::transmute::<&'a Job<'a>, _>(job) };
        // A flag left by a run that unwound from the caller's own part.
        for h in self.shared.helpers.iter() {
            h.panicked.store(false, Ordering::Relaxed);
        }
        // SAFETY: no helper reads `job` now: each has finished the previous generation (the last
        // `run` waited for it) and the next one is not yet published.
        unsafe { *self.shared.job.get() = Some(job) };
        let generation = self.shared.generation.fetch_add(1, Ordering::SeqCst) + 1;
        for (state, thread) in self.shared.helpers.iter().zip(&self.threads) {
            // Pairs with the helper's `sleeping` store then `generation` load (both SeqCst):
            // either it sees the new generation or this sees it sleeping and wakes it.
            if state.sleeping.load(Ordering::SeqCst) {
                thread.thread().unpark();
            }
        }
        let wait = WaitForHelpers {
            shared: &self.shared,
            generation,
        };
        job(0);
        drop(wait);
        if self
            .shared
            .helpers
            .iter()
            .any(|h| h.panicked.swap(false, Ordering::Relaxed))
        {
            panic!("a helper thread of a spin_team::Team panicked while running its part of a job");
        }
    }
}

impl Team {
    /// Calls `f(first, chunk)` for contiguous chunks of `items`, one per part (fewer when there
    /// are fewer items than parts), where `first` is the index of the chunk's first item.
    ///
    /// # Panics
    /// As [`Team::run`].
    pub fn for_each_chunk<T: Send>(&mut self, items: &mut [T], f: impl Fn(usize, &mut [T]) + Sync) {
        if items.is_empty() {
            return;
        }
        let per = items.len().div_ceil(self.parts().min(items.len()));
        // Each part takes its chunk out of its slot: the slots are locked once per call and
        // never contended.
        let chunks: Vec<Mutex<Option<&mut [T]>>> =
            items.chunks_mut(per).map(|c| Mutex::new(Some(c))).collect();
        self.run(&|part| {
            let taken = chunks
                .get(part)
                .and_then(|slot| slot.lock().unwrap_or_else(PoisonError::into_inner).take());
            if let Some(chunk) = taken {
                f(part * per, chunk);
            }
        });
    }
}

impl Drop for Team {
    fn drop(&mut self) {
        self.shared.stop.store(true, Ordering::SeqCst);
        self.shared.generation.fetch_add(1, Ordering::SeqCst);
        for thread in &self.threads {
            thread.thread().unpark();
        }
        for thread in self.threads.drain(..) {
            // A helper only ends by seeing `stop`; a job's panic was caught inside it.
            let _ = thread.join();
        }
    }
}

/// Waits, when dropped, until every helper has finished `generation`.
struct WaitForHelpers<'s> {
    shared: &'s Shared,
    generation: u64,
}

impl Drop for WaitForHelpers<'_> {
    fn drop(&mut self) {
        let start = Instant::now();
        let mut spins = 0u32;
        let mut patient = false;
        for helper in self.shared.helpers.iter() {
            while helper.done.load(Ordering::Acquire) < self.generation {
                spins = spins.wrapping_add(1);
                if !patient && spins.is_multiple_of(SPINS_PER_CLOCK_READ) {
                    patient = start.elapsed() > SPIN_BEFORE_YIELD;
                }
                if patient {
                    std::thread::yield_now();
                } else {
                    std::hint::spin_loop();
                }
            }
        }
        // SAFETY: every helper has stored `done` for this generation, so none reads `job` until
        // the next `run` publishes another; clearing it leaves no reference to the caller's
        // closure behind once `run` returns or unwinds.
        unsafe { *self.shared.job.get() = None };
    }
}

fn helper_loop(shared: &Shared, index: usize) {
    let me = &shared.helpers[index];
    let mut seen = 0;
    loop {
        seen = wait_for_work(shared, me, seen);
        if shared.stop.load(Ordering::SeqCst) {
            return;
        }
        // SAFETY: `run` wrote the job before publishing `seen` and does not touch it again until
        // this helper stores `done = seen` below.
        if let Some(job) = unsafe { *shared.job.get() } {
            if catch_unwind(AssertUnwindSafe(|| job(index + 1))).is_err() {
                me.panicked.store(true, Ordering::Relaxed);
            }
        }
        me.done.store(seen, Ordering::Release);
    }
}

/// Spins, then parks, until a generation after `seen` is published; returns it.
fn wait_for_work(shared: &Shared, me: &HelperState, seen: u64) -> u64 {
    let start = Instant::now();
    let mut spins = 0u32;
    loop {
        let generation = shared.generation.load(Ordering::Acquire);
        if generation != seen {
            return generation;
        }
        spins = spins.wrapping_add(1);
        if spins.is_multiple_of(SPINS_PER_CLOCK_READ) {
            // A thread with real work waiting for this core (more runnable threads than cores)
            // gets it; with none, this returns at once.
            std::thread::yield_now();
        }
        if spins.is_multiple_of(SPINS_PER_CLOCK_READ) && start.elapsed() > shared.spin {
            me.sleeping.store(true, Ordering::SeqCst);
            while shared.generation.load(Ordering::SeqCst) == seen {
                std::thread::park();
            }
            me.sleeping.store(false, Ordering::Relaxed);
            return shared.generation.load(Ordering::Acquire);
        }
        std::hint::spin_loop();
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::atomic::AtomicUsize;

    #[test]
    fn every_part_runs_once_per_job_also_after_the_helpers_parked() {
        let mut team = Team::new(3).unwrap();
        let counts: Vec<AtomicUsize> = (0..4).map(|_| AtomicUsize::new(0)).collect();
        for round in 0..50 {
            team.run(&|k| {
                counts[k].fetch_add(1, Ordering::Relaxed);
            });
            if round % 10 == 0 {
                // Long enough for every helper to park.
                std::thread::sleep(SPIN_BEFORE_PARK * 5);
            }
        }
        for (k, c) in counts.iter().enumerate() {
            assert_eq!(c.load(Ordering::Relaxed), 50, "part {k}");
        }
    }

    #[test]
    fn a_job_sees_the_callers_borrowed_data_and_writes_disjoint_parts() {
        let mut team = Team::new(1).unwrap();
        let data = [1u64, 2, 3, 4];
        let sums: Vec<AtomicU64> = (0..2).map(|_| AtomicU64::new(0)).collect();
        team.run(&|k| {
            let s: u64 = data[2 * k..2 * k + 2].iter().sum();
            sums[k].store(s, Ordering::Relaxed);
        });
        assert_eq!(sums[0].load(Ordering::Relaxed), 3);
        assert_eq!(sums[1].load(Ordering::Relaxed), 7);
    }

    #[test]
    fn a_panic_on_a_helper_reaches_the_caller_and_the_team_keeps_working() {
        let mut team = Team::new(1).unwrap();
        let result = catch_unwind(AssertUnwindSafe(|| {
            team.run(&|k| assert_ne!(k, 1, "the helper's part fails"));
        }));
        assert!(result.is_err());
        let ran = AtomicUsize::new(0);
        team.run(&|_| {
            ran.fetch_add(1, Ordering::Relaxed);
        });
        assert_eq!(ran.load(Ordering::Relaxed), 2);
    }

    #[test]
    fn no_reference_to_a_job_outlives_its_run() {
        let mut team = Team::new(2).unwrap();
        let slot = |team: &Team| {
            // SAFETY: no run is in progress, and the helpers read the slot only once a new
            // generation is published.
            unsafe { (*team.shared.job.get()).is_some() }
        };
        team.run(&|_| {});
        assert!(!slot(&team));
        // Also when the caller's own part unwinds.
        let unwound = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            team.run(&|k| assert_ne!(k, 0, "the caller's part fails"));
        }));
        assert!(unwound.is_err());
        assert!(!slot(&team));
    }

    #[test]
    fn a_team_of_one_runs_the_job_on_the_caller() {
        let mut team = Team::new(0).unwrap();
        let caller = std::thread::current().id();
        team.run(&|k| {
            assert_eq!(k, 0);
            assert_eq!(std::thread::current().id(), caller);
        });
    }
}
