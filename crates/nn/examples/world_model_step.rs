//! The DreamerV1 world-model training step of `crates/nn/tools/torch_world_model_step.py`, built on
//! `nn`: B=16 sequences × T=32 steps of 64×64×1 images, a 4-layer conv encoder, a GRU RSSM
//! (200 deterministic, 30 stochastic), a transposed-conv decoder, a reward MLP and the KL term,
//! then backward, global-norm clipping at 100 and Adam (lr 6e-4).
//!
//! Usage: `cargo run --release -p nn --example world_model_step -- full|rssm [steps] [--json]
//! [--threads N] [--profile] [--no-mallopt]`; `--profile` prints per-op times of the last step.

use std::time::Instant;

use nn::layers::{
    Activation, Conv2d, Conv2dConfig, ConvTranspose2d, ConvTranspose2dConfig, GruCell,
    GruCellConfig, Init, Linear, LinearConfig,
};
use nn::optim::{clip_grad_norm, Adam, AdamConfig};
use nn::{concat, concat_rows, dist::Normal, ParamStore, Tape, Tensor, Var};
use rand::SeedableRng;

const B: usize = 16;
const T: usize = 32;
const HD: usize = 200;
const S: usize = 30;
const A: usize = 2;
const E: usize = 1024;
const F: usize = HD + S;

fn linear(
    store: &mut ParamStore,
    name: &str,
    i: usize,
    o: usize,
    rng: &mut rand_chacha::ChaCha8Rng,
) -> Linear {
    LinearConfig {
        init: Init::TorchDefault,
        ..LinearConfig::new(i, o)
    }
    .init(store, name, rng)
}

struct Rssm {
    inp: Linear,
    gru: GruCell,
    prior1: Linear,
    prior2: Linear,
    post1: Linear,
    post2: Linear,
}

struct RssmOut<'t> {
    hs: Var<'t>,
    ss: Var<'t>,
    prior: Normal<'t>,
    post: Normal<'t>,
}

impl Rssm {
    fn new(store: &mut ParamStore, rng: &mut rand_chacha::ChaCha8Rng) -> Self {
        let gru = GruCellConfig {
            init_input: Init::TorchDefault,
            init_recurrent: Init::TorchDefault,
            ..GruCellConfig::new(HD, HD)
        };
        Rssm {
            inp: linear(store, "rssm/inp", S + A, HD, rng),
            gru: gru.init(store, "rssm/gru", rng),
            prior1: linear(store, "rssm/prior1", HD, HD, rng),
            prior2: linear(store, "rssm/prior2", HD, 2 * S, rng),
            post1: linear(store, "rssm/post1", HD + E, HD, rng),
            post2: linear(store, "rssm/post2", HD, 2 * S, rng),
        }
    }

    /// `embed: [T·B, E]`; `act[t]: [B, A]`, `noise[t]: [B, S]`.
    fn forward<'t>(&self, embed: Var<'t>, act: &[Tensor], noise: &[Tensor]) -> RssmOut<'t> {
        let tape = embed.tape();
        // post1(cat[h, e]) = h·W_hᵀ + (e·W_eᵀ + b): the embedding half is one GEMM for all steps.
        let w_post = tape.param(self.post1.weight);
        let (w_h, w_e) = (w_post.slice_last(0, HD), w_post.slice_last(HD, E));
        let e_proj = embed.linear(w_e, self.post1.bias.map(|b| tape.param(b)));
        let mut h = tape.constant(Tensor::zeros([B, HD]));
        let mut st = tape.constant(Tensor::zeros([B, S]));
        let mut out: [Vec<Var<'t>>; 6] = Default::default();
        for t in 0..T {
            let x = self
                .inp
                .forward(concat(&[st, tape.constant(act[t].clone())]))
                .elu();
            h = self.gru.forward(x, h);
            let p = self.prior2.forward(self.prior1.forward(h).elu());
            let (pm, ps) = (p.slice_last(0, S), p.slice_last(S, S).softplus() + 0.1);
            let q1 = (h.linear(w_h, None) + e_proj.slice_rows(t * B, B)).elu();
            let q = self.post2.forward(q1);
            let (qm, qs) = (q.slice_last(0, S), q.slice_last(S, S).softplus() + 0.1);
            st = qm + qs * tape.constant(noise[t].clone());
            for (k, v) in [h, st, pm, ps, qm, qs].into_iter().enumerate() {
                out[k].push(v);
            }
        }
        let [hs, ss, pm, ps, qm, qs] = out.map(|v| concat_rows(&v));
        RssmOut {
            hs,
            ss,
            prior: Normal::new(pm, ps),
            post: Normal::new(qm, qs),
        }
    }
}

