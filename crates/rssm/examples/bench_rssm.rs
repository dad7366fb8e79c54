//! Speed of `Rssm::observe` forward + backward (divergence loss, DreamerV1 sizes, E = 1080) with
//! the GRU and the LS3C cell, at B=16 × T=32 and B=50 × T=50.
//!
//! Usage: `cargo run --release -p rssm --example bench_rssm -- [--reps N] [--threads N] [--composed]
//! [--profile] [--json]`; `--profile` prints the slowest ops of the last run of each configuration. Prints the median wall time per training step and per sequence step, and the GRU/LS3C
//! ratio; the configurations' runs are interleaved so that machine-load changes hit all alike.

use std::time::Instant;

use ls3c::{CellKind, RecurrentCell};
use nn::{ParamStore, Tape, Tensor};
use rand::SeedableRng;
use rssm::{Rssm, RssmConfig};

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// One model and its fixed inputs.
struct Case {
    store: ParamStore,
    model: Rssm,
    embed: Tensor,
    actions: Tensor,
}

impl Case {
    fn new(cfg: &RssmConfig, b: usize, t: usize) -> Self {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
        let mut store = ParamStore::new();
        let model = Rssm::new(cfg, &mut store, "rssm", &mut rng);
        let embed = Tensor::uniform([t, b, cfg.embed], 0.0, 1.0, &mut rng);
        let actions = Tensor::uniform([t, b, cfg.action], -1.0, 1.0, &mut rng);
        Case {
            store,
            model,
            embed,
            actions,
        }
    }

    /// Milliseconds of one observe + divergence + backward; with `profile`, prints per-op times.
    fn run(&self, rng: &mut rand_chacha::ChaCha8Rng, profile: bool) -> f64 {
        let t0 = Instant::now();
        let tape = Tape::new(&self.store);
        tape.set_profiling(profile);
        let obs = self.model.observe(
            tape.constant(self.embed.clone()),
            tape.constant(self.actions.clone()),
            None,
            rng,
        );
        let loss = self.model.divergence_loss(&obs).loss;
        let grads = tape.backward(loss).expect("finite gradients");
        std::hint::black_box(grads.n_params_with_grad());
        let ms = t0.elapsed().as_secs_f64() * 1e3;
        if profile {
            let mut ops: Vec<_> = tape.profile().into_iter().collect();
            ops.sort_by(|a, b| {
                (b.1.forward_s + b.1.backward_s).total_cmp(&(a.1.forward_s + a.1.backward_s))
            });
            println!("{} ({ms:.1} ms):", self.model.config.cell);
            for (name, t) in ops.iter().take(8) {
                println!(
                    "  {name:<14} calls {:>5} fwd {:>7.2} ms bwd {:>7.2} ms",
                    t.calls,
                    t.forward_s * 1e3,
                    t.backward_s * 1e3
                );
            }
        }
        ms
    }
}

/// Milliseconds of `t` cell steps alone (fused), forward and backward, on fixed inputs `[B, H]`.
fn cell_run(case: &Case, b: usize, t: usize, x: &Tensor) -> f64 {
    let t0 = Instant::now();
    let tape = Tape::new(&case.store);
    let x = tape.constant(x.clone());
    let mut s = tape.constant(Tensor::zeros([b, case.model.config.deter]));
    for _ in 0..t {
        s = case.model.cell.step(x, s);
    }
    let grads = tape.backward(s.sum()).expect("finite gradients");
    std::hint::black_box(grads.n_params_with_grad());
    t0.elapsed().as_secs_f64() * 1e3
}

