//! Safety layer applied to every step's command: stop conditions and speed, acceleration and
//! yaw-rate limits, each reported as a flag.
//!
//! The paper has no such layer; its H(i) threshold of 20 cm (§3.3.1, Eq. 12) is in effect a stop
//! distance, and we use it as the default of `safety.stop_distance_m`. Stop conditions, in order
//! of the primary reason reported:
//! 1. an input fault this step (time ran backwards, malformed scan or frame) -> `Mode::Fault`;
//! 2. no scan newer than `safety.scan_timeout_s` -> stop: without LiDAR nothing watches for obstacles;
//! 3. an obstacle inside `safety.stop_distance_m` in the direction of travel (commanded v > 0);
//! 4. the arbiter found nobody able to steer (camera stale and LiDAR has no passable direction).
//!
//! Stops are immediate (v = ω = 0), with one exception: an obstacle stop (3) while avoiding keeps
//! the planner's yaw rate (limited), so the robot turns on the spot towards the passable
//! direction instead of standing before the obstacle for ever (turning on the spot is not
//! travel towards it, and the planner only picks directions whose rays are free). Otherwise the command is clamped to the robot's speed and
//! yaw-rate limits (`control.max_speed_mps`, `control.max_yaw_rate_rps`: one limit, one place),
//! then the change of v from the previous output is limited to `safety.max_accel_mps2 · Δt`.
//!
//! `stop_distance_m` is measured like the planner's Eq. (12) threshold `planner.threshold_m`: to
//! the obstacle *inflated* by half the robot width and the planner's margin, along the forward
//! corridor (`LidarOutcome::nearest_ahead_m`).

use super::arbiter::{Decision, Mode, Reason};
use crate::config::{Config, ConfigError, Validate, require_positive};
use serde::{Deserialize, Serialize};

/// Safety parameters (`[safety]`). The paper gives only the 20 cm threshold; the rest are ours.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SafetyConfig {
    /// Largest change of forward speed per second (m/s²). Default 0.5: 0.4 s from rest to the
    /// 0.21 m/s cruise speed, gentle on a three-wheeled chassis.
    pub max_accel_mps2: f64,
    /// Stop when an inflated obstacle is this close ahead while driving forward (m); the paper's
    /// T = 0.20 m (§3.3.1).
    pub stop_distance_m: f64,
    /// A scan older than this (s, from its stamp to the step time) is stale: stop.
    pub scan_timeout_s: f64,
    /// A camera frame older than this (s) is stale: LiDAR carries on alone, or stop.
    pub camera_timeout_s: f64,
}

impl Default for SafetyConfig {
    fn default() -> Self {
        SafetyConfig {
            max_accel_mps2: 0.5,
            stop_distance_m: 0.20,
            scan_timeout_s: 0.3,
            camera_timeout_s: 0.5,
        }
    }
}

impl Validate for SafetyConfig {
    fn validate(&self, prefix: &str) -> Result<(), ConfigError> {
        require_positive(&format!("{prefix}.max_accel_mps2"), self.max_accel_mps2)?;
        require_positive(&format!("{prefix}.stop_distance_m"), self.stop_distance_m)?;
        require_positive(&format!("{prefix}.scan_timeout_s"), self.scan_timeout_s)?;
        require_positive(&format!("{prefix}.camera_timeout_s"), self.camera_timeout_s)?;
        Ok(())
    }
}

impl SafetyConfig {
    /// True when a scan of this age (s; `None`: never received or rejected) may be used.
    pub fn scan_fresh(&self, age_s: Option<f64>) -> bool {
        age_s.is_some_and(|a| a <= self.scan_timeout_s)
    }

    /// True when a camera frame of this age (s; `None`: never received or rejected) may be used.
    pub fn camera_fresh(&self, age_s: Option<f64>) -> bool {
        age_s.is_some_and(|a| a <= self.camera_timeout_s)
    }
}

/// Which safety rules acted this step (a bit set; the values are part of the C ABI).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
#[serde(transparent)]
pub struct SafetyFlags(pub u32);

