//! `dreamer eval` of a committed record reproduces it. In a test binary of its own: the
//! arithmetic of the products is process-wide (`nn::set_compute`), and an agent built by a test
//! running beside it could switch it mid-episode.

mod common;

use dreamer_agent::ComputeChoice;

/// `dreamer eval` of a committed record reproduces it: the Columbia policy's first episode,
/// acting `mean`, as `eval-policy-columbia.txt` records it. The record was made with bf16
/// products on AMX (`train.compute = "auto"` on the machines of this project); without AMX the
/// products run in f32 and round differently, and the episode must still finish its lap.
#[test]
fn a_committed_evaluation_reproduces() {
    let (run, config) = common::committed("proposed-columbia-s0");
    assert_eq!(config.train.compute, ComputeChoice::Auto);
    let (recorded, line) = common::recorded_seed0(&run, "columbia");
    let e = common::evaluate_seed0(&run, "columbia");
    if nn::kernels::amx::available() {
        let reproduced = [format!("{:.3}", e.progress), format!("{:.2}", e.mean_speed)];
        assert_eq!(reproduced, recorded, "{line}");
    } else {
        eprintln!("no AMX: f32 products, the recorded bf16 episode is not reproduced bit for bit");
        assert!(e.laps >= 1 && !e.collision, "{e:?}");
    }
}
