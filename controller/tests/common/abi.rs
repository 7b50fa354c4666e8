//! The controller's C ABI, loaded from the cdylib with libloading (as a C host would dlopen it).

use agrinav_controller::ffi::{
    AgrinavController, AgrinavFrame, AgrinavInputs, AgrinavInterval, AgrinavObstacle,
    AgrinavOdometry, AgrinavOutputs, AgrinavPose, AgrinavScan, AgrinavStatus,
};
use agrinav_controller::step::recording::RecordedStep;
use std::ffi::{CStr, CString, c_char};

type Create = unsafe extern "C" fn(
    *const c_char,
    *mut *mut AgrinavController,
    *mut c_char,
    usize,
) -> AgrinavStatus;
type Handle = unsafe extern "C" fn(*mut AgrinavController) -> AgrinavStatus;
type Step = unsafe extern "C" fn(
    *mut AgrinavController,
    *const AgrinavInputs,
    *mut AgrinavOutputs,
) -> AgrinavStatus;
type PrepareFrame =
    unsafe extern "C" fn(*mut AgrinavController, *const AgrinavFrame) -> AgrinavStatus;
type Obstacles = unsafe extern "C" fn(
    *const AgrinavController,
    *mut AgrinavObstacle,
    usize,
    *mut usize,
) -> AgrinavStatus;
type Intervals = unsafe extern "C" fn(
    *const AgrinavController,
    *mut AgrinavInterval,
    usize,
    *mut usize,
) -> AgrinavStatus;

/// The loaded library and its entry points.
pub struct Abi {
    _lib: libloading::Library,
    pub version: unsafe extern "C" fn() -> *const c_char,
    pub abi_version: unsafe extern "C" fn() -> u32,
    pub status_message: unsafe extern "C" fn(i32) -> *const c_char,
    pub create: Create,
    pub destroy: Handle,
    pub reset: Handle,
    pub step: Step,
    pub prepare_frame: PrepareFrame,
    pub obstacles: Obstacles,
    pub intervals: Intervals,
}

impl Abi {
    /// Loads `libagrinav_controller.so` from the target directory.
    pub fn load() -> Abi {
        let path = super::cdylib_path();
        // SAFETY: loading our own library, whose initialisers have no preconditions.
        let lib = unsafe { libloading::Library::new(&path) }.expect("dlopen the cdylib");
        macro_rules! sym {
            ($name:literal) => {
                // SAFETY: the symbol has exactly the type declared by the field it is stored in
                // (the header generated from the same source says so).
                *unsafe { lib.get($name) }.expect(concat!("symbol ", stringify!($name)))
            };
        }
        Abi {
            version: sym!(b"agrinav_version"),
            abi_version: sym!(b"agrinav_abi_version"),
            status_message: sym!(b"agrinav_status_message"),
            create: sym!(b"agrinav_create"),
            destroy: sym!(b"agrinav_destroy"),
            reset: sym!(b"agrinav_reset"),
            step: sym!(b"agrinav_step"),
            prepare_frame: sym!(b"agrinav_prepare_frame"),
            obstacles: sym!(b"agrinav_obstacles"),
            intervals: sym!(b"agrinav_intervals"),
            _lib: lib,
        }
    }

    /// Creates a controller, returning the handle or the status and error text.
    pub fn new_controller(
        &self,
        toml: &str,
    ) -> Result<*mut AgrinavController, (AgrinavStatus, String)> {
        let text = CString::new(toml).unwrap();
        let mut h = std::ptr::null_mut();
        let mut err = [0 as c_char; 512];
        // SAFETY: valid NUL-terminated text, out pointer and error buffer of the given length.
        let st = unsafe { (self.create)(text.as_ptr(), &mut h, err.as_mut_ptr(), err.len()) };
        if st == AgrinavStatus::Ok {
            Ok(h)
        } else {
            // SAFETY: the library NUL-terminates the buffer.
            let msg = unsafe { CStr::from_ptr(err.as_ptr()) };
            Err((st, msg.to_string_lossy().into_owned()))
        }
    }
}

/// C structs borrowing one recorded step (kept alive while the inputs are used).
pub struct CStep {
    pub scan: Option<AgrinavScan>,
    pub frame: Option<AgrinavFrame>,
    pub odometry: Option<AgrinavOdometry>,
    pub time_us: i64,
}

impl CStep {
    /// The C view of a recorded step; times shifted by `shift_us`.
    pub fn new(st: &RecordedStep, shift_us: i64) -> CStep {
        CStep {
            time_us: st.time_us + shift_us,
            scan: st.scan.as_ref().map(|(s, p)| AgrinavScan {
                stamp_us: s.stamp_us + shift_us,
                angle_min_rad: s.angle_min_rad,
                angle_increment_rad: s.angle_increment_rad,
                range_min_m: s.range_min_m,
                range_max_m: s.range_max_m,
                ranges_m: s.ranges_m.as_ptr(),
                ranges_len: s.ranges_m.len(),
                intensities: if s.intensities.is_empty() {
                    std::ptr::null()
                } else {
                    s.intensities.as_ptr()
                },
                intensities_len: s.intensities.len(),
                has_sensor_pose: p.is_some() as u32,
                sensor_pose: p.map_or(AgrinavPose::default(), |p| AgrinavPose {
                    x_m: p.x_m,
                    y_m: p.y_m,
                    yaw_rad: p.yaw_rad,
                }),
            }),
            frame: st.frame.as_ref().map(|f| AgrinavFrame {
                stamp_us: f.stamp_us + shift_us,
                width: f.width,
                height: f.height,
                stride_bytes: f.stride_bytes as usize,
                pixel_format: f.format as u32,
                data: f.data.as_ptr(),
                data_len: f.data.len(),
            }),
            odometry: st.odometry.map(|o| AgrinavOdometry {
                v_mps: o.v_mps,
                yaw_rate_radps: o.yaw_rate_radps,
            }),
        }
    }

