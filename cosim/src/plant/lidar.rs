//! RPLIDAR S2 model: parry2d ray casts against the world's obstacles, producing the
//! `sensor_msgs/LaserScan`-style [`Scan`] the controller takes, exactly as rplidar_ros fills it.
//!
//! The S2 (paper §5.1: 30 m radius, 32 k samples/s) at 10 Hz gives 3200 samples per turn. Its raw
//! angle increases **clockwise** seen from above; rplidar_ros publishes θ = π − θ_raw and reverses
//! the array (`ranges[N−1−i] = node[i]`), so the published scan is counter-clockwise and the
//! sensor's own 0° points along −x of the `laser` frame. We model the raw clockwise sweep and
//! convert with [`raw_to_ros`], once.
//!
//! Departures from the real device, on purpose: the whole turn is taken at one instant (no motion
//! skew over the 0.1 s sweep); beams are exactly 2π/N apart and the published increment is 2π/N
//! (rplidar_ros with angle compensation writes 2π/(N−1) over −π..π, a 0.03 % stretch); noise is
//! Gaussian on the range, quantised to the dense capsule's 1 mm, and a dropout is a no-return
//! (+∞). Valid returns carry intensity 47 (the dense capsule's quality after rplidar_ros's `>> 2`),
//! invalid ones 0.

use super::robot::Pose2;
use super::world::World;
use crate::rng::{CounterRng, stream};
use agrinav_controller::lidar::Scan;
use serde::{Deserialize, Serialize};
use std::f64::consts::{PI, TAU};

/// Intensity rplidar_ros publishes for a valid DenseBoost sample.
pub const VALID_INTENSITY: f32 = 47.0;

/// LiDAR settings (a scenario's `[lidar]` table). Defaults: the RPLIDAR S2 in DenseBoost.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct LidarParams {
    /// False: no LiDAR on the robot (the controller gets no scans).
    pub enabled: bool,
    /// Turns per second (Hz).
    pub rate_hz: f64,
    /// Samples per turn.
    pub beams_per_turn: u32,
    /// Shortest measurable range (m).
    pub range_min_m: f64,
    /// Longest measurable range (m).
    pub range_max_m: f64,
    /// Standard deviation of the range noise (m).
    pub range_sigma_m: f64,
    /// Probability that a sample returns nothing.
    pub dropout_prob: f64,
    /// Mount position on the robot, forward of the axle centre (m).
    pub mount_x_m: f64,
    /// Mount position on the robot, to the left of the axle centre (m).
    pub mount_y_m: f64,
    /// Yaw of the ROS `laser` frame relative to the robot (rad).
    pub mount_yaw_rad: f64,
}

impl Default for LidarParams {
    fn default() -> Self {
        LidarParams {
            enabled: true,
            rate_hz: 10.0,
            beams_per_turn: 3200,
            range_min_m: 0.05,
            range_max_m: 30.0,
            range_sigma_m: 0.01,
            dropout_prob: 0.002,
            mount_x_m: 0.10,
            mount_y_m: 0.0,
            mount_yaw_rad: 0.0,
        }
    }
}

/// Why LiDAR settings are unusable.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("lidar.{field}: {reason}")]
pub struct LidarParamsError {
    /// Field below `lidar.`.
    pub field: &'static str,
    /// What is wrong.
    pub reason: String,
}

