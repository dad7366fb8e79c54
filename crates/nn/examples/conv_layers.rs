//! Forward and backward time of each convolution of the world-model benchmark
//! (`world_model_step full`), one layer at a time, with its GFLOP/s.
//!
//! Usage: `cargo run --release -p nn --example conv_layers -- [reps] [--threads N] [--only enc0]
//! [--depth 8]`

use std::time::Instant;

use nn::{ConvParams, ParamStore, Tape, Tensor};

struct Layer {
    name: String,
    transposed: bool,
    n: usize,
    hw: usize,
    c_in: usize,
    c_out: usize,
    k: usize,
    relu: bool,
}

fn main() {
    // As in `world_model_step`: repetitions reuse freed activations.
    nn::reuse_freed_memory();
    let args: Vec<String> = std::env::args().collect();
    let reps: usize = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(5);
    if let Some(i) = args.iter().position(|a| a == "--threads") {
        nn::threads::set_threads(args[i + 1].parse().expect("--threads N"));
    }
    let only = args
        .iter()
        .position(|a| a == "--only")
        .map(|i| args[i + 1].clone());
    // `--depth 8` gives the `cpu` preset's layers (its `cnn_depth`); the benchmark's is 32.
    let depth: usize = args
        .iter()
        .position(|a| a == "--depth")
        .map(|i| args[i + 1].parse().expect("--depth N"))
        .unwrap_or(32);
    let n = 512;
    let d = depth;
    // DreamerV1's encoder (k4, 64 → 31 → 14 → 6 → 2) and decoder (1 → 5 → 13 → 30 → 64).
    let enc = [
        (64, 1, d, 4),
        (31, d, 2 * d, 4),
        (14, 2 * d, 4 * d, 4),
        (6, 4 * d, 8 * d, 4),
    ];
    let dec = [
        (1, 32 * d, 4 * d, 5),
        (5, 4 * d, 2 * d, 5),
        (13, 2 * d, d, 6),
        (30, d, 1, 6),
    ];
    let layer =
        |name: &str, transposed: bool, (hw, c_in, c_out, k): (usize, usize, usize, usize)| Layer {
            name: format!("{name} {c_in}->{c_out} k{k}"),
            transposed,
            n,
            hw,
            c_in,
            c_out,
            k,
            relu: !name.starts_with("dec3"),
        };
    let layers: Vec<Layer> = enc
        .iter()
        .enumerate()
        .map(|(i, &s)| layer(&format!("enc{i}"), false, s))
        .chain(
            dec.iter()
                .enumerate()
                .map(|(i, &s)| layer(&format!("dec{i}"), true, s)),
        )
        .collect();
    let p = ConvParams { stride: 2, pad: 0 };
    let (mut tf, mut tb) = (0.0, 0.0);
    for l in layers
        .iter()
        .filter(|l| only.as_ref().is_none_or(|o| l.name.starts_with(o.as_str())))
    {
        let mut store = ParamStore::new();
        let wshape = if l.transposed {
            [l.c_in, l.k, l.k, l.c_out]
        } else {
            [l.c_out, l.k, l.k, l.c_in]
        };
        let nw: usize = wshape.iter().product();
        let w = store.add(
            "w",
            Tensor::from_vec(
                (0..nw).map(|i| ((i % 97) as f32 - 48.0) * 1e-3).collect(),
                wshape,
            ),
        );
        let b = store.add("b", Tensor::from_vec(vec![0.01; l.c_out], [l.c_out]));
        let nx = l.n * l.hw * l.hw * l.c_in;
        let x = Tensor::from_vec(
            (0..nx).map(|i| ((i % 89) as f32 - 44.0) * 1e-2).collect(),
            [l.n, l.hw, l.hw, l.c_in],
        );
        let (mut fwd, mut bwd) = (Vec::new(), Vec::new());
        let mut out_pix = 0;
        for _ in 0..reps + 1 {
            let tape = Tape::new(&store);
            // The first layer's input is the image: no input gradient, as in the benchmark.
            let xv = if l.name.starts_with("enc0") {
                tape.constant(x.clone())
            } else {
                tape.leaf(x.clone())
            };
            let t0 = Instant::now();
            let (wv, bv) = (tape.param(w), Some(tape.param(b)));
            let y = match (l.transposed, l.relu) {
                (false, true) => xv.conv2d_relu(wv, bv, p),
                (false, false) => xv.conv2d(wv, bv, p),
                (true, true) => xv.conv_transpose2d_relu(wv, bv, p, 0),
                (true, false) => xv.conv_transpose2d(wv, bv, p, 0),
            };
            let loss = y.sum();
            let t1 = Instant::now();
            out_pix = y.value().shape().rows();
            let _ = tape.backward(loss).unwrap();
            let t2 = Instant::now();
            fwd.push((t1 - t0).as_secs_f64() * 1e3);
            bwd.push((t2 - t1).as_secs_f64() * 1e3);
        }
        let med = |v: &mut Vec<f64>| {
            v.remove(0);
            v.sort_by(f64::total_cmp);
            v[v.len() / 2]
        };
        let (f, bk) = (med(&mut fwd), med(&mut bwd));
        // Multiply-adds: each (output pixel, tap, c_in, c_out) for conv; each (input pixel, tap,
        // c_in, c_out) for the transposed conv.
        let pix = if l.transposed {
            l.n * l.hw * l.hw
        } else {
            out_pix
        };
        let gflop = 2.0 * (pix * l.k * l.k * l.c_in * l.c_out) as f64 / 1e9;
        let nb = if l.name.starts_with("enc0") { 1.0 } else { 2.0 };
        println!(
            "{:<20} fwd {:7.1} ms ({:5.0} GFLOP/s)  bwd {:7.1} ms ({:5.0} GFLOP/s)",
            l.name,
            f,
            gflop / f * 1e3,
            bk,
            nb * gflop / bk * 1e3
        );
        tf += f;
        tb += bk;
    }
    println!("total fwd {tf:.1} ms bwd {tb:.1} ms");
}
