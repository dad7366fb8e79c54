//! Times the agent's parts on a real replay: one training step (batch sampling, world model,
//! imagination, three backward passes, Adam) and one policy step (scan in → action out).
//!
//! Usage: `cargo run --release -p dreamer-agent --example bench_agent -- [--config cpu]
//! [--set key=value]... [--steps 10] [--threads N] [--track austria]`

use std::sync::Arc;
use std::time::Instant;

use classical::FollowTheGap;
use dreamer_agent::replay::{Episode, Replay};
use dreamer_agent::{Agent, DreamerConfig};
use eval::{ActMode, Stochastic};
use racing_sim::{EpisodeMode, Policy, RacingEnv, Track};
use rand::SeedableRng;

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(|a, b| a.partial_cmp(b).unwrap());
    v[v.len() / 2]
}

fn main() -> anyhow::Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let (mut config, mut sets, mut steps, mut track) =
        ("cpu".to_string(), vec![], 10, "austria".to_string());
    if !args.iter().any(|a| a == "--no-mallopt") {
        nn::reuse_freed_memory();
    }
    nn::flush_subnormals();
    let mut profile = false;
    let mut i = 0;
    while i < args.len() {
        let v = args.get(i + 1).cloned().unwrap_or_default();
        match args[i].as_str() {
            "--config" => config = v,
            "--set" => sets.push(v),
            "--steps" => steps = v.parse()?,
            "--threads" => nn::threads::set_threads(v.parse()?),
            "--track" => track = v,
            "--no-mallopt" => i -= 1,
            "--profile" => {
                profile = true;
                i -= 1;
            }
            other => anyhow::bail!("unknown argument {other}"),
        }
        i += 2;
    }
    let cfg = DreamerConfig::load(&config, &sets)?;
    let track = Arc::new(Track::load(&track)?);
    let mut agent = Agent::new(&cfg, track.clone(), 0)?;
    let [wm, actor, value] = agent.param_counts();
    println!(
        "config {config} {sets:?}: obs {}, cell {:?}, div {:?}; params world model {wm}, actor {actor}, value {value}",
        cfg.model.obs.name(), cfg.rssm.cell, cfg.rssm.divergence
    );

    // A replay of follow-the-gap episodes.
    let mut env = RacingEnv::new(track, cfg.env.clone(), EpisodeMode::Train)?;
    let mut replay = Replay::new(cfg.env.lidar.n_rays, 1 << 30);
    let mut ftg = FollowTheGap::default().with_vehicle(&cfg.env.vehicle);
    for k in 0..4 {
        let mut obs = env.reset(Some(k));
        let mut ep = Episode::default();
        ep.push(&obs.scan, obs.pose, [0.0; 2], 0.0, false);
        loop {
            let a = ftg.act(&obs);
            let s = env.step(a)?;
            ep.push(&s.obs.scan, s.obs.pose, a, s.reward, s.terminated);
            obs = s.obs;
            if s.terminated || s.truncated {
                break;
            }
        }
        replay.add(ep);
    }
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
    agent.profiling = profile;
    let (mut t_batch, mut t_train) = (vec![], vec![]);
    for _ in 0..steps {
        let t0 = Instant::now();
        let batch = agent.sample_batch(&replay, &mut rng)?;
        let t1 = Instant::now();
        agent.train_step(&batch, true, &mut rng)?;
        t_batch.push((t1 - t0).as_secs_f64() * 1e3);
        t_train.push(t1.elapsed().as_secs_f64() * 1e3);
    }
    println!(
        "train step: batch {:.1} ms + update {:.1} ms (median of {steps}, {} threads)",
        median(t_batch),
        median(t_train),
        nn::threads::threads()
    );

    if profile {
        let mut ops: Vec<_> = agent.profile().iter().collect();
        ops.sort_by(|a, b| {
            (b.1.forward_s + b.1.backward_s).total_cmp(&(a.1.forward_s + a.1.backward_s))
        });
        for (op, t) in ops.iter().take(15) {
            println!(
                "  {op:<18} {:>6} calls  fwd {:>8.1} ms  bwd {:>8.1} ms",
                t.calls / steps,
                t.forward_s * 1e3 / steps as f64,
                t.backward_s * 1e3 / steps as f64
            );
        }
    }
    agent.set_act_mode(ActMode::Mode);
    let obs = env.reset(Some(0));
    let mut lat = vec![];
    agent.reset();
    for _ in 0..2000 {
        let t0 = Instant::now();
        std::hint::black_box(agent.act(&obs));
        lat.push(t0.elapsed().as_secs_f64() * 1e3);
    }
    println!(
        "policy step (scan in → action out): {:.3} ms median",
        median(lat)
    );
    Ok(())
}
