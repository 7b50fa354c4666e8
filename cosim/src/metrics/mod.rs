//! What the paper measures, per run: lateral deviation ΔS and heading deviation Δψ from the track
//! centre line (Fig. 16-17), left/right wheel speeds and their spread on straights (Fig. 15),
//! collisions and clearance (Fig. 14), time to goal, completion, and the time in each mode.
//!
//! Sign convention (§5.3): negative = deviation to the left of the track, positive = to the right.
//! ΔS is the signed distance of the axle centre from the centre line (cm); Δψ is the robot
//! heading minus the track direction, clockwise positive (degrees).

use crate::plant::track::TrackProjection;
use crate::scenario::{Criteria, MetricsSpec};
use agrinav_controller::math::wrap_angle_rad;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::fmt::Write as _;

/// ΔS (cm) for a point at `proj`: positive to the right of the centre line.
pub fn lateral_dev_cm(proj: &TrackProjection) -> f64 {
    -100.0 * proj.left_offset_m
}

/// Δψ (degrees) of a robot heading at `proj`: positive when the robot points right of the track.
pub fn heading_dev_deg(proj: &TrackProjection, robot_heading_rad: f64) -> f64 {
    -wrap_angle_rad(robot_heading_rad - proj.heading_rad).to_degrees()
}

/// min / max / RMS of a series.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Stat {
    /// Smallest value (most negative = farthest left).
    pub min: f64,
    /// Largest value.
    pub max: f64,
    /// Root mean square.
    pub rms: f64,
}

#[derive(Debug, Clone, Copy, Default)]
struct StatAcc {
    min: f64,
    max: f64,
    sum_sq: f64,
    n: u64,
}

impl StatAcc {
    fn push(&mut self, v: f64) {
        if self.n == 0 {
            self.min = v;
            self.max = v;
        } else {
            self.min = self.min.min(v);
            self.max = self.max.max(v);
        }
        self.sum_sq += v * v;
        self.n += 1;
    }

    fn stat(&self) -> Stat {
        if self.n == 0 {
            Stat {
                min: 0.0,
                max: 0.0,
                rms: 0.0,
            }
        } else {
            Stat {
                min: self.min,
                max: self.max,
                rms: (self.sum_sq / self.n as f64).sqrt(),
            }
        }
    }
}

/// One control step as the metrics see it (and as the CSV writes it).
#[derive(Debug, Clone, PartialEq)]
pub struct StepRecord {
    /// Step index (sample number, as Fig. 15's x axis).
    pub step: u64,
    /// Simulated time (s).
    pub t_s: f64,
    /// Axle-centre pose (m, m, rad).
    pub x_m: f64,
    /// See `x_m`.
    pub y_m: f64,
    /// See `x_m`.
    pub heading_rad: f64,
    /// Where the robot is relative to the track.
    pub proj: TrackProjection,
    /// Actual wheel speeds (r/min).
    pub wheel_rpm: [f64; 2],
    /// Commanded forward speed (m/s) and yaw rate (rad/s).
    pub cmd_v_mps: f64,
    /// See `cmd_v_mps`.
    pub cmd_omega_rad_s: f64,
    /// Controller mode label ("track", "avoid", "stop", "fault").
    pub mode: &'static str,
    /// Why the controller chose that mode (its `Reason`, as written in the CSV).
    pub reason: &'static str,
    /// True when the controller is following the track (counts for the straight-line spread).
    pub tracking: bool,
    /// Footprint clearance to the nearest obstacle (m; +∞ with none).
    pub clearance_m: f64,
    /// Nearest valid return of the scan given this step, as measured (noise included; +∞: no
    /// scan or no return).
    pub lidar_min_m: f64,
}

impl StepRecord {
    /// The CSV header matching [`StepRecord::write_csv`].
    pub const CSV_HEADER: &'static str = "step,t_s,x_m,y_m,heading_deg,station_m,lateral_dev_cm,heading_dev_deg,wheel_left_rpm,wheel_right_rpm,cmd_v_mps,cmd_omega_rad_s,mode,reason,clearance_m,lidar_min_m";

