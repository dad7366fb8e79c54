//! MBPO's dynamics model: an ensemble of probabilistic MLPs (Chua et al. 2018's PETS ensemble as
//! MBPO's `bnn.py` trains it), each a Gaussian `N(μ, diag σ²)` over `y = [reward, Δobservation]`
//! given `x = [observation, action]`.
//!
//! Per member `m`, with `x̂ = (x − mean) / std` standardised by the statistics of the training
//! inputs of the latest [`Ensemble::fit`]:
//! - `[μ, raw] = MLP_m(x̂)`, SiLU ("swish") hidden layers;
//! - `log σ² = lo + softplus(hi − softplus(hi − raw) − lo)`: the log-variance soft-clamped into
//!   the learned bounds `lo_m` (start −10) and `hi_m` (start 0.5);
//! - loss `L = Σ_m [mean_{b,j} ((μ − y)² e^{−log σ²} + log σ²)] + 0.01 Σ_m (Σ hi_m − Σ lo_m) +
//!   Σ_m Σ_l w_l ½‖W_{m,l}‖²` (the Gaussian NLL without its constant, the bound penalty, the
//!   reference's per-layer L2 decay).
//!
//! A fit holds out `min(holdout_ratio·n, max_holdout)` random samples, draws each member's
//! bootstrap of the rest once (the order is shuffled every epoch, the multiset kept), keeps a
//! member's snapshot whenever its holdout MSE improves by more than `improvement` (relative),
//! stops once more than `patience` epochs in a row improved no member (or after `max_epochs`),
//! restores the snapshots and takes as elites the `elites` members of lowest holdout MSE. Fits
//! continue from the current weights and Adam moments (warm start).

use nn::layers::{Init, Mlp, MlpConfig};
use nn::optim::{Adam, AdamConfig};
use nn::{ParamId, ParamStore, Tape, Tensor, Var};
use rand::Rng;
use serde::{Deserialize, Serialize};

use crate::config::{at_least_one, positive};
use crate::nets::Act;
use crate::MfError;

/// The ensemble's hyperparameters (the `[mbpo.model]` table). Defaults: MBPO's `bnn.py` as
/// `mbpo/models/constructor.py` builds it and `mbpo.py` trains it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct EnsembleParams {
    /// Members. Default 7.
    pub members: usize,
    /// Elites, the members rollouts draw from. Default 5.
    pub elites: usize,
    /// Hidden widths. Default [200, 200, 200, 200].
    pub hidden: Vec<usize>,
    /// Hidden activation. Default silu (the reference's swish).
    pub activation: Act,
    /// Adam learning rate. Default 1e-3.
    pub lr: f32,
    /// L2 decay `w_l` of each layer's weights, input layer first (one per layer: hidden widths
    /// + 1). Default [2.5e-5, 5e-5, 7.5e-5, 7.5e-5, 1e-4].
    pub weight_decay: Vec<f32>,
    /// Batch size. Default 256.
    pub batch: usize,
    /// Fraction of the data held out. Default 0.2.
    pub holdout_ratio: f32,
    /// At most this many samples held out. Default 5,000.
    pub max_holdout: usize,
    /// Relative improvement of a member's holdout MSE that keeps its snapshot. Default 0.01.
    pub improvement: f32,
    /// A fit stops once more than this many epochs in a row improved no member. Default 5.
    pub patience: usize,
    /// At most this many epochs per fit (the reference has no bound). Default 20.
    pub max_epochs: usize,
}

impl Default for EnsembleParams {
    fn default() -> Self {
        Self {
            members: 7,
            elites: 5,
            hidden: vec![200; 4],
            activation: Act::Silu,
            lr: 1e-3,
            weight_decay: vec![2.5e-5, 5e-5, 7.5e-5, 7.5e-5, 1e-4],
            batch: 256,
            holdout_ratio: 0.2,
            max_holdout: 5_000,
            improvement: 0.01,
            patience: 5,
            max_epochs: 20,
        }
    }
}

