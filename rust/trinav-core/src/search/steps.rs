//! The exact arithmetic of the searches: path costs as step counts ([`Steps`]), the cost
//! ranks kept per cell ([`rank`]), the eight moves in their fixed order ([`MOVES`]) and a
//! division by the row stride without a divide instruction ([`Divider`]).

use std::f64::consts::SQRT_2;

/// Neighbour offsets `(d_row, d_col)` in the order the searches generate them.
pub const MOVES: [(isize, isize); 8] = [
    (-1, -1),
    (-1, 0),
    (-1, 1),
    (0, -1),
    (0, 1),
    (1, -1),
    (1, 0),
    (1, 1),
];

/// A path cost counted in steps: `straight` unit steps in the high 32 bits, `diagonal`
/// `sqrt 2` steps in the low 32 (a path has fewer than 2^28 steps, so neither overflows).
///
/// Why counts and not a running `f64` sum: mathematically equal costs reached in different
/// step orders round differently as sums, and then neither ties nor buckets of equal `f`
/// are exact. As counts they are identical, and [`Steps::cells`] turns them into one `f64`
/// the same way every time (also in the Python twins).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct Steps(pub(crate) u64);

impl Steps {
    pub(crate) const ZERO: Steps = Steps(0);
    pub(crate) const STRAIGHT: Steps = Steps(1 << 32);
    pub(crate) const DIAGONAL: Steps = Steps(1);

    /// `straight` unit steps and `diagonal` `sqrt 2` steps.
    #[inline]
    pub(crate) fn new(straight: u32, diagonal: u32) -> Steps {
        Steps(u64::from(straight) << 32 | u64::from(diagonal))
    }

    /// `n` steps of kind `step` ([`Steps::STRAIGHT`] or [`Steps::DIAGONAL`]).
    #[inline]
    pub(crate) fn times(step: Steps, n: u32) -> Steps {
        Steps(step.0 * n as u64)
    }

    #[inline]
    pub(crate) fn plus(self, other: Steps) -> Steps {
        Steps(self.0 + other.0)
    }

    /// Length in cells: `straight + diagonal * sqrt 2`.
    #[inline]
    pub(crate) fn cells(self) -> f64 {
        // Through u32 (both counts fit): converting a u32 to f64 is one instruction.
        f64::from((self.0 >> 32) as u32) + f64::from(self.0 as u32) * SQRT_2
    }

    /// The octile distance of a cell `dr` rows and `dc` columns away: `|dr - dc|`
    /// straight steps and `min(dr, dc)` diagonal ones.
    #[inline]
    pub(crate) fn octile(dr: usize, dc: usize) -> Steps {
        let (hi, lo) = (dr.max(dc) as u64, dr.min(dc) as u64);
        Steps((hi - lo) << 32 | lo)
    }
}

/// A cost as an integer that orders the opposite way (a cheaper cost ranks higher): the
/// complement of the bits of its length in cells (non-negative floats order like their
/// bits), top bit cleared. That leaves two values no cost takes: [`UNREACHED`] (0) and
/// [`BLOCKED`] (all ones), so one array says both whether a cell is free and how cheaply
/// it was reached, and no step ever ranks above a blocked cell.
#[inline]
pub(crate) fn rank(cost: Steps) -> u64 {
    !cost.cells().to_bits() & (u64::MAX >> 1)
}

/// The cost (cells) of a rank.
#[inline]
pub(crate) fn unrank(rank: u64) -> f64 {
    f64::from_bits(!(rank | 1 << 63))
}

/// [`rank`] of a cell not reached yet.
pub(crate) const UNREACHED: u64 = 0;
/// [`rank`] of a blocked cell (padding included).
pub(crate) const BLOCKED: u64 = u64::MAX;

/// Division by a fixed divisor as a multiplication (`i / w` runs once per expansion).
pub(crate) struct Divider {
    divisor: usize,
    magic: u64,
}

impl Divider {
    pub(crate) fn new(divisor: usize) -> Self {
        // ceil(2^64 / d): exact quotients for every n with n * d < 2^64.
        Self {
            divisor,
            magic: u64::MAX / divisor as u64 + 1,
        }
    }

    /// `(n / divisor, n % divisor)` for `n * divisor < 2^64`.
    #[inline]
    pub(crate) fn div_rem(&self, n: usize) -> (usize, usize) {
        let q = ((n as u128 * self.magic as u128) >> 64) as usize;
        (q, n - q * self.divisor)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ranks_order_costs_backwards_and_round_trip() {
        let costs = [
            Steps::ZERO,
            Steps::DIAGONAL,
            Steps::STRAIGHT,
            Steps::new(3, 2),
            Steps::new(2, 3),
        ];
        for a in costs {
            assert_eq!(unrank(rank(a)), a.cells());
            assert!(rank(a) != UNREACHED && rank(a) != BLOCKED);
            for b in costs {
                assert_eq!(a.cells() < b.cells(), rank(a) > rank(b));
            }
        }
    }

    #[test]
    fn divider_divides() {
        for d in [2usize, 3, 7, 66, 1026, 16386] {
            let div = Divider::new(d);
            for n in (0..200_000).step_by(37).chain([d * d, d * 16386 - 1]) {
                assert_eq!(div.div_rem(n), (n / d, n % d), "{n} / {d}");
            }
        }
    }
}
