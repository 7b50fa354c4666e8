//! Differential-drive kinematics of the paper's three-wheeled robot (§5.1, Table 4): two driven
//! wheels (stepper motors) on one axle and a free caster.
//!
//! The wheels follow their commanded angular speeds within the motor limits (|ω| ≤ max speed,
//! |dω/dt| ≤ max acceleration); the body moves along the exact arc the two wheel arcs imply
//! (no small-angle approximation). Optional wheel slip scales each wheel's ground speed by
//! `1 + σ·N(0,1)` per physics sub-step, drawn from a seeded stream; the encoders (odometry) do not
//! see slip, as on the real robot.
//!
//! The paper gives the footprint (0.30 m × 0.45 m) and the average wheel speed (20 r/min) but not
//! the wheel radius, axle track or motor limits: the defaults below are ours, chosen for a robot of
//! that size, and documented in the scenario format.

use crate::rng::{NoiseRng, stream};
use agrinav_controller::math::wrap_angle_rad;
use serde::{Deserialize, Serialize};

/// Physical parameters of the robot (a scenario's `[robot]` table).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RobotParams {
    /// Drive-wheel radius (m). Not in the paper; 0.10 m, the controller's `control.wheel_radius_m`
    /// default (20 r/min is then 0.209 m/s).
    pub wheel_radius_m: f64,
    /// Distance between the two drive wheels (m). Not in the paper; 0.40 m (inside the 0.45 m width).
    pub wheel_separation_m: f64,
    /// Footprint length along the direction of travel (m), Table 4: 0.30 m.
    pub length_m: f64,
    /// Footprint width (m), Table 4: 0.45 m.
    pub width_m: f64,
    /// Forward offset of the footprint centre from the axle centre (m); 0: axle in the middle.
    pub footprint_offset_m: f64,
    /// Largest wheel speed the motors reach (r/min). Not in the paper; 150 r/min (≈1.57 m/s).
    pub max_wheel_rpm: f64,
    /// Largest wheel angular acceleration (rad/s²). Not in the paper; 20 rad/s² (2 m/s²).
    pub max_wheel_accel_rad_s2: f64,
    /// Standard deviation of the relative wheel slip per sub-step (0 = no slip).
    pub slip_sigma: f64,
    /// Physics sub-steps per controller period (≥ 1).
    pub substeps: u32,
}

impl Default for RobotParams {
    fn default() -> Self {
        RobotParams {
            wheel_radius_m: 0.10,
            wheel_separation_m: 0.40,
            length_m: 0.30,
            width_m: 0.45,
            footprint_offset_m: 0.0,
            max_wheel_rpm: 150.0,
            max_wheel_accel_rad_s2: 20.0,
            slip_sigma: 0.0,
            substeps: 10,
        }
    }
}

/// Converts r/min to rad/s.
pub fn rpm_to_rad_s(rpm: f64) -> f64 {
    rpm * std::f64::consts::TAU / 60.0
}

/// Converts rad/s to r/min.
pub fn rad_s_to_rpm(rad_s: f64) -> f64 {
    rad_s * 60.0 / std::f64::consts::TAU
}

/// Why robot parameters are unusable.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("robot.{field}: {reason}")]
pub struct RobotParamsError {
    /// Field name below `robot.`.
    pub field: &'static str,
    /// What is wrong.
    pub reason: String,
}

impl RobotParams {
    /// Checks every field's range.
    pub fn validate(&self) -> Result<(), RobotParamsError> {
        let pos = [
            ("wheel_radius_m", self.wheel_radius_m),
            ("wheel_separation_m", self.wheel_separation_m),
            ("length_m", self.length_m),
            ("width_m", self.width_m),
            ("max_wheel_rpm", self.max_wheel_rpm),
            ("max_wheel_accel_rad_s2", self.max_wheel_accel_rad_s2),
        ];
        for (field, v) in pos {
            if !(v.is_finite() && v > 0.0) {
                return Err(RobotParamsError {
                    field,
                    reason: format!("must be finite and > 0, got {v}"),
                });
            }
        }
        if !(self.slip_sigma.is_finite() && (0.0..0.5).contains(&self.slip_sigma)) {
            return Err(RobotParamsError {
                field: "slip_sigma",
                reason: format!("must be in [0, 0.5), got {}", self.slip_sigma),
            });
        }
        if !self.footprint_offset_m.is_finite() {
            return Err(RobotParamsError {
                field: "footprint_offset_m",
                reason: "must be finite".into(),
            });
        }
        if !(1..=1000).contains(&self.substeps) {
            return Err(RobotParamsError {
                field: "substeps",
                reason: format!("must be in [1, 1000], got {}", self.substeps),
            });
        }
        Ok(())
    }
}

