//! The AMX tile engine of recent Xeons: detection, the per-process permission, and the 32×32
//! bf16 micro-kernel of [`super::gemm_bf16`].
//!
//! AMX has eight tile registers of 16 rows × 64 bytes. `tdpbf16ps C, A, B` adds to the f32 tile
//! `C` (16×16) the product of a bf16 tile `A` (16 rows × 32 values along K) and a bf16 tile `B`
//! stored in pairs ("VNNI" layout: 16 rows, each holding K pairs `(k, k+1)` for 16 columns), all in
//! one instruction of 16·16·32 multiply-adds. The micro-kernel keeps a 2×2 block of `C` tiles in
//! registers (tmm0-3) and streams two `A` tiles (tmm4-5) and two `B` tiles (tmm6-7) per 32 steps
//! of K. Rust has no stable AMX intrinsics; the instructions are written with `asm!`.
//!
//! Linux enables the 8 KiB of tile state per process on request only
//! (`arch_prctl(ARCH_REQ_XCOMP_PERM, XFEATURE_XTILEDATA)`); [`available`] asks once and reports
//! AMX only if the CPU has AMX-TILE and AMX-BF16 and the kernel granted it.

/// Bytes of one tile row, and of a row of a packed operand tile.
pub const TILE_ROW_BYTES: usize = 64;
/// Rows of a tile (of `C` and `A`; `B`'s 16 rows hold 32 values of K in pairs).
pub const TILE_ROWS: usize = 16;
/// Values of K one tile holds.
pub const TILE_K: usize = 32;
/// Elements (bf16) in a packed operand tile.
pub const TILE_ELEMS: usize = TILE_ROWS * TILE_K;

/// Whether AMX bf16 tiles can be used in this process (checked, and permission requested, once):
/// the CPU has AMX-TILE, AMX-BF16 and AVX-512 BF16, and the kernel granted the tile state.
pub fn available() -> bool {
    use std::sync::OnceLock;
    static AVAILABLE: OnceLock<bool> = OnceLock::new();
    *AVAILABLE.get_or_init(detect)
}

#[cfg(all(target_arch = "x86_64", target_os = "linux"))]
fn detect() -> bool {
    use std::arch::x86_64::__cpuid_count;
    let leaf7 = __cpuid_count(7, 0);
    let amx_bf16 = leaf7.edx & (1 << 22) != 0;
    let amx_tile = leaf7.edx & (1 << 24) != 0;
    // The packing converts with AVX-512 BF16, which every AMX CPU so far has.
    let avx512 = std::arch::is_x86_feature_detected!("avx512f")
        && std::arch::is_x86_feature_detected!("avx512bw")
        && std::arch::is_x86_feature_detected!("avx512bf16");
    if !(amx_bf16 && amx_tile && avx512) {
        return false;
    }
    extern "C" {
        fn syscall(number: i64, ...) -> i64;
    }
    const SYS_ARCH_PRCTL: i64 = 158;
    const ARCH_REQ_XCOMP_PERM: i64 = 0x1023;
    const XFEATURE_XTILEDATA: i64 = 18;
    // SAFETY: arch_prctl with these arguments only changes which XSAVE features this process may
    // use; it fails cleanly (non-zero) on kernels without AMX support.
    unsafe { syscall(SYS_ARCH_PRCTL, ARCH_REQ_XCOMP_PERM, XFEATURE_XTILEDATA) == 0 }
}

#[cfg(not(all(target_arch = "x86_64", target_os = "linux")))]
fn detect() -> bool {
    false
}

/// The tile configuration: palette 1, all eight tiles 16 rows × 64 bytes.
#[repr(C, align(64))]
struct TileConfig([u8; 64]);

const CONFIG: TileConfig = {
    let mut c = [0u8; 64];
    c[0] = 1; // palette 1
    let mut t = 0;
    while t < 8 {
        // colsb (bytes per row) as little-endian u16 at 16 + 2t, rows at 48 + t.
        c[16 + 2 * t] = TILE_ROW_BYTES as u8;
        c[48 + t] = TILE_ROWS as u8;
        t += 1;
    }
    TileConfig(c)
};

/// Tile state of the calling thread, configured for the micro-kernel; released when dropped.
///
/// Tile configuration is per thread, so every thread that runs [`Tiles::block`] holds its own.
pub struct Tiles(std::marker::PhantomData<*const ()>);

impl Tiles {
    /// Configures the calling thread's tiles.
    ///
    /// # Safety
    /// [`available`] must have returned true.
    #[cfg(target_arch = "x86_64")]
    pub unsafe fn new() -> Tiles {
        std::arch::asm!("ldtilecfg [{}]", in(reg) &CONFIG as *const TileConfig, options(nostack));
        Tiles(std::marker::PhantomData)
    }