impl LidarParams {
    /// Checks every field's range.
    pub fn validate(&self) -> Result<(), LidarParamsError> {
        let err = |field, reason: String| Err(LidarParamsError { field, reason });
        if !(self.rate_hz.is_finite() && self.rate_hz > 0.0 && self.rate_hz <= 100.0) {
            return err(
                "rate_hz",
                format!("must be in (0, 100], got {}", self.rate_hz),
            );
        }
        if !(8..=100_000).contains(&self.beams_per_turn) {
            return err(
                "beams_per_turn",
                format!("must be in [8, 100000], got {}", self.beams_per_turn),
            );
        }
        if !(self.range_min_m.is_finite() && self.range_min_m >= 0.0) {
            return err(
                "range_min_m",
                format!("must be finite and >= 0, got {}", self.range_min_m),
            );
        }
        if !(self.range_max_m.is_finite() && self.range_max_m > self.range_min_m) {
            return err(
                "range_max_m",
                format!("must be finite and > range_min_m, got {}", self.range_max_m),
            );
        }
        if !(self.range_sigma_m.is_finite() && self.range_sigma_m >= 0.0) {
            return err(
                "range_sigma_m",
                format!("must be finite and >= 0, got {}", self.range_sigma_m),
            );
        }
        if !(self.dropout_prob.is_finite() && (0.0..=1.0).contains(&self.dropout_prob)) {
            return err(
                "dropout_prob",
                format!("must be in [0, 1], got {}", self.dropout_prob),
            );
        }
        for (field, v) in [
            ("mount_x_m", self.mount_x_m),
            ("mount_y_m", self.mount_y_m),
            ("mount_yaw_rad", self.mount_yaw_rad),
        ] {
            if !v.is_finite() {
                return err(field, format!("must be finite, got {v}"));
            }
        }
        Ok(())
    }
}

/// The rplidar_ros conversion of one raw clockwise turn into a counter-clockwise scan:
/// `ranges[N−1−i] = raw[i]`, θ = π − θ_raw, so `angle_min = π − θ_raw[N−1]`. Raw sample `i` lies
/// at θ_raw = i·2π/N; a raw distance of 0 (no return) becomes +∞. Writes into `scan`, reusing its
/// buffers.
pub fn raw_to_ros(
    raw_m: &[f32],
    stamp_us: i64,
    range_min_m: f32,
    range_max_m: f32,
    scan: &mut Scan,
) {
    ros_header(raw_m.len(), stamp_us, range_min_m, range_max_m, scan);
    scan.ranges_m.clear();
    scan.intensities.clear();
    for &r in raw_m.iter().rev() {
        let valid = r > 0.0 && r.is_finite();
        scan.ranges_m.push(if valid { r } else { f32::INFINITY });
        scan.intensities
            .push(if valid { VALID_INTENSITY } else { 0.0 });
    }
}

/// The scalar fields of [`raw_to_ros`]'s scan for `n` raw samples.
fn ros_header(n: usize, stamp_us: i64, range_min_m: f32, range_max_m: f32, scan: &mut Scan) {
    let inc = TAU / n as f64;
    scan.stamp_us = stamp_us;
    scan.angle_increment_rad = inc;
    scan.angle_min_rad = PI - (n as f64 - 1.0) * inc;
    scan.range_min_m = range_min_m;
    scan.range_max_m = range_max_m;
}

/// `x.round()` (half away from zero) for `x ≥ 0`, in integers below 2⁵²: the x86-64 baseline has
/// no rounding instruction, so `f64::round` is a library call. Exact: `x − ⌊x⌋` is representable.
#[inline]
fn round_non_negative(x: f64) -> f64 {
    if x < 4_503_599_627_370_496.0 {
        // Through i64: x86-64 converts signed integers in one instruction, unsigned in many.
        let t = x as i64 as f64;
        // Branch-free: the fraction is ≥ ½ at random, and a mispredict costs more than an add.
        t + ((x - t >= 0.5) as u8 as f64)
    } else {
        x.round()
    }
}

/// The LiDAR sensor: settings, a noise stream and reusable buffers.
///
/// Cheap by construction: each obstacle is cast against only the beams whose angle interval
/// meets its bounding circle, beam directions come from a table made once, and noise is a
/// counter-based draw keyed by (turn, sample), taken only for samples that hit something (a
/// sample that hits nothing is a no-return whatever its noise).
#[derive(Debug, Clone)]
pub struct Lidar {
    params: LidarParams,
    rng: CounterRng,
    /// Turns taken so far (the noise counter's high part).
    turn: u64,
    /// (cos, sin) of π − θ_raw for each raw sample: its direction relative to the heading.
    dirs: Vec<[f64; 2]>,
    /// Noise-free distance per raw (clockwise) sample; +∞ = nothing within range.
    truth_m: Vec<f64>,
    /// Raw sample as the device reports it (m; 0 = no return).
    raw_m: Vec<f32>,
    /// Raw samples that hit something this turn (each once, in no particular order): only they
    /// draw noise and can be returns.
    hits: Vec<u32>,
    /// Range-noise counter and draw of each hit.
    counters: Vec<u64>,
    noise: Vec<f64>,
}

