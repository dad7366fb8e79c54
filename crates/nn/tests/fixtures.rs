//! Matches the crate against PyTorch on fixtures written by `tools/make_fixtures.py`: an MLP with
//! gradient clipping and two Adam steps, a conv + transposed-conv net, a GRU cell, and DreamerV3's
//! elementwise transforms and two-hot head.

use std::collections::BTreeMap;
use std::path::Path;

use nn::checkpoint::load_tensors;
use nn::optim::{clip_grad_norm, Adam, AdamConfig};
use nn::{ConvParams, ParamStore, Tape, Tensor};

fn fixture(name: &str) -> BTreeMap<String, Tensor> {
    load_tensors(
        &Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("tests/fixtures")
            .join(name),
    )
    .expect("fixture file")
}

/// Agreement with PyTorch's f32: 1e-5 relative in f32 mode; with bf16 products
/// (`NN_COMPUTE=bf16`) each operand is rounded to 2⁻⁸ relative, and a few layers of that give
/// about 1 %.
fn rtol() -> f32 {
    match nn::compute::active() {
        nn::Compute::F32 => 1e-5,
        nn::Compute::Bf16 => 3e-2,
    }
}

#[track_caller]
fn assert_close(what: &str, got: &Tensor, want: &Tensor) {
    assert_eq!(got.dims(), want.dims(), "{what}: shape");
    let rtol = rtol();
    for (i, (&g, &w)) in got.data().iter().zip(want.data()).enumerate() {
        assert!(
            (g - w).abs() <= rtol * w.abs().max(1.0),
            "{what}[{i}]: {g} vs torch {w}"
        );
    }
}

/// A store holding the named fixture tensors as parameters.
fn store_from(f: &BTreeMap<String, Tensor>, names: &[&str]) -> ParamStore {
    let mut s = ParamStore::new();
    for n in names {
        s.add(*n, f[*n].clone());
    }
    s
}

#[test]
fn mlp_gradients_clipping_and_adam_match_torch() {
    let f = fixture("mlp_adam.safetensors");
    let names = ["l1/weight", "l1/bias", "l2/weight", "l2/bias"];
    let mut store = store_from(&f, &names);
    let id = |s: &ParamStore, n: &str| s.id(n).unwrap();
    let (grads, gx) = {
        let t = Tape::new(&store);
        let x = t.leaf(f["x"].clone());
        let h = x
            .linear(
                t.param(id(&store, "l1/weight")),
                Some(t.param(id(&store, "l1/bias"))),
            )
            .elu();
        let y = h.linear(
            t.param(id(&store, "l2/weight")),
            Some(t.param(id(&store, "l2/bias"))),
        );
        assert_close("y", &y.value(), &f["y"]);
        let loss = (y * t.constant(f["probe"].clone())).sum();
        let g = t.backward(loss).unwrap();
        let gx = g.wrt(x).unwrap().clone();
        (g, gx)
    };
    assert_close("grad_x", &gx, &f["grad_x"]);
    for n in names {
        assert_close(
            n,
            grads.param(id(&store, n)).unwrap(),
            &f[&format!("grad/{n}")],
        );
    }
    let mut grads = grads;
    let ids = store.ids();
    let norm = clip_grad_norm(&mut grads, &ids, 0.5);
    assert!((norm - f["norm_before_clip"].item()).abs() < rtol() * norm);
    let mut opt = Adam::new(
        ids,
        AdamConfig {
            lr: 0.01,
            beta1: 0.9,
            beta2: 0.99,
            eps: 1e-6,
            weight_decay: 0.1,
        },
    );
    opt.step(&mut store, &grads);
    opt.step(&mut store, &grads);
    for n in names {
        assert_close(
            &format!("adam2/{n}"),
            store.get(id(&store, n)),
            &f[&format!("adam2/{n}")],
        );
    }
}

#[test]
fn conv_and_transposed_conv_match_torch() {
    let f = fixture("conv_net.safetensors");
    let names = ["conv/weight", "conv/bias", "deconv/weight", "deconv/bias"];
    let store = store_from(&f, &names);
    let p = |n: &str| store.id(n).unwrap();
    let t = Tape::new(&store);
    let x = t.leaf(f["x"].clone());
    let h = x
        .conv2d(
            t.param(p("conv/weight")),
            Some(t.param(p("conv/bias"))),
            ConvParams { stride: 2, pad: 1 },
        )
        .relu();
    let y = h.conv_transpose2d(
        t.param(p("deconv/weight")),
        Some(t.param(p("deconv/bias"))),
        ConvParams { stride: 2, pad: 1 },
        0,
    );
    assert_close("y", &y.value(), &f["y"]);
    let g = t
        .backward((y * t.constant(f["probe"].clone())).sum())
        .unwrap();
    assert_close("grad_x", g.wrt(x).unwrap(), &f["grad_x"]);
    for n in names {
        assert_close(n, g.param(p(n)).unwrap(), &f[&format!("grad/{n}")]);
    }
}

