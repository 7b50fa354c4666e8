//! The plant and its sensors as one stepping unit, without the controller: the robot, its world
//! and the LiDAR and camera models, advanced one scenario period at a time. `agrinav sim`
//! ([`crate::sim::Simulation`]) puts the controller's step between [`PlantRig::sense`] and
//! [`PlantRig::advance`]; the plant FMU ([`crate::fmu::plant`]) puts an FMI master there. Both
//! run this one implementation, so the two paths see the same measurements.
//!
//! One period `k` (time `k·period`): [`PlantRig::sense`] takes the measurements due at the
//! robot's current pose (a LiDAR turn, a camera frame; a scenario fault removes or blinds them),
//! the caller reads them ([`PlantRig::inputs`]) and the ground truth ([`PlantRig::observe`]),
//! and [`PlantRig::advance`] drives the robot for one period with a wheel-speed command.

use super::camera::CameraRenderer;
use super::lidar::Lidar;
use super::robot::{DiffDrive, Pose2};
use super::world::World;
use crate::scenario::{FaultKind, Scenario, ScenarioError};
use agrinav_controller::lidar::{Scan, ScanView};
use agrinav_controller::step::{Inputs, Odometry, ScanInput, SensorPose};
use agrinav_controller::vision::{CameraModel, FrameView};

/// Ground truth at the start of a period, before the robot moves (what the metrics score).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Observation {
    /// Axle-centre pose.
    pub pose: Pose2,
    /// Actual wheel speeds (r/min): left, right.
    pub wheel_rpm: [f64; 2],
    /// Distance from the robot's footprint to the nearest obstacle (m; ≤ 0 = contact).
    pub clearance_m: f64,
    /// Shortest valid range of this period's scan (m; infinite when no scan was taken).
    pub lidar_min_m: f64,
}

/// The plant and its sensors, stepped one scenario period at a time.
pub struct PlantRig {
    scenario: Scenario,
    world: World,
    drive: DiffDrive,
    lidar: Option<Lidar>,
    lidar_pose: SensorPose,
    camera: Option<CameraRenderer>,
    scan: Scan,
    step: u64,
    next_scan_s: f64,
    next_frame_s: f64,
    have_scan: bool,
    have_frame: bool,
}

impl PlantRig {
    /// The plant of `scenario` with noise seed `seed`. `camera` is the camera geometry the
    /// controller is calibrated with (it is scaled to the scenario's frame size); `None` with the
    /// scenario's camera enabled is refused.
    pub fn new(
        scenario: &Scenario,
        camera: Option<CameraModel>,
        seed: u64,
    ) -> Result<Self, ScenarioError> {
        scenario.validate()?;
        let world = scenario.world()?;
        let camera = if scenario.camera.enabled {
            let model = camera.ok_or_else(|| ScenarioError::Invalid {
                field: "camera.enabled".into(),
                reason: "is true but no camera model was given".into(),
            })?;
            Some(CameraRenderer::new(
                model.scaled_to(scenario.camera.width_px, scenario.camera.height_px),
                scenario.camera.noise_sigma,
                seed,
            ))
        } else {
            None
        };
        let st = &scenario.start;
        let p = world.track.point_at(st.station_m);
        let (s, c) = p[2].sin_cos();
        let pose = Pose2 {
            x_m: p[0] - s * st.left_offset_m,
            y_m: p[1] + c * st.left_offset_m,
            heading_rad: agrinav_controller::math::wrap_angle_rad(
                p[2] + st.heading_offset_deg.to_radians(),
            ),
        };
        let drive = DiffDrive::new(scenario.robot.clone(), pose, seed).map_err(|e| {
            ScenarioError::Invalid {
                field: format!("robot.{}", e.field),
                reason: e.reason,
            }
        })?;
        let lidar = if scenario.lidar.enabled {
            Some(
                Lidar::new(scenario.lidar.clone(), seed).map_err(|e| ScenarioError::Invalid {
                    field: format!("lidar.{}", e.field),
                    reason: e.reason,
                })?,
            )
        } else {
            None
        };
        let lp = &scenario.lidar;
        Ok(PlantRig {
            scenario: scenario.clone(),
            world,
            drive,
            lidar,
            lidar_pose: SensorPose {
                x_m: lp.mount_x_m,
                y_m: lp.mount_y_m,
                yaw_rad: lp.mount_yaw_rad,
            },
            camera,
            scan: Scan::default(),
            step: 0,
            next_scan_s: 0.0,
            next_frame_s: 0.0,
            have_scan: false,
            have_frame: false,
        })
    }

