//! Sensing: what the robot measures of the true world (lidar ranges) and the map it keeps
//! from it (a layered costmap).

pub mod costmap;
pub mod lidar;
