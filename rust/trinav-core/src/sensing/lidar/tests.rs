use super::*;
use crate::cancel::Never;
use crate::geometry::{Bounds, Obstacles};
use crate::test_rng::Lcg;
use std::f64::consts::PI;

/// First `t >= 0` at which `o + t d` meets the segment `a b`, by plain algebra.
fn ray_segment(o: [f64; 2], d: [f64; 2], a: [f64; 2], b: [f64; 2]) -> f64 {
    let e = [b[0] - a[0], b[1] - a[1]];
    let w = [a[0] - o[0], a[1] - o[1]];
    let den = d[0] * e[1] - d[1] * e[0];
    if den == 0.0 {
        // Parallel: on the line, the nearer end ahead (o is never on the segment here).
        if w[0] * d[1] - w[1] * d[0] != 0.0 {
            return f64::INFINITY;
        }
        let (t1, t2) = (
            w[0] * d[0] + w[1] * d[1],
            (b[0] - o[0]) * d[0] + (b[1] - o[1]) * d[1],
        );
        return match (t1 >= 0.0, t2 >= 0.0) {
            (true, true) => t1.min(t2),
            (false, false) => f64::INFINITY,
            _ => 0.0,
        };
    }
    let t = (w[0] * e[1] - w[1] * e[0]) / den;
    let s = (w[0] * d[1] - w[1] * d[0]) / den;
    if t >= 0.0 && (0.0..=1.0).contains(&s) {
        t
    } else {
        f64::INFINITY
    }
}

fn ray_circle(o: [f64; 2], d: [f64; 2], [x, y, r]: [f64; 3]) -> f64 {
    let w = [x - o[0], y - o[1]];
    let b = w[0] * d[0] + w[1] * d[1];
    let disc = b * b - (w[0] * w[0] + w[1] * w[1] - r * r);
    if disc < 0.0 {
        return f64::INFINITY;
    }
    let t = b - disc.sqrt();
    if t >= 0.0 {
        t
    } else {
        f64::INFINITY
    }
}

/// Every obstacle's boundary as segments (boxes, polygons, walls, bounds) and circles.
fn outlines(world: &World) -> (Vec<[f64; 3]>, Vec<[[f64; 2]; 2]>) {
    let mut segs = vec![];
    let ring = |v: &[[f64; 2]], segs: &mut Vec<[[f64; 2]; 2]>| {
        for i in 0..v.len() {
            segs.push([v[i], v[(i + 1) % v.len()]]);
        }
    };
    for i in 0..world.counts()[1] {
        ring(&world.polygon(i), &mut segs);
    }
    let b = world.bounds();
    for [x0, x1, y0, y1] in world.boxes().chain([[b.xmin, b.xmax, b.ymin, b.ymax]]) {
        ring(&[[x0, y0], [x1, y0], [x1, y1], [x0, y1]], &mut segs);
    }
    for [x1, y1, x2, y2] in world.walls() {
        segs.push([[x1, y1], [x2, y2]]);
    }
    (world.circles().collect(), segs)
}

/// The scan by brute force over every outline, and whether beam k grazes something (a
/// circle within 1e-7 of tangent, a segment end within 1e-7 of the beam's line), where the
/// first hit is ill-conditioned.
fn brute(lidar: &Lidar, world: &World, pose: [f64; 3], movers: &[[f64; 3]]) -> Vec<(f64, bool)> {
    let (mut circles, segs) = outlines(world);
    circles.extend_from_slice(movers);
    (0..lidar.beams())
        .map(|k| {
            let a = pose[2] + lidar.angle(k);
            let d = [a.cos(), a.sin()];
            let o = [pose[0], pose[1]];
            let mut t = lidar.range_max();
            let mut graze = false;
            for &c in &circles {
                t = t.min(ray_circle(o, d, c));
                let w = [c[0] - o[0], c[1] - o[1]];
                graze |= ((w[0] * d[1] - w[1] * d[0]).abs() - c[2]).abs() < 1e-7;
            }
            for s in &segs {
                t = t.min(ray_segment(o, d, s[0], s[1]));
                for p in s {
                    graze |= ((p[0] - o[0]) * d[1] - (p[1] - o[1]) * d[0]).abs() < 1e-7;
                }
            }
            (t, graze)
        })
        .collect()
}

