//! The networks around the RSSM: encoders, decoders and dense heads (DreamerV1 `models.py`,
//! with racing_dreamer's LiDAR and occupancy decoders).

use nn::layers::{
    Conv2d, Conv2dConfig, ConvTranspose2d, ConvTranspose2dConfig, Init, Linear, LinearConfig, Mlp,
    MlpConfig,
};
use nn::{ParamStore, Tensor, Var};
use rand::Rng;

use crate::obs::Frame;
use crate::HeadsConfig;

/// ε of the heads' layer norms (DreamerV3's).
const NORM_EPS: f32 = 1e-3;

/// `ln √(2π)`, the per-dimension constant of a unit-variance Normal's log-density.
const HALF_LN_2PI: f32 = 0.918_938_5;

/// Observation → embedding.
#[derive(Clone, Debug)]
pub enum Encoder {
    /// The input vector itself (racing_dreamer's `IdentityEncoder` for LiDAR), or its `symlog`
    /// (DreamerV3).
    Identity {
        /// Its length.
        dim: usize,
        /// Whether it is read through `symlog`.
        symlog: bool,
    },
    /// DreamerV1's `ConvEncoder`: four 4×4 stride-2 ReLU convolutions of depth `d, 2d, 4d, 8d`
    /// on a 64 × 64 image, flattened to `2·2·8d = 32d`.
    Conv {
        /// The convolutions.
        layers: Vec<Conv2d>,
        /// Image side.
        side: usize,
        /// Output length.
        dim: usize,
    },
}

impl Encoder {
    /// The encoder for inputs laid out as `frame`; `symlog` applies to vector inputs.
    pub fn new(
        frame: Frame,
        depth: usize,
        symlog: bool,
        store: &mut ParamStore,
        rng: &mut impl Rng,
    ) -> Self {
        match frame {
            Frame::Vector(dim) => Encoder::Identity { dim, symlog },
            Frame::Image(side) => {
                let ch = [1, depth, 2 * depth, 4 * depth, 8 * depth];
                let layers = (0..4)
                    .map(|i| {
                        Conv2dConfig::new(ch[i], ch[i + 1], 4)
                            .with_stride(2)
                            .with_relu()
                            .init(store, &format!("encoder/conv{i}"), rng)
                    })
                    .collect();
                // 64 → 31 → 14 → 6 → 2 with kernel 4, stride 2, no padding.
                let out = (0..4).fold(side, |s, _| (s - 4) / 2 + 1);
                Encoder::Conv {
                    layers,
                    side,
                    dim: out * out * 8 * depth,
                }
            }
        }
    }

    /// Embedding length.
    pub fn dim(&self) -> usize {
        match self {
            Encoder::Identity { dim, .. } | Encoder::Conv { dim, .. } => *dim,
        }
    }

    /// # Shapes
    /// `x: [N, frame len]` → `[N, dim]`.
    pub fn forward<'t>(&self, x: Var<'t>) -> Var<'t> {
        match self {
            Encoder::Identity { symlog: false, .. } => x,
            Encoder::Identity { symlog: true, .. } => x.symlog(),
            Encoder::Conv { layers, side, dim } => {
                let n = x.dims()[0];
                let img = x.reshape([n, *side, *side, 1]);
                layers
                    .iter()
                    .fold(img, |h, c| c.forward(h))
                    .reshape([n, *dim])
            }
        }
    }
}

/// Feature → reconstruction.
#[derive(Clone, Debug)]
pub enum Decoder {
    /// The mean of a unit-variance Normal over a vector (racing_dreamer's LiDAR decoder widths:
    /// a linear layer, ReLU layers, then the output), or DreamerV3's prediction of `symlog(x)`
    /// scored by squared error.
    Vector {
        /// The layers; the first is linear, the middle ReLU.
        layers: Vec<Linear>,
        /// Whether it predicts `symlog(x)` (`ln p = −Σ (out − symlog x)²`, DreamerV3's
        /// `symlog_mse`).
        symlog: bool,
    },
    /// Bernoulli logits of a 64 × 64 image: dense to `mult·d`, then transposed convolutions
    /// `4d (k5), 2d (k5), d (k6), 1 (k6)`, all stride 2 (1 → 5 → 13 → 30 → 64).
    Image {
        /// Feature → `mult·d`.
        dense: Linear,
        /// The transposed convolutions (ReLU but the last).
        layers: Vec<ConvTranspose2d>,
        /// Image side.
        side: usize,
    },
}

impl Decoder {
    /// A vector decoder `feature → hidden… → dim`, of `symlog(x)` when `symlog`.
    pub fn vector(
        feature: usize,
        (hidden, dim): (&[usize], usize),
        symlog: bool,
        store: &mut ParamStore,
        rng: &mut impl Rng,
    ) -> Self {
        let mut widths = vec![feature];
        widths.extend(hidden);
        widths.push(dim);
        let layers = widths
            .windows(2)
            .enumerate()
            .map(|(i, w)| LinearConfig::new(w[0], w[1]).init(store, &format!("decoder/{i}"), rng))
            .collect();
        Decoder::Vector { layers, symlog }
    }

