//! Mode arbiter of §3.3.2: visual track following has priority, LiDAR avoidance takes over when an
//! obstacle comes within the safety threshold ahead (α_rows = 0, Eq. 14), and the robot returns to
//! the track once the way is clear (α_rows = 1, Eq. 18).
//!
//! The paper states the priority but not how the hand-back happens. We add hysteresis in two places
//! so that noise on the threshold cannot make the mode chatter:
//! * distance: avoidance starts at `arbiter.avoid_distance_m` and may end only once the nearest
//!   obstacle ahead is farther than `arbiter.release_distance_m` (>= the start distance);
//! * time: the way must be clear *and* the track seen for `arbiter.reacquire_steps` consecutive
//!   steps before track following resumes, and the track must be missing for
//!   `arbiter.track_lost_steps` consecutive steps before LiDAR takes over for a lost track.
//!
//! The arbiter only chooses who steers. Stopping for safety (stop distance, stale sensors) and
//! the speed/acceleration/yaw-rate limits are the safety layer's job ([`super::safety`]).

use crate::config::{ConfigError, Validate, require_positive};
use serde::{Deserialize, Serialize};

/// Who drives the robot this step, as reported in the step outputs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
#[repr(u32)]
pub enum Mode {
    /// Following the visual guide track (α_rows = 1, Eq. 18).
    Track = 0,
    /// LiDAR obstacle avoidance steers (α_rows = 0, Eq. 14).
    Avoid = 1,
    /// Commanded to stand still for a safety reason.
    #[default]
    Stop = 2,
    /// Inputs were unusable (malformed, or time ran backwards); standing still.
    Fault = 3,
}

/// Why the step chose its mode; one primary reason per step (the safety flags list all of them).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
#[repr(u32)]
pub enum Reason {
    /// Track mode: the guide track is visible and nothing is within the avoidance threshold.
    FollowingTrack = 0,
    /// Avoid mode: an obstacle is within `arbiter.avoid_distance_m` ahead.
    ObstacleAhead = 1,
    /// Avoid mode: the obstacle is behind us, waiting out the re-acquisition hysteresis.
    Reacquiring = 2,
    /// Avoid mode: the track has not been seen for `arbiter.track_lost_steps` steps; LiDAR carries on.
    TrackLost = 3,
    /// Avoid mode: no usable camera frame; LiDAR carries on alone.
    CameraUnavailable = 4,
    /// Stop: an obstacle is inside `safety.stop_distance_m` in the direction of travel.
    ObstacleInStopDistance = 5,
    /// Stop: the LiDAR planner found no passable direction.
    NoPassableDirection = 6,
    /// Stop: no scan newer than `safety.scan_timeout_s` (or none yet).
    #[default]
    ScanStale = 7,
    /// Stop: no camera frame newer than `safety.camera_timeout_s` and no scan can carry on alone.
    CameraStale = 8,
    /// Fault: an input was malformed or time ran backwards (see the input faults).
    InvalidInput = 9,
}

/// What the arbiter needs to know about the latest fresh LiDAR result.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct LidarSummary {
    /// Clearance to the nearest inflated obstacle in the forward corridor (m); `None`: clear.
    pub nearest_ahead_m: Option<f64>,
    /// Direction the planner chose (rad, robot frame, CCW); `None`: nothing passable.
    pub direction_rad: Option<f64>,
}

/// What the arbiter needs to know about the latest fresh camera result.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct VisionSummary {
    /// The guide track was segmented in the frame.
    pub track_found: bool,
}

/// The arbiter's choice for one step.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Decision {
    /// Track, Avoid or Stop (the arbiter never returns Fault).
    pub mode: Mode,
    /// Why.
    pub reason: Reason,
}

/// Arbiter parameters (`[arbiter]`). The paper gives none of them; defaults are ours.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ArbiterConfig {
    /// Obstacle clearance ahead (m) at which LiDAR avoidance takes over: the paper's "safe
    /// threshold" of §3.3.2, which it does not quantify. 0.8 m is ~5 s of travel at 20 r/min.
    pub avoid_distance_m: f64,
    /// Clearance ahead (m) the robot needs before it may return to the track (>= avoid distance).
    pub release_distance_m: f64,
    /// Consecutive clear steps with the track in view before track following resumes.
    pub reacquire_steps: u32,
    /// Consecutive steps without the track before LiDAR takes over for a lost track.
    pub track_lost_steps: u32,
}

impl Default for ArbiterConfig {
    fn default() -> Self {
        ArbiterConfig {
            avoid_distance_m: 0.8,
            release_distance_m: 1.0,
            reacquire_steps: 5,
            track_lost_steps: 3,
        }
    }
}

