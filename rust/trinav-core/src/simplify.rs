//! Collision-aware Ramer-Douglas-Peucker simplification of grid paths.
//!
//! A run of path cells `i..=j` is replaced by the straight segment between the centres of
//! cells `i` and `j` only when (a) no cell in between deviates more than `epsilon` metres
//! from that segment's line and (b) the segment is collision-free: every cell it touches
//! (its supercover, including both side cells where it passes exactly through a corner) is
//! free. Because grid inflation is conservative ([`crate::grid`]), a free supercover means
//! every point of the segment keeps at least the inflation radius of clearance. Otherwise
//! the run is split at its farthest cell and both halves are simplified in turn.
//!
//! The test runs in exact integer arithmetic on cell indices (centre-to-centre segments),
//! so the Rust and Python twins agree bit for bit. Replacing a sub-path by a chord never
//! makes it longer (triangle inequality), so the result is never longer than the input.

use crate::error::{Error, Result};
use crate::grid::{Cell, OccupancyGrid};

/// Whether the segment between the centres of cells `a` and `b` touches only free cells.
/// Both cells must be inside the grid; an out-of-grid end yields `false`.
pub fn segment_is_free(grid: &OccupancyGrid, a: Cell, b: Cell) -> bool {
    if !grid.contains(a) || !grid.contains(b) {
        return false;
    }
    let free = |x: i64, y: i64| grid.is_free((y as usize, x as usize));
    let (mut x, mut y) = (a.1 as i64, a.0 as i64);
    let (dx, dy) = (b.1 as i64 - x, b.0 as i64 - y);
    let (nx, ny) = (dx.abs(), dy.abs());
    let (sx, sy) = (dx.signum(), dy.signum());
    if !free(x, y) {
        return false;
    }
    let (mut ix, mut iy) = (0i64, 0i64);
    while ix < nx || iy < ny {
        // Compare where the segment next crosses a vertical vs a horizontal cell edge:
        // t_x = (ix + 1/2) / nx against t_y = (iy + 1/2) / ny, cleared of fractions.
        let decision = (1 + 2 * ix) * ny - (1 + 2 * iy) * nx;
        if decision == 0 {
            // Exactly through a corner: the two side cells touch the segment too.
            if !free(x + sx, y) || !free(x, y + sy) {
                return false;
            }
            x += sx;
            y += sy;
            ix += 1;
            iy += 1;
        } else if decision < 0 {
            x += sx;
            ix += 1;
        } else {
            y += sy;
            iy += 1;
        }
        if !free(x, y) {
            return false;
        }
    }
    true
}

/// Indices of the cells of `cells` kept by the collision-aware RDP, always including the
/// first and the last. `epsilon` is the largest allowed deviation (m) of a dropped cell
/// from its chord; `f64::INFINITY` shortcuts whenever the chord is collision-free.
///
/// # Errors
/// [`Error::InvalidInput`] for a negative or NaN `epsilon`, an empty path or a cell outside
/// the grid.
pub fn simplify_cells(grid: &OccupancyGrid, cells: &[Cell], epsilon: f64) -> Result<Vec<usize>> {
    if epsilon.is_nan() || epsilon < 0.0 {
        return Err(Error::InvalidInput(format!(
            "epsilon must be >= 0, got {epsilon}"
        )));
    }
    if cells.is_empty() {
        return Err(Error::InvalidInput("path has no cells".into()));
    }
    if let Some((i, c)) = cells.iter().enumerate().find(|(_, c)| !grid.contains(**c)) {
        return Err(Error::InvalidInput(format!(
            "path cell {i} {c:?} is outside the {} x {} grid",
            grid.rows(),
            grid.cols()
        )));
    }
    let n = cells.len();
    let mut keep = vec![false; n];
    keep[0] = true;
    keep[n - 1] = true;
    let res = grid.resolution();
    let mut stack = vec![(0usize, n - 1)];
    while let Some((i, j)) = stack.pop() {
        if j < i + 2 {
            continue;
        }
        let (ar, ac) = (cells[i].0 as i64, cells[i].1 as i64);
        let (dr, dc) = (cells[j].0 as i64 - ar, cells[j].1 as i64 - ac);
        let len2 = dr * dr + dc * dc;
        // Farthest cell from the chord's line (from its start if the chord is degenerate).
        let mut far = (i + 1, -1i64);
        for (k, &(r, c)) in cells.iter().enumerate().take(j).skip(i + 1) {
            let (er, ec) = (r as i64 - ar, c as i64 - ac);
            let score = if len2 == 0 {
                er * er + ec * ec
            } else {
                (dc * er - dr * ec).abs()
            };
            if score > far.1 {
                far = (k, score);
            }
        }
        let deviation = if len2 == 0 {
            (far.1 as f64).sqrt() * res
        } else {
            far.1 as f64 / (len2 as f64).sqrt() * res
        };
        if deviation <= epsilon && segment_is_free(grid, cells[i], cells[j]) {
            continue;
        }
        keep[far.0] = true;
        stack.push((far.0, j));
        stack.push((i, far.0));
    }
    Ok((0..n).filter(|&k| keep[k]).collect())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::search::{astar, AStarOptions};

    use crate::grid::from_art as grid;

    #[test]
    fn supercover_sees_corners() {
        let g = grid(&["..", ".."]);
        assert!(segment_is_free(&g, (0, 0), (1, 1)));
        let g = grid(&[".#", ".."]);
        assert!(!segment_is_free(&g, (0, 0), (1, 1)));
        let g = grid(&["....", "..#.", "...."]);
        // Row 0 to row 2 across four columns passes through (1, 1) and (1, 2).
        assert!(!segment_is_free(&g, (0, 0), (2, 3)));
        assert!(segment_is_free(&g, (0, 0), (0, 3)));
    }

    #[test]
    fn shortcuts_around_an_obstacle() {
        let g = grid(&["......", "..##..", "..##..", "......"]);
        let p = astar(&g, (3, 0), (0, 5), AStarOptions::default()).unwrap();
        let keep = simplify_cells(&g, &p.cells, f64::INFINITY).unwrap();
        assert_eq!(keep[0], 0);
        assert_eq!(*keep.last().unwrap(), p.cells.len() - 1);
        assert!(keep.len() < p.cells.len());
        for w in keep.windows(2) {
            assert!(segment_is_free(&g, p.cells[w[0]], p.cells[w[1]]));
        }
    }

    #[test]
    fn zero_epsilon_keeps_corners() {
        let g = grid(&["....", "....", "...."]);
        let cells = [(0, 0), (0, 1), (0, 2), (1, 3), (2, 3)];
        let keep = simplify_cells(&g, &cells, 0.0).unwrap();
        assert_eq!(keep, vec![0, 2, 3, 4]);
        assert_eq!(simplify_cells(&g, &cells, f64::INFINITY).unwrap(), vec![0, 4]);
        assert!(simplify_cells(&g, &cells, f64::NAN).is_err());
        assert!(simplify_cells(&g, &[], 1.0).is_err());
        assert!(simplify_cells(&g, &[(5, 5)], 1.0).is_err());
    }
}
