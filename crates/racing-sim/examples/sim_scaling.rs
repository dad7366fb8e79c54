//! How two threads of one process step environments: the ceiling a `VecEnv` can reach.
//!
//! Each thread steps its own environment with its own follow-the-gap driver. Variants:
//! `own` (each thread loads the track and builds its environment itself), `shared` (the track is
//! loaded once and every environment is built on the main thread, then moved to its thread),
//! `inplace` (as `shared`, but the environments stay side by side in one `Vec` and each thread
//! steps its element there, as `VecEnv` does), `sync` (as `inplace`, with the threads meeting
//! at a spinning barrier after every step, as a vector step does), `vecenv` (`VecEnv::step_with`,
//! one environment per thread) and `team` (two environments, the second on a spinning helper;
//! its observations are allocated there and freed by the caller, as with `VecEnv::step_with`),
//! and `into` (`VecEnv::step_with_into`: the observations stay in the caller's buffers). Every
//! round runs the reference (`own`, one thread) right before each configuration; prints agent
//! steps/s and the ratio to the reference, medians of `ROUNDS` (5) rounds (docs/racing-sim.md,
//! "`VecEnv` on two threads").
//!
//! ```sh
//! cargo run --release -p racing-sim --example sim_scaling -- [TRACK] [VARIANT,...] [ROUNDS]
//! ```

use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Barrier};
use std::time::Instant;

use classical::FollowTheGap;
use racing_sim::{EnvParams, EpisodeMode, Policy, RacingEnv, Track, VecEnv, VecOutcome, VecStep};

const STEPS: usize = 10_000;

fn drive(env: &mut RacingEnv, driver: &mut FollowTheGap, steps: usize, sync: Option<&SpinBarrier>) {
    let mut obs = env.reset(Some(0));
    for _ in 0..steps {
        let step = env.step(driver.act(&obs)).expect("a finite action");
        obs = if step.done() {
            env.reset(None)
        } else {
            step.obs
        };
        if let Some(b) = sync {
            b.wait();
        }
    }
}

/// A barrier that spins: no sleeping, so a meeting costs cache-line transfers only.
struct SpinBarrier {
    n: usize,
    arrived: AtomicUsize,
    generation: AtomicUsize,
}

impl SpinBarrier {
    fn new(n: usize) -> Self {
        Self {
            n,
            arrived: AtomicUsize::new(0),
            generation: AtomicUsize::new(0),
        }
    }

    fn wait(&self) {
        let gen = self.generation.load(Ordering::Acquire);
        if self.arrived.fetch_add(1, Ordering::AcqRel) + 1 == self.n {
            self.arrived.store(0, Ordering::Relaxed);
            self.generation.store(gen + 1, Ordering::Release);
        } else {
            while self.generation.load(Ordering::Acquire) == gen {
                std::hint::spin_loop();
            }
        }
    }
}

fn round(variant: &str, threads: usize, track_name: &str, track: &Arc<Track>) -> f64 {
    let params = EnvParams::default();
    let driver = || FollowTheGap::default().with_vehicle(&params.vehicle);
    let mut built: Vec<RacingEnv> = if variant == "own" {
        Vec::new()
    } else {
        (0..threads)
            .map(|_| RacingEnv::new(track.clone(), params.clone(), EpisodeMode::Train).unwrap())
            .collect()
    };
    let in_place = variant == "inplace" || variant == "sync";
    let mut moved: Vec<Option<RacingEnv>> = if in_place {
        (0..threads).map(|_| None).collect()
    } else {
        std::mem::take(&mut built).into_iter().map(Some).collect()
    };
    moved.resize_with(threads, || None);
    let mut slots: Vec<Option<&mut RacingEnv>> = built.iter_mut().map(Some).collect();
    slots.resize_with(threads, || None);
    let spin = SpinBarrier::new(threads);
    let start = Barrier::new(threads + 1);
    let t = std::thread::scope(|s| {
        for (slot, env) in slots.into_iter().zip(moved) {
            let (params, spin, start) = (&params, &spin, &start);
            s.spawn(move || {
                let mut owned = None;
                let env: &mut RacingEnv = match slot {
                    Some(e) => e,
                    None => owned.insert(env.unwrap_or_else(|| {
                        let own = Arc::new(Track::load(track_name).unwrap());
                        RacingEnv::new(own, params.clone(), EpisodeMode::Train).unwrap()
                    })),
                };
                let mut d = driver();
                drive(env, &mut d, 200, None);
                start.wait();
                drive(env, &mut d, STEPS, (variant == "sync").then_some(spin));
            });
        }
        start.wait();
        Instant::now()
    });
    (threads * STEPS) as f64 / t.elapsed().as_secs_f64()
}

