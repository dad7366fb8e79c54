//! The short variant of `dreamer soak` (the full one, `cargo xtask soak`, delivers 20 kills):
//! a tiny training run killed with SIGKILL four times, half of them inside checkpoint writes,
//! resumed each time, ends with the same metrics, evaluations and final checkpoint as an
//! uninterrupted run.

use std::process::Command;

#[test]
fn four_sigkills_lose_nothing_and_change_nothing() {
    let out = std::env::temp_dir().join(format!("dreamer-soak-test-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    let result = Command::new(env!("CARGO_BIN_EXE_dreamer"))
        .args([
            "soak", "--kills", "4", "--steps", "1500", "--config", "debug",
        ])
        .args(["--set", "schedule.eval_every=400"])
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&result.stderr);
    assert!(result.status.success(), "soak failed:\n{stderr}");
    let report: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("soak.json")).unwrap()).unwrap();
    assert_eq!(report["kills"], 4, "{report}");
    assert_eq!(report["corrupted_checkpoints"], 0, "{report}");
    assert_eq!(report["replay_steps_lost"], 0, "{report}");
    for key in [
        "metrics_identical",
        "evaluations_identical",
        "final_checkpoint_identical",
    ] {
        assert_eq!(report[key], true, "{key}: {report}");
    }
    let _ = std::fs::remove_dir_all(&out);
}
