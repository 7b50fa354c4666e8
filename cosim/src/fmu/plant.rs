//! The co-simulation plant as an FMU model: the robot, its world and its sensors
//! ([`PlantRig`], the same unit `agrinav sim` runs), with output ports named like the controller
//! FMU's inputs so a master can wire `plant.*` to `controller.*` by name, and the wheel-speed
//! inputs named like the controller's outputs. No plant logic lives here; this file moves values
//! between the rig and the FMI value stores.
//!
//! Port list (FMI 2.0; FMI 3.0 differs where noted):
//! - parameters: `scenario` (String, fixed: a built-in scenario name or a whole scenario TOML),
//!   `seed` (Integer, fixed: noise seed, −1 = the scenario's own `seed`).
//! - inputs: `wheel.left`, `wheel.right` (rad/s): the wheel-speed command for the next step.
//! - outputs: `scan.valid` (a LiDAR turn was taken this step), `scan.range[i]` i = 0..N-1
//!   (FMI 3: one `Float64` array `scan.range`), `scan.angle_min`, `scan.angle_increment`;
//!   `odometry.valid`, `odometry.v`, `odometry.yaw_rate`; the camera frame the ASAM OSMP way,
//!   `camera.base.lo`, `camera.base.hi`, `camera.size` (size 0 = no frame this step) (FMI 3: a
//!   `Binary` `camera.frame`), `camera.width`, `camera.height`, `camera.stride`, `camera.format`;
//!   the ground truth `truth.x`, `truth.y`, `truth.heading`, `truth.wheel_left_rpm`,
//!   `truth.wheel_right_rpm`, `truth.clearance`, `truth.lidar_min`, `truth.step`.
//!
//! Timing: after initialisation the outputs are the measurements at the start time; `doStep(t,
//! h)` drives the robot for `h` with the wheel command set for `t` (held for `h / period`
//! scenario periods; `h` must be a whole number of periods) and leaves the measurements at
//! `t + h` in the outputs. Outputs change only in `doStep`: none depends directly on an input.
//!
//! Frame buffer (OSMP): the plant owns two frame buffers and alternates between them, so the
//! address it outputs stays valid and unchanged until the end of its *next* `doStep` — also when
//! a master steps the controller (which reads the frame) and the plant in parallel.

use super::model::{Model, ModelError};
use super::ports::{FmiVersion, PortList, PortSpec, Slot, Start, Variability};
use super::sensor_ports::{SensorPorts, Side, add_sensor_ports};
use super::values::{ByteReader, ByteWriter, Values};
use crate::plant::rig::PlantRig;
use crate::scenario::{BUILTIN, Scenario};
use crate::sim::plant_camera_model;

/// Packaging choices that shape the port list.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Layout {
    /// Beams per scan (N); a scenario's `lidar.beams_per_turn` must match it.
    pub beams: usize,
}

impl Default for Layout {
    fn default() -> Self {
        Layout { beams: 3200 }
    }
}

/// `modelIdentifier` of the plant FMU: the library is `binaries/<platform>/agrinav_plant.so`.
pub const MODEL_IDENTIFIER: &str = "agrinav_plant";

/// The default `scenario` parameter.
pub const DEFAULT_SCENARIO: &str = "six-obstacles";

#[derive(Debug, Clone, Copy)]
struct Ports {
    scenario: Slot,
    seed: Slot,
    wheel: [Slot; 2],
    /// The outputs that feed the controller FMU's inputs, by name.
    s: SensorPorts,
    /// x, y, heading, wheel left rpm, wheel right rpm, clearance, lidar min.
    truth: [Slot; 7],
    truth_step: Slot,
}

