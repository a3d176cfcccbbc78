//! Times batch rollouts: `cargo run --release --example rollout_batch`.
use std::time::Instant;
use trinav_core::UnicycleModel;

fn main() {
    let (m, n) = (1000usize, 40usize);
    let mut seed = 5u64;
    let mut rnd = || {
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (seed >> 11) as f64 / (1u64 << 53) as f64
    };
    let cmds: Vec<[f64; 2]> = (0..m * n)
        .map(|_| [rnd() * 1.2 - 0.2, rnd() * 3.0 - 1.5])
        .collect();
    let model = UnicycleModel::default();
    let s = [[0.0, 0.0, 0.3, 0.2, 0.0]];
    let mut out = vec![[0.0; 5]; m * (n + 1)];
    for label in ["reused buffer", "fresh buffer"] {
        let reps = 300;
        let t = Instant::now();
        for _ in 0..reps {
            if label == "fresh buffer" {
                out = vec![[0.0; 5]; m * (n + 1)];
            }
            model.rollout_batch(&s, &cmds, n, 0.05, &mut out).unwrap();
        }
        let per = t.elapsed().as_secs_f64() / reps as f64;
        println!(
            "{label}: {:.1} us per batch, {:.2} ns per step",
            per * 1e6,
            per * 1e9 / (m * n) as f64
        );
    }
}