fn random_world(rng: &mut Lcg, n: usize, size: f64) -> World {
    let mut circles = vec![];
    let mut verts = vec![];
    let mut sizes = vec![];
    let mut boxes = vec![];
    let mut walls = vec![];
    for _ in 0..n {
        let (x, y) = (rng.unit() * size, rng.unit() * size);
        let r = 0.05 + rng.unit() * 0.6;
        match rng.index() % 4 {
            0 => circles.push([x, y, r]),
            1 => {
                let k = 3 + rng.index() % 5;
                let turn = rng.unit() * TAU;
                for j in 0..k {
                    let a = turn + j as f64 * TAU / k as f64;
                    verts.push([x + r * a.cos(), y + r * a.sin()]);
                }
                sizes.push(k);
            }
            2 => boxes.push([x - r, x + r * 0.7, y - r * 0.5, y + r]),
            _ => {
                let a = rng.unit() * TAU;
                walls.push([x, y, x + 2.0 * r * a.cos(), y + 2.0 * r * a.sin()]);
            }
        }
    }
    World::build(
        Obstacles {
            circles: &circles,
            polygon_vertices: &verts,
            polygon_sizes: &sizes,
            boxes: &boxes,
            walls: &walls,
        },
        Bounds::new(-0.5, size + 0.5, -0.5, size + 0.5).unwrap(),
        &Never,
    )
    .unwrap()
}

#[test]
fn scans_match_brute_force_on_random_worlds() {
    let mut rng = Lcg::new(7);
    let mut checked = 0;
    for (n, size) in [(1, 5.0), (10, 6.0), (60, 10.0), (400, 20.0), (1500, 30.0)] {
        let world = random_world(&mut rng, n, size);
        for lidar in [
            Lidar::new(360, 8.0, TAU).unwrap(),
            Lidar::new(91, 30.0, 2.0).unwrap(),
            Lidar::new(1, 3.0, TAU).unwrap(),
        ] {
            for _ in 0..20 {
                let pose = [rng.unit() * size, rng.unit() * size, (rng.unit() - 0.5) * 8.0];
                let movers: Vec<[f64; 3]> = (0..rng.index() % 3)
                    .map(|_| [rng.unit() * size, rng.unit() * size, 0.1 + rng.unit() * 0.4])
                    .collect();
                let mut got = vec![0.0; lidar.beams()];
                lidar.scan(&world, pose, &movers, &mut got, &Never).unwrap();
                let p = Point2::new(pose[0], pose[1]);
                let solid =
                    world.distance(p) <= 0.0 || movers.iter().any(|m| (p.x - m[0]).hypot(p.y - m[1]) <= m[2]);
                if solid {
                    assert!(got.iter().all(|&r| r == 0.0));
                    continue;
                }
                for (k, (&g, (want, graze))) in
                    got.iter().zip(brute(&lidar, &world, pose, &movers)).enumerate()
                {
                    assert!(
                        (g - want).abs() <= 1e-9 || graze,
                        "n {n} pose {pose:?} beam {k}: {g} vs {want}"
                    );
                    checked += 1;
                }
            }
        }
    }
    assert!(checked > 10_000);
}

/// Compares a scan with the brute force beam by beam (grazing beams exempted); returns the
/// number of beams compared.
fn check_scan(lidar: &Lidar, world: &World, pose: [f64; 3], movers: &[[f64; 3]], what: &str) -> usize {
    let mut got = vec![0.0; lidar.beams()];
    lidar.scan(world, pose, movers, &mut got, &Never).unwrap();
    let mut checked = 0;
    for (k, (&g, (want, graze))) in got.iter().zip(brute(lidar, world, pose, movers)).enumerate() {
        assert!(
            (g - want).abs() <= 1e-9 || graze,
            "{what} pose {pose:?} beam {k}: {g} vs {want}"
        );
        checked += usize::from(!graze);
    }
    checked
}

