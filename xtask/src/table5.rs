//! `cargo xtask table5`: the paper's Table 5 with our numbers beside the paper's.
//!
//! Every row of the paper's table is listed; methods this project has not built yet are marked
//! "not implemented", built methods without a run "not run", both with empty cells for our
//! numbers. The Dreamer rows that are points of the
//! ablation grid (DreamerV1 + lidar / lidaroccupancy, the proposed method) take their numbers
//! from the seed-0 runs of `cargo xtask ablate` where those exist; the model-free rows (PPO, SAC,
//! D4PG, MPO) from `model-free train` records. Our classical drivers are evaluated with
//! the paper's protocol and added below the paper's rows. Writes `table5.md` and `table5.csv` to
//! the output directory.
//!
//! Flags: `--tracks NAME|PATH,...` (default the paper's three; any shipped name or user map, see
//! `racing_track::TrackSource`, with `--start X,Y,YAW` for a ROS map; the paper's numbers appear in
//! the columns of its tracks), `--budget STEPS` (trains the learned rows of the families run,
//! `dreamer`, `proposed` and `model-free`, at that many agent steps first:
//! [`crate::table5_train`], with
//! `--train-dir DIR` (default `runs/table5`), `--jobs N`, `--threads N` per run (default 1 and 1),
//! `--reference` (the reference presets instead of the `-cpu` ones) and `--dry-run` (print the
//! runs, train nothing, write nothing)), `--only FAMILIES` (comma list of
//! classical, dreamer, model-based, model-free, proposed: which methods to run), `--episodes N`
//! (default 5), `--out-dir DIR` (default `experiments/results`), `--ablate-dir DIR` (default
//! `experiments/results/ablate`: where Figure 7 finds the curves of the learning methods that are
//! ablation runs; see [`crate::figure7`]), `--runs-dir DIR` (default
//! `experiments/results/dreamer`: training records that fill a learned cell no ablation run
//! covers, the newest seed-0 run per method and track; see [`crate::records`]),
//! `--model-free-dir DIR` (default `experiments/results/model-free`: the same for the model-free
//! rows, runs whose `config.toml` has `algo = "ppo" | "sac" | "d4pg" | "mpo"`). Learned steps are
//! simulator steps of 0.01 s, the paper's unit. Figure 7 is written beside the tables where any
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
use crate::figure7::MethodCurves;
use crate::records::{keep_newest, newest_seed0, Family, DREAMERV2, DREAMERV3, MODEL_FREE};
use crate::table5_train::{self as training, TrainTrack};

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
    /// Ours per column track, `None` when not measured.
    ours: Vec<Option<Cell>>,
    /// The paper's per column track, `None` for methods or tracks the paper does not report.
    paper: Vec<Option<Cell>>,
}

/// Dreamer methods of the paper's table that this project builds, whatever runs exist (the
/// model-free ones, built by the `model-free` crate, are [`MODEL_FREE`]).
const BUILT: [&str; 7] = [
    "dreamerv1+lidar",
    "dreamerv1+lidaroccupancy",
    "dreamerv2+lidar",
    "dreamerv2+lidaroccupancy",
    "dreamerv3+lidar",
    "dreamerv3+lidaroccupancy",
    "proposed method",
];