impl Validate for ArbiterConfig {
    fn validate(&self, prefix: &str) -> Result<(), ConfigError> {
        require_positive(&format!("{prefix}.avoid_distance_m"), self.avoid_distance_m)?;
        require_positive(
            &format!("{prefix}.release_distance_m"),
            self.release_distance_m,
        )?;
        if self.release_distance_m < self.avoid_distance_m {
            return Err(ConfigError::invalid(
                format!("{prefix}.release_distance_m"),
                format!(
                    "must be >= {prefix}.avoid_distance_m ({}), got {}",
                    self.avoid_distance_m, self.release_distance_m
                ),
            ));
        }
        if self.reacquire_steps == 0 {
            return Err(ConfigError::invalid(
                format!("{prefix}.reacquire_steps"),
                "must be >= 1, got 0",
            ));
        }
        if self.track_lost_steps == 0 {
            return Err(ConfigError::invalid(
                format!("{prefix}.track_lost_steps"),
                "must be >= 1, got 0",
            ));
        }
        Ok(())
    }
}

/// The arbiter's memory between steps (serialisable for FMI get/set state).
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize, Default)]
pub struct ArbiterState {
    /// True while LiDAR avoidance holds the wheel (α_rows = 0).
    pub avoiding: bool,
    /// Consecutive steps that met the re-acquisition condition.
    pub clear_steps: u32,
    /// Consecutive steps without the track in view.
    pub track_missing_steps: u32,
}

/// The mode arbiter: call [`Arbiter::decide`] once per step.
#[derive(Debug, Clone, PartialEq)]
pub struct Arbiter {
    cfg: ArbiterConfig,
    /// Between-step memory.
    pub state: ArbiterState,
}

impl Arbiter {
    /// A new arbiter, starting in track following.
    pub fn new(cfg: &ArbiterConfig) -> Self {
        Arbiter {
            cfg: cfg.clone(),
            state: ArbiterState::default(),
        }
    }

    /// Forgets all history (as after power-up).
    pub fn reset(&mut self) {
        self.state = ArbiterState::default();
    }

