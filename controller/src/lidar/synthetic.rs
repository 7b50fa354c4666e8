//! Synthetic scans for tests and benchmarks: analytic ray casting against circles (tubes, tree
//! trunks). Not used by the pipeline; the co-simulation has its own sensor model. Deterministic:
//! "noise" comes from a fixed xorshift sequence.

use super::Scan;
use crate::math::{Point2, Real};
use std::f64::consts::{PI, TAU};

/// A circular obstacle in the world (m).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Circle {
    /// Centre (m).
    pub center: Point2,
    /// Radius (m).
    pub radius_m: Real,
}

/// The six 20 cm plastic tubes of the paper's §5.2 test, placed in front of (and one behind) a
/// robot at the origin heading +x (the paper gives no coordinates; these are chosen so that no
/// tube hides another from the origin and all lie within the default 3 m clustering radius).
pub fn six_tubes() -> Vec<Circle> {
    [
        (1.2, 0.35),
        (1.6, -0.45),
        (2.1, 0.05),
        (2.5, 1.2),
        (2.6, -0.3),
        (-1.5, -0.9),
    ]
    .iter()
    .map(|&(x, y)| Circle {
        center: Point2::new(x, y),
        radius_m: 0.10,
    })
    .collect()
}

/// Two orchard tree rows at y = ±3.25 m (trunks 0.30 m across, every 2.5 m from x = −10 to 10 m):
/// outside the default 3 m clustering radius but inside the sensor's range.
pub fn tree_rows() -> Vec<Circle> {
    let mut v = Vec::new();
    for row in [-3.25, 3.25] {
        for k in -4..=4 {
            v.push(Circle {
                center: Point2::new(2.5 * k as f64, row),
                radius_m: 0.15,
            });
        }
    }
    v
}

/// A small deterministic pseudo-random generator (xorshift64*), for repeatable noise.
#[derive(Debug, Clone)]
pub struct XorShift(u64);

impl XorShift {
    /// A generator from a non-zero seed.
    pub fn new(seed: u64) -> Self {
        XorShift(seed.max(1))
    }
    /// Uniform in [0, 1).
    pub fn next_f64(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        let v = self.0.wrapping_mul(0x2545_F491_4F6C_DD1D);
        (v >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// Distance along the unit ray `origin + t·(cos a, sin a)` to the nearest circle, if any.
pub fn ray_hit(origin: Point2, angle_rad: Real, circles: &[Circle]) -> Option<Real> {
    let (s, c) = angle_rad.sin_cos();
    let mut best: Option<Real> = None;
    for k in circles {
        let (ox, oy) = (origin.x - k.center.x, origin.y - k.center.y);
        let b = ox * c + oy * s;
        let cc = ox * ox + oy * oy - k.radius_m * k.radius_m;
        let disc = b * b - cc;
        if disc < 0.0 {
            continue;
        }
        let t = -b - disc.sqrt();
        if t > 0.0 && best.is_none_or(|x| t < x) {
            best = Some(t);
        }
    }
    best
}

/// A full-turn scan in the rplidar_ros convention (`angle_min = −π`, increment `2π/(N−1)`) taken
/// from a LiDAR at `origin` with yaw `yaw_rad` (world frame) among `circles`. Beams that hit
/// nothing within `range_max_m` read `+inf`. `noise_m` adds uniform noise in ±`noise_m`; each beam
/// becomes a spike (a stray return at 0.3-0.6 of its range) with probability `spike_prob`.
pub fn scan_circles(
    origin: Point2,
    yaw_rad: Real,
    circles: &[Circle],
    beams: usize,
    noise_m: Real,
    spike_prob: Real,
    seed: u64,
) -> Scan {
    let range_max = 30.0_f32;
    let inc = TAU / (beams.max(2) - 1) as f64;
    let mut rng = XorShift::new(seed);
    let ranges = (0..beams)
        .map(|i| {
            let a = -PI + i as f64 * inc;
            match ray_hit(origin, a + yaw_rad, circles) {
                Some(t) if t <= range_max as f64 => {
                    let mut r = t + noise_m * (2.0 * rng.next_f64() - 1.0);
                    if rng.next_f64() < spike_prob {
                        r *= 0.3 + 0.3 * rng.next_f64();
                    }
                    r as f32
                }
                _ => f32::INFINITY,
            }
        })
        .collect();
    Scan {
        stamp_us: 0,
        angle_min_rad: -PI,
        angle_increment_rad: inc,
        range_min_m: 0.15,
        range_max_m: range_max,
        ranges_m: ranges,
        intensities: Vec::new(),
    }
}

/// `n` points shaped like an orchard scan for clustering benchmarks: visible arcs of tubes and
/// trunks scattered over a 12 m × 12 m area, 3 mm noise and 2 % stray points.
pub fn clustered_points(n: usize, seed: u64) -> Vec<Point2> {
    let mut rng = XorShift::new(seed);
    let clusters = (n / 60).max(1);
    let centres: Vec<(f64, f64, f64)> = (0..clusters)
        .map(|_| {
            (
                12.0 * rng.next_f64() - 6.0,
                12.0 * rng.next_f64() - 6.0,
                0.08 + 0.1 * rng.next_f64(),
            )
        })
        .collect();
    (0..n)
        .map(|_| {
            if rng.next_f64() < 0.02 {
                return Point2::new(12.0 * rng.next_f64() - 6.0, 12.0 * rng.next_f64() - 6.0);
            }
            let k = ((rng.next_f64() * clusters as f64) as usize).min(clusters - 1);
            let (cx, cy, r) = centres[k];
            // The half facing the origin.
            let facing = (-cy).atan2(-cx);
            let a = facing + PI * (rng.next_f64() - 0.5);
            let rr = r + 0.003 * (2.0 * rng.next_f64() - 1.0);
            Point2::new(cx + rr * a.cos(), cy + rr * a.sin())
        })
        .collect()
}
