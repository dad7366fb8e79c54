use super::*;
use nn::{ParamStore, Tape, Tensor};
use rand::SeedableRng;

fn rng() -> rand_chacha::ChaCha8Rng {
    rand_chacha::ChaCha8Rng::seed_from_u64(0)
}

fn cell(transition: Transition, bias: Ls3cBias, h: usize, d: usize) -> (ParamStore, Ls3cCell) {
    let mut store = ParamStore::new();
    let cfg = Ls3cConfig {
        transition,
        bias,
        ..Ls3cConfig::new(h, d)
    };
    let c = cfg.init(&mut store, "c", &mut rng());
    (store, c)
}

#[test]
fn parameter_counts() {
    let count = |t, b| {
        let (store, c) = cell(t, b, 200, 200);
        assert_eq!(store.numel(), c.n_params(&store));
        c.n_params(&store)
    };
    // 4·200·200 + diag(A) + b_z: the paper's LS3C (docs/reference/algorithms.md §1.3).
    assert_eq!(count(Transition::Diagonal, Ls3cBias::Gate), 160_400);
    // The other reading of §1.3: fixed A, two biases.
    assert_eq!(count(Transition::Identity, Ls3cBias::Both), 160_400);
    assert_eq!(
        count(Transition::Full, Ls3cBias::Gate),
        160_000 + 40_000 + 200
    );
    assert_eq!(
        count(Transition::ShiftDiagonal { reach: 1 }, Ls3cBias::Gate),
        160_000 + 200 + 200 + 600
    );
    assert_eq!(count(Transition::Diagonal, Ls3cBias::None), 160_200);
}

#[test]
fn fused_matches_composed_for_every_structure() {
    let (b, h, d) = (5, 6, 7);
    let x0 = nn::gradcheck::rand_tensor(&[b, h], -1.0, 1.0, 11);
    let s0 = nn::gradcheck::rand_tensor(&[b, d], -1.0, 1.0, 12);
    for (t, bias) in [
        (Transition::Diagonal, Ls3cBias::Gate),
        (Transition::Full, Ls3cBias::Both),
        (Transition::ShiftDiagonal { reach: 2 }, Ls3cBias::Candidate),
        (Transition::Identity, Ls3cBias::None),
    ] {
        let (mut store, c) = cell(t, bias, h, d);
        // Non-zero biases so that their gradients are exercised.
        for id in [c.b_z, c.b_s].into_iter().flatten() {
            store.set(id, nn::gradcheck::rand_tensor(&[d], -0.5, 0.5, 13));
        }
        let run = |fused: bool| {
            let tape = Tape::new(&store);
            let (x, s) = (tape.leaf(x0.clone()), tape.leaf(s0.clone()));
            // Two steps, so the gradient also flows through the state.
            let s1 = if fused {
                c.step(x, s)
            } else {
                c.step_composed(x, s)
            };
            let s2 = if fused {
                c.step(x, s1)
            } else {
                c.step_composed(x, s1)
            };
            let y = s2.value();
            let loss = (s2 * s2).sum() + s1.sum();
            let g = tape.backward(loss).unwrap();
            let mut grads = vec![g.wrt(x).unwrap().clone(), g.wrt(s).unwrap().clone()];
            grads.extend(c.params().iter().map(|&id| g.param(id).unwrap().clone()));
            (y, grads)
        };
        let ((yf, gf), (yc, gc)) = (run(true), run(false));
        assert!(yf.max_abs_diff(&yc) < 1e-5, "{t:?}");
        for (i, (a, b)) in gf.iter().zip(&gc).enumerate() {
            assert!(
                a.max_abs_diff(b) < 1e-4,
                "{t:?} grad {i}: {}",
                a.max_abs_diff(b)
            );
        }
    }
}