impl SafetyFlags {
    /// Stopped: an obstacle inside the stop distance in the direction of travel.
    pub const STOP_OBSTACLE: SafetyFlags = SafetyFlags(1 << 0);
    /// Stopped: the scan is stale or missing.
    pub const STOP_SCAN_STALE: SafetyFlags = SafetyFlags(1 << 1);
    /// Stopped, and the camera frame is stale or missing too.
    pub const STOP_CAMERA_STALE: SafetyFlags = SafetyFlags(1 << 2);
    /// Stopped: LiDAR had to steer but found no passable direction.
    pub const STOP_NO_DIRECTION: SafetyFlags = SafetyFlags(1 << 3);
    /// Stopped: an input fault this step.
    pub const STOP_INPUT_FAULT: SafetyFlags = SafetyFlags(1 << 4);
    /// The forward speed was clamped to `control.max_speed_mps`.
    pub const SPEED_LIMITED: SafetyFlags = SafetyFlags(1 << 5);
    /// The change of forward speed was clamped to `max_accel_mps2`.
    pub const ACCEL_LIMITED: SafetyFlags = SafetyFlags(1 << 6);
    /// The yaw rate was clamped to `control.max_yaw_rate_rps`.
    pub const YAW_RATE_LIMITED: SafetyFlags = SafetyFlags(1 << 7);

    /// No flag set.
    pub const fn empty() -> Self {
        SafetyFlags(0)
    }
    /// True when every bit of `other` is set.
    pub const fn contains(self, other: SafetyFlags) -> bool {
        self.0 & other.0 == other.0
    }
    /// Sets the bits of `other`.
    pub fn insert(&mut self, other: SafetyFlags) {
        self.0 |= other.0;
    }
}

/// What the safety layer is told about one step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SafetyInput {
    /// The arbiter's choice.
    pub decision: Decision,
    /// Commanded forward speed before limits (m/s).
    pub v_mps: f64,
    /// Commanded yaw rate before limits (rad/s, CCW).
    pub omega_radps: f64,
    /// Age of the newest valid scan (s); `None`: none yet.
    pub scan_age_s: Option<f64>,
    /// Age of the newest valid camera frame (s); `None`: none yet.
    pub camera_age_s: Option<f64>,
    /// Clearance to the nearest obstacle in the forward corridor (m), from the newest fresh scan.
    pub nearest_ahead_m: Option<f64>,
    /// An input of this step was malformed, or time ran backwards.
    pub input_fault: bool,
    /// Time since the previous step (s); >= 0.
    pub dt_s: f64,
}

/// The command that leaves the controller.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SafetyOutput {
    /// Final mode.
    pub mode: Mode,
    /// Primary reason for the mode.
    pub reason: Reason,
    /// Forward speed (m/s).
    pub v_mps: f64,
    /// Yaw rate (rad/s, CCW).
    pub omega_radps: f64,
    /// Every rule that acted.
    pub flags: SafetyFlags,
}

/// The safety layer's memory: the previous output (for the acceleration limit).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct SafetyState {
    /// Forward speed output last step (m/s).
    pub last_v_mps: f64,
}

/// The safety layer: call [`Safety::apply`] once per step.
#[derive(Debug, Clone, PartialEq)]
pub struct Safety {
    cfg: SafetyConfig,
    max_speed_mps: f64,
    max_yaw_rate_radps: f64,
    /// Between-step memory.
    pub state: SafetyState,
}

impl Safety {
    /// `control.max_yaw_rate_rps` applied to ω, flagged when it bites.
    fn limit_yaw_rate(&self, w: f64, flags: &mut SafetyFlags) -> f64 {
        if w.abs() > self.max_yaw_rate_radps {
            flags.insert(SafetyFlags::YAW_RATE_LIMITED);
            w.clamp(-self.max_yaw_rate_radps, self.max_yaw_rate_radps)
        } else {
            w
        }
    }

    /// A new safety layer for `cfg.safety` and the robot limits of `cfg.control`, robot at rest.
    pub fn new(cfg: &Config) -> Self {
        Safety {
            cfg: cfg.safety.clone(),
            max_speed_mps: cfg.control.max_speed_mps,
            max_yaw_rate_radps: cfg.control.max_yaw_rate_rps,
            state: SafetyState::default(),
        }
    }

    /// Forgets the previous output (robot at rest).
    pub fn reset(&mut self) {
        self.state = SafetyState::default();
    }

    /// This layer's parameters.
    pub fn config(&self) -> &SafetyConfig {
        &self.cfg
    }