fn build(version: FmiVersion, layout: &Layout) -> Result<(PortList, Ports), ModelError> {
    let max = super::controller::MAX_BEAMS;
    if layout.beams == 0 || layout.beams > max {
        return Err(ModelError::Parameter(format!(
            "beams must be in 1..={max}, got {}",
            layout.beams
        )));
    }
    let mut l = PortList::new(version);
    let add = |l: &mut PortList, spec: PortSpec| -> Result<Slot, ModelError> {
        let vr = l.add(spec)?;
        Ok(*l.slot(vr).expect("VR just added"))
    };
    let real = |x: f64| Start::Real(vec![x]);
    let int = |x: i32| Start::Integer(vec![x]);
    let out = PortSpec::output;

    let scenario = add(
        &mut l,
        PortSpec::parameter(
            "scenario",
            Variability::Fixed,
            Start::String(DEFAULT_SCENARIO.into()),
            "Built-in scenario name (track, six-obstacles, orchard) or a whole scenario TOML",
        ),
    )?;
    let seed = add(
        &mut l,
        PortSpec::parameter(
            "seed",
            Variability::Fixed,
            int(-1),
            "Noise seed (-1: the scenario's own seed)",
        ),
    )?;
    let wheel = [
        add(
            &mut l,
            PortSpec::input("wheel.left", real(0.0), "Left wheel speed command").unit("rad/s"),
        )?,
        add(
            &mut l,
            PortSpec::input("wheel.right", real(0.0), "Right wheel speed command").unit("rad/s"),
        )?,
    ];
    let sensors = add_sensor_ports(&mut l, layout.beams, Side::Output)?;
    let truth = [
        add(
            &mut l,
            out("truth.x", real(0.0), "Axle-centre position (world)").unit("m"),
        )?,
        add(
            &mut l,
            out("truth.y", real(0.0), "Axle-centre position (world)").unit("m"),
        )?,
        add(
            &mut l,
            out("truth.heading", real(0.0), "Heading (world, CCW)").unit("rad"),
        )?,
        add(
            &mut l,
            out("truth.wheel_left_rpm", real(0.0), "Actual left wheel speed").unit("r/min"),
        )?,
        add(
            &mut l,
            out(
                "truth.wheel_right_rpm",
                real(0.0),
                "Actual right wheel speed",
            )
            .unit("r/min"),
        )?,
        add(
            &mut l,
            out(
                "truth.clearance",
                real(0.0),
                "Footprint to the nearest obstacle (<= 0: contact)",
            )
            .unit("m"),
        )?,
        add(
            &mut l,
            out(
                "truth.lidar_min",
                real(f64::INFINITY),
                "Shortest valid range of this step's scan (inf: no scan)",
            )
            .unit("m"),
        )?,
    ];
    let truth_step = add(
        &mut l,
        out(
            "truth.step",
            int(0),
            "Scenario periods driven (the step of the outputs)",
        ),
    )?;
    Ok((
        l,
        Ports {
            scenario,
            seed,
            wheel,
            s: sensors,
            truth,
            truth_step,
        },
    ))
}

/// The scenario a `scenario` parameter names: a built-in name, else scenario TOML text.
pub fn scenario_from_parameter(text: &str) -> Result<Scenario, ModelError> {
    let name = text.trim();
    let sc = if BUILTIN.iter().any(|(n, _)| *n == name) {
        Scenario::builtin::<&str>(name, &[])
    } else {
        Scenario::from_toml_str::<&str>(text, &[])
    };
    sc.map_err(|e| ModelError::Parameter(format!("scenario: {e}")))
}

/// The plant model behind `agrinav_plant.fmu`.
pub struct PlantModel {
    layout: Layout,
    p: Ports,
    rig: Option<PlantRig>,
    /// Every wheel command applied since initialisation, one per scenario period: the FMU state
    /// (the rig is rebuilt from the parameters and replays them; plant and sensors are
    /// deterministic for a seed).
    commands: Vec<[f64; 2]>,
    /// The two OSMP frame buffers and the one the outputs point at.
    frames: [Vec<u8>; 2],
    front: usize,
}

impl PlantModel {
    fn make_rig(&self, v: &Values) -> Result<PlantRig, ModelError> {
        let sc = scenario_from_parameter(&v.string[self.p.scenario.offset])?;
        let seed = match v.integer[self.p.seed.offset] {
            -1 => sc.seed,
            s => u64::try_from(s)
                .map_err(|_| ModelError::Parameter(format!("seed must be >= 0 or -1, got {s}")))?,
        };
        if sc.lidar.enabled && sc.lidar.beams_per_turn as usize != self.layout.beams {
            return Err(ModelError::Parameter(format!(
                "scenario `{}` has lidar.beams_per_turn = {} but this FMU was built for {} beams \
                 (agrinav fmu build --plant --beams {})",
                sc.name, sc.lidar.beams_per_turn, self.layout.beams, sc.lidar.beams_per_turn
            )));
        }
        let speed = sc.speeds_mps.first().copied().unwrap_or(0.25);
        let camera = plant_camera_model(&sc, speed)
            .map_err(|e| ModelError::Parameter(format!("scenario `{}`: {e}", sc.name)))?;
        PlantRig::new(&sc, camera, seed)
            .map_err(|e| ModelError::Parameter(format!("scenario `{}`: {e}", sc.name)))
    }

