//! The agent: parameters and the three optimisers; the batch it learns from ([`batch`]), one
//! training step ([`update`]) and acting in the world ([`acting`]).

mod acting;
mod batch;
mod update;

pub use acting::{best_of_samples, explore};

use std::collections::BTreeMap;
use std::sync::Arc;

use eval::ActMode;
use nn::optim::{Adam, AdamConfig};
use nn::{ParamId, ParamStore, Tensor};
use racing_sim::{Action, Track};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use crate::behavior::Behavior;
use crate::obs::ObsCodec;
use crate::world_model::WorldModel;
use crate::{AgentError, DreamerConfig, EvalAction};

/// A Dreamer agent.
pub struct Agent {
    /// Its settings.
    pub config: DreamerConfig,
    /// Every parameter.
    pub store: ParamStore,
    /// Encoder, RSSM, decoder, reward and discount heads.
    pub world_model: WorldModel,
    /// Actor and value.
    pub behavior: Behavior,
    /// The world model's Adam.
    pub model_opt: Adam,
    /// The actor's Adam.
    pub actor_opt: Adam,
    /// The value's Adam.
    pub value_opt: Adam,
    /// Time every op of the next training steps (see [`Agent::profile`]).
    pub profiling: bool,
    profile: BTreeMap<&'static str, nn::OpTime>,
    codec: ObsCodec,
    ids: [Vec<ParamId>; 3],
    acting: Acting,
}

/// The recurrent state carried between `act` calls.
struct Acting {
    latent: Option<(Tensor, Tensor)>,
    prev_action: Action,
    mode: ActMode,
    eval_action: EvalAction,
    rng: ChaCha8Rng,
    input: Vec<f32>,
}

impl Agent {
    /// A freshly initialised agent for `track`, its weights drawn from `seed`. Sets `nn`'s
    /// process-wide compute mode from `train.compute`.
    ///
    /// # Errors
    /// [`AgentError::Config`] or [`AgentError::Obs`] for an unusable config.
    pub fn new(config: &DreamerConfig, track: Arc<Track>, seed: u64) -> Result<Self, AgentError> {
        config.validate()?;
        // The products' arithmetic is process-wide in nn; the agent's config decides it.
        nn::set_compute(config.train.compute.resolve());
        let codec = ObsCodec::new(
            config.model.obs,
            &config.env,
            track,
            config.model.image_size,
        )?;
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut store = ParamStore::new();
        let world_model = WorldModel::new(
            config,
            codec.input_frame(),
            codec.target_frame(),
            &mut store,
            &mut rng,
        );
        let model_ids = store.ids();
        let behavior = Behavior::new(config, world_model.feature_dim(), &mut store, &mut rng);
        let actor_ids = store.ids_with_prefix("actor/");
        let value_ids = store.ids_with_prefix("value/");
        let t = &config.train;
        let adam = |ids: &[ParamId], lr: f32, eps: f32| {
            Adam::new(
                ids.to_vec(),
                AdamConfig {
                    lr,
                    eps,
                    ..AdamConfig::default()
                },
            )
        };
        let acting = Acting {
            latent: None,
            prev_action: [0.0; 2],
            mode: ActMode::Sample,
            eval_action: config.schedule.eval_actions[0],
            rng: ChaCha8Rng::seed_from_u64(seed ^ 0x5eed_0ac7),
            input: vec![0.0; codec.input_frame().len()],
        };
        Ok(Agent {
            model_opt: adam(
                &model_ids,
                t.model_lr,
                t.model_adam_eps.unwrap_or(t.adam_eps),
            ),
            actor_opt: adam(&actor_ids, t.actor_lr, t.adam_eps),
            value_opt: adam(&value_ids, t.value_lr, t.adam_eps),
            config: config.clone(),
            store,
            world_model,
            behavior,
            codec,
            ids: [model_ids, actor_ids, value_ids],
            acting,
            profiling: false,
            profile: BTreeMap::new(),
        })
    }

    /// Per-op times summed over the training steps run with [`Agent::profiling`] on.
    pub fn profile(&self) -> &BTreeMap<&'static str, nn::OpTime> {
        &self.profile
    }

    /// The observation codec.
    pub fn codec(&self) -> &ObsCodec {
        &self.codec
    }

    /// Parameter counts: `(world model, actor, value)`.
    pub fn param_counts(&self) -> [usize; 3] {
        self.ids
            .clone()
            .map(|ids| ids.iter().map(|&id| self.store.get(id).numel()).sum())
    }

    /// How [`ActMode::Mode`] acts (evaluation): see [`EvalAction`].
    pub fn set_eval_action(&mut self, action: EvalAction) {
        self.acting.eval_action = action;
    }

    /// The acting generator's position (for checkpoints).
    pub fn acting_rng(&self) -> &ChaCha8Rng {
        &self.acting.rng
    }

    /// Restores the acting generator.
    pub fn set_acting_rng(&mut self, rng: ChaCha8Rng) {
        self.acting.rng = rng;
    }
}
