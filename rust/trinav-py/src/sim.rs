//! Bindings of `trinav_core::sim`: a batch of environment episodes stepped in one call with
//! the GIL released, and single plant and PID steps for the parity tests. The parameters
//! arrive as mappings built by `trinav.gym` from `Robot`, `PlantConfig` and the PID
//! configuration; nothing is defaulted here.

use crate::arrays::rows;
use crate::errors::{invalid, to_py};
use crate::geometry::PyWorld;
use crate::signals::detach;
use numpy::ndarray::Array2;
use numpy::{
    IntoPyArray, PyArray2, PyReadonlyArray1, PyReadonlyArray2, PyReadonlyArray3, PyUntypedArrayMethods,
};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyTuple};
use trinav_core::geometry::Footprint;
use trinav_core::limits::MAX_SCAN_RANGES;
use trinav_core::sensing::lidar::Lidar;
use trinav_core::sim::env::{step_batch, EnvInput, EnvParams, EnvState, MAX_ENVS};
use trinav_core::sim::pid::{AntiWindup, PidGains, PidParams, PidState, VelocityPid};
use trinav_core::sim::plant::{self, Draws, Grid, PlantParams, PlantState};

/// Most footprint vertices accepted.
const MAX_FOOTPRINT_VERTICES: usize = 1024;
/// Most noise draws [`plant_noise`] returns, and most PID steps [`pid_steps`] runs.
const MAX_DRAWS: usize = 1 << 20;

fn number(values: &Bound<'_, PyDict>, name: &str) -> PyResult<f64> {
    let item = values
        .get_item(name)?
        .ok_or_else(|| invalid(format!("simulation values lack {name:?}")))?;
    item.extract::<f64>()
        .map_err(|_| invalid(format!("simulation value {name} must be a number, got {item}")))
}

fn pid_params(values: &Bound<'_, PyDict>) -> PyResult<PidParams> {
    let mode: String = values
        .get_item("anti_windup")?
        .ok_or_else(|| invalid("PID values lack \"anti_windup\""))?
        .extract()
        .map_err(|_| invalid("PID anti_windup must be a string"))?;
    PidParams::new(PidGains {
        kp: number(values, "kp")?,
        ki: number(values, "ki")?,
        kd: number(values, "kd")?,
        kff: number(values, "kff")?,
        dt: number(values, "dt")?,
        limits: (number(values, "lo")?, number(values, "hi")?),
        setpoint_alpha: number(values, "setpoint_alpha")?,
        derivative_tau: number(values, "derivative_tau")?,
        anti_windup: AntiWindup::parse(&mode).map_err(to_py)?,
        kaw: number(values, "kaw")?,
    })
    .map_err(to_py)
}

fn velocity_pid(
    linear: &Bound<'_, PyDict>,
    angular: &Bound<'_, PyDict>,
    turn_priority: bool,
) -> PyResult<VelocityPid> {
    Ok(VelocityPid {
        linear: pid_params(linear)?,
        angular: pid_params(angular)?,
        turn_priority,
    })
}

fn plant_params(
    values: &Bound<'_, PyDict>,
    footprint: Option<PyReadonlyArray2<'_, f64>>,
) -> PyResult<PlantParams> {
    let footprint = match &footprint {
        None => None,
        Some(a) => {
            if a.shape()[0] > MAX_FOOTPRINT_VERTICES {
                return Err(invalid(format!(
                    "footprint has {} vertices, at most {MAX_FOOTPRINT_VERTICES}",
                    a.shape()[0]
                )));
            }
            Some(Footprint::new(rows::<f64, 2, _>("footprint", a)?).map_err(to_py)?)
        }
    };
    let p = PlantParams {
        wheel_radius: number(values, "wheel_radius")?,
        wheel_base: number(values, "wheel_base")?,
        max_wheel_speed: number(values, "max_wheel_speed")?,
        motor_tau: number(values, "motor_tau")?,
        radius: number(values, "radius")?,
        footprint,
        substep: number(values, "substep")?,
        velocity_noise_std: number(values, "velocity_noise_std")?,
        slip_fraction: number(values, "slip_fraction")?,
    };
    p.check().map_err(to_py)?;
    Ok(p)
}

/// `n` environment episodes sharing one robot, one tuning and one lidar (see
/// `trinav_core::sim::env`).
#[pyclass(name = "EnvBatch", module = "trinav._core")]
pub struct PyEnvBatch {
    params: EnvParams,
    grid: Grid,
    lidar: Lidar,
    envs: Vec<EnvState>,
}

impl PyEnvBatch {
    fn env(&self, i: usize) -> PyResult<&EnvState> {
        self.envs.get(i).ok_or_else(|| {
            invalid(format!(
                "environment index {i} out of range 0..{}",
                self.envs.len()
            ))
        })
    }
}

