//! Throughput of the elementwise ops (forward and backward) on a few sizes, in ns per element.
//! Run it once as it is and once with `NN_NO_SIMD=1` to see what the vector kernels gain.
//!
//! Usage: `cargo run --release -p nn --example elementwise`
use std::time::Instant;

use nn::{tape, Tensor};

fn main() {
    nn::reuse_freed_memory();
    for n in [7_680, 1 << 20] {
        let x = Tensor::from_vec(
            (0..n).map(|i| ((i % 1000) as f32 - 500.0) * 0.01).collect(),
            [n],
        );
        for name in ["exp", "tanh", "sigmoid", "elu", "softplus"] {
            let mut fwd = Vec::new();
            let mut bwd = Vec::new();
            for _ in 0..21 {
                let t = tape();
                let v = t.leaf(x.clone());
                let t0 = Instant::now();
                let y = match name {
                    "exp" => v.exp(),
                    "tanh" => v.tanh(),
                    "sigmoid" => v.sigmoid(),
                    "elu" => v.elu(),
                    _ => v.softplus(),
                };
                let t1 = Instant::now();
                let _ = t.backward(y.sum()).unwrap();
                fwd.push((t1 - t0).as_secs_f64());
                bwd.push(t1.elapsed().as_secs_f64());
            }
            fwd.sort_by(f64::total_cmp);
            bwd.sort_by(f64::total_cmp);
            println!(
                "{name:<9} n {n:>8}: fwd {:6.2} ns/elem, bwd (with sum) {:6.2} ns/elem",
                fwd[10] / n as f64 * 1e9,
                bwd[10] / n as f64 * 1e9
            );
        }
    }
}
