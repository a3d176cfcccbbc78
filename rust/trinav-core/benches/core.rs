//! Criterion benchmarks of the core's hot loops, the Rust-side view of `benches/` (Python):
//! `cargo bench -p trinav-core`.

use criterion::{criterion_group, criterion_main, Criterion};
use nalgebra::{Isometry2, Point2};
use parry2d_f64::query::{self as pq, PointQuery};
use parry2d_f64::shape::{Ball, ConvexPolygon, Cuboid, Segment};
use std::hint::black_box;
use trinav_core::cancel::Never;
use trinav_core::dwa::{plan, DwaConfig, MovingDisk, Scene};
use trinav_core::geometry::{Footprint, Obstacles};
use trinav_core::{
    astar, AStarOptions, Bounds, Heuristic, Method, OccupancyGrid, Planner, UnicycleModel, World,
};

mod common;
use common::{forest_circles, lcg};

fn random_grid(n: usize, density: f64) -> OccupancyGrid {
    let mut rnd = lcg(1);
    let mut occ: Vec<bool> = (0..n * n).map(|_| rnd() < density).collect();
    for r in 0..3 {
        for c in 0..3 {
            occ[r * n + c] = false;
            occ[(n - 1 - r) * n + n - 1 - c] = false;
        }
    }
    OccupancyGrid::new(occ, n, n, 1.0, [0.0, 0.0]).expect("valid grid")
}

fn bench_astar(c: &mut Criterion) {
    let n = 1024;
    // Searches on a planner reuse its memory, as replanning on one grid does.
    let planner = Planner::new(random_grid(n, 0.2));
    let mut group = c.benchmark_group("astar-1024x1024-20pct");
    group.sample_size(20);
    for (name, method, heuristic) in [
        ("auto", Method::Auto, Heuristic::Auto),
        ("astar-octile", Method::AStar, Heuristic::Octile),
        ("astar-euclidean", Method::AStar, Heuristic::Euclidean),
        ("jps-octile", Method::JumpPoint, Heuristic::Octile),
        ("astar-bfs", Method::AStar, Heuristic::Bfs),
        ("jps-bfs", Method::JumpPoint, Heuristic::Bfs),
    ] {
        let opts = AStarOptions {
            heuristic,
            method,
            ..Default::default()
        };
        group.bench_function(name, |b| {
            b.iter(|| planner.astar((0, 0), (n - 1, n - 1), black_box(opts)))
        });
    }
    // The one-off function: the memory and the statistic of the choice built every time.
    group.bench_function("auto-one-off", |b| {
        b.iter(|| {
            astar(
                black_box(planner.grid()),
                (0, 0),
                (n - 1, n - 1),
                AStarOptions::default(),
            )
        })
    });
    group.finish();
}

fn bench_rollout(c: &mut Criterion) {
    let (m, steps) = (1000, 40);
    let mut rnd = lcg(5);
    let cmds: Vec<[f64; 2]> = (0..m * steps)
        .map(|_| [rnd() * 1.2 - 0.2, rnd() * 3.0 - 1.5])
        .collect();
    let model = UnicycleModel::default();
    let mut out = vec![[0.0; 5]; m * (steps + 1)];
    c.bench_function("rollout-1000x40", |b| {
        b.iter(|| {
            model.rollout_batch(
                &[[0.0, 0.0, 0.3, 0.2, 0.0]],
                black_box(&cmds),
                steps,
                0.05,
                &mut out,
            )
        })
    });
}