impl Lidar {
    /// A LiDAR with `params`; `seed` feeds its noise stream.
    pub fn new(params: LidarParams, seed: u64) -> Result<Self, LidarParamsError> {
        params.validate()?;
        let n = params.beams_per_turn as usize;
        Ok(Lidar {
            params,
            rng: CounterRng::new(seed, stream::LIDAR),
            turn: 0,
            dirs: (0..n)
                .map(|i| {
                    let (s, c) = (PI - i as f64 * TAU / n as f64).sin_cos();
                    [c, s]
                })
                .collect(),
            truth_m: vec![f64::INFINITY; n],
            raw_m: vec![0.0; n],
            hits: Vec::with_capacity(n),
            counters: Vec::new(),
            noise: Vec::new(),
        })
    }

    /// Settings.
    pub fn params(&self) -> &LidarParams {
        &self.params
    }

    /// World pose of the `laser` frame for a robot at `robot`.
    pub fn sensor_pose(&self, robot: Pose2) -> Pose2 {
        let (s, c) = robot.heading_rad.sin_cos();
        let p = &self.params;
        Pose2 {
            x_m: robot.x_m + c * p.mount_x_m - s * p.mount_y_m,
            y_m: robot.y_m + s * p.mount_x_m + c * p.mount_y_m,
            heading_rad: robot.heading_rad + p.mount_yaw_rad,
        }
    }

    /// Noise-free distances of the last turn, raw clockwise order (m; +∞ = no hit in range).
    pub fn truth_m(&self) -> &[f64] {
        &self.truth_m
    }

    /// What the device reports for a sample whose true distance is `t` (finite): 0 for a
    /// dropout or a noisy range outside the limits, else the range with Gaussian noise, in whole
    /// millimetres. `c` is the sample's (even) noise counter.
    /// `noise` is `gaussian(c | 1)` (drawn in a batch beforehand; unused when σ = 0).
    fn measure(&self, t: f64, c: u64, drop_below: u64, noise: f64) -> f32 {
        let p = &self.params;
        if p.dropout_prob >= 1.0 || self.rng.bits(c) < drop_below {
            return 0.0;
        }
        let measured = if p.range_sigma_m > 0.0 {
            t + noise * p.range_sigma_m
        } else {
            t
        };
        if measured >= p.range_min_m && measured <= p.range_max_m {
            // Dense capsules carry whole millimetres.
            (round_non_negative(measured * 1000.0) / 1000.0) as f32
        } else {
            0.0
        }
    }

