//! One PILCO learning iteration on the racing task (PILCO paper Alg. 1): fit the GP dynamics to
//! every transition so far, optimise the RBF policy on the predicted expected cost from the
//! start-state belief, and drive one real episode with it.
//!
//! The [`pilco::Pilco`] learner is rebuilt each iteration from the recorded transitions and the
//! policy's parameters; both are all the state there is, so a resumed run repeats an
//! uninterrupted one exactly (every random choice is seeded from the run seed and a counter).

use std::sync::Arc;
use std::time::Instant;

use pilco::{
    GpFitConfig, LbfgsConfig, Mat, Pilco, PilcoParams, RbfController, SaturatingCost,
    SparseGpFitConfig, StateBelief,
};
use racing_sim::{EpisodeMode, RacingEnv, Track};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Serialize;

use crate::config::{PilcoConfig, TrainStart};
use crate::driver::{action_saturation, rbf_policy, PilcoDriver, ACTION_DIM};
use crate::error::Result;
use crate::state::{CentrelineState, Standardiser, HEADING, LATERAL, SPEED, STATE_DIM};

/// One real transition, in raw state units: state, applied action, next state.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Transition {
    /// x_t.
    pub x: [f64; STATE_DIM],
    /// u_t, as applied (saturated).
    pub u: [f64; ACTION_DIM],
    /// x_{t+1}.
    pub x_next: [f64; STATE_DIM],
}

/// Everything a run has learned and counted: what a checkpoint holds.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct LearnState {
    /// Every real transition, in order.
    pub transitions: Vec<Transition>,
    /// The first state of every real episode (the start-state belief is fitted to them).
    pub starts: Vec<[f64; STATE_DIM]>,
    /// The state scaling, fitted on the random episodes.
    pub standardiser: Option<Standardiser>,
    /// The RBF policy's parameters, once optimised.
    pub policy: Option<Vec<f64>>,
    /// Learning iterations done.
    pub iterations: u64,
    /// Real episodes driven (random and policy).
    pub episodes: u64,
    /// Real interaction: agent steps driven.
    pub steps: u64,
}

/// How one real episode went.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct EpisodeReport {
    /// Agent steps.
    pub steps: usize,
    /// Σ c(x_t) over the first `learn.horizon` steps, with every step after a wall hit at the
    /// cost's maximum 1 (the prediction knows no walls; a crash is where it was wrong).
    pub cost: f64,
    /// Best laps + lap progress.
    pub progress: f32,
    /// Whether it ended at a wall.
    pub collision: bool,
}

/// One learning iteration's record (`metrics.jsonl`).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct IterationMetrics {
    /// The iteration (1 = the first policy).
    pub iteration: u64,
    /// Real agent steps after its episode.
    pub steps: u64,
    /// Transitions the GP was fitted to.
    pub gp_transitions: usize,
    /// Whether the model was the FITC sparse GP.
    pub gp_sparse: bool,
    /// Predicted Σ E[c(x_t)] over the horizon under the optimised policy.
    pub predicted_cost: f64,
    /// The real episode (its cost over the same horizon).
    pub episode: EpisodeReport,
    /// Seconds fitting the GP and optimising the policy.
    pub learn_seconds: f64,
    /// Seconds driving the episode.
    pub episode_seconds: f64,
}

/// The PILCO loop's machinery for one run: the configuration, the training environment and the
/// seeds.
pub struct Learner {
    config: PilcoConfig,
    track: Arc<Track>,
    env: RacingEnv,
    seed: u64,
}

impl Learner {
    /// A learner on `track` with `seed`.
    ///
    /// # Errors
    /// When the environment parameters are refused.
    pub fn new(config: PilcoConfig, track: Arc<Track>, seed: u64) -> Result<Self> {
        let mode = match config.learn.train_start {
            TrainStart::Random => EpisodeMode::Train,
            TrainStart::Grid => EpisodeMode::Eval,
        };
        let env = RacingEnv::new(track.clone(), config.env.clone(), mode)?;
        Ok(Self {
            config,
            track,
            env,
            seed,
        })
    }

    /// The configuration.
    pub fn config(&self) -> &PilcoConfig {
        &self.config
    }

