//! `RACING_SIM_TRACKS` redirects the shipped-track loader to another directory.
//!
//! This is the only test in its binary because it sets a process-wide environment variable.

use racing_track::{tracks_dir, Track};

#[test]
fn tracks_dir_follows_the_environment() {
    let shipped = tracks_dir().join("treitlstrasse");
    let root = std::env::temp_dir().join(format!("racing-sim-track-{}-env", std::process::id()));
    let _ = std::fs::remove_dir_all(&root);
    let dir = root.join("my_track");
    std::fs::create_dir_all(&dir).unwrap();
    for f in ["treitlstrasse.yml", "drivable_area.png", "starts.csv"] {
        std::fs::copy(shipped.join(f), dir.join(f)).unwrap();
    }
    std::env::set_var("RACING_SIM_TRACKS", &root);
    assert_eq!(Track::names(), vec!["my_track".to_string()]);
    let track = Track::load("my_track").unwrap();
    assert_eq!(track.name, "my_track");
    assert!(Track::load("austria").is_err());
    std::env::remove_var("RACING_SIM_TRACKS");
    assert!(Track::names().contains(&"austria".to_string()));
}
