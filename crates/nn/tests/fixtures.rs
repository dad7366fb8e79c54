//! Matches the crate against PyTorch on fixtures written by `tools/make_fixtures.py`: an MLP with
//! gradient clipping and two Adam steps, a conv + transposed-conv net, and a GRU cell.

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