    /// The track.
    pub fn track(&self) -> &Arc<Track> {
        &self.track
    }

    /// A seed for the `index`-th use of `purpose`, mixed from the run seed.
    fn seed_for(&self, purpose: u64, index: u64) -> u64 {
        self.seed
            .wrapping_mul(0x9E37_79B9_7F4A_7C15)
            .wrapping_add(purpose.wrapping_mul(0xBF58_476D_1CE4_E5B9))
            .wrapping_add(index)
    }

    /// Drives one episode of random actions and records it.
    ///
    /// # Errors
    /// A simulator error.
    pub fn random_episode(&mut self, state: &mut LearnState) -> Result<EpisodeReport> {
        let mut rng = ChaCha8Rng::seed_from_u64(self.seed_for(1, state.episodes));
        let [lo, hi] = self.config.learn.random_motor;
        let hold = self.config.learn.random_hold;
        let mut held = [0.0; ACTION_DIM];
        let mut t = 0;
        self.episode(state, None, |_| {
            if t % hold == 0 {
                held = [rng.random_range(lo..=hi), rng.random_range(-1.0..=1.0)];
            }
            t += 1;
            Ok(held)
        })
    }

    /// One learning iteration: fit, optimise, drive, record.
    ///
    /// # Errors
    /// A PILCO or simulator error.
    pub fn iterate(&mut self, state: &mut LearnState) -> Result<IterationMetrics> {
        let started = Instant::now();
        let c = &self.config;
        let standardiser = state
            .standardiser
            .get_or_insert_with(|| {
                let states: Vec<_> = state.transitions.iter().map(|t| t.x).collect();
                Standardiser::fit(&states, c.state.min_std)
            })
            .clone();
        let initial = self.start_belief(state, &standardiser)?;
        let measured = (self.cost(&standardiser)?, standardiser.clone());
        let policy = match &state.policy {
            Some(p) => rbf_policy(c.learn.basis_functions, p)?,
            None => {
                let std: Vec<f64> = (0..STATE_DIM)
                    .map(|i| initial.cov.get(i, i).unwrap_or(1.0).sqrt())
                    .collect();
                RbfController::random(
                    ACTION_DIM,
                    c.learn.basis_functions,
                    &initial.mean,
                    &std,
                    self.seed_for(2, 0),
                )?
            }
        };
        let mut pilco = Pilco::new(
            policy,
            Some(action_saturation()),
            measured.0.clone(),
            initial,
            self.pilco_params(state.iterations),
        )?;
        for t in &state.transitions {
            let x = standardiser.apply(&t.x);
            let x_next = standardiser.apply(&t.x_next);
            pilco.add_transition(&x, &t.u, &x_next)?;
        }
        let gp_transitions = pilco.num_transitions();
        let minimum = pilco.learn()?;
        let gp_sparse = matches!(pilco.model(), Some(pilco::LearnedDynamics::Sparse(_)));
        let params = pilco::Controller::params(pilco.controller());
        let learn_seconds = started.elapsed().as_secs_f64();

        let started = Instant::now();
        let driver = PilcoDriver::new(
            pilco.controller().clone(),
            self.track.clone(),
            self.config.state.lookahead_m,
            standardiser,
        );
        state.policy = Some(params);
        state.iterations += 1;
        let episode = self.episode(state, Some(&measured), |x| driver.act_on_state(x))?;
        Ok(IterationMetrics {
            iteration: state.iterations,
            steps: state.steps,
            gp_transitions,
            gp_sparse,
            predicted_cost: minimum.value,
            episode,
            learn_seconds,
            episode_seconds: started.elapsed().as_secs_f64(),
        })
    }