#[test]
fn the_sweep_handles_wrap_around_near_obstacles_and_any_heading() {
    // Headings at and around +-pi and several turns away (the brute force adds the beam
    // angle to the heading, so not so far that this rounds by 1e-10 rad) put the obstacles' angular extents across
    // the wrap of the beam angles; sensors 1e-3 to 1e-8 m off a surface see extents near pi
    // (every beam tried) and just below the threshold; fields of view just below a full
    // circle, beyond pi, narrow, and beam counts odd and even cover the beam mapping.
    let mut rng = Lcg::new(23);
    let lidars = [
        Lidar::new(360, 8.0, TAU).unwrap(),
        Lidar::new(7, 30.0, TAU).unwrap(),
        Lidar::new(360, 8.0, TAU - 1e-12).unwrap(),
        Lidar::new(50, 12.0, 3.5).unwrap(),
        Lidar::new(2, 5.0, 0.01).unwrap(),
    ];
    let headings = [0.0, PI, -PI, PI - 1e-12, -PI + 1e-12, 100.0, -1000.3];
    let mut checked = 0;
    for (n, size) in [(12, 6.0), (200, 15.0)] {
        let world = random_world(&mut rng, n, size);
        for round in 0..40 {
            let mut p = Point2::new(rng.unit() * size, rng.unit() * size);
            let (d, g) = world.distance_gradient(p);
            if d <= 0.0 {
                continue;
            }
            // Onto the nearest surface, to 10^-(3 + round % 6) m.
            let gap = 10f64.powi(-3 - (round % 6) as i32);
            if round % 2 == 0 && d > gap {
                p -= g * (d - gap);
            }
            if world.distance(p) <= 0.0 {
                continue;
            }
            let movers: Vec<[f64; 3]> = (0..round % 3)
                .map(|_| [rng.unit() * size, rng.unit() * size, 0.1 + rng.unit() * 0.4])
                .filter(|m| (p.x - m[0]).hypot(p.y - m[1]) > m[2])
                .collect();
            for lidar in &lidars {
                let theta = headings[round % headings.len()];
                checked += check_scan(lidar, &world, [p.x, p.y, theta], &movers, &format!("n {n}"));
            }
        }
    }
    assert!(checked > 5_000);
}

#[test]
fn obstacles_behind_and_straddling_the_first_beam() {
    let world = open_world(Obstacles {
        circles: &[[-3.0, 0.0, 0.5], [2.0, 0.0, 0.5]],
        walls: &[[0.5, -1.0, 0.5, 1.0]],
        ..Obstacles::default()
    });
    let lidar = Lidar::new(4, 9.0, TAU).unwrap();
    // Beam 0 ahead meets the wall across it at 0.5, beam 2 (straight behind, angle pi)
    // the first circle at 2.5; with the heading turned by pi they swap.
    let r = ranges(&lidar, &world, [0.0, 0.0, 0.0], &[]);
    assert!((r[0] - 0.5).abs() < 1e-12 && (r[2] - 2.5).abs() < 1e-12, "{r:?}");
    let r = ranges(&lidar, &world, [0.0, 0.0, -PI], &[]);
    assert!((r[2] - 0.5).abs() < 1e-12 && (r[0] - 2.5).abs() < 1e-12, "{r:?}");
    // A long wall 1 mm above the sensor spans nearly pi: each upward beam meets it.
    let world = open_world(Obstacles {
        walls: &[[-9.0, 1e-3, 9.0, 1e-3]],
        ..Obstacles::default()
    });
    let lidar = Lidar::new(36, 9.0, TAU).unwrap();
    let r = ranges(&lidar, &world, [0.0, 0.0, 0.0], &[]);
    for (k, &got) in r.iter().enumerate().take(18).skip(1) {
        let want = 1e-3 / lidar.angle(k).sin();
        assert!((got - want).abs() < 1e-12, "beam {k}: {got} vs {want}");
    }
}

