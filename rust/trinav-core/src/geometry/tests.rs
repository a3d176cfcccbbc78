//! Tests of the world geometry against brute force written from first principles here.

use super::raster::{occupancy_boxes, rasterize};
use super::shapes::convex_convex_sd;
use super::*;
use crate::test_rng::Lcg;

fn b(xmin: f64, xmax: f64, ymin: f64, ymax: f64) -> Bounds {
    Bounds::new(xmin, xmax, ymin, ymax).unwrap()
}

fn p(x: f64, y: f64) -> Point2<f64> {
    Point2::new(x, y)
}

/// Distance from `q` to the segment `a b`, by projection.
fn seg(a: [f64; 2], c: [f64; 2], q: [f64; 2]) -> f64 {
    let (ex, ey) = (c[0] - a[0], c[1] - a[1]);
    let l2 = ex * ex + ey * ey;
    let t = if l2 > 0.0 {
        (((q[0] - a[0]) * ex + (q[1] - a[1]) * ey) / l2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    ((q[0] - a[0] - t * ex).powi(2) + (q[1] - a[1] - t * ey).powi(2)).sqrt()
}

/// Signed distance to a convex polygon in either orientation: nearest edge, negative when
/// the point is on the inner side of every edge.
fn poly(v: &[[f64; 2]], q: [f64; 2]) -> f64 {
    let k = v.len();
    let d = (0..k)
        .map(|i| seg(v[i], v[(i + 1) % k], q))
        .fold(f64::INFINITY, f64::min);
    let sides: Vec<f64> = (0..k)
        .map(|i| {
            let (a, c) = (v[i], v[(i + 1) % k]);
            (c[0] - a[0]) * (q[1] - a[1]) - (c[1] - a[1]) * (q[0] - a[0])
        })
        .collect();
    let inside = sides.iter().all(|&s| s >= 0.0) || sides.iter().all(|&s| s <= 0.0);
    if inside {
        -d
    } else {
        d
    }
}

/// A random world of every kind of obstacle.
struct Case {
    circles: Vec<[f64; 3]>,
    verts: Vec<[f64; 2]>,
    sizes: Vec<usize>,
    boxes: Vec<[f64; 4]>,
    walls: Vec<[f64; 4]>,
    bounds: Bounds,
}

impl Case {
    fn random(rng: &mut Lcg, n: usize, span: f64) -> Case {
        let mut u = || rng.unit();
        let mut c = Case {
            circles: vec![],
            verts: vec![],
            sizes: vec![],
            boxes: vec![],
            walls: vec![],
            bounds: b(-0.1 * span, span, -0.2 * span, 0.8 * span),
        };
        for i in 0..n {
            let (x, y) = (u() * 1.3 * span - 0.2 * span, u() * 1.2 * span - 0.3 * span);
            let s = u() * 2.0 + 0.01;
            match i % 4 {
                0 => c.circles.push([x, y, s * 0.7]),
                1 => {
                    let k = 3 + (u() * 5.0) as usize;
                    let (rx, ry, rot) = (s, s * (0.3 + u()), u() * 6.3);
                    // Points on an ellipse at increasing angles: convex, counter-clockwise or
                    // clockwise.
                    let mut angles: Vec<f64> = (0..k)
                        .map(|j| (j as f64 + 0.8 * u()) * std::f64::consts::TAU / k as f64)
                        .collect();
                    if u() < 0.5 {
                        angles.reverse();
                    }
                    for a in angles {
                        let (ex, ey) = (rx * a.cos(), ry * a.sin());
                        c.verts.push([
                            x + ex * rot.cos() - ey * rot.sin(),
                            y + ex * rot.sin() + ey * rot.cos(),
                        ]);
                    }
                    c.sizes.push(k);
                }
                2 => c.boxes.push([x, x + s, y, y + s * (0.2 + u())]),
                _ => {
                    let a = u() * 6.3;
                    c.walls.push([x, y, x + 2.0 * s * a.cos(), y + 2.0 * s * a.sin()]);
                }
            }
        }
        c
    }

    fn world(&self) -> World {
        World::build(
            Obstacles {
                circles: &self.circles,
                polygon_vertices: &self.verts,
                polygon_sizes: &self.sizes,
                boxes: &self.boxes,
                walls: &self.walls,
            },
            self.bounds,
            &Never,
        )
        .unwrap()
    }

    fn polygons(&self) -> Vec<&[[f64; 2]]> {
        let mut out = vec![];
        let mut s = 0;
        for &k in &self.sizes {
            out.push(&self.verts[s..s + k]);
            s += k;
        }
        out
    }

    /// Every obstacle's signed distance at `q`, numbered as the world numbers them.
    fn all(&self, q: [f64; 2]) -> Vec<f64> {
        let mut d: Vec<f64> = self
            .circles
            .iter()
            .map(|c| ((q[0] - c[0]).powi(2) + (q[1] - c[1]).powi(2)).sqrt() - c[2])
            .collect();
        d.extend(self.polygons().iter().map(|v| poly(v, q)));
        d.extend(
            self.boxes
                .iter()
                .map(|&[x0, x1, y0, y1]| poly(&[[x0, y0], [x1, y0], [x1, y1], [x0, y1]], q)),
        );
        d.extend(self.walls.iter().map(|w| seg([w[0], w[1]], [w[2], w[3]], q)));
        d
    }

    fn brute(&self, q: [f64; 2]) -> f64 {
        let bd = &self.bounds;
        let walls = (q[0] - bd.xmin)
            .min(bd.xmax - q[0])
            .min(q[1] - bd.ymin)
            .min(bd.ymax - q[1]);
        self.all(q).into_iter().fold(walls, f64::min)
    }
}

#[test]
fn known_distances_of_circles_and_walls() {
    let w = World::new(&[[0.0, 0.0, 1.0], [5.0, 0.0, 0.5]], b(-10.0, 10.0, -10.0, 10.0)).unwrap();
    assert!((w.distance(p(2.0, 0.0)) - 1.0).abs() < 1e-12);
    assert!((w.distance(p(0.5, 0.0)) + 0.5).abs() < 1e-12);
    assert!((w.distance(p(3.0, 0.0)) - 1.5).abs() < 1e-12);
    assert!((w.distance(p(9.5, 9.0)) - 0.5).abs() < 1e-12);
    assert!(w.distance(p(11.0, 0.0)) < 0.0);
    assert!((w.distance_disk(p(2.0, 0.0), 0.3).unwrap() - 0.7).abs() < 1e-12);
    assert_eq!(w.distance(p(0.0, 0.0)), -1.0);
    assert_eq!(w.distance(p(5.0, 0.0)), -0.5);
    assert!(w.distance(p(f64::NAN, 0.0)).is_nan());
    assert!(w.distance_disk(p(0.0, 0.0), -0.1).is_err());
}

#[test]
fn indexed_distance_equals_brute_force_for_every_shape() {
    let mut rng = Lcg::new(3);
    for (n, span) in [
        (1, 10.0),
        (4, 10.0),
        (9, 20.0),
        (40, 30.0),
        (300, 40.0),
        (2000, 80.0),
    ] {
        let case = Case::random(&mut rng, n, span);
        let w = case.world();
        assert_eq!(w.len(), n);
        for _ in 0..(3_000_000 / (n + 1000)) {
            let q = [
                rng.unit() * 1.6 * span - 0.3 * span,
                rng.unit() * 1.6 * span - 0.4 * span,
            ];
            let want = case.brute(q);
            let got = w.distance(p(q[0], q[1]));
            assert!(
                (got - want).abs() <= 1e-12 * span,
                "n = {n}, q = {q:?}: {got} vs {want}"
            );
            // Bit for bit the minimum of the world's own formulas.
            let own = (0..n)
                .map(|i| w.obstacle_distance(i, p(q[0], q[1])))
                .fold(w.bounds().wall_distance(p(q[0], q[1])), f64::min);
            assert_eq!(got, own, "n = {n}, q = {q:?}");
            let cap = rng.unit() * 3.0 - 0.5;
            assert_eq!(w.distance_capped(p(q[0], q[1]), cap), own.min(cap));
        }
    }
}

#[test]
fn nearest_and_gradient_equal_brute_force() {
    let mut rng = Lcg::new(4);
    for (n, span) in [(3, 10.0), (50, 30.0), (800, 60.0)] {
        let case = Case::random(&mut rng, n, span);
        let w = case.world();
        for _ in 0..2000 {
            let q = [
                rng.unit() * 1.6 * span - 0.3 * span,
                rng.unit() * 1.6 * span - 0.4 * span,
            ];
            let (d, g, id) = w.nearest(p(q[0], q[1]));
            let own: Vec<f64> = (0..n).map(|i| w.obstacle_distance(i, p(q[0], q[1]))).collect();
            let bd = w.bounds().wall_distance(p(q[0], q[1]));
            let best = own.iter().copied().fold(bd, f64::min);
            assert_eq!(d, best);
            let first = own.iter().position(|&x| x == best);
            assert_eq!(id, first, "q = {q:?}");
            // The gradient is the slope along itself, 1 (away from kinks), by differences.
            assert!((g.norm() - 1.0).abs() < 1e-12 || g.norm() == 0.0);
            let h = 1e-6;
            let ahead = w.distance(p(q[0] + h * g.x, q[1] + h * g.y));
            let behind = w.distance(p(q[0] - h * g.x, q[1] - h * g.y));
            let slope = (ahead - behind) / (2.0 * h);
            let kink = (slope - 1.0).abs() > 1e-4;
            if kink {
                // Only next to a tie between obstacles or a corner of the medial axis:
                // then some other obstacle is within 2 h of the nearest.
                let second = own
                    .iter()
                    .copied()
                    .chain([bd])
                    .filter(|&x| x > best)
                    .fold(f64::INFINITY, f64::min);
                let ties = own.iter().filter(|&&x| x == best).count();
                assert!(
                    second - best < 4.0 * h || ties > 1 || case.brute(q).abs() < 4.0 * h || {
                        // A polygon's or box's own medial axis.
                        matches!(
                            w.kind(id.unwrap_or(0)),
                            Some((ShapeKind::Polygon | ShapeKind::Box, _))
                        )
                    },
                    "q = {q:?}, slope {slope}"
                );
            }
        }
    }
}

#[test]
fn nearest_of_kinds_equals_brute_force_and_the_world_of_those_kinds() {
    let mut rng = Lcg::new(9);
    for (n, span) in [(4, 10.0), (60, 30.0), (400, 50.0)] {
        let case = Case::random(&mut rng, n, span);
        let w = case.world();
        let counts = w.counts();
        for mask in 0u8..16 {
            let chosen: Vec<ShapeKind> = (0..4)
                .filter(|k| mask & (1 << k) != 0)
                .map(|k| ShapeKind::ALL[k])
                .collect();
            let kinds = Kinds::of(&chosen);
            // The obstacles of those kinds alone, in bounds far beyond every query point:
            // its nearest obstacle is the restricted query's, numbered from `first` on.
            let keep = |k: ShapeKind| kinds.contains(k);
            let sub = World::build(
                Obstacles {
                    circles: if keep(ShapeKind::Circle) {
                        &case.circles
                    } else {
                        &[]
                    },
                    polygon_vertices: if keep(ShapeKind::Polygon) {
                        &case.verts
                    } else {
                        &[]
                    },
                    polygon_sizes: if keep(ShapeKind::Polygon) {
                        &case.sizes
                    } else {
                        &[]
                    },
                    boxes: if keep(ShapeKind::Box) { &case.boxes } else { &[] },
                    walls: if keep(ShapeKind::Wall) { &case.walls } else { &[] },
                },
                b(-1e6, 1e6, -1e6, 1e6),
                &Never,
            )
            .unwrap();
            let ids: Vec<usize> = (0..n).filter(|&i| keep(w.kind(i).unwrap().0)).collect();
            assert_eq!(ids.len(), sub.len());
            for _ in 0..(20_000 / (n + 20)).max(20) {
                let q = [
                    rng.unit() * 1.6 * span - 0.3 * span,
                    rng.unit() * 1.6 * span - 0.4 * span,
                ];
                let cap = if rng.unit() < 0.3 {
                    f64::INFINITY
                } else {
                    rng.unit() * 4.0 - 1.0
                };
                let (d, g, id) = w.nearest_of(p(q[0], q[1]), kinds, cap);
                let own: Vec<f64> = ids
                    .iter()
                    .map(|&i| w.obstacle_distance(i, p(q[0], q[1])))
                    .collect();
                let best = own.iter().copied().fold(f64::INFINITY, f64::min);
                assert_eq!(d, best.min(cap), "mask {mask}, q = {q:?}");
                if !own.is_empty() && best <= cap {
                    let first = ids[own.iter().position(|&x| x == best).unwrap()];
                    assert_eq!(id, Some(first));
                    let (ds, gs, sid) = sub.nearest(p(q[0], q[1]));
                    assert_eq!((ds, gs), (d, g));
                    assert_eq!(sid.map(|s| ids[s]), id);
                } else {
                    assert_eq!((id, g), (None, Vector2::new(0.0, 0.0)));
                }
                // Far from the brute force only by rounding of the independent formulas.
                let all = case.all(q);
                let brute = ids.iter().map(|&i| all[i]).fold(f64::INFINITY, f64::min);
                let want = brute.min(cap);
                assert!(d == want || (d - want).abs() <= 1e-12 * span);
            }
        }
        assert_eq!(counts.iter().sum::<usize>(), n);
    }
    // Non-finite input.
    let w = World::new(&[[0.0, 0.0, 1.0]], b(-5.0, 5.0, -5.0, 5.0)).unwrap();
    assert!(w.nearest_of(p(f64::NAN, 0.0), Kinds::ALL, 1.0).0.is_nan());
    assert!(w.nearest_of(p(0.0, 0.0), Kinds::ALL, f64::NAN).0.is_nan());
    assert_eq!(w.nearest_of(p(3.0, 0.0), Kinds::ALL, f64::INFINITY).0, 2.0);
    assert_eq!(
        w.nearest_of(p(3.0, 0.0), Kinds::NONE, f64::INFINITY).0,
        f64::INFINITY
    );
}

#[test]
fn gradient_at_special_points() {
    let w = World::build(
        Obstacles {
            circles: &[[0.0, 0.0, 1.0]],
            walls: &[[3.0, -1.0, 3.0, 1.0]],
            ..Obstacles::default()
        },
        b(-10.0, 10.0, -10.0, 10.0),
        &Never,
    )
    .unwrap();
    // The centre: zero gradient, no escape direction.
    assert_eq!(w.distance_gradient(p(0.0, 0.0)), (-1.0, Vector2::new(0.0, 0.0)));
    assert_eq!(w.escape_direction(p(0.0, 0.0)), None);
    // On the wall: its left normal (the wall runs up, so -x).
    assert_eq!(w.distance_gradient(p(3.0, 0.5)), (0.0, Vector2::new(-1.0, 0.0)));
    // Equidistant from the circle (1 m) and the wall (1 m): the circle, numbered first.
    let (d, g) = w.distance_gradient(p(2.0, 0.0));
    assert_eq!((d, g), (1.0, Vector2::new(1.0, 0.0)));
    // Near the bounds: their inward normal.
    let (d, g) = w.distance_gradient(p(9.5, 5.0));
    assert!((d - 0.5).abs() < 1e-12 && g == Vector2::new(-1.0, 0.0));
    let e = w.escape_direction(p(3.5, 0.2)).unwrap();
    assert!((e.x - 1.0).abs() < 1e-12 && e.y.abs() < 1e-12);
}

#[test]
fn exact_duplicates_are_stored_once() {
    let circles = vec![[5.0, 5.0, 1.0]; 6000];
    let w = World::new(&circles, b(-10.0, 10.0, -10.0, 10.0)).unwrap();
    assert_eq!(w.len(), 6000);
    let s = w.index_stats();
    assert_eq!(s.distinct, 1);
    assert_eq!(s.overflowing, 0);
    assert_eq!(w.distance(p(5.0, 7.0)), 1.0);
    assert_eq!(w.nearest(p(5.0, 7.0)).2, Some(0));
}

#[test]
fn near_duplicates_overflow_to_the_exact_slow_path() {
    // Concentric circles whose radii differ by less than a rounding error of the cell size
    // all tie as candidates: the cells overflow, the BVH answers, exactly.
    let circles: Vec<[f64; 3]> = (0..3000)
        .map(|i| [5.0 + i as f64 * 1e-13, 5.0, 1.0 + i as f64 * 1e-13])
        .collect();
    let w = World::new(&circles, b(-10.0, 10.0, -10.0, 10.0)).unwrap();
    let s = w.index_stats();
    assert!(s.overflowing > 0);
    assert!(s.entries <= ITEM_BUDGET * s.cols * s.rows);
    let mut rng = Lcg::new(5);
    for _ in 0..50 {
        let q = p(rng.unit() * 20.0 - 10.0, rng.unit() * 20.0 - 10.0);
        let own = (0..w.len())
            .map(|i| w.obstacle_distance(i, q))
            .fold(w.bounds().wall_distance(q), f64::min);
        assert_eq!(w.distance(q), own);
    }
}

#[test]
fn memory_is_bounded() {
    let mut rng = Lcg::new(6);
    for (n, span) in [(10, 5.0), (3000, 80.0), (20000, 200.0)] {
        let case = Case::random(&mut rng, n, span);
        let w = case.world();
        let s = w.index_stats();
        let cells = s.cols * s.rows;
        assert!(cells <= max_cells(s.distinct) + 2 * (max_cells(s.distinct) as f64).sqrt() as usize + 1);
        assert!(s.entries <= ITEM_BUDGET * cells);
        assert!(s.overflowing * 20 < cells, "{s:?}");
    }
}

#[test]
fn magnitudes_beyond_the_limit_are_refused_and_those_within_are_exact() {
    let e = Bounds::new(-1e308, 1e308, -1.0, 1.0).unwrap_err();
    assert!(
        e.to_string().contains("bounds xmin") && e.to_string().contains("1e308"),
        "{e}"
    );
    let e = World::new(&[[1e200, 0.0, 1e200]], b(-1.0, 1.0, -1.0, 1.0)).unwrap_err();
    assert!(
        e.to_string().contains("circle 0 x") && e.to_string().contains("1e200"),
        "{e}"
    );
    let e = World::new(&[[0.0, 0.0, 2e9]], b(-1.0, 1.0, -1.0, 1.0)).unwrap_err();
    assert!(e.to_string().contains("circle 0 radius"), "{e}");
    // A circle of radius 5e8 through the origin: clearance 0 there.
    let w = World::new(&[[5e8, 0.0, 5e8]], b(-1.0, 1.0, -1.0, 1.0)).unwrap();
    assert_eq!(w.distance(p(0.0, 0.0)), 0.0);
    assert!((w.distance(p(-0.5, 0.0)) - 0.5).abs() < 1e-6);
    // Bounds of the largest size, a point far outside: the bounds' distance.
    let w = World::new(&[[0.0, 0.0, 1.0]], b(-1e9, 1e9, -1e9, 1e9)).unwrap();
    assert_eq!(w.distance(p(3.0, 0.0)), 2.0);
    assert_eq!(w.distance(p(1e300, 0.0)), 1e9 - 1e300);
    assert_eq!(w.distance(p(-1e300, -1e300)), -1e300);
    assert!(w.distance_gradient(p(1e300, 5.0)).1 == Vector2::new(-1.0, 0.0));
}

#[test]
fn tiny_and_degenerate_walls() {
    let w = World::build(
        Obstacles {
            walls: &[[1.0, 1.0, 1.0 + 1e-12, 1.0], [2.0, 2.0, 2.0, 2.0]],
            ..Obstacles::default()
        },
        b(-10.0, 10.0, -10.0, 10.0),
        &Never,
    )
    .unwrap();
    assert!((w.distance(p(2.0, 3.0)) - 1.0).abs() < 1e-12); // (1, 1) is 2.24 away
    assert!((w.distance(p(1.0, 1.5)) - 0.5).abs() < 1e-12);
    assert_eq!(w.distance(p(2.0, 2.0)), 0.0);
    assert_eq!(w.distance_gradient(p(2.0, 2.0)).1, Vector2::new(0.0, 0.0));
    assert_eq!(w.escape_direction(p(2.0, 2.0)), None);
}

#[test]
fn bad_shapes_are_named() {
    let bd = b(0.0, 10.0, 0.0, 10.0);
    let build = |o: Obstacles<'_>| World::build(o, bd, &Never).unwrap_err().to_string();
    let sq = [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]];
    let dart = [[0.0, 0.0], [2.0, 1.0], [4.0, 0.0], [2.0, 3.0]];
    let mut two = sq.to_vec();
    two.extend(dart);
    let e = build(Obstacles {
        polygon_vertices: &two,
        polygon_sizes: &[4, 4],
        ..Obstacles::default()
    });
    assert!(e.contains("polygon 1 is not convex"), "{e}");
    let e = build(Obstacles {
        polygon_vertices: &sq[..2],
        polygon_sizes: &[2],
        ..Obstacles::default()
    });
    assert!(e.contains("polygon 0 has 2 vertices"), "{e}");
    let e = build(Obstacles {
        polygon_vertices: &[[0.0, 0.0], [1.0, 1.0], [3.0, 3.0]],
        polygon_sizes: &[3],
        ..Obstacles::default()
    });
    assert!(e.contains("polygon 0 is degenerate"), "{e}");
    let e = build(Obstacles {
        polygon_vertices: &sq,
        polygon_sizes: &[3],
        ..Obstacles::default()
    });
    assert!(e.contains("add up to 3"), "{e}");
    let e = build(Obstacles {
        boxes: &[[0.0, 1.0, 0.0, 1.0], [2.0, 1.0, 0.0, 1.0]],
        ..Obstacles::default()
    });
    assert!(e.contains("box 1 must satisfy"), "{e}");
    let e = build(Obstacles {
        walls: &[[0.0, 0.0, f64::NAN, 1.0]],
        ..Obstacles::default()
    });
    assert!(e.contains("wall 0 x2 must be finite"), "{e}");
    let e = build(Obstacles {
        polygon_vertices: &[[0.0, 0.0], [1.0, 0.0], [0.0, 2e9]],
        polygon_sizes: &[3],
        ..Obstacles::default()
    });
    assert!(e.contains("polygon 0 vertex 2 y must be within"), "{e}");
    let e = World::new(&[[0.0, 0.0, -1.0]], bd).unwrap_err();
    assert!(e.to_string().contains("-1"), "{e}");
    assert!(Bounds::new(1.0, 0.0, 0.0, 1.0).is_err());
    assert!(Bounds::new(0.0, f64::INFINITY, 0.0, 1.0).is_err());
}

#[test]
fn a_cancelled_build_stops() {
    let stop = || true;
    let circles = vec![[1.0, 1.0, 0.5]; 10];
    let r = World::build(
        Obstacles {
            circles: &circles,
            ..Obstacles::default()
        },
        b(0.0, 5.0, 0.0, 5.0),
        &stop,
    );
    assert_eq!(r.unwrap_err(), Error::Interrupted);
    let cells = vec![true; 100];
    assert_eq!(
        World::from_occupancy_with(&cells, 10, 10, 1.0, [0.0, 0.0], &stop).unwrap_err(),
        Error::Interrupted
    );
    let w = World::new(&circles, b(0.0, 5.0, 0.0, 5.0)).unwrap();
    assert_eq!(rasterize(&w, 0.01, 0.1, &stop).unwrap_err(), Error::Interrupted);
}

/// Signed distance between two convex polygons by brute force: the distance of the closest
/// vertex-edge pair when they are apart; when they overlap, minus the smallest overlap of
/// their projections over sampled directions (refined around the best ones), which sees the
/// penetration depth from above.
fn brute_pair(a: &[[f64; 2]], c: &[[f64; 2]]) -> (f64, bool) {
    let gap = |t: f64| {
        let n = [t.cos(), t.sin()];
        let pr = |s: &[[f64; 2]]| {
            s.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
                let x = n[0] * v[0] + n[1] * v[1];
                (lo.min(x), hi.max(x))
            })
        };
        let (alo, ahi) = pr(a);
        let (clo, chi) = pr(c);
        (clo - ahi).max(alo - chi)
    };
    let m = 720;
    let step = std::f64::consts::PI / m as f64;
    let coarse: Vec<f64> = (0..m).map(|k| gap(k as f64 * step)).collect();
    let mut order: Vec<usize> = (0..m).collect();
    order.sort_by(|&i, &j| coarse[j].total_cmp(&coarse[i]));
    let mut worst = f64::NEG_INFINITY;
    for &k in &order[..4] {
        let (mut lo, mut hi) = ((k as f64 - 2.0) * step, (k as f64 + 2.0) * step);
        for _ in 0..3 {
            let (mut bt, mut bg) = (lo, f64::NEG_INFINITY);
            for j in 0..=100 {
                let t = lo + (hi - lo) * j as f64 / 100.0;
                let g = gap(t);
                if g > bg {
                    (bt, bg) = (t, g);
                }
            }
            worst = worst.max(bg);
            let w = (hi - lo) / 50.0;
            (lo, hi) = (bt - w, bt + w);
        }
    }
    if worst < 0.0 {
        return (worst, true);
    }
    let mut d = f64::INFINITY;
    for (s, t) in [(a, c), (c, a)] {
        for &v in s {
            for i in 0..t.len() {
                d = d.min(seg(t[i], t[(i + 1) % t.len()], v));
            }
        }
    }
    (d, false)
}