/// Planar pose of the axle centre (world frame): x, y (m), heading (rad, CCW from +x).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Pose2 {
    /// x (m).
    pub x_m: f64,
    /// y (m).
    pub y_m: f64,
    /// Heading (rad, wrapped to (-π, π]).
    pub heading_rad: f64,
}

/// sin(x)/x, stable near 0.
fn sinc(x: f64) -> f64 {
    if x.abs() < 1e-4 {
        1.0 - x * x / 6.0
    } else {
        x.sin() / x
    }
}

/// Moves `pose` along the arc that wheel ground arcs `ds_left_m`, `ds_right_m` imply on an axle of
/// `separation_m` (exact: the chord of the arc, length Δs·sinc(Δθ/2), at heading θ + Δθ/2; this is
/// the closed form of ros_controllers' `integrateExact`, without its switch to RK2 near Δθ = 0).
pub fn integrate_arc(pose: Pose2, ds_left_m: f64, ds_right_m: f64, separation_m: f64) -> Pose2 {
    let ds = 0.5 * (ds_left_m + ds_right_m);
    let dth = (ds_right_m - ds_left_m) / separation_m;
    let chord = ds * sinc(0.5 * dth);
    let mid = pose.heading_rad + 0.5 * dth;
    Pose2 {
        x_m: pose.x_m + chord * mid.cos(),
        y_m: pose.y_m + chord * mid.sin(),
        heading_rad: wrap_angle_rad(pose.heading_rad + dth),
    }
}

/// The robot: pose, wheel speeds and the slip stream.
#[derive(Debug, Clone)]
pub struct DiffDrive {
    params: RobotParams,
    pose: Pose2,
    /// Actual wheel speeds (rad/s): left, right.
    wheel_rad_s: [f64; 2],
    /// Encoder-measured forward speed and yaw rate over the last step (no slip).
    odom: [f64; 2],
    slip: NoiseRng,
}

impl DiffDrive {
    /// A robot at rest at `pose`. `seed` feeds the wheel-slip stream.
    pub fn new(params: RobotParams, pose: Pose2, seed: u64) -> Result<Self, RobotParamsError> {
        params.validate()?;
        Ok(DiffDrive {
            params,
            pose,
            wheel_rad_s: [0.0; 2],
            odom: [0.0; 2],
            slip: NoiseRng::new(seed, stream::WHEEL_SLIP),
        })
    }

    /// Parameters.
    pub fn params(&self) -> &RobotParams {
        &self.params
    }

    /// Current pose of the axle centre.
    pub fn pose(&self) -> Pose2 {
        self.pose
    }

    /// Actual wheel speeds (rad/s): left, right.
    pub fn wheel_rad_s(&self) -> [f64; 2] {
        self.wheel_rad_s
    }

    /// Actual wheel speeds (r/min): left, right.
    pub fn wheel_rpm(&self) -> [f64; 2] {
        [
            rad_s_to_rpm(self.wheel_rad_s[0]),
            rad_s_to_rpm(self.wheel_rad_s[1]),
        ]
    }

    /// Encoder odometry averaged over the last step: forward speed (m/s), yaw rate (rad/s).
    pub fn odometry(&self) -> [f64; 2] {
        self.odom
    }

    /// Centre of the footprint rectangle and its heading.
    pub fn footprint_pose(&self) -> Pose2 {
        let o = self.params.footprint_offset_m;
        Pose2 {
            x_m: self.pose.x_m + o * self.pose.heading_rad.cos(),
            y_m: self.pose.y_m + o * self.pose.heading_rad.sin(),
            heading_rad: self.pose.heading_rad,
        }
    }