fn open_world(obstacles: Obstacles<'_>) -> World {
    World::build(obstacles, Bounds::new(-10.0, 10.0, -10.0, 10.0).unwrap(), &Never).unwrap()
}

fn ranges(lidar: &Lidar, world: &World, pose: [f64; 3], movers: &[[f64; 3]]) -> Vec<f64> {
    let mut out = vec![0.0; lidar.beams()];
    lidar.scan(world, pose, movers, &mut out, &Never).unwrap();
    out
}

#[test]
fn a_tangent_beam_hits_the_tangent_point() {
    let world = open_world(Obstacles {
        circles: &[[5.0, 1.0, 1.0]],
        ..Obstacles::default()
    });
    let lidar = Lidar::new(4, 9.0, TAU).unwrap();
    assert_eq!(ranges(&lidar, &world, [0.0, 0.0, 0.0], &[])[0], 5.0);
    // Moved off by a nanometre it is missed: the beam reaches the right side.
    let world = open_world(Obstacles {
        circles: &[[5.0, 1.0 + 1e-9, 1.0]],
        ..Obstacles::default()
    });
    assert_eq!(ranges(&lidar, &world, [0.0, 0.0, 0.0], &[])[0], 9.0);
}

#[test]
fn a_sensor_on_a_surface_or_inside_reads_zero() {
    let world = open_world(Obstacles {
        circles: &[[3.0, 0.0, 1.0]],
        boxes: &[[-4.0, -3.0, -1.0, 1.0]],
        walls: &[[0.0, 3.0, 4.0, 3.0]],
        ..Obstacles::default()
    });
    let lidar = Lidar::new(8, 8.0, TAU).unwrap();
    for pose in [
        [2.0, 0.0, 0.3],  // on the circle
        [3.2, 0.1, 0.0],  // inside it
        [-3.5, 1.0, 0.0], // on the box
        [2.0, 3.0, 1.0],  // on the wall
        [10.0, 0.0, 0.0], // on the bounds
        [11.0, 0.0, 0.0], // outside them
    ] {
        assert_eq!(ranges(&lidar, &world, pose, &[]), vec![0.0; 8], "{pose:?}");
    }
    // Inside a mover, and on its edge.
    assert_eq!(
        ranges(&lidar, &world, [0.0, -5.0, 0.0], &[[0.0, -5.5, 0.5]]),
        vec![0.0; 8]
    );
    // Just off the circle, beams away from it see on.
    let r = ranges(&lidar, &world, [2.0 - 1e-9, 0.0, 0.0], &[]);
    assert!(r[0] < 2e-9 && (r[4] - (5.0 - 1e-9)).abs() < 1e-12);
}

#[test]
fn a_beam_along_a_wall_reads_its_nearer_end() {
    let world = open_world(Obstacles {
        walls: &[[2.0, 0.0, 5.0, 0.0], [-2.0, 0.0, -6.0, 0.0]],
        ..Obstacles::default()
    });
    let lidar = Lidar::new(4, 9.0, TAU).unwrap();
    // Beam 0 is exactly (1, 0), on the first wall's line; from (-9, 0) too, towards both.
    assert_eq!(ranges(&lidar, &world, [0.0, 0.0, 0.0], &[])[0], 2.0);
    assert_eq!(ranges(&lidar, &world, [-9.0, 0.0, 0.0], &[])[0], 3.0);
}

#[test]
fn beam_angles_follow_the_design() {
    let full = Lidar::new(8, 1.0, TAU).unwrap();
    for k in 0..8 {
        assert!((full.angle(k) - k as f64 * TAU / 8.0).abs() < 1e-15);
    }
    let part = Lidar::new(5, 1.0, 1.0).unwrap();
    assert_eq!(part.angle(0), -0.5);
    assert_eq!(part.angle(4), 0.5);
    assert_eq!(part.angle(2), 0.0);
}