    /// The scenario this plant runs.
    pub fn scenario(&self) -> &Scenario {
        &self.scenario
    }

    /// The world the robot drives in.
    pub fn world(&self) -> &World {
        &self.world
    }

    /// Periods driven so far.
    pub fn steps(&self) -> u64 {
        self.step
    }

    /// Time of the current period (s): `steps · period` (no accumulation).
    pub fn time_s(&self) -> f64 {
        self.step as f64 * self.scenario.period_s
    }

    /// Time of the current period (µs), the controller's stamp.
    pub fn time_us(&self) -> i64 {
        (self.time_s() * 1e6).round() as i64
    }

    /// The robot's current pose.
    pub fn pose(&self) -> Pose2 {
        self.drive.pose()
    }

    /// Takes the measurements due this period at the robot's current pose.
    pub fn sense(&mut self) {
        let sc = &self.scenario;
        let t_s = self.time_s();
        let t_us = self.time_us();
        let pose = self.drive.pose();
        let eps = 1e-9;
        self.have_scan = false;
        if let Some(lidar) = self.lidar.as_mut()
            && t_s + eps >= self.next_scan_s
        {
            self.next_scan_s += 1.0 / sc.lidar.rate_hz;
            if !sc.fault_active(FaultKind::LidarOff, t_s) {
                lidar.scan(&self.world, pose, t_us, &mut self.scan);
                if sc.fault_active(FaultKind::LidarBlind, t_s) {
                    self.scan.ranges_m.fill(f32::INFINITY);
                    self.scan.intensities.fill(0.0);
                }
                self.have_scan = true;
            }
        }
        self.have_frame = false;
        if let Some(cam) = self.camera.as_mut()
            && t_s + eps >= self.next_frame_s
        {
            self.next_frame_s += 1.0 / sc.camera.rate_hz;
            if !sc.fault_active(FaultKind::CameraOff, t_s) {
                cam.render(&self.world, pose, sc.lighting_gain(t_s));
                self.have_frame = true;
            }
        }
    }

    /// This period's scan, if one was taken.
    pub fn scan(&self) -> Option<&Scan> {
        self.have_scan.then_some(&self.scan)
    }

    /// Where the LiDAR sits on the robot (the scenario's mount).
    pub fn lidar_pose(&self) -> SensorPose {
        self.lidar_pose
    }

    /// This period's camera frame, if one was taken.
    pub fn frame(&self) -> Option<FrameView<'_>> {
        if !self.have_frame {
            return None;
        }
        let t_us = self.time_us();
        self.camera.as_ref().map(|c| c.frame_view(t_us))
    }

    /// The camera's frame geometry (width, height, stride bytes), when the robot has a camera.
    pub fn frame_geometry(&self) -> Option<(u32, u32, usize)> {
        self.camera.as_ref().map(|c| {
            let v = c.frame_view(0);
            (v.width, v.height, v.stride_bytes)
        })
    }

    /// Encoder odometry over the last period.
    pub fn odometry(&self) -> Odometry {
        let o = self.drive.odometry();
        Odometry {
            v_mps: o[0],
            yaw_rate_radps: o[1],
        }
    }

    /// This period's measurements as the controller's step takes them.
    pub fn inputs(&self) -> Inputs<'_> {
        Inputs {
            time_us: self.time_us(),
            scan: self.scan().map(|s| ScanInput {
                scan: s.view(),
                sensor_pose: Some(self.lidar_pose),
            }),
            frame: self.frame(),
            odometry: Some(self.odometry()),
        }
    }

    /// Ground truth of this period (before [`PlantRig::advance`]).
    pub fn observe(&self) -> Observation {
        let fp = self.drive.footprint_pose();
        let r = &self.scenario.robot;
        let clearance =
            self.world
                .clearance([fp.x_m, fp.y_m], fp.heading_rad, r.length_m, r.width_m);
        let lidar_min_m = match self.scan() {
            Some(scan) => min_valid_range_m(scan) as f64,
            None => f64::INFINITY,
        };
        Observation {
            pose: self.drive.pose(),
            wheel_rpm: self.drive.wheel_rpm(),
            clearance_m: clearance.min_m,
            lidar_min_m,
        }
    }

    /// Drives one period with wheel-speed command `wheel_radps` (left, right; rad/s) and moves
    /// on to the next period. Non-finite commands count as stop (the plant never propagates NaN).
    pub fn advance(&mut self, wheel_radps: [f64; 2]) {
        self.drive.step(wheel_radps, self.scenario.period_s);
        self.step += 1;
    }
}

