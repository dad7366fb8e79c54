//! `cargo xtask params [--cell gru|ls3c] [--latent gaussian|categorical] [--obs lidar|image]
//! [--json]`: the parameter count of every RSSM module, beside the paper's totals: 568,320 with
//! the GRU and 487,520 with LS3C (Section 4.2, Gaussian latents, raw-LiDAR embed), and DreamerV2's
//! 5,379,848 (categorical latents, the `dreamerv2` preset's `[rssm]`). Without a filter, all three
//! are listed.

use ls3c::CellKind;
use rssm::{param_table, LatentKind, RssmConfig};

use crate::cli::Flags;

/// The `dreamerv2` preset, whose `[rssm]` section sizes the DreamerV2 row.
const DREAMERV2_PRESET: &str = include_str!("../../experiments/configs/dreamerv2.toml");

/// The embed size of an observation type: the identity encoder of the 1080-beam scan, or the
/// DreamerV1 conv encoder's `32·depth = 1024` for images.
fn embed_of(obs: &str) -> anyhow::Result<usize> {
    match obs {
        "lidar" => Ok(1080),
        "image" => Ok(1024),
        other => anyhow::bail!("unknown --obs `{other}` (known: lidar, image)"),
    }
}

/// One RSSM to count: its name, config and the paper's total for the LiDAR embed.
struct Model {
    name: &'static str,
    config: RssmConfig,
    paper: usize,
}

fn models(embed: usize) -> anyhow::Result<Vec<Model>> {
    let v1 = |cell| RssmConfig {
        cell,
        embed,
        ..RssmConfig::default()
    };
    let preset: toml::Table = DREAMERV2_PRESET.parse()?;
    let rssm = preset
        .get("rssm")
        .cloned()
        .ok_or_else(|| anyhow::anyhow!("the dreamerv2 preset has no [rssm] section"))?;
    let v2 = RssmConfig {
        embed,
        ..rssm.try_into()?
    };
    Ok(vec![
        Model {
            name: "dreamerv1",
            config: v1(CellKind::Gru),
            paper: 568_320,
        },
        Model {
            name: "proposed",
            config: v1(CellKind::Ls3c),
            paper: 487_520,
        },
        Model {
            name: "dreamerv2",
            config: v2,
            paper: 5_379_848,
        },
    ])
}

pub fn run(args: &[String]) -> anyhow::Result<()> {
    let flags = Flags::parse(args, &["cell", "obs", "latent"], &["json"])?;
    let obs = flags.value("obs").unwrap_or("lidar");
    let embed = embed_of(obs)?;
    let cell: Option<CellKind> = flags.value("cell").map(str::parse).transpose()?;
    let latent: Option<LatentKind> = match flags.value("latent") {
        None => None,
        Some("gaussian") => Some(LatentKind::Gaussian),
        Some("categorical") => Some(LatentKind::Categorical),
        Some(other) => {
            anyhow::bail!("unknown --latent `{other}` (known: gaussian, categorical)")
        }
    };
    let mut out = Vec::new();
    for m in models(embed)? {
        let c = &m.config;
        if cell.is_some_and(|k| k != c.cell) || latent.is_some_and(|l| l != c.latent) {
            continue;
        }
        let table = param_table(c);
        let total: usize = table.iter().map(|(_, n)| n).sum();
        let paper = (obs == "lidar").then_some(m.paper);
        out.push((m, table, total, paper));
    }
    if out.is_empty() {
        anyhow::bail!("no RSSM of the paper matches the filters");
    }
    if flags.switch("json") {
        let rows: Vec<_> = out
            .iter()
            .map(|(m, table, total, paper)| {
                serde_json::json!({
                    "model": m.name,
                    "cell": m.config.cell.to_string(),
                    "latent": format!("{:?}", m.config.latent).to_lowercase(),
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
    for (m, table, total, paper) in &out {
        let c = &m.config;
        println!(
            "RSSM {}, cell {}, {:?} latent {}, deter {}, hidden {}, obs {obs} (embed {embed}):",
            m.name,
            c.cell,
            c.latent,
            match c.latent {
                LatentKind::Categorical => format!("{} x {}", c.stoch, c.classes),
                _ => c.stoch.to_string(),
            },
            c.deter,
            c.hidden
        );
        for (name, n) in table {
            println!("  {name:<6} {n:>9}");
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_listed_rssm_matches_the_papers_count() {
        for m in models(1080).unwrap() {
            let total: usize = param_table(&m.config).iter().map(|(_, n)| n).sum();
            assert_eq!(total, m.paper, "{}", m.name);
        }
    }
}
