"""An independent NumPy brute force of a convex footprint's signed distance to a world, for
the DWA, plant and navigator tests: the footprint at each pose against every obstacle, by
the separating-axis theorem over the edge normals of both shapes in both directions (the
largest separation: minus the penetration depth when they overlap) and, when some axis
separates them, the closest vertex-edge pair; against a circle, the polygon's signed
distance at its centre minus its radius; against the bounds, the worst vertex."""

from __future__ import annotations

import numpy as np


def placed(fp, poses) -> np.ndarray:
    """The footprint (k, 2) at each pose (n, 3): (n, k, 2)."""
    poses = np.atleast_2d(np.asarray(poses, float))
    c, s = np.cos(poses[:, 2])[:, None], np.sin(poses[:, 2])[:, None]
    x = poses[:, 0, None] + c * fp[None, :, 0] - s * fp[None, :, 1]
    y = poses[:, 1, None] + s * fp[None, :, 0] + c * fp[None, :, 1]
    return np.stack([x, y], axis=-1)


def seg_dist(p, a, b) -> np.ndarray:
    """Distance from points p to segments a-b (broadcast over leading axes, last axis 2)."""
    d = b - a
    l2 = (d * d).sum(-1)
    with np.errstate(invalid="ignore", divide="ignore"):
        t = np.where(l2 > 0, ((p - a) * d).sum(-1) / l2, 0.0)
    t = np.clip(t, 0.0, 1.0)
    q = a + t[..., None] * d
    return np.hypot(*np.moveaxis(p - q, -1, 0))


def edge_normals(v) -> np.ndarray:
    """Unit normals of the edges v[i] -> v[i + 1] (either orientation; the oracle takes
    both directions)."""
    e = np.roll(v, -1, axis=-2) - v
    n = np.stack([e[..., 1], -e[..., 0]], axis=-1)
    return n / np.linalg.norm(n, axis=-1, keepdims=True)


def polys_point_sd(polys, q) -> np.ndarray:
    """Signed distance of point q (2,) to each convex polygon of polys (n, k, 2): the
    nearest edge segment; inside, minus it (where the point is on the inner side of every
    edge line)."""
    q = np.asarray(q, float)
    d = seg_dist(q[None, None, :], polys, np.roll(polys, -1, axis=1)).min(axis=1)
    e = np.roll(polys, -1, axis=1) - polys
    w = q[None, None, :] - polys
    cross = e[..., 0] * w[..., 1] - e[..., 1] * w[..., 0]
    inside = (cross >= 0).all(axis=1) | (cross <= 0).all(axis=1)
    return np.where(inside, -d, d)


def polys_convex_sd(polys, b) -> np.ndarray:
    """Signed distance between each polygon of polys (n, k, 2) and the convex set b (m, 2),
    m >= 2 (a segment for m = 2)."""
    b = np.asarray(b, float)
    nb = edge_normals(b) if len(b) > 2 else edge_normals(b)[:1]
    axes = np.concatenate([edge_normals(polys), np.broadcast_to(nb, (len(polys), *nb.shape))], 1)
    pa = np.einsum("nkd,nud->nuk", polys, axes)
    pb = np.einsum("md,nud->num", b, axes)
    sep = np.maximum(pb.min(2) - pa.max(2), pa.min(2) - pb.max(2)).max(1)
    b_edges = (b, np.roll(b, -1, axis=0)) if len(b) > 2 else (b[:1], b[1:])
    gap_a = seg_dist(polys[:, :, None, :], b_edges[0][None, None], b_edges[1][None, None])
    gap_b = seg_dist(
        b[None, :, None, :], polys[:, None, :, :], np.roll(polys, -1, axis=1)[:, None, :, :]
    )
    gap = np.minimum(gap_a.min(axis=(1, 2)), gap_b.min(axis=(1, 2)))
    return np.where(sep > 0, gap, sep)


def footprint_clearance(footprint, poses, circles=(), convex=(), bounds=None) -> np.ndarray:
    """Signed distance (m) of the convex `footprint` (k, 2) at each pose (n, 3) to circles
    (m, 3), convex shapes (each (j, 2): polygons or boxes as vertices, walls as their two end
    points, a point as one) and the bounds ``(xmin, xmax, ymin, ymax)``."""
    polys = placed(np.asarray(footprint, float), poses)
    d = np.full(len(polys), np.inf)
    if bounds is not None:
        xmin, xmax, ymin, ymax = bounds
        x, y = polys[..., 0], polys[..., 1]
        d = np.minimum.reduce([x - xmin, xmax - x, y - ymin, ymax - y]).min(axis=1)
    for cx, cy, r in np.asarray(circles, float).reshape(-1, 3):
        d = np.minimum(d, polys_point_sd(polys, (cx, cy)) - r)
    for shape in convex:
        shape = np.asarray(shape, float)
        if len(shape) == 1 or (len(shape) == 2 and np.array_equal(shape[0], shape[1])):
            d = np.minimum(d, polys_point_sd(polys, shape[0]))
        else:
            d = np.minimum(d, polys_convex_sd(polys, shape))
    return d


def box_vertices(b) -> np.ndarray:
    """The box ``(xmin, xmax, ymin, ymax)`` as its four vertices, counter-clockwise."""
    x0, x1, y0, y1 = b
    return np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]], float)
