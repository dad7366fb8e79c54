//! `cargo xtask params`: the parameter count of every RSSM module, beside the paper's totals: 568,320 with
//! the GRU and 487,520 with LS3C (Section 4.2, Gaussian latents, raw-LiDAR embed), DreamerV2's
//! 5,379,848 (categorical latents, the `dreamerv2` preset's `[rssm]`) and DreamerV3's 2,669,072,
//! which no known configuration reproduces (docs/reference/algorithms.md §1.5): the `dreamerv3`
//! preset's RSSM is listed beside it. Without a filter, all four are listed.

use ls3c::CellKind;
use rssm::{param_table, LatentKind, RssmConfig};

/// The `dreamerv2` preset, whose `[rssm]` section sizes the DreamerV2 row.
const DREAMERV2_PRESET: &str = include_str!("../../experiments/configs/dreamerv2.toml");

/// The `dreamerv3` preset, whose `[rssm]` section sizes the DreamerV3 row.
const DREAMERV3_PRESET: &str = include_str!("../../experiments/configs/dreamerv3.toml");

/// The `[rssm]` of a preset with the given embed.
fn preset_rssm(name: &str, text: &str, embed: usize) -> anyhow::Result<RssmConfig> {
    let preset: toml::Table = text.parse()?;
    let rssm = preset
        .get("rssm")
        .cloned()
        .ok_or_else(|| anyhow::anyhow!("the {name} preset has no [rssm] section"))?;
    Ok(RssmConfig {
        embed,
        ..rssm.try_into()?
    })
}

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
    /// Why ours differs from the paper's, where no known configuration gives its number.
    unmatched: Option<&'static str>,
}

fn models(embed: usize) -> anyhow::Result<Vec<Model>> {
    let v1 = |cell| RssmConfig {
        cell,
        embed,
        ..RssmConfig::default()
    };
    Ok(vec![
        Model {
            name: "dreamerv1",
            config: v1(CellKind::Gru),
            paper: 568_320,
            unmatched: None,
        },
        Model {
            name: "proposed",
            config: v1(CellKind::Ls3c),
            paper: 487_520,
            unmatched: None,
        },
        Model {
            name: "dreamerv2",
            config: preset_rssm("dreamerv2", DREAMERV2_PRESET, embed)?,
            paper: 5_379_848,
            unmatched: None,
        },
        Model {
            name: "dreamerv3",
            config: preset_rssm("dreamerv3", DREAMERV3_PRESET, embed)?,
            paper: 2_669_072,
            unmatched: Some(
                "no known config gives the paper's count (algorithms.md §1.5); this is the 2023 \
                 release's `small` (deter = hidden = 512) without its 512 learned-initial-state \
                 parameters, whose count there is 4,232,704",
            ),
        },
    ])
}

/// The flags of `cargo xtask params`.
#[derive(clap::Args, Debug)]
pub struct ParamsFlags {
    /// Only the models with this recurrent cell (gru or ls3c).
    #[arg(long, value_name = "gru|ls3c")]
    cell: Option<String>,
    /// Only the models with these latents (gaussian or categorical).
    #[arg(long, value_name = "gaussian|categorical")]
    latent: Option<String>,
    /// The observation the embed is sized for (lidar or image).
    #[arg(long, value_name = "lidar|image", default_value = "lidar")]
    obs: String,
    /// Print the rows as JSON instead of the table.
    #[arg(long)]
    json: bool,
}

/// Prints the parameter count of every RSSM module of the selected models.
pub fn run(flags: &ParamsFlags) -> anyhow::Result<()> {
    let obs = flags.obs.as_str();
    let embed = embed_of(obs)?;
    let cell: Option<CellKind> = flags.cell.as_deref().map(str::parse).transpose()?;
    let latent: Option<LatentKind> = match flags.latent.as_deref() {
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
    if flags.json {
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
                    "unmatched": m.unmatched,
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
        let check = match (paper, m.unmatched) {
            (Some(p), _) if p == total => format!(" (paper: {p}, matches)"),
            (Some(p), Some(why)) => format!(" (paper: {p}; {why})"),
            (Some(p), None) => format!(" (paper: {p}, DIFFERS)"),
            (None, _) => String::new(),
        };
        println!("  {:<6} {total:>9}{check}", "total");
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_listed_rssm_matches_the_papers_count_but_the_unmatched_v3() {
        for m in models(1080).unwrap() {
            let total: usize = param_table(&m.config).iter().map(|(_, n)| n).sum();
            match m.unmatched {
                None => assert_eq!(total, m.paper, "{}", m.name),
                // 4,232,704 (algorithms.md §1.5) less the 512 of a learned initial state.
                Some(_) => assert_eq!((m.name, total), ("dreamerv3", 4_232_704 - 512)),
            }
        }
    }
}
