//! Throughput of the GEMM kernel on the shapes the benchmark's convolutions produce.
//!
//! Usage: `cargo run --release -p nn --example gemm_shapes`
use std::time::Instant;

use nn::kernels::gemm::{gemm, Trans};

fn main() {
    for &(m, k, n, name, tb) in &[
        (2048, 2048, 2048, "square 2048", Trans::No),
        (5 * 169, 64, 1152, "dec2 fwd chunk (5 images)", Trans::No),
        (86528, 64, 1152, "dec2 fwd whole", Trans::No),
        (5 * 225, 576, 128, "dec2 sub-pixel chunk", Trans::No),
        (26 * 196, 512, 64, "enc1 fwd chunk", Trans::No),
        (16, 200, 600, "GRU step x·W_ihᵀ (as [k,n])", Trans::No),
        (16, 200, 600, "GRU step x·W_ihᵀ", Trans::Yes),
        (16, 600, 200, "GRU step ∂x = D·W_ih", Trans::No),
        (600, 512, 200, "GRU ∂W_ih over 32 steps", Trans::No),
    ] {
        let a: Vec<f32> = (0..m * k).map(|i| (i % 7) as f32 * 0.1).collect();
        let b: Vec<f32> = (0..k * n).map(|i| (i % 5) as f32 * 0.1).collect();
        let mut c = vec![0.0; m * n];
        for par in [faer::Par::Seq, faer::Par::rayon(2)] {
            let mut t = Vec::new();
            for _ in 0..7 {
                let t0 = Instant::now();
                gemm(&mut c, &a, Trans::No, &b, tb, m, k, n, false, par);
                t.push(t0.elapsed().as_secs_f64());
            }
            t.sort_by(f64::total_cmp);
            let gf = 2.0 * (m * k * n) as f64 / t[3] / 1e9;
            println!(
                "{name:<28} {m}x{k}x{n} {par:?}: {:.3} ms, {gf:.0} GFLOP/s",
                t[3] * 1e3
            );
        }
    }
}
