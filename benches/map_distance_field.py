"""Exact box distances against a Euclidean distance transform, on the office grid map.

The navigator drives a grid map as the World of its occupied cells' boxes
(``World.from_occupancy``), not through a sampled distance field. This script measures what
the alternative would cost and how far it is from the exact clearance:

    python benches/map_distance_field.py

It prints the build times (boxes vs ``scipy.ndimage.distance_transform_edt``), the time
per point of a 100,000-point query (exact vs bilinear lookup in the field) and the field's
error against the exact distance.
"""

from __future__ import annotations

import timeit
from pathlib import Path

import numpy as np
from scipy import ndimage

import trinav as tn

OFFICE = Path(__file__).resolve().parents[1] / "scenarios" / "maps" / "office.yaml"


def best(stmt, number: int = 1, repeat: int = 7) -> float:
    return min(timeit.repeat(stmt, number=number, repeat=repeat)) / number


def main() -> None:
    m = tn.load_map(OFFICE)
    occ = np.asarray(m.occupied, dtype=bool)  # row 0 is the map's bottom row (docs/maps.md)
    res, (ox, oy) = m.resolution, m.origin[:2]
    world = tn.World.from_occupancy(occ, res, m.origin)
    t_boxes = best(lambda: tn.World.from_occupancy(occ, res, m.origin))

    def field():
        # Distance (m) from each free cell centre to the nearest occupied cell centre.
        return ndimage.distance_transform_edt(~occ) * res

    t_edt = best(field)
    d = field()
    rng = np.random.default_rng(0)
    h, w = occ.shape
    pts = np.column_stack(
        (rng.uniform(ox, ox + w * res, 100_000), rng.uniform(oy, oy + h * res, 100_000))
    )
    n = len(pts)
    t_exact = best(lambda: world.distance(pts), repeat=5) / n

    def lookup():
        cols = (pts[:, 0] - ox) / res - 0.5
        rows = (pts[:, 1] - oy) / res - 0.5
        return ndimage.map_coordinates(d, [rows, cols], order=1, mode="nearest")

    t_field = best(lookup, repeat=5) / n
    exact = world.distance(pts)
    approx = lookup()
    free = exact > 0
    err = np.abs(approx[free] - exact[free])
    print(f"office map {w} x {h} cells at {res} m, {len(world.boxes)} boxes")
    print(f"build: boxes {t_boxes * 1e3:.2f} ms, distance transform {t_edt * 1e3:.2f} ms")
    print(f"query per point: exact {t_exact * 1e9:.0f} ns, field lookup {t_field * 1e9:.0f} ns")
    print(
        f"field error over free points: median {np.median(err):.4f} m, "
        f"p99 {np.quantile(err, 0.99):.4f} m, max {err.max():.4f} m "
        f"(half a cell {res / 2:.3f} m)"
    )


if __name__ == "__main__":
    main()
