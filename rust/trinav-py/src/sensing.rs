//! Bindings of `trinav_core::sensing`: the lidar. Inputs are copied into Rust-owned memory
//! before the GIL is released.

use crate::arrays::rows;
use crate::errors::invalid;
use crate::errors::to_py;
use crate::geometry::PyWorld;
use crate::signals::detach;
use numpy::{IntoPyArray, PyArray1, PyArray2, PyReadonlyArray2};
use pyo3::prelude::*;
use trinav_core::cancel::Every;
use trinav_core::limits::MAX_SCAN_RANGES;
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

/// Ranges `(n, beams)` (m) of `n` scans in one call: scan `i` is [`lidar_scan`] of
/// `worlds[i]` (or of `worlds[0]` for every scan when one world is given) at `poses[i]`
/// `(x, y, theta)` with the placed circles `movers[i]` `(m_i, 3)` (None: no movers). Row
/// `i` equals that single scan bit for bit. Sizes are checked before anything is allocated
/// (at most `MAX_SCAN_RANGES` ranges in all); the inputs are copied before the GIL is
/// released.
#[pyfunction]
#[pyo3(signature = (worlds, poses, beams, range_max, fov, movers=None))]
pub fn lidar_scan_many<'py>(
    py: Python<'py>,
    worlds: Vec<Py<PyWorld>>,
    poses: PyReadonlyArray2<'py, f64>,
    beams: usize,
    range_max: f64,
    fov: f64,
    movers: Option<Vec<Option<PyReadonlyArray2<'py, f64>>>>,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let lidar = Lidar::new(beams, range_max, fov).map_err(to_py)?;
    let poses: Vec<[f64; 3]> = rows("poses", &poses)?.to_vec();
    let n = poses.len();
    if worlds.len() != 1 && worlds.len() != n {
        return Err(invalid(format!(
            "worlds must hold 1 world or one per pose ({n}), got {}",
            worlds.len()
        )));
    }
    let total = n.checked_mul(lidar.beams()).filter(|&t| t <= MAX_SCAN_RANGES);
    let Some(total) = total else {
        return Err(invalid(format!(
            "{n} scans of {} beams exceed the limit of {MAX_SCAN_RANGES} ranges per call",
            lidar.beams()
        )));
    };
    let placed: Vec<Vec<[f64; 3]>> = match &movers {
        None => vec![Vec::new(); n],
        Some(list) => {
            if list.len() != n {
                return Err(invalid(format!(
                    "movers must hold one entry per pose ({n}), got {}",
                    list.len()
                )));
            }
            list.iter()
                .enumerate()
                .map(|(i, m)| match m {
                    Some(m) => Ok(rows(&format!("movers[{i}]"), m)?.to_vec()),
                    None => Ok(Vec::new()),
                })
                .collect::<PyResult<_>>()?
        }
    };
    let shared: Vec<&PyWorld> = worlds.iter().map(|w| w.get()).collect();
    let out = detach(py, |cancel| {
        let mut out = vec![0.0; total];
        let b = lidar.beams();
        // A short scan never reaches the core's own check (every 1024 beams): ask between
        // scans too, so that a long batch stops on Ctrl-C.
        let mut ticks = Every::new(cancel, 64);
        for (i, (row, pose)) in out.chunks_mut(b).zip(&poses).enumerate() {
            ticks.tick()?;
            let world = &shared[if shared.len() == 1 { 0 } else { i }].inner;
            lidar.scan(world, *pose, &placed[i], row, cancel)?;
        }
        Ok(out)
    })?;
    let b = lidar.beams();
    let arr = numpy::ndarray::Array2::from_shape_vec((n, b), out)
        .map_err(|e| invalid(format!("scan batch shape: {e}")))?;
    Ok(arr.into_pyarray(py))
}