    /// The inputs struct pointing into `self`.
    pub fn inputs(&self) -> AgrinavInputs {
        fn ptr<T>(o: &Option<T>) -> *const T {
            o.as_ref().map_or(std::ptr::null(), |v| v as *const T)
        }
        AgrinavInputs {
            time_us: self.time_us,
            scan: ptr(&self.scan),
            frame: ptr(&self.frame),
            odometry: ptr(&self.odometry),
        }
    }
}

/// The canonical line (as `Outputs::write_canonical_line` writes it) from C outputs and lists.
pub fn canonical_line(
    o: &AgrinavOutputs,
    obs: &[AgrinavObstacle],
    iv: &[AgrinavInterval],
    out: &mut String,
) {
    use std::fmt::Write;
    let hex = |out: &mut String, v: f64| {
        let _ = write!(out, " {:016x}", v.to_bits());
    };
    let _ = write!(
        out,
        "t={} mode={} reason={} faults={:x} safety={:x}",
        o.time_us, o.mode, o.reason, o.faults, o.safety
    );
    for v in [
        o.v_mps,
        o.omega_radps,
        o.wheel_left_radps,
        o.wheel_right_radps,
        o.wheel_left_rpm,
        o.wheel_right_rpm,
    ] {
        hex(out, v);
    }
    if o.has_lidar_direction != 0 {
        hex(out, o.lidar_direction_rad);
    } else {
        out.push_str(" -");
    }
    let _ = write!(out, " obs={}", obs.len());
    for b in obs {
        for v in [b.x_m, b.y_m, b.danger_radius_m, b.diameter_m] {
            hex(out, v);
        }
        let _ = write!(out, " {}", b.point_count);
    }
    let _ = write!(out, " int={}", iv.len());
    for i in iv {
        hex(out, i.start_rad);
        hex(out, i.end_rad);
    }
    let v = &o.vision;
    let _ = write!(
        out,
        " vis={} {} {} {}",
        v.valid, v.track_found, v.geometry_valid, v.track_pixels
    );
    for x in [
        v.pc_left,
        v.pc_right,
        v.hue_threshold,
        v.v_vis_mps,
        v.theta_vis_deg,
        v.lateral_offset_m,
        v.track_angle_rad,
    ] {
        hex(out, x);
    }
    out.push('\n');
}

/// Replays `steps` through the C ABI, returning the canonical lines.
pub fn c_lines(abi: &Abi, toml: &str, steps: &[RecordedStep]) -> String {
    c_lines_with(abi, toml, steps, false)
}

/// As [`c_lines`]; with `prepare`, each frame goes through `agrinav_prepare_frame` before its
/// step instead of in the step's inputs.
pub fn c_lines_with(abi: &Abi, toml: &str, steps: &[RecordedStep], prepare: bool) -> String {
    let h = abi.new_controller(toml).expect("config accepted");
    let mut text = String::new();
    let mut obs = vec![AgrinavObstacle::default(); 64];
    let mut iv = vec![AgrinavInterval::default(); 64];
    for st in steps {
        let c = CStep::new(st, 0);
        let mut inputs = c.inputs();
        if prepare && !inputs.frame.is_null() {
            // SAFETY: live handle, frame pointing into `c` (alive).
            let s = unsafe { (abi.prepare_frame)(h, inputs.frame) };
            assert_eq!(s, AgrinavStatus::Ok, "prepare at {}", st.time_us);
            inputs.frame = std::ptr::null();
        }
        let mut out = AgrinavOutputs::default();
        // SAFETY: live handle, inputs pointing into `c` (alive), writable outputs.
        let s = unsafe { (abi.step)(h, &inputs, &mut out) };
        assert_eq!(s, AgrinavStatus::Ok, "step at {}", st.time_us);
        let (mut no, mut ni) = (0usize, 0usize);
        // SAFETY: buffers of the given capacities; count pointers valid.
        unsafe {
            assert_eq!(
                (abi.obstacles)(h, obs.as_mut_ptr(), obs.len(), &mut no),
                AgrinavStatus::Ok
            );
            assert_eq!(
                (abi.intervals)(h, iv.as_mut_ptr(), iv.len(), &mut ni),
                AgrinavStatus::Ok
            );
        }
        canonical_line(&out, &obs[..no], &iv[..ni], &mut text);
    }
    // SAFETY: live handle, destroyed once.
    assert_eq!(unsafe { (abi.destroy)(h) }, AgrinavStatus::Ok);
    text
}