/// `(n, 5)` states of the batch.
fn states_array<'py>(py: Python<'py>, envs: &[EnvState]) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let flat: Vec<f64> = envs.iter().flat_map(|e| e.plant.state()).collect();
    Ok(Array2::from_shape_vec((envs.len(), 5), flat)
        .map_err(|e| invalid(format!("state shape: {e}")))?
        .into_pyarray(py))
}

#[pymethods]
impl PyEnvBatch {
    /// `n` environments (1 to `MAX_ENVS`, checked before allocating); `linear`/`angular`:
    /// PID values (`kp ki kd kff dt lo hi setpoint_alpha derivative_tau anti_windup kaw`);
    /// `plant`: `wheel_radius wheel_base max_wheel_speed motor_tau radius substep
    /// velocity_noise_std slip_fraction`; `env`: `per_step max_steps goal_tolerance v_min v_max
    /// omega_max goal_range top_speed top_turn_rate`; `lidar`: `(beams, range_max, fov)`.
    /// Every environment starts at the origin until `reset`.
    #[new]
    #[pyo3(signature = (n, linear, angular, turn_priority, plant, env, lidar, footprint=None))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        n: usize,
        linear: &Bound<'_, PyDict>,
        angular: &Bound<'_, PyDict>,
        turn_priority: bool,
        plant: &Bound<'_, PyDict>,
        env: &Bound<'_, PyDict>,
        lidar: (usize, f64, f64),
        footprint: Option<PyReadonlyArray2<'_, f64>>,
    ) -> PyResult<Self> {
        if !(1..=MAX_ENVS).contains(&n) {
            return Err(invalid(format!("num_envs must be in 1..{MAX_ENVS}, got {n}")));
        }
        let lidar = Lidar::new(lidar.0, lidar.1, lidar.2).map_err(to_py)?;
        if n.checked_mul(lidar.beams()).is_none_or(|t| t > MAX_SCAN_RANGES) {
            return Err(invalid(format!(
                "{n} scans of {} beams exceed the limit of {MAX_SCAN_RANGES} ranges per call",
                lidar.beams()
            )));
        }
        let pid = velocity_pid(linear, angular, turn_priority)?;
        let plant = plant_params(plant, footprint)?;
        let count = |name: &str| -> PyResult<f64> {
            let v = number(env, name)?;
            if v.fract() == 0.0 && v >= 1.0 && v < 2f64.powi(53) {
                Ok(v)
            } else {
                Err(invalid(format!("{name} must be a whole number >= 1, got {v}")))
            }
        };
        let per_step = count("per_step")?;
        if per_step > f64::from(u16::MAX) {
            return Err(invalid(format!(
                "per_step must be at most {}, got {per_step}",
                u16::MAX
            )));
        }
        let omega_max = number(env, "omega_max")?;
        let params = EnvParams {
            pid,
            per_step: per_step as u32,
            max_steps: count("max_steps")? as u64,
            goal_tolerance: number(env, "goal_tolerance")?,
            act_lo: [number(env, "v_min")?, -omega_max],
            act_hi: [number(env, "v_max")?, omega_max],
            goal_range: number(env, "goal_range")?,
            top_speed: number(env, "top_speed")?,
            top_turn_rate: number(env, "top_turn_rate")?,
            plant,
        };
        let grid = Grid::new(
            params.pid.linear.dt(),
            params.plant.substep,
            params.plant.motor_tau,
        )
        .map_err(to_py)?;
        let first = EnvState::new(&params, [0.0; 3], [0.0; 2], 0).map_err(to_py)?;
        Ok(Self {
            envs: vec![first; n],
            params,
            grid,
            lidar,
        })
    }

    /// Number of environments.
    fn __len__(&self) -> usize {
        self.envs.len()
    }

    /// Starts a new episode of environment `i` at `start` `(x, y, theta)`, at rest, heading
    /// for `goal` `(x, y)`, its plant noise drawn from `seed`.
    fn reset(&mut self, i: usize, start: (f64, f64, f64), goal: (f64, f64), seed: u64) -> PyResult<()> {
        self.env(i)?;
        self.envs[i] = EnvState::new(&self.params, [start.0, start.1, start.2], [goal.0, goal.1], seed)
            .map_err(to_py)?;
        Ok(())
    }

    /// One environment step of every environment whose `active` entry is true with its row
    /// of `actions` `(n, 2)`, then a scan of each in `worlds[i]` (one World per
    /// environment) with `movers[i]` (None, or a `(per_step + 1, m, 3)` array of the mover
    /// circles at the current time and at the end of each control step). Returns `(states
    /// (n, 5), distance (n,), before (n,), ran (n,), steps (n,), collided (n,), reached (n,),
    /// ranges (n, beams), tails (n, 4))`.
    #[pyo3(signature = (actions, active, worlds, movers=None))]
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        actions: PyReadonlyArray2<'py, f64>,
        active: PyReadonlyArray1<'py, bool>,
        worlds: Vec<Py<PyWorld>>,
        movers: Option<Vec<Option<PyReadonlyArray3<'py, f64>>>>,
    ) -> PyResult<Bound<'py, PyTuple>> {
        let n = self.envs.len();
        let acts: Vec<[f64; 2]> = rows("actions", &actions)?.to_vec();
        let active: Vec<bool> = active
            .as_slice()
            .map_err(|_| invalid("active must be a C-contiguous bool array"))?
            .to_vec();
        if acts.len() != n || active.len() != n || worlds.len() != n {
            return Err(invalid(format!(
                "a batch of {n} needs {n} actions, active flags and worlds, got {}, {} and {}",
                acts.len(),
                active.len(),
                worlds.len()
            )));
        }
        let placed: Vec<Vec<Vec<[f64; 3]>>> = match &movers {
            None => vec![Vec::new(); n],
            Some(list) => {
                if list.len() != n {
                    return Err(invalid(format!(
                        "movers must hold one entry per environment ({n}), got {}",
                        list.len()
                    )));
                }
                let mut out = Vec::with_capacity(n);
                for (i, m) in list.iter().enumerate() {
                    out.push(match m {
                        None => Vec::new(),
                        Some(a) => {
                            let shape = a.shape();
                            let per = shape[1];
                            let flat = rows::<f64, 3, _>(&format!("movers[{i}]"), a)?;
                            if per == 0 {
                                vec![Vec::new(); shape[0]]
                            } else {
                                flat.chunks(per).map(<[[f64; 3]]>::to_vec).collect()
                            }
                        }
                    });
                }
                out
            }
        };
        let shared: Vec<&PyWorld> = worlds.iter().map(|w| w.get()).collect();
        let b = self.lidar.beams();
        let Self {
            params,
            grid,
            lidar,
            envs,
        } = self;
        let (reports, ranges, tails) = detach(py, |cancel| {
            let inputs: Vec<EnvInput<'_>> = (0..n)
                .map(|i| EnvInput {
                    action: active[i].then_some(acts[i]),
                    world: &shared[i].inner,
                    movers: placed[i].iter().map(Vec::as_slice).collect(),
                })
                .collect();
            let mut ranges = vec![0.0; n * b];
            let mut tails = vec![[0.0; 4]; n];
            let reports = step_batch(
                params,
                grid,
                envs,
                &inputs,
                lidar,
                &mut ranges,
                &mut tails,
                cancel,
            )?;
            Ok((reports, ranges, tails))
        })?;
        let envs = &self.envs;
        let distance: Vec<f64> = envs.iter().map(|e| e.distance).collect();
        let before: Vec<f64> = reports.iter().map(|r| r.before).collect();
        let ran: Vec<u32> = reports.iter().map(|r| r.ran).collect();
        let steps: Vec<u64> = envs.iter().map(|e| e.steps).collect();
        let collided: Vec<bool> = envs.iter().map(|e| e.collided).collect();
        let reached: Vec<bool> = envs.iter().map(|e| e.reached).collect();
        let ranges =
            Array2::from_shape_vec((n, b), ranges).map_err(|e| invalid(format!("scan shape: {e}")))?;
        let tails = Array2::from_shape_vec((n, 4), tails.into_flattened())
            .map_err(|e| invalid(format!("tail shape: {e}")))?;
        PyTuple::new(
            py,
            [
                states_array(py, envs)?.into_any(),
                distance.into_pyarray(py).into_any(),
                before.into_pyarray(py).into_any(),
                ran.into_pyarray(py).into_any(),
                steps.into_pyarray(py).into_any(),
                collided.into_pyarray(py).into_any(),
                reached.into_pyarray(py).into_any(),
                ranges.into_pyarray(py).into_any(),
                tails.into_pyarray(py).into_any(),
            ],
        )
    }

    /// `(n, 5)` true states `(x, y, theta, v, omega)`.
    fn states<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        states_array(py, &self.envs)
    }

    /// The contact of environment `i`'s episode: None, or `(time, state (5,), clearance)`.
    fn contact(&self, i: usize) -> PyResult<Option<(f64, [f64; 5], f64)>> {
        Ok(self.env(i)?.plant.contact.map(|c| (c.time, c.state, c.clearance)))
    }

    /// The loops of environment `i`: `((filtered_setpoint, integral, derivative,
    /// previous_measurement)` linear, the same angular).
    fn pid(&self, i: usize) -> PyResult<([f64; 4], [f64; 4])> {
        let p = self.env(i)?.pid;
        let f = |s: PidState| [s.sf, s.integral, s.df, s.m_prev];
        Ok((f(p[0]), f(p[1])))
    }

    /// Wheel speeds `(left, right)` (rad/s) and wheel rotations `(left, right)` (rad) of
    /// environment `i`.
    fn wheels(&self, i: usize) -> PyResult<([f64; 2], [f64; 2])> {
        let s = &self.env(i)?.plant;
        Ok((s.wheels, s.angles))
    }
}