    /// Appends one CSV line (fixed decimals, so the same run gives the same bytes).
    pub fn write_csv(&self, out: &mut String) {
        push_digits(out, self.step, 1);
        out.push(',');
        let cols = [
            (self.t_s, 1),
            (self.x_m, 4),
            (self.y_m, 4),
            (self.heading_rad.to_degrees(), 3),
            (self.proj.station_m, 4),
            (lateral_dev_cm(&self.proj), 3),
            (heading_dev_deg(&self.proj, self.heading_rad), 3),
            (self.wheel_rpm[0], 3),
            (self.wheel_rpm[1], 3),
            (self.cmd_v_mps, 4),
            (self.cmd_omega_rad_s, 4),
        ];
        for (v, d) in cols {
            push_fixed(out, v, d);
            out.push(',');
        }
        out.push_str(self.mode);
        out.push(',');
        out.push_str(self.reason);
        out.push(',');
        if self.clearance_m.is_finite() {
            push_fixed(out, self.clearance_m, 4);
        }
        out.push(',');
        if self.lidar_min_m.is_finite() {
            push_fixed(out, self.lidar_min_m, 3);
        }
        out.push('\n');
    }
}

/// Writes `v` with `decimals` decimals, without the sign of a value that rounds to zero
/// ("-0.000" becomes "0.000").
///
/// The bytes are exactly those of `format!("{v:.decimals$}")` (round half to even on the exact
/// binary value), computed in integers for the finite values a CSV row holds: `core::fmt`'s
/// exact-decimal path cost ~1600 instructions per number, a fifth of the simulator's own cost
/// per step in LiDAR-only runs. Other values go through `core::fmt`.
fn push_fixed(out: &mut String, v: f64, decimals: usize) {
    if !push_fixed_exact(out, v, decimals) {
        let start = out.len();
        let _ = write!(out, "{v:.decimals$}");
        if out[start..].starts_with('-') && out[start + 1..].bytes().all(|b| b == b'0' || b == b'.')
        {
            out.remove(start);
        }
    }
}

/// [`push_fixed`] for finite `|v| < 2^40` and `decimals <= 4`; false (nothing written) otherwise.
fn push_fixed_exact(out: &mut String, v: f64, decimals: usize) -> bool {
    const POW10: [u128; 5] = [1, 10, 100, 1000, 10_000];
    if decimals >= POW10.len() || !v.is_finite() || v.abs() >= (1u64 << 40) as f64 {
        return false;
    }
    let bits = v.to_bits();
    let biased_exp = ((bits >> 52) & 0x7ff) as i32;
    let fraction = bits & ((1u64 << 52) - 1);
    // v = mantissa · 2^(-shift), exactly.
    let (mantissa, shift) = if biased_exp == 0 {
        (fraction, 1074)
    } else {
        (fraction | (1u64 << 52), 1075 - biased_exp)
    };
    // |v| < 2^40 puts the exponent below 40, so shift ≥ 1075 − (1023 + 39) = 13 > 0.
    let shift = shift as u32;
    let scaled = mantissa as u128 * POW10[decimals];
    let q = if shift >= 120 {
        // scaled < 2^67 < half of 2^shift: rounds to zero.
        0
    } else {
        let q = scaled >> shift;
        let rem = scaled & ((1u128 << shift) - 1);
        let half = 1u128 << (shift - 1);
        if rem > half || (rem == half && q & 1 == 1) {
            q + 1
        } else {
            q
        }
    };
    // q ≤ 2^40 · 10^4 < 2^54.
    let q = q as u64;
    let pow = POW10[decimals] as u64;
    if v.is_sign_negative() && q != 0 {
        out.push('-');
    }
    push_digits(out, q / pow, 1);
    if decimals > 0 {
        out.push('.');
        push_digits(out, q % pow, decimals);
    }
    true
}

/// Writes `n` in decimal, zero-padded to at least `min_digits` digits.
fn push_digits(out: &mut String, mut n: u64, min_digits: usize) {
    let mut buf = [b'0'; 24];
    let mut i = buf.len();
    while n > 0 || buf.len() - i < min_digits {
        i -= 1;
        buf[i] = b'0' + (n % 10) as u8;
        n /= 10;
    }
    for &b in &buf[i..] {
        out.push(b as char);
    }
}

/// Accumulates a run's metrics step by step.
#[derive(Debug, Clone)]
pub struct MetricsAcc {
    spec: MetricsSpec,
    period_s: f64,
    lateral: StatAcc,
    heading: StatAcc,
    spread_max_rpm: f64,
    spread_samples: u64,
    wheel_sum_rpm: f64,
    wheel_n: u64,
    min_clearance_m: f64,
    collisions: u32,
    in_contact: bool,
    first_collision_s: Option<f64>,
    mode_time_s: BTreeMap<&'static str, f64>,
    steps: u64,
    time_to_goal_s: Option<f64>,
}

