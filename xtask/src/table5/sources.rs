//! Where Table 5's learned cells come from: the seed-0 run of each method and track (ablation
//! runs first, then training records, as Figure 7 draws them) and the other seeds of the same
//! configuration beside it, which the cell averages over.

use std::path::{Path, PathBuf};

use anyhow::Context;
use eval::{peak, CurvePoint, Peak, RunDir};

use super::cells::{thousands, Cell, Row};
use crate::figure7::{MethodCurves, FROM_ABLATE};
use crate::records::{
    keep_newest, newest_seed0, other_seeds, sim_steps_per_agent_step, to_sim_steps, Family,
    DREAMERV2, DREAMERV3, MODEL_FREE,
};

/// Where the learned rows' runs are.
pub(super) struct LearnedDirs {
    /// `--train-dir`, when this invocation trained rows (`--budget`): newer runs there win.
    pub trained: Option<PathBuf>,
    /// `--ablate-dir`: `cargo xtask ablate`'s runs, when they are to fill cells (the grid's
    /// budget is not Table 5's protocol, so they do not by default).
    pub ablate: Option<PathBuf>,
    /// `--runs-dir`: `dreamer train` records.
    pub dreamer: PathBuf,
    /// `--model-free-dir`: `model-free train` records.
    pub model_free: PathBuf,
    /// `--model-based-dir`: `pilco train` records.
    pub model_based: PathBuf,
}

/// A run of a seed other than 0 behind a learned cell.
#[derive(Clone, Debug)]
pub(super) struct SeedRun {
    /// The run directory.
    pub dir: PathBuf,
    /// Its evaluations, in simulator steps of 0.01 s.
    pub curve: Vec<CurvePoint>,
}

/// The learned methods' runs on the table's tracks.
pub(super) struct Learned {
    /// The seed-0 curves, one per method and track (Figure 7 draws these).
    pub curves: Vec<MethodCurves>,
    /// `[method][track]`: the other seeds of the seed-0 run's configuration, in seed order.
    pub other_seeds: Vec<Vec<Vec<SeedRun>>>,
}

/// The learned methods' curves on `tracks`: the Dreamer rows that are ablation grid points from
/// the runs `cargo xtask ablate` made, and where no ablate run covers a cell, the newest seed-0
/// `dreamer train` record of the method and track; the model-free rows (no ablate runs) from the
/// newest seed-0 `model-free train` record. Records under `--train-dir` (this invocation's
/// `--budget` runs) compete with the others by start time. Each cell's other seeds are the runs
/// beside its seed-0 run with the same `config.toml` (for ablate runs `<prefix>-<track>-s<k>`;
/// for records [`other_seeds`]). Steps are simulator steps of 0.01 s.
pub(super) fn learned_curves(dirs: &LearnedDirs, tracks: &[String]) -> anyhow::Result<Learned> {
    let mut learned = crate::figure7::from_ablate(dirs.ablate.as_deref(), tracks)?;
    let mut seeds: Vec<Vec<Vec<SeedRun>>> = Vec::new();
    for m in &learned {
        let prefix = FROM_ABLATE
            .iter()
            .find(|(method, _)| *method == m.method)
            .map(|(_, p)| *p);
        let mut per_track = Vec::new();
        for (t, track) in tracks.iter().enumerate() {
            per_track.push(match (prefix, &m.dirs[t], &dirs.ablate) {
                (Some(prefix), Some(seed0), Some(ablate)) => {
                    ablate_other_seeds(ablate, prefix, track, seed0)?
                }
                _ => Vec::new(),
            });
        }
        seeds.push(per_track);
    }
    // The rows no ablation run covers, filled from records only: DreamerV2's and V3's, the
    // model-free.
    let record_only = DREAMERV2
        .iter()
        .chain(&DREAMERV3)
        .map(|m| (*m, "dreamer"))
        .chain(MODEL_FREE.iter().map(|m| (*m, "model-free")))
        .chain(std::iter::once(("pilco", "model-based")));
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
    seeds.resize_with(learned.len(), || vec![Vec::new(); tracks.len()]);
    // Each family's records directory, then the runs `--budget` trained: the newest run of a
    // method and track wins.
    let mut records = Vec::new();
    for (root, family) in [
        (&dirs.dreamer, Family::Dreamer),
        (&dirs.model_free, Family::ModelFree),
        (&dirs.model_based, Family::ModelBased),
    ] {
        for dir in std::iter::once(root).chain(dirs.trained.as_ref()) {
            for r in newest_seed0(dir, tracks, family)? {
                keep_newest(&mut records, r);
            }
        }
    }
    for (m, m_seeds) in learned.iter_mut().zip(&mut seeds) {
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
                m_seeds[t] = other_seeds(r)?
                    .into_iter()
                    .map(|o| SeedRun {
                        dir: o.dir,
                        curve: o.curve,
                    })
                    .collect();
            }
        }
    }
    Ok(Learned {
        curves: learned,
        other_seeds: seeds,
    })
}