/// The same work through `VecEnv::step_with` (one environment per thread), or with `in_place`
/// through `VecEnv::step_with_into`, the observations staying in the caller's buffers.
fn vec_env_round(threads: usize, track: &Arc<Track>, in_place: bool) -> f64 {
    let params = EnvParams::default();
    let mut venv = VecEnv::new(
        track.clone(),
        params.clone(),
        EpisodeMode::Train,
        threads,
        threads,
    )
    .unwrap();
    let mut drivers: Vec<FollowTheGap> = (0..threads)
        .map(|_| FollowTheGap::default().with_vehicle(&params.vehicle))
        .collect();
    let mut obs = venv.reset(0);
    let mut out = vec![VecOutcome::default(); threads];
    let mut step = |obs: &mut Vec<racing_sim::Obs>| {
        if in_place {
            venv.step_with_into(&mut drivers, obs, &mut out).unwrap();
        } else {
            let steps = venv.step_with(&mut drivers, obs).unwrap();
            *obs = steps.into_iter().map(VecStep::into_next_obs).collect();
        }
    };
    for _ in 0..200 {
        step(&mut obs);
    }
    let t = Instant::now();
    for _ in 0..STEPS {
        step(&mut obs);
    }
    (threads * STEPS) as f64 / t.elapsed().as_secs_f64()
}

/// Two environments, the second on a helper thread that spins for its next step: per step the
/// caller hands over the observation, steps its own environment, waits for the helper and takes
/// back the helper's observation (allocated there, freed here, as with `VecEnv`).
fn team_round(track: &Arc<Track>) -> f64 {
    use std::sync::Mutex;
    let params = EnvParams::default();
    let mk = || RacingEnv::new(track.clone(), params.clone(), EpisodeMode::Train).unwrap();
    let (mut env0, mut env1) = (mk(), mk());
    let driver = || FollowTheGap::default().with_vehicle(&params.vehicle);
    let (mut d0, mut d1) = (driver(), driver());
    let go = AtomicUsize::new(0);
    let done = AtomicUsize::new(0);
    let input: Mutex<Option<racing_sim::Obs>> = Mutex::new(None);
    let output: Mutex<Option<(racing_sim::Obs, racing_sim::Obs)>> = Mutex::new(None);
    let total = STEPS + 200;
    let mut obs1 = Some(env1.reset(Some(1)));
    let mut t = Instant::now();
    std::thread::scope(|s| {
        s.spawn(|| {
            for gen in 1..=total {
                while go.load(Ordering::Acquire) < gen {
                    std::hint::spin_loop();
                }
                let obs = input.lock().unwrap().take().unwrap();
                let step = env1.step(d1.act(&obs)).unwrap();
                let next = if step.done() {
                    env1.reset(None)
                } else {
                    step.obs
                };
                *output.lock().unwrap() = Some((obs, next));
                done.store(gen, Ordering::Release);
            }
        });
        let mut obs0 = env0.reset(Some(0));
        for gen in 1..=total {
            if gen == 201 {
                t = Instant::now();
            }
            *input.lock().unwrap() = obs1.take();
            go.store(gen, Ordering::Release);
            let step = env0.step(d0.act(&obs0)).unwrap();
            obs0 = if step.done() {
                env0.reset(None)
            } else {
                step.obs
            };
            while done.load(Ordering::Acquire) < gen {
                std::hint::spin_loop();
            }
            let (old, next) = output.lock().unwrap().take().unwrap();
            drop(old);
            obs1 = Some(next);
        }
    });
    (2 * STEPS) as f64 / t.elapsed().as_secs_f64()
}

fn main() {
    let name = std::env::args().nth(1).unwrap_or_else(|| "austria".into());
    let track = Arc::new(Track::load(&name).unwrap());
    let only = std::env::args().nth(2);
    let mut configs = Vec::new();
    for variant in ["own", "shared", "inplace", "sync", "vecenv", "into", "team"] {
        if only
            .as_deref()
            .is_some_and(|o| !o.split(',').any(|v| v == variant))
        {
            continue;
        }
        for threads in [1, 2] {
            // `own` on one thread is the reference; `team` needs two.
            let reference_or_single_team = threads == 1 && (variant == "team" || variant == "own");
            if !reference_or_single_team {
                configs.push((variant, threads));
            }
        }
    }
    let run = |variant: &str, threads: usize| match variant {
        "team" => team_round(&track),
        "vecenv" => vec_env_round(threads, &track, false),
        "into" => vec_env_round(threads, &track, true),
        _ => round(variant, threads, &name, &track),
    };
    // The host's speed drifts by up to 2x over minutes, so every round measures the reference
    // (`own`, one thread) right before each configuration and the ratio is taken per round.
    let mut rates = vec![Vec::new(); configs.len()];
    let mut ratios = vec![Vec::new(); configs.len()];
    let rounds: usize = std::env::args()
        .nth(3)
        .map_or(5, |r| r.parse().expect("ROUNDS"));
    for _ in 0..rounds {
        for (k, &(variant, threads)) in configs.iter().enumerate() {
            let one = run("own", 1);
            let r = run(variant, threads);
            rates[k].push(r);
            ratios[k].push(r / one);
        }
    }
    let median = |v: &mut Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    for (k, &(variant, threads)) in configs.iter().enumerate() {
        let rounds: Vec<f64> = ratios[k]
            .iter()
            .map(|v| (v * 100.0).round() / 100.0)
            .collect();
        println!(
            "{variant:>7} {threads} thread(s): {:>7.0} agent steps/s, {:.2}x one thread (per-round ratios {rounds:?})",
            median(&mut rates[k]),
            median(&mut ratios[k]),
        );
    }
}
