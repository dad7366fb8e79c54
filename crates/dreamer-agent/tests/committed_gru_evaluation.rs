//! `dreamer eval` of a committed record of a GRU agent reproduces it to every digit the record
//! holds, on a CPU with the recording machine's vector kernels: the DreamerV1 policy (raw LiDAR,
//! GRU, KL) trained on Austria, whose weights carry the GRU's saved parameter names and whose
//! products ran in f32 (so no AMX is needed). In a test binary of its own: the arithmetic of the
//! products is process-wide (`nn::set_compute`), and an agent built by a test running beside it
//! could switch it mid-episode.

mod common;

use dreamer_agent::ComputeChoice;

#[test]
fn a_committed_gru_evaluation_reproduces() {
    let (run, config) = common::committed("dreamerv1-austria-s0-fixed");
    assert_eq!(config.train.compute, ComputeChoice::F32);
    assert_eq!(config.rssm.cell, ls3c::CellKind::Gru);
    let (recorded, line) = common::recorded_seed0(&run, "austria");
    let e = common::evaluate_seed0(&run, "austria");
    if recorded_arithmetic() {
        let reproduced = [format!("{:.3}", e.progress), format!("{:.2}", e.mean_speed)];
        assert_eq!(reproduced, recorded, "{line}");
    } else {
        eprintln!(
            "no AVX-512: faer's f32 products sum in another order than on the machine that made \
             the record, which is not reproduced bit for bit"
        );
        assert!(e.laps >= 1 && !e.collision, "{e:?}");
    }
}

/// Whether this CPU computes the record's f32 products in the same order: faer picks its
/// AVX-512 kernels where the CPU has them (the recording machine did), its AVX2 ones elsewhere,
/// and they sum in different orders. On an AVX2-only CPU (AMD Zen 3) the same policy drives the
/// same start to 1.929 laps instead of the recorded 1.939.
fn recorded_arithmetic() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::arch::is_x86_feature_detected!("avx512f")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}
