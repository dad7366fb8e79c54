//! Thread configuration.
//!
//! Every parallel kernel of the crate asks [`par`] for its parallelism. Results depend only on the
//! inputs and on the configured thread count: work is split into chunks whose boundaries depend on
//! the problem size and the thread count, never on timing, so the same inputs and the same
//! [`set_threads`] value give bit-identical results.

use std::sync::atomic::{AtomicUsize, Ordering};

use faer::Par;

static THREADS: AtomicUsize = AtomicUsize::new(0);

/// Sets the number of threads used by the crate's kernels; `0` means "all rayon threads".
///
/// Kernels run on the current rayon pool (the global one unless the caller is inside
/// `ThreadPool::install`), so a count above that pool's size gives no extra speed.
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
const PAR_MIN_FLOPS: usize = 8_000_000;

/// The parallelism to use for a kernel of about `flops` floating point operations: sequential below
/// a size where splitting costs more than it gains.
pub fn par_for(flops: usize) -> Par {
    // Measured with faer on this project's shapes: a 16×200×600 product takes ~40 µs on one
    // core, about what waking a second thread costs, so only larger products are split.
    if flops < PAR_MIN_FLOPS {
        Par::Seq
    } else {
        par()
    }
}
