//! What the search prints and writes: the dry run, the final table and `best.toml`.

use std::path::Path;

use super::process::train_args;
use super::search::{read_trials, Status, TrialRecord};
use super::space::{sample, Params, Value};
use super::Plan;

/// `lr=0.0003 clip=0.2 ...`: the parameters without their section.
pub(super) fn params_text(params: &Params) -> String {
    params
        .iter()
        .map(|(k, v)| format!("{}={v}", k.split_once('.').map_or(k.as_str(), |(_, k)| k)))
        .collect::<Vec<_>>()
        .join(" ")
}

/// What `--dry-run` prints: the plan, each trial's parameters and the commands of its rungs
/// still to run (finished trials are listed as skipped).
pub(super) fn dry_run(plan: &Plan, bin: &Path) -> anyhow::Result<String> {
    let state = read_trials(&plan.out.join("trials.jsonl"))?;
    let s = plan.schedule;
    let mut text = format!(
        "tune {} on {}: {} trials of {} agent steps in {} rungs of {} (evaluations every {}), \
         seed {}, median pruning once {} trials reported a rung; results in {}\n",
        plan.algo,
        plan.track,
        plan.trials,
        s.steps,
        s.rungs,
        s.rung_steps(),
        s.eval_every,
        plan.seed,
        plan.startup,
        plan.out.display()
    );
    for trial in 0..plan.trials {
        let params = sample(plan.space, plan.seed, trial);
        let rec = state.get(&trial);
        let status = rec.map_or("new".to_string(), |r| {
            format!("{:?}", r.status).to_lowercase()
        });
        text += &format!("\ntrial {trial} ({status}): {}\n", params_text(&params));
        match rec {
            Some(r) if r.status != Status::Running => text += "  skipped: finished\n",
            _ => {
                let done = rec.map_or(0, |r| r.rungs.len());
                for rung in done..s.rungs {
                    let args = train_args(
                        plan,
                        trial,
                        &params,
                        s.budget(rung),
                        rec.is_some() || rung > 0,
                    );
                    text += &format!("  {} {}\n", bin.display(), args.join(" "));
                }
            }
        }
    }
    Ok(text)
}

/// The final table (trials by best value, highest first) and, when a trial completed, the best
/// complete trial's parameters as a TOML snippet for the algorithm's preset.
pub(super) fn report(plan: &Plan, records: &[TrialRecord]) -> (String, Option<String>) {
    let mut sorted: Vec<&TrialRecord> = records.iter().collect();
    sorted.sort_by(|a, b| {
        let key = |r: &TrialRecord| r.best.unwrap_or(f32::NEG_INFINITY);
        key(b).total_cmp(&key(a)).then(a.trial.cmp(&b.trial))
    });
    let count = |s: Status| records.iter().filter(|r| r.status == s).count();
    let mut table = format!(
        "\n{} trials of {} on {}: {} complete, {} pruned, {} failed, {} running\n\n\
         trial  status    rungs   best     parameters\n",
        records.len(),
        plan.algo,
        plan.track,
        count(Status::Complete),
        count(Status::Pruned),
        count(Status::Failed),
        count(Status::Running),
    );
    for r in &sorted {
        table += &format!(
            "{:>5}  {:<8}  {:>2}/{:<2}  {:>7}  {}\n",
            r.trial,
            format!("{:?}", r.status).to_lowercase(),
            r.rungs.len(),
            plan.schedule.rungs,
            r.best.map_or("–".to_string(), |b| format!("{b:.4}")),
            params_text(&r.params)
        );
        if let Some(e) = &r.error {
            table += &format!("       {}\n", e.lines().next().unwrap_or_default());
        }
    }
    let best = sorted
        .iter()
        .find(|r| r.status == Status::Complete && r.best.is_some());
    (table, best.map(|r| best_toml(plan, r, records.len())))
}

/// The best trial's parameters as TOML, with a comment saying where they come from.
fn best_toml(plan: &Plan, best: &TrialRecord, n_trials: usize) -> String {
    let mut root = toml::Table::new();
    for (key, value) in &best.params {
        let (section, name) = key.split_once('.').unwrap_or((plan.algo, key));
        let table = root
            .entry(section.to_string())
            .or_insert_with(|| toml::Value::Table(toml::Table::new()))
            .as_table_mut()
            .expect("sections are tables");
        let value = match *value {
            Value::Int(i) => toml::Value::Integer(i),
            Value::Float(x) => toml::Value::Float(x),
        };
        table.insert(name.to_string(), value);
    }
    format!(
        "# `cargo xtask tune {}`: the best of {n_trials} trials on {} (seed {}, {} agent steps \
         in {} rungs): trial {}, best evaluation progress {:.4}.\n\
         # Paste into experiments/configs/model-free/{}.toml.\n{}",
        plan.algo,
        plan.track,
        plan.seed,
        plan.schedule.steps,
        plan.schedule.rungs,
        best.trial,
        best.best.unwrap_or(f32::NAN),
        plan.algo,
        toml::to_string(&root).expect("a table of numbers serialises")
    )
}