    /// Applies the stop conditions and limits to one step's command.
    pub fn apply(&mut self, inp: &SafetyInput) -> SafetyOutput {
        let cfg = &self.cfg;
        let mut flags = SafetyFlags::empty();
        let scan_stale = !cfg.scan_fresh(inp.scan_age_s);
        let camera_stale = !cfg.camera_fresh(inp.camera_age_s);
        let v_finite = if inp.v_mps.is_finite() {
            inp.v_mps
        } else {
            0.0
        };
        let w_finite = if inp.omega_radps.is_finite() {
            inp.omega_radps
        } else {
            0.0
        };
        let obstacle = !scan_stale
            && v_finite > 0.0
            && matches!(inp.decision.mode, Mode::Track | Mode::Avoid)
            && inp
                .nearest_ahead_m
                .is_some_and(|d| d <= cfg.stop_distance_m);
        let no_direction = inp.decision.mode == Mode::Stop;
        if inp.input_fault {
            flags.insert(SafetyFlags::STOP_INPUT_FAULT);
        }
        if scan_stale {
            flags.insert(SafetyFlags::STOP_SCAN_STALE);
        }
        if obstacle {
            flags.insert(SafetyFlags::STOP_OBSTACLE);
        }
        if no_direction && inp.decision.reason == Reason::NoPassableDirection {
            flags.insert(SafetyFlags::STOP_NO_DIRECTION);
        }
        let stop = if inp.input_fault {
            Some((Mode::Fault, Reason::InvalidInput))
        } else if scan_stale {
            Some((Mode::Stop, Reason::ScanStale))
        } else if obstacle {
            Some((Mode::Stop, Reason::ObstacleInStopDistance))
        } else if no_direction {
            Some((Mode::Stop, inp.decision.reason))
        } else {
            None
        };
        if let Some((mode, reason)) = stop {
            if camera_stale {
                flags.insert(SafetyFlags::STOP_CAMERA_STALE);
            }
            self.state.last_v_mps = 0.0;
            let turn_on_the_spot =
                reason == Reason::ObstacleInStopDistance && inp.decision.mode == Mode::Avoid;
            let omega_radps = if turn_on_the_spot {
                self.limit_yaw_rate(w_finite, &mut flags)
            } else {
                0.0
            };
            return SafetyOutput {
                mode,
                reason,
                v_mps: 0.0,
                omega_radps,
                flags,
            };
        }
        let mut v = v_finite;
        if v.abs() > self.max_speed_mps {
            v = v.clamp(-self.max_speed_mps, self.max_speed_mps);
            flags.insert(SafetyFlags::SPEED_LIMITED);
        }
        let max_dv = cfg.max_accel_mps2 * inp.dt_s.max(0.0);
        let last = self.state.last_v_mps;
        if (v - last).abs() > max_dv {
            v = v.clamp(last - max_dv, last + max_dv);
            flags.insert(SafetyFlags::ACCEL_LIMITED);
        }
        let w = self.limit_yaw_rate(w_finite, &mut flags);
        self.state.last_v_mps = v;
        SafetyOutput {
            mode: inp.decision.mode,
            reason: inp.decision.reason,
            v_mps: v,
            omega_radps: w,
            flags,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const TRACK: Decision = Decision {
        mode: Mode::Track,
        reason: Reason::FollowingTrack,
    };

    fn input(v: f64, w: f64) -> SafetyInput {
        SafetyInput {
            decision: TRACK,
            v_mps: v,
            omega_radps: w,
            scan_age_s: Some(0.05),
            camera_age_s: Some(0.05),
            nearest_ahead_m: None,
            input_fault: false,
            dt_s: 0.1,
        }
    }

    fn limited() -> Config {
        let mut cfg = Config::default();
        cfg.control.max_speed_mps = 0.5;
        cfg.control.max_yaw_rate_rps = 1.0;
        cfg
    }

    #[test]
    fn speed_accel_and_yaw_rate_limits_clamp_and_report() {
        let mut s = Safety::new(&limited());
        // from rest, 0.5 m/s² · 0.1 s = 0.05 m/s per step
        let o = s.apply(&input(2.0, -3.0));
        assert_eq!(o.v_mps, 0.05);
        assert_eq!(o.omega_radps, -1.0);
        assert!(o.flags.contains(SafetyFlags::SPEED_LIMITED));
        assert!(o.flags.contains(SafetyFlags::ACCEL_LIMITED));
        assert!(o.flags.contains(SafetyFlags::YAW_RATE_LIMITED));
        assert_eq!((o.mode, o.reason), (Mode::Track, Reason::FollowingTrack));
        let mut v = o.v_mps;
        for _ in 0..30 {
            v = s.apply(&input(2.0, 0.0)).v_mps;
        }
        assert_eq!(v, 0.5, "reaches and holds control.max_speed_mps");
        let o = s.apply(&input(0.3, 0.2));
        assert_eq!(o.v_mps, 0.45, "deceleration is limited too");
        assert_eq!(o.flags, SafetyFlags::ACCEL_LIMITED);
    }

    #[test]
    fn obstacle_inside_stop_distance_stops_only_when_driving_towards_it() {
        let mut s = Safety::new(&Config::default());
        let mut i = input(0.04, 0.3);
        i.nearest_ahead_m = Some(0.2);
        let o = s.apply(&i);
        assert_eq!(
            (o.mode, o.reason, o.v_mps, o.omega_radps),
            (Mode::Stop, Reason::ObstacleInStopDistance, 0.0, 0.0)
        );
        assert_eq!(o.flags, SafetyFlags::STOP_OBSTACLE);
        // turning on the spot is not travel towards it
        i.v_mps = 0.0;
        let o = s.apply(&i);
        assert_eq!((o.mode, o.omega_radps), (Mode::Track, 0.3));
        i.v_mps = 0.04;
        i.nearest_ahead_m = Some(0.21);
        assert_eq!(s.apply(&i).mode, Mode::Track);
        // While avoiding, the stop keeps the planner's (limited) yaw rate: it turns on the spot.
        i.nearest_ahead_m = Some(0.2);
        i.decision.mode = Mode::Avoid;
        i.omega_radps = 9.0;
        let o = s.apply(&i);
        assert_eq!(
            (o.mode, o.reason, o.v_mps, o.omega_radps),
            (Mode::Stop, Reason::ObstacleInStopDistance, 0.0, 1.5)
        );
        assert!(o.flags.contains(SafetyFlags::STOP_OBSTACLE));
        assert!(o.flags.contains(SafetyFlags::YAW_RATE_LIMITED));
    }

    #[test]
    fn stale_scan_stops_even_with_a_good_camera() {
        let cfg = SafetyConfig::default();
        let mut s = Safety::new(&Config::default());
        let mut i = input(0.05, 0.0);
        i.scan_age_s = Some(cfg.scan_timeout_s);
        assert_eq!(s.apply(&i).mode, Mode::Track, "at the timeout still fresh");
        i.scan_age_s = Some(cfg.scan_timeout_s + 1e-6);
        let o = s.apply(&i);
        assert_eq!(
            (o.mode, o.reason, o.v_mps),
            (Mode::Stop, Reason::ScanStale, 0.0)
        );
        assert_eq!(o.flags, SafetyFlags::STOP_SCAN_STALE);
        i.scan_age_s = None;
        i.camera_age_s = None;
        let o = s.apply(&i);
        assert_eq!(
            o.flags,
            SafetyFlags(SafetyFlags::STOP_SCAN_STALE.0 | SafetyFlags::STOP_CAMERA_STALE.0)
        );
    }

    #[test]
    fn arbiter_stop_and_input_fault_are_reported() {
        let mut s = Safety::new(&Config::default());
        let mut i = input(0.1, 0.0);
        i.decision = Decision {
            mode: Mode::Stop,
            reason: Reason::CameraStale,
        };
        i.camera_age_s = Some(5.0);
        let o = s.apply(&i);
        assert_eq!((o.mode, o.reason), (Mode::Stop, Reason::CameraStale));
        assert_eq!(o.flags, SafetyFlags::STOP_CAMERA_STALE);
        i.decision.reason = Reason::NoPassableDirection;
        i.camera_age_s = Some(0.0);
        assert_eq!(s.apply(&i).flags, SafetyFlags::STOP_NO_DIRECTION);
        i.input_fault = true;
        let o = s.apply(&i);
        assert_eq!((o.mode, o.reason), (Mode::Fault, Reason::InvalidInput));
        assert!(o.flags.contains(SafetyFlags::STOP_INPUT_FAULT));
    }

    #[test]
    fn non_finite_commands_never_leave_the_layer() {
        let mut s = Safety::new(&Config::default());
        let o = s.apply(&input(f64::NAN, f64::INFINITY));
        assert_eq!((o.v_mps, o.omega_radps), (0.0, 0.0));
    }

    #[test]
    fn config_checks_name_fields() {
        let cfg = SafetyConfig {
            scan_timeout_s: 0.0,
            ..SafetyConfig::default()
        };
        assert_eq!(
            cfg.validate("safety").unwrap_err().to_string(),
            "config: `safety.scan_timeout_s` must be finite and > 0, got 0"
        );
    }
}
