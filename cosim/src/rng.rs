//! The co-simulation's one source of randomness: a seeded ChaCha8 stream.
//!
//! Every noise source (wheel slip, LiDAR range noise and dropouts, camera pixel noise) draws from
//! its own [`NoiseRng`], derived from the scenario seed and a fixed stream id, so that turning one
//! noise source on or off does not shift the numbers another one sees. Same seed => same numbers,
//! on every run.
//!
//! The sensor models' per-sample noise uses [`CounterRng`] instead: a keyed hash of a sample
//! counter (SplitMix64's output function over `key + counter·γ`), keyed from the ChaCha8 stream.
//! A counter-based draw costs a few integer operations, needs no sequential state, and gives a
//! sample the same noise whatever the other samples drew (or whether they drew at all), so a
//! model can draw only for the samples that need noise.

use rand_chacha::ChaCha8Rng;
use rand_chacha::rand_core::{RngCore, SeedableRng};

/// Stream ids: one per noise source (fixed, so results do not depend on construction order).
pub mod stream {
    /// Wheel-slip noise of the drive.
    pub const WHEEL_SLIP: u64 = 1;
    /// LiDAR range noise and dropouts.
    pub const LIDAR: u64 = 2;
    /// Camera pixel noise.
    pub const CAMERA: u64 = 3;
}

/// A seeded random stream with the few distributions the sensor models need.
#[derive(Debug, Clone)]
pub struct NoiseRng {
    inner: ChaCha8Rng,
}

impl NoiseRng {
    /// The stream `stream_id` of the scenario seed `seed`.
    pub fn new(seed: u64, stream_id: u64) -> Self {
        let mut inner = ChaCha8Rng::seed_from_u64(seed);
        inner.set_stream(stream_id);
        NoiseRng { inner }
    }

    /// 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.inner.next_u64()
    }

    /// Uniform in [0, 1).
    pub fn uniform(&mut self) -> f64 {
        (self.inner.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }

    /// True with probability `p` (p <= 0: never, p >= 1: always).
    pub fn bernoulli(&mut self, p: f64) -> bool {
        self.uniform() < p
    }

    /// Standard normal N(0, 1) by the Box–Muller transform (one value per call; the second is
    /// discarded so that the stream position depends only on the number of calls).
    pub fn gaussian(&mut self) -> f64 {
        // 1 - u is in (0, 1], so ln never sees 0.
        let u1 = 1.0 - self.uniform();
        let u2 = self.uniform();
        (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
    }
}

/// SplitMix64's golden-ratio increment γ.
const GAMMA: u64 = 0x9E37_79B9_7F4A_7C15;

/// SplitMix64's output function (Stafford's "Mix13"): a bijection of 64-bit words with full
/// avalanche.
fn mix64(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// Counter-based random bits: [`CounterRng::bits`] of a counter depends only on the key and the
/// counter (SplitMix64 indexed by the counter).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct CounterRng {
    key: u64,
}

impl CounterRng {
    /// The counter stream `stream_id` of the scenario seed `seed` (its key is the first word of
    /// the matching ChaCha8 [`NoiseRng`] stream).
    pub fn new(seed: u64, stream_id: u64) -> Self {
        CounterRng {
            key: NoiseRng::new(seed, stream_id).next_u64(),
        }
    }

    /// 64 random bits for `counter`.
    #[inline]
    pub fn bits(&self, counter: u64) -> u64 {
        mix64(self.key.wrapping_add(counter.wrapping_mul(GAMMA)))
    }

    /// Uniform in [0, 1) from the top 53 bits of `bits(counter)`.
    pub fn uniform(&self, counter: u64) -> f64 {
        (self.bits(counter) >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }

    /// Standard normal N(0, 1) for `counter` by the Box–Muller transform on the two 32-bit
    /// halves of `bits(counter)` (|values| up to 6.7).
    pub fn gaussian(&self, counter: u64) -> f64 {
        let b = self.bits(counter);
        // (hi + 1)·2⁻³² is in (0, 1], so ln never sees 0.
        let u1 = ((b >> 32) + 1) as f64 * (1.0 / (1u64 << 32) as f64);
        let u2 = (b & 0xFFFF_FFFF) as f64 * (1.0 / (1u64 << 32) as f64);
        (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn counter_rng_is_keyed_and_has_unit_moments() {
        let a = CounterRng::new(7, stream::LIDAR);
        assert_eq!(a, CounterRng::new(7, stream::LIDAR));
        assert_ne!(a.bits(0), CounterRng::new(8, stream::LIDAR).bits(0));
        assert_ne!(a.bits(0), CounterRng::new(7, stream::CAMERA).bits(0));
        assert_ne!(a.bits(0), a.bits(1));
        let n = 20_000u64;
        let xs: Vec<f64> = (0..n).map(|i| a.gaussian(i)).collect();
        let mean = xs.iter().sum::<f64>() / n as f64;
        let var = xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n as f64;
        assert!(mean.abs() < 0.03, "mean {mean}");
        assert!((var - 1.0).abs() < 0.05, "var {var}");
        // Each bit of consecutive counters is set about half the time.
        for bit in [0, 7, 31, 32, 63] {
            let ones = (0..n).filter(|&i| a.bits(i) >> bit & 1 == 1).count() as f64;
            assert!((ones / n as f64 - 0.5).abs() < 0.02, "bit {bit}: {ones}");
        }
        let u: Vec<f64> = (0..n).map(|i| a.uniform(i)).collect();
        assert!(u.iter().all(|x| (0.0..1.0).contains(x)));
        assert!((u.iter().sum::<f64>() / n as f64 - 0.5).abs() < 0.01);
    }

    #[test]
    fn same_seed_same_stream_same_numbers() {
        let mut a = NoiseRng::new(7, stream::LIDAR);
        let mut b = NoiseRng::new(7, stream::LIDAR);
        for _ in 0..100 {
            assert_eq!(a.next_u64(), b.next_u64());
        }
    }

    #[test]
    fn streams_and_seeds_differ() {
        let a = NoiseRng::new(7, stream::LIDAR).next_u64();
        let b = NoiseRng::new(7, stream::CAMERA).next_u64();
        let c = NoiseRng::new(8, stream::LIDAR).next_u64();
        assert_ne!(a, b);
        assert_ne!(a, c);
    }

    #[test]
    fn gaussian_has_unit_moments() {
        let mut r = NoiseRng::new(1, 9);
        let n = 20_000;
        let xs: Vec<f64> = (0..n).map(|_| r.gaussian()).collect();
        let mean = xs.iter().sum::<f64>() / n as f64;
        let var = xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n as f64;
        assert!(mean.abs() < 0.03, "mean {mean}");
        assert!((var - 1.0).abs() < 0.05, "var {var}");
        let u: Vec<f64> = (0..n).map(|_| r.uniform()).collect();
        assert!(u.iter().all(|x| (0.0..1.0).contains(x)));
    }
}