impl EnsembleParams {
    /// Checks the values, naming the first bad one (keys under `prefix`, e.g. `mbpo.model`).
    ///
    /// # Errors
    /// The key and why.
    pub fn validate(&self, prefix: &str) -> Result<(), String> {
        let key = |k: &str| format!("{prefix}.{k}");
        positive(&[
            (&key("lr"), self.lr),
            (&key("improvement"), self.improvement),
        ])?;
        at_least_one(&[
            (&key("members"), self.members),
            (&key("elites"), self.elites),
            (&key("batch"), self.batch),
            (&key("max_epochs"), self.max_epochs),
        ])?;
        if self.elites > self.members {
            return Err(format!(
                "{}: {} elites of {} members; must be at most the members",
                key("elites"),
                self.elites,
                self.members
            ));
        }
        if self.hidden.contains(&0) {
            return Err(format!("{}: widths must be at least 1", key("hidden")));
        }
        if self.weight_decay.len() != self.hidden.len() + 1 {
            return Err(format!(
                "{}: {} values for {} layers (one per hidden width and the output)",
                key("weight_decay"),
                self.weight_decay.len(),
                self.hidden.len() + 1
            ));
        }
        if let Some(w) = self.weight_decay.iter().find(|w| w.is_nan() || **w < 0.0) {
            return Err(format!("{}: {w} must not be negative", key("weight_decay")));
        }
        if !(0.0..1.0).contains(&self.holdout_ratio) {
            let r = self.holdout_ratio;
            return Err(format!(
                "{}: must be in [0, 1), got {r}",
                key("holdout_ratio")
            ));
        }
        Ok(())
    }
}

/// One member: its MLP and its log-variance bounds `[1, d_out]`.
#[derive(Clone, Debug)]
struct Member {
    net: Mlp,
    max_logvar: ParamId,
    min_logvar: ParamId,
    ids: Vec<ParamId>,
}

/// What a fit did.
#[derive(Clone, Debug, PartialEq)]
pub struct FitReport {
    /// Epochs run.
    pub epochs: usize,
    /// Each member's holdout MSE after its best snapshot was restored.
    pub holdout_mse: Vec<f32>,
    /// The elites, best first.
    pub elites: Vec<usize>,
    /// Per epoch, per member, an order-independent fingerprint of its bootstrap indices.
    pub bootstrap: Vec<Vec<u64>>,
}

/// An ensemble of probabilistic MLPs, its parameters in a caller's [`ParamStore`].
#[derive(Clone, Debug)]
pub struct Ensemble {
    params: EnsembleParams,
    members: Vec<Member>,
    in_mean: ParamId,
    in_std: ParamId,
    opt: Adam,
    elites: Vec<usize>,
    d_in: usize,
    d_out: usize,
}

impl Ensemble {
    /// An ensemble `d_in → d_out` registered in `store` under `{name}/…` (members
    /// `{name}/{m}/…`, the input statistics `{name}/input/mean` and `/std`, never trained).
    pub fn new(
        store: &mut ParamStore,
        name: &str,
        (d_in, d_out): (usize, usize),
        params: &EnsembleParams,
        rng: &mut impl Rng,
    ) -> Self {
        let members: Vec<Member> = (0..params.members)
            .map(|m| {
                let prefix = format!("{name}/{m}");
                let net = MlpConfig {
                    init: Init::TorchDefault,
                    ..MlpConfig::new(d_in, 2 * d_out)
                        .hidden(&params.hidden)
                        .activation(params.activation.activation())
                }
                .init(store, &format!("{prefix}/net"), rng);
                let max_logvar = store.add(
                    format!("{prefix}/max_logvar"),
                    Tensor::full([1, d_out], 0.5),
                );
                let min_logvar = store.add(
                    format!("{prefix}/min_logvar"),
                    Tensor::full([1, d_out], -10.0),
                );
                let ids = store.ids_with_prefix(&format!("{prefix}/"));
                Member {
                    net,
                    max_logvar,
                    min_logvar,
                    ids,
                }
            })
            .collect();
        let in_mean = store.add(format!("{name}/input/mean"), Tensor::zeros([d_in]));
        let in_std = store.add(format!("{name}/input/std"), Tensor::ones([d_in]));
        let ids = members.iter().flat_map(|m| m.ids.clone()).collect();
        let opt = Adam::new(
            ids,
            AdamConfig {
                lr: params.lr,
                ..AdamConfig::default()
            },
        );
        Self {
            params: params.clone(),
            members,
            in_mean,
            in_std,
            opt,
            elites: (0..params.elites).collect(),
            d_in,
            d_out,
        }
    }

