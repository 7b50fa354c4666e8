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
#[inline(always)]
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
    /// halves of `bits(counter)` (|values| up to 6.7): `√(−2 ln u₁) · cos(2π u₂)`.
    ///
    /// `ln` and `cos` are [`ln_unit`] and [`cos_turn`], not libm's: the draws then do not depend
    /// on the platform's libm, and cost less than half as much. Both agree with libm to within
    /// a few 1e-16 (tests), far below the 1 mm the LiDAR model rounds ranges to.
    pub fn gaussian(&self, counter: u64) -> f64 {
        gaussian_of(self.key, counter)
    }

    /// `out[k] = self.gaussian(counters[k])` for every k (the shorter length of the two), the
    /// same values; the loop vectorises, and an AVX2 build of it is picked at run time.
    pub fn gaussians(&self, counters: &[u64], out: &mut [f64]) {
        gaussians_into(self.key, counters, out);
    }
}

/// [`CounterRng::gaussians`]' loop: one portable body, built for the baseline and for AVX2.
#[multiversion::multiversion(targets("x86_64+avx2"))]
fn gaussians_into(key: u64, counters: &[u64], out: &mut [f64]) {
    gaussians_portable(key, counters, out);
}

#[inline(always)]
fn gaussians_portable(key: u64, counters: &[u64], out: &mut [f64]) {
    for (o, &c) in out.iter_mut().zip(counters) {
        *o = gaussian_of(key, c);
    }
}

/// [`CounterRng::gaussian`] for the stream keyed `key`. Integers become floats through the
/// exponent bits (exact below 2⁵²), which vector units do without the 64-bit conversions x86
/// lacks.
#[inline(always)]
fn gaussian_of(key: u64, counter: u64) -> f64 {
    let b = mix64(key.wrapping_add(counter.wrapping_mul(GAMMA)));
    let u1 = small_u64_to_f64((b >> 32) + 1) * (1.0 / (1u64 << 32) as f64);
    (-2.0 * ln_unit(u1)).sqrt() * cos_turn(b as u32)
}

/// `v as f64` for `v < 2⁵²`, exactly: `v` in the mantissa of 2⁵², minus 2⁵².
#[inline(always)]
fn small_u64_to_f64(v: u64) -> f64 {
    const TWO_52: u64 = 0x4330_0000_0000_0000;
    f64::from_bits(TWO_52 | v) - f64::from_bits(TWO_52)
}

/// ln 2 in two parts: the high part has trailing zero bits, so `e · LN2_HI` is exact for the
/// binary exponents `e` of [`ln_unit`].
const LN2_HI: f64 = f64::from_bits(0x3fe6_2e42_fee0_0000);
const LN2_LO: f64 = f64::from_bits(0x3dea_39ef_3579_3c76);

/// 1/(2j + 1) for j = 0..=10: atanh(s)/s in z = s².
const ATANH_SERIES: [f64; 11] = {
    let mut c = [0.0; 11];
    let mut j = 0;
    while j < 11 {
        c[j] = 1.0 / (2 * j + 1) as f64;
        j += 1;
    }
    c
};

