//! Sensing: what the robot measures of the true world (lidar ranges) and the map it keeps
//! from it (a layered costmap), and the hot parts of tracking movers in its scans.

pub mod costmap;
pub mod lidar;
pub mod tracking;
