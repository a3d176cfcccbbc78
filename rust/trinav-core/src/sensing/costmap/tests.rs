use super::*;
use crate::cancel::Never;
use crate::geometry::{Bounds, Obstacles};
use crate::test_rng::Lcg;

fn open_world(size: f64) -> World {
    World::new(&[], Bounds::new(0.0, size, 0.0, size).unwrap()).unwrap()
}

/// Range (m) along the ray from `p` at `angle` to the first circle or bound, capped at
/// `range_max`: the closed-form answer the lidar would give.
fn ray_range(p: [f64; 2], angle: f64, circles: &[[f64; 3]], bounds: [f64; 4], range_max: f64) -> f64 {
    let (dx, dy) = (angle.cos(), angle.sin());
    let mut best = range_max;
    for &[cx, cy, r] in circles {
        let (fx, fy) = (p[0] - cx, p[1] - cy);
        let b = fx * dx + fy * dy;
        let c = fx * fx + fy * fy - r * r;
        let disc = b * b - c;
        if disc >= 0.0 {
            let t = -b - disc.sqrt();
            if t >= 0.0 && t < best {
                best = t;
            }
        }
    }
    for (t, ok) in [
        ((bounds[0] - p[0]) / dx, dx < 0.0),
        ((bounds[1] - p[0]) / dx, dx > 0.0),
        ((bounds[2] - p[1]) / dy, dy < 0.0),
        ((bounds[3] - p[1]) / dy, dy > 0.0),
    ] {
        if ok && t < best {
            best = t;
        }
    }
    best
}

#[test]
fn the_grid_matches_the_occupancy_grid_of_the_world() {
    let world = World::new(&[[1.0, 1.0, 0.3]], Bounds::new(-1.0, 2.93, 0.5, 3.0).unwrap()).unwrap();
    let map = Costmap::new(&world, 0.2, CostmapConfig::default(), &Never).unwrap();
    let grid = crate::OccupancyGrid::from_world(&world, 0.05, 0.0).unwrap();
    assert_eq!((map.rows(), map.cols()), (grid.rows(), grid.cols()));
    assert_eq!(map.origin(), grid.origin());
}

#[test]
fn the_static_layer_is_the_cost_of_the_exact_distance() {
    let circles = [[1.0, 1.2, 0.37], [2.3, 0.8, 0.21]];
    let world = World::new(&circles, Bounds::new(0.0, 3.0, 0.0, 2.5).unwrap()).unwrap();
    let config = CostmapConfig {
        inflation_radius: 0.9,
        cost_scaling: 3.0,
        ..CostmapConfig::default()
    };
    let map = Costmap::new(&world, 0.25, config, &Never).unwrap();
    for row in 0..map.rows() {
        for col in 0..map.cols() {
            let [x, y] = map.cell_center(row, col);
            // The brute-force distance: every circle and the four sides.
            let d = circles
                .iter()
                .map(|c| (x - c[0]).hypot(y - c[1]) - c[2])
                .chain([x, 3.0 - x, y, 2.5 - y])
                .fold(f64::INFINITY, f64::min);
            let want = inflation_cost(d, 0.25, 0.9, 3.0);
            let got = map.static_costs()[row * map.cols() + col];
            // Cells within rounding of a cost step may go either way.
            let near_step = [d - 1e-12, d + 1e-12]
                .iter()
                .any(|&e| inflation_cost(e, 0.25, 0.9, 3.0) != want);
            assert!(
                got == want || near_step,
                "cell ({row}, {col}) d {d}: {got} != {want}"
            );
        }
    }
}

