//! Classical racing controllers from the F1TENTH literature, to compare learned agents against,
//! all behind [`racing_sim::Policy`]. Follow-the-gap also fills the Dreamer replay buffer before
//! training.
//!
//! Reactive, LiDAR-only drivers read [`racing_sim::Obs::scan`] (and the speed, for the speed
//! loop) and never the pose: [`FollowTheGap`], [`DisparityExtender`].
//!
//! State-based drivers read the pose and speed and follow the track's centreline with a
//! curvature-limited [`SpeedProfile`]: [`PurePursuit`], [`VectorPursuit`] and the LTV [`Mpc`]
//! (a QP solved with Clarabel every step). They are not LiDAR-only.

mod disparity_extender;
mod follow_the_gap;
pub mod mpc;
mod path;
mod pure_pursuit;
mod speed;
mod speed_profile;
mod vector_pursuit;

pub use disparity_extender::{
    extend_disparities, DisparityExtender, DisparityExtenderParams, DisparityTarget,
};
pub use follow_the_gap::{FollowTheGap, FollowTheGapParams};
pub use mpc::{Mpc, MpcBounds, MpcParams, MpcWeights, Plan, SolveTimeStats};
pub use path::{rear_axle, to_vehicle_frame, wrap_angle, ReferencePath};
pub use pure_pursuit::{pursuit_curvature, PurePursuit, PurePursuitParams, PursuitTarget};
pub use speed::SpeedController;
pub use speed_profile::{SpeedProfile, SpeedProfileParams};
pub use vector_pursuit::{vector_pursuit_curvature, VectorPursuit, VectorPursuitParams};
