//! The search spaces as data, and the seeded sampler.

use std::collections::BTreeMap;

use anyhow::Context;
use rand_chacha::rand_core::{RngCore, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

/// A hyperparameter's value, written as TOML (and JSON) writes it: `3`, `0.99`, `1e-5`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum Value {
    /// An integer (`epochs`, `rollout`, ...).
    Int(i64),
    /// A float.
    Float(f64),
}

impl std::fmt::Display for Value {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Value::Int(i) => write!(f, "{i}"),
            // `{:?}` keeps the decimal point (`100.0`) and uses exponents for tiny values.
            Value::Float(x) => write!(f, "{x:?}"),
        }
    }
}

/// How one hyperparameter is drawn.
#[derive(Clone, Copy, Debug)]
pub enum Dist {
    /// `exp(uniform(ln lo, ln hi))`, for learning rates and other scales.
    LogUniform(f64, f64),
    /// Uniform in `[lo, hi]`.
    Uniform(f64, f64),
    /// An integer, uniform in `lo..=hi`.
    Int(i64, i64),
    /// One of the values, equally likely.
    Choice(&'static [Value]),
}

/// One hyperparameter of a search space.
#[derive(Clone, Copy, Debug)]
pub struct Param {
    /// Its `model-free train --set` key, `section.key`.
    pub key: &'static str,
    /// Its distribution.
    pub dist: Dist,
}

const fn p(key: &'static str, dist: Dist) -> Param {
    Param { key, dist }
}

use Dist::{Choice, Int, LogUniform, Uniform};
use Value::{Float as F, Int as I};

/// The search space of each algorithm. The keys are the `model-free` crate's config keys; they
/// live here only, so a renamed key is fixed in one place.
pub const SPACES: [(&str, &[Param]); 4] = [
    (
        "ppo",
        &[
            p("ppo.lr", LogUniform(1e-5, 3e-3)),
            p("ppo.clip", Uniform(0.1, 0.4)),
            p("ppo.ent_coef", LogUniform(1e-5, 1e-2)),
            p("ppo.vf_coef", Uniform(0.3, 1.0)),
            p("ppo.gamma", Choice(&[F(0.98), F(0.99), F(0.995)])),
            p("ppo.gae_lambda", Uniform(0.9, 0.99)),
            p("ppo.epochs", Int(3, 15)),
            p("ppo.minibatches", Choice(&[I(4), I(8), I(16), I(32)])),
            // Steps per environment per rollout.
            p("ppo.rollout", Choice(&[I(64), I(128), I(256), I(512)])),
        ],
    ),
    (
        "sac",
        &[
            p("sac.policy_lr", LogUniform(1e-5, 3e-3)),
            p("sac.q_lr", LogUniform(1e-5, 3e-3)),
            p("sac.tau", LogUniform(0.001, 0.02)),
            p("sac.batch", Choice(&[I(128), I(256), I(512)])),
            p("sac.gamma", Choice(&[F(0.98), F(0.99), F(0.995)])),
        ],
    ),
    (
        "d4pg",
        &[
            p("d4pg.policy_lr", LogUniform(1e-5, 3e-3)),
            p("d4pg.critic_lr", LogUniform(1e-5, 3e-3)),
            p("d4pg.sigma", Uniform(0.05, 0.5)),
            p("d4pg.n_step", Int(1, 5)),
            p("d4pg.vmax", Choice(&[F(50.0), F(100.0), F(200.0)])),
        ],
    ),
    (
        "mpo",
        &[
            p("mpo.policy_lr", LogUniform(1e-5, 3e-3)),
            p("mpo.critic_lr", LogUniform(1e-5, 3e-3)),
            p("mpo.epsilon", LogUniform(0.01, 0.3)),
            p("mpo.epsilon_mean", LogUniform(1e-4, 1e-2)),
            p("mpo.epsilon_std", LogUniform(1e-7, 1e-4)),
        ],
    ),
];

/// The search space of `algo`, or an error naming the known ones.
pub fn space(algo: &str) -> anyhow::Result<(&'static str, &'static [Param])> {
    SPACES
        .iter()
        .copied()
        .find(|(a, _)| *a == algo)
        .with_context(|| {
            let known: Vec<&str> = SPACES.iter().map(|(a, _)| *a).collect();
            format!("unknown algorithm `{algo}`; known: {}", known.join(", "))
        })
}

/// A trial's hyperparameters, by key.
pub type Params = BTreeMap<String, Value>;

/// Uniform in `[0, 1)` from 53 random bits.
fn unit(rng: &mut ChaCha8Rng) -> f64 {
    (rng.next_u64() >> 11) as f64 / (1u64 << 53) as f64
}

/// `x` to 4 significant digits (tidy parameters; the search does not need more), kept in
/// `[lo, hi]`.
fn tidy(x: f64, lo: f64, hi: f64) -> f64 {
    format!("{x:.3e}")
        .parse::<f64>()
        .expect("a formatted float parses")
        .clamp(lo, hi)
}

impl Dist {
    fn draw(&self, rng: &mut ChaCha8Rng) -> Value {
        match *self {
            LogUniform(lo, hi) => {
                let x = (lo.ln() + unit(rng) * (hi.ln() - lo.ln())).exp();
                F(tidy(x, lo, hi))
            }
            Uniform(lo, hi) => F(tidy(lo + unit(rng) * (hi - lo), lo, hi)),
            Int(lo, hi) => I(lo + (rng.next_u64() % (hi - lo + 1) as u64) as i64),
            Choice(values) => values[(rng.next_u64() % values.len() as u64) as usize],
        }
    }
}

/// Trial `trial`'s parameters: a ChaCha8 stream of its own under `seed`, so they depend on
/// `(seed, trial)` only, never on what other trials did.
pub fn sample(space: &[Param], seed: u64, trial: usize) -> Params {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(trial as u64);
    space
        .iter()
        .map(|p| (p.key.to_string(), p.dist.draw(&mut rng)))
        .collect()
}
