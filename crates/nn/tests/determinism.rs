//! Same inputs and the same thread count give bit-identical forward values, gradients and Adam
//! updates, on sizes large enough for the parallel GEMM, im2col and elementwise paths, and with a
//! recurrent loop whose shared weights collect outer-product gradients over its steps.

use nn::layers::{Conv2dConfig, ConvTranspose2dConfig, GruCellConfig, LinearConfig};
use nn::optim::{Adam, AdamConfig};
use nn::{ParamStore, Tape, Tensor};
use rand::SeedableRng;

fn run() -> (Vec<f32>, Vec<Vec<f32>>) {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
    let mut store = ParamStore::new();
    let conv = Conv2dConfig::new(3, 16, 4)
        .with_stride(2)
        .init(&mut store, "conv", &mut rng);
    let lin = LinearConfig::new(16 * 15 * 15, 64).init(&mut store, "lin", &mut rng);
    let deconv = ConvTranspose2dConfig::new(64, 8, 5)
        .with_stride(2)
        .init(&mut store, "deconv", &mut rng);
    let gru = GruCellConfig::new(64, 200).init(&mut store, "gru", &mut rng);
    let head = LinearConfig::new(200, 64).init(&mut store, "head", &mut rng);
    let x = Tensor::uniform([24, 32, 32, 3], -1.0, 1.0, &mut rng);
    let seq = Tensor::uniform([16, 64], -1.0, 1.0, &mut rng);
    let tape = Tape::new(&store);
    let h = conv
        .forward(tape.constant(x))
        .elu()
        .reshape([24, 16 * 15 * 15]);
    let z = lin.forward(h).tanh().reshape([24, 1, 1, 64]);
    let y = deconv.forward(z);
    // Eight steps of a GRU on 16 rows, its input fed back through a shared head.
    let mut state = tape.constant(Tensor::zeros([16, 200]));
    let mut input = tape.constant(seq);
    let mut rec = Vec::new();
    for _ in 0..8 {
        state = gru.forward(input, state);
        input = head.forward(state).tanh();
        rec.push(input.square().mean());
    }
    let rec_loss = rec.into_iter().reduce(|a, b| a + b).unwrap();
    let loss = y.square().mean() + h.sigmoid().mean() + rec_loss;
    let value = y.value().data().to_vec();
    let grads = tape.backward(loss).unwrap();
    drop(tape);
    let mut out: Vec<Vec<f32>> = store
        .ids()
        .iter()
        .map(|&id| grads.param(id).unwrap().data().to_vec())
        .collect();
    let mut adam = Adam::new(store.ids(), AdamConfig::default());
    let mut updated = store.clone();
    adam.step(&mut updated, &grads);
    out.extend(
        updated
            .ids()
            .iter()
            .map(|&id| updated.get(id).data().to_vec()),
    );
    (value, out)
}

#[test]
fn repeated_runs_are_bit_identical_for_each_thread_count() {
    for threads in [1, 2] {
        nn::threads::set_threads(threads);
        let (y1, g1) = run();
        let (y2, g2) = run();
        assert!(
            y1.iter().zip(&y2).all(|(a, b)| a.to_bits() == b.to_bits()),
            "forward differs with {threads} threads"
        );
        for (a, b) in g1.iter().zip(&g2) {
            assert!(
                a.iter().zip(b).all(|(p, q)| p.to_bits() == q.to_bits()),
                "gradients differ with {threads} threads"
            );
        }
    }
}