    /// Takes one turn from a robot at `robot` in `world` and writes the published scan into
    /// `scan` (buffers reused).
    pub fn scan(&mut self, world: &World, robot: Pose2, stamp_us: i64, scan: &mut Scan) {
        let n = self.params.beams_per_turn as usize;
        let inc = TAU / n as f64;
        let sensor = self.sensor_pose(robot);
        let origin = [sensor.x_m, sensor.y_m];
        let max_m = self.params.range_max_m;
        let (hs, hc) = sensor.heading_rad.sin_cos();
        // Only the last turn's hits hold anything other than +∞ and 0.
        for &i in &self.hits {
            self.truth_m[i as usize] = f64::INFINITY;
            self.raw_m[i as usize] = 0.0;
        }
        self.hits.clear();
        for o in &world.obstacles {
            let (dx, dy) = (o.center[0] - origin[0], o.center[1] - origin[1]);
            let d = dx.hypot(dy);
            if d - o.bounding_radius_m > max_m {
                continue;
            }
            // Raw samples whose ray can meet the bounding circle: raw angle θ_raw with
            // world direction = heading + π − θ_raw.
            let (first, count) = if d <= o.bounding_radius_m {
                (0usize, n)
            } else {
                let bearing = dy.atan2(dx);
                let half = (o.bounding_radius_m / d).asin();
                let raw_center = (sensor.heading_rad + PI - bearing).rem_euclid(TAU);
                let lo = ((raw_center - half) / inc).floor() as i64;
                let hi = ((raw_center + half) / inc).ceil() as i64;
                (
                    lo.rem_euclid(n as i64) as usize,
                    ((hi - lo + 1) as usize).min(n),
                )
            };
            // The samples first, first + 1, ... wrapping at n (no `%`: a division per sample
            // costs more than the rest of the loop's bookkeeping).
            let mut i = first;
            for _ in 0..count {
                if i == n {
                    i = 0;
                }
                let [dc, ds] = self.dirs[i];
                let dir = [hc * dc - hs * ds, hs * dc + hc * ds];
                if let Some(t) = o.cast_ray(origin, dir, max_m)
                    && t < self.truth_m[i]
                {
                    if self.truth_m[i] == f64::INFINITY {
                        self.hits.push(i as u32);
                    }
                    self.truth_m[i] = t;
                }
                i += 1;
            }
        }
        let p = &self.params;
        // Noise counters: two per sample (dropout, range), 2^18 samples per turn. A sample that
        // hit nothing is a no-return whatever its noise, so only hits draw.
        let base = self.turn << 19;
        self.turn += 1;
        let drop_below = (p.dropout_prob * 2f64.powi(64)).min(u64::MAX as f64) as u64;
        // The hits' range noise in one batch (a vectorised loop); a sample's draw depends only
        // on its counter, so drawing for the few that then drop out changes nothing.
        self.noise.clear();
        self.noise.resize(self.hits.len(), 0.0);
        if p.range_sigma_m > 0.0 {
            self.counters.clear();
            self.counters
                .extend(self.hits.iter().map(|&i| base | (i as u64) << 1 | 1));
            self.rng.gaussians(&self.counters, &mut self.noise);
        }
        for (k, &i) in self.hits.iter().enumerate() {
            let i = i as usize;
            self.raw_m[i] = self.measure(
                self.truth_m[i],
                base | (i as u64) << 1,
                drop_below,
                self.noise[k],
            );
        }
        // raw_to_ros, visiting only the hits: every other sample is a no-return.
        ros_header(
            n,
            stamp_us,
            p.range_min_m as f32,
            p.range_max_m as f32,
            scan,
        );
        scan.ranges_m.clear();
        scan.ranges_m.resize(n, f32::INFINITY);
        scan.intensities.clear();
        scan.intensities.resize(n, 0.0);
        for &i in &self.hits {
            let r = self.raw_m[i as usize];
            if r > 0.0 && r.is_finite() {
                scan.ranges_m[n - 1 - i as usize] = r;
                scan.intensities[n - 1 - i as usize] = VALID_INTENSITY;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::super::track::Track;
    use super::super::world::{Ground, Obstacle, ObstacleKind};
    use super::*;

    fn world(obstacles: Vec<Obstacle>) -> World {
        World {
            track: Track::from_points(&[[0.0, 0.0], [5.0, 0.0]], 0.35, [0, 0, 255]).unwrap(),
            obstacles,
            shadows: vec![],
            ground: Ground::default(),
        }
    }

    fn quiet() -> LidarParams {
        LidarParams {
            range_sigma_m: 0.0,
            dropout_prob: 0.0,
            mount_x_m: 0.0,
            ..LidarParams::default()
        }
    }

    /// Same bits as `f64::round` on every non-negative value: halves, near-halves, huge values,
    /// zero, ∞.
    #[test]
    fn round_non_negative_is_round() {
        let mut xs = vec![
            0.0,
            0.5,
            1.5,
            2.5,
            0.49999999999999994,
            4503599627370495.5,
            4503599627370496.0,
            1e300,
            f64::INFINITY,
        ];
        for k in 0..200_000u64 {
            let x = k as f64 * 0.25;
            xs.extend([
                x,
                x.next_up(),
                x.next_down().max(0.0),
                k as f64 * 1000.0 * 0.0137 + 50.0,
            ]);
        }
        for x in xs {
            assert_eq!(round_non_negative(x).to_bits(), x.round().to_bits(), "{x}");
        }
    }

    #[test]
    fn raw_to_ros_reverses_and_maps_angles() {
        let raw = [1.0f32, 2.0, 0.0, 4.0];
        let mut s = Scan::default();
        raw_to_ros(&raw, 5, 0.05, 30.0, &mut s);
        assert_eq!(s.ranges_m, vec![4.0, f32::INFINITY, 2.0, 1.0]);
        assert_eq!(s.intensities, vec![47.0, 0.0, 47.0, 47.0]);
        // Beam j of the published scan is raw sample N-1-j: θ_ros = π − θ_raw.
        for j in 0..4 {
            let theta_ros = s.angle_min_rad + j as f64 * s.angle_increment_rad;
            let theta_raw = (3 - j) as f64 * TAU / 4.0;
            assert!((theta_ros - (PI - theta_raw)).abs() < 1e-12);
        }
        assert_eq!(s.stamp_us, 5);
    }

    /// A tube straight ahead shows up at θ = 0 of the published scan, one to the left at +π/2:
    /// the conversion gives REP-103 (x forward, y left, CCW) angles.
    #[test]
    fn obstacles_appear_at_their_rep103_bearing() {
        let w = world(vec![
            Obstacle::cylinder(ObstacleKind::Obstacle, [2.0, 0.0], 0.2).unwrap(),
            Obstacle::cylinder(ObstacleKind::Obstacle, [0.0, 1.0], 0.2).unwrap(),
        ]);
        let mut l = Lidar::new(quiet(), 0).unwrap();
        let mut s = Scan::default();
        l.scan(&w, Pose2::default(), 0, &mut s);
        assert_eq!(s.ranges_m.len(), 3200);
        let at = |theta: f64| {
            let j = ((theta - s.angle_min_rad) / s.angle_increment_rad).round() as usize;
            s.ranges_m[j]
        };
        assert!((at(0.0) - 1.9).abs() < 1.5e-3, "{}", at(0.0));
        assert!((at(PI / 2.0) - 0.9).abs() < 1.5e-3, "{}", at(PI / 2.0));
        assert_eq!(at(-PI / 2.0), f32::INFINITY);
        // Number of beams on the tube ahead ≈ angular width / increment.
        let hits = s
            .ranges_m
            .iter()
            .filter(|r| (r.abs() - 1.95).abs() < 0.1)
            .count();
        let expect = 2.0 * (0.1f64 / 2.0).asin() / (TAU / 3200.0);
        assert!((hits as f64 - expect).abs() <= 2.0, "{hits} vs {expect}");
    }

    #[test]
    fn robot_heading_and_mount_rotate_the_scan() {
        let w = world(vec![
            Obstacle::cylinder(ObstacleKind::Obstacle, [0.0, 2.0], 0.2).unwrap(),
        ]);
        let mut l = Lidar::new(
            LidarParams {
                mount_x_m: 0.5,
                ..quiet()
            },
            0,
        )
        .unwrap();
        let mut s = Scan::default();
        // Heading +y: the tube is dead ahead, 2 − 0.5 − 0.1 away.
        let pose = Pose2 {
            heading_rad: PI / 2.0,
            ..Pose2::default()
        };
        l.scan(&w, pose, 0, &mut s);
        let j = ((0.0 - s.angle_min_rad) / s.angle_increment_rad).round() as usize;
        assert!((s.ranges_m[j] - 1.4).abs() < 1.5e-3, "{}", s.ranges_m[j]);
    }

    #[test]
    fn noise_and_dropouts_are_seeded() {
        let w = world(vec![
            Obstacle::polygon(
                ObstacleKind::Block,
                &[[-5.0, -5.0], [5.0, -5.0], [5.0, -4.0], [-5.0, -4.0]],
            )
            .unwrap(),
        ]);
        let p = LidarParams {
            range_sigma_m: 0.02,
            dropout_prob: 0.1,
            ..LidarParams::default()
        };
        let take = |seed| {
            let mut l = Lidar::new(p.clone(), seed).unwrap();
            let mut s = Scan::default();
            l.scan(&w, Pose2::default(), 0, &mut s);
            s
        };
        let (a, b, c) = (take(1), take(1), take(2));
        assert_eq!(a, b);
        assert_ne!(a, c);
        // The wall below subtends 2·atan(5/4); ~10 % of its samples drop out.
        let hits = a.ranges_m.iter().filter(|r| r.is_finite()).count() as f64;
        let expect = 3200.0 * 2.0 * (5.0f64 / 4.0).atan() / TAU * 0.9;
        assert!((hits - expect).abs() < 60.0, "{hits} vs {expect}");
        // Noise: spread of (measured − truth) ≈ σ.
        let mut l = Lidar::new(p.clone(), 9).unwrap();
        let mut s = Scan::default();
        l.scan(&w, Pose2::default(), 0, &mut s);
        let n = s.ranges_m.len();
        let errs: Vec<f64> = (0..n)
            .filter(|&j| s.ranges_m[j].is_finite())
            .map(|j| s.ranges_m[j] as f64 - l.truth_m()[n - 1 - j])
            .collect();
        let rms = (errs.iter().map(|e| e * e).sum::<f64>() / errs.len() as f64).sqrt();
        assert!((rms - 0.02).abs() < 0.003, "{rms}");
    }

    /// Noise is drawn per (turn, sample): an extra obstacle changes only the samples it hits,
    /// and the next turn draws new noise.
    #[test]
    fn a_samples_noise_does_not_depend_on_other_samples() {
        let wall = Obstacle::polygon(
            ObstacleKind::Block,
            &[[-5.0, -5.0], [5.0, -5.0], [5.0, -4.0], [-5.0, -4.0]],
        )
        .unwrap();
        let tube = Obstacle::cylinder(ObstacleKind::Obstacle, [2.0, 0.0], 0.2).unwrap();
        let p = LidarParams {
            range_sigma_m: 0.02,
            dropout_prob: 0.1,
            ..LidarParams::default()
        };
        let take = |w: &World, turns: usize| {
            let mut l = Lidar::new(p.clone(), 3).unwrap();
            let mut s = Scan::default();
            for k in 0..turns {
                l.scan(w, Pose2::default(), k as i64, &mut s);
            }
            s
        };
        let (a, b) = (
            take(&world(vec![wall.clone()]), 1),
            take(&world(vec![wall.clone(), tube]), 1),
        );
        let mut same = 0;
        for (ra, rb) in a.ranges_m.iter().zip(&b.ranges_m) {
            if rb.is_finite() && (rb - 1.9).abs() < 0.2 {
                continue; // a sample on the tube
            }
            assert_eq!(ra.to_bits(), rb.to_bits());
            same += ra.is_finite() as usize;
        }
        assert!(same > 500, "{same}");
        assert_ne!(a.ranges_m, take(&world(vec![wall]), 2).ranges_m);
    }

    #[test]
    fn out_of_range_is_no_return() {
        let w = world(vec![
            Obstacle::cylinder(ObstacleKind::Obstacle, [40.0, 0.0], 1.0).unwrap(),
            Obstacle::cylinder(ObstacleKind::Obstacle, [-0.06, 0.0], 0.1).unwrap(),
        ]);
        let mut l = Lidar::new(quiet(), 0).unwrap();
        let mut s = Scan::default();
        l.scan(&w, Pose2::default(), 0, &mut s);
        // Tube at 40 m: beyond 30 m. Tube 1 cm behind the sensor: closer than 0.05 m.
        assert!(s.ranges_m.iter().all(|r| !r.is_finite()));
        assert!(
            Lidar::new(
                LidarParams {
                    beams_per_turn: 2,
                    ..quiet()
                },
                0
            )
            .is_err()
        );
    }

    /// The oracle: every beam cast against every obstacle (no broad phase), every sample drawing
    /// its noise, then [`raw_to_ros`] over the whole raw turn; what `scan` did before its
    /// shortcuts.
    fn scan_brute_force(l: &mut Lidar, world: &World, robot: Pose2, stamp_us: i64) -> Scan {
        let n = l.params.beams_per_turn as usize;
        let sensor = l.sensor_pose(robot);
        let origin = [sensor.x_m, sensor.y_m];
        let (hs, hc) = sensor.heading_rad.sin_cos();
        let p = l.params.clone();
        let base = l.turn << 19;
        l.turn += 1;
        let drop_below = (p.dropout_prob * 2f64.powi(64)).min(u64::MAX as f64) as u64;
        let mut raw = vec![0.0f32; n];
        for (i, raw) in raw.iter_mut().enumerate() {
            let [dc, ds] = l.dirs[i];
            let dir = [hc * dc - hs * ds, hs * dc + hc * ds];
            let t = world
                .obstacles
                .iter()
                .filter_map(|o| o.cast_ray(origin, dir, p.range_max_m))
                .fold(f64::INFINITY, f64::min);
            if !t.is_finite() {
                continue;
            }
            let c = base | (i as u64) << 1;
            *raw = l.measure(t, c, drop_below, l.rng.gaussian(c | 1));
        }
        let mut s = Scan::default();
        raw_to_ros(
            &raw,
            stamp_us,
            p.range_min_m as f32,
            p.range_max_m as f32,
            &mut s,
        );
        s
    }

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig::with_cases(48))]
        /// The broad phase and the hit list change nothing: same ranges, intensities and noise
        /// as casting every beam against every shape, turn after turn.
        #[test]
        fn scan_equals_brute_force(
            tubes in proptest::collection::vec((-8.0..8.0f64, -8.0..8.0f64, 0.05..1.5f64), 0..12),
            boxes in proptest::collection::vec((-8.0..8.0f64, -8.0..8.0f64, 0.1..3.0f64, 0.1..2.0f64), 0..4),
            pose in (-2.0..2.0f64, -2.0..2.0f64, -7.0..7.0f64),
            beams in proptest::prop_oneof![proptest::strategy::Just(3200u32), 8u32..700],
            sigma in proptest::prop_oneof![proptest::strategy::Just(0.0), 0.0..0.05f64],
            dropout in proptest::prop_oneof![proptest::strategy::Just(0.0), proptest::strategy::Just(1.0), 0.0..0.3f64],
            range_max in proptest::prop_oneof![proptest::strategy::Just(30.0), 1.0..6.0f64],
            seed in 0u64..1000,
        ) {
            let mut obstacles: Vec<Obstacle> = tubes
                .iter()
                .map(|&(x, y, d)| Obstacle::cylinder(ObstacleKind::Obstacle, [x, y], d).unwrap())
                .collect();
            for &(x, y, w, h) in &boxes {
                obstacles.push(
                    Obstacle::polygon(
                        ObstacleKind::Block,
                        &[[x, y], [x + w, y], [x + w, y + h], [x, y + h * 0.5]],
                    )
                    .unwrap(),
                );
            }
            let w = world(obstacles);
            let params = LidarParams {
                beams_per_turn: beams,
                range_sigma_m: sigma,
                dropout_prob: dropout,
                range_max_m: range_max,
                mount_yaw_rad: 0.3,
                ..LidarParams::default()
            };
            let mut fast = Lidar::new(params.clone(), seed).unwrap();
            let mut slow = Lidar::new(params, seed).unwrap();
            let mut s = Scan::default();
            for turn in 0..3i64 {
                let robot = Pose2 {
                    x_m: pose.0 + turn as f64 * 0.3,
                    y_m: pose.1,
                    heading_rad: pose.2 + turn as f64 * 0.2,
                };
                fast.scan(&w, robot, turn, &mut s);
                let want = scan_brute_force(&mut slow, &w, robot, turn);
                proptest::prop_assert_eq!(&s, &want);
            }
        }
    }
}