/// The shortest usable return of `scan` (`f32::INFINITY` when there is none), by the
/// controller's own [`ScanView::is_valid_range`] (branch-free, so the loop over 3200 beams
/// vectorises; a filter + fold cost ~16 instructions per beam).
///
/// [`ScanView::is_valid_range`]: agrinav_controller::lidar::ScanView::is_valid_range
fn min_valid_range_m(scan: &Scan) -> f32 {
    min_valid_range_of(&scan.view())
}

/// [`min_valid_range_m`]'s loop, built for the baseline and for AVX2 (picked at run time: the
/// baseline has no packed 32-bit minimum).
#[multiversion::multiversion(targets("x86_64+avx2"))]
fn min_valid_range_of(view: &ScanView<'_>) -> f32 {
    min_valid_range_portable(view)
}

#[inline(always)]
fn min_valid_range_portable(view: &ScanView<'_>) -> f32 {
    // Positive finite floats order like their bit patterns, so the minimum is an integer
    // minimum (which vectorises; a float min-reduction does not without fast-math).
    let inf_bits = f32::INFINITY.to_bits() as i32;
    let min_bits = view.ranges_m.iter().fold(inf_bits, |m, &r| {
        m.min(if view.is_valid_range(r) {
            r.to_bits() as i32
        } else {
            inf_bits
        })
    });
    f32::from_bits(min_bits as u32)
}

#[cfg(test)]
mod min_range_tests {
    use super::*;

    /// Pinned to the controller's own validity rule on awkward values.
    #[test]
    fn min_valid_range_follows_is_valid_range() {
        let awkward = [
            0.0f32,
            -0.0,
            -1.0,
            f32::NAN,
            f32::INFINITY,
            f32::NEG_INFINITY,
            0.049,
            0.05,
            0.3,
            12.0,
            30.0,
            30.01,
            f32::MIN_POSITIVE,
        ];
        let mut state = 0x9e37_79b9_u32;
        for trial in 0..200 {
            let n = trial % 17;
            let ranges: Vec<f32> = (0..n)
                .map(|_| {
                    state = state.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
                    awkward[(state >> 16) as usize % awkward.len()]
                })
                .collect();
            let lo = if trial % 3 == 0 { 0.0 } else { 0.05 };
            let scan = Scan {
                range_min_m: lo,
                range_max_m: 30.0,
                ranges_m: ranges,
                ..Scan::default()
            };
            let view = scan.view();
            let want = scan
                .ranges_m
                .iter()
                .filter(|r| view.is_valid_range(**r))
                .fold(f64::INFINITY, |m, r| m.min(*r as f64));
            assert_eq!(
                (min_valid_range_m(&scan) as f64).to_bits(),
                want.to_bits(),
                "{:?}",
                scan.ranges_m
            );
            // The baseline build too.
            assert_eq!(
                (min_valid_range_portable(&view) as f64).to_bits(),
                want.to_bits()
            );
        }
    }
}