    /// The elites, best first (the first `elites` members before any fit).
    pub fn elites(&self) -> &[usize] {
        &self.elites
    }

    /// Sets the elites (a checkpoint's).
    ///
    /// # Errors
    /// [`MfError::Checkpoint`] for a list of another length or naming a member that is not one.
    pub fn set_elites(&mut self, elites: Vec<usize>) -> Result<(), MfError> {
        if elites.len() != self.params.elites || elites.iter().any(|&m| m >= self.members.len()) {
            return Err(MfError::Checkpoint(format!(
                "elites {elites:?} do not fit {} elites of {} members",
                self.params.elites,
                self.members.len()
            )));
        }
        self.elites = elites;
        Ok(())
    }

    /// The optimiser of every member.
    pub fn opt(&self) -> &Adam {
        &self.opt
    }

    /// The optimiser, to load into.
    pub fn opt_mut(&mut self) -> &mut Adam {
        &mut self.opt
    }

    /// Member `m`'s mean and log-variance, each `[B, d_out]`, for raw inputs `x: [B, d_in]`.
    fn forward<'t>(&self, tape: &'t Tape<'t>, m: usize, x: Var<'t>) -> (Var<'t>, Var<'t>) {
        let store = tape.store();
        let mean = tape.constant(store.get(self.in_mean).clone());
        let std = tape.constant(store.get(self.in_std).clone());
        let member = &self.members[m];
        let out = member.net.forward((x - mean) / std);
        let (hi, lo) = (tape.param(member.max_logvar), tape.param(member.min_logvar));
        let raw = out.slice_last(self.d_out, self.d_out);
        let logvar = hi - (hi - raw).softplus();
        let logvar = lo + (logvar - lo).softplus();
        (out.slice_last(0, self.d_out), logvar)
    }

    /// Member `m`'s training loss on `x: [B, d_in]`, `y: [B, d_out]` (its NLL, bound penalty and
    /// decay).
    fn member_loss<'t>(&self, tape: &'t Tape<'t>, m: usize, x: &Tensor, y: &Tensor) -> Var<'t> {
        let (mu, logvar) = self.forward(tape, m, tape.constant(x.clone()));
        let y = tape.constant(y.clone());
        let nll = ((mu - y).square() * (-logvar).exp() + logvar).mean();
        let member = &self.members[m];
        let bounds =
            (tape.param(member.max_logvar).sum() - tape.param(member.min_logvar).sum()) * 0.01;
        member
            .net
            .layers
            .iter()
            .zip(&self.params.weight_decay)
            .filter(|(_, w)| **w > 0.0)
            .map(|(l, w)| tape.param(l.weight).square().sum() * (0.5 * w))
            .fold(nll + bounds, |acc, d| acc + d)
    }

    /// Member `m`'s mean and log-variance for `x: [B, d_in]`, without gradients.
    pub fn predict(&self, store: &ParamStore, m: usize, x: &Tensor) -> (Tensor, Tensor) {
        let tape = Tape::inference(store);
        let (mu, logvar) = self.forward(&tape, m, tape.constant(x.clone()));
        (mu.value(), logvar.value())
    }

    /// Member `m`'s mean squared error of its mean on `(x, y)`.
    fn mse(&self, store: &ParamStore, m: usize, x: &Tensor, y: &Tensor) -> f32 {
        let (mu, _) = self.predict(store, m, x);
        let se: f64 = mu
            .data()
            .iter()
            .zip(y.data())
            .map(|(a, b)| f64::from(a - b).powi(2))
            .sum();
        (se / y.numel().max(1) as f64) as f32
    }

    /// A sample `μ + σε` of a random elite per row of `x: [B, d_in]`, `[B, d_out]`.
    pub fn sample(&self, store: &ParamStore, x: &Tensor, rng: &mut impl Rng) -> Tensor {
        let b = x.dims()[0];
        let pick: Vec<usize> = (0..b)
            .map(|_| self.elites[rng.random_range(0..self.elites.len())])
            .collect();
        let noise = Tensor::randn([b, self.d_out], 1.0, rng);
        let mut out = vec![0.0; b * self.d_out];
        let d = self.d_out;
        for &m in &self.elites {
            let rows: Vec<usize> = (0..b).filter(|&i| pick[i] == m).collect();
            if rows.is_empty() {
                continue;
            }
            let (mu, logvar) = self.predict(store, m, &gather(x, &rows));
            for (k, &i) in rows.iter().enumerate() {
                for j in 0..d {
                    let (mu, lv) = (mu.data()[k * d + j], logvar.data()[k * d + j]);
                    out[i * d + j] = mu + (0.5 * lv).exp() * noise.data()[i * d + j];
                }
            }
        }
        Tensor::from_vec(out, [b, d])
    }

    /// Trains every member on inputs `x: [n, d_in]` and targets `y: [n, d_out]` (n ≥ 1), as the
    /// module docs describe.
    ///
    /// # Errors
    /// [`MfError::Config`] for data of other shapes, [`MfError::Diverged`] when the loss becomes
    /// non-finite, or the tape's errors.
    pub fn fit(
        &mut self,
        store: &mut ParamStore,
        x: &Tensor,
        y: &Tensor,
        rng: &mut impl Rng,
    ) -> Result<FitReport, MfError> {
        let n = x.dims()[0];
        if n == 0 || x.dims() != [n, self.d_in] || y.dims() != [n, self.d_out] {
            return Err(MfError::Config(format!(
                "mbpo: the model needs inputs [n ≥ 1, {}] and targets [n, {}], got {:?} and {:?}",
                self.d_in,
                self.d_out,
                x.dims(),
                y.dims()
            )));
        }
        let p = self.params.clone();
        let n_hold = ((n as f32 * p.holdout_ratio) as usize)
            .min(p.max_holdout)
            .min(n - 1);
        let perm = permutation(n, rng);
        let (hold, train) = perm.split_at(n_hold);
        let (tx, ty) = (gather(x, train), gather(y, train));
        // No holdout (tiny data): judge on the training set.
        let (hx, hy) = if n_hold == 0 {
            (tx.clone(), ty.clone())
        } else {
            (gather(x, hold), gather(y, hold))
        };
        let (mean, std) = column_stats(&tx);
        store.set(self.in_mean, mean);
        store.set(self.in_std, std);
        let n_train = train.len();
        // Each member's bootstrap, drawn once for the whole fit.
        let mut boot: Vec<Vec<usize>> = (0..self.members.len())
            .map(|_| (0..n_train).map(|_| rng.random_range(0..n_train)).collect())
            .collect();
        let mut best = vec![f32::INFINITY; self.members.len()];
        let mut snapshots: Vec<Option<Vec<Tensor>>> = vec![None; self.members.len()];
        let (mut since, mut epochs, mut fingerprints) = (0, 0, Vec::new());
        let all_ids: Vec<ParamId> = self.members.iter().flat_map(|m| m.ids.clone()).collect();
        while epochs < p.max_epochs {
            for row in &mut boot {
                shuffle(row, rng);
            }
            fingerprints.push(boot.iter().map(|r| fingerprint(r)).collect());
            for start in (0..n_train).step_by(p.batch) {
                let end = (start + p.batch).min(n_train);
                let grads = {
                    let tape = Tape::new(store);
                    let losses: Vec<Var> = (0..self.members.len())
                        .map(|m| {
                            let rows = &boot[m][start..end];
                            self.member_loss(&tape, m, &gather(&tx, rows), &gather(&ty, rows))
                        })
                        .collect();
                    let loss = losses[1..].iter().fold(losses[0], |a, &b| a + b);
                    let value = loss.item();
                    if !value.is_finite() {
                        return Err(MfError::Diverged(format!("mbpo: model loss is {value}")));
                    }
                    tape.backward_for(loss, &all_ids)?
                };
                self.opt.step(store, &grads);
            }
            epochs += 1;
            let mut improved = false;
            for m in 0..self.members.len() {
                let mse = self.mse(store, m, &hx, &hy);
                if !best[m].is_finite() || (best[m] - mse) / best[m] > p.improvement {
                    best[m] = mse;
                    snapshots[m] = Some(
                        self.members[m]
                            .ids
                            .iter()
                            .map(|&id| store.get(id).clone())
                            .collect(),
                    );
                    improved = true;
                }
            }
            since = if improved { 0 } else { since + 1 };
            if since > p.patience {
                break;
            }
        }
        for (member, snap) in self.members.iter().zip(snapshots) {
            for (&id, t) in member.ids.iter().zip(snap.into_iter().flatten()) {
                store.set(id, t);
            }
        }
        let holdout_mse: Vec<f32> = (0..self.members.len())
            .map(|m| self.mse(store, m, &hx, &hy))
            .collect();
        let mut order: Vec<usize> = (0..self.members.len()).collect();
        order.sort_by(|&a, &b| holdout_mse[a].total_cmp(&holdout_mse[b]));
        self.elites = order[..p.elites].to_vec();
        Ok(FitReport {
            epochs,
            holdout_mse,
            elites: self.elites.clone(),
            bootstrap: fingerprints,
        })
    }
}

