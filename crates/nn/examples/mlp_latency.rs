//! Forward-only latency of the acting path: a 4×400 ELU MLP (230 inputs, 4 outputs: the mean and
//! std of a 2-d action) on one input, on an inference tape.
//!
//! Usage: `cargo run --release -p nn --example mlp_latency -- [iterations] [--json]`

use std::time::Instant;

use nn::layers::MlpConfig;
use nn::{ParamStore, Tape, Tensor};
use rand::SeedableRng;

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let json = args.iter().any(|a| a == "--json");
    let iters: usize = args.iter().find_map(|a| a.parse().ok()).unwrap_or(5000);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
    let mut store = ParamStore::new();
    let mlp = MlpConfig::new(230, 4)
        .hidden(&[400; 4])
        .init(&mut store, "actor", &mut rng);
    let x = Tensor::uniform([1, 230], -1.0, 1.0, &mut rng);
    let mut times = Vec::with_capacity(iters);
    let mut sink = 0.0f32;
    for _ in 0..iters {
        let t0 = Instant::now();
        let tape = Tape::inference(&store);
        let y = mlp.forward(tape.constant(x.clone())).value();
        sink += y.data()[0];
        times.push(t0.elapsed().as_secs_f64() * 1e6);
    }
    times.sort_by(|a, b| a.total_cmp(b));
    let (med, p90) = (times[iters / 2], times[iters * 9 / 10]);
    if json {
        println!("{{\"impl\":\"nn\",\"bench\":\"mlp_latency\",\"median_us\":{med:.2},\"p90_us\":{p90:.2},\"iters\":{iters}}}");
    } else {
        println!("mlp 230-400x4-4 ELU, batch 1: median {med:.1} us, min {:.1} us, p90 {p90:.1} us over {iters} runs (checksum {sink:.3})", times[0]);
    }
}