#[test]
fn footprint_distance_matches_brute_force() {
    let mut rng = Lcg::new(8);
    let case = Case::random(&mut rng, 40, 20.0);
    let w = case.world();
    let fp = Footprint::new(&[[0.5, 0.0], [0.2, 0.35], [-0.4, 0.3], [-0.4, -0.3], [0.2, -0.35]]).unwrap();
    for _ in 0..200 {
        let pose = [
            rng.unit() * 24.0 - 3.0,
            rng.unit() * 22.0 - 5.0,
            rng.unit() * 6.3 - 3.15,
        ];
        let (s, c) = pose[2].sin_cos();
        let placed: Vec<[f64; 2]> = fp
            .vertices()
            .iter()
            .map(|v| [pose[0] + c * v[0] - s * v[1], pose[1] + s * v[0] + c * v[1]])
            .collect();
        let bd = &case.bounds;
        let mut want = placed
            .iter()
            .map(|q| {
                (q[0] - bd.xmin)
                    .min(bd.xmax - q[0])
                    .min(q[1] - bd.ymin)
                    .min(bd.ymax - q[1])
            })
            .fold(f64::INFINITY, f64::min);
        let mut tol: f64 = 1e-9;
        for cc in &case.circles {
            // Footprint vs disk: the polygon's signed distance at the centre, minus r.
            want = want.min(poly(&placed, [cc[0], cc[1]]) - cc[2]);
        }
        let mut others: Vec<Vec<[f64; 2]>> = case.polygons().iter().map(|v| v.to_vec()).collect();
        others.extend(
            case.boxes
                .iter()
                .map(|&[x0, x1, y0, y1]| vec![[x0, y0], [x1, y0], [x1, y1], [x0, y1]]),
        );
        others.extend(case.walls.iter().map(|w| vec![[w[0], w[1]], [w[2], w[3]]]));
        for o in &others {
            let (d, overlap) = brute_pair(&placed, o);
            if overlap {
                tol = tol.max(1e-6); // sampled directions see the depth from above
            }
            want = want.min(d);
        }
        let got = w.footprint_distance(&fp, pose);
        assert!(
            got >= want - 1e-9 && got <= want + tol,
            "pose {pose:?}: {got} vs {want}"
        );
    }
    // Touching is exactly 0.
    let w = World::build(
        Obstacles {
            boxes: &[[1.0, 2.0, -1.0, 1.0]],
            ..Obstacles::default()
        },
        b(-5.0, 5.0, -5.0, 5.0),
        &Never,
    )
    .unwrap();
    let sq = Footprint::new(&[[0.5, 0.5], [-0.5, 0.5], [-0.5, -0.5], [0.5, -0.5]]).unwrap();
    assert_eq!(w.footprint_distance(&sq, [0.5, 0.0, 0.0]), 0.0);
    assert!((w.footprint_distance(&sq, [0.25, 0.0, 0.0]) - 0.25).abs() < 1e-15);
    assert!((w.footprint_distance(&sq, [0.75, 0.0, 0.0]) + 0.25).abs() < 1e-15);
    assert!((w.footprint_distance(&sq, [-4.25, 0.0, 0.0]) - 0.25).abs() < 1e-15);
    assert!((w.footprint_distance(&sq, [-4.75, 0.0, 0.0]) + 0.25).abs() < 1e-15);
    assert!(w.footprint_distance(&sq, [f64::NAN, 0.0, 0.0]).is_nan());
}