fn bench_dwa(c: &mut Criterion) {
    let mut group = c.benchmark_group("dwa-800x40");
    for n in [25usize, 100, 400] {
        let (circles, bounds) = forest_circles(n);
        let world = World::new(&circles, bounds).expect("world");
        let cfg = DwaConfig {
            n_v: 20,
            n_omega: 40,
            predict_time: 4.0,
            dt: 0.1,
            ..Default::default()
        };
        let model = UnicycleModel::default();
        let state = [0.0, 0.0, 0.3, 0.4, 0.0];
        group.bench_function(format!("{n}-circles"), |b| {
            b.iter(|| {
                plan(
                    &cfg,
                    &model,
                    black_box(&state),
                    [7.6, 2.4],
                    (&world).into(),
                    None,
                    &trinav_core::cancel::Never,
                )
            })
        });
        // The same forest for a rectangle 0.8 m x 0.44 m, the centre 0.2 m from the rear.
        let rect = DwaConfig {
            footprint: Some(
                Footprint::new(&[[0.6, 0.22], [-0.2, 0.22], [-0.2, -0.22], [0.6, -0.22]]).expect("footprint"),
            ),
            ..cfg.clone()
        };
        group.bench_function(format!("{n}-circles-footprint"), |b| {
            b.iter(|| {
                plan(
                    &rect,
                    &model,
                    black_box(&state),
                    [7.6, 2.4],
                    (&world).into(),
                    None,
                    &trinav_core::cancel::Never,
                )
            })
        });
        // The same circles as disks beside a World of the bounds alone (brute force over
        // those a rollout can reach), as the navigator hands over sensed cells; and with
        // ten of them moving at 0.5 m/s, as tracked movers.
        let bare = World::new(&[], bounds).expect("world");
        let still: Vec<MovingDisk> = circles
            .iter()
            .map(|c| MovingDisk::fixed(c[0], c[1], c[2]))
            .collect();
        let mut moving = still.clone();
        for (k, d) in moving.iter_mut().take(10).enumerate() {
            let a = k as f64;
            (d.vx, d.vy) = (0.5 * a.cos(), 0.5 * a.sin());
        }
        for (name, disks) in [("disks", &still), ("disks-10-moving", &moving)] {
            group.bench_function(format!("{n}-{name}"), |b| {
                b.iter(|| {
                    plan(
                        &cfg,
                        &model,
                        black_box(&state),
                        [7.6, 2.4],
                        Scene { world: &bare, disks },
                        None,
                        &trinav_core::cancel::Never,
                    )
                })
            });
        }
    }
    group.finish();
}

/// A convex polygon of `k` vertices around `(x, y)`, counter-clockwise.
fn polygon(rnd: &mut impl FnMut() -> f64, x: f64, y: f64, size: f64, k: usize) -> Vec<[f64; 2]> {
    let rot = rnd() * 6.0;
    (0..k)
        .map(|j| {
            let a = rot + (j as f64 + 0.5 * rnd()) * std::f64::consts::TAU / k as f64;
            [x + size * a.cos(), y + 0.7 * size * a.sin()]
        })
        .collect()
}

/// Worlds of `n` shapes of one kind at the DWA benchmark's density (12 m^2 per shape).
fn shape_world(kind: &str, n: usize) -> (World, f64) {
    let mut rnd = lcg(21);
    let half = (n as f64 * 12.0).sqrt() / 2.0;
    let bounds = Bounds::new(-half, half, -half, half).expect("bounds");
    let mut circles = Vec::new();
    let mut verts = Vec::new();
    let mut sizes = Vec::new();
    let mut walls = Vec::new();
    for _ in 0..n {
        let (x, y) = (rnd() * 2.0 * half - half, rnd() * 2.0 * half - half);
        match kind {
            "circles" => circles.push([x, y, 0.2 + 0.3 * rnd()]),
            "polygons" => {
                let k = 5 + (rnd() * 3.0) as usize;
                let size = 0.3 + 0.3 * rnd();
                verts.extend(polygon(&mut rnd, x, y, size, k));
                sizes.push(k);
            }
            _ => {
                let (a, l) = (rnd() * 6.3, 0.5 + rnd());
                walls.push([x, y, x + l * a.cos(), y + l * a.sin()]);
            }
        }
    }
    let obstacles = Obstacles {
        circles: &circles,
        polygon_vertices: &verts,
        polygon_sizes: &sizes,
        walls: &walls,
        ..Obstacles::default()
    };
    (World::build(obstacles, bounds, &Never).expect("world"), half)
}