/// Rows `rows` of a `[n, d]` tensor, in that order.
pub fn gather(t: &Tensor, rows: &[usize]) -> Tensor {
    let d = t.dims()[1];
    let data = rows
        .iter()
        .flat_map(|&i| t.data()[i * d..(i + 1) * d].iter().copied())
        .collect();
    Tensor::from_vec(data, [rows.len(), d])
}

/// Each column's mean and standard deviation (1 where it is below 1e-12, as scikit-learn's
/// `StandardScaler` the reference uses).
fn column_stats(x: &Tensor) -> (Tensor, Tensor) {
    let (n, d) = (x.dims()[0] as f64, x.dims()[1]);
    let (mut mean, mut std) = (Vec::with_capacity(d), Vec::with_capacity(d));
    for j in 0..d {
        let column = || x.data().iter().skip(j).step_by(d).map(|&v| f64::from(v));
        let m = column().sum::<f64>() / n;
        let s = (column().map(|v| (v - m).powi(2)).sum::<f64>() / n).sqrt();
        mean.push(m as f32);
        std.push(if s < 1e-12 { 1.0 } else { s as f32 });
    }
    (Tensor::from_vec(mean, [d]), Tensor::from_vec(std, [d]))
}

/// A uniformly random permutation of `0..n`.
fn permutation(n: usize, rng: &mut impl Rng) -> Vec<usize> {
    let mut p: Vec<usize> = (0..n).collect();
    shuffle(&mut p, rng);
    p
}

/// Fisher–Yates.
fn shuffle(v: &mut [usize], rng: &mut impl Rng) {
    for i in (1..v.len()).rev() {
        v.swap(i, rng.random_range(0..=i));
    }
}

/// An order-independent fingerprint of a multiset of indices (a sum of their mixed hashes).
fn fingerprint(v: &[usize]) -> u64 {
    v.iter().fold(0u64, |acc, &i| {
        let mut h = (i as u64).wrapping_add(0x9E37_79B9_7F4A_7C15);
        h = (h ^ (h >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        h = (h ^ (h >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        acc.wrapping_add(h ^ (h >> 31))
    })
}
