//! Table 5's classical drivers, evaluated with the paper's protocol when the table is made.

use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};

use anyhow::Context;
use eval::{EvalProtocol, Evaluation};
use racing_sim::{EnvParams, Track};

use crate::classical::{driver, CONTROLLERS};

/// One classical evaluation.
pub(super) struct Detail {
    /// The driver.
    pub policy_key: &'static str,
    /// The track's name.
    pub track: String,
    /// Its evaluation.
    pub result: Evaluation,
}

/// Evaluates every classical driver on every track, the (driver, track) pairs spread over the
/// machine's cores (the drivers are built inside the workers: they need not be `Send`).
pub(super) fn evaluate_classical(
    protocol: &EvalProtocol,
    tracks: &[Arc<Track>],
) -> anyhow::Result<Vec<Detail>> {
    let jobs: Vec<(usize, &'static str)> = (0..tracks.len())
        .flat_map(|t| CONTROLLERS.iter().map(move |&c| (t, c)))
        .collect();
    let next = AtomicUsize::new(0);
    let results = Mutex::new(Vec::new());
    let workers = std::thread::available_parallelism()
        .map_or(1, |n| n.get())
        .min(jobs.len());
    // Plain references, so the `move` closures below copy them instead of borrowing locals.
    let (jobs, next, results_ref) = (&jobs, &next, &results);
    std::thread::scope(|s| -> anyhow::Result<()> {
        let mut handles = Vec::new();
        for _ in 0..workers {
            handles.push(s.spawn(move || -> anyhow::Result<()> {
                while let Some(&(t, controller)) = jobs.get(next.fetch_add(1, Ordering::Relaxed)) {
                    let track = &tracks[t];
                    let env_params = EnvParams::default();
                    let mut policy = driver(controller, track, &env_params.vehicle)?;
                    let result = protocol
                        .evaluate(track.clone(), &env_params, policy.as_mut())
                        .with_context(|| format!("{controller} on {}", track.name))?;
                    eprintln!(
                        "{controller} on {}: progress {:.3}",
                        track.name, result.aggregate.progress.mean
                    );
                    results_ref
                        .lock()
                        .expect("no worker panicked")
                        .push(Detail {
                            policy_key: controller,
                            track: track.name.clone(),
                            result,
                        });
                }
                Ok(())
            }));
        }
        for h in handles {
            h.join().expect("evaluation worker panicked")?;
        }
        Ok(())
    })?;
    let mut results = results.into_inner().expect("no worker panicked");
    // Table order, independent of which worker finished first.
    let key = |d: &Detail| {
        (
            tracks.iter().position(|t| t.name == d.track),
            CONTROLLERS.iter().position(|&c| c == d.policy_key),
        )
    };
    results.sort_by_key(key);
    Ok(results)
}
