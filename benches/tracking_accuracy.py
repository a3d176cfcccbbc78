"""How well tn.Tracker estimates a mover from 10 Hz scans of the real tn.Lidar (360
beams, 1 cm range noise): the error of the velocity and position one second after the
mover first appears, over speeds, headings, radii, a still and a moving sensor and seeds
(the grid of the issue's bar in tests/sensing/test_tracking.py, with more seeds); and how
fast the estimate follows a 90 degree turn at 0.5 m/s. Prints the numbers of
docs/tracking.md.

    python benches/tracking_accuracy.py [--seeds 4] [--accel-psd 0.1] [--measurement-std 0.03]
"""

from __future__ import annotations

import argparse
import math

import numpy as np

import trinav as tn

OPEN = tn.World(np.zeros((0, 3)), (-12.0, 12.0, -12.0, 12.0))


def errors(config: tn.TrackerConfig, seed: int, speed: float, heading: float, radius: float, sv):
    v = np.array([math.cos(heading), math.sin(heading)]) * speed
    mover = tn.MovingCircle((3.0, 1.0), tuple(v), radius)
    lidar = tn.Lidar(noise_std=0.01, seed=seed)
    angles = lidar.angles()
    tracker = tn.Tracker(config)
    for k in range(11):
        t = k / 10.0
        pose = (sv[0] * t, sv[1] * t, 0.3)
        pts = tn.scan_points(lidar.scan(OPEN, pose, t, [mover]), pose, angles, lidar.range_max)
        tracks = tracker.update(t, pts, pose, known=OPEN)
    if len(tracks) != 1:
        return math.inf, math.inf, math.inf
    tr = tracks[0]
    return (
        float(np.linalg.norm(tr.velocity - v)),
        float(np.linalg.norm(tr.position - mover.at(1.0)[:2])),
        abs(tr.radius - radius),
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--seeds", type=int, default=4)
    parser.add_argument("--accel-psd", type=float, default=tn.TrackerConfig().accel_psd)
    parser.add_argument("--measurement-std", type=float, default=tn.TrackerConfig().measurement_std)
    args = parser.parse_args()
    cfg = tn.TrackerConfig(accel_psd=args.accel_psd, measurement_std=args.measurement_std)
    print(f"accel_psd {cfg.accel_psd} m^2/s^3, measurement_std {cfg.measurement_std} m")
    print("speed  cases  velocity error (m/s): median  p90   max  | position (m) max | radius max")
    for speed in (0.3, 0.5, 1.0):
        rows = [
            errors(cfg, seed, speed, h, r, sv)
            for seed in range(args.seeds)
            for h in np.linspace(0.0, 2.0 * math.pi, 6, endpoint=False)
            for r in (0.2, 0.35, 0.6)
            for sv in ((0.0, 0.0), (0.4, -0.2))
        ]
        e = np.array(rows)
        med, p90, top = np.median(e[:, 0]), np.percentile(e[:, 0], 90), e[:, 0].max()
        print(
            f"{speed:5.1f}  {len(e):5d}  {med:27.3f} {p90:5.3f} {top:5.3f}"
            f"  | {e[:, 1].max():16.3f} | {e[:, 2].max():10.3f}"
        )
    turn(cfg, args.seeds)


def turn(config: tn.TrackerConfig, seeds: int) -> None:
    """Worst velocity error (m/s) 0.2, 0.5, 1 and 2 s after the mover turns by 90 degrees."""

    def at(t: float):
        if t < 3.0:
            return np.array([1.5 + 0.5 * t, -1.0]), np.array([0.5, 0.0])
        return np.array([3.0, -1.0 + 0.5 * (t - 3.0)]), np.array([0.0, 0.5])

    after = (0.2, 0.5, 1.0, 2.0)
    worst = dict.fromkeys(after, 0.0)
    for seed in range(seeds):
        lidar = tn.Lidar(noise_std=0.01, seed=seed)
        tracker = tn.Tracker(config)
        for k in range(61):
            t = k / 10.0
            p, v = at(t)
            mover = tn.MovingCircle(tuple(p - v * t), tuple(v), 0.3)
            ranges = lidar.scan(OPEN, (0, 0, 0), t, [mover])
            pts = tn.scan_points(ranges, (0, 0, 0), lidar.angles(), lidar.range_max)
            tracks = tracker.update(t, pts, (0.0, 0.0), known=OPEN)
            for a in after:
                if abs(t - 3.0 - a) < 1e-9:
                    assert len(tracks) == 1
                    worst[a] = max(worst[a], float(np.linalg.norm(tracks[0].velocity - v)))
    cells = "  ".join(f"{a:.1f} s: {e:.3f}" for a, e in worst.items())
    print(f"90 degree turn at 0.5 m/s, worst velocity error after  {cells}")


if __name__ == "__main__":
    main()
