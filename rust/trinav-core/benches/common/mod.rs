//! Inputs shared by the criterion benches: a seeded uniform generator and the circle forest
//! of `benches/cases.py` (Python) that the DWA and MPPI benches run in.

#![allow(dead_code)] // each bench uses its own part

use trinav_core::{Bounds, World};

/// Deterministic uniform numbers in [0, 1).
pub fn lcg(seed: u64) -> impl FnMut() -> f64 {
    let mut s = seed;
    move || {
        s = s
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (s >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// The World of [`forest_circles`].
pub fn forest(n: usize) -> World {
    let (circles, bounds) = forest_circles(n);
    World::new(&circles, bounds).expect("world")
}

/// `n` circles `(x, y, r)` (r 0.2..0.5 m) around a free centre (none within 1.5 m of the
/// origin), 12 m^2 per circle, and bounds 2 m beyond them.
pub fn forest_circles(n: usize) -> (Vec<[f64; 3]>, Bounds) {
    let mut rnd = lcg(11);
    let half = (n as f64 * 12.0).sqrt() / 2.0;
    let mut circles = Vec::new();
    while circles.len() < n {
        let (x, y) = (rnd() * 2.0 * half - half, rnd() * 2.0 * half - half);
        if (x * x + y * y).sqrt() > 1.5 {
            circles.push([x, y, 0.2 + 0.3 * rnd()]);
        }
    }
    let bounds = Bounds::new(-half - 2.0, half + 2.0, -half - 2.0, half + 2.0).expect("bounds");
    (circles, bounds)
}
