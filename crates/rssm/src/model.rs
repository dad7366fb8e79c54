//! The RSSM's layers and its two one-step transitions, `img_step` (prior) and `obs_step`
//! (posterior), as DreamerV1's `RSSM.img_step` / `RSSM.obs_step`.

use divergence::DivLoss;
use ls3c::{AnyCell, Ls3cConfig, RecurrentCell};
use nn::dist::{Categorical, Normal};
use nn::layers::{LayerNorm, LayerNormConfig, Linear, LinearConfig};
use nn::{concat, concat_rows, ParamId, ParamStore, Tape, Tensor, Var};
use rand::{Rng, SeedableRng};

use crate::{LatentKind, RssmConfig};

/// ε of the hidden layers' norms (DreamerV3's).
const NORM_EPS: f32 = 1e-3;

/// The distribution of the stochastic latent.
#[derive(Clone, Copy)]
#[non_exhaustive]
pub enum Latent<'t> {
    /// A diagonal Gaussian `[B, S]`.
    Gaussian(Normal<'t>),
    /// `S` categoricals of `classes` classes: their logits `[B, S·classes]`, variable-major
    /// (after unimix, so `softmax` of each `classes`-wide block is the distribution sampled).
    Categorical {
        /// The logits `[B, S·classes]`.
        logits: Var<'t>,
        /// Classes per variable.
        classes: usize,
    },
}

