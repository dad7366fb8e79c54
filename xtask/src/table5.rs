//! `cargo xtask table5`: the paper's Table 5 with our numbers beside the paper's.
//!
//! Every row of the paper's table is listed; methods this project has not built yet are marked
//! "not implemented" with empty cells for our numbers. The Dreamer rows that are points of the
//! ablation grid (DreamerV1 + lidar / lidaroccupancy, the proposed method) take their numbers
//! from the seed-0 runs of `cargo xtask ablate` where those exist. Our classical drivers are evaluated with
//! the paper's protocol and added below the paper's rows. Writes `table5.md` and `table5.csv` to
//! the output directory.
//!
//! Flags: `--budget STEPS` (training budget of learning methods), `--only FAMILIES` (comma list of
//! classical, dreamer, model-based, model-free, proposed: which methods to run), `--episodes N`
//! (default 5), `--out-dir DIR` (default `experiments/results`), `--ablate-dir DIR` (default
//! `experiments/results/ablate`: where Figure 7 finds the curves of the learning methods that are
//! ablation runs; see [`crate::figure7`]). Figure 7 is written beside the tables where any
//! method has a curve.

use std::path::PathBuf;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Instant;

use anyhow::{bail, Context};
use eval::{peak, CurvePoint, EvalProtocol, Evaluation};
use racing_sim::{EnvParams, Track};

use crate::classical::{driver, CONTROLLERS, TRACKS};
use crate::cli::Flags;

/// The paper's Table 5 as data (numbers as printed, without thousands separators).
const PAPER: &str = include_str!("../../experiments/paper/table5.csv");

/// Method families, the values of `--only`.
const FAMILIES: [&str; 5] = [
    "classical",
    "dreamer",
    "model-based",
    "model-free",
    "proposed",
];

/// One method's cell for one track: step at peak and progress at peak, as text.
#[derive(Clone, Default)]
struct Cell {
    step: String,
    progress: String,
}

/// One row of the output table.
struct Row {
    method: String,
    family: &'static str,
    status: &'static str,
    /// Ours per track, `None` when not measured.
    ours: [Option<Cell>; 3],
    /// The paper's per track, `None` for methods the paper does not report.
    paper: [Option<Cell>; 3],
}

/// The family of a method of the paper's table.
fn family(method: &str) -> &'static str {
    match method {
        m if m.starts_with("dreamer") => "dreamer",
        "mbpo" | "pilco" => "model-based",
        "d4pg" | "mpo" | "ppo" | "sac" => "model-free",
        "proposed method" => "proposed",
        _ => "other",
    }
}

/// Parses [`PAPER`] into rows without our numbers.
fn paper_rows() -> anyhow::Result<Vec<Row>> {
    let mut rows = Vec::new();
    for (i, line) in PAPER.lines().enumerate().skip(1) {
        let f: Vec<&str> = line.split(',').map(str::trim).collect();
        if f.len() != 7 {
            bail!("experiments/paper/table5.csv:{}: expected 7 fields", i + 1);
        }
        let cell = |t: usize| {
            Some(Cell {
                step: f[1 + 2 * t].to_string(),
                progress: f[2 + 2 * t].to_string(),
            })
        };
        rows.push(Row {
            method: f[0].to_string(),
            family: family(f[0]),
            status: "not implemented",
            ours: [None, None, None],
            paper: [cell(0), cell(1), cell(2)],
        });
    }
    Ok(rows)
}

