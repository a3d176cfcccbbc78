//! Bindings of `trinav_core::sensing`: the lidar. Inputs are copied into Rust-owned memory
//! before the GIL is released.

use crate::arrays::rows;
use crate::errors::to_py;
use crate::geometry::PyWorld;
use crate::signals::detach;
use numpy::{IntoPyArray, PyArray1, PyReadonlyArray2};
use pyo3::prelude::*;
use trinav_core::sensing::lidar::Lidar;

/// Ranges `(beams,)` (m) of a lidar of `beams` beams, `range_max` (m) and `fov` (rad) at
/// `pose` `(x, y, theta)` in `world`, with the extra circles `movers` `(m, 3)` already
/// placed at the scan's time.
#[pyfunction]
#[pyo3(signature = (world, pose, beams, range_max, fov, movers=None))]
pub fn lidar_scan<'py>(
    py: Python<'py>,
    world: &PyWorld,
    pose: (f64, f64, f64),
    beams: usize,
    range_max: f64,
    fov: f64,
    movers: Option<PyReadonlyArray2<'py, f64>>,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let movers: Vec<[f64; 3]> = match &movers {
        Some(m) => rows("movers", m)?.to_vec(),
        None => Vec::new(),
    };
    let lidar = Lidar::new(beams, range_max, fov).map_err(to_py)?;
    let world = &world.inner;
    let out = detach(py, |cancel| {
        let mut out = vec![0.0; lidar.beams()];
        lidar.scan(world, [pose.0, pose.1, pose.2], &movers, &mut out, cancel)?;
        Ok(out)
    })?;
    Ok(out.into_pyarray(py))
}

/// Beam angles `(beams,)` (rad) relative to the heading.
#[pyfunction]
pub fn lidar_angles(
    py: Python<'_>,
    beams: usize,
    range_max: f64,
    fov: f64,
) -> PyResult<Bound<'_, PyArray1<f64>>> {
    let lidar = Lidar::new(beams, range_max, fov).map_err(to_py)?;
    Ok((0..lidar.beams())
        .map(|k| lidar.angle(k))
        .collect::<Vec<_>>()
        .into_pyarray(py))
}
