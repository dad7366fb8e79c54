//! Recordings: the mcap log reads back with the mcap reader; the PNG decodes.

mod common;

use std::collections::BTreeMap;

use racing_sim::record::{render_top_view, write_mcap, EpisodeLog, McapChannels, TopViewParams};
use racing_sim::{EnvParams, EpisodeMode, RacingEnv};

use common::{ring_track, scratch_dir};

#[test]
fn mcap_log_reads_back_with_every_channel_and_value() {
    let track = ring_track(6.0, 3.0);
    let params = EnvParams::default();
    let mut env = RacingEnv::new(track.clone(), params.clone(), EpisodeMode::Eval).unwrap();
    env.reset(Some(0));
    let mut log = EpisodeLog::default();
    for k in 0..25 {
        let action = [0.5, 0.01 * k as f32];
        let step = env.step(action).unwrap();
        log.push(&action, &step);
    }
    let dir = scratch_dir("mcap");
    let path = dir.join("episode.mcap");
    write_mcap(&path, &log, &params.lidar, params.vehicle.lidar_offset).unwrap();
    let bytes = std::fs::read(&path).unwrap();
    let mut counts: BTreeMap<String, usize> = BTreeMap::new();
    let mut actions = Vec::new();
    let mut first_scan = None;
    for message in mcap::MessageStream::new(&bytes).unwrap() {
        let message = message.unwrap();
        let topic = message.channel.topic.clone();
        let schema = message.channel.schema.as_ref().map(|s| s.name.clone());
        let value: serde_json::Value = serde_json::from_slice(&message.data).unwrap();
        if topic == McapChannels::SCAN {
            assert_eq!(schema.as_deref(), Some("foxglove.LaserScan"));
            first_scan.get_or_insert(value.clone());
        }
        if topic == McapChannels::TF {
            assert_eq!(schema.as_deref(), Some("foxglove.FrameTransform"));
        }
        if topic == McapChannels::ACTION {
            actions.push(value["steering"].as_f64().unwrap() as f32);
        }
        *counts.entry(topic).or_default() += 1;
    }
    assert_eq!(counts[McapChannels::SCAN], 25);
    assert_eq!(counts[McapChannels::TF], 50);
    assert_eq!(counts[McapChannels::ACTION], 25);
    assert_eq!(counts[McapChannels::REWARD], 25);
    assert_eq!(counts[McapChannels::PROGRESS], 25);
    assert_eq!(
        actions,
        log.frames.iter().map(|f| f.action[1]).collect::<Vec<_>>()
    );
    let scan = first_scan.unwrap();
    let ranges: Vec<f32> = scan["ranges"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap() as f32)
        .collect();
    assert_eq!(ranges, log.frames[0].scan);
    assert!((scan["end_angle"].as_f64().unwrap() - 135f64.to_radians()).abs() < 1e-5);
}

#[test]
fn top_view_png_decodes_at_the_expected_size() {
    let track = ring_track(6.0, 3.0);
    let mut env = RacingEnv::new(track.clone(), EnvParams::default(), EpisodeMode::Eval).unwrap();
    env.reset(Some(0));
    let mut log = EpisodeLog::default();
    for _ in 0..40 {
        let step = env.step([0.5, 0.3]).unwrap();
        log.push(&[0.5, 0.3], &step);
    }
    let path = scratch_dir("png").join("top.png");
    let params = TopViewParams::default();
    render_top_view(&path, &track, &log, &params).unwrap();
    let decoder = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(&path).unwrap()));
    let reader = decoder.read_info().unwrap();
    let info = reader.info();
    // The ring's outer wall has radius 7.5 m, plus 1 m margin each side, at 20 px/m.
    let expected = ((2.0 * 7.5 + 2.0) * params.pixels_per_metre) as u32;
    assert!(
        (info.width as i64 - expected as i64).abs() <= 4,
        "{}",
        info.width
    );
    assert!(
        (info.height as i64 - expected as i64).abs() <= 4,
        "{}",
        info.height
    );
}