#[test]
fn capped_footprint_distance_is_the_capped_full_distance_bit_for_bit() {
    let mut rng = Lcg::new(21);
    let fp = Footprint::new(&[[0.6, 0.22], [-0.2, 0.22], [-0.2, -0.22], [0.6, -0.22]]).unwrap();
    assert_eq!(fp.circumradius(), 0.6f64.hypot(0.22));
    let (mut short, mut full) = (0usize, 0usize);
    for trial in 0..6 {
        let case = Case::random(&mut rng, 10 + 30 * trial, 20.0);
        let w = case.world();
        for _ in 0..400 {
            let pose = [
                rng.unit() * 24.0 - 3.0,
                rng.unit() * 22.0 - 5.0,
                rng.unit() * 6.3 - 3.15,
            ];
            let cap = [0.0, 0.05, 0.45, 1.0, 3.0, f64::INFINITY][(rng.unit() * 6.0) as usize % 6];
            let all = w.footprint_distance(&fp, pose);
            let got = w.footprint_distance_capped(&fp, pose, cap);
            assert_eq!(got.to_bits(), all.min(cap).to_bits(), "pose {pose:?} cap {cap}");
            if all > cap {
                short += 1;
            } else {
                full += 1;
            }
        }
    }
    // Both branches ran.
    assert!(short > 100 && full > 100, "{short} {full}");
    let w = World::new(&[], b(-1.0, 1.0, -1.0, 1.0)).unwrap();
    assert!(w
        .footprint_distance_capped(&fp, [0.0, f64::NAN, 0.0], 0.5)
        .is_nan());
}

