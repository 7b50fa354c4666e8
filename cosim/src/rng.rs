//! The co-simulation's one source of randomness: a seeded ChaCha8 stream.
//!
//! Every noise source (wheel slip, LiDAR range noise and dropouts, camera pixel noise) draws from
//! its own [`NoiseRng`], derived from the scenario seed and a fixed stream id, so that turning one
//! noise source on or off does not shift the numbers another one sees. Same seed => same numbers,
//! on every run.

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

#[cfg(test)]
mod tests {
    use super::*;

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