    /// Takes this period's measurements and writes every output.
    fn sense_and_write(&mut self, v: &mut Values) {
        let Some(rig) = self.rig.as_mut() else {
            return;
        };
        rig.sense();
        if let Some(f) = rig.frame() {
            let back = 1 - self.front;
            self.frames[back].clear();
            self.frames[back].extend_from_slice(f.data);
            self.front = back;
        }
        self.write_outputs(v);
    }

    fn write_outputs(&self, v: &mut Values) {
        let (Some(rig), p) = (self.rig.as_ref(), &self.p) else {
            return;
        };
        let scan = rig.scan();
        v.boolean[p.s.scan_valid.offset] = scan.is_some();
        if let Some(s) = scan {
            let out = &mut v.real[p.s.ranges.offset..p.s.ranges.offset + p.s.ranges.len];
            for (o, r) in out.iter_mut().zip(&s.ranges_m) {
                *o = f64::from(*r);
            }
            v.real[p.s.angle_min.offset] = s.angle_min_rad;
            v.real[p.s.angle_inc.offset] = s.angle_increment_rad;
        }
        let odo = rig.odometry();
        v.boolean[p.s.odo_valid.offset] = true;
        v.real[p.s.odo_v.offset] = odo.v_mps;
        v.real[p.s.odo_w.offset] = odo.yaw_rate_radps;
        let frame = rig.frame();
        if let Some((w, h, stride)) = rig.frame_geometry() {
            let to_i32 = |x: usize| i32::try_from(x).unwrap_or(i32::MAX);
            v.integer[p.s.cam_dims[0].offset] = to_i32(w as usize);
            v.integer[p.s.cam_dims[1].offset] = to_i32(h as usize);
            v.integer[p.s.cam_dims[2].offset] = to_i32(stride);
            // The renderer draws RGB8 (code 1 of the controller's pixel formats).
            v.integer[p.s.cam_dims[3].offset] = 1;
        }
        let bytes: &[u8] = if frame.is_some() {
            &self.frames[self.front]
        } else {
            &[]
        };
        if let Some([lo, hi, size]) = p.s.osmp {
            let addr = if bytes.is_empty() {
                0
            } else {
                bytes.as_ptr() as usize as u64
            };
            v.integer[lo.offset] = addr as u32 as i32;
            v.integer[hi.offset] = (addr >> 32) as u32 as i32;
            v.integer[size.offset] = i32::try_from(bytes.len()).unwrap_or(0);
        }
        if let Some(f) = p.s.frame {
            let b = &mut v.binary[f.offset];
            b.clear();
            b.extend_from_slice(bytes);
        }
        let o = rig.observe();
        for (s, x) in p.truth.iter().zip([
            o.pose.x_m,
            o.pose.y_m,
            o.pose.heading_rad,
            o.wheel_rpm[0],
            o.wheel_rpm[1],
            o.clearance_m,
            o.lidar_min_m,
        ]) {
            v.real[s.offset] = x;
        }
        v.integer[p.truth_step.offset] = i32::try_from(rig.steps()).unwrap_or(i32::MAX);
    }

    /// Drives one scenario period with `cmd` and takes the next measurements.
    fn period(&mut self, cmd: [f64; 2], v: &mut Values) {
        if let Some(rig) = self.rig.as_mut() {
            rig.advance(cmd);
            self.commands.push(cmd);
        }
        self.sense_and_write(v);
    }
}

impl Model for PlantModel {
    type Layout = Layout;
    const MODEL_NAME: &'static str = "agrinav_plant";

    fn encode_layout(l: &Layout) -> String {
        format!("b{}", l.beams)
    }

    fn decode_layout(text: &str) -> Option<Layout> {
        Some(Layout {
            beams: text.strip_prefix('b')?.parse().ok()?,
        })
    }

    fn ports(version: FmiVersion, layout: &Layout) -> Result<PortList, ModelError> {
        Ok(build(version, layout)?.0)
    }

    fn new(
        version: FmiVersion,
        layout: &Layout,
        _ports: &PortList,
        _values: &Values,
    ) -> Result<Self, ModelError> {
        let (_, p) = build(version, layout)?;
        Ok(PlantModel {
            layout: *layout,
            p,
            rig: None,
            commands: Vec::new(),
            frames: [Vec::new(), Vec::new()],
            front: 0,
        })
    }

    fn initialize(&mut self, v: &mut Values) -> Result<(), ModelError> {
        self.rig = Some(self.make_rig(v)?);
        self.commands.clear();
        self.sense_and_write(v);
        Ok(())
    }

