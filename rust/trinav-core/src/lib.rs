//! # trinav-core
//!
//! The pure-Rust core of TriNav: exact 2-D world geometry, occupancy grids inflated by the
//! robot radius, optimal 8-connected A*, collision-aware path simplification and the unicycle
//! kinematic model with first-order velocity lags. Nothing here knows about Python; the
//! `trinav-py` crate wraps these items one module to one module.
//!
//! Units are SI throughout (metres, seconds, radians); angles are wrapped to (-pi, pi].
//! Grids are row-major `occupied[row * cols + col]`, row = y index, col = x index.

pub mod cancel;
pub mod dwa;
pub mod error;
pub mod estimation;
pub mod geometry;
pub mod grid;
pub mod kinematics;
pub mod limits;
pub mod mpc;
pub mod mppi;
pub mod qp;
pub mod search;
pub mod seed;
pub mod sensing;
pub mod sim;
pub mod simplify;
#[cfg(test)]
mod test_rng;

pub use dwa::{DwaConfig, DwaPlan, Weights};
pub use error::{Error, Result};
pub use geometry::{Bounds, World};
pub use grid::{Cell, OccupancyGrid};
pub use kinematics::{sin_cos, wrap_angle, Command, State, UnicycleModel};
pub use search::{astar, AStarOptions, GridPath, Heuristic, Method, Planner};
pub use simplify::{segment_is_free, simplify_cells};