/// Distance queries on worlds of each shape: 4096 random points per iteration.
fn bench_geometry(c: &mut Criterion) {
    let mut group = c.benchmark_group("world-distance-4096");
    for kind in ["circles", "polygons", "walls"] {
        for n in [25usize, 400, 10_000] {
            let (world, half) = shape_world(kind, n);
            let mut rnd = lcg(5);
            let pts: Vec<Point2<f64>> = (0..4096)
                .map(|_| Point2::new(rnd() * 2.0 * half - half, rnd() * 2.0 * half - half))
                .collect();
            group.bench_function(format!("{kind}-{n}"), |b| {
                b.iter(|| pts.iter().map(|&p| world.distance(black_box(p))).sum::<f64>())
            });
        }
    }
    group.finish();
    let mut group = c.benchmark_group("world-build");
    group.sample_size(10);
    let mut rnd = lcg(1);
    let n = 180_000;
    let side = (n as f64 * 12.0).sqrt();
    let circles: Vec<[f64; 3]> = (0..n)
        .map(|_| [rnd() * side, rnd() * side, 0.2 + 0.3 * rnd()])
        .collect();
    let bounds = Bounds::new(0.0, side, 0.0, side).expect("bounds");
    group.bench_function("180k-circles", |b| {
        b.iter(|| World::new(black_box(&circles), bounds))
    });
    group.finish();
}

/// One shape, one formula: the world's (grid lookup and the hand-written exact formula)
/// beside parry2d's point projection (GJK for the polygon) on the same points.
fn bench_shapes(c: &mut Criterion) {
    let mut rnd = lcg(9);
    let pts: Vec<Point2<f64>> = (0..1024)
        .map(|_| Point2::new(rnd() * 8.0 - 4.0, rnd() * 8.0 - 4.0))
        .collect();
    let square = [[-0.5, -0.5], [0.5, -0.5], [0.5, 0.5], [-0.5, 0.5]];
    let hexagon = polygon(&mut rnd, 0.0, 0.0, 1.0, 6);
    let bounds = Bounds::new(-5.0, 5.0, -5.0, 5.0).expect("bounds");
    let build = |o: Obstacles<'_>| World::build(o, bounds, &Never).expect("world");
    let worlds = [
        (
            "circle",
            build(Obstacles {
                circles: &[[0.0, 0.0, 1.0]],
                ..Obstacles::default()
            }),
        ),
        (
            "box",
            build(Obstacles {
                boxes: &[[-0.5, 0.5, -0.5, 0.5]],
                ..Obstacles::default()
            }),
        ),
        (
            "wall",
            build(Obstacles {
                walls: &[[-1.0, -0.3, 1.0, 0.6]],
                ..Obstacles::default()
            }),
        ),
        (
            "hexagon",
            build(Obstacles {
                polygon_vertices: &hexagon,
                polygon_sizes: &[6],
                ..Obstacles::default()
            }),
        ),
    ];
    let id = Isometry2::identity();
    let signed = |proj: pq::PointProjection, p: &Point2<f64>| {
        let d = (proj.point - p).norm();
        if proj.is_inside {
            -d
        } else {
            d
        }
    };
    let ball = Ball::new(1.0);
    let cuboid = Cuboid::new([0.5, 0.5].into());
    let seg = Segment::new([-1.0, -0.3].into(), [1.0, 0.6].into());
    let hex = ConvexPolygon::from_convex_polyline(hexagon.iter().map(|v| Point2::new(v[0], v[1])).collect())
        .expect("convex");
    let mut group = c.benchmark_group("shape-distance-1024");
    for (name, world) in &worlds {
        group.bench_function(format!("world-{name}"), |b| {
            b.iter(|| pts.iter().map(|&p| world.distance(black_box(p))).sum::<f64>())
        });
    }
    group.bench_function("parry-circle", |b| {
        b.iter(|| {
            pts.iter()
                .map(|p| signed(ball.project_point(&id, black_box(p), false), p))
                .sum::<f64>()
        })
    });
    group.bench_function("parry-box", |b| {
        b.iter(|| {
            pts.iter()
                .map(|p| signed(cuboid.project_point(&id, black_box(p), false), p))
                .sum::<f64>()
        })
    });
    group.bench_function("parry-wall", |b| {
        b.iter(|| {
            pts.iter()
                .map(|p| seg.distance_to_point(&id, black_box(p), true))
                .sum::<f64>()
        })
    });
    group.bench_function("parry-hexagon", |b| {
        b.iter(|| {
            pts.iter()
                .map(|p| signed(hex.project_point(&id, black_box(p), false), p))
                .sum::<f64>()
        })
    });
    group.finish();

    // Footprint against one polygon: the world's separating-axis distance and penetration
    // depth beside parry's GJK distance and contact (EPA) for the same poses.
    let fp = Footprint::new(&square).expect("footprint");
    let poses: Vec<[f64; 3]> = (0..1024)
        .map(|_| [rnd() * 6.0 - 3.0, rnd() * 6.0 - 3.0, rnd() * 6.3])
        .collect();
    let robot = ConvexPolygon::from_convex_polyline(square.iter().map(|v| Point2::new(v[0], v[1])).collect())
        .expect("convex");
    let mut group = c.benchmark_group("footprint-1024");
    group.bench_function("world-hexagon", |b| {
        b.iter(|| {
            poses
                .iter()
                .map(|&q| worlds[3].1.footprint_distance(&fp, black_box(q)))
                .sum::<f64>()
        })
    });
    group.bench_function("parry-hexagon", |b| {
        b.iter(|| {
            poses
                .iter()
                .map(|q| {
                    let pose = Isometry2::new([q[0], q[1]].into(), q[2]);
                    match pq::contact(&pose, &robot, &id, &hex, 0.0).expect("supported") {
                        Some(c) => c.dist,
                        None => pq::distance(&pose, &robot, &id, &hex).expect("supported"),
                    }
                })
                .sum::<f64>()
        })
    });
    group.finish();
}