/// The ablation runs `<prefix>-<track>-s<k>` (k > 0) under `ablate_dir` with the same
/// `config.toml` as `seed0`'s, in seed order, their curves in simulator steps of 0.01 s.
fn ablate_other_seeds(
    ablate_dir: &Path,
    prefix: &str,
    track: &str,
    seed0: &Path,
) -> anyhow::Result<Vec<SeedRun>> {
    let config0 = std::fs::read_to_string(seed0.join("config.toml"))
        .with_context(|| format!("reading {}", seed0.display()))?;
    let stem = format!("{prefix}-{track}-s");
    let Ok(entries) = std::fs::read_dir(ablate_dir) else {
        return Ok(Vec::new());
    };
    let mut found: Vec<(u64, SeedRun)> = Vec::new();
    for dir in entries.flatten().map(|e| e.path()) {
        let name = dir.file_name().and_then(|n| n.to_str()).unwrap_or("");
        let Some(seed) = name.strip_prefix(&stem).and_then(|s| s.parse::<u64>().ok()) else {
            continue;
        };
        let reading = || format!("reading {}", dir.display());
        if seed == 0 || !dir.join("config.toml").is_file() {
            continue;
        }
        let rd = RunDir::open(&dir).with_context(reading)?;
        let text = rd.config().with_context(reading)?;
        if text != config0 {
            continue;
        }
        // A config that is not TOML (a hand-made test run) takes the defaults.
        let per_agent = sim_steps_per_agent_step(&text.parse().unwrap_or_default());
        let curve = to_sim_steps(rd.eval_curve().with_context(reading)?, per_agent);
        found.push((seed, SeedRun { dir, curve }));
    }
    found.sort_by_key(|(seed, _)| *seed);
    Ok(found.into_iter().map(|(_, r)| r).collect())
}

/// Fills the rows of the `learned` methods with their peaks over seeds (status "trained (seed 0)"
/// where every cell is one seed's, "trained (n seeds)" where a cell has several) and returns the
/// runs behind the cells.
pub(super) fn fill_learned(rows: &mut [Row], learned: &Learned, tracks: &[String]) -> Vec<Source> {
    let mut sources = Vec::new();
    for (m, seeds) in learned.curves.iter().zip(&learned.other_seeds) {
        for (t, track) in tracks.iter().enumerate() {
            let Some(dir) = &m.dirs[t] else { continue };
            let runs = std::iter::once((dir.clone(), m.curves[t].clone()))
                .chain(seeds[t].iter().map(|s| (s.dir.clone(), s.curve.clone())));
            for (dir, curve) in runs {
                sources.push(Source {
                    method: m.method.clone(),
                    track: track.clone(),
                    dir,
                    curve,
                });
            }
        }
        let Some(row) = rows.iter_mut().find(|r| r.method == m.method) else {
            continue;
        };
        for (t, curve) in m.curves.iter().enumerate() {
            let Some(p0) = peak(curve) else { continue };
            let peaks: Vec<Peak> = std::iter::once(p0)
                .chain(seeds[t].iter().filter_map(|s| peak(&s.curve)))
                .collect();
            row.ours[t] = Cell::of_peaks(&peaks);
            let several = row.ours.iter().flatten().any(|c| c.seeds > Some(1));
            row.status = if several {
                "trained (n seeds)"
            } else {
                "trained (seed 0)"
            };
        }
    }
    sources
}

/// Where a learned row's cell comes from.
pub(super) struct Source {
    /// The Table 5 method.
    pub method: String,
    /// The track.
    pub track: String,
    /// The run directory.
    pub dir: PathBuf,
    /// Its evaluations, in simulator steps of 0.01 s.
    pub curve: Vec<CurvePoint>,
}

/// The learned cells' runs: which directory, how long it trained, its peak.
pub(super) fn sources_markdown(sources: &[Source]) -> String {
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
         The made-by column is the run's `invocations.jsonl`: the commits it ran at, and whether \
         any invocation ran with uncommitted changes (dirty tree) or a binary copied to /tmp, \
         which cannot be traced to a build of the commit.\n\n\
         | method | track | run | simulator | made by | evaluations | trained to (sim steps) | progress at peak | step at peak (sim steps) |\n\
         |---|---|---|---|---|---:|---:|---:|---:|\n",
    );
    for src in sources {
        let last = src.curve.last().map_or(0, |p| p.step);
        let (progress, step) = peak(&src.curve).map_or(("–".into(), "–".into()), |p| {
            (format!("{:.4}", p.progress), thousands(&p.step.to_string()))
        });
        s += &format!(
            "| {} | {} | `{}` | {} | {} | {} | {} | {progress} | {step} |\n",
            src.method,
            src.track,
            src.dir.display(),
            crate::records::simulator_of(&src.dir),
            crate::records::provenance_of(&src.dir),
            src.curve.len(),
            thousands(&last.to_string()),
        );
    }
    s
}