    fn do_step(&mut self, _t_s: f64, h_s: f64, v: &mut Values) -> Result<(), ModelError> {
        let Some(rig) = self.rig.as_ref() else {
            return Err(ModelError::Input("the plant is not initialised".into()));
        };
        let period = rig.scenario().period_s;
        let n = (h_s / period).round();
        if n < 1.0 || (n * period - h_s).abs() > 1e-9 * h_s.max(1.0) || n > 1e6 {
            return Err(ModelError::StepSize {
                h_s,
                reason: format!(
                    "must be a whole number of the scenario's period {period} s (the plant steps at it)"
                ),
            });
        }
        let cmd = [
            v.real[self.p.wheel[0].offset],
            v.real[self.p.wheel[1].offset],
        ];
        for _ in 0..n as u64 {
            self.period(cmd, v);
        }
        Ok(())
    }

    fn parameters_changed(&mut self, _v: &mut Values) -> Result<(), ModelError> {
        // Both parameters are fixed: nothing can change after initialisation.
        Ok(())
    }

    fn save_state(&self, w: &mut ByteWriter) {
        w.u8(u8::from(self.rig.is_some()));
        w.u64(self.commands.len() as u64);
        for c in &self.commands {
            w.f64(c[0]);
            w.f64(c[1]);
        }
    }

    fn restore_state(
        &mut self,
        r: &mut ByteReader<'_>,
        values: &mut Values,
    ) -> Result<(), ModelError> {
        let initialised = r.u8()? != 0;
        let n = r.u64()?;
        if n > (r.rest().len() / 16) as u64 {
            return Err(ModelError::State(super::values::StateError::Corrupt(
                "plant command count",
            )));
        }
        let mut commands = Vec::with_capacity(n as usize);
        for _ in 0..n {
            commands.push([r.f64()?, r.f64()?]);
        }
        if !initialised {
            return Ok(());
        }
        // Rebuild and replay into a scratch copy of the values, then write the outputs of the
        // restored rig (its frame buffers are new: the OSMP address changes).
        let mut scratch = values.clone();
        self.rig = Some(self.make_rig(&scratch)?);
        self.commands.clear();
        self.sense_and_write(&mut scratch);
        for c in commands {
            self.period(c, &mut scratch);
        }
        self.write_outputs(values);
        Ok(())
    }
}

fn packaging(layout: &Layout) -> super::model::Packaging<'static> {
    super::model::Packaging {
        model_name: "agrinav_plant",
        model_identifier: MODEL_IDENTIFIER,
        description: format!(
            "agrinav co-simulation plant: differential-drive robot, orchard world, RPLIDAR S2 ({} beams) and camera models; scenario by parameter",
            layout.beams
        ),
        // The built-in scenarios' period (the paper's 10 samples/s).
        default_step_s: 0.1,
    }
}

/// The plant FMU's `modelDescription.xml` for `version` and `layout`.
pub fn model_description_xml(version: FmiVersion, layout: &Layout) -> Result<String, ModelError> {
    super::model::model_description_of::<PlantModel>(version, layout, &packaging(layout))
}

