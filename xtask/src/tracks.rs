//! `cargo xtask tracks [--json]`: each shipped track's length, widths and tightest radius,
//! beside the paper's Table 4.

use racing_sim::track::PAPER_TABLE4;
use racing_sim::Track;

/// The flags of `cargo xtask tracks`.
#[derive(clap::Args, Debug)]
pub struct TracksFlags {
    /// Print the rows as one JSON array instead of the table.
    #[arg(long)]
    json: bool,
}

/// Prints every shipped track's facts.
pub fn run(flags: &TracksFlags) -> anyhow::Result<()> {
    let mut rows = Vec::new();
    for name in Track::names() {
        let track = Track::load(&name)?;
        let stats = track.stats();
        let paper = PAPER_TABLE4.iter().find(|p| p.track == name);
        rows.push(serde_json::json!({
            "track": name,
            "length_m": stats.length_m,
            "progress_length_m": stats.progress_length_m,
            "min_width_m": stats.min_width_m,
            "mean_width_m": stats.mean_width_m,
            "min_radius_m": stats.min_radius_m,
            "wall_segments": track.n_wall_segments(),
            "paper": paper.map(|p| serde_json::json!({
                "length_m": p.length_m, "min_width_m": p.min_width_m, "min_radius_m": p.min_radius_m,
            })),
        }));
    }
    if flags.json {
        println!("{}", serde_json::to_string_pretty(&rows)?);
        return Ok(());
    }
    // Table 4's length is racecar_gym's progress normaliser (chessboard wavefront), which
    // undercounts diagonals; the centreline is the true mid-line length. Both are shown.
    println!("| track | centreline length (m) | progress length (m) | min width (m) | mean width (m) | min radius (m) | paper length / width / radius |");
    println!("|---|---|---|---|---|---|---|");
    for r in &rows {
        let paper = match &r["paper"] {
            serde_json::Value::Null => "-".to_string(),
            p => format!(
                "{:.2} / {:.2} / {:.2}",
                p["length_m"].as_f64().unwrap_or(f64::NAN),
                p["min_width_m"].as_f64().unwrap_or(f64::NAN),
                p["min_radius_m"].as_f64().unwrap_or(f64::NAN)
            ),
        };
        println!(
            "| {} | {:.2} | {:.2} | {:.2} | {:.2} | {:.2} | {} |",
            r["track"].as_str().unwrap_or("?"),
            r["length_m"].as_f64().unwrap_or(f64::NAN),
            r["progress_length_m"].as_f64().unwrap_or(f64::NAN),
            r["min_width_m"].as_f64().unwrap_or(f64::NAN),
            r["mean_width_m"].as_f64().unwrap_or(f64::NAN),
            r["min_radius_m"].as_f64().unwrap_or(f64::NAN),
            paper
        );
    }
    Ok(())
}
