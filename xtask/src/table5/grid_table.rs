//! Table 5's second table: the two learned rows that are points of the ablation grid (the
//! proposed method, `polarbarchart-ls3c-dcd`, and DreamerV1 + lidar, `lidar-gru-kl`) at the
//! grid's budget over its seeds, from the `cargo xtask ablate` run directories. Each cell is a
//! mean over the finished seeds with its 95 % bootstrap interval and the seed count
//! ([`crate::ablate::metrics::VariantStats`], the numbers of `ablate --report`).

use std::path::Path;

use crate::ablate::grid::Run;
use crate::ablate::metrics::{cell, first_lap_cell, percent_cell, VariantStats};
use crate::ablate::report::HEADLINE;
use crate::ablate::summary::Summary;

use super::render::title_case;

/// Seeds looked for per configuration and track (the grid runs 3; more are read if present).
const MAX_SEEDS: u64 = 10;

/// The Table 5 method each grid configuration is.
fn method(input: &str) -> &'static str {
    if input == "polarbarchart" {
        "proposed method (polarbarchart + LS3C + DCD)"
    } else {
        "DreamerV1 + lidar (GRU + KL)"
    }
}

/// The runs of `(input, cell, divergence)` on `track` under `dir`, by seed.
fn seeds(
    dir: &Path,
    (input, cell, divergence): (&'static str, &'static str, &'static str),
    track: &str,
) -> Vec<Summary> {
    (0..MAX_SEEDS)
        .map(|seed| Run {
            input,
            cell,
            divergence,
            track: track.to_string(),
            track_arg: track.to_string(),
            track_start: None,
            seed,
        })
        .filter(|run| dir.join(run.name()).is_dir())
        .map(|run| {
            let path = dir.join(run.name());
            Summary::read(&run, &path)
        })
        .collect()
}

/// The section of `table5.md`: one table per track with the two rows; empty when `dir` holds
/// none of their runs.
pub(super) fn section(dir: &Path, tracks: &[String]) -> String {
    let mut tables = String::new();
    let mut budget = 0_u64;
    for track in tracks {
        let mut rows = String::new();
        for (_, input, cell_name, divergence) in HEADLINE {
            let runs = seeds(dir, (input, cell_name, divergence), track);
            let refs: Vec<&Summary> = runs.iter().collect();
            let v = VariantStats::of(&refs);
            if v.runs == 0 {
                continue;
            }
            budget = budget.max(
                refs.iter()
                    .filter_map(|s| s.curve.last().map(|p| p.step))
                    .max()
                    .unwrap_or(0),
            );
            rows += &format!(
                "| {} | {} | {} | {} | {} | {} |\n",
                method(input),
                cell(v.peak_progress.as_ref(), 3),
                cell(v.auc_progress.as_ref(), 3),
                first_lap_cell(&v.first_lap),
                percent_cell(v.crash_fraction.as_ref()),
                cell(v.final_reward_loss.as_ref(), 3),
            );
        }
        if !rows.is_empty() {
            tables += &format!(
                "\n### {}\n\n| method | progress at peak | AUC progress | first lap | crashing episodes | final reward loss |\n|---|---:|---:|---:|---:|---:|\n{rows}",
                title_case(track)
            );
        }
    }
    if tables.is_empty() {
        return String::new();
    }
    format!(
        "\n## At the ablation grid's budget, over its seeds\n\n\
         The proposed method and DreamerV1 + lidar as `cargo xtask ablate` trains them: the `cpu` \
         preset with only the input, cell and divergence varied, {budget} agent steps ({} \
         simulator steps of 0.01 s; racing_dreamer's agent step is 4 of them), seeds 0-2, from \
         `{}`. Finished seeds only; each cell the mean [95 % bootstrap interval] (n seeds), as in \
         the ablation report. AUC progress: a run's mean progress over its evaluations. First \
         lap: agent steps to the first evaluation with progress >= 1. A track without a row has no \
         finished run yet.\n{tables}",
        budget * 3,
        dir.display()
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_grid_rows_are_read_over_their_seeds_per_track() {
        let dir = std::env::temp_dir().join(format!("table5-grid-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        for (seed, peak) in [(0, 0.5), (1, 0.7), (2, 0.9)] {
            let run = dir.join(format!("polarbarchart-ls3c-dcd-austria-s{seed}"));
            std::fs::create_dir_all(&run).unwrap();
            std::fs::write(run.join("config.toml"), "").unwrap();
            std::fs::write(run.join("metrics.jsonl"), "").unwrap();
            let ep = "{\"seed\":0,\"progress\":0.1,\"laps\":0,\"lap_times\":[],\"collision\":true,\"mean_speed\":1.0,\"time\":0.5,\"steps\":10,\"total_reward\":-0.5}";
            let evals = format!(
                "{{\"step\":15000,\"progress\":0.1,\"episodes\":[{ep}]}}\n{{\"step\":30000,\"progress\":{peak},\"episodes\":[{ep}]}}\n"
            );
            std::fs::write(run.join("eval.jsonl"), evals).unwrap();
            std::fs::write(run.join("done"), "").unwrap();
        }
        // An unfinished seed does not count.
        std::fs::create_dir_all(dir.join("polarbarchart-ls3c-dcd-austria-s3")).unwrap();
        let md = section(&dir, &["austria".into(), "columbia".into()]);
        assert!(md.contains("### Austria"), "{md}");
        assert!(!md.contains("### Columbia"), "no runs there: {md}");
        assert!(
            md.contains("30000 agent steps (90000 simulator steps"),
            "{md}"
        );
        let row = md
            .lines()
            .find(|l| l.starts_with("| proposed method"))
            .unwrap();
        assert!(
            row.contains("| 0.700 ["),
            "mean peak of 0.5, 0.7, 0.9: {row}"
        );
        assert!(row.contains("(n=3)"), "{row}");
        assert!(row.contains("100 %"), "every episode crashed: {row}");
        assert!(!md.contains("DreamerV1 + lidar (GRU"), "no such runs: {md}");
        assert_eq!(section(&dir.join("none"), &["austria".into()]), "");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