#[test]
fn walls_make_the_cells_they_cross_lethal() {
    let world = World::build(
        Obstacles {
            walls: &[[0.52, 0.52, 1.48, 1.13]],
            ..Obstacles::default()
        },
        Bounds::new(0.0, 2.0, 0.0, 2.0).unwrap(),
        &Never,
    )
    .unwrap();
    let config = CostmapConfig {
        resolution: 0.1,
        ..CostmapConfig::default()
    };
    let map = Costmap::new(&world, 0.0, config, &Never).unwrap();
    for row in 0..map.rows() {
        for col in 0..map.cols() {
            // Sample the segment densely: a cell it crosses holds a sample (the segment
            // crosses no cell at a single corner point here).
            let crossed = (0..=10_000).any(|k| {
                let t = k as f64 / 10_000.0;
                let (x, y) = (0.52 + t * 0.96, 0.52 + t * 0.61);
                map.world_to_cell(x, y) == Some((row, col))
            });
            let lethal = map.static_costs()[row * map.cols() + col] == LETHAL;
            assert_eq!(lethal, crossed, "cell ({row}, {col})");
        }
    }
}

#[test]
fn a_single_mark_inflates_by_the_formula() {
    let world = open_world(10.0);
    let config = CostmapConfig {
        resolution: 0.05,
        inflation_radius: 0.8,
        cost_scaling: 4.0,
        ..CostmapConfig::default()
    };
    let radius = 0.3;
    let mut map = Costmap::new(&world, radius, config, &Never).unwrap();
    // From (3, 5.025) a beam along +x hits at 2 m: the endpoint cell is (100, 100).
    assert!(map
        .update([3.0, 5.025, 0.0], &[2.0], &[0.0], 8.0, &Never)
        .unwrap());
    let (mr, mc) = map.world_to_cell(5.0, 5.025).unwrap();
    assert_eq!((mr, mc), (100, 100));
    assert_eq!(map.marked().iter().filter(|&&m| m).count(), 1);
    for row in 60..140usize {
        for col in 60..140usize {
            let d = 0.05 * ((row as f64 - 100.0).powi(2) + (col as f64 - 100.0).powi(2)).sqrt();
            let want = if d == 0.0 {
                LETHAL
            } else if d < radius {
                INSCRIBED
            } else if d <= 0.8 {
                (252.0 * (-4.0 * (d - radius)).exp()).floor() as u8
            } else {
                0
            };
            // Static: the bounds are at least 4.3 m away.
            assert_eq!(
                map.obstacle_costs()[row * map.cols() + col],
                want,
                "({row}, {col})"
            );
            assert_eq!(map.cost(row, col), want);
        }
    }
}

#[test]
fn beams_clear_what_they_pass_and_misses_clear_to_the_range() {
    let world = open_world(10.0);
    let mut map = Costmap::new(&world, 0.2, CostmapConfig::default(), &Never).unwrap();
    // Marks at 4, 3 and 2 m along +x from (1.025, 5.025), by three scans (each nearer
    // one, so that no beam passes an earlier mark).
    for r in [4.0, 3.0, 2.0] {
        map.update([1.025, 5.025, 0.0], &[r], &[0.0], 8.0, &Never)
            .unwrap();
    }
    let marked = |m: &Costmap, x: f64| {
        let (r, c) = m.world_to_cell(x, 5.025).unwrap();
        m.marked()[r * m.cols() + c]
    };
    assert!(marked(&map, 3.025) && marked(&map, 4.025) && marked(&map, 5.025));
    // A reading at 3.5 m clears the marks at 2 and 3 m, keeps the one at 4 m, marks 3.5 m.
    assert!(map
        .update([1.025, 5.025, 0.0], &[3.5], &[0.0], 8.0, &Never)
        .unwrap());
    assert!(!marked(&map, 3.025) && !marked(&map, 4.025));
    assert!(marked(&map, 4.525) && marked(&map, 5.025));
    // A miss (range_max) clears up to range_max, the cell at range_max included.
    assert!(map
        .update([1.025, 5.025, 0.0], &[8.0], &[0.0], 4.0, &Never)
        .unwrap());
    assert!(!marked(&map, 4.525) && !marked(&map, 5.025));
    assert_eq!(map.marked().iter().filter(|&&m| m).count(), 0);
    // With nothing marked, the master costs are the static ones again.
    assert_eq!(map.costs(), map.static_costs());
    // NaN and infinite ranges are skipped.
    assert!(!map
        .update(
            [1.025, 5.025, 0.0],
            &[f64::NAN, f64::INFINITY],
            &[0.0, 1.0],
            4.0,
            &Never
        )
        .unwrap());
}