/// A 360-beam, 8 m full-circle lidar scan among n random circles (radius 0.1 to 0.4 m) in a
/// 20 m square, from 64 free poses in turn; `benches/bench_lidar.py` compares it with
/// NumPy and IR-SIM. `mixed-400`: 400 obstacles of the same sizes, a quarter each circles,
/// convex polygons (3 to 7 vertices), boxes and walls.
fn bench_lidar(c: &mut Criterion) {
    use trinav_core::sensing::lidar::Lidar;
    let mut group = c.benchmark_group("lidar-360");
    let lidar = Lidar::new(360, 8.0, std::f64::consts::TAU).expect("lidar");
    let bounds = Bounds::new(0.0, 20.0, 0.0, 20.0).expect("bounds");
    let mut run = |name: String, world: World, rnd: &mut dyn FnMut() -> f64| {
        let poses: Vec<[f64; 3]> = std::iter::repeat_with(|| [rnd() * 20.0, rnd() * 20.0, rnd() * 6.0])
            .filter(|p| world.distance(Point2::new(p[0], p[1])) > 0.0)
            .take(64)
            .collect();
        let mut out = vec![0.0; 360];
        let mut k = 0;
        group.bench_function(name, |b| {
            b.iter(|| {
                k = (k + 1) % poses.len();
                lidar
                    .scan(&world, black_box(poses[k]), &[], &mut out, &Never)
                    .expect("scan");
                out[0]
            })
        });
    };
    for n in [100usize, 400] {
        let mut rnd = lcg(3);
        let circles: Vec<[f64; 3]> = (0..n)
            .map(|_| [rnd() * 20.0, rnd() * 20.0, 0.1 + 0.3 * rnd()])
            .collect();
        let world = World::new(&circles, bounds).expect("world");
        run(format!("circles-{n}"), world, &mut rnd);
    }
    let mut rnd = lcg(5);
    let (mut circles, mut verts, mut sizes, mut boxes, mut walls) = (vec![], vec![], vec![], vec![], vec![]);
    for i in 0..400 {
        let (x, y, r) = (rnd() * 20.0, rnd() * 20.0, 0.1 + 0.3 * rnd());
        match i % 4 {
            0 => circles.push([x, y, r]),
            1 => {
                let k = 3 + i / 4 % 5;
                let turn = rnd() * std::f64::consts::TAU;
                for j in 0..k {
                    let a = turn + j as f64 * std::f64::consts::TAU / k as f64;
                    verts.push([x + r * a.cos(), y + r * a.sin()]);
                }
                sizes.push(k);
            }
            2 => boxes.push([x - r, x + r, y - 0.6 * r, y + 0.6 * r]),
            _ => {
                let a = rnd() * std::f64::consts::TAU;
                walls.push([x - r * a.cos(), y - r * a.sin(), x + r * a.cos(), y + r * a.sin()]);
            }
        }
    }
    let obstacles = Obstacles {
        circles: &circles,
        polygon_vertices: &verts,
        polygon_sizes: &sizes,
        boxes: &boxes,
        walls: &walls,
    };
    let world = World::build(obstacles, bounds, &Never).expect("world");
    run("mixed-400".to_string(), world, &mut rnd);
    group.finish();
}

