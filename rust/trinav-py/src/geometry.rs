//! Bindings of `trinav_core::geometry`. Every NumPy input is copied into Rust-owned memory
//! before the GIL is released, so another thread writing to it cannot tear a read.

use crate::arrays::rows;
use crate::errors::{invalid, to_py};
use crate::signals::detach;
use nalgebra::Point2;
use numpy::{
    IntoPyArray, PyArray1, PyArray2, PyArrayMethods, PyReadonlyArray1, PyReadonlyArray2,
    PyUntypedArrayMethods,
};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use trinav_core::cancel::Every;
use trinav_core::geometry::{Footprint, Kinds, Obstacles, ShapeKind};
use trinav_core::{Bounds, World};

/// Distances `(n,)` and gradients `(n, 2)`.
type DistanceGradient<'py> = (Bound<'py, PyArray1<f64>>, Bound<'py, PyArray2<f64>>);

/// Queries between two checks for Ctrl-C.
const CHECK_EVERY: u32 = 1 << 14;

/// Obstacles (circles, convex polygons, boxes, walls) inside rectangular bounds; exact
/// distance queries.
#[pyclass(name = "World", module = "trinav._core", frozen)]
pub struct PyWorld {
    pub inner: World,
}

/// An owned copy of the rows of an optional `(n, N)` array.
fn owned<const N: usize>(what: &str, a: &Option<PyReadonlyArray2<'_, f64>>) -> PyResult<Vec<[f64; N]>> {
    Ok(match a {
        Some(a) => rows::<f64, N, _>(what, a)?.to_vec(),
        None => Vec::new(),
    })
}

fn to_2d<'py, const N: usize>(py: Python<'py>, v: Vec<[f64; N]>) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let n = v.len();
    PyArray1::from_vec(py, v.into_flattened()).reshape([n, N])
}

/// Runs `f` on every point with the GIL released, checking for Ctrl-C now and then.
fn map_points<'py, T: Send + Copy + Default>(
    py: Python<'py>,
    points: Vec<[f64; 2]>,
    f: impl Fn(Point2<f64>) -> T + Send + Sync,
) -> PyResult<Vec<T>> {
    detach(py, |cancel| {
        let mut ticks = Every::new(cancel, CHECK_EVERY);
        let mut out = Vec::with_capacity(points.len());
        for q in &points {
            ticks.tick()?;
            out.push(f(Point2::new(q[0], q[1])));
        }
        Ok(out)
    })
}

#[pymethods]
impl PyWorld {
    /// Circles `(n, 3)` and bounds; optionally polygons (all vertices `(m, 2)` one polygon
    /// after the other, and the vertex count of each), boxes `(b, 4)` as
    /// `(xmin, xmax, ymin, ymax)` and walls `(w, 4)` as `(x1, y1, x2, y2)`.
    #[new]
    #[pyo3(signature = (circles, bounds, polygon_vertices=None, polygon_sizes=None, boxes=None, walls=None))]
    fn new(
        py: Python<'_>,
        circles: PyReadonlyArray2<'_, f64>,
        bounds: (f64, f64, f64, f64),
        polygon_vertices: Option<PyReadonlyArray2<'_, f64>>,
        polygon_sizes: Option<PyReadonlyArray1<'_, i64>>,
        boxes: Option<PyReadonlyArray2<'_, f64>>,
        walls: Option<PyReadonlyArray2<'_, f64>>,
    ) -> PyResult<Self> {
        let circles: Vec<[f64; 3]> = rows("circles", &circles)?.to_vec();
        let verts: Vec<[f64; 2]> = owned("polygon_vertices", &polygon_vertices)?;
        let sizes: Vec<usize> = match &polygon_sizes {
            Some(s) => s
                .as_slice()
                .map_err(|_| invalid("polygon_sizes must be a C-contiguous array"))?
                .iter()
                .enumerate()
                .map(|(i, &k)| {
                    usize::try_from(k).map_err(|_| invalid(format!("polygon {i} has {k} vertices")))
                })
                .collect::<PyResult<_>>()?,
            None => Vec::new(),
        };
        let boxes: Vec<[f64; 4]> = owned("boxes", &boxes)?;
        let walls: Vec<[f64; 4]> = owned("walls", &walls)?;
        let b = Bounds::new(bounds.0, bounds.1, bounds.2, bounds.3).map_err(to_py)?;
        let inner = detach(py, |cancel| {
            World::build(
                Obstacles {
                    circles: &circles,
                    polygon_vertices: &verts,
                    polygon_sizes: &sizes,
                    boxes: &boxes,
                    walls: &walls,
                },
                b,
                cancel,
            )
        })?;
        Ok(Self { inner })
    }

