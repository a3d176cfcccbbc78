//! The seeded generator of the unit tests: Knuth's MMIX linear congruential generator, so
//! every run draws the same numbers.

/// A linear congruential generator over `u64`.
pub(crate) struct Lcg(u64);

impl Lcg {
    pub(crate) fn new(seed: u64) -> Self {
        Self(seed)
    }

    /// The next state.
    pub(crate) fn next_u64(&mut self) -> u64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        self.0
    }

    /// A number in `0 .. 2^31`, from the high bits (the low ones of an LCG are weak).
    pub(crate) fn index(&mut self) -> usize {
        (self.next_u64() >> 33) as usize
    }

    /// A number in `[0, 1)`.
    pub(crate) fn unit(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }
}