/// `(count, 4)` noise draws of an episode seeded `seed`, in the order its control steps use
/// them: two uniform in [0, 1) (slip), two standard normal (ground-speed noise).
#[pyfunction]
pub fn plant_noise(py: Python<'_>, seed: u64, count: usize) -> PyResult<Bound<'_, PyArray2<f64>>> {
    if count > MAX_DRAWS {
        return Err(invalid(format!("count must be at most {MAX_DRAWS}, got {count}")));
    }
    let mut rng = trinav_core::sim::env::NoiseSource::new(seed);
    let mut flat = Vec::with_capacity(count * 4);
    for _ in 0..count {
        let d = rng.draw();
        flat.extend([d.uniform[0], d.uniform[1], d.normal[0], d.normal[1]]);
    }
    Ok(Array2::from_shape_vec((count, 4), flat)
        .map_err(|e| invalid(format!("draws shape: {e}")))?
        .into_pyarray(py))
}

/// One plant step from `state` `(x, y, theta, v, omega)` (wheels set to produce `v,
/// omega`) holding `u` `(u_forward, u_turn)` for `dt` s with the draws `(u_l, u_r, n_l,
/// n_r)`, in `world` (None: no collisions). Returns `(state (5,), wheels (2,), angles (2,),
/// contact or None)`.
#[pyfunction]
#[pyo3(signature = (plant, state, u, dt, draws, world=None, footprint=None))]
#[allow(clippy::too_many_arguments, clippy::type_complexity)]
pub fn plant_step(
    py: Python<'_>,
    plant: &Bound<'_, PyDict>,
    state: [f64; 5],
    u: (f64, f64),
    dt: f64,
    draws: [f64; 4],
    world: Option<&PyWorld>,
    footprint: Option<PyReadonlyArray2<'_, f64>>,
) -> PyResult<([f64; 5], [f64; 2], [f64; 2], Option<(f64, [f64; 5], f64)>)> {
    let p = plant_params(plant, footprint)?;
    if !(state.iter().all(|v| v.is_finite()) && u.0.is_finite() && u.1.is_finite()) {
        return Err(invalid("state and motor signals must be finite"));
    }
    let grid = Grid::new(dt, p.substep, p.motor_tau).map_err(to_py)?;
    let world = world.map(|w| &w.inner);
    let d = Draws {
        uniform: [draws[0], draws[1]],
        normal: [draws[2], draws[3]],
    };
    let s = detach(py, |_| {
        let mut s = PlantState::new(&p, state);
        plant::step(&p, &grid, &mut s, u, d, world);
        Ok(s)
    })?;
    Ok((
        s.state(),
        s.wheels,
        s.angles,
        s.contact.map(|c| (c.time, c.state, c.clearance)),
    ))
}

/// Motor signals `(k, 2)` of the velocity loops run from a reset over the setpoints and
/// measurements `(k, 2)` `(v, omega)`.
#[pyfunction]
pub fn pid_steps<'py>(
    py: Python<'py>,
    linear: &Bound<'py, PyDict>,
    angular: &Bound<'py, PyDict>,
    turn_priority: bool,
    setpoints: PyReadonlyArray2<'py, f64>,
    measured: PyReadonlyArray2<'py, f64>,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let pid = velocity_pid(linear, angular, turn_priority)?;
    let sp: Vec<[f64; 2]> = rows("setpoints", &setpoints)?.to_vec();
    let ms: Vec<[f64; 2]> = rows("measured", &measured)?.to_vec();
    if sp.len() != ms.len() || sp.len() > MAX_DRAWS {
        return Err(invalid(format!(
            "setpoints and measured must have the same length (at most {MAX_DRAWS}), got {} and {}",
            sp.len(),
            ms.len()
        )));
    }
    if !sp.iter().chain(&ms).all(|r| r[0].is_finite() && r[1].is_finite()) {
        return Err(invalid("setpoints and measured must be finite"));
    }
    let out = detach(py, |_| {
        let mut st = [PidState::default(); 2];
        Ok(sp
            .iter()
            .zip(&ms)
            .flat_map(|(s, m)| {
                let (uf, ut) = pid.step(&mut st, *s, *m);
                [uf, ut]
            })
            .collect::<Vec<f64>>())
    })?;
    let k = sp.len();
    Ok(Array2::from_shape_vec((k, 2), out)
        .map_err(|e| invalid(format!("output shape: {e}")))?
        .into_pyarray(py))
}
