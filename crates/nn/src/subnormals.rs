//! Flushing subnormal floats to zero on the threads that compute.
//!
//! x86 cores handle a subnormal operand or result of a multiply-add in microcode, about a hundred
//! times slower than a normal one. Training produces them: gradients that pass through saturated
//! `tanh` units and fifteen imagined RSSM steps shrink below `f32::MIN_POSITIVE` (1.2e-38), and
//! the f32 products that carry them slow down with them. In one hour-long `cpu` run the update
//! went from 0.37 s at 10k agent steps to 1.44 s at 45k, with the same shapes; resumed from the
//! 45k checkpoint with subnormals flushed it took 0.33-0.38 s, with the same losses to the
//! printed digits (`docs/nn.md`). PyTorch offers the same switch
//! (`torch.set_flush_denormal(True)`); the bf16 products on AMX tiles treat subnormal inputs as
//! zero whatever this setting.

/// The MXCSR bits: flush-to-zero (results) and denormals-are-zero (inputs).
#[cfg(target_arch = "x86_64")]
const FTZ_DAZ: u32 = (1 << 15) | (1 << 6);

/// The calling thread's MXCSR (SSE control and status register).
#[cfg(target_arch = "x86_64")]
fn mxcsr() -> u32 {
    let mut csr: u32 = 0;
    // SAFETY: stmxcsr only stores the control register.
    unsafe {
        std::arch::asm!("stmxcsr [{p}]", p = in(reg) &mut csr, options(nostack, preserves_flags));
    }
    csr
}

/// Sets flush-to-zero and denormals-are-zero on the calling thread.
fn set_on_this_thread() {
    #[cfg(target_arch = "x86_64")]
    set_fp_environment(mxcsr() | FTZ_DAZ);
}

/// The calling thread's floating-point environment (the MXCSR on x86-64, 0 elsewhere), for
/// [`set_fp_environment`] on a helper thread that computes for it.
pub(crate) fn fp_environment() -> u32 {
    #[cfg(target_arch = "x86_64")]
    return mxcsr();
    #[cfg(not(target_arch = "x86_64"))]
    0
}

/// Makes the calling thread's floating-point environment `env` (from [`fp_environment`]); a
/// no-op where it already is.
#[cfg_attr(not(target_arch = "x86_64"), allow(unused_variables))]
pub(crate) fn set_fp_environment(env: u32) {
    #[cfg(target_arch = "x86_64")]
    if mxcsr() != env {
        // SAFETY: ldmxcsr writes the thread's SSE control register. `env` is a value read from
        // a thread's MXCSR (another thread of this process, or this one's with FTZ and DAZ
        // added), so no reserved bit is set; only rounding and subnormal handling follow from
        // it (its status flags are sticky records, not traps).
        unsafe {
            std::arch::asm!("ldmxcsr [{p}]", p = in(reg) &env, options(nostack, readonly, preserves_flags));
        }
    }
}

/// Whether subnormals are flushed on the calling thread.
pub fn flushed_on_this_thread() -> bool {
    #[cfg(target_arch = "x86_64")]
    return mxcsr() & FTZ_DAZ == FTZ_DAZ;
    #[cfg(not(target_arch = "x86_64"))]
    false
}

/// Flushes subnormal `f32`/`f64` values to zero (inputs and results) on the calling thread and
/// on every thread of rayon's global pool, where the tape sums parameter gradients, unless
/// `NN_KEEP_SUBNORMALS` is set (the helpers of [`crate::threads`] take the calling thread's
/// setting with every job). Training entry points call it; a thread started later (another
/// rayon pool) needs its own call. Idempotent. Does nothing outside x86-64.
pub fn flush_subnormals() {
    if std::env::var_os("NN_KEEP_SUBNORMALS").is_none() {
        flush_everywhere();
    }
}

/// [`flush_subnormals`] whatever the environment says.
fn flush_everywhere() {
    set_on_this_thread();
    rayon::broadcast(|_| set_on_this_thread());
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn flushed_threads_turn_subnormal_products_into_zero() {
        // Run on a fresh thread so no other test's thread changes mode.
        std::thread::spawn(|| {
            let tiny = std::hint::black_box(f32::MIN_POSITIVE);
            let half = std::hint::black_box(0.5f32);
            assert!(tiny * half > 0.0, "a subnormal result before flushing");
            flush_everywhere();
            assert!(flushed_on_this_thread());
            // Fresh operands: the compiler would reuse the product computed above.
            let (tiny, half) = (std::hint::black_box(tiny), std::hint::black_box(half));
            assert_eq!(tiny * half, 0.0);
            let sub = std::hint::black_box(f32::from_bits(1));
            assert_eq!(sub * 1.0e30, 0.0, "a subnormal input counts as zero");
            assert!(rayon::broadcast(|_| flushed_on_this_thread())
                .into_iter()
                .all(|f| f));
        })
        .join()
        .unwrap();
    }
}