#[test]
fn bad_input_is_refused() {
    assert!(Lidar::new(0, 1.0, TAU).is_err());
    assert!(Lidar::new(MAX_BEAMS + 1, 1.0, TAU).is_err());
    assert!(Lidar::new(10, 0.0, TAU).is_err());
    assert!(Lidar::new(10, f64::NAN, TAU).is_err());
    assert!(Lidar::new(10, f64::INFINITY, TAU).is_err());
    assert!(Lidar::new(10, 1.0, 0.0).is_err());
    assert!(Lidar::new(10, 1.0, 7.0).is_err());
    assert!(Lidar::new(1, 1.0, 3.0).is_err());
    let world = open_world(Obstacles::default());
    let lidar = Lidar::new(4, 1.0, TAU).unwrap();
    let mut out = [0.0; 4];
    assert!(lidar
        .scan(&world, [0.0, 0.0, 0.0], &[], &mut out[..3], &Never)
        .is_err());
    assert!(lidar
        .scan(&world, [f64::NAN, 0.0, 0.0], &[], &mut out, &Never)
        .is_err());
    assert!(lidar
        .scan(&world, [0.0, 0.0, f64::INFINITY], &[], &mut out, &Never)
        .is_err());
    assert!(lidar
        .scan(&world, [0.0, 0.0, 0.0], &[[0.0, 1.0, -1.0]], &mut out, &Never)
        .is_err());
    assert!(lidar
        .scan(&world, [0.0, 0.0, 0.0], &[[f64::NAN, 1.0, 1.0]], &mut out, &Never)
        .is_err());
    let stop = || true;
    let big = Lidar::new(4096, 1.0, TAU).unwrap();
    let mut out = vec![0.0; 4096];
    assert_eq!(
        big.scan(&world, [0.0, 0.0, 0.0], &[], &mut out, &stop),
        Err(Error::Interrupted)
    );
}

#[test]
fn fast_atan2_is_within_its_bound() {
    let mut rng = Lcg::new(5);
    // As directions: at y = -0.0 and x < 0 it gives pi where the library gives -pi.
    let gap = |y: f64, x: f64| {
        let e = (atan2(y, x) - y.atan2(x)).abs();
        e.min(TAU - e)
    };
    let mut worst = 0.0f64;
    let special = [0.0, -0.0, 1.0, -1.0, 1e-300, -1e-300, 1e300, -1e300];
    for &y in &special {
        for &x in &special {
            if x != 0.0 || y != 0.0 {
                worst = worst.max(gap(y, x));
            }
        }
    }
    for _ in 0..200_000 {
        let a = (rng.unit() - 0.5) * TAU;
        let m = 10f64.powf((rng.unit() - 0.5) * 20.0);
        let (y, x) = (m * a.sin(), m * a.cos());
        worst = worst.max(gap(y, x));
    }
    assert!(worst < 1.2e-5, "{worst}");
    assert_eq!(atan2(0.0, 0.0), 0.0);
}

#[test]
fn hidden_nodes_are_left_out_exactly_in_dense_worlds() {
    // Dense worlds, where most of the hierarchy's boxes lie behind nearer obstacles and are
    // left out untried: 400 shapes in 12 m and 20 m squares, 800 in 20 m, from poses
    // anywhere and poses 1e-3 to 1e-5 m off the nearest surface (nodes and obstacles
    // then straddle the sensor's distance bound), against the brute force. (Closer, a beam
    // at a few microradians to a segment the sensor nearly touches is ill-conditioned:
    // its cast can differ from the exact hit by more than 1e-9 m, pruned or not.)
    let mut rng = Lcg::new(41);
    let lidars = [
        Lidar::new(360, 8.0, TAU).unwrap(),
        Lidar::new(181, 25.0, 3.0).unwrap(),
        Lidar::new(1000, 4.0, TAU).unwrap(),
    ];
    let mut checked = 0;
    for (n, size) in [(400, 12.0), (400, 20.0), (800, 20.0)] {
        let world = random_world(&mut rng, n, size);
        for round in 0..24 {
            let mut p = Point2::new(rng.unit() * size, rng.unit() * size);
            let (d, g) = world.distance_gradient(p);
            if d <= 0.0 {
                continue;
            }
            let gap = 10f64.powi(-3 - (round % 3) as i32);
            if round % 2 == 1 && d > gap {
                p -= g * (d - gap);
            }
            if world.distance(p) <= 0.0 {
                continue;
            }
            let lidar = &lidars[round % lidars.len()];
            let theta = (rng.unit() - 0.5) * 7.0;
            checked += check_scan(
                lidar,
                &world,
                [p.x, p.y, theta],
                &[],
                &format!("n {n} size {size}"),
            );
        }
    }
    assert!(checked > 20_000, "{checked}");
}

