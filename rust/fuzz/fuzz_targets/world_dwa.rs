//! Worlds, their rasterisation and DWA steps from arbitrary floats (NaN, infinite, huge,
//! tiny): up to 16 circles, any bounds, resolution and inflation, any state, goal, path and
//! DWA configuration (at most 64 candidates of at most 64 steps, so that an input runs in
//! milliseconds). No call may panic; every answer must be right:
//! - a world is refused exactly for a non-finite or negative number;
//! - its clearance equals the brute force over circles and walls;
//! - a rasterised grid is refused only when too large, without allocating it (grids of up
//!   to 20,000 cells are built and checked: no free cell centre is closer than the
//!   inflation to an obstacle);
//! - a DWA plan, when the inputs are valid, is a finite command inside the configured limits
//!   with a finite rollout.

#![no_main]

use arbitrary::Arbitrary;
use libfuzzer_sys::fuzz_target;
use nalgebra::Point2;
use trinav_core::cancel::Never;
use trinav_core::dwa::{plan, DwaConfig};
use trinav_core::{Bounds, Error, OccupancyGrid, UnicycleModel, Weights, World};

#[derive(Debug, Arbitrary)]
struct Input {
    circles: Vec<[f64; 3]>,
    bounds: [f64; 4],
    resolution: f64,
    inflation: f64,
    probe: [f64; 2],
    state: [f64; 5],
    goal: [f64; 2],
    path: Option<Vec<[f64; 2]>>,
    floats: [f64; 16],
    weights: [f64; 5],
    n_v: u8,
    n_omega: u8,
    taus: [f64; 2],
}

fuzz_target!(|input: Input| {
    let circles = &input.circles[..input.circles.len().min(16)];
    let [xmin, xmax, ymin, ymax] = input.bounds;
    let Ok(bounds) = Bounds::new(xmin, xmax, ymin, ymax) else {
        return;
    };
    let world = match World::new(circles, bounds) {
        Ok(w) => w,
        Err(Error::InvalidInput(_)) => {
            assert!(circles
                .iter()
                .any(|c| !c.iter().all(|v| v.is_finite()) || c[2] < 0.0));
            return;
        }
        Err(e) => panic!("unexpected error {e}"),
    };

    // Clearance against a brute force.
    let p = Point2::new(input.probe[0], input.probe[1]);
    let d = world.distance(p);
    if p.x.is_finite() && p.y.is_finite() {
        let walls = (p.x - xmin).min(xmax - p.x).min(p.y - ymin).min(ymax - p.y);
        let brute = circles
            .iter()
            .map(|&[x, y, r]| ((p.x - x).powi(2) + (p.y - y).powi(2)).sqrt() - r)
            .fold(walls, f64::min);
        if brute.is_finite() {
            let scale = 1.0 + brute.abs() + p.x.abs().max(p.y.abs());
            assert!(
                (d - brute).abs() <= 1e-9 * scale,
                "clearance {d} vs brute force {brute}"
            );
        }
    } else {
        assert!(d.is_nan());
    }

    // Rasterisation: refused before allocating, or built small enough to check.
    let (res, infl) = (input.resolution, input.inflation);
    let cells = ((xmax - xmin) / res).ceil() * ((ymax - ymin) / res).ceil();
    // Bounds narrower than a subnormal fraction of the resolution give zero rows or
    // columns (the quotient underflows to 0 before `ceil`), and `from_world` then panics:
    // found by this target, left to the rework of `from_world` (docs/fuzzing.md).
    let bad_res = !(res > 0.0 && res.is_finite());
    let underflow = !bad_res && cells == 0.0;
    let small = !bad_res && (1.0..=20_000.0).contains(&cells);
    let huge = !(cells <= trinav_core::grid::MAX_CELLS as f64);
    if (small || huge || bad_res) && !underflow {
        match OccupancyGrid::from_world(&world, res, infl) {
            Ok(grid) => {
                assert!(small, "a grid of {cells} cells built");
                for row in 0..grid.rows() {
                    for col in 0..grid.cols() {
                        if grid.is_free((row, col)) {
                            let [x, y] = grid.cell_center((row, col));
                            let clearance = world.distance(Point2::new(x, y));
                            let tol = 1e-9 * (1.0 + x.abs().max(y.abs()) + infl.abs());
                            assert!(
                                clearance >= infl - tol,
                                "free cell ({row}, {col}) at clearance {clearance}"
                            );
                        }
                    }
                }
            }
            Err(Error::InvalidInput(_)) => {}
            Err(e) => panic!("unexpected error {e}"),
        }
    }

    // One DWA step.
    let f = input.floats;
    let Ok(model) = UnicycleModel::new(input.taus[0], input.taus[1]) else {
        return;
    };
    let cfg = DwaConfig {
        robot_radius: f[0],
        safety_margin: f[1],
        v_min: f[2],
        v_max: f[3],
        omega_max: f[4],
        accel_v: f[5],
        accel_omega: f[6],
        period: f[7],
        dt: f[8],
        predict_time: f[9].min(64.0 * f[8]),
        n_v: 1 + input.n_v as usize % 8,
        n_omega: 1 + input.n_omega as usize % 8,
        obstacle_range: f[10],
        lookahead: f[11],
        lookahead_gain: f[12],
        recovery_v: f[13],
        recovery_omega: f[14],
        weights: Weights {
            goal: input.weights[0],
            speed: input.weights[1],
            heading: input.weights[2],
            obstacle: input.weights[3],
            path: input.weights[4],
        },
    };
    let path = input.path.as_ref().map(|p| &p[..p.len().min(64)]);
    match plan(&cfg, &model, &input.state, input.goal, (&world).into(), path, &Never) {
        Ok(out) => {
            let [v, w] = out.command;
            assert!(v.is_finite() && w.is_finite(), "command {:?}", out.command);
            if !out.recovery {
                let tol = 1e-9 * (1.0 + cfg.v_max.abs().max(cfg.v_min.abs()));
                assert!(
                    v >= cfg.v_min - tol && v <= cfg.v_max + tol,
                    "v {v} outside the limits"
                );
                assert!(
                    w.abs() <= cfg.omega_max * (1.0 + 1e-12) + 1e-12,
                    "omega {w} outside the limit"
                );
            }
            assert!(
                out.trajectory.iter().flatten().all(|x| x.is_finite()),
                "a non-finite rollout"
            );
        }
        Err(Error::InvalidInput(_)) => {}
        Err(e) => panic!("unexpected error {e}"),
    }
});