/// Natural logarithm of `u` in (0, 1] (a uniform draw), without libm.
///
/// `u = x · 2^e` with `x` in [√½, √2), so `ln u = e · ln 2 + ln x` (ln 2 in two parts, so the
/// product is exact), and `ln x = 2 atanh s = 2(s + s³/3 + … + s²¹/21)` with `s = (x − 1)/(x + 1)`,
/// |s| ≤ 0.1716: the first omitted term is below 1e-18 of the sum. Near u = 1 (e = 0) the result
/// keeps its relative precision. Values outside (0, 1] give a NaN-free but meaningless result.
#[inline(always)]
pub fn ln_unit(u: f64) -> f64 {
    let bits = u.to_bits();
    let e = ((bits >> 52) & 0x7ff) as i64 - 1023;
    let x = f64::from_bits((bits & 0x000f_ffff_ffff_ffff) | 0x3ff0_0000_0000_0000);
    // x > √2: halve it (exactly) and count one more in the exponent. Without a branch: the draws
    // land on either side at random, and a mispredicted branch costs more than the multiply.
    let big = (x > std::f64::consts::SQRT_2) as u64;
    let x = x * f64::from_bits(0x3ff0_0000_0000_0000 - (big << 52));
    let e = e + big as i64;
    let s = (x - 1.0) / (x + 1.0);
    let p = estrin(&ATANH_SERIES, s * s);
    // e in [−1075, 1024]: as a float through the exponent bits (exact), like the draws.
    let e = small_u64_to_f64((e + (1 << 20)) as u64) - (1 << 20) as f64;
    e * LN2_HI + (2.0 * s * p + e * LN2_LO)
}

/// Taylor coefficients of sin θ / θ in z = θ²: (−1)^j / (2j + 1)!.
const SIN_TAYLOR: [f64; 8] = taylor(1);
/// Taylor coefficients of cos θ in z = θ²: (−1)^j / (2j)!.
const COS_TAYLOR: [f64; 9] = taylor(0);

/// (−1)^j / (2j + first)! for j = 0, 1, … (factorials up to 18! are exact in f64).
const fn taylor<const N: usize>(first: u64) -> [f64; N] {
    let mut c = [0.0; N];
    let mut fact = 1.0f64;
    let mut k = 1;
    while k <= first {
        fact *= k as f64;
        k += 1;
    }
    let mut j = 0;
    while j < N {
        c[j] = if j % 2 == 0 { 1.0 / fact } else { -1.0 / fact };
        let m = (2 * j) as u64 + first;
        fact *= ((m + 1) * (m + 2)) as f64;
        j += 1;
    }
    c
}

/// c[0] + c[1]·z + c[2]·z² + …, by Estrin's scheme: neighbours paired with z, the pairs with
/// z², and so on. Its dependency chain is log₂ N multiply-adds long instead of Horner's N, which
/// is what the noise draws wait on (they are a sixth of a LiDAR-only step's time with Horner).
#[inline(always)]
fn estrin<const N: usize>(c: &[f64; N], z: f64) -> f64 {
    let mut v = *c;
    let (mut len, mut zp) = (N, z);
    while len > 1 {
        let half = len.div_ceil(2);
        for k in 0..half {
            v[k] = if 2 * k + 1 < len {
                v[2 * k] + v[2 * k + 1] * zp
            } else {
                v[2 * k]
            };
        }
        len = half;
        zp *= zp;
    }
    v[0]
}

