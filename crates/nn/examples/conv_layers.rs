//! Forward and backward time of each convolution of the world-model benchmark
//! (`world_model_step full`), one layer at a time, with its GFLOP/s.
//!
//! Usage: `cargo run --release -p nn --example conv_layers -- [reps] [--threads N] [--only enc0]`

use std::time::Instant;

use nn::{ConvParams, ParamStore, Tape, Tensor};

struct Layer {
    name: &'static str,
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
    let n = 512;
    let layers = [
        Layer {
            name: "enc0 1->32 k4",
            transposed: false,
            n,
            hw: 64,
            c_in: 1,
            c_out: 32,
            k: 4,
            relu: true,
        },
        Layer {
            name: "enc1 32->64 k4",
            transposed: false,
            n,
            hw: 31,
            c_in: 32,
            c_out: 64,
            k: 4,
            relu: true,
        },
        Layer {
            name: "enc2 64->128 k4",
            transposed: false,
            n,
            hw: 14,
            c_in: 64,
            c_out: 128,
            k: 4,
            relu: true,
        },
        Layer {
            name: "enc3 128->256 k4",
            transposed: false,
            n,
            hw: 6,
            c_in: 128,
            c_out: 256,
            k: 4,
            relu: true,
        },
        Layer {
            name: "dec0 1024->128 k5",
            transposed: true,
            n,
            hw: 1,
            c_in: 1024,
            c_out: 128,
            k: 5,
            relu: true,
        },
        Layer {
            name: "dec1 128->64 k5",
            transposed: true,
            n,
            hw: 5,
            c_in: 128,
            c_out: 64,
            k: 5,
            relu: true,
        },
        Layer {
            name: "dec2 64->32 k6",
            transposed: true,
            n,
            hw: 13,
            c_in: 64,
            c_out: 32,
            k: 6,
            relu: true,
        },
        Layer {
            name: "dec3 32->1 k6",
            transposed: true,
            n,
            hw: 30,
            c_in: 32,
            c_out: 1,
            k: 6,
            relu: false,
        },
    ];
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