#[test]
fn box_extents_hold_every_corner_exactly() {
    // The two corners picked by where the sensor lies span the same angles as the extremes
    // of all four (a box seen from at least its diagonal away), in every region around it,
    // on its lines and at every heading.
    let mut rng = Lcg::new(31);
    let world = open_world(Obstacles::default());
    let mut checked = 0;
    for round in 0..20_000 {
        let (x0, y0) = (rng.unit() * 4.0 - 2.0, rng.unit() * 4.0 - 2.0);
        let r = Rect {
            x0,
            x1: x0 + rng.unit() * 2.0,
            y0,
            y1: y0 + rng.unit() * 2.0,
        };
        let diag = (r.x1 - r.x0).hypot(r.y1 - r.y0);
        let a = rng.unit() * TAU;
        let d = diag * (1.0 + 3.0 * rng.unit());
        let (cx, cy) = (0.5 * (r.x0 + r.x1), 0.5 * (r.y0 + r.y1));
        // Every fifth sensor on the line of a side.
        let mut o = [cx + d * a.cos(), cy + d * a.sin()];
        match round % 10 {
            0 => o[1] = r.y0,
            5 => o[0] = r.x1,
            _ => {}
        }
        if point_rect_dist2(o, &r).sqrt() < diag {
            continue;
        }
        let theta = (rng.unit() - 0.5) * 8.0;
        let (s, c) = theta.sin_cos();
        let dirs = vec![[0.0; 2]; 360];
        let mut out = vec![8.0; 360];
        let sweep = Sweep {
            o,
            rot: [c, s],
            base: 0.0,
            inv_step: 360.0 / TAU,
            dirs: &dirs,
            out: &mut out,
            tol: world.parts().0.tol(),
        };
        let (lo, hi) = sweep.box_extent(&r);
        let corners = [[r.x0, r.y0], [r.x1, r.y0], [r.x1, r.y1], [r.x0, r.y1]];
        let mid = 0.5 * (lo + hi);
        for p in corners {
            // Each corner's exact angle from the heading lies in [lo, hi], whichever turn.
            let ang = (p[1] - o[1]).atan2(p[0] - o[0]) - theta;
            let off = (ang - mid + PI).rem_euclid(TAU) - PI;
            assert!(
                off.abs() <= 0.5 * (hi - lo),
                "{r:?} from {o:?}: {p:?} at {ang} not in [{lo}, {hi}]"
            );
        }
        // And the extent is tight: at most the padding and the tangent's overestimate wider.
        let width = corners
            .iter()
            .flat_map(|p| corners.iter().map(move |q| (p, q)))
            .map(|(p, q)| {
                let (u, v) = ([p[0] - o[0], p[1] - o[1]], [q[0] - o[0], q[1] - o[1]]);
                (u[0] * v[1] - u[1] * v[0]).atan2(u[0] * v[0] + u[1] * v[1])
            })
            .fold(0.0, f64::max);
        assert!(
            hi - lo <= width.tan().max(width) + 2.0 * PAD + 1e-9,
            "{r:?} from {o:?}"
        );
        checked += 1;
    }
    assert!(checked > 10_000, "{checked}");
}
