//! Deterministic seeding: every random draw of the simulated detector comes from a hash of
//! (config seed, episode, step, instance, purpose), so runs repeat exactly and one instance's
//! draws do not depend on which other instances share the frame.

/// SplitMix64 finaliser: a fast, well-mixed 64-bit hash step.
pub(crate) fn splitmix64(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// Hashes a sequence of words into one seed.
pub(crate) fn hash_words(words: &[u64]) -> u64 {
    let mut h = 0x5EED_F00D_7E1E_C0DE_u64;
    for &w in words {
        h = splitmix64(h ^ splitmix64(w));
    }
    h
}

/// A uniform number in [0, 1) from a hash.
pub(crate) fn unit_from_hash(h: u64) -> f64 {
    (h >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
}

/// Purposes, so that draws for different decisions are independent.
pub(crate) mod purpose {
    pub const FRAME: u64 = 1;
    pub const INSTANCE_FRAME: u64 = 2;
    pub const STICKY_CONFUSION: u64 = 3;
    pub const BOUNDARY: u64 = 4;
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hashes_differ_and_units_in_range() {
        let a = hash_words(&[1, 2, 3]);
        let b = hash_words(&[1, 2, 4]);
        let c = hash_words(&[2, 1, 3]);
        assert_ne!(a, b);
        assert_ne!(a, c);
        let mut sum = 0.0;
        for i in 0..10_000u64 {
            let u = unit_from_hash(hash_words(&[7, i]));
            assert!((0.0..1.0).contains(&u));
            sum += u;
        }
        assert!((sum / 10_000.0 - 0.5).abs() < 0.02);
    }
}
