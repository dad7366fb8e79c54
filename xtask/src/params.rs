//! `cargo xtask params [--cell gru|ls3c] [--obs lidar|image] [--json]`: the parameter count of
//! every RSSM module, beside the paper's totals (Section 4.2: 568,320 with the GRU, 487,520 with
//! LS3C, raw-LiDAR embed). Without `--cell`, both cells are listed.

use ls3c::CellKind;
use rssm::{param_table, RssmConfig};

use crate::cli::Flags;

/// The paper's RSSM totals for the LiDAR observation: (cell, parameters).
const PAPER: [(CellKind, usize); 2] = [(CellKind::Gru, 568_320), (CellKind::Ls3c, 487_520)];

/// The embed size of an observation type: the identity encoder of the 1080-beam scan, or the
/// DreamerV1 conv encoder's `32·depth = 1024` for images.
fn embed_of(obs: &str) -> anyhow::Result<usize> {
    match obs {
        "lidar" => Ok(1080),
        "image" => Ok(1024),
        other => anyhow::bail!("unknown --obs `{other}` (known: lidar, image)"),
    }
}

pub fn run(args: &[String]) -> anyhow::Result<()> {
    let flags = Flags::parse(args, &["cell", "obs"], &["json"])?;
    let obs = flags.value("obs").unwrap_or("lidar");
    let embed = embed_of(obs)?;
    let cells: Vec<CellKind> = match flags.value("cell") {
        Some(c) => vec![c.parse()?],
        None => vec![CellKind::Gru, CellKind::Ls3c],
    };
    let mut out = Vec::new();
    for cell in cells {
        let cfg = RssmConfig {
            cell,
            embed,
            ..RssmConfig::default()
        };
        let table = param_table(&cfg);
        let total: usize = table.iter().map(|(_, n)| n).sum();
        let paper = (obs == "lidar")
            .then(|| PAPER.iter().find(|(c, _)| *c == cell).map(|(_, n)| *n))
            .flatten();
        out.push((cell, table, total, paper));
    }
    if flags.switch("json") {
        let rows: Vec<_> = out
            .iter()
            .map(|(cell, table, total, paper)| {
                serde_json::json!({
                    "cell": cell.to_string(),
                    "obs": obs,
                    "embed": embed,
                    "modules": table.iter().map(|(m, n)| serde_json::json!({"module": m, "params": n})).collect::<Vec<_>>(),
                    "total": total,
                    "paper": paper,
                })
            })
            .collect();
        println!("{}", serde_json::to_string_pretty(&rows)?);
        return Ok(());
    }
    for (cell, table, total, paper) in &out {
        println!("RSSM, cell {cell}, obs {obs} (embed {embed}):");
        for (m, n) in table {
            println!("  {m:<6} {n:>9}");
        }
        let check = match paper {
            Some(p) if p == total => format!(" (paper: {p}, matches)"),
            Some(p) => format!(" (paper: {p}, DIFFERS)"),
            None => String::new(),
        };
        println!("  {:<6} {total:>9}{check}", "total");
    }
    Ok(())
}
