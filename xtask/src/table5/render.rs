//! Table 5 as Markdown and CSV.

use eval::EvalProtocol;

use super::cells::{Cell, Row};
use super::classical::Detail;

/// `austria` → `Austria`, for column titles.
pub(super) fn title_case(name: &str) -> String {
    let mut c = name.chars();
    c.next()
        .map_or_else(String::new, |f| f.to_uppercase().chain(c).collect())
}

pub(super) fn markdown(
    tracks: &[String],
    rows: &[Row],
    details: &[Detail],
    protocol: &EvalProtocol,
    budget: Option<u64>,
    only: &[String],
    wall: f64,
) -> String {
    let mut s = String::from("# Table 5: comparison with other reinforcement learning models\n\n");
    s += "Each track: step at peak and progress at peak, ours beside the paper's.\n\n";
    s += "| method | family | status |";
    for t in tracks.iter().map(|t| title_case(t)) {
        s += &format!(
            " {t} step (ours) | {t} step (paper) | {t} progress (ours) | {t} progress (paper) | {t} progress (racecar_gym) |"
        );
    }
    s += "\n|---|---|---|";
    s += &"---:|".repeat(5 * tracks.len());
    s += "\n";
    let text = |c: &Option<Cell>, step: bool| match c {
        Some(c) if step => c.step_text(),
        Some(c) => c.progress_text(),
        None => "–".to_string(),
    };
    for r in rows {
        s += &format!("| {} | {} | {} |", r.method, r.family, r.status);
        for t in 0..tracks.len() {
            s += &format!(
                " {} | {} | {} | {} | {} |",
                text(&r.ours[t], true),
                text(&r.paper[t], true),
                text(&r.ours[t], false),
                text(&r.paper[t], false),
                r.racecar_gym[t]
                    .as_ref()
                    .map_or("–".to_string(), |g| g.text())
            );
        }
        s += "\n";
    }
    s += &format!(
        "\nNotes\n\n\
         - Protocol: {} evaluation episodes per driver and track, {} s each, from the grid start \
         (pole position), seeds {}..{} (they seed the LiDAR noise). An episode's progress is the \
         maximum of laps + lap fraction; an evaluation's progress is its mean over the episodes.\n\
         - *Progress at peak* is the best evaluation progress of a run, *step at peak* the \
         environment steps of training when it was first reached.\n\
         - *Progress (racecar_gym)*: the seed-0 run's shipped policy (its last checkpoint, acting \
         with the actor's mean) driven in PyBullet's racecar_gym by \
         `experiments/fidelity/policy_transfer.py` from racecar_gym's grid start, 40 s, the \
         episode ending at the first wall contact, with the episodes that crashed \
         (`experiments/fidelity/data/transfer_*.json`, docs/fidelity.md). It is not the peak: \
         compare it with the same policy's racing-sim numbers there.\n\
         - Our learned cells are over seeds: `(n=k)` is the number of seeds, and where k >= 2 the \
         cell is the mean of the seeds' peaks ± half the width of its 95 % percentile-bootstrap \
         interval ({} resamples of the seeds; `eval::stats`). A cell's seeds are the seed-0 run \
         and the runs beside it of the same method and track with an identical `config.toml`, the \
         newest per seed. With one seed there is no interval.\n\
         - The classical drivers do not learn: their progress at peak is their one evaluation, and \
         their step at peak is 0 by definition. Pure pursuit, vector pursuit and the MPC are \
         state-based (they read the pose and follow the centreline), so they are references, not \
         like-for-like competitors of the LiDAR agents (see docs/classical.md). They are \
         evaluated when the table is made, so in the default simulator; each learned cell comes \
         from the simulator its run names in the list at the end.\n\
         - \"not implemented\": the method is not built in this project yet; \"not run\": it is \
         built, but no run of it was found (see `cargo xtask ablate`, and `model-free train` for \
         the model-free rows). Only the paper's numbers \
         are shown for both; nothing is estimated in their place.\n\
         - Training budget (`--budget`): {}. With a budget, the learned rows of the families \
         run (dreamer, proposed, model-free) are trained first, seed 0 on each track \
         (`--train-dir`); the other learned rows come from existing runs. All runs behind the \
         learned cells are listed at the end.\n\
         - Families run (`--only`): {}. Wall time of the evaluations: {wall:.1} s.\n\
         - {}\n",
        protocol.episodes,
        protocol.time_limit,
        protocol.seed,
        protocol.seed + protocol.episodes as u64 - 1,
        eval::stats::RESAMPLES,
        budget.map_or("not set".to_string(), |b| format!("{b} steps")),
        only.join(", "),
        eval::Provenance::capture(),
    );
    if !details.is_empty() {
        s += "\n## Classical drivers: evaluation details\n\n\
              | driver | track | progress mean (min–max) | collisions | laps | best lap (s) | mean speed (m/s) |\n\
              |---|---|---:|---:|---:|---:|---:|\n";
        for d in details {
            let a = &d.result.aggregate;
            s += &format!(
                "| {} | {} | {:.4} ({:.4}–{:.4}) | {}/{} | {} | {} | {:.2} |\n",
                d.policy_key,
                d.track,
                a.progress.mean,
                a.progress.min,
                a.progress.max,
                a.collisions,
                a.episodes,
                a.laps,
                a.best_lap_time
                    .map_or("–".to_string(), |t| format!("{t:.2}")),
                a.mean_speed
            );
        }
    }
    s
}

pub(super) fn csv(tracks: &[String], rows: &[Row]) -> String {
    let mut s = String::from("method,family,status");
    for t in tracks {
        s += &format!(
            ",{t}_step_at_peak,{t}_progress_at_peak,{t}_paper_step_at_peak,{t}_paper_progress_at_peak,\
             {t}_seeds,{t}_step_at_peak_ci95_half,{t}_progress_at_peak_ci95_half,\
             {t}_racecar_gym_progress,{t}_racecar_gym_crashes,{t}_racecar_gym_episodes"
        );
    }
    s += "\n";
    let field = |c: &Option<Cell>, step: bool| match c {
        Some(c) if step => c.step.clone(),
        Some(c) => c.progress.clone(),
        None => String::new(),
    };
    for r in rows {
        s += &format!("{},{},{}", r.method, r.family, r.status);
        for t in 0..tracks.len() {
            let ours = r.ours[t].as_ref();
            let number = |v: Option<f64>, digits: usize| {
                v.map_or(String::new(), |v| format!("{v:.digits$}"))
            };
            let gym = r.racecar_gym[t].as_ref();
            s += &format!(
                ",{},{},{},{},{},{},{},{},{},{}",
                field(&r.ours[t], true),
                field(&r.ours[t], false),
                field(&r.paper[t], true),
                field(&r.paper[t], false),
                ours.and_then(|c| c.seeds)
                    .map_or(String::new(), |n| n.to_string()),
                number(ours.and_then(|c| c.step_half), 0),
                number(ours.and_then(|c| c.progress_half), 4),
                number(gym.map(|g| g.progress), 4),
                gym.map_or(String::new(), |g| g.crashes.to_string()),
                gym.map_or(String::new(), |g| g.episodes.to_string()),
            );
        }
        s += "\n";
    }
    s
}