#[test]
fn the_obstacle_range_limits_marking_but_not_clearing() {
    let world = open_world(10.0);
    let config = CostmapConfig {
        obstacle_range: 2.5,
        ..CostmapConfig::default()
    };
    let mut map = Costmap::new(&world, 0.2, config, &Never).unwrap();
    map.update([1.025, 5.025, 0.0], &[2.0], &[0.0], 8.0, &Never)
        .unwrap();
    assert_eq!(map.marked().iter().filter(|&&m| m).count(), 1);
    // A return at 3 m is beyond the obstacle range: it clears the mark at 2 m, marks nothing.
    map.update([1.025, 5.025, 0.0], &[3.0], &[0.0], 8.0, &Never)
        .unwrap();
    assert_eq!(map.marked().iter().filter(|&&m| m).count(), 0);
}

#[test]
fn incremental_updates_equal_a_full_rebuild() {
    let bounds = [0.0, 12.0, 0.0, 9.0];
    let mut rng = Lcg::new(7);
    let circles: Vec<[f64; 3]> = (0..14)
        .map(|_| [12.0 * rng.unit(), 9.0 * rng.unit(), 0.1 + 0.5 * rng.unit()])
        .collect();
    let world = World::new(&circles[..7], Bounds::new(0.0, 12.0, 0.0, 9.0).unwrap()).unwrap();
    let config = CostmapConfig {
        resolution: 0.1,
        obstacle_range: 5.0,
        ..CostmapConfig::default()
    };
    let mut map = Costmap::new(&world, 0.25, config, &Never).unwrap();
    let beams = 90;
    let angles: Vec<f64> = (0..beams)
        .map(|k| k as f64 * std::f64::consts::TAU / beams as f64)
        .collect();
    for step in 0..40 {
        let pose = [12.0 * rng.unit(), 9.0 * rng.unit(), 6.0 * rng.unit() - 3.0];
        // All 14 circles are in the truth; half of them are not on the map.
        let ranges: Vec<f64> = angles
            .iter()
            .map(|&a| {
                let r = ray_range([pose[0], pose[1]], pose[2] + a, &circles, bounds, 6.0);
                if rng.unit() < 0.05 {
                    f64::NAN
                } else {
                    r
                }
            })
            .collect();
        let before = map.costs().to_vec();
        let changed = map.update(pose, &ranges, &angles, 6.0, &Never).unwrap();
        assert_eq!(changed, before != map.costs(), "step {step}");
        let mut full = map.clone();
        assert!(
            !full.rebuild(&Never).unwrap(),
            "step {step}: the update missed a cell"
        );
        assert_eq!(full.obstacle_costs(), map.obstacle_costs());
        for (i, ((&m, &s), &o)) in map
            .costs()
            .iter()
            .zip(map.static_costs())
            .zip(map.obstacle_costs().iter())
            .enumerate()
        {
            assert_eq!(m, s.max(o), "cell {i}");
        }
    }
}