    /// An image decoder of depth `d` whose dense layer has `mult·d` outputs (DreamerV1: 32;
    /// racing_dreamer's occupancy decoder: 8).
    pub fn image(
        feature: usize,
        depth: usize,
        mult: usize,
        side: usize,
        store: &mut ParamStore,
        rng: &mut impl Rng,
    ) -> Self {
        let dense = LinearConfig::new(feature, mult * depth).init(store, "decoder/dense", rng);
        let ch = [mult * depth, 4 * depth, 2 * depth, depth, 1];
        let kernels = [5, 5, 6, 6];
        let layers = (0..4)
            .map(|i| {
                let c = ConvTranspose2dConfig::new(ch[i], ch[i + 1], kernels[i]).with_stride(2);
                ConvTranspose2dConfig { relu: i < 3, ..c }.init(
                    store,
                    &format!("decoder/deconv{i}"),
                    rng,
                )
            })
            .collect();
        Decoder::Image {
            dense,
            layers,
            side,
        }
    }

    /// The decoder's output: Normal means or Bernoulli logits.
    ///
    /// # Shapes
    /// `feature: [N, F]` → `[N, frame len]`.
    pub fn forward<'t>(&self, feature: Var<'t>) -> Var<'t> {
        match self {
            Decoder::Vector { layers, .. } => {
                let n = layers.len();
                layers.iter().enumerate().fold(feature, |h, (i, l)| {
                    let y = l.forward(h);
                    if i > 0 && i + 1 < n {
                        y.relu()
                    } else {
                        y
                    }
                })
            }
            Decoder::Image {
                dense,
                layers,
                side,
            } => {
                let n = feature.dims()[0];
                let c = dense.d_output;
                let img = dense.forward(feature).reshape([n, 1, 1, c]);
                layers
                    .iter()
                    .fold(img, |h, l| l.forward(h))
                    .reshape([n, side * side])
            }
        }
    }

    /// `ln p(target | output)` per row, summed over the frame.
    ///
    /// # Shapes
    /// `output: [N, L]`, `target: [N, L]` → `[N]`.
    pub fn log_prob<'t>(&self, output: Var<'t>, target: &Tensor) -> Var<'t> {
        let x = || output.tape().constant(target.clone());
        match self {
            Decoder::Vector { symlog: false, .. } => unit_normal_log_prob(output, x()),
            Decoder::Vector { symlog: true, .. } => -(output - x().symlog()).square().sum_axis(1),
            // Σ x·l − softplus(l): the Bernoulli log-likelihood, also for soft targets in
            // [0, 1], as one op (the frame is the update's largest tensor).
            Decoder::Image { .. } => output.bernoulli_row_log_prob(target),
        }
    }
}

/// `Σ_d ln N(x_d; μ_d, 1)` per row.
pub fn unit_normal_log_prob<'t>(mean: Var<'t>, x: Var<'t>) -> Var<'t> {
    let d = mean.dims()[1] as f32;
    ((x - mean).square() * -0.5).sum_axis(1) - HALF_LN_2PI * d
}

/// A dense head `F → layers × units → out` (reward, discount, value, actor) with `style`'s
/// activation and norms (DreamerV1: ELU, none), its output layer zeroed when `zero_output`.
pub fn dense_head(
    name: &str,
    (feature, units, layers, out): (usize, usize, usize, usize),
    (style, zero_output): (&HeadsConfig, bool),
    store: &mut ParamStore,
    rng: &mut impl Rng,
) -> Mlp {
    let mut config = MlpConfig::new(feature, out)
        .hidden(&vec![units; layers])
        .activation(style.act.activation());
    if style.layer_norm {
        config = config.layer_norm(NORM_EPS);
    }
    if zero_output {
        config.output_init = Some(Init::Zeros);
    }
    config.init(store, name, rng)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn occupancy_decoder_has_racing_dreamers_83737_parameters() {
        let mut store = ParamStore::new();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
        Decoder::image(230, 8, 8, 64, &mut store, &mut rng);
        assert_eq!(store.numel(), 83_737);
    }

    #[test]
    fn lidar_decoder_and_heads_match_the_reference_counts() {
        // docs/reference/algorithms.md §1.6, with a unit-variance decoder (1080 outputs instead
        // of 2·1080).
        let mut store = ParamStore::new();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
        Decoder::vector(230, (&[256, 512], 1080), false, &mut store, &mut rng);
        assert_eq!(store.numel(), 1_298_800 - 512 * 1080 - 1080);
        let mut store = ParamStore::new();
        let v1 = (&HeadsConfig::default(), false);
        dense_head("reward", (230, 400, 2, 1), v1, &mut store, &mut rng);
        assert_eq!(store.numel(), 253_201);
        let mut store = ParamStore::new();
        dense_head("actor", (230, 400, 4, 4), v1, &mut store, &mut rng);
        assert_eq!(store.numel(), 575_204);
    }

    #[test]
    fn conv_stacks_map_64_px_to_32d_and_back() {
        let mut store = ParamStore::new();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
        let enc = Encoder::new(Frame::Image(64), 4, false, &mut store, &mut rng);
        assert_eq!(enc.dim(), 128);
        let dec = Decoder::image(10, 4, 32, 64, &mut store, &mut rng);
        let tape = nn::Tape::new(&store);
        let x = tape.constant(Tensor::full([3, 64 * 64], 0.5));
        assert_eq!(enc.forward(x).dims(), vec![3, 128]);
        let y = dec.forward(tape.constant(Tensor::zeros([3, 10])));
        assert_eq!(y.dims(), vec![3, 4096]);
        // Zero features give a constant-per-pixel output; log p is finite and ≤ 0.
        let lp = dec.log_prob(y, &Tensor::full([3, 4096], 0.25)).value();
        assert!(lp.data().iter().all(|v| v.is_finite() && *v <= 0.0));
    }
}
