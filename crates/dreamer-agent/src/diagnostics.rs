//! Learning diagnostics logged beside the losses in `metrics.jsonl` (docs/dreamer.md).

use crate::behavior::BehaviorLoss;
use crate::metrics::Losses;
use crate::world_model::{Batch, ModelLoss};

/// What the logs say about learning, beside the losses, each as `diag/<name>` (NaN where a batch
/// does not define a value: the round's mean then skips it):
///
/// - `reward_ev`: the reward head's explained variance `1 − Var(r − r̂)/Var(r)` on the batch's
///   stored (not absorbing) rows;
/// - `pcont_acc_terminal` / `pcont_acc_live`: the discount head's accuracy (continue when
///   `σ(logit) > ½`) on terminal and on non-terminal stored rows;
/// - `terminal_frac` / `absorbing_frac`: the fraction of the batch's rows that are terminal steps
///   and absorbing padding;
/// - `imag_return_start` / `real_return_start`: at the imagination starts, the first λ-return
///   (divided by `train.reward_scale`) and the discounted return that followed in the replay;
/// - `actor_mean_motor`, `actor_mean_steer`, `actor_std_motor`, `actor_std_steer`: the actor at
///   the starts (pre-tanh mean and std).
pub fn diagnostics(
    batch: &Batch,
    model: &ModelLoss<'_>,
    behavior: Option<&BehaviorLoss<'_>>,
    reward_scale: f32,
) -> Losses {
    let mut out = Losses::new();
    let stored: Vec<usize> = (0..batch.absorbing.len())
        .filter(|&r| !batch.absorbing[r])
        .collect();
    let r = batch.rewards.data();
    let pred = model.reward_mean.value();
    let pred = pred.data();
    let mean = |v: &mut dyn Iterator<Item = f32>| {
        let (s, n) = v.fold((0.0f64, 0usize), |(s, n), x| (s + x as f64, n + 1));
        if n == 0 {
            f32::NAN
        } else {
            (s / n as f64) as f32
        }
    };
    let r_mean = mean(&mut stored.iter().map(|&i| r[i]));
    let var_r = mean(&mut stored.iter().map(|&i| (r[i] - r_mean).powi(2)));
    let var_e = mean(&mut stored.iter().map(|&i| (r[i] - pred[i]).powi(2)));
    out.insert(
        "diag/reward_ev".into(),
        if var_r > 0.0 {
            1.0 - var_e / var_r
        } else {
            f32::NAN
        },
    );
    let d = batch.discounts.data();
    if let Some(logits) = &model.pcont_logits {
        let l = logits.value();
        let l = l.data();
        let correct = |i: usize| f32::from((l[i] > 0.0) == (d[i] > 0.0));
        let (term, live): (Vec<usize>, Vec<usize>) = stored.iter().partition(|&&i| d[i] == 0.0);
        out.insert(
            "diag/pcont_acc_terminal".into(),
            mean(&mut term.iter().map(|&i| correct(i))),
        );
        out.insert(
            "diag/pcont_acc_live".into(),
            mean(&mut live.iter().map(|&i| correct(i))),
        );
    }
    let rows = batch.absorbing.len() as f32;
    let terminal = stored.iter().filter(|&&i| d[i] == 0.0).count() as f32;
    out.insert("diag/terminal_frac".into(), terminal / rows);
    out.insert(
        "diag/absorbing_frac".into(),
        (rows - stored.len() as f32) / rows,
    );
    let Some(behavior) = behavior else {
        return out;
    };
    out.insert(
        "diag/imag_return_start".into(),
        mean(&mut behavior.start_returns.iter().map(|&v| v / reward_scale)),
    );
    out.insert(
        "diag/real_return_start".into(),
        mean(&mut behavior.start_rows.iter().map(|&i| batch.returns_to_go[i])),
    );
    for (k, name) in ["motor", "steer"].iter().enumerate() {
        out.insert(format!("diag/actor_mean_{name}"), behavior.actor_mean[k]);
        out.insert(format!("diag/actor_std_{name}"), behavior.actor_std[k]);
    }
    out
}