impl MetricsAcc {
    /// Empty metrics for a run stepped every `period_s`.
    pub fn new(spec: MetricsSpec, period_s: f64) -> Self {
        MetricsAcc {
            spec,
            period_s,
            lateral: StatAcc::default(),
            heading: StatAcc::default(),
            spread_max_rpm: 0.0,
            spread_samples: 0,
            wheel_sum_rpm: 0.0,
            wheel_n: 0,
            min_clearance_m: f64::INFINITY,
            collisions: 0,
            in_contact: false,
            first_collision_s: None,
            mode_time_s: BTreeMap::new(),
            steps: 0,
            time_to_goal_s: None,
        }
    }

    /// Adds one step.
    pub fn push(&mut self, r: &StepRecord) {
        self.steps += 1;
        self.lateral.push(lateral_dev_cm(&r.proj));
        self.heading.push(heading_dev_deg(&r.proj, r.heading_rad));
        *self.mode_time_s.entry(r.mode).or_insert(0.0) += self.period_s;
        let settled = r.proj.on_straight
            && r.proj.since_curve_m >= self.spec.straight_settle_m
            && r.proj.station_m >= self.spec.start_settle_m;
        if settled && r.tracking {
            self.spread_max_rpm = self
                .spread_max_rpm
                .max((r.wheel_rpm[0] - r.wheel_rpm[1]).abs());
            self.spread_samples += 1;
        }
        if r.wheel_rpm[0] != 0.0 || r.wheel_rpm[1] != 0.0 {
            self.wheel_sum_rpm += 0.5 * (r.wheel_rpm[0] + r.wheel_rpm[1]);
            self.wheel_n += 1;
        }
        self.min_clearance_m = self.min_clearance_m.min(r.clearance_m);
        let contact = r.clearance_m <= 0.0;
        if contact && !self.in_contact {
            self.collisions += 1;
            self.first_collision_s.get_or_insert(r.t_s);
        }
        self.in_contact = contact;
    }

    /// Records that the goal was reached at `t_s` (the first call counts).
    pub fn reached_goal(&mut self, t_s: f64) {
        self.time_to_goal_s.get_or_insert(t_s);
    }

    /// True once the goal has been reached.
    pub fn completed(&self) -> bool {
        self.time_to_goal_s.is_some()
    }

    /// The run's summary, judged against `criteria`.
    pub fn finish(
        &self,
        scenario: &str,
        speed_mps: f64,
        seed: u64,
        sim_time_s: f64,
        criteria: &Criteria,
    ) -> RunSummary {
        let mut s = RunSummary {
            scenario: scenario.to_string(),
            speed_mps,
            seed,
            completed: self.completed(),
            collided: self.collisions > 0,
            collisions: self.collisions,
            first_collision_s: self.first_collision_s,
            min_clearance_m: self
                .min_clearance_m
                .is_finite()
                .then_some(self.min_clearance_m),
            time_s: self.time_to_goal_s.unwrap_or(sim_time_s),
            time_to_goal_s: self.time_to_goal_s,
            steps: self.steps,
            lateral_dev_cm: self.lateral.stat(),
            heading_dev_deg: self.heading.stat(),
            wheel_rpm_spread_straight: (self.spread_samples > 0).then_some(self.spread_max_rpm),
            wheel_rpm_mean: if self.wheel_n > 0 {
                self.wheel_sum_rpm / self.wheel_n as f64
            } else {
                0.0
            },
            mode_time_s: self
                .mode_time_s
                .iter()
                .map(|(k, v)| ((*k).to_string(), *v))
                .collect(),
            passed: false,
            failures: Vec::new(),
        };
        s.failures = judge(&s, criteria);
        s.passed = s.failures.is_empty();
        s
    }
}

/// A run's results (one entry of the JSON summary's `runs`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunSummary {
    /// Scenario name.
    pub scenario: String,
    /// Cruise speed of this run (m/s).
    pub speed_mps: f64,
    /// Noise seed.
    pub seed: u64,
    /// Reached the goal within the time limit.
    pub completed: bool,
    /// The footprint touched an obstacle at least once.
    pub collided: bool,
    /// Number of separate contacts.
    pub collisions: u32,
    /// Time of the first contact (s).
    pub first_collision_s: Option<f64>,
    /// Smallest footprint clearance over the run (m; null with no obstacles).
    pub min_clearance_m: Option<f64>,
    /// Time to goal, or the simulated time when the goal was not reached (s).
    pub time_s: f64,
    /// Time to goal (s; null when not reached).
    pub time_to_goal_s: Option<f64>,
    /// Control steps simulated.
    pub steps: u64,
    /// ΔS over the run (cm; negative = left).
    pub lateral_dev_cm: Stat,
    /// Δψ over the run (degrees; negative = left).
    pub heading_dev_deg: Stat,
    /// Largest |left − right| wheel speed on straights while tracking (r/min; null if none).
    pub wheel_rpm_spread_straight: Option<f64>,
    /// Mean wheel speed while moving (r/min).
    pub wheel_rpm_mean: f64,
    /// Simulated time in each controller mode (s).
    pub mode_time_s: BTreeMap<String, f64>,
    /// All criteria met.
    pub passed: bool,
    /// The criteria not met, in words.
    pub failures: Vec<String>,
}

