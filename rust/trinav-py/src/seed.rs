//! Bindings of `trinav_core::seed`.

use pyo3::prelude::*;

/// The first 64-bit word of NumPy's `SeedSequence` of the 32-bit `entropy` words (each
/// seed integer split into words, low first); see `trinav_core::seed::seed_sequence_u64`.
#[pyfunction]
pub fn seed_sequence_u64(entropy: Vec<u32>) -> u64 {
    trinav_core::seed::seed_sequence_u64(&entropy)
}