fn kl_loss<'t>(o: &RssmOut<'t>) -> Var<'t> {
    o.post.kl(&o.prior).mean()
}

struct WorldModel {
    enc: Vec<Conv2d>,
    rssm: Rssm,
    dec_lin: Linear,
    dec: Vec<ConvTranspose2d>,
    rew: Vec<Linear>,
}

impl WorldModel {
    fn new(store: &mut ParamStore, rng: &mut rand_chacha::ChaCha8Rng) -> Self {
        let ch = [1, 32, 64, 128, 256];
        let enc = (0..4)
            .map(|i| {
                Conv2dConfig {
                    init: Init::TorchDefault,
                    ..Conv2dConfig::new(ch[i], ch[i + 1], 4)
                        .with_stride(2)
                        .with_relu()
                }
                .init(store, &format!("enc/{i}"), rng)
            })
            .collect();
        let rssm = Rssm::new(store, rng);
        let dec_lin = linear(store, "dec/lin", F, 1024, rng);
        let (dch, dk) = ([1024, 128, 64, 32, 1], [5, 5, 6, 6]);
        let dec = (0..4)
            .map(|i| {
                // ReLU after every decoder layer but the last.
                let c = ConvTranspose2dConfig::new(dch[i], dch[i + 1], dk[i]).with_stride(2);
                ConvTranspose2dConfig {
                    init: Init::TorchDefault,
                    relu: i < 3,
                    ..c
                }
                .init(store, &format!("dec/{i}"), rng)
            })
            .collect();
        let rew = vec![
            linear(store, "rew/0", F, 400, rng),
            linear(store, "rew/1", 400, 400, rng),
            linear(store, "rew/2", 400, 1, rng),
        ];
        WorldModel {
            enc,
            rssm,
            dec_lin,
            dec,
            rew,
        }
    }

    fn loss<'t>(&self, obs: Var<'t>, rew: Var<'t>, act: &[Tensor], noise: &[Tensor]) -> Var<'t> {
        let x = self.enc.iter().fold(obs, |x, c| c.forward(x));
        let embed = x.reshape([T * B, E]);
        let o = self.rssm.forward(embed, act, noise);
        let feat = concat(&[o.hs, o.ss]);
        let mut y = self.dec_lin.forward(feat).reshape([T * B, 1, 1, 1024]);
        for c in &self.dec {
            y = c.forward(y);
        }
        let recon = (y - obs).square().mean();
        let r = self.rew[2]
            .forward(Activation::Elu.apply(self.rew[1].forward(self.rew[0].forward(feat).elu())));
        let rloss = (r - rew).square().mean();
        recon + rloss + kl_loss(&o)
    }
}

/// The deterministic inputs of the reference script: images `[T·B, 64, 64, 1]`, rewards
/// `[T·B, 1]`, actions and noise per step.
fn data() -> (Tensor, Tensor, Vec<Tensor>, Vec<Tensor>) {
    let r = |t: usize, b: usize, x: usize| {
        32.0 + 24.0 * (0.2 * x as f32 + 0.15 * t as f32 + 0.7 * b as f32).sin()
    };
    let mut img = vec![0.0f32; T * B * 64 * 64];
    let mut rew = vec![0.0f32; T * B];
    for t in 0..T {
        for b in 0..B {
            let n = t * B + b;
            for x in 0..64 {
                let rv = r(t, b, x);
                rew[n] += rv;
                for y in 0..64 {
                    img[(n * 64 + y) * 64 + x] = if ((63 - y) as f32) < rv { 1.0 } else { 0.0 };
                }
            }
            rew[n] /= 4096.0;
        }
    }
    let act = (0..T)
        .map(|t| {
            let v: Vec<f32> = (0..B)
                .flat_map(|b| {
                    [
                        (0.3 * t as f32 + b as f32).sin(),
                        (0.3 * t as f32 + b as f32).cos(),
                    ]
                })
                .collect();
            Tensor::from_vec(v, [B, A])
        })
        .collect();
    let noise = (0..T)
        .map(|t| {
            let v: Vec<f32> = (0..B)
                .flat_map(|b| {
                    (0..S).map(move |s| {
                        (1.7 * t as f32 + 3.1 * b as f32 + 0.37 * (s * s) as f32).sin()
                    })
                })
                .collect();
            Tensor::from_vec(v, [B, S])
        })
        .collect();
    (
        Tensor::from_vec(img, [T * B, 64, 64, 1]),
        Tensor::from_vec(rew, [T * B, 1]),
        act,
        noise,
    )
}

