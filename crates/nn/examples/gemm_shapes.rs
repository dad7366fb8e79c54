//! Throughput of the GEMM kernels (faer f32 and AMX bf16) on the model's shapes, beside the AMX
//! engine's peak measured on register-resident tiles.
//!
//! Usage: `cargo run --release -p nn --example gemm_shapes`
use std::time::Instant;

use nn::compute::{with_compute, Compute};
use nn::kernels::amx;
use nn::kernels::gemm::{gemm, Trans};

fn median(mut t: Vec<f64>) -> f64 {
    t.sort_by(f64::total_cmp);
    t[t.len() / 2]
}

/// bf16 FLOP/s of one core running only `tdpbf16ps` on tiles already in registers.
fn amx_peak() -> Option<f64> {
    if !amx::available() {
        return None;
    }
    let rounds = 2_000_000;
    // SAFETY: AMX is available.
    let tiles = unsafe { amx::Tiles::new() };
    let t = (0..5)
        .map(|_| {
            let t0 = Instant::now();
            // SAFETY: tiles configured, rounds ≥ 1.
            unsafe { tiles.peak_probe(rounds) };
            t0.elapsed().as_secs_f64()
        })
        .collect();
    // Four tdpbf16ps of 16·16·32 multiply-adds per round.
    Some(rounds as f64 * 4.0 * 2.0 * 16.0 * 16.0 * 32.0 / median(t))
}

fn main() {
    let peak = amx_peak();
    match peak {
        Some(p) => {
            println!(
                "AMX bf16 peak, one core, register-resident tiles: {:.0} GFLOP/s",
                p / 1e9
            );
            let both: Vec<f64> = std::thread::scope(|s| {
                let h: Vec<_> = (0..2).map(|_| s.spawn(|| amx_peak().unwrap())).collect();
                h.into_iter().map(|h| h.join().unwrap()).collect()
            });
            println!(
                "  two threads at once: {:.0} + {:.0} GFLOP/s",
                both[0] / 1e9,
                both[1] / 1e9
            );
        }
        None => println!("NOTICE: no AMX on this CPU or kernel; bf16 rows run f32"),
    }
    for &(m, k, n, name, ta, tb) in &[
        (2048, 2048, 2048, "square 2048", Trans::No, Trans::No),
        (
            5 * 169,
            64,
            1152,
            "dec2 fwd chunk (5 images)",
            Trans::No,
            Trans::No,
        ),
        (86528, 64, 1152, "dec2 fwd whole", Trans::No, Trans::No),
        (
            5 * 225,
            576,
            128,
            "dec2 sub-pixel chunk",
            Trans::No,
            Trans::No,
        ),
        (26 * 196, 512, 64, "enc1 fwd chunk", Trans::No, Trans::No),
        (512, 1024, 400, "linear fwd x·Wᵀ", Trans::No, Trans::Yes),
        (512, 400, 1024, "linear ∂x = G·W", Trans::No, Trans::No),
        (400, 512, 1024, "linear ∂W = Gᵀ·x", Trans::Yes, Trans::No),
        (16, 200, 600, "GRU step x·W_ihᵀ", Trans::No, Trans::Yes),
        // The `cpu` preset's dense layers (units 200): an RSSM step of the batch (16 rows), an
        // imagination step (256 starts) and a head over the imagined states (256 × 15).
        (16, 200, 200, "cpu RSSM step", Trans::No, Trans::No),
        (256, 200, 200, "cpu imagination step", Trans::No, Trans::Yes),
        (3840, 230, 200, "cpu head fwd", Trans::No, Trans::Yes),
        (3840, 200, 230, "cpu head ∂x", Trans::No, Trans::No),
        (200, 3840, 230, "cpu head ∂W", Trans::Yes, Trans::No),
        (
            600,
            512,
            200,
            "GRU ∂W_ih over 32 steps",
            Trans::Yes,
            Trans::No,
        ),
    ] {
        let a: Vec<f32> = (0..m * k).map(|i| (i % 7) as f32 * 0.1).collect();
        let b: Vec<f32> = (0..k * n).map(|i| (i % 5) as f32 * 0.1).collect();
        let mut c = vec![0.0; m * n];
        for par in [faer::Par::Seq, faer::Par::rayon(2)] {
            let mut line = format!("{name:<26} {m}x{k}x{n} {:<6}", format!("{}t", par.degree()));
            for mode in [Compute::F32, Compute::Bf16] {
                let t = with_compute(mode, || {
                    (0..7)
                        .map(|_| {
                            let t0 = Instant::now();
                            gemm(&mut c, &a, ta, &b, tb, m, k, n, false, par);
                            t0.elapsed().as_secs_f64()
                        })
                        .collect::<Vec<_>>()
                });
                let t = median(t);
                let gf = 2.0 * (m * k * n) as f64 / t;
                line += &format!("  {mode}: {:>8.3} ms {:>5.0} GFLOP/s", t * 1e3, gf / 1e9);
                if mode == Compute::Bf16 {
                    if let Some(p) = peak {
                        line +=
                            &format!(" ({:.0}% of peak)", 100.0 * gf / (p * par.degree() as f64));
                    }
                }
            }
            println!("{line}");
        }
    }
}
