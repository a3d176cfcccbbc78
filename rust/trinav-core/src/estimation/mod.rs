//! Estimation: the hot loop of localising the robot against its prior map (scan to map
//! matching on the map's distance field). The filter itself (an EKF) is matrix work on a
//! few numbers and lives in Python.

pub mod scan_match;
