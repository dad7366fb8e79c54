//! racing-sim: a fast 2D F1TENTH racing simulator on the paper's real tracks.
//!
//! The pipeline of one agent step: the action is clamped and held for `action_repeat` physics
//! steps of the [`vehicle`] (a single-track model driving a rapier2d rigid body among fixed wall
//! colliders), the [`race`] tracker turns the new pose into progress along the [`track`]'s
//! centreline, and the [`lidar`] casts 1080 rays against the walls.
//!
//! ```no_run
//! use std::sync::Arc;
//! use racing_sim::{EnvParams, EpisodeMode, RacingEnv, Track};
//!
//! let track = Arc::new(Track::load("austria")?);
//! let mut env = RacingEnv::new(track, EnvParams::default(), EpisodeMode::Eval)?;
//! let obs = env.reset(Some(0));
//! assert_eq!(obs.scan.len(), 1080);
//! let step = env.step([0.5, 0.0])?;
//! println!("reward {} progress {}", step.reward, step.info.progress);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

pub mod env;
mod error;
pub mod fidelity;
pub mod legacy;
pub mod lidar;
pub mod params;
pub mod policy;
pub mod race;
pub mod record;
pub mod vec_env;
pub mod vehicle;

/// Tracks (the `racing-track` crate): maps, walls, centreline, starts.
pub use racing_track as track;

/// The 2D math crate of the public API (positions are `glam::Vec2`).
pub use glam;

pub use env::{Action, Info, Obs, Outcome, RacingEnv, Step};
pub use error::SimError;
pub use params::{EnvParams, EpisodeMode, RewardParams};
pub use policy::{run_episode, EpisodeSummary, Policy};
pub use track::{Pose, Track};
pub use vec_env::{VecEnv, VecOutcome, VecStep};