#[test]
fn bad_input_is_refused_and_changes_nothing() {
    let world = open_world(4.0);
    let bad = |c: CostmapConfig| Costmap::new(&world, 0.2, c, &Never).unwrap_err();
    let d = CostmapConfig::default();
    assert!(
        matches!(bad(CostmapConfig { resolution: 0.0, ..d }), Error::InvalidInput(m) if m.contains("resolution"))
    );
    assert!(
        matches!(bad(CostmapConfig { inflation_radius: -1.0, ..d }), Error::InvalidInput(m) if m.contains("inflation_radius"))
    );
    assert!(
        matches!(bad(CostmapConfig { cost_scaling: f64::NAN, ..d }), Error::InvalidInput(m) if m.contains("cost_scaling"))
    );
    assert!(
        matches!(bad(CostmapConfig { obstacle_range: 0.0, ..d }), Error::InvalidInput(m) if m.contains("obstacle_range"))
    );
    assert!(
        matches!(bad(CostmapConfig { resolution: 1e-6, ..d }), Error::InvalidInput(m) if m.contains("more than"))
    );
    assert!(Costmap::new(&world, -0.1, d, &Never).is_err());
    let mut map = Costmap::new(&world, 0.2, d, &Never).unwrap();
    map.update([2.0, 2.0, 0.0], &[1.0], &[0.0], 8.0, &Never).unwrap();
    let before = map.clone();
    let errs = [
        map.update([f64::NAN, 2.0, 0.0], &[1.0], &[0.0], 8.0, &Never),
        map.update([2.0, 2.0, 0.0], &[1.0, 1.0], &[0.0], 8.0, &Never),
        map.update([2.0, 2.0, 0.0], &[0.5, -1.0], &[1.0, 0.0], 8.0, &Never),
        map.update([2.0, 2.0, 0.0], &[0.5], &[f64::INFINITY], 8.0, &Never),
        map.update([2.0, 2.0, 0.0], &[0.5], &[0.0], 0.0, &Never),
    ];
    for e in errs {
        assert!(matches!(e, Err(Error::InvalidInput(_))), "{e:?}");
    }
    assert_eq!(map.marked(), before.marked());
    assert_eq!(map.costs(), before.costs());
    // Cancelled: interrupted.
    let stop = || true;
    let angles = vec![0.0; 100];
    let ranges = vec![1.0; 100];
    assert_eq!(
        map.update([2.0, 2.0, 0.0], &ranges, &angles, 8.0, &stop),
        Err(Error::Interrupted)
    );
}

#[test]
fn a_sensor_outside_the_map_traces_only_the_cells_inside() {
    let world = open_world(4.0);
    let mut map = Costmap::new(&world, 0.2, CostmapConfig::default(), &Never).unwrap();
    // From (-1, 2) along +x, hit at 3 m: the mark at x = 2.
    assert!(map
        .update([-1.0, 2.01, 0.0], &[3.0], &[0.0], 8.0, &Never)
        .unwrap());
    assert_eq!(map.marked().iter().filter(|&&m| m).count(), 1);
    assert!(
        map.marked()[map
            .world_to_cell(2.0, 2.01)
            .map(|(r, c)| r * map.cols() + c)
            .unwrap()]
    );
    // Beams that miss the map, or end outside it, mark nothing.
    assert!(!map
        .update([-1.0, 2.01, 0.0], &[3.0], &[3.1], 8.0, &Never)
        .unwrap());
    assert!(map.update([1.0, 2.01, 0.0], &[7.0], &[0.0], 8.0, &Never).unwrap());
    assert_eq!(map.marked().iter().filter(|&&m| m).count(), 0);
}

/// The cells of the Bresenham line from `(0, 0)` to `(dr, dc)`, by the stepping of the
/// all-octant algorithm (an independent copy of [`Costmap::trace`]'s).
fn stepped_line(dr: i64, dc: i64) -> Vec<(i64, i64)> {
    let (ar, ac, sr, sc) = (dr.abs(), dc.abs(), dr.signum(), dc.signum());
    let (mut r, mut c, mut err) = (0, 0, ac - ar);
    let mut out = vec![(0, 0)];
    while (r, c) != (dr, dc) {
        let e2 = 2 * err;
        if e2 > -ar {
            err -= ar;
            c += sc;
        }
        if e2 < ac {
            err += ac;
            r += sr;
        }
        out.push((r, c));
    }
    out
}