    /// The start-state belief: mean and variance of the recorded episode starts (standardised),
    /// each standard deviation at least `learn.start_std_floor`.
    fn start_belief(
        &self,
        state: &LearnState,
        standardiser: &Standardiser,
    ) -> Result<StateBelief<f64>> {
        let starts: Vec<Vec<f64>> = state.starts.iter().map(|s| standardiser.apply(s)).collect();
        let n = starts.len().max(1) as f64;
        let mut mean = vec![0.0; STATE_DIM];
        for s in &starts {
            for (m, v) in mean.iter_mut().zip(s) {
                *m += v / n;
            }
        }
        let floor = self.config.learn.start_std_floor.powi(2);
        let var: Vec<f64> = (0..STATE_DIM)
            .map(|i| {
                let v: f64 = starts.iter().map(|s| (s[i] - mean[i]).powi(2)).sum::<f64>() / n;
                v.max(floor)
            })
            .collect();
        Ok(StateBelief {
            mean,
            cov: Mat::diag(&var),
        })
    }

    /// The saturating cost in standardised units: target speed, centreline, zero heading error;
    /// yaw rate and curvature free.
    ///
    /// # Errors
    /// Only for widths the configuration's validation rules out.
    pub fn cost(&self, s: &Standardiser) -> Result<SaturatingCost> {
        let c = &self.config.cost;
        let mut target = vec![0.0; STATE_DIM];
        let mut widths = vec![f64::INFINITY; STATE_DIM];
        for (i, raw_target, width) in [
            (SPEED, c.target_speed, c.speed_width),
            (LATERAL, 0.0, c.lateral_width),
            (HEADING, 0.0, c.heading_width),
        ] {
            target[i] = (raw_target - s.mean[i]) / s.std[i];
            widths[i] = width / s.std[i];
        }
        Ok(SaturatingCost::with_widths(target, &widths)?)
    }

    /// The PILCO core's settings for learning iteration `iteration`.
    fn pilco_params(&self, iteration: u64) -> PilcoParams {
        let l = &self.config.learn;
        let gp_fit = GpFitConfig {
            restarts: l.gp_restarts,
            lbfgs: LbfgsConfig {
                max_iters: l.gp_iters,
                ..LbfgsConfig::default()
            },
            ..GpFitConfig::default()
        };
        PilcoParams {
            horizon: l.horizon,
            sparse_above: l.sparse_above,
            sparse_fit: SparseGpFitConfig {
                num_inducing: l.inducing,
                max_fit_points: l.sparse_above,
                gp: gp_fit.clone(),
            },
            gp_fit,
            policy_optimiser: LbfgsConfig {
                max_iters: l.policy_iters,
                ..LbfgsConfig::default()
            },
            seed: self.seed_for(3, iteration),
        }
    }

    /// Drives one real episode with `act` (raw state → applied action) from a start of the
    /// training mode, recording its transitions and start, counting its steps; its cost is
    /// measured with `cost` (the standardised saturating cost) over the horizon.
    fn episode(
        &mut self,
        state: &mut LearnState,
        cost: Option<&(SaturatingCost, Standardiser)>,
        mut act: impl FnMut(&[f64; STATE_DIM]) -> Result<[f64; ACTION_DIM]>,
    ) -> Result<EpisodeReport> {
        let mut observer = CentrelineState::new(self.track.clone(), self.config.state.lookahead_m);
        let obs = self.env.reset(Some(self.seed_for(4, state.episodes)));
        let mut x = observer.extract(&obs);
        state.starts.push(x);
        state.episodes += 1;
        let horizon = self.config.learn.horizon;
        let mut report = EpisodeReport {
            steps: 0,
            cost: 0.0,
            progress: 0.0,
            collision: false,
        };
        for _ in 0..self.config.learn.episode_steps {
            let u = act(&x)?;
            let step = self.env.step([u[0] as f32, u[1] as f32])?;
            let x_next = observer.extract(&step.obs);
            state.transitions.push(Transition { x, u, x_next });
            state.steps += 1;
            report.steps += 1;
            report.progress = step.info.best_lap_progress;
            if let Some((c, s)) = cost {
                if report.steps <= horizon {
                    report.cost += c.cost(&s.apply(&x_next))?;
                }
            }
            if step.done() {
                report.collision = step.terminated && step.info.collision;
                break;
            }
            x = x_next;
        }
        if cost.is_some() && report.steps < horizon {
            // After a wall hit (or an early end) the car is nowhere the cost wants it.
            report.cost += (horizon - report.steps) as f64;
        }
        Ok(report)
    }
}
