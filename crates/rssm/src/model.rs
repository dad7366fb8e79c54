//! The RSSM's layers and its two one-step transitions, `img_step` (prior) and `obs_step`
//! (posterior), as DreamerV1's `RSSM.img_step` / `RSSM.obs_step`.

use divergence::DivLoss;
use ls3c::{AnyCell, Ls3cConfig, RecurrentCell};
use nn::dist::Normal;
use nn::layers::{Linear, LinearConfig};
use nn::{concat, ParamId, ParamStore, Tape, Tensor, Var};
use rand::{Rng, SeedableRng};

use crate::RssmConfig;

/// The distribution of the stochastic latent.
#[derive(Clone, Copy)]
#[non_exhaustive]
pub enum Latent<'t> {
    /// A diagonal Gaussian `[B, S]`.
    Gaussian(Normal<'t>),
}

impl<'t> Latent<'t> {
    /// The Gaussian, which every latent is for now.
    pub fn gaussian(&self) -> &Normal<'t> {
        match self {
            Latent::Gaussian(n) => n,
        }
    }
}

/// One RSSM state: DreamerV1's `{mean, std, stoch, deter}`.
#[derive(Clone, Copy)]
pub struct State<'t> {
    /// The cell state `[B, D]`.
    pub deter: Var<'t>,
    /// A sample of the latent `[B, S]`.
    pub stoch: Var<'t>,
    /// The distribution `stoch` was drawn from.
    pub dist: Latent<'t>,
}

impl<'t> State<'t> {
    /// The model feature `[stoch, deter]` `[B, S + D]` read by decoder, reward, actor and value.
    pub fn feature(&self) -> Var<'t> {
        concat(&[self.stoch, self.deter])
    }
}

/// DreamerV1's RSSM with a configurable cell and divergence.
#[derive(Clone, Debug)]
pub struct Rssm {
    /// The settings it was built with.
    pub config: RssmConfig,
    /// `[stoch, action]` → hidden, ELU.
    pub img1: Linear,
    /// The recurrent cell, hidden → deter.
    pub cell: AnyCell,
    /// deter → hidden, ELU.
    pub img2: Linear,
    /// hidden → prior `(μ, σ̂)`, `2S`.
    pub img3: Linear,
    /// `[deter, embed]` → hidden, ELU.
    pub obs1: Linear,
    /// hidden → posterior `(μ, σ̂)`, `2S`.
    pub obs2: Linear,
}

impl Rssm {
    /// Registers the layers under `{name}/img1`, `{name}/cell`, ... (Glorot-uniform weights and
    /// zero biases, Keras' defaults).
    ///
    /// # Panics
    /// If a name is already in the store.
    pub fn new(
        config: &RssmConfig,
        store: &mut ParamStore,
        name: &str,
        rng: &mut impl Rng,
    ) -> Self {
        let c = config;
        let ls3c = Ls3cConfig {
            transition: c.ls3c_transition,
            bias: c.ls3c_bias,
            ..Ls3cConfig::new(c.hidden, c.deter)
        };
        // Registration order follows the data flow: img1, cell, img2, img3, obs1, obs2.
        let img1 = dense(store, name, "img1", c.stoch + c.action, c.hidden, rng);
        let cell_name = format!("{name}/cell");
        let cell = AnyCell::init(
            c.cell,
            Some(ls3c),
            c.hidden,
            c.deter,
            store,
            &cell_name,
            rng,
        );
        Rssm {
            config: *config,
            img1,
            cell,
            img2: dense(store, name, "img2", c.deter, c.hidden, rng),
            img3: dense(store, name, "img3", c.hidden, 2 * c.stoch, rng),
            obs1: dense(store, name, "obs1", c.deter + c.embed, c.hidden, rng),
            obs2: dense(store, name, "obs2", c.hidden, 2 * c.stoch, rng),
        }
    }

    /// The all-zero state of DreamerV1's `initial(batch)`, with a unit Gaussian as its latent.
    pub fn initial<'t>(&self, tape: &'t Tape<'t>, batch: usize) -> State<'t> {
        let (s, d) = (self.config.stoch, self.config.deter);
        let zeros = tape.constant(Tensor::zeros([batch, s]));
        State {
            deter: tape.constant(Tensor::zeros([batch, d])),
            stoch: zeros,
            dist: Latent::Gaussian(Normal::new(zeros, tape.constant(Tensor::ones([batch, s])))),
        }
    }