#[test]
fn the_closed_form_line_is_the_traced_line() {
    for dr in -60i64..=60 {
        for dc in -60i64..=60 {
            if (dr, dc) == (0, 0) {
                continue;
            }
            let line = stepped_line(dr, dc);
            for clear_last in [false, true] {
                let ray = Ray::new(dr, dc, clear_last);
                let mut want: Vec<(i64, i64)> = line[1..].to_vec();
                if !clear_last {
                    want.pop();
                }
                let mut got = Vec::new();
                for r in dr.min(0) - 1..=dr.max(0) + 1 {
                    for c in dc.min(0) - 1..=dc.max(0) + 1 {
                        if ray.clears(r, c) {
                            got.push((r, c));
                        }
                    }
                }
                want.sort_unstable();
                assert_eq!(got, want, "line to ({dr}, {dc}), clear_last {clear_last}");
            }
        }
    }
}

#[test]
fn the_pseudo_angle_grows_with_the_angle_no_faster_than_it() {
    let n = 100_000;
    let mut last = pseudo_angle(1.0, 0.0);
    assert_eq!(last, 0.0);
    for k in 1..n {
        let a = k as f64 * std::f64::consts::TAU / n as f64;
        let p = pseudo_angle(a.cos(), a.sin());
        assert!((0.0..4.0).contains(&p), "{a}: {p}");
        assert!(
            p > last && p - last <= std::f64::consts::TAU / n as f64 + 1e-12,
            "{a}"
        );
        last = p;
    }
}

/// The obstacle layer by the rule of the module documentation, stepping along every beam:
/// the model that [`Costmap::update`]'s mark-by-mark clearing must match.
fn stepped_update(
    map: &Costmap,
    marked: &mut [bool],
    pose: [f64; 3],
    ranges: &[f64],
    angles: &[f64],
    range_max: f64,
) {
    let extent = map.extent();
    let (x, y) = (pose[0], pose[1]);
    let mut endpoints = Vec::new();
    for (&r, &a) in ranges.iter().zip(angles) {
        if !r.is_finite() {
            continue;
        }
        let hit = r < range_max;
        let length = if hit { r } else { range_max };
        let end = [x + length * (pose[2] + a).cos(), y + length * (pose[2] + a).sin()];
        let Some((t0, t1)) = clip([x, y], end, extent) else {
            continue;
        };
        let (dx, dy) = (end[0] - x, end[1] - y);
        let first = map.clamped_cell([x + t0 * dx, y + t0 * dy]);
        let last = map.clamped_cell(if t1 < 1.0 { [x + t1 * dx, y + t1 * dy] } else { end });
        let line = stepped_line(last.0 - first.0, last.1 - first.1);
        for (k, &(r, c)) in line.iter().enumerate() {
            let (is_first, is_last) = (k == 0, k + 1 == line.len());
            if (!is_first || t0 > 0.0) && (!is_last || t1 < 1.0 || !hit) {
                marked[((first.0 + r) * map.cols() as i64 + first.1 + c) as usize] = false;
            }
        }
        let i = last.0 as usize * map.cols() + last.1 as usize;
        if hit && r < map.config().obstacle_range && t1 >= 1.0 && !map.known[i] {
            endpoints.push(i);
        }
    }
    for i in endpoints {
        marked[i] = true;
    }
}