/// The whole `.fmu` archive around `library` (the `libagrinav_plant.so` cdylib bytes).
pub fn fmu_archive(
    version: FmiVersion,
    layout: &Layout,
    library: &[u8],
) -> Result<Vec<u8>, super::model::BuildError> {
    super::model::fmu_archive_of::<PlantModel>(version, layout, &packaging(layout), library)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fmu::instance::Instance;
    use crate::fmu::model::instantiation_token;

    const SHORT: &str = "six-obstacles";

    fn scenario_text() -> String {
        Scenario::builtin(
            SHORT,
            &[
                "camera.width_px=80",
                "camera.height_px=60",
                "lidar.beams_per_turn=360",
            ],
        )
        .unwrap()
        .to_toml_string()
    }

    fn instance(version: FmiVersion, beams: usize, scenario: &str) -> Instance<PlantModel> {
        let token = instantiation_token::<PlantModel>(version, &Layout { beams }).unwrap();
        let mut i = Instance::<PlantModel>::new("p", version, &token, false, None).unwrap();
        let vr = i.ports.by_name("scenario").unwrap().vr;
        i.set_string("p", &[vr], vec![scenario.to_string()])
            .unwrap();
        i.enter_initialization().unwrap();
        i
    }

    fn real(i: &Instance<PlantModel>, name: &str) -> f64 {
        let s = *i.ports.slot(i.ports.by_name(name).unwrap().vr).unwrap();
        i.values.real[s.offset]
    }

    /// The FMU's outputs are the rig's: the same scenario and commands give the same truth and
    /// scans in a rig driven directly.
    #[test]
    fn outputs_follow_the_rig_and_the_wheel_inputs() {
        let text = scenario_text();
        let mut i = instance(FmiVersion::Fmi2, 360, &text);
        i.exit_initialization().unwrap();
        let sc = Scenario::from_toml_str::<&str>(&text, &[]).unwrap();
        let cam = plant_camera_model(&sc, 0.25).unwrap();
        let mut rig = PlantRig::new(&sc, cam, sc.seed).unwrap();
        rig.sense();
        let wl = i.ports.by_name("wheel.left").unwrap().vr;
        let wr = i.ports.by_name("wheel.right").unwrap().vr;
        for k in 0..5 {
            let cmd = [2.0, 2.5 + f64::from(k)];
            i.set_real("p", &[wl, wr], &cmd).unwrap();
            i.do_step("p", f64::from(k) * 0.1, 0.1).unwrap();
            rig.advance(cmd);
            rig.sense();
            let o = rig.observe();
            assert_eq!(real(&i, "truth.x").to_bits(), o.pose.x_m.to_bits());
            assert_eq!(
                real(&i, "truth.heading").to_bits(),
                o.pose.heading_rad.to_bits()
            );
            assert_eq!(
                real(&i, "truth.lidar_min").to_bits(),
                o.lidar_min_m.to_bits()
            );
            let r0 = real(&i, "scan.range[17]");
            assert_eq!(r0, f64::from(rig.scan().unwrap().ranges_m[17]));
        }
        // Turning left: the heading grew.
        assert!(real(&i, "truth.heading") > 0.0);
    }

    #[test]
    fn step_sizes_that_are_not_whole_periods_are_refused() {
        let mut i = instance(FmiVersion::Fmi2, 360, &scenario_text());
        i.exit_initialization().unwrap();
        let e = i.do_step("p", 0.0, 0.05).unwrap_err().to_string();
        assert!(e.contains("period"), "{e}");
        // Refused before anything changed: a proper step still works, two periods at once too.
        i.do_step("p", 0.0, 0.2).unwrap();
        let s = *i
            .ports
            .slot(i.ports.by_name("truth.step").unwrap().vr)
            .unwrap();
        assert_eq!(i.values.integer[s.offset], 2);
    }

    #[test]
    fn bad_scenarios_and_beam_mismatches_are_refused_with_the_reason() {
        let mut i = instance(FmiVersion::Fmi2, 360, "no-such = [");
        let e = i.exit_initialization().unwrap_err().to_string();
        assert!(e.contains("scenario"), "{e}");
        let mut i = instance(FmiVersion::Fmi2, 720, &scenario_text());
        let e = i.exit_initialization().unwrap_err().to_string();
        assert!(
            e.contains("beams_per_turn = 360") && e.contains("720"),
            "{e}"
        );
    }

    /// A restored FMU state continues exactly like the original, and its frame address points
    /// into the restored instance's own buffer.
    #[test]
    fn fmu_state_round_trips_by_replay() {
        for version in [FmiVersion::Fmi2, FmiVersion::Fmi3] {
            let mut i = instance(version, 360, &scenario_text());
            i.exit_initialization().unwrap();
            let wl = i.ports.by_name("wheel.left").unwrap().vr;
            let wr = i.ports.by_name("wheel.right").unwrap().vr;
            for k in 0..3 {
                i.set_real("p", &[wl, wr], &[3.0, 2.0]).unwrap();
                i.do_step("p", f64::from(k) * 0.1, 0.1).unwrap();
            }
            let snap = i.snapshot();
            let run = |i: &mut Instance<PlantModel>| {
                i.set_real("p", &[wl, wr], &[1.0, 4.0]).unwrap();
                i.do_step("p", 0.3, 0.1).unwrap();
                i.values.real.clone()
            };
            let a = run(&mut i);
            i.restore("SetFMUstate", &snap).unwrap();
            if let Some([lo, hi, size]) = i.model.p.s.osmp {
                let addr = (u64::from(i.values.integer[hi.offset] as u32) << 32)
                    | u64::from(i.values.integer[lo.offset] as u32);
                let front = &i.model.frames[i.model.front];
                assert_eq!(i.values.integer[size.offset] as usize, front.len());
                assert_eq!(addr, front.as_ptr() as u64);
            }
            let b = run(&mut i);
            let same = a.iter().zip(&b).all(|(x, y)| x.to_bits() == y.to_bits());
            assert!(same, "{version:?}: restored run differs");
        }
    }
}