/// Median milliseconds of the cells alone, GRU then LS3C, interleaved.
fn time_cells(b: usize, t: usize, reps: usize) -> (f64, f64) {
    let cases: Vec<Case> = [CellKind::Gru, CellKind::Ls3c]
        .map(|cell| {
            Case::new(
                &RssmConfig {
                    cell,
                    ..RssmConfig::default()
                },
                b,
                1,
            )
        })
        .into();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(2);
    let x = Tensor::uniform([b, cases[0].model.config.hidden], -1.0, 1.0, &mut rng);
    let (mut g, mut l) = (Vec::new(), Vec::new());
    for rep in 0..reps + 2 {
        let (a, c) = (cell_run(&cases[0], b, t, &x), cell_run(&cases[1], b, t, &x));
        if rep >= 2 {
            g.push(a);
            l.push(c);
        }
    }
    (median(&mut g), median(&mut l))
}

/// Median milliseconds of each config, runs interleaved so that load changes hit all alike.
fn time_all(cfgs: &[RssmConfig], b: usize, t: usize, reps: usize, profile: bool) -> Vec<f64> {
    let cases: Vec<Case> = cfgs.iter().map(|c| Case::new(c, b, t)).collect();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
    let mut times = vec![Vec::new(); cases.len()];
    for rep in 0..reps + 2 {
        for (case, ts) in cases.iter().zip(&mut times) {
            let ms = case.run(&mut rng, profile && rep == reps + 1);
            if rep >= 2 {
                ts.push(ms);
            }
        }
    }
    times.iter_mut().map(|ts| median(ts)).collect()
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let json = args.iter().any(|a| a == "--json");
    let composed = args.iter().any(|a| a == "--composed");
    let profile = args.iter().any(|a| a == "--profile");
    let reps = args
        .iter()
        .position(|a| a == "--reps")
        .and_then(|i| args.get(i + 1))
        .and_then(|v| v.parse().ok())
        .unwrap_or(7);
    if let Some(n) = args
        .iter()
        .position(|a| a == "--threads")
        .and_then(|i| args.get(i + 1))
        .and_then(|v| v.parse().ok())
    {
        nn::threads::set_threads(n);
    }
    let mut rows = Vec::new();
    for (b, t) in [(16, 32), (50, 50)] {
        let mut cfgs = Vec::new();
        for fused in [true].into_iter().chain(composed.then_some(false)) {
            for cell in [CellKind::Gru, CellKind::Ls3c] {
                cfgs.push(RssmConfig {
                    cell,
                    fused,
                    ..RssmConfig::default()
                });
            }
        }
        let ms = time_all(&cfgs, b, t, reps, profile);
        if !json {
            for (c, m) in cfgs.iter().zip(&ms) {
                println!(
                    "B={b:<3} T={t:<3} {:<5} {:<8} {m:8.2} ms/train step {:7.3} ms/seq step",
                    c.cell,
                    if c.fused { "fused" } else { "composed" },
                    m / t as f64
                );
            }
        }
        let ratio = ms[0] / ms[1];
        let (cg, cl) = time_cells(b, t, reps);
        if !json {
            println!("B={b:<3} T={t:<3} GRU/LS3C (fused) = {ratio:.3}");
            println!(
                "B={b:<3} T={t:<3} cells alone: gru {cg:.2} ms, ls3c {cl:.2} ms, GRU/LS3C = {:.3}",
                cg / cl
            );
        }
        rows.push(format!(
            "{{\"batch\":{b},\"length\":{t},\"gru_ms\":{:.3},\"ls3c_ms\":{:.3},\"gru_over_ls3c\":{ratio:.4},\"cell_gru_ms\":{cg:.3},\"cell_ls3c_ms\":{cl:.3},\"cell_gru_over_ls3c\":{:.4}{}}}",
            ms[0],
            ms[1],
            cg / cl,
            if composed {
                format!(",\"gru_composed_ms\":{:.3},\"ls3c_composed_ms\":{:.3}", ms[2], ms[3])
            } else {
                String::new()
            }
        ));
    }
    if json {
        println!(
            "{{\"bench\":\"rssm_observe_fwd_bwd\",\"reps\":{reps},\"threads\":{},\"rows\":[{}]}}",
            nn::threads::threads(),
            rows.join(",")
        );
    }
}
