//! Sensing: what the robot measures of the world and the map it keeps from it.

pub mod costmap;