/// Runs the task with the arguments after `table5`.
pub fn run(args: &[String]) -> anyhow::Result<()> {
    let flags = Flags::parse(
        args,
        &["budget", "only", "episodes", "out-dir", "ablate-dir"],
        &[],
    )?;
    let budget = flags
        .value("budget")
        .map(|v| v.parse::<u64>().with_context(|| format!("--budget {v}")))
        .transpose()?;
    let episodes: usize = flags.parsed("episodes", 5)?;
    let out_dir = PathBuf::from(flags.value("out-dir").unwrap_or("experiments/results"));
    let only: Vec<String> = match flags.value("only") {
        Some(v) => v.split(',').map(|s| s.trim().to_string()).collect(),
        None => FAMILIES.iter().map(|s| s.to_string()).collect(),
    };
    if let Some(bad) = only.iter().find(|f| !FAMILIES.contains(&f.as_str())) {
        bail!(
            "--only: unknown family {bad:?}; known: {}",
            FAMILIES.join(", ")
        );
    }
    let protocol = EvalProtocol {
        episodes,
        ..EvalProtocol::default()
    };
    protocol.validate()?;

    let start = Instant::now();
    let mut rows = paper_rows()?;
    let mut details = Vec::new();
    if only.iter().any(|f| f == "classical") {
        let evaluations = evaluate_classical(&protocol)?;
        for controller in CONTROLLERS {
            let mut ours: [Option<Cell>; 3] = Default::default();
            for (t, track) in TRACKS.iter().enumerate() {
                let e = evaluations
                    .iter()
                    .find(|e| e.policy_key == controller && e.track == *track)
                    .context("missing evaluation")?;
                // One evaluation at step 0: a driver that does not learn peaks there.
                let p = peak(&[CurvePoint {
                    step: 0,
                    progress: e.result.aggregate.progress.mean as f32,
                }])
                .context("non-finite progress")?;
                ours[t] = Some(Cell {
                    step: p.step.to_string(),
                    progress: format!("{:.4}", p.progress),
                });
            }
            rows.push(Row {
                method: controller.to_string(),
                family: "classical",
                status: "evaluated",
                ours,
                paper: [None, None, None],
            });
        }
        details = evaluations;
    }
    // The Dreamer rows that are ablation grid points, from the runs `cargo xtask ablate` made.
    let ablate_dir = PathBuf::from(
        flags
            .value("ablate-dir")
            .unwrap_or("experiments/results/ablate"),
    );
    let learned = crate::figure7::from_ablate(&ablate_dir)?;
    for m in &learned {
        let Some(row) = rows.iter_mut().find(|r| r.method == m.method) else {
            continue;
        };
        for (t, curve) in m.curves.iter().enumerate() {
            if let Some(p) = peak(curve) {
                row.ours[t] = Some(Cell {
                    step: p.step.to_string(),
                    progress: format!("{:.4}", p.progress),
                });
                row.status = "trained (ablate runs, seed 0)";
            }
        }
    }
    let wall = start.elapsed().as_secs_f64();

    std::fs::create_dir_all(&out_dir).with_context(|| format!("creating {}", out_dir.display()))?;
    let md = markdown(&rows, &details, &protocol, budget, &only, wall);
    let md_path = out_dir.join("table5.md");
    std::fs::write(&md_path, &md).with_context(|| format!("writing {}", md_path.display()))?;
    let csv_path = out_dir.join("table5.csv");
    std::fs::write(&csv_path, csv(&rows))
        .with_context(|| format!("writing {}", csv_path.display()))?;
    let figure = crate::figure7::write(&out_dir, &learned)?;
    print!("{md}");
    match figure.first() {
        Some(svg) => eprintln!("wrote Figure 7: {} (and PNG)", svg.display()),
        None => eprintln!(
            "no Figure 7: no learning curve under {} (classical drivers do not learn)",
            ablate_dir.display()
        ),
    }
    eprintln!(
        "wrote {} and {} in {wall:.1} s",
        md_path.display(),
        csv_path.display()
    );
    Ok(())
}

/// One classical evaluation.
struct Detail {
    policy_key: &'static str,
    track: &'static str,
    result: Evaluation,
}

