//! The world model: encoder → RSSM → decoder, reward and discount heads, and its loss
//!
//! `L = β·max(F, mean D(q ‖ p)) − mean ln p(o | s) − mean ln p(r | s) − c·mean ln p(γ·(1−d) | s)`
//!
//! (DreamerV1, with the divergence `D` chosen in `[rssm]`; docs/reference/algorithms.md §2).

use nn::dist::Bernoulli;
use nn::layers::Mlp;
use nn::{ParamStore, Tape, Tensor, Var};
use rand::Rng;
use rssm::{Observed, Rssm, RssmConfig};

use crate::networks::{dense_head, Decoder, Encoder};
use crate::obs::Frame;
use crate::scalar_head::ScalarHead;
use crate::{DreamerConfig, ObsKind};

/// A training batch, time-major: row `t·B + b` is step `t` of sequence `b`.
#[derive(Clone, Debug)]
pub struct Batch {
    /// Sequence length `T`.
    pub length: usize,
    /// Sequences `B`.
    pub batch: usize,
    /// Encoder inputs `[T·B, input len]`.
    pub input: Tensor,
    /// Reconstruction targets `[T·B, target len]`.
    pub target: Tensor,
    /// The action that led to each step `[T, B, 2]`.
    pub actions: Tensor,
    /// Rewards `[T·B, 1]`.
    pub rewards: Tensor,
    /// Discount flags (0 = terminal or absorbing) `[T·B, 1]`.
    pub discounts: Tensor,
    /// Whether a row is an absorbing step past a terminal end (padding of a short crash), `T·B`.
    pub absorbing: Vec<bool>,
    /// The discounted return that followed each row in its episode, in the simulator's units
    /// (`Σ_{j>t} γ^{j−t−1} r_j`; 0 on absorbing rows), `T·B`: what imagination estimates.
    pub returns_to_go: Vec<f32>,
}

impl Batch {
    /// Rows on which imagination may start: not terminal, not absorbing.
    pub fn live_rows(&self) -> Vec<bool> {
        self.discounts.data().iter().map(|&d| d > 0.0).collect()
    }
}

/// The world model's modules.
#[derive(Clone, Debug)]
pub struct WorldModel {
    /// Observation → embedding.
    pub encoder: Encoder,
    /// The recurrent state-space model.
    pub rssm: Rssm,
    /// Feature → reconstruction.
    pub decoder: Decoder,
    /// Feature → reward.
    pub reward: ScalarHead,
    /// Feature → discount logit (when learned).
    pub pcont: Option<Mlp>,
    /// Weight of the discount term.
    pub pcont_scale: f32,
    /// γ, the discount target's scale.
    pub gamma: f32,
}

/// The loss and what the behaviour learner starts from.
pub struct ModelLoss<'t> {
    /// The scalar to minimise.
    pub loss: Var<'t>,
    /// Named terms for the logs: `image` (−ln p(o|s)), `reward`, `pcont`, `div` (the raw mean
    /// divergence before free nats).
    pub terms: Vec<(&'static str, Var<'t>)>,
    /// Posteriors and priors of the batch.
    pub observed: Observed<'t>,
    /// The reward head's mean on every row (`[T·B, 1]`, for the diagnostics).
    pub reward_mean: Var<'t>,
    /// The discount head's logits on every row, when learned.
    pub pcont_logits: Option<Var<'t>>,
}

impl WorldModel {
    /// Registers the world model's parameters under `encoder/`, `rssm/`, `decoder/`, `reward/`,
    /// `pcont/`. `input` and `target` are the observation model's frames.
    pub fn new(
        config: &DreamerConfig,
        input: Frame,
        target: Frame,
        store: &mut ParamStore,
        rng: &mut impl Rng,
    ) -> Self {
        let (m, heads) = (&config.model, &config.heads);
        let symlog = heads.symlog_vectors;
        let encoder = Encoder::new(input, m.cnn_depth, symlog, store, rng);
        let rssm_config = RssmConfig {
            embed: encoder.dim(),
            action: 2,
            ..config.rssm
        };
        let rssm = Rssm::new(&rssm_config, store, "rssm", rng);
        let feature = rssm_config.feature_dim();
        let decoder = match (m.obs, target) {
            (_, Frame::Vector(n)) => {
                Decoder::vector(feature, (&m.lidar_decoder, n), symlog, store, rng)
            }
            (ObsKind::Lidaroccupancy, Frame::Image(side)) => {
                Decoder::image(feature, m.occupancy_depth, 8, side, store, rng)
            }
            (_, Frame::Image(side)) => Decoder::image(feature, m.cnn_depth, 32, side, store, rng),
        };
        let reward = ScalarHead::new(
            "reward",
            (feature, m.units, m.reward_layers),
            heads.reward,
            heads,
            store,
            rng,
        );
        let pcont = m.pcont.then(|| {
            let shape = (feature, m.units, m.pcont_layers, 1);
            dense_head("pcont", shape, (heads, false), store, rng)
        });
        WorldModel {
            encoder,
            rssm,
            decoder,
            reward,
            pcont,
            pcont_scale: m.pcont_scale,
            gamma: config.train.gamma,
        }
    }

    /// Length of the model feature `[stoch sample, deter]`.
    pub fn feature_dim(&self) -> usize {
        self.rssm.config.feature_dim()
    }

    /// The loss on `batch`.
    pub fn loss<'t>(&self, tape: &'t Tape<'t>, batch: &Batch, rng: &mut impl Rng) -> ModelLoss<'t> {
        let (t_len, b) = (batch.length, batch.batch);
        let embed = self.encoder.forward(tape.constant(batch.input.clone()));
        let e = embed.dims()[1];
        let observed = self.rssm.observe(
            embed.reshape([t_len, b, e]),
            tape.constant(batch.actions.clone()),
            None,
            rng,
        );
        let feat = observed.features();
        let image = -self
            .decoder
            .log_prob(self.decoder.forward(feat), &batch.target)
            .mean();
        let reward_out = self.reward.forward(feat);
        let reward_mean = self.reward.mean(reward_out);
        let reward = -self
            .reward
            .log_prob(reward_out, batch.rewards.data())
            .mean();
        let div = self.rssm.divergence_loss(&observed);
        let mut loss = image + reward + div.loss;
        let mut terms = vec![("image", image), ("reward", reward)];
        let mut pcont_logits = None;
        if let Some(head) = &self.pcont {
            // DreamerV1's soft target: the discount γ where the episode goes on, 0 where it ends.
            let target = batch.discounts.map(|d| d * self.gamma);
            let logits = head.forward(feat);
            let pcont = -Bernoulli::new(logits).log_prob(&target).mean();
            loss = loss + pcont * self.pcont_scale;
            terms.push(("pcont", pcont));
            pcont_logits = Some(logits);
        }
        terms.push(("div", div.value));
        ModelLoss {
            loss,
            terms,
            observed,
            reward_mean,
            pcont_logits,
        }
    }

    /// The discount of imagined features: the pcont head's mean, or the constant γ.
    ///
    /// # Shapes
    /// `feature: [N, F]` → `[N, 1]`.
    pub fn discount<'t>(&self, feature: Var<'t>) -> Var<'t> {
        match &self.pcont {
            Some(head) => head.forward(feature).sigmoid(),
            None => {
                let n = feature.dims()[0];
                feature.tape().constant(Tensor::full([n, 1], self.gamma))
            }
        }
    }
}
