//! What the robot senses of the true world: lidar ranges.

pub mod lidar;
