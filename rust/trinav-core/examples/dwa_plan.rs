//! Times one DWA plan: `cargo run --release --example dwa_plan -- 100`.
use std::time::Instant;
use trinav_core::dwa::{plan, DwaConfig};
use trinav_core::{Bounds, UnicycleModel, World};

fn main() {
    let n: usize = std::env::args()
        .nth(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or(100);
    let mut seed = 11u64;
    let mut rnd = || {
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (seed >> 11) as f64 / (1u64 << 53) as f64
    };
    let half = (n as f64 * 12.0).sqrt() / 2.0;
    let mut circles = Vec::new();
    while circles.len() < n {
        let (x, y) = (rnd() * 2.0 * half - half, rnd() * 2.0 * half - half);
        if (x * x + y * y).sqrt() > 1.5 {
            circles.push([x, y, 0.2 + 0.3 * rnd()]);
        }
    }
    let world = World::new(
        &circles,
        Bounds::new(-half - 2.0, half + 2.0, -half - 2.0, half + 2.0).unwrap(),
    )
    .unwrap();
    let cfg = DwaConfig {
        n_v: 20,
        n_omega: 40,
        predict_time: 4.0,
        dt: 0.1,
        ..Default::default()
    };
    let model = UnicycleModel::default();
    let state = [0.0, 0.0, 0.3, 0.4, 0.0];
    let reps = 300;
    let t = Instant::now();
    let mut feasible = 0;
    for _ in 0..reps {
        feasible = plan(&cfg, &model, &state, [7.6, 2.4], &world, None)
            .unwrap()
            .n_feasible();
    }
    let per = t.elapsed().as_secs_f64() / reps as f64;
    println!(
        "{n} circles: {:.3} ms per plan, {:.1} ns per state (if all 32080 states), {feasible} feasible",
        per * 1e3,
        per * 1e9 / 32080.0
    );
}