/// Evaluates every classical driver on every track, the (driver, track) pairs spread over the
/// machine's cores (the drivers are built inside the workers: they need not be `Send`).
fn evaluate_classical(protocol: &EvalProtocol) -> anyhow::Result<Vec<Detail>> {
    let tracks: Vec<Arc<Track>> = TRACKS
        .iter()
        .map(|n| {
            Track::load(n)
                .map(Arc::new)
                .with_context(|| format!("loading track {n}"))
        })
        .collect::<anyhow::Result<_>>()?;
    let jobs: Vec<(usize, &'static str)> = (0..TRACKS.len())
        .flat_map(|t| CONTROLLERS.iter().map(move |&c| (t, c)))
        .collect();
    let next = AtomicUsize::new(0);
    let results = Mutex::new(Vec::new());
    let workers = std::thread::available_parallelism()
        .map_or(1, |n| n.get())
        .min(jobs.len());
    // Plain references, so the `move` closures below copy them instead of borrowing locals.
    let (jobs, next, results_ref, tracks) = (&jobs, &next, &results, &tracks);
    std::thread::scope(|s| -> anyhow::Result<()> {
        let mut handles = Vec::new();
        for _ in 0..workers {
            handles.push(s.spawn(move || -> anyhow::Result<()> {
                while let Some(&(t, controller)) = jobs.get(next.fetch_add(1, Ordering::Relaxed)) {
                    let track = &tracks[t];
                    let mut policy = driver(controller, track)?;
                    let result = protocol
                        .evaluate(track.clone(), &EnvParams::default(), policy.as_mut())
                        .with_context(|| format!("{controller} on {}", TRACKS[t]))?;
                    eprintln!(
                        "{controller} on {}: progress {:.3}",
                        TRACKS[t], result.aggregate.progress.mean
                    );
                    results_ref
                        .lock()
                        .expect("no worker panicked")
                        .push(Detail {
                            policy_key: controller,
                            track: TRACKS[t],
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
            TRACKS.iter().position(|&t| t == d.track),
            CONTROLLERS.iter().position(|&c| c == d.policy_key),
        )
    };
    results.sort_by_key(key);
    Ok(results)
}

/// `2963040` → `2,963,040` (as the paper prints step counts); other text unchanged.
fn thousands(s: &str) -> String {
    if s.is_empty() || !s.bytes().all(|b| b.is_ascii_digit()) {
        return s.to_string();
    }
    // Groups of three from the right.
    let rev: Vec<char> = s.chars().rev().collect();
    let groups: Vec<String> = rev.chunks(3).map(|g| g.iter().rev().collect()).collect();
    groups.into_iter().rev().collect::<Vec<_>>().join(",")
}

fn markdown(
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
    for t in ["Austria", "Columbia", "Treitlstrasse"] {
        s += &format!(
            " {t} step (ours) | {t} step (paper) | {t} progress (ours) | {t} progress (paper) |"
        );
    }
    s += "\n|---|---|---|";
    s += &"---:|".repeat(12);
    s += "\n";
    let text = |c: &Option<Cell>, step: bool| match c {
        Some(c) if step => thousands(&c.step),
        Some(c) => c.progress.clone(),
        None => "–".to_string(),
    };
    for r in rows {
        s += &format!("| {} | {} | {} |", r.method, r.family, r.status);
        for t in 0..3 {
            s += &format!(
                " {} | {} | {} | {} |",
                text(&r.ours[t], true),
                text(&r.paper[t], true),
                text(&r.ours[t], false),
                text(&r.paper[t], false)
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
         - The classical drivers do not learn: their progress at peak is their one evaluation, and \
         their step at peak is 0 by definition. Pure pursuit, vector pursuit and the MPC are \
         state-based (they read the pose and follow the centreline), so they are references, not \
         like-for-like competitors of the LiDAR agents (see docs/classical.md).\n\
         - \"not implemented\": the method is not built in this project yet. Only the paper's \
         numbers are shown; nothing is estimated in their place.\n\
         - Training budget (`--budget`): {}; it applies to learning methods only, none of which \
         ran.\n\
         - Families run (`--only`): {}. Wall time of the evaluations: {wall:.1} s.\n",
        protocol.episodes,
        protocol.time_limit,
        protocol.seed,
        protocol.seed + protocol.episodes as u64 - 1,
        budget.map_or("not set".to_string(), |b| format!("{b} steps")),
        only.join(", "),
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

fn csv(rows: &[Row]) -> String {
    let mut s = String::from("method,family,status");
    for t in TRACKS {
        s += &format!(
            ",{t}_step_at_peak,{t}_progress_at_peak,{t}_paper_step_at_peak,{t}_paper_progress_at_peak"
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
        for t in 0..3 {
            s += &format!(
                ",{},{},{},{}",
                field(&r.ours[t], true),
                field(&r.ours[t], false),
                field(&r.paper[t], true),
                field(&r.paper[t], false)
            );
        }
        s += "\n";
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paper_table_has_every_row_in_order() {
        let rows = paper_rows().unwrap();
        let names: Vec<&str> = rows.iter().map(|r| r.method.as_str()).collect();
        assert_eq!(
            names,
            [
                "dreamerv1+lidar",
                "dreamerv1+lidaroccupancy",
                "dreamerv2+lidar",
                "dreamerv2+lidaroccupancy",
                "dreamerv3+lidar",
                "dreamerv3+lidaroccupancy",
                "mbpo",
                "pilco",
                "d4pg",
                "mpo",
                "ppo",
                "sac",
                "proposed method",
            ]
        );
        assert!(rows.iter().all(|r| r.family != "other"));
        assert!(rows.iter().all(|r| r.ours.iter().all(Option::is_none)));
        let austria = rows[0].paper[0].as_ref().unwrap();
        assert_eq!(
            (austria.step.as_str(), austria.progress.as_str()),
            ("2963040", "1.1557")
        );
    }

    #[test]
    fn step_counts_get_thousands_separators() {
        assert_eq!(thousands("2963040"), "2,963,040");
        assert_eq!(thousands("260280"), "260,280");
        assert_eq!(thousands("0"), "0");
        assert_eq!(thousands("1.3090"), "1.3090");
    }
}