#[test]
fn diagonal_is_stable_for_any_weights() {
    let (mut store, c) = cell(Transition::Diagonal, Ls3cBias::Gate, 8, 16);
    // Huge raw parameters: tanh still keeps |a_i| < 1.
    store.set(c.a.unwrap(), Tensor::full([16], 50.0));
    store.set(c.w, store.get(c.w).map(|v| 20.0 * v));
    let tape = Tape::inference(&store);
    let mut s = tape.constant(Tensor::zeros([3, 16]));
    for k in 0..300 {
        let x = tape.constant(Tensor::full([3, 8], (k as f32 * 0.3).sin() * 10.0));
        s = c.step(x, s);
        assert!(s
            .value()
            .data()
            .iter()
            .all(|v| v.abs() <= 1.0 && v.is_finite()));
    }
}

#[test]
fn shift_diagonal_represents_a_translation() {
    let d = 6;
    let (mut store, c) = cell(Transition::ShiftDiagonal { reach: 2 }, Ls3cBias::Gate, 3, d);
    // ρ → 1 and all the weight on the band of shift +1: A s → S(1) s.
    store.set(c.a.unwrap(), Tensor::full([d], 20.0));
    let mut phi = vec![-40.0; d * 5];
    for i in 0..d {
        phi[i * 5 + 3] = 40.0;
    }
    store.set(c.shift_logits.unwrap(), Tensor::from_vec(phi, [d, 5]));
    let tape = Tape::new(&store);
    let s: Vec<f32> = (0..d).map(|i| i as f32).collect();
    let a_s = c
        .transition(tape.constant(Tensor::from_vec(s, [1, d])))
        .value();
    for (i, v) in a_s.data().iter().enumerate() {
        assert!((v - ((i + 1) % d) as f32).abs() < 1e-4, "{:?}", a_s.data());
    }
}

/// `Σ r ⊙ s'` for fixed weights `r`, on a tape over `store`, with f32 products (the numeric
/// side of a gradient check is exact whatever mode the analytic side runs in, as in
/// `nn::gradcheck`).
fn weighted_step(store: &ParamStore, c: &Ls3cCell, x: &Tensor, s: &Tensor, r: &Tensor) -> f64 {
    nn::compute::with_compute(nn::Compute::F32, || {
        let tape = Tape::inference(store);
        let y = c
            .step(tape.constant(x.clone()), tape.constant(s.clone()))
            .value();
        y.data()
            .iter()
            .zip(r.data())
            .map(|(&a, &b)| a as f64 * b as f64)
            .sum()
    })
}

#[test]
fn parameter_gradients_match_finite_differences_for_every_structure() {
    let (b, h, d) = (3, 4, 5);
    let x = nn::gradcheck::rand_tensor(&[b, h], -1.0, 1.0, 21);
    let s = nn::gradcheck::rand_tensor(&[b, d], -1.0, 1.0, 22);
    let r = nn::gradcheck::rand_tensor(&[b, d], -1.0, 1.0, 23);
    for t in [
        Transition::Diagonal,
        Transition::Full,
        Transition::ShiftDiagonal { reach: 1 },
    ] {
        let (mut store, c) = cell(t, Ls3cBias::Both, h, d);
        let grads = {
            let tape = Tape::new(&store);
            let y = c.step(tape.constant(x.clone()), tape.constant(s.clone()));
            let loss = (y * tape.constant(r.clone())).sum();
            tape.backward(loss).unwrap()
        };
        let eps = 1e-2;
        for id in c.params() {
            let analytic = grads.param(id).unwrap().clone();
            for j in 0..store.get(id).numel() {
                let x0 = store.get(id).data()[j];
                store.get_mut(id).data_mut()[j] = x0 + eps;
                let lp = weighted_step(&store, &c, &x, &s, &r);
                store.get_mut(id).data_mut()[j] = x0 - eps;
                let lm = weighted_step(&store, &c, &x, &s, &r);
                store.get_mut(id).data_mut()[j] = x0;
                let num = ((lp - lm) / (2.0 * eps as f64)) as f32;
                let ana = analytic.data()[j];
                assert!(
                    (ana - num).abs() < 1e-2 + 1e-2 * num.abs(),
                    "{t:?} {} [{j}]: analytic {ana}, numeric {num}",
                    store.name(id)
                );
            }
        }
    }
}