/// Whether `cell` and the convex polygon `v` come closer than `infl` (overlap of interiors
/// for `infl = 0`), through the pair distance and penetration of [`convex_convex_sd`].
fn hits(v: &[[f64; 2]], cell: &[[f64; 2]; 4], infl: f64) -> bool {
    let d = convex_convex_sd(cell, v);
    if infl == 0.0 {
        d < 0.0
    } else {
        d < infl
    }
}

#[test]
fn rasterisation_of_every_shape_matches_the_pair_distance() {
    let mut rng = Lcg::new(10);
    for trial in 0..12 {
        let case = Case::random(&mut rng, 12, 8.0);
        let w = case.world();
        let res = [0.25, 0.3, 0.5, 0.37][trial % 4];
        let infl = [0.0, 0.3, 0.15, 0.61][trial / 3 % 4];
        let r = rasterize(&w, res, infl, &Never).unwrap();
        let bd = case.bounds;
        let mut shapes: Vec<Vec<[f64; 2]>> = case.polygons().iter().map(|v| v.to_vec()).collect();
        shapes.extend(
            case.boxes
                .iter()
                .map(|&[x0, x1, y0, y1]| vec![[x0, y0], [x1, y0], [x1, y1], [x0, y1]]),
        );
        shapes.extend(case.walls.iter().map(|w| vec![[w[0], w[1]], [w[2], w[3]]]));
        let mut differ = 0;
        for row in 0..r.rows {
            for col in 0..r.cols {
                let (x0, y0) = (r.origin[0] + col as f64 * res, r.origin[1] + row as f64 * res);
                let (x1, y1) = (
                    r.origin[0] + (col + 1) as f64 * res,
                    r.origin[1] + (row + 1) as f64 * res,
                );
                let cell = [[x0, y0], [x1, y0], [x1, y1], [x0, y1]];
                let mut want =
                    x0 < bd.xmin + infl || x1 > bd.xmax - infl || y0 < bd.ymin + infl || y1 > bd.ymax - infl;
                for c in &case.circles {
                    let dx = c[0].clamp(x0, x1) - c[0];
                    let dy = c[1].clamp(y0, y1) - c[1];
                    want |= (dx * dx + dy * dy).sqrt() < c[2] + infl;
                }
                for (k, s) in shapes.iter().enumerate() {
                    let is_wall = k >= case.sizes.len() + case.boxes.len();
                    if !(is_wall && infl == 0.0) {
                        want |= hits(s, &cell, infl);
                    }
                }
                if want != r.occupied[row * r.cols + col] {
                    differ += 1;
                }
            }
        }
        assert_eq!(differ, 0, "trial {trial}");
    }
}