impl<'t> Latent<'t> {
    /// The Gaussian, if the latent is one.
    pub fn gaussian(&self) -> Option<&Normal<'t>> {
        match self {
            Latent::Gaussian(n) => Some(n),
            Latent::Categorical { .. } => None,
        }
    }

    /// The same latent with `f` applied to each of its `[B, ..]` parameter tensors (a row
    /// selection or a stop-gradient, say).
    pub fn map(&self, f: impl Fn(Var<'t>) -> Var<'t>) -> Latent<'t> {
        match *self {
            Latent::Gaussian(n) => Latent::Gaussian(Normal::new(f(n.mean), f(n.std))),
            Latent::Categorical { logits, classes } => Latent::Categorical {
                logits: f(logits),
                classes,
            },
        }
    }

    /// The latents of `parts` (one family) stacked along the rows.
    ///
    /// # Panics
    /// If `parts` is empty or mixes families.
    pub fn stack(parts: &[Latent<'t>]) -> Latent<'t> {
        let rows = |f: &dyn Fn(&Latent<'t>) -> Var<'t>| {
            concat_rows(&parts.iter().map(f).collect::<Vec<_>>())
        };
        match parts[0] {
            Latent::Gaussian(_) => {
                let g = |l: &Latent<'t>| *l.gaussian().expect("one latent family");
                Latent::Gaussian(Normal::new(rows(&|l| g(l).mean), rows(&|l| g(l).std)))
            }
            Latent::Categorical { classes, .. } => Latent::Categorical {
                logits: rows(&|l| match l {
                    Latent::Categorical { logits, .. } => *logits,
                    Latent::Gaussian(_) => panic!("Latent::stack: mixed latent families"),
                }),
                classes,
            },
        }
    }

    /// The most likely sample `[B, stoch dim]`: the Gaussian mean, or each variable's most likely
    /// class one-hot (a constant).
    pub fn mode(&self) -> Var<'t> {
        match *self {
            Latent::Gaussian(n) => n.mean,
            Latent::Categorical { logits, classes } => {
                let d = logits.dims();
                let (b, sk) = (d[0], d[1]);
                let per_var = logits.detach().reshape([b, sk / classes, classes]);
                let one_hot = Categorical::new(per_var).mode();
                logits.tape().constant(one_hot.reshape([b, sk]))
            }
        }
    }

    /// The categorical logits as `[B, S, classes]`, if the latent is categorical.
    pub fn categorical_logits(&self) -> Option<Var<'t>> {
        match *self {
            Latent::Categorical { logits, classes } => {
                let d = logits.dims();
                Some(logits.reshape([d[0], d[1] / classes, classes]))
            }
            Latent::Gaussian(_) => None,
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
    /// The norms after `img1`, `img2` and `obs1`, with `rssm.layer_norm`.
    pub norms: Option<[LayerNorm; 3]>,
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
        // Registration order follows the data flow: img1, cell, img2, img3, obs1, obs2 (and the
        // norms last, so that a model without them registers what it always did).
        let bias = !c.layer_norm;
        let img1 = dense(
            store,
            name,
            "img1",
            (c.stoch_dim() + c.action, c.hidden, bias),
            rng,
        );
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
        let img2 = dense(store, name, "img2", (c.deter, c.hidden, bias), rng);
        let img3 = dense(
            store,
            name,
            "img3",
            (c.hidden, Self::head_dim(c), true),
            rng,
        );
        let obs1 = dense(
            store,
            name,
            "obs1",
            (c.deter + c.embed, c.hidden, bias),
            rng,
        );
        let obs2 = dense(
            store,
            name,
            "obs2",
            (c.hidden, Self::head_dim(c), true),
            rng,
        );
        let norms = c.layer_norm.then(|| {
            ["img1", "img2", "obs1"].map(|layer| {
                let config = LayerNormConfig {
                    eps: NORM_EPS,
                    ..LayerNormConfig::new(c.hidden)
                };
                config.init(store, &format!("{name}/{layer}_norm"))
            })
        });
        Rssm {
            config: *config,
            img1,
            cell,
            img2,
            img3,
            obs1,
            obs2,
            norms,
        }
    }

    /// The all-zero state of DreamerV1's `initial(batch)`, with a unit Gaussian (or uniform
    /// categoricals) as its latent.
    pub fn initial<'t>(&self, tape: &'t Tape<'t>, batch: usize) -> State<'t> {
        let d = self.config.deter;
        self.state_from(
            tape,
            Tensor::zeros([batch, d]),
            Tensor::zeros([batch, self.config.stoch_dim()]),
        )
    }

    /// A state from stored values `deter` `[B, D]` and `stoch` `[B, stoch dim]` (an agent's
    /// filtering state between steps), as constants. Its distribution is a placeholder (a unit
    /// Gaussian or uniform categoricals): the next step reads only `deter` and `stoch`.
    pub fn state_from<'t>(&self, tape: &'t Tape<'t>, deter: Tensor, stoch: Tensor) -> State<'t> {
        let b = deter.dims()[0];
        let dist = match self.config.latent {
            LatentKind::Gaussian => {
                let s = self.config.stoch;
                Latent::Gaussian(Normal::new(
                    tape.constant(Tensor::zeros([b, s])),
                    tape.constant(Tensor::ones([b, s])),
                ))
            }
            LatentKind::Categorical => Latent::Categorical {
                logits: tape.constant(Tensor::zeros([b, self.config.stoch_dim()])),
                classes: self.config.classes,
            },
        };
        State {
            deter: tape.constant(deter),
            stoch: tape.constant(stoch),
            dist,
        }
    }

    /// The random draw behind one latent sample of `batch` rows: standard-normal `[B, S]`
    /// (Gaussian), or one uniform in `[0, 1)` per variable `[B, S]` (categorical, inverse CDF).
    pub fn noise(&self, batch: usize, rng: &mut impl Rng) -> Tensor {
        let s = self.config.stoch;
        match self.config.latent {
            LatentKind::Gaussian => Tensor::randn([batch, s], 1.0, rng),
            LatentKind::Categorical => Tensor::uniform([batch, s], 0.0, 1.0, rng),
        }
    }

    /// The latent of a head output, sampled with `noise` ([`Rssm::noise`]):
    /// Gaussian `(μ, softplus(σ̂) + min_std)` from `[B, 2S]`, or categorical logits `[B, S·K]`
    /// mixed with `unimix` of the uniform, `ℓ' = ln((1 − u)·softmax(ℓ) + u/K)`, sampled one-hot
    /// with the straight-through gradient of the probabilities.
    fn latent<'t>(&self, head: Var<'t>, deter: Var<'t>, noise: &Tensor) -> State<'t> {
        let c = &self.config;
        let s = c.stoch;
        match c.latent {
            LatentKind::Gaussian => {
                let mean = head.slice_last(0, s);
                let std = head.slice_last(s, s).softplus() + c.min_std;
                let dist = Normal::new(mean, std);
                State {
                    deter,
                    stoch: dist.rsample(noise),
                    dist: Latent::Gaussian(dist),
                }
            }
            LatentKind::Categorical => {
                let (b, k) = (head.dims()[0], c.classes);
                let mut logits = head.reshape([b, s, k]);
                if c.unimix > 0.0 {
                    logits = (logits.softmax() * (1.0 - c.unimix) + c.unimix / k as f32).log();
                }
                let sample = Categorical::new(logits).sample_straight_through(noise.data());
                State {
                    deter,
                    stoch: sample.reshape([b, s * k]),
                    dist: Latent::Categorical {
                        logits: logits.reshape([b, s * k]),
                        classes: k,
                    },
                }
            }
        }
    }

    /// Width of the prior and posterior heads: `2S` (Gaussian) or `S·K` (categorical logits).
    fn head_dim(config: &RssmConfig) -> usize {
        match config.latent {
            LatentKind::Gaussian => 2 * config.stoch,
            LatentKind::Categorical => config.stoch * config.classes,
        }
    }

    /// A hidden layer's activation on its pre-activation, after its norm where there is one
    /// (`layer`: 0 = img1, 1 = img2, 2 = obs1).
    fn hidden<'t>(&self, pre: Var<'t>, layer: usize) -> Var<'t> {
        let x = match &self.norms {
            Some(norms) => norms[layer].forward(pre),
            None => pre,
        };
        self.config.act.activation().apply(x)
    }

    /// One cell step on `img1([stoch, action])`.
    pub(crate) fn deter_step<'t>(&self, prev: &State<'t>, action: Var<'t>) -> Var<'t> {
        let x = self.hidden(self.img1.forward(concat(&[prev.stoch, action])), 0);
        if self.config.fused {
            self.cell.step(x, prev.deter)
        } else {
            self.cell.step_composed(x, prev.deter)
        }
    }

    /// The prior head on a new deter.
    pub(crate) fn prior_from<'t>(&self, deter: Var<'t>, noise: &Tensor) -> State<'t> {
        let head = self.img3.forward(self.hidden(self.img2.forward(deter), 1));
        self.latent(head, deter, noise)
    }

    /// The posterior head on `obs1`'s pre-activation (`[deter, embed]·Wᵀ + b`).
    pub(crate) fn posterior_from<'t>(
        &self,
        obs1_pre: Var<'t>,
        deter: Var<'t>,
        noise: &Tensor,
    ) -> State<'t> {
        let head = self.obs2.forward(self.hidden(obs1_pre, 2));
        self.latent(head, deter, noise)
    }

    /// The prior `p(s_t | s_{t−1}, a_{t−1})`: DreamerV1's `img_step`. `noise` is the draw of the
    /// sample ([`Rssm::noise`]).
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
        let prior = self.img_step(prev, action, &self.noise(b, rng));
        let pre = self.obs1.forward(concat(&[prior.deter, embed]));
        let post = self.posterior_from(pre, prior.deter, &self.noise(b, rng));
        (post, prior)
    }

    /// The divergence term between posterior and prior latents (stacked over `N` rows).
    ///
    /// # Panics
    /// If the two latents are of different families.
    pub fn divergence<'t>(&self, post: &Latent<'t>, prior: &Latent<'t>) -> DivLoss<'t> {
        let cfg = self.config.divergence_config();
        match (post, prior) {
            (Latent::Gaussian(q), Latent::Gaussian(p)) => cfg.loss(q, p),
            _ => cfg.loss_categorical(
                post.categorical_logits().expect("one latent family"),
                prior.categorical_logits().expect("one latent family"),
            ),
        }
    }

    /// The parameter count of each module, in order img1, cell, img2, img3, obs1, obs2 (a
    /// hidden layer's norm counts with its layer).
    pub fn param_counts(&self, store: &ParamStore) -> Vec<(&'static str, usize)> {
        let count = |ids: &[ParamId]| ids.iter().map(|&id| store.get(id).numel()).sum::<usize>();
        let lin = |l: &Linear, norm: Option<usize>| {
            let mut ids: Vec<ParamId> = std::iter::once(l.weight).chain(l.bias).collect();
            let norm_params = norm.and_then(|i| self.norms.as_ref()?[i].params);
            ids.extend(norm_params.into_iter().flat_map(|(g, b)| [g, b]));
            count(&ids)
        };
        vec![
            ("img1", lin(&self.img1, Some(0))),
            ("cell", self.cell.n_params(store)),
            ("img2", lin(&self.img2, Some(1))),
            ("img3", lin(&self.img3, None)),
            ("obs1", lin(&self.obs1, Some(2))),
            ("obs2", lin(&self.obs2, None)),
        ]
    }
}

/// A Keras-default dense layer `{name}/{layer}` `d_in → d_out` (Glorot-uniform weight, zero
/// bias where it has one).
fn dense(
    store: &mut ParamStore,
    name: &str,
    layer: &str,
    (d_in, d_out, bias): (usize, usize, bool),
    rng: &mut impl Rng,
) -> Linear {
    let config = LinearConfig {
        bias,
        ..LinearConfig::new(d_in, d_out)
    };
    config.init(store, &format!("{name}/{layer}"), rng)
}

/// The per-module parameter counts of the RSSM that `config` describes (built on a scratch store).
pub fn param_table(config: &RssmConfig) -> Vec<(&'static str, usize)> {
    let mut store = ParamStore::new();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
    Rssm::new(config, &mut store, "rssm", &mut rng).param_counts(&store)
}
