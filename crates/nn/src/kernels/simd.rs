//! Compiling elementwise loops for the widest vector extension the CPU has.
//!
//! The crate is built for baseline x86-64 (SSE2), so a plain loop is at best four lanes wide.
//! [`widest`] runs a closure inside a function compiled with AVX-512 or AVX2 enabled (chosen once,
//! at run time); the closure and the `#[inline(always)]` math it calls are inlined there and
//! vectorised with 16 or 8 lanes. Only elementwise work goes through it: without `-ffast-math`
//! the compiler neither reassociates sums nor fuses multiply-adds, so every lane computes exactly
//! what the scalar code would and results do not depend on the CPU.

/// Runs `f` compiled for AVX-512 or AVX2 when the CPU has it, else as it is.
#[inline(always)]
pub fn widest<R>(f: impl FnOnce() -> R) -> R {
    #[cfg(target_arch = "x86_64")]
    {
        match level() {
            Level::Avx512 => {
                // SAFETY: the CPU has the features `avx512` is compiled for.
                return unsafe { avx512(f) };
            }
            Level::Avx2 => {
                // SAFETY: as above.
                return unsafe { avx2(f) };
            }
            Level::Base => {}
        }
    }
    f()
}

/// Runs `f` compiled with FMA (and AVX-512 or AVX2), so that `f32::mul_add` is one instruction;
/// `None` on a CPU without FMA (or with `NN_NO_SIMD` set), where `mul_add` would be a library
/// call. For kernels whose results may depend on the CPU, as a GEMM's do.
#[inline(always)]
pub fn with_fma<R>(f: impl FnOnce() -> R) -> Option<R> {
    #[cfg(target_arch = "x86_64")]
    {
        use std::sync::OnceLock;
        static FMA: OnceLock<bool> = OnceLock::new();
        let fma = *FMA.get_or_init(|| std::arch::is_x86_feature_detected!("fma"));
        match level() {
            // SAFETY: the CPU has the features each build is compiled for.
            Level::Avx512 => return Some(unsafe { avx512(f) }),
            Level::Avx2 if fma => return Some(unsafe { avx2_fma(f) }),
            _ => {}
        }
    }
    let _ = f;
    None
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,avx,fma")]
unsafe fn avx2_fma<R>(f: impl FnOnce() -> R) -> R {
    f()
}

#[cfg(target_arch = "x86_64")]
#[derive(Clone, Copy, PartialEq, Eq)]
enum Level {
    Base,
    Avx2,
    Avx512,
}

/// Whether the AVX-512 build is in use (the CPU has AVX-512 F/DQ/BW/VL and FMA, and
/// `NN_NO_SIMD` is unset): kernels written for AVX-512 directly check this.
#[cfg(target_arch = "x86_64")]
pub(crate) fn has_avx512() -> bool {
    level() == Level::Avx512
}

#[cfg(target_arch = "x86_64")]
fn level() -> Level {
    use std::sync::OnceLock;
    static LEVEL: OnceLock<Level> = OnceLock::new();
    *LEVEL.get_or_init(|| {
        if std::env::var_os("NN_NO_SIMD").is_some() {
            Level::Base
        } else if std::arch::is_x86_feature_detected!("avx512f")
            && std::arch::is_x86_feature_detected!("avx512dq")
            && std::arch::is_x86_feature_detected!("avx512bw")
            && std::arch::is_x86_feature_detected!("avx512vl")
            && std::arch::is_x86_feature_detected!("fma")
        {
            Level::Avx512
        } else if std::arch::is_x86_feature_detected!("avx2") {
            Level::Avx2
        } else {
            Level::Base
        }
    })
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx512dq,avx512bw,avx512vl,avx2,avx,fma")]
unsafe fn avx512<R>(f: impl FnOnce() -> R) -> R {
    f()
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,avx")]
unsafe fn avx2<R>(f: impl FnOnce() -> R) -> R {
    f()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ops::math;

    // The vectorised build must compute what the scalar code computes, bit for bit.
    #[test]
    fn vector_and_scalar_math_agree_bitwise() {
        let x: Vec<f32> = (-3000..3000).map(|i| i as f32 * 0.0137).collect();
        let eval = |x: &[f32]| -> Vec<u32> {
            x.iter()
                .flat_map(|&v| {
                    [
                        math::exp(v),
                        math::tanh(v),
                        math::sigmoid(v),
                        math::exp_m1(v),
                    ]
                })
                .map(f32::to_bits)
                .collect()
        };
        let scalar = eval(&x);
        let vector = widest(
            #[inline(always)]
            || {
                let mut out = Vec::with_capacity(4 * x.len());
                for &v in &x {
                    out.extend([
                        math::exp(v),
                        math::tanh(v),
                        math::sigmoid(v),
                        math::exp_m1(v),
                    ]);
                }
                out.into_iter().map(f32::to_bits).collect::<Vec<_>>()
            },
        );
        assert_eq!(scalar, vector);
    }
}
