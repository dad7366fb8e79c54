//! What a trained world model believes about the motor: from the posterior states of replayed
//! batches, imagines `H` steps with the actor's steering but the motor held at a fixed value,
//! and prints the imagined rewards, the discount head's survival `Π γ_k`, the end value and the
//! λ-return for each motor value. A model that has learned the car prefers a higher motor where
//! the track is free; one whose actor collapsed onto the lowest motor shows why.
//!
//! Usage: `cargo run --release -p dreamer-agent --example probe_motor -- RUN_OR_CHECKPOINT
//! [--track austria] [--batches 4]`

use std::sync::Arc;

use dreamer_agent::behavior::{lambda_returns, select_starts};
use dreamer_agent::{checkpoint, Agent};
use nn::{concat_rows, Tape, Tensor};
use racing_sim::Track;
use rand::SeedableRng;

fn main() -> anyhow::Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let Some(path) = args.first() else {
        anyhow::bail!("usage: probe_motor RUN_OR_CHECKPOINT [--track NAME] [--batches N]");
    };
    let flag = |name: &str| {
        args.iter()
            .position(|a| a == name)
            .and_then(|i| args.get(i + 1))
            .cloned()
    };
    let track = Arc::new(Track::load(
        &flag("--track").unwrap_or_else(|| "austria".into()),
    )?);
    let batches: usize = flag("--batches").map_or(Ok(4), |v| v.parse())?;
    let ckpt = checkpoint::resolve(std::path::Path::new(path))?;
    let config = checkpoint::config(&ckpt)?;
    let mut agent = Agent::new(&config, track, 0)?;
    checkpoint::load_weights(&ckpt, &mut agent, false)?;
    let (_, replay) = checkpoint::load_state(&ckpt)?;
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
    let (wm, behavior) = (&agent.world_model, &agent.behavior);
    let h = behavior.horizon;
    let scale = config.train.reward_scale;
    println!(
        "{}: {} replay steps, horizon {h}",
        ckpt.display(),
        replay.steps()
    );
    println!("motor (actor)  reward/step  survival  end value  λ-return (simulator units)");
    for motor in [-1.0f32, -0.5, 0.0, 0.5, 1.0] {
        let mut sums = [0.0f64; 4];
        let mut rows = 0usize;
        for _ in 0..batches {
            let batch = agent.sample_batch(&replay, &mut rng)?;
            let tape = Tape::inference(&agent.store);
            let model = wm.loss(&tape, &batch, &mut rng)?;
            let (start, _) = select_starts(
                &model.observed.flatten(),
                &batch.live_rows(),
                behavior.max_starts,
                &mut rng,
            );
            let n = start.deter.dims()[0];
            let states = wm.rssm.imagine(
                &start,
                h,
                |_, s| {
                    let steer = behavior.actor.dist(s.feature()).mode().value();
                    let mut a = steer.data().to_vec();
                    for row in a.chunks_exact_mut(2) {
                        row[0] = motor;
                    }
                    tape.constant(Tensor::from_vec(a, [n, 2]))
                },
                &mut rng,
            );
            let feats = concat_rows(&states.iter().map(|s| s.feature()).collect::<Vec<_>>());
            let (reward, discount, value) = (
                wm.reward.forward(feats),
                wm.discount(feats),
                behavior.value.forward(feats),
            );
            fn steps<'t>(v: nn::Var<'t>, h: usize, n: usize) -> Vec<nn::Var<'t>> {
                (0..h).map(|t| v.slice_rows(t * n, n)).collect()
            }
            let ret = lambda_returns(
                &steps(reward, h, n),
                &steps(discount, h, n),
                &steps(value, h, n),
                behavior.lambda,
            );
            let (r, d, v) = (reward.value(), discount.value(), value.value());
            for i in 0..n {
                let mut survive = 1.0f64;
                for t in 0..h {
                    sums[0] += f64::from(r.data()[t * n + i]) / h as f64;
                    survive *= f64::from(d.data()[t * n + i]);
                }
                sums[1] += survive;
                sums[2] += f64::from(v.data()[(h - 1) * n + i]);
                sums[3] += f64::from(ret[0].value().data()[i]);
            }
            rows += n;
        }
        let m = |k: usize, s: f32| sums[k] / rows as f64 / f64::from(s);
        println!(
            "{motor:>13.1}  {:>11.4}  {:>8.4}  {:>9.3}  {:>8.3}",
            m(0, scale),
            m(1, 1.0),
            m(2, scale),
            m(3, scale)
        );
    }
    Ok(())
}
