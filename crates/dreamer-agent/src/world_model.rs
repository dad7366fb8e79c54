//! The world model: encoder → RSSM → decoder, reward and discount heads, and its loss
//!
//! `L = β·max(F, mean D(q ‖ p)) − mean ln p(o | s) − mean ln p(r | s) − c·mean ln p(γ·(1−d) | s)`
//!
//! (DreamerV1, with the divergence `D` chosen in `[rssm]`; docs/reference/algorithms.md §2).
//!
//! Its named terms ([`Terms`]), summed in this order, each times its scale:
//!
//! | term | what | scale |
//! |---|---|---|
//! | `image` | `−mean ln p(o \| s)` | 1 |
//! | `reward` | `−mean ln p(r \| s)` | 1 |
//! | `div` | the divergence after free nats, `max(F, mean D)`; balanced, `α·dyn + (1−α)·rep` | `rssm.kl_scale` `β` |
//! | `cont` | `−mean ln p(γ·(1−d) \| s)`, where the discount is learned | `model.pcont_scale` `c` |
//!
//! A balanced divergence's `dyn` and `rep` (DreamerV3's names) are logged beside them but weighed
//! inside `div` by `α` and `1 − α` (`rssm.kl_balance`), then by `β`: DreamerV3's `dyn = 0.5`,
//! `rep = 0.1` is `β = 0.6`, `α = 5/6`. Flattening them into one sum `0.5·dyn + 0.1·rep` would
//! round differently from the `(α·dyn + (1−α)·rep)·β` every run so far was trained with.

use nn::dist::Bernoulli;
use nn::layers::Mlp;
use nn::{ParamStore, Tape, Tensor, Var};
use rand::Rng;
use rssm::{Observed, Rssm, RssmConfig};

use crate::losses::{ScaleKeysError, Scales, Terms};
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
    /// The scale of each term of the loss (the module's docs): from `rssm.kl_scale` and
    /// `model.pcont_scale`; the likelihoods of image and reward weigh 1, as in DreamerV1–V3.
    pub scales: Scales,
    /// γ, the discount target's scale.
    pub gamma: f32,
}

/// The loss and what the behaviour learner starts from.
pub struct ModelLoss<'t> {
    /// The scalar to minimise: `terms` weighed by [`WorldModel::scales`].
    pub loss: Var<'t>,
    /// The named terms: `image`, `reward`, `div`, `cont` (the module's docs).
    pub terms: Terms<'t>,
    /// The divergence's own terms (`dyn` and `rep` where balanced) and its raw mean `value`
    /// before free nats (for the logs).
    pub divergence: divergence::DivLoss<'t>,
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
        let mut scales = Scales::from([
            ("image", 1.0),
            ("reward", 1.0),
            ("div", config.rssm.kl_scale),
        ]);
        if pcont.is_some() {
            scales.insert("cont", m.pcont_scale);
        }
        WorldModel {
            encoder,
            rssm,
            decoder,
            reward,
            pcont,
            scales,
            gamma: config.train.gamma,
        }
    }

    /// Length of the model feature `[stoch sample, deter]`.
    pub fn feature_dim(&self) -> usize {
        self.rssm.config.feature_dim()
    }

    /// The loss on `batch`.
    ///
    /// # Errors
    /// [`ScaleKeysError`] when the terms and [`WorldModel::scales`] differ (a model edited
    /// without its scales).
    pub fn loss<'t>(
        &self,
        tape: &'t Tape<'t>,
        batch: &Batch,
        rng: &mut impl Rng,
    ) -> Result<ModelLoss<'t>, ScaleKeysError> {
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
        let divergence = self.rssm.divergence_loss(&observed);
        let mut terms = Terms::new("world model");
        terms.push("image", image);
        terms.push("reward", reward);
        // Unscaled: `div`'s scale is the divergence's β, applied once, by `total` below.
        terms.push("div", divergence.unscaled);
        let mut pcont_logits = None;
        if let Some(head) = &self.pcont {
            // DreamerV1's soft target: the discount γ where the episode goes on, 0 where it ends.
            let target = batch.discounts.map(|d| d * self.gamma);
            let logits = head.forward(feat);
            terms.push("cont", -Bernoulli::new(logits).log_prob(&target).mean());
            pcont_logits = Some(logits);
        }
        Ok(ModelLoss {
            loss: terms.total(&self.scales)?,
            terms,
            divergence,
            observed,
            reward_mean,
            pcont_logits,
        })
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
