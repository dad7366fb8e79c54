//! Clearing the upper halves of the vector registers after faer's GEMM kernels.
//!
//! faer's AVX-512 micro-kernels return with the upper bits of the `zmm` registers set. While they
//! stay set, every legacy-SSE instruction (all of this crate's scalar `f32` code and libm, since
//! the crate is built for baseline x86-64) gets a false dependency on those upper bits and an
//! extra merge µop: on the development Xeon the GRU cell's gate loop and the `log` in the KL ran
//! several times slower after a GEMM than before it. `vzeroupper` clears that state; it costs a
//! cycle, so it runs after every GEMM on the calling thread and at the start of every parallel
//! chunk (a rayon worker may just have run one of faer's kernels).

/// Clears the upper vector-register state if this CPU has AVX (a no-op elsewhere).
#[inline]
pub fn clear_upper_state() {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx") {
        // SAFETY: AVX is present, which is all `vzeroupper` needs.
        unsafe { zeroupper() }
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx")]
#[inline(never)]
unsafe fn zeroupper() {
    // A separate, never-inlined function: no vector value is live across the call (all vector
    // registers are caller-saved), so clearing their upper halves cannot corrupt the caller.
    std::arch::x86_64::_mm256_zeroupper();
}
