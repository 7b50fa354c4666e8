//! Differential drive: body velocity (v, ω) to left/right wheel speeds and back.

use crate::math::Real;
use std::f64::consts::TAU;

/// Wheel speeds of a differential-drive robot.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct WheelSpeeds {
    /// Left wheel (rad/s, positive drives forward).
    pub left_rad_s: Real,
    /// Right wheel (rad/s).
    pub right_rad_s: Real,
    /// Left wheel (r/min), the unit of the paper's Fig. 15.
    pub left_rpm: Real,
    /// Right wheel (r/min).
    pub right_rpm: Real,
}

/// rad/s to r/min.
pub fn rad_s_to_rpm(rad_s: Real) -> Real {
    rad_s * 60.0 / TAU
}

/// Differential-drive inverse kinematics (as ROS `diff_drive_controller`):
/// `ω_L = (v − ω·W/2)/r`, `ω_R = (v + ω·W/2)/r`, with `W` the track and `r` the wheel radius;
/// ω > 0 turns left (CCW, REP-103).
pub fn wheel_speeds(
    v_mps: Real,
    omega_rad_s: Real,
    wheel_radius_m: Real,
    track_m: Real,
) -> WheelSpeeds {
    let left = (v_mps - omega_rad_s * 0.5 * track_m) / wheel_radius_m;
    let right = (v_mps + omega_rad_s * 0.5 * track_m) / wheel_radius_m;
    WheelSpeeds {
        left_rad_s: left,
        right_rad_s: right,
        left_rpm: rad_s_to_rpm(left),
        right_rpm: rad_s_to_rpm(right),
    }
}

/// Forward kinematics: wheel speeds (rad/s) to `(v, ω)`.
pub fn body_velocity(
    left_rad_s: Real,
    right_rad_s: Real,
    wheel_radius_m: Real,
    track_m: Real,
) -> (Real, Real) {
    let (vl, vr) = (left_rad_s * wheel_radius_m, right_rad_s * wheel_radius_m);
    (0.5 * (vl + vr), (vr - vl) / track_m)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paper_average_speed() {
        // 20 r/min on 0.10 m wheels: v = 20·2π/60·0.1 = 0.20944 m/s.
        let v = 20.0 * TAU / 60.0 * 0.1;
        let w = wheel_speeds(v, 0.0, 0.10, 0.40);
        assert!((w.left_rpm - 20.0).abs() < 1e-12 && (w.right_rpm - 20.0).abs() < 1e-12);
        assert!((v - 0.20944).abs() < 1e-5);
    }

    #[test]
    fn turning_by_hand() {
        // v = 0.2, ω = 1 rad/s, W = 0.4, r = 0.1: left (0.2 − 0.2)/0.1 = 0, right 0.4/0.1 = 4.
        let w = wheel_speeds(0.2, 1.0, 0.1, 0.4);
        assert!(w.left_rad_s.abs() < 1e-15);
        assert!((w.right_rad_s - 4.0).abs() < 1e-12);
        assert!((w.right_rpm - 4.0 * 60.0 / TAU).abs() < 1e-12);
        let (v, om) = body_velocity(w.left_rad_s, w.right_rad_s, 0.1, 0.4);
        assert!((v - 0.2).abs() < 1e-12 && (om - 1.0).abs() < 1e-12);
        // On the spot, clockwise.
        let s = wheel_speeds(0.0, -1.0, 0.1, 0.4);
        assert!((s.left_rad_s - 2.0).abs() < 1e-12 && (s.right_rad_s + 2.0).abs() < 1e-12);
    }
}