/// One costmap update from a 360-beam 8 m scan, the case of `benches/bench_costmap.py`: a
/// 20 x 20 m costmap at 0.05 m (400 x 400 cells), 60 circles (r 0.2 to 0.5 m) of which
/// every other one is on the prior map, the robot driving a loop of radius 5 m at 0.05 m per
/// scan after one lap; "stationary" takes the same scan again (nothing changes).
fn bench_costmap(c: &mut Criterion) {
    use trinav_core::sensing::costmap::{Costmap, CostmapConfig};
    use trinav_core::sensing::lidar::Lidar;
    let (size, beams, range_max) = (20.0, 360usize, 8.0);
    let mut rnd = lcg(5);
    let mut truth = Vec::new();
    while truth.len() < 60 {
        let (x, y) = (0.5 + rnd() * (size - 1.0), 0.5 + rnd() * (size - 1.0));
        let ring = ((x - size / 2.0).hypot(y - size / 2.0) - size / 4.0).abs();
        let r = 0.2 + 0.3 * rnd();
        if ring > 1.0 {
            truth.push([x, y, r]);
        }
    }
    let bounds = Bounds::new(0.0, size, 0.0, size).expect("bounds");
    let prior: Vec<[f64; 3]> = truth.iter().step_by(2).copied().collect();
    let truth_world = World::new(&truth, bounds).expect("truth");
    let world = World::new(&prior, bounds).expect("prior");
    let lidar = Lidar::new(beams, range_max, std::f64::consts::TAU).expect("lidar");
    let angles: Vec<f64> = (0..beams)
        .map(|k| k as f64 * std::f64::consts::TAU / beams as f64)
        .collect();
    let steps = (std::f64::consts::TAU * size / 4.0 / 0.05) as usize;
    let scans: Vec<([f64; 3], Vec<f64>)> = (0..steps)
        .map(|k| {
            let a = std::f64::consts::TAU * k as f64 / steps as f64;
            let pose = [
                size / 2.0 + size / 4.0 * a.cos(),
                size / 2.0 + size / 4.0 * a.sin(),
                a + std::f64::consts::FRAC_PI_2,
            ];
            let mut out = vec![0.0; beams];
            lidar
                .scan(&truth_world, pose, &[], &mut out, &Never)
                .expect("scan");
            (pose, out)
        })
        .collect();
    let mut map = Costmap::new(&world, 0.3, CostmapConfig::default(), &Never).expect("costmap");
    for (pose, ranges) in &scans {
        map.update(*pose, ranges, &angles, range_max, &Never)
            .expect("update");
    }
    let mut group = c.benchmark_group("costmap-update-400x400-360beams");
    let mut k = 0;
    group.bench_function("driving", |b| {
        b.iter(|| {
            let (pose, ranges) = &scans[k];
            k = (k + 1) % scans.len();
            map.update(black_box(*pose), ranges, &angles, range_max, &Never)
                .expect("update")
        })
    });
    let (pose, ranges) = &scans[k];
    map.update(*pose, ranges, &angles, range_max, &Never)
        .expect("update");
    group.bench_function("stationary", |b| {
        b.iter(|| {
            map.update(black_box(*pose), ranges, &angles, range_max, &Never)
                .expect("update")
        })
    });
    group.finish();
}

criterion_group!(
    benches,
    bench_astar,
    bench_rollout,
    bench_dwa,
    bench_geometry,
    bench_shapes,
    bench_lidar,
    bench_costmap
);
criterion_main!(benches);