    /// The occupied cells of a `(rows, cols)` bool grid (row = y index) of cell edge
    /// `resolution` (m) and outer corner of cell (0, 0) at `origin` (m), as merged boxes,
    /// with the grid's extent as bounds.
    #[staticmethod]
    fn from_occupancy(
        py: Python<'_>,
        occupied: PyReadonlyArray2<'_, bool>,
        resolution: f64,
        origin: (f64, f64),
    ) -> PyResult<Self> {
        let [r, c] = [occupied.shape()[0], occupied.shape()[1]];
        let cells = occupied
            .as_slice()
            .map_err(|_| invalid("occupied must be a C-contiguous array"))?
            .to_vec();
        let inner = detach(py, |cancel| {
            World::from_occupancy_with(&cells, r, c, resolution, [origin.0, origin.1], cancel)
        })?;
        Ok(Self { inner })
    }

    /// Signed clearance (m) of each point `(n, 2)` to the nearest obstacle or wall.
    fn distance<'py>(
        &self,
        py: Python<'py>,
        points: PyReadonlyArray2<'py, f64>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let p = rows("points", &points)?.to_vec();
        Ok(map_points(py, p, |q| self.inner.distance(q))?.into_pyarray(py))
    }

    /// Signed clearance (m) of disks of `radius` (m) centred at each point `(n, 2)`.
    fn distance_disk<'py>(
        &self,
        py: Python<'py>,
        points: PyReadonlyArray2<'py, f64>,
        radius: f64,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let p = rows("points", &points)?.to_vec();
        // Checks the radius once, also for no points.
        self.inner
            .distance_disk(Point2::new(0.0, 0.0), radius)
            .map_err(to_py)?;
        Ok(map_points(py, p, |q| self.inner.distance(q) - radius)?.into_pyarray(py))
    }

    /// Signed clearance `(n,)` and its gradient `(n, 2)` at each point `(n, 2)`.
    fn distance_gradient<'py>(
        &self,
        py: Python<'py>,
        points: PyReadonlyArray2<'py, f64>,
    ) -> PyResult<DistanceGradient<'py>> {
        let p = rows("points", &points)?.to_vec();
        let out = map_points(py, p, |q| {
            let (d, g) = self.inner.distance_gradient(q);
            (d, [g.x, g.y])
        })?;
        let d: Vec<f64> = out.iter().map(|o| o.0).collect();
        let g: Vec<[f64; 2]> = out.iter().map(|o| o.1).collect();
        Ok((d.into_pyarray(py), to_2d(py, g)?))
    }

    /// Signed distance `(n,)` to the nearest obstacle of `kinds` (names among "circle",
    /// "polygon", "box", "wall"; the bounds and other kinds left out), at most `cap` (m),
    /// and its gradient `(n, 2)` (zero where capped), at each point `(n, 2)`.
    fn nearest_of<'py>(
        &self,
        py: Python<'py>,
        points: PyReadonlyArray2<'py, f64>,
        kinds: Vec<String>,
        cap: f64,
    ) -> PyResult<DistanceGradient<'py>> {
        let mut chosen = Vec::with_capacity(kinds.len());
        for name in &kinds {
            chosen.push(match name.as_str() {
                "circle" => ShapeKind::Circle,
                "polygon" => ShapeKind::Polygon,
                "box" => ShapeKind::Box,
                "wall" => ShapeKind::Wall,
                other => {
                    return Err(invalid(format!(
                        "kinds must name circle, polygon, box or wall, got {other:?}"
                    )))
                }
            });
        }
        if cap.is_nan() {
            return Err(invalid("cap must not be NaN"));
        }
        let kinds = Kinds::of(&chosen);
        let p = rows("points", &points)?.to_vec();
        let out = map_points(py, p, |q| {
            let (d, g, _) = self.inner.nearest_of(q, kinds, cap);
            (d, [g.x, g.y])
        })?;
        let d: Vec<f64> = out.iter().map(|o| o.0).collect();
        let g: Vec<[f64; 2]> = out.iter().map(|o| o.1).collect();
        Ok((d.into_pyarray(py), to_2d(py, g)?))
    }

    /// Unit escape direction `(n, 2)` at each point `(n, 2)`; NaN rows where there is none.
    fn escape_direction<'py>(
        &self,
        py: Python<'py>,
        points: PyReadonlyArray2<'py, f64>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let p = rows("points", &points)?.to_vec();
        let out = map_points(py, p, |q| {
            self.inner
                .escape_direction(q)
                .map_or([f64::NAN, f64::NAN], |g| [g.x, g.y])
        })?;
        to_2d(py, out)
    }

    /// Signed distance (m) between the convex `footprint` `(k, 2)` (robot frame, m) placed
    /// at each pose `(n, 3)` `(x, y, theta)` and the world.
    fn footprint_distance<'py>(
        &self,
        py: Python<'py>,
        poses: PyReadonlyArray2<'py, f64>,
        footprint: PyReadonlyArray2<'py, f64>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let poses: Vec<[f64; 3]> = rows("poses", &poses)?.to_vec();
        let fp = Footprint::new(rows("footprint", &footprint)?).map_err(to_py)?;
        let out = detach(py, |cancel| {
            let mut ticks = Every::new(cancel, CHECK_EVERY / 16);
            let mut out = Vec::with_capacity(poses.len());
            for pose in &poses {
                ticks.tick()?;
                out.push(self.inner.footprint_distance(&fp, *pose));
            }
            Ok(out)
        })?;
        Ok(out.into_pyarray(py))
    }

    /// The circles `(n, 3)`.
    fn circles<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        to_2d(py, self.inner.circles().collect())
    }

    /// The boxes `(n, 4)` as `(xmin, xmax, ymin, ymax)`.
    fn boxes<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        to_2d(py, self.inner.boxes().collect())
    }

    /// The walls `(n, 4)` as `(x1, y1, x2, y2)`.
    fn walls<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        to_2d(py, self.inner.walls().collect())
    }

    /// The polygons, each `(k, 2)`, counter-clockwise.
    fn polygons<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        let n = self.inner.counts()[1];
        let list = PyList::empty(py);
        for i in 0..n {
            list.append(to_2d(py, self.inner.polygon(i))?)?;
        }
        Ok(list)
    }

    /// `(xmin, xmax, ymin, ymax)` (m).
    #[getter]
    fn bounds(&self) -> (f64, f64, f64, f64) {
        let b = self.inner.bounds();
        (b.xmin, b.xmax, b.ymin, b.ymax)
    }

    /// Statistics of the broad phase (grid size, listed entries, memory).
    fn index_stats<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let s = self.inner.index_stats();
        let d = PyDict::new(py);
        d.set_item("cols", s.cols)?;
        d.set_item("rows", s.rows)?;
        d.set_item("cell", s.cell)?;
        d.set_item("entries", s.entries)?;
        d.set_item("overflowing", s.overflowing)?;
        d.set_item("distinct", s.distinct)?;
        d.set_item("bytes", s.bytes)?;
        Ok(d)
    }

    /// Number of obstacles.
    fn __len__(&self) -> usize {
        self.inner.len()
    }
}
