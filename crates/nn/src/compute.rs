//! Which arithmetic the matrix products use: f32 throughout, or bf16 products with f32
//! accumulation on the CPU's AMX tiles.
//!
//! The process-wide mode comes from [`set_compute`], else from the `NN_COMPUTE` environment
//! variable (`f32` or `bf16`), else f32: the library's own default is exact f32, so fixtures and
//! finite-difference checks mean what they say. Applications choose bf16 explicitly (the agent's
//! `compute` config key). [`with_compute`] overrides the mode on the calling thread for a scope;
//! the crate's parallel loops carry the caller's mode into their workers.
//!
//! bf16 runs only where [`crate::kernels::amx::available`]; elsewhere a request for it runs f32
//! and says so once on stderr. Only products large enough to gain from the tiles take them (see
//! [`crate::kernels::gemm`]); elementwise ops, reductions and the optimiser stay f32.

use std::cell::Cell;
use std::fmt;
use std::str::FromStr;
use std::sync::atomic::{AtomicU8, Ordering};

/// The arithmetic of matrix products.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Compute {
    /// f32 operands and accumulation (faer's AVX-512 GEMM).
    F32,
    /// Operands rounded to bf16, products accumulated in f32, on AMX tiles.
    Bf16,
}

impl Compute {
    /// The name used in configs and `NN_COMPUTE`.
    pub fn name(self) -> &'static str {
        match self {
            Compute::F32 => "f32",
            Compute::Bf16 => "bf16",
        }
    }
}

impl fmt::Display for Compute {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// An unknown compute mode name.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("unknown compute mode `{0}` (expected `f32` or `bf16`)")]
pub struct UnknownCompute(pub String);

impl FromStr for Compute {
    type Err = UnknownCompute;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s.trim().to_ascii_lowercase().as_str() {
            "f32" => Ok(Compute::F32),
            "bf16" => Ok(Compute::Bf16),
            _ => Err(UnknownCompute(s.to_string())),
        }
    }
}

const UNSET: u8 = 0;
const F32: u8 = 1;
const BF16: u8 = 2;
static MODE: AtomicU8 = AtomicU8::new(UNSET);

thread_local! {
    static OVERRIDE: Cell<Option<Compute>> = const { Cell::new(None) };
}

/// Sets the process-wide mode (over `NN_COMPUTE`).
pub fn set_compute(mode: Compute) {
    MODE.store(encode(mode), Ordering::Relaxed);
}

fn encode(mode: Compute) -> u8 {
    match mode {
        Compute::F32 => F32,
        Compute::Bf16 => BF16,
    }
}

/// The mode asked for on this thread: a [`with_compute`] scope, else the process-wide one.
pub fn requested() -> Compute {
    if let Some(mode) = OVERRIDE.with(Cell::get) {
        return mode;
    }
    match MODE.load(Ordering::Relaxed) {
        F32 => Compute::F32,
        BF16 => Compute::Bf16,
        _ => {
            let from_env = std::env::var("NN_COMPUTE")
                .ok()
                .and_then(|v| match v.parse() {
                    Ok(mode) => Some(mode),
                    Err(e) => {
                        eprintln!("nn: NN_COMPUTE: {e}; using f32");
                        None
                    }
                });
            let mode = from_env.unwrap_or(Compute::F32);
            // Racing first calls agree: they read the same environment.
            let _ =
                MODE.compare_exchange(UNSET, encode(mode), Ordering::Relaxed, Ordering::Relaxed);
            mode
        }
    }
}

/// The mode products on this thread actually run in: [`requested`], with bf16 falling back to
/// f32 where the CPU or kernel has no AMX.
pub fn active() -> Compute {
    match requested() {
        Compute::Bf16 if crate::kernels::amx::available() => Compute::Bf16,
        Compute::Bf16 => {
            static NOTICE: std::sync::Once = std::sync::Once::new();
            NOTICE.call_once(|| {
                // Straight to stderr, past a test harness's capture: a run that asked for bf16
                // must see that it did not get it.
                use std::io::Write;
                let _ = writeln!(
                    std::io::stderr(),
                    "NOTICE: nn: bf16 compute asked for, but this CPU or kernel has no AMX tiles; using f32"
                );
            });
            Compute::F32
        }
        Compute::F32 => Compute::F32,
    }
}

/// The smallest `m`, `k` and `n` a product must each have to run on AMX in bf16 mode: 32 (one
/// 32×32 block; below it the f32 kernels are as fast, see `examples/gemm_shapes.rs`), or
/// `NN_AMX_MIN` where set (tests set 1 so that every product takes the tiles).
pub fn amx_min() -> usize {
    use std::sync::OnceLock;
    static MIN: OnceLock<usize> = OnceLock::new();
    *MIN.get_or_init(|| {
        std::env::var("NN_AMX_MIN")
            .ok()
            .and_then(|v| v.parse().ok())
            .unwrap_or(32)
            .max(1)
    })
}

/// Whether an `m×k` by `k×n` product runs in bf16 on AMX tiles on this thread: bf16 is
/// [`active`] and every dimension is at least [`amx_min`].
pub fn uses_tiles(m: usize, k: usize, n: usize) -> bool {
    m.min(k).min(n) >= amx_min() && active() == Compute::Bf16
}

/// Runs `f` with `mode` on the calling thread (and in the crate's parallel loops it starts).
pub fn with_compute<R>(mode: Compute, f: impl FnOnce() -> R) -> R {
    struct Restore(Option<Compute>);
    impl Drop for Restore {
        fn drop(&mut self) {
            OVERRIDE.with(|o| o.set(self.0));
        }
    }
    let _restore = Restore(OVERRIDE.with(|o| o.replace(Some(mode))));
    f()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_parse_and_bad_names_are_named_in_the_error() {
        assert_eq!("bf16".parse::<Compute>(), Ok(Compute::Bf16));
        assert_eq!(" F32 ".parse::<Compute>(), Ok(Compute::F32));
        let e = "fp8".parse::<Compute>().unwrap_err();
        assert!(e.to_string().contains("`fp8`"), "{e}");
    }

    #[test]
    fn a_scope_overrides_the_mode_and_restores_it() {
        let outer = requested();
        with_compute(Compute::Bf16, || {
            assert_eq!(requested(), Compute::Bf16);
            with_compute(Compute::F32, || assert_eq!(requested(), Compute::F32));
            assert_eq!(requested(), Compute::Bf16);
        });
        assert_eq!(requested(), outer);
    }
}
