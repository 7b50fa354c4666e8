//! [`Brain`] over agrinav's controller: node inputs -> `step::Inputs`, `Outputs` -> node outputs.

use super::convert::ObstacleMarker;
use super::node::{Brain, MaskView, StepIn, StepOut};
use agrinav_controller::Config;
use agrinav_controller::step::{
    Controller, InputFaults, Inputs, Odometry, Outputs, ScanInput, SensorPose,
};

/// The controller as the ROS node steps it.
#[derive(Debug)]
pub struct ControllerBrain {
    controller: Controller,
    out: Outputs,
    lidar_pose: Option<SensorPose>,
    obstacles: Vec<ObstacleMarker>,
}

impl ControllerBrain {
    /// A brain over a controller built from `cfg`, with the LiDAR mounted at `lidar_pose`
    /// (`None`: the calibrated pose of the config's `[lidar]` section).
    pub fn new(
        cfg: Config,
        lidar_pose: Option<SensorPose>,
    ) -> Result<Self, agrinav_controller::ConfigError> {
        Ok(ControllerBrain {
            controller: Controller::new(cfg)?,
            out: Outputs::default(),
            lidar_pose,
            obstacles: Vec::new(),
        })
    }

    /// The outputs of the last step.
    pub fn outputs(&self) -> &Outputs {
        &self.out
    }
}

impl ControllerBrain {
    /// Steps the controller on `inputs` directly (replay of a step recording; the node's
    /// [`Brain::step`] builds the inputs from messages and comes here).
    pub fn step_inputs(&mut self, inputs: &Inputs<'_>) -> StepOut<'_> {
        self.controller.step_into(inputs, &mut self.out);
        self.obstacles.clear();
        self.obstacles
            .extend(self.out.obstacles.iter().map(|o| ObstacleMarker {
                x_m: o.x_m,
                y_m: o.y_m,
                radius_m: o.danger_radius_m,
            }));
        StepOut {
            linear_mps: self.out.v_mps,
            angular_radps: self.out.omega_radps,
            obstacles: &self.obstacles,
            mask: self.fresh_mask(inputs),
            status: serde_json::to_value(&self.out).unwrap_or(serde_json::Value::Null),
        }
    }
}

impl ControllerBrain {
    /// The controller's eroded track mask, when this step's frame went through the vision
    /// pipeline (not refused as malformed, from the future, or skipped on backwards time).
    fn fresh_mask(&self, inputs: &Inputs<'_>) -> Option<MaskView<'_>> {
        let skipped = InputFaults(
            InputFaults::CAMERA_INVALID.0
                | InputFaults::STAMP_IN_FUTURE.0
                | InputFaults::TIME_BACKWARDS.0,
        );
        if inputs.frame.is_none() || self.out.faults.intersects(skipped) {
            return None;
        }
        let (width, height, data) = self.controller.track_mask()?;
        Some(MaskView {
            width,
            height,
            data,
        })
    }
}

impl Brain for ControllerBrain {
    fn step(&mut self, input: &StepIn<'_>) -> StepOut<'_> {
        let inputs = Inputs {
            time_us: input.time_us,
            scan: input.scan.map(|scan| ScanInput {
                scan,
                sensor_pose: self.lidar_pose,
            }),
            frame: input.frame,
            odometry: input.odom.map(|o| Odometry {
                v_mps: o.v_mps,
                yaw_rate_radps: o.yaw_rate_radps,
            }),
        };
        self.step_inputs(&inputs)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use agrinav_controller::pipeline::vision::packed_frame;
    use agrinav_controller::vision::frame::PixelFormat;

    /// A green band (columns 24..40 of 64) on brown soil, rgb8.
    fn band() -> Vec<u8> {
        let (w, h) = (64usize, 48usize);
        let mut px = Vec::with_capacity(w * h * 3);
        for _ in 0..h {
            for x in 0..w {
                px.extend_from_slice(if (24..40).contains(&x) {
                    &[40, 170, 60]
                } else {
                    &[120, 90, 60]
                });
            }
        }
        px
    }

    #[test]
    fn mask_comes_with_the_step_that_processed_a_frame_only() {
        let mut brain = ControllerBrain::new(Config::default(), None).unwrap();
        let px = band();
        let frame = packed_frame(64, 48, PixelFormat::Rgb8, &px);
        let with = Inputs {
            time_us: 0,
            scan: None,
            frame: Some(frame),
            odometry: None,
        };
        let out = brain.step_inputs(&with);
        let mask = out.mask.expect("a mask for the step with a frame");
        assert_eq!(
            (mask.width, mask.height, mask.data.len()),
            (64, 48, 64 * 48)
        );
        let row = &mask.data[20 * 64..21 * 64];
        assert!(row[..24].iter().chain(&row[40..]).all(|&m| m == 0));
        assert!(row[28..36].iter().all(|&m| m == 1), "{row:?}");
        let without = Inputs {
            time_us: 100_000,
            frame: None,
            ..with
        };
        assert!(brain.step_inputs(&without).mask.is_none());
        let bad = Inputs {
            time_us: 200_000,
            frame: Some(packed_frame(64, 48, PixelFormat::Rgb8, &px[..10])),
            ..with
        };
        assert!(brain.step_inputs(&bad).mask.is_none());
    }
}