#[test]
fn updates_equal_the_stepped_rule_and_a_full_rebuild_over_many_scans() {
    let mut rng = Lcg::new(11);
    for case in 0..6 {
        let (w, h) = (4.0 + 10.0 * rng.unit(), 4.0 + 10.0 * rng.unit());
        let bounds = [0.0, w, 0.0, h];
        let circles: Vec<[f64; 3]> = (0..20)
            .map(|_| [w * rng.unit(), h * rng.unit(), 0.05 + 0.5 * rng.unit()])
            .collect();
        let world = World::new(&circles[..6], Bounds::new(0.0, w, 0.0, h).unwrap()).unwrap();
        let config = CostmapConfig {
            resolution: [0.05, 0.07, 0.1, 0.13][case % 4],
            inflation_radius: 0.3 + 0.6 * rng.unit(),
            obstacle_range: if case % 3 == 0 { 3.0 } else { f64::INFINITY },
            ..CostmapConfig::default()
        };
        let mut map = Costmap::new(&world, 0.1 + 0.3 * rng.unit(), config, &Never).unwrap();
        let mut model = map.marked().to_vec();
        let beams = 1 + rng.index() % 400;
        let range_max = 2.0 + 6.0 * rng.unit();
        let mut pose = [w * rng.unit(), h * rng.unit(), 0.0];
        for step in 0..60 {
            // Mostly a drive (small steps), sometimes a jump, now and then off the map.
            if rng.unit() < 0.15 {
                pose = [w * (1.4 * rng.unit() - 0.2), h * (1.4 * rng.unit() - 0.2), 0.0];
            } else {
                pose[0] += 0.2 * rng.unit() - 0.1;
                pose[1] += 0.2 * rng.unit() - 0.1;
            }
            pose[2] = 6.0 * rng.unit() - 3.0;
            let angles: Vec<f64> = if rng.unit() < 0.5 {
                (0..beams)
                    .map(|k| k as f64 * std::f64::consts::TAU / beams as f64)
                    .collect()
            } else {
                (0..beams).map(|_| 7.0 * rng.unit() - 3.5).collect()
            };
            let ranges: Vec<f64> = angles
                .iter()
                .map(|&a| {
                    let r = ray_range([pose[0], pose[1]], pose[2] + a, &circles, bounds, range_max);
                    let u = rng.unit();
                    if u < 0.05 {
                        f64::NAN
                    } else if u < 0.1 {
                        f64::INFINITY
                    } else {
                        (r + 0.03 * rng.unit()).max(0.0)
                    }
                })
                .collect();
            let before = map.costs().to_vec();
            let changed = map.update(pose, &ranges, &angles, range_max, &Never).unwrap();
            stepped_update(&map, &mut model, pose, &ranges, &angles, range_max);
            assert_eq!(map.marked(), &model[..], "case {case} step {step}: marks");
            assert_eq!(changed, before != map.costs(), "case {case} step {step}");
            let mut full = map.clone();
            assert!(
                !full.rebuild(&Never).unwrap(),
                "case {case} step {step}: missed a cell"
            );
            assert_eq!(
                full.obstacle_costs(),
                map.obstacle_costs(),
                "case {case} step {step}"
            );
        }
    }
}

#[test]
fn an_interrupted_update_is_made_good_by_the_next() {
    use std::sync::atomic::{AtomicUsize, Ordering};
    let world = open_world(6.0);
    let mut map = Costmap::new(&world, 0.2, CostmapConfig::default(), &Never).unwrap();
    let angles: Vec<f64> = (0..400).map(|k| k as f64 * 0.0157).collect();
    map.update([3.0, 3.0, 0.0], &[1.5; 400], &angles, 8.0, &Never)
        .unwrap();
    // Stopped at its n-th check (while casting, clearing or stamping), the costs may lag the
    // marks; the next update brings them all up to date.
    for n in 1..16 {
        let mut cut = map.clone();
        let calls = AtomicUsize::new(0);
        let stop = || calls.fetch_add(1, Ordering::Relaxed) + 1 >= n;
        if cut.update([3.0, 3.0, 0.0], &[2.5; 400], &angles, 8.0, &stop) != Err(Error::Interrupted) {
            break;
        }
        cut.update([3.0, 3.0, 0.0], &[1.0], &[0.0], 8.0, &Never).unwrap();
        let mut full = cut.clone();
        assert!(!full.rebuild(&Never).unwrap(), "stopped at check {n}");
    }
}
