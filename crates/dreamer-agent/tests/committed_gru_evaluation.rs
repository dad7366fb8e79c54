//! `dreamer eval` of a committed record of a GRU agent reproduces it to every digit the record
//! holds: the DreamerV1 policy (raw LiDAR, GRU, KL) trained on Austria, whose weights carry the
//! GRU's saved parameter names and whose products ran in f32 (so no AMX is needed). In a test
//! binary of its own: the arithmetic of the products is process-wide (`nn::set_compute`), and an
//! agent built by a test running beside it could switch it mid-episode.

mod common;

use dreamer_agent::ComputeChoice;

#[test]
fn a_committed_gru_evaluation_reproduces() {
    let (run, config) = common::committed("dreamerv1-austria-s0-fixed");
    assert_eq!(config.train.compute, ComputeChoice::F32);
    assert_eq!(config.rssm.cell, ls3c::CellKind::Gru);
    let (recorded, line) = common::recorded_seed0(&run, "austria");
    let e = common::evaluate_seed0(&run, "austria");
    let reproduced = [format!("{:.3}", e.progress), format!("{:.2}", e.mean_speed)];
    assert_eq!(reproduced, recorded, "{line}");
}