/// cos(2π · k/2³²), without libm.
///
/// The turn is split into octants in integers (exact), leaving an angle θ in [0, π/4] for
/// Taylor series of sin (to θ¹⁵) and cos (to θ¹⁶), whose first omitted terms are below 5e-17;
/// the octant picks one of them and its sign.
#[inline(always)]
pub fn cos_turn(k: u32) -> f64 {
    let octant = k >> 29;
    let r = k & ((1 << 29) - 1);
    // Odd octants measure θ from their far end: t = 2²⁹ − r (as −r + 2²⁹ in wrapping
    // arithmetic). Branch-free here and below: the octant is random.
    let odd = octant & 1;
    let m = 0u32.wrapping_sub(odd);
    let t = (r ^ m).wrapping_add(odd).wrapping_add(m & (1 << 29));
    let theta = small_u64_to_f64(t as u64) * (std::f64::consts::PI / (1u64 << 31) as f64);
    let z = theta * theta;
    let sin_t = theta * estrin(&SIN_TAYLOR, z);
    let cos_t = estrin(&COS_TAYLOR, z);
    // Octants 0, 3, 4, 7 take cos θ; 1, 2, 5, 6 take sin θ; 2..=5 are negative.
    let take_sin = 0u64.wrapping_sub((((octant + 1) >> 1) & 1) as u64);
    let v = (sin_t.to_bits() & take_sin) | (cos_t.to_bits() & !take_sin);
    let negative = ((octant.wrapping_sub(2)) < 4) as u64;
    f64::from_bits(v ^ (negative << 63))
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

    /// Our logarithm against libm's over the whole range of draws: within 4 ulp of the
    /// result (and of 1e-300 absolute, for u = 1).
    /// The batch equals one draw at a time, in the build picked at run time and in the
    /// baseline build.
    #[test]
    fn gaussians_equal_single_draws() {
        let a = CounterRng::new(11, stream::LIDAR);
        let counters: Vec<u64> = (0..5000u64)
            .map(|i| i.wrapping_mul(0x9E37_79B9) | 1)
            .collect();
        let want: Vec<u64> = counters.iter().map(|&c| a.gaussian(c).to_bits()).collect();
        let mut got = vec![0.0; counters.len()];
        a.gaussians(&counters, &mut got);
        assert_eq!(got.iter().map(|g| g.to_bits()).collect::<Vec<_>>(), want);
        let mut base = vec![0.0; counters.len()];
        gaussians_portable(a.key, &counters, &mut base);
        assert_eq!(base.iter().map(|g| g.to_bits()).collect::<Vec<_>>(), want);
        // Against the plain float conversions.
        for &c in counters.iter().take(500) {
            let b = a.bits(c);
            let u1 = ((b >> 32) + 1) as f64 * (1.0 / (1u64 << 32) as f64);
            let plain = (-2.0 * ln_unit(u1)).sqrt() * cos_turn(b as u32);
            assert_eq!(a.gaussian(c).to_bits(), plain.to_bits());
        }
    }

    #[test]
    fn ln2_parts_split_ln2() {
        assert_eq!(LN2_HI + LN2_LO, std::f64::consts::LN_2);
        assert!(LN2_HI.to_bits().trailing_zeros() >= 20);
    }

    #[test]
    fn ln_unit_agrees_with_libm() {
        let mut us = vec![1.0, 0.5, 2f64.powi(-32), std::f64::consts::FRAC_1_SQRT_2];
        us.extend([
            1.0f64.next_down(),
            std::f64::consts::FRAC_1_SQRT_2.next_up(),
        ]);
        let a = CounterRng::new(5, stream::LIDAR);
        for i in 0..200_000u64 {
            let b = a.bits(i);
            us.push(((b >> 32) + 1) as f64 / (1u64 << 32) as f64);
            // Near 1, where ln is small.
            us.push(1.0 - (b >> 40) as f64 * 2f64.powi(-52));
        }
        for u in us {
            let (ours, libm) = (ln_unit(u), u.ln());
            let tol = 4.0 * f64::EPSILON * libm.abs() + 1e-300;
            assert!((ours - libm).abs() <= tol, "ln({u}): {ours} vs {libm}");
        }
    }

    /// Our cos(2πk/2³²) against libm's `cos(2π · k/2³²)`, whose argument is rounded: within
    /// 1e-15 everywhere (both sides of every octant boundary, and a spread of k).
    #[test]
    fn cos_turn_agrees_with_libm() {
        let mut ks: Vec<u32> = (0..8u32)
            .flat_map(|o| {
                let b = o << 29;
                [b, b.wrapping_sub(1), b + 1, b + (1 << 28)]
            })
            .collect();
        ks.extend([u32::MAX, 1, 2]);
        ks.extend((0..1_000_000u32).map(|i| i.wrapping_mul(0x9E37_79B9)));
        for k in ks {
            let libm = (std::f64::consts::TAU * (k as f64 / (1u64 << 32) as f64)).cos();
            let ours = cos_turn(k);
            assert!(
                (ours - libm).abs() <= 1e-15,
                "cos_turn({k}): {ours} vs {libm}"
            );
        }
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