    /// `(μ, softplus(σ̂) + min_std)` from a `[B, 2S]` head output, sampled with `noise`.
    fn latent<'t>(&self, head: Var<'t>, deter: Var<'t>, noise: &Tensor) -> State<'t> {
        let s = self.config.stoch;
        let mean = head.slice_last(0, s);
        let std = head.slice_last(s, s).softplus() + self.config.min_std;
        let dist = Normal::new(mean, std);
        State {
            deter,
            stoch: dist.rsample(noise),
            dist: Latent::Gaussian(dist),
        }
    }

    /// One cell step on `img1([stoch, action])`.
    pub(crate) fn deter_step<'t>(&self, prev: &State<'t>, action: Var<'t>) -> Var<'t> {
        let x = self.img1.forward(concat(&[prev.stoch, action])).elu();
        if self.config.fused {
            self.cell.step(x, prev.deter)
        } else {
            self.cell.step_composed(x, prev.deter)
        }
    }

    /// The prior head on a new deter.
    pub(crate) fn prior_from<'t>(&self, deter: Var<'t>, noise: &Tensor) -> State<'t> {
        let head = self.img3.forward(self.img2.forward(deter).elu());
        self.latent(head, deter, noise)
    }

    /// The posterior head on `obs1`'s pre-activation (`[deter, embed]·Wᵀ + b`).
    pub(crate) fn posterior_from<'t>(
        &self,
        obs1_pre: Var<'t>,
        deter: Var<'t>,
        noise: &Tensor,
    ) -> State<'t> {
        let head = self.obs2.forward(obs1_pre.elu());
        self.latent(head, deter, noise)
    }

    /// The prior `p(s_t | s_{t−1}, a_{t−1})`: DreamerV1's `img_step`. `noise` `[B, S]` is the
    /// standard-normal draw of the sample.
    pub fn img_step<'t>(&self, prev: &State<'t>, action: Var<'t>, noise: &Tensor) -> State<'t> {
        let deter = self.deter_step(prev, action);
        self.prior_from(deter, noise)
    }

    /// The posterior `q(s_t | s_{t−1}, a_{t−1}, o_t)` and the prior it refines: DreamerV1's
    /// `obs_step`. Returns `(posterior, prior)`.
    pub fn obs_step<'t>(
        &self,
        prev: &State<'t>,
        action: Var<'t>,
        embed: Var<'t>,
        rng: &mut impl Rng,
    ) -> (State<'t>, State<'t>) {
        let b = action.dims()[0];
        let s = self.config.stoch;
        let prior = self.img_step(prev, action, &Tensor::randn([b, s], 1.0, rng));
        let pre = self.obs1.forward(concat(&[prior.deter, embed]));
        let post = self.posterior_from(pre, prior.deter, &Tensor::randn([b, s], 1.0, rng));
        (post, prior)
    }

    /// The divergence term between posterior and prior distributions (stacked `[N, S]`).
    pub fn divergence<'t>(&self, post: &Normal<'t>, prior: &Normal<'t>) -> DivLoss<'t> {
        self.config.divergence_config().loss(post, prior)
    }

    /// The parameter count of each module, in order img1, cell, img2, img3, obs1, obs2.
    pub fn param_counts(&self, store: &ParamStore) -> Vec<(&'static str, usize)> {
        let lin = |l: &Linear| {
            let ids: Vec<ParamId> = std::iter::once(l.weight).chain(l.bias).collect();
            ids.iter().map(|&id| store.get(id).numel()).sum::<usize>()
        };
        vec![
            ("img1", lin(&self.img1)),
            ("cell", self.cell.n_params(store)),
            ("img2", lin(&self.img2)),
            ("img3", lin(&self.img3)),
            ("obs1", lin(&self.obs1)),
            ("obs2", lin(&self.obs2)),
        ]
    }
}

/// A Keras-default dense layer `{name}/{layer}` (Glorot-uniform weight, zero bias).
fn dense(
    store: &mut ParamStore,
    name: &str,
    layer: &str,
    d_in: usize,
    d_out: usize,
    rng: &mut impl Rng,
) -> Linear {
    LinearConfig::new(d_in, d_out).init(store, &format!("{name}/{layer}"), rng)
}

/// The per-module parameter counts of the RSSM that `config` describes (built on a scratch store).
pub fn param_table(config: &RssmConfig) -> Vec<(&'static str, usize)> {
    let mut store = ParamStore::new();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
    Rssm::new(config, &mut store, "rssm", &mut rng).param_counts(&store)
}
