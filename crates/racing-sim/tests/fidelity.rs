//! The calibrated car and LiDAR against racecar_gym's recorded responses and scans
//! (`experiments/fidelity/data/`, recorded by `experiments/fidelity/probe_*.py` in PyBullet).
//! The thresholds are the ones `docs/fidelity.md` states.

use std::path::PathBuf;

use racing_sim::fidelity::{compare_scans, Recorded, RecordedScans, StepSummary};
use racing_sim::track::WallSource;
use racing_sim::vehicle::{VehicleParams, VehiclePreset};
use racing_sim::Track;

fn data() -> PathBuf {
    PathBuf::from(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../experiments/fidelity/data"
    ))
}

fn recorded() -> Recorded {
    Recorded::load(&data().join("racecar_gym_responses.json")).unwrap()
}

#[test]
fn the_default_car_follows_racecar_gyms_step_responses() {
    let r = recorded();
    let theirs = StepSummary::recorded(&r);
    let ours = StepSummary::replayed(&VehicleParams::default(), &r);
    for (t, (a, b)) in theirs.speed_at.iter().zip(&ours.speed_at).enumerate() {
        assert!((b - a).abs() <= 0.05 * a, "speed {t}: {a} vs {b}");
    }
    let top = (ours.top_speed - theirs.top_speed).abs() / theirs.top_speed;
    assert!(top <= 0.03, "{theirs:?} vs {ours:?}");
    let yaw = (ours.yaw_after_lock - theirs.yaw_after_lock).abs() / theirs.yaw_after_lock;
    assert!(yaw <= 0.10, "{theirs:?} vs {ours:?}");
}

#[test]
fn the_first_car_does_not() {
    // The f1tenth_gym preset is kept for the old records; it is a different car (5 m/s).
    let r = recorded();
    let theirs = StepSummary::recorded(&r);
    let old = StepSummary::replayed(&VehiclePreset::F1tenthGym.params(), &r);
    assert!(old.top_speed > 1.2 * theirs.top_speed, "{old:?}");
    assert!(old.speed_at[0] > 2.0 * theirs.speed_at[0], "{old:?}");
}

#[test]
fn scans_at_racecar_gyms_poses_match_to_the_millimetre_at_the_median() {
    for track in ["austria", "columbia", "treitlstrasse", "treitlstrasse_v2"] {
        let recorded = RecordedScans::load(&data().join(format!("scans_{track}"))).unwrap();
        let loaded = Track::load(track).unwrap();
        let c = compare_scans(&recorded, &loaded, WallSource::Mesh, recorded.lidar());
        assert!(c.median <= 0.02, "{track}: {c:?}");
        assert!(c.within_2cm >= 0.9, "{track}: {c:?}");
        // The tail comes from poses within range_min of a wall, whose rays start behind it.
        assert!(c.tail_near_wall >= 0.8, "{track}: {c:?}");
    }
}

#[test]
fn a_truncated_scan_file_is_named() {
    let dir = std::env::temp_dir().join(format!("fidelity-scan-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let stem = dir.join("scans_x");
    std::fs::copy(
        data().join("scans_columbia.json"),
        stem.with_extension("json"),
    )
    .unwrap();
    std::fs::write(stem.with_extension("u16"), [0u8; 10]).unwrap();
    let e = RecordedScans::load(&stem).unwrap_err().to_string();
    assert!(e.contains("scans_x.u16") && e.contains("10 bytes"), "{e}");
    std::fs::remove_dir_all(&dir).ok();
}