    /// `C (32×32 f32, row stride ldc bytes) (+)= A·B` over `kb` steps of 32 along K, from packed
    /// operands: `a` holds, for each step, the two 16-row tiles of `A` one after the other
    /// (2 × 16 × 32 bf16), `b` the two 16-column tiles of `B` in pairs (2 × 16 × 32 bf16).
    /// With `accumulate` the product is added to `C`, otherwise it overwrites it.
    ///
    /// # Safety
    /// `a` and `b` hold `kb · 2 · 512` bf16 values each; `c` points to 32 rows of 32 writable
    /// f32 values at stride `ldc` bytes; `kb ≥ 1`.
    #[cfg(target_arch = "x86_64")]
    #[inline]
    pub unsafe fn block(
        &self,
        a: *const u16,
        b: *const u16,
        kb: usize,
        c: *mut f32,
        ldc: usize,
        accumulate: bool,
    ) {
        use std::arch::asm;
        let (c_lo, c_hi) = (c, c.byte_add(TILE_ROWS * ldc));
        if accumulate {
            asm!(
                "tileloadd tmm0, [{c0} + {ldc}*1]",
                "tileloadd tmm1, [{c0} + {ldc}*1 + 64]",
                "tileloadd tmm2, [{c1} + {ldc}*1]",
                "tileloadd tmm3, [{c1} + {ldc}*1 + 64]",
                c0 = in(reg) c_lo,
                c1 = in(reg) c_hi,
                ldc = in(reg) ldc,
                options(nostack, readonly),
            );
        } else {
            asm!(
                "tilezero tmm0",
                "tilezero tmm1",
                "tilezero tmm2",
                "tilezero tmm3",
                options(nostack, nomem)
            );
        }
        asm!(
            "2:",
            "tileloadd tmm4, [{a} + {s}*1]",
            "tileloadd tmm6, [{b} + {s}*1]",
            "tileloadd tmm5, [{a} + {s}*1 + 1024]",
            "tdpbf16ps tmm0, tmm4, tmm6",
            "tileloadd tmm7, [{b} + {s}*1 + 1024]",
            "tdpbf16ps tmm2, tmm5, tmm6",
            "tdpbf16ps tmm1, tmm4, tmm7",
            "tdpbf16ps tmm3, tmm5, tmm7",
            "add {a}, 2048",
            "add {b}, 2048",
            "dec {kb}",
            "jnz 2b",
            a = inout(reg) a => _,
            b = inout(reg) b => _,
            kb = inout(reg) kb => _,
            s = in(reg) TILE_ROW_BYTES,
            options(nostack, readonly),
        );
        asm!(
            "tilestored [{c0} + {ldc}*1], tmm0",
            "tilestored [{c0} + {ldc}*1 + 64], tmm1",
            "tilestored [{c1} + {ldc}*1], tmm2",
            "tilestored [{c1} + {ldc}*1 + 64], tmm3",
            c0 = in(reg) c_lo,
            c1 = in(reg) c_hi,
            ldc = in(reg) ldc,
            options(nostack),
        );
    }

    /// Peak throughput probe: `n` rounds of four `tdpbf16ps` on register-resident tiles (no
    /// loads), the upper bound any GEMM on this engine can reach. Returns nothing useful; time it.
    ///
    /// # Safety
    /// As [`Tiles::new`]; `n ≥ 1`.
    #[cfg(target_arch = "x86_64")]
    pub unsafe fn peak_probe(&self, n: usize) {
        std::arch::asm!(
            "tilezero tmm4",
            "tilezero tmm5",
            "tilezero tmm6",
            "tilezero tmm7",
            "2:",
            "tdpbf16ps tmm0, tmm4, tmm6",
            "tdpbf16ps tmm1, tmm4, tmm7",
            "tdpbf16ps tmm2, tmm5, tmm6",
            "tdpbf16ps tmm3, tmm5, tmm7",
            "dec {n}",
            "jnz 2b",
            n = inout(reg) n => _,
            options(nostack, nomem),
        );
    }
}

impl Drop for Tiles {
    fn drop(&mut self) {
        #[cfg(target_arch = "x86_64")]
        // SAFETY: `tilerelease` returns the tile state to its initial state; a `Tiles` exists only
        // after a successful `ldtilecfg` on this thread (it is neither Send nor Sync).
        unsafe {
            std::arch::asm!("tilerelease", options(nostack, nomem));
        }
    }
}

/// Rounds to the nearest bf16, ties to even (NaN stays NaN, quieted).
#[inline(always)]
pub fn to_bf16(x: f32) -> u16 {
    let b = x.to_bits();
    let rounded = (b.wrapping_add(0x7FFF + ((b >> 16) & 1)) >> 16) as u16;
    if x.is_nan() {
        ((b >> 16) as u16) | 0x40
    } else {
        rounded
    }
}

/// The f32 value of a bf16.
#[inline(always)]
pub fn from_bf16(h: u16) -> f32 {
    f32::from_bits((h as u32) << 16)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bf16_rounds_to_nearest_even() {
        assert_eq!(to_bf16(1.0), 0x3F80);
        // 1 + 2^-8 is halfway between 1 and 1 + 2^-7: ties go to the even mantissa (1.0).
        assert_eq!(to_bf16(1.0 + 2f32.powi(-8)), 0x3F80);
        // 1 + 3·2^-8 is halfway between 1 + 2^-7 and 1 + 2^-6: to the even one, 1 + 2^-6.
        assert_eq!(
            from_bf16(to_bf16(1.0 + 3.0 * 2f32.powi(-8))),
            1.0 + 2f32.powi(-6)
        );
        assert_eq!(from_bf16(to_bf16(-2.5)), -2.5);
        assert!(from_bf16(to_bf16(f32::NAN)).is_nan());
        assert_eq!(from_bf16(to_bf16(f32::INFINITY)), f32::INFINITY);
        for x in [0.1f32, -3.7, 1e-20, 6.02e23] {
            let r = from_bf16(to_bf16(x));
            assert!((r - x).abs() <= x.abs() * 2f32.powi(-8), "{x} -> {r}");
        }
    }
}