/// Multiply-add FLOPs of one training step (forward + backward), counting 2 per multiply-add,
/// forward once, and weight and input gradients once each (no input gradient into the images).
fn step_flops(full: bool) -> (f64, f64) {
    let n = (T * B) as f64;
    let lin = |i: usize, o: usize, rows: f64| 2.0 * rows * i as f64 * o as f64;
    let mut fwd = 0.0;
    // RSSM per step: inp, GRU (ih + hh), prior1, prior2, post1 (h part), post2; plus the embed GEMM.
    fwd += T as f64
        * (lin(S + A, HD, B as f64)
            + 2.0 * lin(HD, 3 * HD, B as f64)
            + lin(HD, HD, B as f64)
            + lin(HD, 2 * S, B as f64)
            + lin(HD, HD, B as f64)
            + lin(HD, 2 * S, B as f64));
    fwd += lin(E, HD, n);
    if !full {
        // Embed is a constant there: the embed GEMM has no input gradient.
        let embed_bwd_saved = lin(E, HD, n);
        return (fwd, 3.0 * fwd - embed_bwd_saved);
    }
    let conv = |pix: usize, k: usize, ci: usize, co: usize| {
        2.0 * n * pix as f64 * (k * k * ci) as f64 * co as f64
    };
    let enc = [
        conv(31 * 31, 4, 1, 32),
        conv(14 * 14, 4, 32, 64),
        conv(6 * 6, 4, 64, 128),
        conv(2 * 2, 4, 128, 256),
    ];
    let dec = [
        conv(1, 5, 1024, 128),
        conv(5 * 5, 5, 128, 64),
        conv(13 * 13, 6, 64, 32),
        conv(30 * 30, 6, 32, 1),
    ];
    let dense = lin(F, 1024, n) + lin(F, 400, n) + lin(400, 400, n) + lin(400, 1, n);
    fwd += enc.iter().sum::<f64>() + dec.iter().sum::<f64>() + dense;
    (fwd, 3.0 * fwd - enc[0])
}