/// Whether this project builds `method` (a Dreamer row of [`BUILT`] or a model-free baseline of
/// [`MODEL_FREE`]).
fn is_built(method: &str) -> bool {
    BUILT.contains(&method) || MODEL_FREE.contains(&method)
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

/// Parses [`PAPER`] into rows without our numbers, with columns for `tracks` (the paper's cells
/// where a column is one of the paper's tracks).
fn paper_rows(tracks: &[String]) -> anyhow::Result<Vec<Row>> {
    let mut rows = Vec::new();
    for (i, line) in PAPER.lines().enumerate().skip(1) {
        let f: Vec<&str> = line.split(',').map(str::trim).collect();
        if f.len() != 7 {
            bail!("experiments/paper/table5.csv:{}: expected 7 fields", i + 1);
        }
        let cell = |name: &String| {
            let t = TRACKS.iter().position(|t| t == name)?;
            Some(Cell {
                step: f[1 + 2 * t].to_string(),
                progress: f[2 + 2 * t].to_string(),
            })
        };
        rows.push(Row {
            method: f[0].to_string(),
            family: family(f[0]),
            status: if is_built(f[0]) {
                "not run"
            } else {
                "not implemented"
            },
            ours: vec![None; tracks.len()],
            paper: tracks.iter().map(cell).collect(),
        });
    }
    Ok(rows)
}

/// With `--budget`, trains the learned rows `only` asks for (`dreamer`, `proposed`,
/// `model-free`) on `tracks` ([`crate::table5_train`]) and returns where their runs are; with
/// `--dry-run` only
/// prints their command lines. `None` when nothing is to be trained.
fn train_learned_rows(
    flags: &Flags,
    budget: Option<u64>,
    only: &[String],
    train_tracks: &[TrainTrack],
) -> anyhow::Result<Option<PathBuf>> {
    let Some(budget) = budget else {
        return Ok(None);
    };
    let dir = PathBuf::from(flags.value("train-dir").unwrap_or("runs/table5"));
    let planned = training::plan(only, train_tracks, flags.switch("reference"), &dir);
    if planned.is_empty() {
        return Ok(None);
    }
    let jobs: usize = flags.parsed("jobs", 1)?;
    let threads: usize = flags.parsed("threads", 1)?;
    for p in &planned {
        eprintln!(
            "{} on {}: {}",
            p.row.method,
            p.job.run.track,
            training::command_line(p, budget, threads)
        );
    }
    if flags.switch("dry-run") {
        eprintln!("{} runs (--dry-run: none started)", planned.len());
        return Ok(Some(dir));
    }
    let done = training::train(&planned, budget, (jobs, threads), &dir.join("logs"))?;
    eprintln!(
        "trained {} runs, {} already finished, {} failed",
        done.ran,
        done.skipped,
        done.failed.len()
    );
    for (log, why) in &done.failed {
        eprintln!("  failed: {why} (log: {})", log.display());
    }
    Ok(Some(dir))
}

/// Runs the task with the arguments after `table5`.
pub fn run(args: &[String]) -> anyhow::Result<()> {
    let flags = Flags::parse(
        args,
        &[
            "tracks",
            "start",
            "budget",
            "only",
            "episodes",
            "out-dir",
            "ablate-dir",
            "runs-dir",
            "model-free-dir",
            "train-dir",
            "jobs",
            "threads",
        ],
        &["reference", "dry-run"],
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
    // The shipped tracks need no start pose; a `--start` goes with the `--tracks` it names.
    let (specs, start): (Vec<String>, Option<&str>) = match flags.value("tracks") {
        None => (TRACKS.iter().map(|n| n.to_string()).collect(), None),
        Some(list) => (
            list.split(',').map(|s| s.trim().to_string()).collect(),
            flags.value("start"),
        ),
    };
    let tracks: Vec<Arc<Track>> = specs
        .iter()
        .map(|spec| crate::cli::load_track(spec, start))
        .collect::<anyhow::Result<_>>()?;
    let names: Vec<String> = tracks.iter().map(|t| t.name.clone()).collect();

    let train_tracks: Vec<TrainTrack> = tracks
        .iter()
        .zip(specs)
        .map(|(t, arg)| TrainTrack {
            name: t.name.clone(),
            arg,
            start: start.map(str::to_string),
        })
        .collect();
    let trained = train_learned_rows(&flags, budget, &only, &train_tracks)?;
    if flags.switch("dry-run") {
        return Ok(());
    }
    let start = Instant::now();
    let mut rows = paper_rows(&names)?;
    let mut details = Vec::new();
    if only.iter().any(|f| f == "classical") {
        let evaluations = evaluate_classical(&protocol, &tracks)?;
        for controller in CONTROLLERS {
            let mut ours = vec![None; names.len()];
            for (t, track) in names.iter().enumerate() {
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
                paper: vec![None; names.len()],
            });
        }
        details = evaluations;
    }
    let dirs = LearnedDirs {
        trained,
        ablate: PathBuf::from(
            flags
                .value("ablate-dir")
                .unwrap_or("experiments/results/ablate"),
        ),
        dreamer: PathBuf::from(
            flags
                .value("runs-dir")
                .unwrap_or("experiments/results/dreamer"),
        ),
        model_free: PathBuf::from(
            flags
                .value("model-free-dir")
                .unwrap_or("experiments/results/model-free"),
        ),
    };
    let learned = learned_curves(&dirs, &names)?;
    let sources = fill_learned(&mut rows, &learned, &names);
    let wall = start.elapsed().as_secs_f64();

    std::fs::create_dir_all(&out_dir).with_context(|| format!("creating {}", out_dir.display()))?;
    let mut md = markdown(&names, &rows, &details, &protocol, budget, &only, wall);
    md += &sources_markdown(&sources);
    let md_path = out_dir.join("table5.md");
    std::fs::write(&md_path, &md).with_context(|| format!("writing {}", md_path.display()))?;
    let csv_path = out_dir.join("table5.csv");
    std::fs::write(&csv_path, csv(&names, &rows))
        .with_context(|| format!("writing {}", csv_path.display()))?;
    let figure = crate::figure7::write(&out_dir, &learned, &names)?;
    print!("{md}");
    match figure.first() {
        Some(svg) => eprintln!("wrote Figure 7: {} (and PNG)", svg.display()),
        None => eprintln!(
            "no Figure 7: no learning curve under {}, {} or {} (classical drivers do not learn)",
            dirs.ablate.display(),
            dirs.dreamer.display(),
            dirs.model_free.display()
        ),
    }
    eprintln!(
        "wrote {} and {} in {wall:.1} s",
        md_path.display(),
        csv_path.display()
    );
    Ok(())
}

/// Where the learned rows' runs are.
struct LearnedDirs {
    /// `--train-dir`, when this invocation trained rows (`--budget`): newer runs there win.
    trained: Option<PathBuf>,
    /// `--ablate-dir`: `cargo xtask ablate`'s runs.
    ablate: PathBuf,
    /// `--runs-dir`: `dreamer train` records.
    dreamer: PathBuf,
    /// `--model-free-dir`: `model-free train` records.
    model_free: PathBuf,
}

/// The learned methods' curves on `tracks`: the Dreamer rows that are ablation grid points from
/// the runs `cargo xtask ablate` made, and where no ablate run covers a cell, the newest seed-0
/// `dreamer train` record of the method and track; the model-free rows (no ablate runs) from the
/// newest seed-0 `model-free train` record. Records under `--train-dir` (this invocation's
/// `--budget` runs) compete with the others by start time. Steps are simulator steps of 0.01 s.
fn learned_curves(dirs: &LearnedDirs, tracks: &[String]) -> anyhow::Result<Vec<MethodCurves>> {
    let mut learned = crate::figure7::from_ablate(&dirs.ablate, tracks)?;
    // The rows no ablation run covers, filled from records only: DreamerV2's and V3's, the
    // model-free.
    let record_only = DREAMERV2
        .iter()
        .chain(&DREAMERV3)
        .map(|m| (*m, "dreamer"))
        .chain(MODEL_FREE.iter().map(|m| (*m, "model-free")));
    let first_colour = learned.len();
    learned.extend(
        record_only
            .enumerate()
            .map(|(i, (method, family))| MethodCurves {
                method: method.to_string(),
                style: crate::figure7::style(first_colour + i, family),
                curves: vec![Vec::new(); tracks.len()],
                dirs: vec![None; tracks.len()],
                synthetic: false,
            }),
    );
    // Each family's records directory, then the runs `--budget` trained: the newest run of a
    // method and track wins.
    let mut records = Vec::new();
    for (root, family) in [
        (&dirs.dreamer, Family::Dreamer),
        (&dirs.model_free, Family::ModelFree),
    ] {
        for dir in std::iter::once(root).chain(dirs.trained.as_ref()) {
            for r in newest_seed0(dir, tracks, family)? {
                keep_newest(&mut records, r);
            }
        }
    }
    for m in &mut learned {
        for (t, track) in tracks.iter().enumerate() {
            if !m.curves[t].is_empty() {
                continue;
            }
            if let Some(r) = records
                .iter()
                .find(|r| r.method == m.method && &r.track == track)
            {
                m.curves[t] = r.curve.clone();
                m.dirs[t] = Some(r.dir.clone());
            }
        }
    }
    Ok(learned)
}

/// Fills the rows of the `learned` methods with their peaks (status "trained (seed 0)" where a
/// track has one) and returns the runs behind the cells.
fn fill_learned(rows: &mut [Row], learned: &[MethodCurves], tracks: &[String]) -> Vec<Source> {
    let mut sources = Vec::new();
    for m in learned {
        for ((dir, curve), track) in m.dirs.iter().zip(&m.curves).zip(tracks) {
            if let Some(dir) = dir {
                sources.push(Source {
                    method: m.method.clone(),
                    track: track.clone(),
                    dir: dir.clone(),
                    curve: curve.clone(),
                });
            }
        }
        let Some(row) = rows.iter_mut().find(|r| r.method == m.method) else {
            continue;
        };
        for (t, curve) in m.curves.iter().enumerate() {
            if let Some(p) = peak(curve) {
                row.ours[t] = Some(Cell {
                    step: p.step.to_string(),
                    progress: format!("{:.4}", p.progress),
                });
                row.status = "trained (seed 0)";
            }
        }
    }
    sources
}

/// Where a learned row's cell comes from.
struct Source {
    method: String,
    track: String,
    dir: PathBuf,
    /// Its evaluations, in simulator steps of 0.01 s.
    curve: Vec<CurvePoint>,
}

/// The learned cells' runs: which directory, how long it trained, its peak.
fn sources_markdown(sources: &[Source]) -> String {
    if sources.is_empty() {
        return String::new();
    }
    let mut s = String::from(
        "\n## Learned methods: the runs behind the numbers\n\n\
         Steps are simulator steps of 0.01 s, the paper's unit: each run's agent steps times its \
         `env.action_repeat` (and `env.physics_dt` / 0.01 s); racing_dreamer counts 4 per agent \
         step at its action repeat 4, this simulator's default is 3. These are short CPU runs, \
         not the paper's training budget.\n\n\
         The simulator column names the car and walls a run was trained in: `f1tenth_gym, raster` is \
         this simulator's first version (5 m/s, 0.42 rad, raster walls), made before the racecar_gym \
         calibration (docs/fidelity.md), and is not the paper's task.\n\n\
         | method | track | run | simulator | evaluations | trained to (sim steps) | progress at peak | step at peak (sim steps) |\n\
         |---|---|---|---|---:|---:|---:|---:|\n",
    );
    for src in sources {
        let last = src.curve.last().map_or(0, |p| p.step);
        let (progress, step) = peak(&src.curve).map_or(("–".into(), "–".into()), |p| {
            (format!("{:.4}", p.progress), thousands(&p.step.to_string()))
        });
        s += &format!(
            "| {} | {} | `{}` | {} | {} | {} | {progress} | {step} |\n",
            src.method,
            src.track,
            src.dir.display(),
            crate::records::simulator_of(&src.dir),
            src.curve.len(),
            thousands(&last.to_string()),
        );
    }
    s
}

/// One classical evaluation.
struct Detail {
    policy_key: &'static str,
    track: String,
    result: Evaluation,
}

/// Evaluates every classical driver on every track, the (driver, track) pairs spread over the
/// machine's cores (the drivers are built inside the workers: they need not be `Send`).
fn evaluate_classical(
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

/// `austria` → `Austria`, for column titles.
fn title_case(name: &str) -> String {
    let mut c = name.chars();
    c.next()
        .map_or_else(String::new, |f| f.to_uppercase().chain(c).collect())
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
            " {t} step (ours) | {t} step (paper) | {t} progress (ours) | {t} progress (paper) |"
        );
    }
    s += "\n|---|---|---|";
    s += &"---:|".repeat(4 * tracks.len());
    s += "\n";
    let text = |c: &Option<Cell>, step: bool| match c {
        Some(c) if step => thousands(&c.step),
        Some(c) => c.progress.clone(),
        None => "–".to_string(),
    };
    for r in rows {
        s += &format!("| {} | {} | {} |", r.method, r.family, r.status);
        for t in 0..tracks.len() {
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

fn csv(tracks: &[String], rows: &[Row]) -> String {
    let mut s = String::from("method,family,status");
    for t in tracks {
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
        for t in 0..tracks.len() {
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
        let tracks: Vec<String> = TRACKS.iter().map(|t| t.to_string()).collect();
        let rows = paper_rows(&tracks).unwrap();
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
        // Built methods without a run say so; only the unbuilt ones are "not implemented".
        for r in &rows {
            let built = is_built(&r.method);
            assert_eq!(r.status == "not run", built, "{}", r.method);
            assert_eq!(r.status == "not implemented", !built, "{}", r.method);
        }
        assert!(rows.iter().all(|r| r.ours.iter().all(Option::is_none)));
        let austria = rows[0].paper[0].as_ref().unwrap();
        assert_eq!(
            (austria.step.as_str(), austria.progress.as_str()),
            ("2963040", "1.1557")
        );
    }

    #[test]
    fn user_track_columns_carry_no_paper_numbers() {
        let tracks = vec!["columbia".to_string(), "my_lab".to_string()];
        let rows = paper_rows(&tracks).unwrap();
        let sac = rows.iter().find(|r| r.method == "sac").unwrap();
        assert_eq!(sac.paper.len(), 2);
        // The paper's Columbia cell moves to column 0; the user track has none.
        assert_eq!(sac.paper[0].as_ref().unwrap().progress, "2.0048");
        assert!(sac.paper[1].is_none());
        let md = markdown(
            &tracks,
            &rows,
            &[],
            &EvalProtocol::default(),
            None,
            &[],
            0.0,
        );
        assert!(md.contains("My_lab progress (ours)") && !md.contains("Austria"));
        assert_eq!(
            csv(&tracks, &rows)
                .lines()
                .next()
                .unwrap()
                .split(',')
                .count(),
            3 + 8
        );
    }

    #[test]
    fn model_free_and_dreamerv2_records_fill_their_rows_and_list_their_runs() {
        let root = std::env::temp_dir().join(format!("xtask-table5-mf-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&root);
        let dirs = LearnedDirs {
            trained: Some(root.join("trained")),
            ablate: root.join("ablate"),
            dreamer: root.join("dreamer"),
            model_free: root.join("model-free"),
        };
        let run = dirs.model_free.join("ppo-columbia-s0");
        std::fs::create_dir_all(&run).unwrap();
        let write = |name: &str, text: &str| std::fs::write(run.join(name), text).unwrap();
        write(
            "config.toml",
            "algo = \"ppo\"\n[env]\naction_repeat = 4\nphysics_dt = 0.01\n",
        );
        write(
            "invocations.jsonl",
            "{\"provenance\":{\"unix_time\":1},\"track\":\"columbia\",\"seed\":0}\n",
        );
        write(
            "eval.jsonl",
            "{\"step\":500,\"progress\":0.3,\"episodes\":[]}\n\
             {\"step\":1000,\"progress\":1.2,\"episodes\":[]}\n",
        );
        // A DreamerV2 record (categorical latents) fills its own row, not DreamerV1's.
        let v2 = dirs.dreamer.join("dreamerv2-lidar-austria-s0");
        std::fs::create_dir_all(&v2).unwrap();
        let write_v2 = |name: &str, text: &str| std::fs::write(v2.join(name), text).unwrap();
        write_v2(
            "config.toml",
            "[env]\naction_repeat = 3\nphysics_dt = 0.01\n[model]\nobs = \"lidar\"\n\
             [rssm]\nlatent = \"categorical\"\ncell = \"gru\"\ndivergence = \"kl\"\n",
        );
        write_v2(
            "invocations.jsonl",
            "{\"track\":\"austria\",\"seed\":0,\"unix_time\":5}\n",
        );
        write_v2(
            "eval.jsonl",
            "{\"step\":2000,\"progress\":0.7,\"episodes\":[]}\n",
        );
        // A newer run of the same row that `--budget` trained replaces it; an older one would not.
        let newer = dirs
            .trained
            .as_ref()
            .unwrap()
            .join("dreamerv2-lidar-austria-s0");
        std::fs::create_dir_all(&newer).unwrap();
        for name in ["config.toml", "invocations.jsonl", "eval.jsonl"] {
            let text = std::fs::read_to_string(v2.join(name)).unwrap();
            let text = text.replace("\"unix_time\":5", "\"unix_time\":9");
            let text = text.replace("\"progress\":0.7", "\"progress\":0.9");
            std::fs::write(newer.join(name), text).unwrap();
        }
        // Model-free runs that `--budget` trained compete the same way: a newer SAC run fills its
        // row, an older PPO run does not replace the record above.
        let trained = dirs.trained.as_ref().unwrap();
        for (name, algo, time, progress) in [
            ("sac-columbia-s0", "sac", 9, 0.8),
            ("ppo-columbia-s0", "ppo", 0, 1.9),
        ] {
            let dir = trained.join(name);
            std::fs::create_dir_all(&dir).unwrap();
            for file in ["config.toml", "invocations.jsonl", "eval.jsonl"] {
                let text = std::fs::read_to_string(run.join(file)).unwrap();
                let text = text
                    .replace("\"ppo\"", &format!("\"{algo}\""))
                    .replace("\"unix_time\":1", &format!("\"unix_time\":{time}"))
                    .replace("\"progress\":1.2", &format!("\"progress\":{progress}"));
                std::fs::write(dir.join(file), text).unwrap();
            }
        }
        let tracks = vec!["austria".to_string(), "columbia".to_string()];
        let learned = learned_curves(&dirs, &tracks).unwrap();
        let mut rows = paper_rows(&tracks).unwrap();
        let sources = fill_learned(&mut rows, &learned, &tracks);
        let row = |m: &str| rows.iter().find(|r| r.method == m).unwrap();
        // "step at peak / progress at peak" of method `m` on track `t`.
        let cell = |m: &str, t: usize| {
            let c = row(m).ours[t].as_ref().unwrap();
            format!("{} / {}", c.step, c.progress)
        };
        assert_eq!(row("dreamerv2+lidar").status, "trained (seed 0)");
        assert_eq!(cell("dreamerv2+lidar", 0), "6000 / 0.9000");
        let dv2_source = sources
            .iter()
            .find(|s| s.method == "dreamerv2+lidar")
            .unwrap();
        assert_eq!(dv2_source.dir, newer);
        assert_eq!(row("dreamerv1+lidar").status, "not run");
        let dv2_curves = learned
            .iter()
            .find(|m| m.method == "dreamerv2+lidar")
            .unwrap();
        assert_eq!(dv2_curves.style.dash, eval::plot::Dash::Dashed);
        let ppo = row("ppo");
        assert_eq!(ppo.status, "trained (seed 0)");
        assert!(ppo.ours[0].is_none());
        // Action repeat 4 at 0.01 s: the peak at 1000 agent steps is 4000 simulator steps.
        assert_eq!(cell("ppo", 1), "4000 / 1.2000");
        assert_eq!(row("sac").status, "trained (seed 0)");
        assert_eq!(cell("sac", 1), "4000 / 0.8000");
        for m in ["d4pg", "mpo", "proposed method"] {
            assert_eq!(row(m).status, "not run", "{m}");
        }
        assert_eq!(row("mbpo").status, "not implemented");
        assert_eq!(row("dreamerv3+lidar").status, "not run");
        let mut found: Vec<(&str, &str)> = sources
            .iter()
            .map(|s| (s.method.as_str(), s.track.as_str()))
            .collect();
        found.sort();
        assert_eq!(
            found,
            [
                ("dreamerv2+lidar", "austria"),
                ("ppo", "columbia"),
                ("sac", "columbia")
            ]
        );
        let source = |m: &str| &sources.iter().find(|s| s.method == m).unwrap().dir;
        assert_eq!(source("ppo"), &run);
        assert_eq!(source("sac"), &trained.join("sac-columbia-s0"));
        assert!(sources_markdown(&sources).contains("ppo-columbia-s0"));
        let ppo_curves = learned.iter().find(|m| m.method == "ppo").unwrap();
        assert_eq!(ppo_curves.style.dash, eval::plot::Dash::Dotted);
        std::fs::remove_dir_all(&root).unwrap();
    }

    #[test]
    fn step_counts_get_thousands_separators() {
        assert_eq!(thousands("2963040"), "2,963,040");
        assert_eq!(thousands("260280"), "260,280");
        assert_eq!(thousands("0"), "0");
        assert_eq!(thousands("1.3090"), "1.3090");
    }
}