/// The criteria `s` fails, in words (empty = pass).
pub fn judge(s: &RunSummary, c: &Criteria) -> Vec<String> {
    let mut f = Vec::new();
    if c.completed && !s.completed {
        f.push(format!("did not reach the goal within {:.1} s", s.time_s));
    }
    if c.no_collision && s.collided {
        f.push(format!(
            "collided {} time(s), first at {:.1} s",
            s.collisions,
            s.first_collision_s.unwrap_or(0.0)
        ));
    }
    if let (Some(lim), Some(got)) = (c.min_clearance_m, s.min_clearance_m)
        && got < lim
    {
        f.push(format!("min clearance {got:.3} m < {lim} m"));
    }
    let in_range = |name: &str, st: &Stat, r: [f64; 2], unit: &str, f: &mut Vec<String>| {
        if st.min < r[0] || st.max > r[1] {
            f.push(format!(
                "{name} {:.2}..{:.2} {unit} outside {}..{} {unit}",
                st.min, st.max, r[0], r[1]
            ));
        }
    };
    if let Some(r) = c.lateral_dev_cm {
        in_range("ΔS", &s.lateral_dev_cm, r, "cm", &mut f);
    }
    if let Some(r) = c.heading_dev_deg {
        in_range("Δψ", &s.heading_dev_deg, r, "°", &mut f);
    }
    if let (Some(lim), Some(got)) = (c.wheel_rpm_spread_straight, s.wheel_rpm_spread_straight)
        && got > lim
    {
        f.push(format!(
            "wheel spread on straights {got:.2} r/min > {lim} r/min"
        ));
    }
    if let Some(lim) = c.max_time_s
        && s.time_s > lim
    {
        f.push(format!("time {:.1} s > {lim} s", s.time_s));
    }
    f
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plant::track::Track;

    /// The integer formatter gives `core::fmt`'s bytes (round half to even on the exact value,
    /// "-0.000" without its sign) on ties, tiny, subnormal, negative, large and random values.
    #[test]
    fn push_fixed_matches_core_fmt() {
        fn reference(v: f64, d: usize) -> String {
            let s = format!("{v:.d$}");
            if s.starts_with('-') && s[1..].bytes().all(|b| b == b'0' || b == b'.') {
                s[1..].to_string()
            } else {
                s
            }
        }
        let mut values = vec![
            0.0,
            -0.0,
            0.5,
            1.5,
            2.5,
            -2.5,
            0.25,
            0.125,
            0.0625,
            -0.0625,
            0.00005,
            0.00015,
            1.0005,
            9.99995,
            -9.99995,
            1e-300,
            f64::MIN_POSITIVE,
            5e-324,
            -5e-324,
            (1u64 << 40) as f64 - 0.5,
            (1u64 << 40) as f64,
            1e15,
            f64::MAX,
            f64::NAN,
            f64::INFINITY,
            f64::NEG_INFINITY,
        ];
        // Exact ties k / 2^j at every decimal position, and random bit patterns.
        for j in 0..20 {
            for k in [1i64, 3, 5, 7, 11, 12_345, -3, -12_345] {
                values.push(k as f64 / (1u64 << j) as f64);
            }
        }
        let mut state = 0x2545_f491_4f6c_dd1d_u64;
        for _ in 0..20_000 {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            let v = f64::from_bits(state);
            values.push(v);
            // Magnitudes a CSV row holds.
            values.push((state >> 11) as f64 / (1u64 << 53) as f64 * 200.0 - 100.0);
        }
        for &v in &values {
            for d in 0..=5 {
                let mut got = String::new();
                push_fixed(&mut got, v, d);
                assert_eq!(got, reference(v, d), "{v:e} with {d} decimals");
            }
        }
    }

    fn rec(step: u64, y: f64, heading: f64, rpm: [f64; 2], clearance: f64) -> StepRecord {
        let t = Track::from_points(&[[0.0, 0.0], [10.0, 0.0]], 0.35, [0, 0, 255]).unwrap();
        let x = 0.5 + step as f64 * 0.1;
        StepRecord {
            step,
            t_s: step as f64 * 0.1,
            x_m: x,
            y_m: y,
            heading_rad: heading,
            proj: t.project([x, y]),
            wheel_rpm: rpm,
            cmd_v_mps: 0.2,
            cmd_omega_rad_s: 0.0,
            mode: if step < 2 { "track" } else { "avoid" },
            reason: "x",
            lidar_min_m: f64::INFINITY,
            tracking: step < 2,
            clearance_m: clearance,
        }
    }

    #[test]
    fn signs_follow_the_paper_left_is_negative() {
        let r = rec(0, 0.02, 0.01, [20.0, 20.0], 1.0);
        // 2 cm to the left of the centre line, heading turned left: both negative.
        assert!((lateral_dev_cm(&r.proj) + 2.0).abs() < 1e-9);
        assert!((heading_dev_deg(&r.proj, r.heading_rad) + 0.01f64.to_degrees()).abs() < 1e-9);
    }

    #[test]
    fn stats_spread_collisions_and_modes() {
        let mut m = MetricsAcc::new(MetricsSpec::default(), 0.1);
        m.push(&rec(0, 0.01, 0.0, [20.0, 21.0], 0.5));
        m.push(&rec(1, -0.02, 0.0, [22.5, 20.0], 0.3));
        // Avoiding: spread not counted; two separate contacts.
        m.push(&rec(2, 0.0, 0.0, [30.0, 10.0], 0.0));
        m.push(&rec(3, 0.0, 0.0, [30.0, 10.0], 0.1));
        m.push(&rec(4, 0.0, 0.0, [30.0, 10.0], -0.0));
        m.reached_goal(0.4);
        m.reached_goal(9.0);
        let s = m.finish("t", 0.2, 7, 10.0, &Criteria::default());
        assert_eq!(s.lateral_dev_cm.min, -1.0);
        assert!((s.lateral_dev_cm.max - 2.0).abs() < 1e-9);
        let rms = ((1.0f64 + 4.0) / 5.0).sqrt();
        assert!((s.lateral_dev_cm.rms - rms).abs() < 1e-9);
        assert_eq!(s.wheel_rpm_spread_straight, Some(2.5));
        assert_eq!(s.collisions, 2);
        assert!(s.collided);
        assert_eq!(s.first_collision_s, Some(0.2));
        assert_eq!(s.min_clearance_m, Some(0.0));
        assert_eq!(s.time_to_goal_s, Some(0.4));
        assert!((s.mode_time_s["avoid"] - 0.3).abs() < 1e-12);
        assert!((s.mode_time_s["track"] - 0.2).abs() < 1e-12);
        assert!(!s.passed);
        assert_eq!(s.failures.len(), 1, "{:?}", s.failures);
    }

    #[test]
    fn criteria_name_what_failed() {
        let mut m = MetricsAcc::new(MetricsSpec::default(), 0.1);
        m.push(&rec(0, 0.03, 0.0, [20.0, 24.0], f64::INFINITY));
        let c = Criteria {
            lateral_dev_cm: Some([-2.5, 2.0]),
            wheel_rpm_spread_straight: Some(2.3),
            ..Criteria::default()
        };
        let s = m.finish("t", 0.2, 1, 5.0, &c);
        assert_eq!(s.min_clearance_m, None);
        assert_eq!(s.time_s, 5.0);
        let text = s.failures.join("; ");
        assert!(text.contains("goal"), "{text}");
        assert!(
            text.contains("ΔS -3.00..-3.00 cm outside -2.5..2 cm"),
            "{text}"
        );
        assert!(text.contains("4.00 r/min > 2.3"), "{text}");
    }

    #[test]
    fn csv_line_has_every_column() {
        let mut out = String::new();
        rec(3, 0.01, 0.0, [20.0, 20.0], f64::INFINITY).write_csv(&mut out);
        let mut z = String::new();
        push_fixed(&mut z, -0.00001, 3);
        push_fixed(&mut z, -0.5, 1);
        assert_eq!(z, "0.000-0.5");
        let cols = StepRecord::CSV_HEADER.split(',').count();
        assert_eq!(out.trim_end().split(',').count(), cols);
        assert!(out.starts_with("3,0.3,0.8000,0.0100,"), "{out}");
        assert!(out.trim_end().ends_with(",avoid,x,,"), "{out}");
    }
}
