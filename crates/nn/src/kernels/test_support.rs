//! Helpers shared by the kernels' tests.

/// `len` deterministic values in `[-2, 2)` from a multiplicative hash of the index and `seed`.
pub(crate) fn values(len: usize, seed: u32) -> Vec<f32> {
    (0..len)
        .map(|i| {
            let h = (i as u32)
                .wrapping_mul(2654435761)
                .wrapping_add(seed.wrapping_mul(40503));
            ((h >> 8) as f32 / (1 << 24) as f32 - 0.5) * 4.0
        })
        .collect()
}

/// Says, past the test harness's output capture, that a test did not run here.
pub(crate) fn skipped(why: &str, test: &str) {
    use std::io::Write;
    let _ = writeln!(std::io::stderr(), "NOTICE: {test} SKIPPED: {why}");
}