    /// Chooses who steers this step. `lidar`/`vision` are `None` when that sensor has no fresh,
    /// valid result; the safety layer decides separately whether that forces a stop.
    pub fn decide(
        &mut self,
        lidar: Option<&LidarSummary>,
        vision: Option<&VisionSummary>,
    ) -> Decision {
        let cfg = &self.cfg;
        let st = &mut self.state;
        let track_seen = vision.is_some_and(|v| v.track_found);
        if track_seen {
            st.track_missing_steps = 0;
        } else {
            st.track_missing_steps = st.track_missing_steps.saturating_add(1);
        }
        let Some(lidar) = lidar else {
            // No LiDAR: nobody can avoid. Keep following the track if we can (the safety layer
            // stops the robot once the scan is stale); forget any avoidance in progress.
            st.avoiding = false;
            st.clear_steps = 0;
            return if vision.is_some() {
                Decision {
                    mode: Mode::Track,
                    reason: Reason::FollowingTrack,
                }
            } else {
                Decision {
                    mode: Mode::Stop,
                    reason: Reason::ScanStale,
                }
            };
        };
        let within = |d: f64| lidar.nearest_ahead_m.is_some_and(|n| n <= d);
        if within(cfg.avoid_distance_m) {
            st.avoiding = true;
            st.clear_steps = 0;
        } else if st.avoiding {
            if !within(cfg.release_distance_m) && track_seen {
                st.clear_steps = st.clear_steps.saturating_add(1);
            } else {
                st.clear_steps = 0;
            }
            if st.clear_steps >= cfg.reacquire_steps {
                st.avoiding = false;
                st.clear_steps = 0;
            }
        }
        let (mode, reason) = if st.avoiding {
            if within(cfg.avoid_distance_m) {
                (Mode::Avoid, Reason::ObstacleAhead)
            } else {
                (Mode::Avoid, Reason::Reacquiring)
            }
        } else if vision.is_none() {
            (Mode::Avoid, Reason::CameraUnavailable)
        } else if st.track_missing_steps >= cfg.track_lost_steps {
            (Mode::Avoid, Reason::TrackLost)
        } else {
            // Track seen, or missing for fewer than `track_lost_steps` steps: keep following
            // (the vision result holds the last track estimate).
            (Mode::Track, Reason::FollowingTrack)
        };
        if mode == Mode::Avoid && lidar.direction_rad.is_none() {
            return Decision {
                mode: Mode::Stop,
                reason: if vision.is_none() {
                    Reason::CameraStale
                } else {
                    Reason::NoPassableDirection
                },
            };
        }
        Decision { mode, reason }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn lidar(nearest: Option<f64>) -> LidarSummary {
        LidarSummary {
            nearest_ahead_m: nearest,
            direction_rad: Some(0.1),
        }
    }
    const TRACK: VisionSummary = VisionSummary { track_found: true };
    const NO_TRACK: VisionSummary = VisionSummary { track_found: false };

    #[test]
    fn track_has_priority_when_clear() {
        let mut a = Arbiter::new(&ArbiterConfig::default());
        let d = a.decide(Some(&lidar(None)), Some(&TRACK));
        assert_eq!((d.mode, d.reason), (Mode::Track, Reason::FollowingTrack));
        // an obstacle beyond the threshold does not interrupt track following
        let d = a.decide(Some(&lidar(Some(0.81))), Some(&TRACK));
        assert_eq!(d.mode, Mode::Track);
    }

    #[test]
    fn obstacle_within_threshold_hands_over_to_lidar_immediately() {
        let mut a = Arbiter::new(&ArbiterConfig::default());
        a.decide(Some(&lidar(None)), Some(&TRACK));
        let d = a.decide(Some(&lidar(Some(0.8))), Some(&TRACK));
        assert_eq!((d.mode, d.reason), (Mode::Avoid, Reason::ObstacleAhead));
    }

    #[test]
    fn reacquisition_waits_for_release_distance_and_steps() {
        let cfg = ArbiterConfig::default();
        let mut a = Arbiter::new(&cfg);
        a.decide(Some(&lidar(Some(0.5))), Some(&TRACK));
        // between the two thresholds: still avoiding, never counting
        for _ in 0..20 {
            let d = a.decide(Some(&lidar(Some(0.9))), Some(&TRACK));
            assert_eq!((d.mode, d.reason), (Mode::Avoid, Reason::Reacquiring));
        }
        // clear but the track is not in view: no count either
        for _ in 0..20 {
            assert_eq!(
                a.decide(Some(&lidar(None)), Some(&NO_TRACK)).mode,
                Mode::Avoid
            );
        }
        // clear with the track: exactly reacquire_steps steps later we are back on the track
        for i in 1..=cfg.reacquire_steps {
            let d = a.decide(Some(&lidar(Some(1.5))), Some(&TRACK));
            if i < cfg.reacquire_steps {
                assert_eq!(d.mode, Mode::Avoid, "step {i}");
            } else {
                assert_eq!((d.mode, d.reason), (Mode::Track, Reason::FollowingTrack));
            }
        }
    }

    #[test]
    fn noise_around_the_threshold_does_not_chatter() {
        let mut a = Arbiter::new(&ArbiterConfig::default());
        let mut changes = 0;
        let mut last = a.decide(Some(&lidar(None)), Some(&TRACK)).mode;
        // an obstacle hovering around the threshold, ±0.05 m, for 200 steps
        for k in 0..200 {
            let d = 0.8 + if k % 2 == 0 { 0.05 } else { -0.05 };
            let m = a.decide(Some(&lidar(Some(d))), Some(&TRACK)).mode;
            if m != last {
                changes += 1;
                last = m;
            }
        }
        assert_eq!(changes, 1, "one hand-over to LiDAR, no chatter");
    }

    #[test]
    fn a_single_missed_frame_does_not_leave_the_track() {
        let cfg = ArbiterConfig::default();
        let mut a = Arbiter::new(&cfg);
        a.decide(Some(&lidar(None)), Some(&TRACK));
        for _ in 1..cfg.track_lost_steps {
            assert_eq!(
                a.decide(Some(&lidar(None)), Some(&NO_TRACK)).mode,
                Mode::Track
            );
        }
        let d = a.decide(Some(&lidar(None)), Some(&NO_TRACK));
        assert_eq!((d.mode, d.reason), (Mode::Avoid, Reason::TrackLost));
        assert_eq!(a.decide(Some(&lidar(None)), Some(&TRACK)).mode, Mode::Track);
    }

    #[test]
    fn lidar_carries_on_without_camera_and_stops_without_direction() {
        let mut a = Arbiter::new(&ArbiterConfig::default());
        let d = a.decide(Some(&lidar(None)), None);
        assert_eq!((d.mode, d.reason), (Mode::Avoid, Reason::CameraUnavailable));
        let blocked = LidarSummary {
            nearest_ahead_m: Some(0.3),
            direction_rad: None,
        };
        let d = a.decide(Some(&blocked), None);
        assert_eq!((d.mode, d.reason), (Mode::Stop, Reason::CameraStale));
        let d = a.decide(Some(&blocked), Some(&TRACK));
        assert_eq!(
            (d.mode, d.reason),
            (Mode::Stop, Reason::NoPassableDirection)
        );
    }

    #[test]
    fn no_sensor_at_all_stops() {
        let mut a = Arbiter::new(&ArbiterConfig::default());
        let d = a.decide(None, None);
        assert_eq!((d.mode, d.reason), (Mode::Stop, Reason::ScanStale));
        let d = a.decide(None, Some(&TRACK));
        assert_eq!(d.mode, Mode::Track);
    }

    #[test]
    fn config_checks_name_fields() {
        let cfg = ArbiterConfig {
            release_distance_m: 0.5,
            ..ArbiterConfig::default()
        };
        assert_eq!(
            cfg.validate("arbiter").unwrap_err().to_string(),
            "config: `arbiter.release_distance_m` must be >= arbiter.avoid_distance_m (0.8), got 0.5"
        );
        let cfg = ArbiterConfig {
            reacquire_steps: 0,
            ..ArbiterConfig::default()
        };
        assert_eq!(
            cfg.validate("arbiter").unwrap_err().to_string(),
            "config: `arbiter.reacquire_steps` must be >= 1, got 0"
        );
    }
}