#[test]
fn gru_cell_matches_torch_grucell() {
    let f = fixture("gru_cell.safetensors");
    let names = [
        "gru/weight_ih",
        "gru/weight_hh",
        "gru/bias_ih",
        "gru/bias_hh",
    ];
    let store = store_from(&f, &names);
    let cell = nn::layers::GruCell {
        w_ih: store.id("gru/weight_ih").unwrap(),
        w_hh: store.id("gru/weight_hh").unwrap(),
        b_ih: store.id("gru/bias_ih").unwrap(),
        b_hh: store.id("gru/bias_hh").unwrap(),
        d_input: f["x"].dims()[1],
        d_hidden: 3,
    };
    let t = Tape::new(&store);
    let (x, h) = (t.leaf(f["x"].clone()), t.leaf(f["h"].clone()));
    let y = cell.forward(x, h);
    assert_close("y", &y.value(), &f["y"]);
    let g = t
        .backward((y * t.constant(f["probe"].clone())).sum())
        .unwrap();
    assert_close("grad_x", g.wrt(x).unwrap(), &f["grad_x"]);
    assert_close("grad_h", g.wrt(h).unwrap(), &f["grad_h"]);
    for n in names {
        assert_close(
            n,
            g.param(store.id(n).unwrap()).unwrap(),
            &f[&format!("grad/{n}")],
        );
    }
}

#[test]
fn dreamerv3_ops_symlog_symexp_silu_two_hot_rms_norm_quantile_match_torch() {
    let f = fixture("dreamerv3_heads.safetensors");
    let n = f["x"].dims()[0];
    let row = |t: &Tensor, k: usize, len: usize| -> Tensor {
        Tensor::from_vec(t.data()[k * len..(k + 1) * len].to_vec(), [len])
    };
    let t = nn::tape();
    let x = t.leaf(f["x"].clone());
    let ys = [x.symlog(), x.symexp(), x.silu()];
    for (y, name) in ys.iter().zip(["symlog", "symexp", "silu"]) {
        assert_close(name, &y.value(), &f[name]);
    }
    let loss = ys
        .iter()
        .enumerate()
        .map(|(k, y)| (*y * t.constant(row(&f["probe"], k, n))).sum())
        .reduce(|a, b| a + b)
        .unwrap();
    let g = t.backward(loss).unwrap();
    assert_close("grad_x", g.wrt(x).unwrap(), &f["grad_x"]);

    let bins = f["bins"].data().to_vec();
    let values = f["values"].data().to_vec();
    assert_close("two_hot", &nn::dist::two_hot(&values, &bins), &f["two_hot"]);
    let t = nn::tape();
    let logits = t.leaf(f["logits"].clone());
    let head = nn::dist::TwoHot::new(logits, &bins);
    let (log_prob, mean) = (head.log_prob(&values), head.mean());
    assert_close("log_prob", &log_prob.value(), &f["log_prob"]);
    let rows = values.len();
    let mean_flat = Tensor::from_vec(mean.value().data().to_vec(), [rows]);
    assert_close("mean", &mean_flat, &f["mean"]);
    let probe = f["head_probe"].clone();
    let probe_col = Tensor::from_vec(probe.data().to_vec(), [rows, 1]);
    let loss = (log_prob * t.constant(probe)).sum() + (mean * t.constant(probe_col)).sum();
    let g = t.backward(loss).unwrap();
    assert_close("grad_logits", g.wrt(logits).unwrap(), &f["grad_logits"]);

    let t = nn::tape();
    let (x, gamma) = (t.leaf(f["rms_x"].clone()), t.leaf(f["rms_gamma"].clone()));
    let y = x.rms_norm(Some(gamma), 1e-5);
    assert_close("rms_y", &y.value(), &f["rms_y"]);
    let g = t
        .backward((y * t.constant(f["rms_probe"].clone())).sum())
        .unwrap();
    assert_close("rms_grad_x", g.wrt(x).unwrap(), &f["rms_grad_x"]);
    assert_close(
        "rms_grad_gamma",
        g.wrt(gamma).unwrap(),
        &f["rms_grad_gamma"],
    );

    let returns = f["returns"].data();
    let q = [0.05, 0.95].map(|q| nn::stats::quantile(returns, q).unwrap());
    assert_close(
        "returns_q",
        &Tensor::from_vec(q.to_vec(), [2]),
        &f["returns_q"],
    );
}
