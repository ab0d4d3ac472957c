//! SplitMix64 (G. Steele, D. Lea, C. Flood, "Fast splittable pseudorandom
//! number generators", OOPSLA 2014; S. Vigna's public-domain reference
//! `splitmix64.c`): a 64-bit state advanced by the golden-ratio increment
//! and passed through a bijective mixing function. Small, fast, and good
//! enough for measurement noise (it passes BigCrush); not cryptographic.
//!
//! The simulator's only source of randomness: every noisy run owns one
//! generator keyed by the campaign seed and the run, so the same seed gives
//! the same numbers on any machine and in any thread order.

/// Weyl-sequence increment: 2⁶⁴ / φ, odd.
const GOLDEN_GAMMA: u64 = 0x9e37_79b9_7f4a_7c15;

/// A SplitMix64 generator.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SplitMix64 {
    state: u64,
}

impl SplitMix64 {
    pub fn new(seed: u64) -> Self {
        Self { state: seed }
    }

    pub fn next_u64(&mut self) -> u64 {
        self.state = self.state.wrapping_add(GOLDEN_GAMMA);
        let mut z = self.state;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }

    /// Uniform in [0, 1): the top 53 bits as the mantissa (every value a
    /// multiple of 2⁻⁵³, so the draw is exact).
    pub fn next_f64(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }
}

/// One well-mixed 64-bit key of a seed and a list of words (a run's
/// identity): each word is folded in and mixed by one SplitMix64 step, so
/// keys that differ in any word are unrelated.
pub fn derive_seed(seed: u64, words: &[u64]) -> u64 {
    words.iter().fold(SplitMix64::new(seed).next_u64(), |k, &w| SplitMix64::new(k ^ w).next_u64())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The published reference outputs of splitmix64.c: seed 1234567 (the
    /// first five, as tabulated on Rosetta Code, "Pseudo-random
    /// numbers/Splitmix64") and seed 0 (first output).
    #[test]
    fn sim_splitmix64_matches_the_reference_outputs() {
        let mut r = SplitMix64::new(1234567);
        let got: Vec<u64> = (0..5).map(|_| r.next_u64()).collect();
        assert_eq!(
            got,
            [6457827717110365317, 3203168211198807973, 9817491932198370423, 4593380528125082431, 16408922859458223821]
        );
        assert_eq!(SplitMix64::new(0).next_u64(), 0xe220_a839_7b1d_cdaf);
    }

    #[test]
    fn sim_splitmix64_uniform_draws_lie_in_the_unit_interval_with_mean_one_half() {
        let mut r = SplitMix64::new(42);
        let n = 100_000;
        let mut sum = 0.0;
        for _ in 0..n {
            let u = r.next_f64();
            assert!((0.0..1.0).contains(&u));
            sum += u;
        }
        // σ of the mean: 1/√(12 n) ≈ 9e-4; 5σ bound
        assert!((sum / n as f64 - 0.5).abs() < 5e-3, "{}", sum / n as f64);
    }

    #[test]
    fn sim_derived_seeds_differ_by_every_word() {
        let a = derive_seed(7, &[1, 2]);
        assert_eq!(a, derive_seed(7, &[1, 2]));
        assert_ne!(a, derive_seed(8, &[1, 2]));
        assert_ne!(a, derive_seed(7, &[1, 3]));
        assert_ne!(a, derive_seed(7, &[2, 1]));
    }
}
