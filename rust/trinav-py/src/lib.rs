//! `trinav._core`: thin pyo3 bindings of `trinav-core`. Each file wraps the core module of
//! the same name: it converts NumPy arrays, releases the GIL around the work and maps core
//! errors to the Python exceptions of `trinav.errors` (in `errors.rs`). No algorithm lives
//! here.

use pyo3::prelude::*;

mod arrays;
mod astar;
mod config;
mod costmap;
mod dwa;
mod errors;
mod geometry;
mod grid;
mod kinematics;
mod mpc;
mod mppi;
mod scan_match;
mod seed;
mod sensing;
mod signals;
mod sim;
mod simplify;
mod tracking;

#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add("MAX_CELLS", trinav_core::grid::MAX_CELLS)?;
    m.add_class::<geometry::PyWorld>()?;
    m.add_class::<grid::PyOccupancyGrid>()?;
    m.add_class::<kinematics::PyUnicycleModel>()?;
    m.add_class::<dwa::PyDwaPlanner>()?;
    m.add_class::<mppi::PyMppiPlanner>()?;
    m.add_class::<mpc::PyMpcCost>()?;
    m.add_class::<costmap::PyCostmap>()?;
    m.add_function(wrap_pyfunction!(astar::astar, m)?)?;
    m.add_function(wrap_pyfunction!(dwa::lookahead_point, m)?)?;
    m.add_function(wrap_pyfunction!(kinematics::wrap_angle, m)?)?;
    m.add_function(wrap_pyfunction!(seed::seed_sequence_u64, m)?)?;
    m.add_function(wrap_pyfunction!(astar::search_choice, m)?)?;
    m.add_class::<grid::PyCostGrid>()?;
    m.add("INSCRIBED_COST", trinav_core::search::INSCRIBED_COST)?;
    m.add_function(wrap_pyfunction!(astar::cost_astar, m)?)?;
    m.add_function(wrap_pyfunction!(simplify::simplify_cells, m)?)?;
    m.add_function(wrap_pyfunction!(simplify::segment_is_free, m)?)?;
    m.add("MAX_BEAMS", trinav_core::limits::MAX_BEAMS)?;
    m.add_function(wrap_pyfunction!(sensing::lidar_scan, m)?)?;
    m.add_function(wrap_pyfunction!(sensing::lidar_angles, m)?)?;
    m.add("MAX_SCAN_RANGES", trinav_core::limits::MAX_SCAN_RANGES)?;
    m.add(
        "DEFAULT_NOISE_SIGMAS",
        trinav_core::sensing::costmap::DEFAULT_NOISE_SIGMAS,
    )?;
    m.add_function(wrap_pyfunction!(sensing::lidar_scan_many, m)?)?;
    m.add_class::<tracking::PyTrackClusters>()?;
    m.add_class::<tracking::PyCvFilters>()?;
    m.add_function(wrap_pyfunction!(tracking::tracking_clusters, m)?)?;
    m.add_class::<scan_match::PyDistanceField>()?;
    m.add_class::<sim::PyEnvBatch>()?;
    m.add("MAX_ENVS", trinav_core::sim::env::MAX_ENVS)?;
    m.add_function(wrap_pyfunction!(sim::plant_step, m)?)?;
    m.add_function(wrap_pyfunction!(sim::plant_noise, m)?)?;
    m.add_function(wrap_pyfunction!(sim::pid_steps, m)?)?;
    Ok(())
}
