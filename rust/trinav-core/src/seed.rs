//! NumPy's `SeedSequence`, for seeds that must match the Python side word for word.
//!
//! Per-cycle seeds are derived in Python as `SeedSequence((seed, cycle)).generate_state(1,
//! np.uint64)[0]`; a control loop pays about 30 us for that in NumPy, so the same hash is
//! computed here. It is M. E. O'Neill's `seed_seq_fe` entropy mixer as NumPy specifies it:
//! a pool of four 32-bit words, hashed and cross-mixed from the entropy words, then hashed
//! again into the output words. `tests/control/test_mppi.py` checks it against NumPy.

const POOL: usize = 4;
const INIT_A: u32 = 0x43b0_d7e5;
const MULT_A: u32 = 0x931e_8875;
const INIT_B: u32 = 0x8b51_f9dd;
const MULT_B: u32 = 0x58f3_8ded;
const MIX_MULT_L: u32 = 0xca01_f9dd;
const MIX_MULT_R: u32 = 0x4973_f715;
const XSHIFT: u32 = 16;

/// Hashes `value` with the running constant `h`, which advances.
fn hashmix(value: u32, h: &mut u32) -> u32 {
    let mut v = value ^ *h;
    *h = h.wrapping_mul(MULT_A);
    v = v.wrapping_mul(*h);
    v ^ (v >> XSHIFT)
}

fn mix(x: u32, y: u32) -> u32 {
    let r = MIX_MULT_L
        .wrapping_mul(x)
        .wrapping_sub(MIX_MULT_R.wrapping_mul(y));
    r ^ (r >> XSHIFT)
}

/// The first 64-bit word of `numpy.random.SeedSequence(entropy).generate_state(1,
/// np.uint64)`, where `entropy` is the sequence NumPy assembles from the seed: each
/// non-negative integer split into 32-bit words, low word first (`0` is the one word `0`),
/// the integers' words concatenated. Without a spawn key, which TriNav never uses.
///
/// ```
/// use trinav_core::seed::seed_sequence_u64;
/// // SeedSequence((7, 3)): the entropy words [7, 3].
/// let a = seed_sequence_u64(&[7, 3]);
/// assert_ne!(a, seed_sequence_u64(&[7, 4]));
/// assert_eq!(a, seed_sequence_u64(&[7, 3]));
/// ```
pub fn seed_sequence_u64(entropy: &[u32]) -> u64 {
    let mut pool = [0u32; POOL];
    let mut h = INIT_A;
    for (i, slot) in pool.iter_mut().enumerate() {
        *slot = hashmix(entropy.get(i).copied().unwrap_or(0), &mut h);
    }
    for src in 0..POOL {
        for dst in 0..POOL {
            if src != dst {
                pool[dst] = mix(pool[dst], hashmix(pool[src], &mut h));
            }
        }
    }
    for &word in entropy.iter().skip(POOL) {
        for slot in pool.iter_mut() {
            *slot = mix(*slot, hashmix(word, &mut h));
        }
    }
    // Two 32-bit output words, the low one first (NumPy views them as little-endian u64).
    let mut hb = INIT_B;
    let mut out = [0u32; 2];
    for (i, w) in out.iter_mut().enumerate() {
        let mut v = pool[i % POOL] ^ hb;
        hb = hb.wrapping_mul(MULT_B);
        v = v.wrapping_mul(hb);
        *w = v ^ (v >> XSHIFT);
    }
    u64::from(out[0]) | (u64::from(out[1]) << 32)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn matches_numpy_on_known_entropy() {
        // From NumPy 2: int(np.random.SeedSequence(e).generate_state(1, np.uint64)[0]).
        for (entropy, want) in KNOWN {
            assert_eq!(seed_sequence_u64(entropy), *want, "entropy {entropy:?}");
        }
    }

    const KNOWN: &[(&[u32], u64)] = &[
        (&[0], 15_793_235_383_387_715_774),
        (&[0, 0], 15_793_235_383_387_715_774),
        (&[7, 3], 5_061_563_556_724_077_661),
        (&[1, 2, 3, 4, 5, 6], 16_991_237_094_181_161_505),
        (&[u32::MAX, 123_456], 9_022_764_565_062_860_334),
    ];
}
