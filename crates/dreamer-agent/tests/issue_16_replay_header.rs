//! Issue 16: the replay loader trusted its header. An `n_rays` of 2⁴⁰ made it allocate
//! `len · n_rays · 2` bytes before reading any (the process aborted), and a replay whose
//! `n_rays` differs from the config's LiDAR loaded fine and panicked in a slice when `--resume`
//! sampled it. Now every buffer grows only with the bytes actually in the file, sizes are
//! checked without overflow, and a checkpoint's replay must match its config.

use std::path::PathBuf;

use dreamer_agent::checkpoint::{self, Counters, RngState, TrainState};
use dreamer_agent::replay::{Episode, Replay};
use dreamer_agent::DreamerConfig;
use racing_sim::Pose;
use rand::SeedableRng;

fn header(n_rays: u64, capacity: u64, episodes: u64, first_len: u64) -> Vec<u8> {
    let mut bytes = b"LDRPLAY1".to_vec();
    for v in [n_rays, capacity, episodes, first_len] {
        bytes.extend_from_slice(&v.to_le_bytes());
    }
    bytes.extend_from_slice(&[0; 64]);
    bytes
}

#[test]
fn replay_header_asking_for_a_huge_allocation_is_refused() {
    for (n_rays, len, why) in [
        (1 << 40, 3, "n_rays"),
        (u64::MAX, 3, "n_rays"),
        (1080, u64::MAX, "length"),
        (1080, 1 << 24, "truncated"),
    ] {
        let bytes = header(n_rays, 1000, 1, len);
        let e = Replay::read(&mut bytes.as_slice()).unwrap_err().to_string();
        assert!(e.contains(why), "n_rays {n_rays}, len {len}: {e}");
    }
    // An episode count far beyond the file's bytes stops at the end of the file.
    let e = Replay::read(&mut header(16, 1000, u64::MAX, 0).as_slice()).unwrap_err();
    assert!(e.to_string().contains("length 0"), "{e}");
}

fn scratch(tag: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("dreamer-issue16-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

#[test]
fn replay_of_other_rays_than_the_config_is_refused_on_resume() {
    let dir = scratch("rays");
    let config = DreamerConfig::load("debug", &[]).unwrap();
    assert_eq!(config.env.lidar.n_rays, 1080);
    let rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
    let state = TrainState {
        counters: Counters::default(),
        train_rng: RngState::of(&rng),
        acting_rng: RngState::of(&rng),
    };
    // A replay of 8-ray scans under a config of 1080 rays.
    let mut replay = Replay::new(8, config.train.replay_capacity);
    let mut ep = Episode::default();
    ep.push(&[1.0; 8], Pose::default(), [0.0; 2], 0.0, false);
    ep.push(&[1.0; 8], Pose::default(), [0.5; 2], 1.0, true);
    replay.add(ep);
    replay.save(&dir.join("replay.bin")).unwrap();
    std::fs::write(
        dir.join("state.json"),
        serde_json::to_string(&state).unwrap(),
    )
    .unwrap();
    std::fs::write(dir.join("config.toml"), config.to_toml()).unwrap();
    let e = checkpoint::load_state(&dir).unwrap_err().to_string();
    assert!(
        e.contains(&dir.join("replay.bin").display().to_string()),
        "{e}"
    );
    assert!(e.contains("8 rays") && e.contains("n_rays = 1080"), "{e}");
    let _ = std::fs::remove_dir_all(&dir);
}