    /// Advances `dt_s` with commanded wheel speeds (rad/s, left and right). Non-finite commands
    /// count as 0 (stop): the plant never propagates NaN.
    pub fn step(&mut self, cmd_rad_s: [f64; 2], dt_s: f64) {
        if !(dt_s.is_finite() && dt_s > 0.0) {
            return;
        }
        let p = &self.params;
        let max_w = rpm_to_rad_s(p.max_wheel_rpm);
        let target = cmd_rad_s.map(|c| {
            if c.is_finite() {
                c.clamp(-max_w, max_w)
            } else {
                0.0
            }
        });
        let n = p.substeps;
        let h = dt_s / n as f64;
        let dw_max = p.max_wheel_accel_rad_s2 * h;
        let (r, sep, sigma) = (p.wheel_radius_m, p.wheel_separation_m, p.slip_sigma);
        let mut enc = [0.0f64; 2];
        for _ in 0..n {
            let mut ds = [0.0f64; 2];
            for (k, ds_k) in ds.iter_mut().enumerate() {
                let w0 = self.wheel_rad_s[k];
                let w1 = w0 + (target[k] - w0).clamp(-dw_max, dw_max);
                self.wheel_rad_s[k] = w1;
                // Trapezoid: the speed ramps linearly within the sub-step.
                let turned = 0.5 * (w0 + w1) * h * r;
                enc[k] += turned;
                let slip = if sigma > 0.0 {
                    1.0 + sigma * self.slip.gaussian()
                } else {
                    1.0
                };
                *ds_k = turned * slip;
            }
            self.pose = integrate_arc(self.pose, ds[0], ds[1], sep);
        }
        self.odom = [
            0.5 * (enc[0] + enc[1]) / dt_s,
            (enc[1] - enc[0]) / sep / dt_s,
        ];
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    fn robot() -> DiffDrive {
        DiffDrive::new(RobotParams::default(), Pose2::default(), 1).unwrap()
    }

    #[test]
    fn integrate_arc_is_exact_on_a_circle() {
        // Wheels on a circle of radius R about the origin's left: after a quarter circle the pose
        // is at (R, R) heading +y, whatever the number of pieces.
        let (sep, big_r) = (0.4, 1.0);
        for n in [1usize, 3, 50] {
            let mut p = Pose2::default();
            let dth = (PI / 2.0) / n as f64;
            for _ in 0..n {
                p = integrate_arc(p, (big_r - sep / 2.0) * dth, (big_r + sep / 2.0) * dth, sep);
            }
            assert!((p.x_m - big_r).abs() < 1e-12, "n={n} {p:?}");
            assert!((p.y_m - big_r).abs() < 1e-12, "n={n} {p:?}");
            assert!((p.heading_rad - PI / 2.0).abs() < 1e-12);
        }
        // Straight and pure rotation.
        let s = integrate_arc(Pose2::default(), 1.0, 1.0, sep);
        assert_eq!((s.x_m, s.y_m), (1.0, 0.0));
        let r = integrate_arc(Pose2::default(), -0.1, 0.1, sep);
        assert!(r.x_m.abs() < 1e-15 && (r.heading_rad - 0.5).abs() < 1e-12);
    }

    #[test]
    fn acceleration_and_speed_limits_hold() {
        let mut r = robot();
        let big = 1000.0;
        r.step([big, big], 0.1);
        // 20 rad/s² for 0.1 s.
        assert!(
            (r.wheel_rad_s()[0] - 2.0).abs() < 1e-9,
            "{:?}",
            r.wheel_rad_s()
        );
        for _ in 0..100 {
            r.step([big, big], 0.1);
        }
        assert!((r.wheel_rpm()[0] - 150.0).abs() < 1e-9);
        // NaN command means stop, gradually.
        r.step([f64::NAN, f64::NAN], 0.1);
        assert!((r.wheel_rpm()[1] - (150.0 - rad_s_to_rpm(2.0))).abs() < 1e-9);
    }

    #[test]
    fn twenty_rpm_straight_matches_hand_computation() {
        let mut r = robot();
        let w = rpm_to_rad_s(20.0);
        // Reach speed first (0.105 s at 20 rad/s²), then 10 s at constant speed.
        r.step([w, w], 0.5);
        let x0 = r.pose().x_m;
        for _ in 0..100 {
            r.step([w, w], 0.1);
        }
        let v = w * 0.10;
        assert!((r.pose().x_m - x0 - 10.0 * v).abs() < 1e-9);
        assert!(r.pose().y_m.abs() < 1e-12);
        let odom = r.odometry();
        assert!((odom[0] - v).abs() < 1e-12 && odom[1].abs() < 1e-12);
    }

    #[test]
    fn slip_is_seeded_and_odometry_ignores_it() {
        let params = RobotParams {
            slip_sigma: 0.05,
            ..RobotParams::default()
        };
        let run = |seed| {
            let mut r = DiffDrive::new(params.clone(), Pose2::default(), seed).unwrap();
            for _ in 0..50 {
                r.step([5.0, 5.0], 0.1);
            }
            (r.pose(), r.odometry())
        };
        assert_eq!(run(3), run(3));
        let (a, oa) = run(3);
        let (b, ob) = run(4);
        assert_ne!(a, b);
        assert_eq!(oa, ob);
        assert!(a.y_m != 0.0);
    }

    #[test]
    fn params_are_validated() {
        let bad = RobotParams {
            wheel_radius_m: -1.0,
            ..RobotParams::default()
        };
        let e = DiffDrive::new(bad, Pose2::default(), 0).unwrap_err();
        assert_eq!(
            e.to_string(),
            "robot.wheel_radius_m: must be finite and > 0, got -1"
        );
        let bad = RobotParams {
            substeps: 0,
            ..RobotParams::default()
        };
        assert_eq!(bad.validate().unwrap_err().field, "substeps");
    }
}