#[test]
fn occupancy_boxes_round_trip() {
    let mut rng = Lcg::new(11);
    for (rows, cols, density, res, origin) in [
        (1, 1, 1.0, 1.0, [0.0, 0.0]),
        (7, 9, 0.3, 0.1, [0.1, -0.7]),
        (40, 33, 0.2, 0.25, [-3.3, 2.9]),
        (64, 64, 0.6, 1.0 / 3.0, [0.0, 0.0]),
        (30, 50, 0.05, 0.05, [1e3, -2e3]),
    ] {
        let mut cells: Vec<bool> = (0..rows * cols).map(|_| rng.unit() < density).collect();
        if rows * cols > 40 {
            // A solid block, which merges into one box.
            for r in 2..6 {
                for c in 1..5 {
                    cells[r * cols + c] = true;
                }
            }
        }
        let boxes = occupancy_boxes(&cells, rows, cols, res, origin, &Never).unwrap();
        let runs: usize = (0..rows)
            .map(|r| {
                (0..cols)
                    .filter(|&c| cells[r * cols + c] && (c == 0 || !cells[r * cols + c - 1]))
                    .count()
            })
            .sum();
        assert!(boxes.len() <= runs);
        let w = World::from_occupancy(&cells, rows, cols, res, origin).unwrap();
        let r = rasterize(&w, res, 0.0, &Never).unwrap();
        assert_eq!((r.rows, r.cols, r.origin), (rows, cols, origin));
        assert_eq!(r.occupied, cells, "{rows} x {cols}");
        // With inflation: occupied within `infl` of an occupied cell or of the border.
        for infl in [0.37 * res, 1.41 * res, 2.3 * res] {
            let r = rasterize(&w, res, infl, &Never).unwrap();
            for row in 0..rows {
                for col in 0..cols {
                    let mut want = cells[row * cols + col];
                    let edge = (row.min(rows - 1 - row).min(col).min(cols - 1 - col)) as f64 * res;
                    want |= edge < infl;
                    let reach = (infl / res).ceil() as usize + 1;
                    for rr in row.saturating_sub(reach)..(row + reach + 1).min(rows) {
                        for cc in col.saturating_sub(reach)..(col + reach + 1).min(cols) {
                            if cells[rr * cols + cc] {
                                let gx = (col as f64 - cc as f64).abs() - 1.0;
                                let gy = (row as f64 - rr as f64).abs() - 1.0;
                                let d = gx.max(0.0).hypot(gy.max(0.0)) * res;
                                want |= d < infl;
                            }
                        }
                    }
                    assert_eq!(r.occupied[row * cols + col], want, "cell {row},{col} infl {infl}");
                }
            }
        }
    }
    assert!(occupancy_boxes(&[true; 5], 2, 3, 1.0, [0.0, 0.0], &Never).is_err());
    assert!(occupancy_boxes(&[], 0, 3, 1.0, [0.0, 0.0], &Never).is_err());
    assert!(occupancy_boxes(&[true], 1, 1, 0.0, [0.0, 0.0], &Never).is_err());
    assert!(World::from_occupancy(&[true], 1, 1, 1.0, [2e9, 0.0]).is_err());
}

#[test]
fn raster_size_is_checked_before_allocating() {
    let w = World::new(&[], b(-1e9, 1e9, -1e9, 1e9)).unwrap();
    let e = rasterize(&w, 1e-3, 0.0, &Never).unwrap_err();
    assert!(e.to_string().contains("cells"), "{e}");
    // A grid edge never starts at or past the bounds, whatever the rounding of the ceil.
    let w = World::new(&[], b(0.1, 0.1 + 3.0 * 0.1, 0.0, 1.1)).unwrap();
    let r = rasterize(&w, 0.1, 0.0, &Never).unwrap();
    assert_eq!((r.rows, r.cols), (11, 3));
    assert!(!r.occupied.iter().any(|&o| o));
}