/// f32 peak of this CPU: cores × GHz × FLOP/cycle (2 FMA units × 16 lanes × 2 with AVX-512,
/// 2 × 8 × 2 with AVX2), from /proc/cpuinfo's "cpu MHz" (the nominal clock) and flags.
fn peak_gflops() -> (f64, String) {
    let info = std::fs::read_to_string("/proc/cpuinfo").unwrap_or_default();
    let mhz: f64 = info
        .lines()
        .find(|l| l.starts_with("cpu MHz"))
        .and_then(|l| l.split(':').nth(1))
        .and_then(|v| v.trim().parse().ok())
        .unwrap_or(2600.0);
    let avx512 = info.contains("avx512f");
    let per_cycle = if avx512 { 64.0 } else { 32.0 };
    let cores = nn::threads::threads() as f64;
    let g = cores * mhz / 1000.0 * per_cycle;
    (
        g,
        format!(
            "{cores} cores x {:.2} GHz x {per_cycle} FLOP/cycle ({})",
            mhz / 1000.0,
            if avx512 {
                "AVX-512, 2 FMA units"
            } else {
                "AVX2, 2 FMA units"
            }
        ),
    )
}

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(|a, b| a.total_cmp(b));
    v[v.len() / 2]
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let json = args.iter().any(|a| a == "--json");
    let pos: Vec<&String> = args
        .iter()
        .enumerate()
        .filter(|(i, a)| !a.starts_with("--") && (*i == 0 || args[i - 1] != "--threads"))
        .map(|(_, a)| a)
        .collect();
    let mode = pos.first().map_or("full", |s| s.as_str());
    let steps: usize = pos.get(1).and_then(|s| s.parse().ok()).unwrap_or(12);
    assert!(
        mode == "full" || mode == "rssm",
        "mode must be full or rssm"
    );
    let full = mode == "full";
    let profile = args.iter().any(|a| a == "--profile");
    if !args.iter().any(|a| a == "--no-mallopt") {
        nn::reuse_freed_memory();
    }
    if let Some(i) = args.iter().position(|a| a == "--threads") {
        nn::threads::set_threads(args[i + 1].parse().expect("--threads N"));
    }

    let (obs, rew, act, noise) = data();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
    let mut store = ParamStore::new();
    let (wm, rssm) = if full {
        (Some(WorldModel::new(&mut store, &mut rng)), None)
    } else {
        (None, Some(Rssm::new(&mut store, &mut rng)))
    };
    let ids = store.ids();
    let mut opt = Adam::new(
        ids.clone(),
        AdamConfig {
            lr: 6e-4,
            ..AdamConfig::default()
        },
    );
    let embed_const = Tensor::from_vec(
        (0..T * B * E)
            .map(|i| {
                let (t, b, e) = (i / (B * E), (i / E) % B, i % E);
                0.5 * (0.01 * (t * 7 + b * 13 + e) as f32).sin()
            })
            .collect(),
        [T * B, E],
    );
    if !json {
        println!(
            "nn {mode}: {} params, threads {}",
            store.numel(),
            nn::threads::threads()
        );
    }
    let (mut times, mut ftimes) = (Vec::new(), Vec::new());
    for step in 0..steps {
        let t0 = Instant::now();
        let (lv, tf, tb, mut grads) = {
            let tape = Tape::new(&store);
            tape.set_profiling(profile && step == steps - 1);
            let loss = match (&wm, &rssm) {
                (Some(wm), _) => wm.loss(
                    tape.constant(obs.clone()),
                    tape.constant(rew.clone()),
                    &act,
                    &noise,
                ),
                (_, Some(r)) => {
                    kl_loss(&r.forward(tape.constant(embed_const.clone()), &act, &noise))
                }
                _ => unreachable!(),
            };
            let lv = loss.item();
            let tf = t0.elapsed().as_secs_f64() * 1e3;
            let grads = tape.backward(loss).expect("finite gradients");
            let tb = t0.elapsed().as_secs_f64() * 1e3;
            if profile && step == steps - 1 {
                let mut ops: Vec<_> = tape.profile().into_iter().collect();
                ops.sort_by(|a, b| {
                    (b.1.forward_s + b.1.backward_s).total_cmp(&(a.1.forward_s + a.1.backward_s))
                });
                for (name, t) in ops {
                    println!(
                        "  {name:<18} calls {:>5} fwd {:>8.1} ms bwd {:>8.1} ms",
                        t.calls,
                        t.forward_s * 1e3,
                        t.backward_s * 1e3
                    );
                }
            }
            (lv, tf, tb, grads)
        };
        let ng = grads.n_params_with_grad();
        let norm = clip_grad_norm(&mut grads, &ids, 100.0);
        opt.step(&mut store, &grads);
        let dt = t0.elapsed().as_secs_f64() * 1e3;
        if !json {
            println!("step {step} loss {lv:.5} gnorm {norm:.3} grads {ng}/{} fwd {tf:.1} ms bwd {:.1} ms clip+adam {:.1} ms total {dt:.1} ms", ids.len(), tb - tf, dt - tb);
        }
        if step >= 2 || steps <= 2 {
            times.push(dt);
            ftimes.push(tf);
        }
    }
    let (med, fmed) = (median(&mut times), median(&mut ftimes));
    let (fwd_flops, total_flops) = step_flops(full);
    let gflops = total_flops / (med * 1e-3) / 1e9;
    let (peak, peak_note) = peak_gflops();
    if json {
        println!(
            "{{\"impl\":\"nn\",\"mode\":\"{mode}\",\"median_ms\":{med:.2},\"fwd_ms\":{fmed:.2},\"gflop_per_step\":{:.3},\"fwd_gflop\":{:.3},\"gflops\":{gflops:.2},\"peak_gflops\":{peak:.1},\"pct_peak\":{:.2},\"threads\":{}}}",
            total_flops / 1e9,
            fwd_flops / 1e9,
            100.0 * gflops / peak,
            nn::threads::threads()
        );
    } else {
        println!("RESULT nn {mode} median_ms {med:.1} fwd_ms {fmed:.1}");
        println!("{:.2} GFLOP/step -> {gflops:.1} GFLOP/s = {:.1}% of peak {peak:.0} GFLOP/s [{peak_note}]", total_flops / 1e9, 100.0 * gflops / peak);
    }
}
