//! Tests of the public API, gathered into one test binary.

#[path = "suite/batch.rs"]
mod batch;
#[path = "suite/common.rs"]
mod common;
#[path = "suite/errors.rs"]
mod errors;
#[path = "suite/geometry.rs"]
mod geometry;
#[path = "suite/lidar_image.rs"]
mod lidar_image;
#[path = "suite/occupancy.rs"]
mod occupancy;
#[path = "suite/polar.rs"]
mod polar;
#[path = "suite/shift.rs"]
mod shift;
#[path = "suite/vector.rs"]
mod vector;
