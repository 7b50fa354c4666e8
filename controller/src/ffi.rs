//! The C ABI over [`crate::step::Controller`]: what C, C++, Python (ctypes) and the FMU call.
//! The header `controller/include/agrinav.h` is generated from this file alone by cbindgen
//! (`AGRINAV_BLESS=1 cargo test -p agrinav-controller --test ffi_header` rewrites it; the same
//! test fails when the committed header is out of date).
//!
//! Rules of the boundary:
//! * every function returns an [`AgrinavStatus`] (or a plain value) and never unwinds: each entry
//!   point runs under `catch_unwind`; a handle whose step panicked is poisoned and answers
//!   `AGRINAV_STATUS_PANIC` until destroyed;
//! * the caller owns every buffer: inputs are borrowed for the duration of the call, outputs are
//!   written into caller-provided structs and arrays, error text into a caller-provided buffer;
//! * null pointers, misaligned pointers, lengths that contradict each other and oversized inputs
//!   are refused with a status before anything is read; the step is then not run and the outputs
//!   are left untouched. Problems with the *content* (NaN ranges, a malformed frame header that
//!   still fits its buffer, stale sensors) are not ABI errors: the step runs and reports them in
//!   `faults`, exactly as the Rust API does, so both paths give the same bytes;
//! * a handle is used by one thread at a time. In debug builds every handle is checked against a
//!   registry of live handles, so a destroyed or foreign pointer gives `AGRINAV_STATUS_INVALID_HANDLE`
//!   (destroyed handles keep a few bytes of memory reserved so their address is never reused). In
//!   release builds a magic number catches most such misuse, but passing a destroyed handle is
//!   the caller's bug.

use crate::config::Config;
use crate::lidar::ScanView;
use crate::step::recording::pixel_format_from_code;
use crate::step::{Controller, Inputs, Odometry, Outputs, ScanInput, SensorPose};
use crate::vision::FrameView;
use std::ffi::{CStr, c_char};
use std::panic::{AssertUnwindSafe, catch_unwind};

/// Version of this ABI; bumped on any incompatible change of a struct or function.
pub const AGRINAV_ABI_VERSION: u32 = 1;
/// Most beams a scan may have.
pub const AGRINAV_MAX_BEAMS: usize = 1 << 20;
/// Most bytes a frame may have (64 MiB).
pub const AGRINAV_MAX_FRAME_BYTES: usize = 1 << 26;
/// Longest configuration text (bytes).
pub const AGRINAV_MAX_CONFIG_BYTES: usize = 1 << 20;

/// `mode`: following the visual track.
pub const AGRINAV_MODE_TRACK: u32 = 0;
/// `mode`: LiDAR obstacle avoidance steers.
pub const AGRINAV_MODE_AVOID: u32 = 1;
/// `mode`: standing still for a safety reason.
pub const AGRINAV_MODE_STOP: u32 = 2;
/// `mode`: inputs unusable; standing still.
pub const AGRINAV_MODE_FAULT: u32 = 3;

/// `reason`: see `agrinav_controller::step::Reason` for each value's meaning.
pub const AGRINAV_REASON_FOLLOWING_TRACK: u32 = 0;
/// `reason`: an obstacle is within the avoidance threshold ahead.
pub const AGRINAV_REASON_OBSTACLE_AHEAD: u32 = 1;
/// `reason`: obstacle passed, waiting out the re-acquisition hysteresis.
pub const AGRINAV_REASON_REACQUIRING: u32 = 2;
/// `reason`: the track is lost; LiDAR carries on.
pub const AGRINAV_REASON_TRACK_LOST: u32 = 3;
/// `reason`: no usable camera frame; LiDAR carries on.
pub const AGRINAV_REASON_CAMERA_UNAVAILABLE: u32 = 4;
/// `reason`: an obstacle is inside the stop distance.
pub const AGRINAV_REASON_OBSTACLE_IN_STOP_DISTANCE: u32 = 5;
/// `reason`: no passable direction.
pub const AGRINAV_REASON_NO_PASSABLE_DIRECTION: u32 = 6;
/// `reason`: the scan is stale or missing.
pub const AGRINAV_REASON_SCAN_STALE: u32 = 7;
/// `reason`: the camera is stale and no scan can carry on alone.
pub const AGRINAV_REASON_CAMERA_STALE: u32 = 8;
/// `reason`: an input was malformed or time ran backwards.
pub const AGRINAV_REASON_INVALID_INPUT: u32 = 9;

/// `faults` bit: time ran backwards; the step was not run.
pub const AGRINAV_FAULT_TIME_BACKWARDS: u32 = 1 << 0;
/// `faults` bit: this step's scan was malformed.
pub const AGRINAV_FAULT_SCAN_INVALID: u32 = 1 << 1;
/// `faults` bit: the newest scan is stale.
pub const AGRINAV_FAULT_SCAN_STALE: u32 = 1 << 2;
/// `faults` bit: no scan yet.
pub const AGRINAV_FAULT_SCAN_MISSING: u32 = 1 << 3;
/// `faults` bit: this step's frame was malformed.
pub const AGRINAV_FAULT_CAMERA_INVALID: u32 = 1 << 4;
/// `faults` bit: the newest frame is stale.
pub const AGRINAV_FAULT_CAMERA_STALE: u32 = 1 << 5;
/// `faults` bit: no frame yet.
pub const AGRINAV_FAULT_CAMERA_MISSING: u32 = 1 << 6;
/// `faults` bit: odometry not finite.
pub const AGRINAV_FAULT_ODOMETRY_INVALID: u32 = 1 << 7;
/// `faults` bit: a sensor stamp lies too far in the future.
pub const AGRINAV_FAULT_STAMP_IN_FUTURE: u32 = 1 << 8;

/// `safety` bit: stopped for an obstacle inside the stop distance.
pub const AGRINAV_SAFETY_STOP_OBSTACLE: u32 = 1 << 0;
/// `safety` bit: stopped, scan stale.
pub const AGRINAV_SAFETY_STOP_SCAN_STALE: u32 = 1 << 1;
/// `safety` bit: stopped, camera stale too.
pub const AGRINAV_SAFETY_STOP_CAMERA_STALE: u32 = 1 << 2;
/// `safety` bit: stopped, no passable direction.
pub const AGRINAV_SAFETY_STOP_NO_DIRECTION: u32 = 1 << 3;
/// `safety` bit: stopped, input fault.
pub const AGRINAV_SAFETY_STOP_INPUT_FAULT: u32 = 1 << 4;
/// `safety` bit: speed clamped.
pub const AGRINAV_SAFETY_SPEED_LIMITED: u32 = 1 << 5;
/// `safety` bit: acceleration clamped.
pub const AGRINAV_SAFETY_ACCEL_LIMITED: u32 = 1 << 6;
/// `safety` bit: yaw rate clamped.
pub const AGRINAV_SAFETY_YAW_RATE_LIMITED: u32 = 1 << 7;

/// `pixel_format`: 8-bit gray.
pub const AGRINAV_PIXEL_GRAY8: u32 = 0;
/// `pixel_format`: 8-bit R, G, B.
pub const AGRINAV_PIXEL_RGB8: u32 = 1;
/// `pixel_format`: 8-bit B, G, R.
pub const AGRINAV_PIXEL_BGR8: u32 = 2;
/// `pixel_format`: 8-bit R, G, B, A.
pub const AGRINAV_PIXEL_RGBA8: u32 = 3;
/// `pixel_format`: 8-bit B, G, R, A.
pub const AGRINAV_PIXEL_BGRA8: u32 = 4;

/// Result of every call.
#[repr(i32)]
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum AgrinavStatus {
    /// Success.
    Ok = 0,
    /// A required pointer was NULL.
    NullPointer = 1,
    /// Lengths contradict each other, or a value is not one of its allowed codes.
    InvalidArgument = 2,
    /// A pointer is not aligned for its type.
    Misaligned = 3,
    /// An input exceeds its `AGRINAV_MAX_*` limit.
    TooLarge = 4,
    /// The configuration was rejected; the error buffer says why.
    Config = 5,
    /// The caller's array was too small; the count says how many are needed.
    BufferTooSmall = 6,
    /// The handle is not a live controller (destroyed, or never created).
    InvalidHandle = 7,
    /// The controller panicked (a bug); the handle is poisoned.
    Panic = 8,
}

/// Pose of the LiDAR on the robot (m, rad; robot frame x forward, y left, yaw CCW).
#[repr(C)]
#[derive(Debug, Clone, Copy, Default)]
pub struct AgrinavPose {
    /// Forward offset (m).
    pub x_m: f64,
    /// Leftward offset (m).
    pub y_m: f64,
    /// Yaw of the sensor's x axis (rad, CCW).
    pub yaw_rad: f64,
}

/// A LiDAR scan (`sensor_msgs/LaserScan` conventions) borrowed for one call.
#[repr(C)]
#[derive(Debug, Clone, Copy)]
pub struct AgrinavScan {
    /// Time the scan was taken (µs, caller's epoch).
    pub stamp_us: i64,
    /// Angle of beam 0 (rad, CCW).
    pub angle_min_rad: f64,
    /// Angle between beams (rad).
    pub angle_increment_rad: f64,
    /// Smallest valid range (m).
    pub range_min_m: f32,
    /// Largest valid range (m).
    pub range_max_m: f32,
    /// `ranges_len` ranges (m), 4-byte aligned.
    pub ranges_m: *const f32,
    /// Number of beams (<= AGRINAV_MAX_BEAMS).
    pub ranges_len: usize,
    /// NULL, or `intensities_len` intensities.
    pub intensities: *const f32,
    /// 0, or equal to `ranges_len`.
    pub intensities_len: usize,
    /// 1: `sensor_pose` is where the LiDAR sits on the robot; 0: use the calibrated pose of the
    /// configuration's `[lidar]` section.
    pub has_sensor_pose: u32,
    /// The LiDAR's pose, read when `has_sensor_pose` is 1.
    pub sensor_pose: AgrinavPose,
}

/// A camera frame borrowed for one call.
#[repr(C)]
#[derive(Debug, Clone, Copy)]
pub struct AgrinavFrame {
    /// Exposure time (µs, caller's epoch).
    pub stamp_us: i64,
    /// Width (px).
    pub width: u32,
    /// Height (px).
    pub height: u32,
    /// Bytes from one row to the next.
    pub stride_bytes: usize,
    /// One of the `AGRINAV_PIXEL_*` codes.
    pub pixel_format: u32,
    /// `data_len` pixel bytes.
    pub data: *const u8,
    /// At least `stride_bytes * (height - 1) + width * bytes_per_pixel` (<= AGRINAV_MAX_FRAME_BYTES).
    pub data_len: usize,
}

/// Wheel odometry.
#[repr(C)]
#[derive(Debug, Clone, Copy, Default)]
pub struct AgrinavOdometry {
    /// Forward speed (m/s).
    pub v_mps: f64,
    /// Yaw rate (rad/s, CCW).
    pub yaw_rate_radps: f64,
}

/// One step's inputs; a NULL member means "nothing new this step".
#[repr(C)]
#[derive(Debug, Clone, Copy)]
pub struct AgrinavInputs {
    /// Step time (µs since the caller's epoch), non-decreasing.
    pub time_us: i64,
    /// NULL, or a new scan.
    pub scan: *const AgrinavScan,
    /// NULL, or a new frame.
    pub frame: *const AgrinavFrame,
    /// NULL, or the latest odometry.
    pub odometry: *const AgrinavOdometry,
}

/// One obstacle (robot frame).
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct AgrinavObstacle {
    /// Centre, forward (m).
    pub x_m: f64,
    /// Centre, leftward (m).
    pub y_m: f64,
    /// Danger-circle radius (m).
    pub danger_radius_m: f64,
    /// Largest cluster diameter (m).
    pub diameter_m: f64,
    /// Points in the cluster.
    pub point_count: u32,
}

/// One passable interval (robot frame, CCW from start to end).
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct AgrinavInterval {
    /// First passable direction (rad).
    pub start_rad: f64,
    /// Last passable direction (rad).
    pub end_rad: f64,
}

/// Vision diagnostics of the newest fresh frame.
#[repr(C)]
#[derive(Debug, Clone, Copy, Default)]
pub struct AgrinavVision {
    /// Track pixels after erosion.
    pub track_pixels: u64,
    /// PCLeft (Eq. 26).
    pub pc_left: f64,
    /// PCRight (Eq. 26).
    pub pc_right: f64,
    /// Otsu threshold on H, in [0, 1].
    pub hue_threshold: f64,
    /// Fuzzy speed output (m/s).
    pub v_vis_mps: f64,
    /// Fuzzy angle output (deg).
    pub theta_vis_deg: f64,
    /// Lateral offset from the track centre (m, + left).
    pub lateral_offset_m: f64,
    /// Track direction (rad, robot frame).
    pub track_angle_rad: f64,
    /// 1 when a fresh frame stands behind these numbers.
    pub valid: u32,
    /// 1 when the track was segmented.
    pub track_found: u32,
    /// 1 when the track was projected to the ground (offset and angle are meaningful).
    pub geometry_valid: u32,
}

/// One step's outputs (the obstacle and interval lists are read with `agrinav_obstacles` and
/// `agrinav_intervals`).
#[repr(C)]
#[derive(Debug, Clone, Copy, Default)]
pub struct AgrinavOutputs {
    /// Step time (µs).
    pub time_us: i64,
    /// Forward speed command (m/s).
    pub v_mps: f64,
    /// Yaw-rate command (rad/s, CCW).
    pub omega_radps: f64,
    /// Left wheel (rad/s).
    pub wheel_left_radps: f64,
    /// Right wheel (rad/s).
    pub wheel_right_radps: f64,
    /// Left wheel (r/min).
    pub wheel_left_rpm: f64,
    /// Right wheel (r/min).
    pub wheel_right_rpm: f64,
    /// LiDAR planner direction (rad), valid when `has_lidar_direction` is 1.
    pub lidar_direction_rad: f64,
    /// An `AGRINAV_MODE_*` code.
    pub mode: u32,
    /// An `AGRINAV_REASON_*` code.
    pub reason: u32,
    /// `AGRINAV_FAULT_*` bits.
    pub faults: u32,
    /// `AGRINAV_SAFETY_*` bits.
    pub safety: u32,
    /// 1 when `lidar_direction_rad` holds a direction.
    pub has_lidar_direction: u32,
    /// Obstacles available from `agrinav_obstacles`.
    pub obstacle_count: u32,
    /// Intervals available from `agrinav_intervals`.
    pub interval_count: u32,
    /// Vision diagnostics.
    pub vision: AgrinavVision,
}

const MAGIC_LIVE: u64 = 0x4147_5249_4e41_5631; // "AGRINAV1"
const MAGIC_DEAD: u64 = 0xdead_0000_dead_0000;

/// An opaque controller handle, from `agrinav_create`.
pub struct AgrinavController {
    magic: u64,
    poisoned: bool,
    ctrl: Option<Controller>,
    out: Outputs,
}

#[cfg(debug_assertions)]
mod registry {
    //! Debug builds: addresses of live handles, so stale and foreign pointers are refused
    //! without being dereferenced; destroyed handles' memory is kept so addresses stay unique.
    use std::sync::Mutex;
    pub static LIVE: Mutex<Vec<usize>> = Mutex::new(Vec::new());
    pub static DEAD: Mutex<Vec<usize>> = Mutex::new(Vec::new());

    pub fn is_live(addr: usize) -> bool {
        LIVE.lock().map(|l| l.contains(&addr)).unwrap_or(false)
    }
    pub fn add(addr: usize) {
        if let Ok(mut l) = LIVE.lock() {
            l.push(addr);
        }
    }
    pub fn retire(addr: usize) {
        if let Ok(mut l) = LIVE.lock() {
            l.retain(|&a| a != addr);
        }
        if let Ok(mut d) = DEAD.lock() {
            d.push(addr);
        }
    }
}

fn guard(f: impl FnOnce() -> AgrinavStatus) -> AgrinavStatus {
    catch_unwind(AssertUnwindSafe(f)).unwrap_or(AgrinavStatus::Panic)
}

fn aligned<T>(p: *const T) -> bool {
    (p as usize).is_multiple_of(std::mem::align_of::<T>())
}

/// Checks a handle pointer and borrows it.
///
/// # Safety
/// `p` is NULL or a pointer returned by `agrinav_create` (debug builds also accept destroyed or
/// foreign pointers and refuse them).
unsafe fn handle<'a>(
    p: *const AgrinavController,
) -> Result<&'a mut AgrinavController, AgrinavStatus> {
    if p.is_null() {
        return Err(AgrinavStatus::NullPointer);
    }
    if !aligned(p) {
        return Err(AgrinavStatus::Misaligned);
    }
    #[cfg(debug_assertions)]
    if !registry::is_live(p as usize) {
        return Err(AgrinavStatus::InvalidHandle);
    }
    // SAFETY: non-null, aligned, and (by the caller's contract, checked against the registry in
    // debug builds) a live `Box<AgrinavController>` created by `agrinav_create`; one thread at a time.
    let h = unsafe { &mut *(p as *mut AgrinavController) };
    if h.magic != MAGIC_LIVE {
        return Err(AgrinavStatus::InvalidHandle);
    }
    if h.poisoned || h.ctrl.is_none() {
        return Err(AgrinavStatus::Panic);
    }
    Ok(h)
}

/// Copies `msg` into the caller's buffer, truncated at a UTF-8 boundary and NUL-terminated.
///
/// # Safety
/// `buf` is NULL or valid for `len` bytes of writes.
unsafe fn write_message(buf: *mut c_char, len: usize, msg: &str) {
    if buf.is_null() || len == 0 {
        return;
    }
    let mut n = msg.len().min(len - 1);
    while !msg.is_char_boundary(n) {
        n -= 1;
    }
    // SAFETY: `buf` is valid for `len` >= n + 1 bytes (caller's contract); the source is a
    // distinct Rust string.
    unsafe {
        std::ptr::copy_nonoverlapping(msg.as_ptr(), buf as *mut u8, n);
        *buf.add(n) = 0;
    }
}

/// The library version ("0.1.0"), a static NUL-terminated string.
#[unsafe(no_mangle)]
pub extern "C" fn agrinav_version() -> *const c_char {
    concat!(env!("CARGO_PKG_VERSION"), "\0").as_ptr() as *const c_char
}

/// The ABI version (`AGRINAV_ABI_VERSION` of the library actually loaded).
#[unsafe(no_mangle)]
pub extern "C" fn agrinav_abi_version() -> u32 {
    AGRINAV_ABI_VERSION
}

/// A static NUL-terminated description of an `AgrinavStatus` value ("unknown status" for others).
#[unsafe(no_mangle)]
pub extern "C" fn agrinav_status_message(status: i32) -> *const c_char {
    let s: &'static str = match status {
        0 => "ok\0",
        1 => "a required pointer was NULL\0",
        2 => "lengths contradict each other or a code is unknown\0",
        3 => "a pointer is not aligned for its type\0",
        4 => "an input exceeds its AGRINAV_MAX_* limit\0",
        5 => "the configuration was rejected\0",
        6 => "the caller's array is too small\0",
        7 => "not a live controller handle\0",
        8 => "the controller panicked; destroy the handle\0",
        _ => "unknown status\0",
    };
    s.as_ptr() as *const c_char
}

/// Creates a controller from a NUL-terminated TOML document (`""` gives the paper's defaults).
/// On `AGRINAV_STATUS_CONFIG` the reason (naming the key or field) is written to `error_buf`
/// (NULL allowed), truncated to `error_len - 1` bytes and NUL-terminated.
///
/// # Safety
/// `config_toml` is NULL or a NUL-terminated string; `out` is NULL or valid for one pointer
/// write; `error_buf` is NULL or valid for `error_len` bytes.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn agrinav_create(
    config_toml: *const c_char,
    out: *mut *mut AgrinavController,
    error_buf: *mut c_char,
    error_len: usize,
) -> AgrinavStatus {
    guard(|| {
        if config_toml.is_null() || out.is_null() {
            return AgrinavStatus::NullPointer;
        }
        if !aligned(out) {
            return AgrinavStatus::Misaligned;
        }
        // SAFETY: `out` is non-null and aligned; the caller guarantees it is writable.
        unsafe { out.write(std::ptr::null_mut()) };
        // SAFETY: non-null and NUL-terminated by the caller's contract. We scan at most
        // AGRINAV_MAX_CONFIG_BYTES + 1 bytes before giving up.
        let len = unsafe { bounded_strlen(config_toml, AGRINAV_MAX_CONFIG_BYTES + 1) };
        if len > AGRINAV_MAX_CONFIG_BYTES {
            // SAFETY: caller's contract on error_buf.
            unsafe {
                write_message(
                    error_buf,
                    error_len,
                    "config text exceeds AGRINAV_MAX_CONFIG_BYTES",
                )
            };
            return AgrinavStatus::TooLarge;
        }
        // SAFETY: `len` bytes followed by a NUL were just found at `config_toml`.
        let text = unsafe { CStr::from_ptr(config_toml) };
        let result = text
            .to_str()
            .map_err(|e| format!("config: not UTF-8 ({e})"))
            .and_then(|t| Config::from_toml_str(t).map_err(|e| e.to_string()))
            .and_then(|cfg| Controller::new(cfg).map_err(|e| e.to_string()));
        match result {
            Ok(ctrl) => {
                let h = Box::into_raw(Box::new(AgrinavController {
                    magic: MAGIC_LIVE,
                    poisoned: false,
                    ctrl: Some(ctrl),
                    out: Outputs::default(),
                }));
                #[cfg(debug_assertions)]
                registry::add(h as usize);
                // SAFETY: checked above.
                unsafe { out.write(h) };
                // SAFETY: caller's contract on error_buf.
                unsafe { write_message(error_buf, error_len, "") };
                AgrinavStatus::Ok
            }
            Err(msg) => {
                // SAFETY: caller's contract on error_buf.
                unsafe { write_message(error_buf, error_len, &msg) };
                AgrinavStatus::Config
            }
        }
    })
}

/// Length of a NUL-terminated string, or `limit` if no NUL is found in the first `limit` bytes.
///
/// # Safety
/// `s` points to a NUL-terminated string.
unsafe fn bounded_strlen(s: *const c_char, limit: usize) -> usize {
    let mut n = 0;
    // SAFETY: we stop at the first NUL, which the caller guarantees exists.
    while n < limit && unsafe { *s.add(n) } != 0 {
        n += 1;
    }
    n
}

/// Destroys a controller. Using the handle afterwards gives `AGRINAV_STATUS_INVALID_HANDLE` in
/// debug builds and is undefined in release builds.
///
/// # Safety
/// `ctrl` is NULL or a handle from `agrinav_create` not destroyed before (debug builds refuse
/// destroyed ones).
#[unsafe(no_mangle)]
pub unsafe extern "C" fn agrinav_destroy(ctrl: *mut AgrinavController) -> AgrinavStatus {
    guard(|| {
        // SAFETY: forwarded caller's contract.
        let h = match unsafe { handle(ctrl) } {
            Ok(h) => h,
            Err(AgrinavStatus::Panic) => {
                // poisoned handles can still be destroyed
                // SAFETY: `handle` verified pointer and magic before reporting Panic.
                unsafe { &mut *ctrl }
            }
            Err(e) => return e,
        };
        h.magic = MAGIC_DEAD;
        h.ctrl = None;
        h.out = Outputs::default();
        #[cfg(debug_assertions)]
        {
            // Keep the (now small) allocation so the address is never handed out again.
            registry::retire(ctrl as usize);
        }
        #[cfg(not(debug_assertions))]
        {
            // SAFETY: `ctrl` came from `Box::into_raw` in `agrinav_create` and is freed once.
            drop(unsafe { Box::from_raw(ctrl) });
        }
        AgrinavStatus::Ok
    })
}

/// Forgets all history, as if just created.
///
/// # Safety
/// As for `agrinav_destroy`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn agrinav_reset(ctrl: *mut AgrinavController) -> AgrinavStatus {
    guard(|| {
        // SAFETY: forwarded caller's contract.
        let h = match unsafe { handle(ctrl) } {
            Ok(h) => h,
            Err(e) => return e,
        };
        if let Some(c) = h.ctrl.as_mut() {
            c.reset();
        }
        h.out = Outputs::default();
        AgrinavStatus::Ok
    })
}

/// Builds a borrowed slice from a C pointer and length after checking them.
///
/// # Safety
/// When non-null, `p` is valid for `len` reads of `T` for `'a`.
unsafe fn slice<'a, T>(p: *const T, len: usize, max: usize) -> Result<&'a [T], AgrinavStatus> {
    if len == 0 {
        return Ok(&[]);
    }
    if p.is_null() {
        return Err(AgrinavStatus::NullPointer);
    }
    if !aligned(p) {
        return Err(AgrinavStatus::Misaligned);
    }
    if len > max {
        return Err(AgrinavStatus::TooLarge);
    }
    // SAFETY: non-null, aligned, len <= max (so len * size_of::<T>() is far below isize::MAX),
    // valid for reads by the caller's contract; nothing writes it during the call.
    Ok(unsafe { std::slice::from_raw_parts(p, len) })
}

/// Borrows a C struct pointer that may be NULL.
///
/// # Safety
/// When non-null, `p` is valid for one read of `T`.
unsafe fn opt_ref<'a, T>(p: *const T) -> Result<Option<&'a T>, AgrinavStatus> {
    if p.is_null() {
        return Ok(None);
    }
    if !aligned(p) {
        return Err(AgrinavStatus::Misaligned);
    }
    // SAFETY: non-null, aligned, valid for reads by the caller's contract.
    Ok(Some(unsafe { &*p }))
}

/// Checks a C frame and borrows it as a [`FrameView`].
///
/// # Safety
/// `f.data` valid for `f.data_len` reads for the returned view's lifetime.
unsafe fn convert_frame(f: &AgrinavFrame) -> Result<FrameView<'_>, AgrinavStatus> {
    let format = pixel_format_from_code(f.pixel_format).ok_or(AgrinavStatus::InvalidArgument)?;
    if f.data_len > AGRINAV_MAX_FRAME_BYTES {
        return Err(AgrinavStatus::TooLarge);
    }
    let need = (f.height as usize)
        .checked_sub(1)
        .and_then(|h| h.checked_mul(f.stride_bytes))
        .and_then(|n| n.checked_add(f.width as usize * format.bytes_per_pixel()));
    match need {
        Some(n) if n > AGRINAV_MAX_FRAME_BYTES => return Err(AgrinavStatus::TooLarge),
        Some(n) if n > f.data_len => return Err(AgrinavStatus::InvalidArgument),
        None if f.height > 0 => return Err(AgrinavStatus::TooLarge),
        _ => {}
    }
    // SAFETY: forwarded caller's contract.
    let data = unsafe { slice(f.data, f.data_len, AGRINAV_MAX_FRAME_BYTES) }?;
    Ok(FrameView {
        stamp_us: f.stamp_us,
        width: f.width,
        height: f.height,
        stride_bytes: f.stride_bytes,
        format,
        data,
    })
}

/// Converts C inputs into the Rust step inputs, refusing contract violations.
///
/// # Safety
/// Every non-null pointer in `inp` (and in the structs it points to) is valid as documented.
unsafe fn convert_inputs<'a>(inp: &'a AgrinavInputs) -> Result<Inputs<'a>, AgrinavStatus> {
    // SAFETY: forwarded caller's contract for each pointer.
    let scan = match unsafe { opt_ref(inp.scan) }? {
        None => None,
        Some(s) => {
            if s.intensities_len != 0 && s.intensities_len != s.ranges_len {
                return Err(AgrinavStatus::InvalidArgument);
            }
            // SAFETY: forwarded caller's contract.
            let ranges = unsafe { slice(s.ranges_m, s.ranges_len, AGRINAV_MAX_BEAMS) }?;
            // SAFETY: forwarded caller's contract.
            let intens = unsafe { slice(s.intensities, s.intensities_len, AGRINAV_MAX_BEAMS) }?;
            Some(ScanInput {
                scan: ScanView {
                    stamp_us: s.stamp_us,
                    angle_min_rad: s.angle_min_rad,
                    angle_increment_rad: s.angle_increment_rad,
                    range_min_m: s.range_min_m,
                    range_max_m: s.range_max_m,
                    ranges_m: ranges,
                    intensities: (!intens.is_empty()).then_some(intens),
                },
                sensor_pose: match s.has_sensor_pose {
                    0 => None,
                    1 => Some(SensorPose {
                        x_m: s.sensor_pose.x_m,
                        y_m: s.sensor_pose.y_m,
                        yaw_rad: s.sensor_pose.yaw_rad,
                    }),
                    _ => return Err(AgrinavStatus::InvalidArgument),
                },
            })
        }
    };
    // SAFETY: forwarded caller's contract.
    let frame = match unsafe { opt_ref(inp.frame) }? {
        None => None,
        // SAFETY: forwarded caller's contract.
        Some(f) => Some(unsafe { convert_frame(f) }?),
    };
    // SAFETY: forwarded caller's contract.
    let odometry = unsafe { opt_ref(inp.odometry) }?.map(|o| Odometry {
        v_mps: o.v_mps,
        yaw_rate_radps: o.yaw_rate_radps,
    });
    Ok(Inputs {
        time_us: inp.time_us,
        scan,
        frame,
        odometry,
    })
}

/// The C outputs struct for Rust outputs.
pub fn c_outputs(o: &Outputs) -> AgrinavOutputs {
    let v = &o.vision;
    AgrinavOutputs {
        time_us: o.time_us,
        v_mps: o.v_mps,
        omega_radps: o.omega_radps,
        wheel_left_radps: o.wheel_left_radps,
        wheel_right_radps: o.wheel_right_radps,
        wheel_left_rpm: o.wheel_left_rpm,
        wheel_right_rpm: o.wheel_right_rpm,
        lidar_direction_rad: o.lidar_direction_rad.unwrap_or(0.0),
        mode: o.mode as u32,
        reason: o.reason as u32,
        faults: o.faults.0,
        safety: o.safety.0,
        has_lidar_direction: o.lidar_direction_rad.is_some() as u32,
        obstacle_count: o.obstacles.len() as u32,
        interval_count: o.intervals.len() as u32,
        vision: AgrinavVision {
            valid: v.valid as u32,
            track_found: v.track_found as u32,
            geometry_valid: v.geometry_valid as u32,
            track_pixels: v.track_pixels,
            pc_left: v.pc_left,
            pc_right: v.pc_right,
            hue_threshold: v.hue_threshold,
            v_vis_mps: v.v_vis_mps,
            theta_vis_deg: v.theta_vis_deg,
            lateral_offset_m: v.lateral_offset_m,
            track_angle_rad: v.track_angle_rad,
        },
    }
}

/// Runs one step. On success `outputs` is overwritten; on any other status the step did not run
/// and `outputs` is untouched.
///
/// # Safety
/// `ctrl` as for `agrinav_destroy`; `inputs` and every non-null pointer inside it are valid as
/// their field docs say for the duration of the call; `outputs` is valid for one write.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn agrinav_step(
    ctrl: *mut AgrinavController,
    inputs: *const AgrinavInputs,
    outputs: *mut AgrinavOutputs,
) -> AgrinavStatus {
    guard(|| {
        // SAFETY: forwarded caller's contract.
        let h = match unsafe { handle(ctrl) } {
            Ok(h) => h,
            Err(e) => return e,
        };
        if inputs.is_null() || outputs.is_null() {
            return AgrinavStatus::NullPointer;
        }
        if !aligned(inputs) || !aligned(outputs) {
            return AgrinavStatus::Misaligned;
        }
        // SAFETY: non-null, aligned, readable by the caller's contract.
        let c_in = unsafe { &*inputs };
        // SAFETY: forwarded caller's contract.
        let rust_in = match unsafe { convert_inputs(c_in) } {
            Ok(i) => i,
            Err(e) => return e,
        };
        let Some(c) = h.ctrl.as_mut() else {
            return AgrinavStatus::InvalidHandle;
        };
        // Mark poisoned while stepping: if the step panics, the flag stays set.
        h.poisoned = true;
        c.step_into(&rust_in, &mut h.out);
        h.poisoned = false;
        // SAFETY: non-null, aligned, writable by the caller's contract.
        unsafe { outputs.write(c_outputs(&h.out)) };
        AgrinavStatus::Ok
    })
}

/// Runs the vision pipeline on `frame` now, between steps, and hands its result to the next
/// `agrinav_step` as if the frame had been in that step's inputs (same checks, faults and
/// outputs): call it when a frame arrives so that the step a scan triggers does only the LiDAR
/// work. A later frame replaces an unstepped one; a step with its own frame discards it. The
/// pixels are not kept: `frame->data` need only live for the call.
///
/// # Safety
/// `ctrl` as for `agrinav_destroy`; `frame` valid for reads, its `data` for `data_len` bytes.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn agrinav_prepare_frame(
    ctrl: *mut AgrinavController,
    frame: *const AgrinavFrame,
) -> AgrinavStatus {
    guard(|| {
        // SAFETY: forwarded caller's contract.
        let h = match unsafe { handle(ctrl) } {
            Ok(h) => h,
            Err(e) => return e,
        };
        if frame.is_null() {
            return AgrinavStatus::NullPointer;
        }
        if !aligned(frame) {
            return AgrinavStatus::Misaligned;
        }
        // SAFETY: non-null, aligned, readable by the caller's contract.
        let view = match unsafe { convert_frame(&*frame) } {
            Ok(v) => v,
            Err(e) => return e,
        };
        let Some(c) = h.ctrl.as_mut() else {
            return AgrinavStatus::InvalidHandle;
        };
        h.poisoned = true;
        c.prepare_frame(&view);
        h.poisoned = false;
        AgrinavStatus::Ok
    })
}

/// Copies the latest step's obstacles into `buf` (capacity `capacity`), writing the number
/// available to `*count`. With fewer slots than obstacles the first `capacity` are written and
/// `AGRINAV_STATUS_BUFFER_TOO_SMALL` returned. `buf` may be NULL when `capacity` is 0.
///
/// # Safety
/// `ctrl` as for `agrinav_destroy`; `buf` valid for `capacity` writes; `count` valid for one write.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn agrinav_obstacles(
    ctrl: *const AgrinavController,
    buf: *mut AgrinavObstacle,
    capacity: usize,
    count: *mut usize,
) -> AgrinavStatus {
    guard(|| {
        // SAFETY: forwarded caller's contract.
        let h = match unsafe { handle(ctrl) } {
            Ok(h) => h,
            Err(e) => return e,
        };
        let items = h.out.obstacles.iter().map(|o| AgrinavObstacle {
            x_m: o.x_m,
            y_m: o.y_m,
            danger_radius_m: o.danger_radius_m,
            diameter_m: o.diameter_m,
            point_count: o.point_count,
        });
        // SAFETY: forwarded caller's contract.
        unsafe { copy_out(items, h.out.obstacles.len(), buf, capacity, count) }
    })
}

/// Copies the latest step's passable intervals; same contract as `agrinav_obstacles`.
///
/// # Safety
/// As for `agrinav_obstacles`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn agrinav_intervals(
    ctrl: *const AgrinavController,
    buf: *mut AgrinavInterval,
    capacity: usize,
    count: *mut usize,
) -> AgrinavStatus {
    guard(|| {
        // SAFETY: forwarded caller's contract.
        let h = match unsafe { handle(ctrl) } {
            Ok(h) => h,
            Err(e) => return e,
        };
        let items = h.out.intervals.iter().map(|i| AgrinavInterval {
            start_rad: i.start_rad,
            end_rad: i.end_rad,
        });
        // SAFETY: forwarded caller's contract.
        unsafe { copy_out(items, h.out.intervals.len(), buf, capacity, count) }
    })
}

/// Writes up to `capacity` items to `buf` and the total to `count`.
///
/// # Safety
/// `buf` is NULL or valid for `capacity` writes of `T`; `count` is NULL or valid for one write.
unsafe fn copy_out<T>(
    items: impl Iterator<Item = T>,
    total: usize,
    buf: *mut T,
    capacity: usize,
    count: *mut usize,
) -> AgrinavStatus {
    if count.is_null() || (buf.is_null() && capacity > 0) {
        return AgrinavStatus::NullPointer;
    }
    if !aligned(count) || (!buf.is_null() && !aligned(buf)) {
        return AgrinavStatus::Misaligned;
    }
    for (i, item) in items.take(capacity).enumerate() {
        // SAFETY: i < capacity and `buf` is valid for `capacity` writes.
        unsafe { buf.add(i).write(item) };
    }
    // SAFETY: non-null, aligned, writable by the caller's contract.
    unsafe { count.write(total) };
    if capacity < total {
        AgrinavStatus::BufferTooSmall
    } else {
        AgrinavStatus::Ok
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::step::{InputFaults, Mode, Reason, SafetyFlags};
    use crate::vision::PixelFormat;

    #[test]
    fn c_constants_match_the_rust_codes() {
        let modes = [
            (Mode::Track, AGRINAV_MODE_TRACK),
            (Mode::Avoid, AGRINAV_MODE_AVOID),
            (Mode::Stop, AGRINAV_MODE_STOP),
            (Mode::Fault, AGRINAV_MODE_FAULT),
        ];
        for (m, c) in modes {
            assert_eq!(m as u32, c, "{m:?}");
        }
        let reasons = [
            (Reason::FollowingTrack, AGRINAV_REASON_FOLLOWING_TRACK),
            (Reason::ObstacleAhead, AGRINAV_REASON_OBSTACLE_AHEAD),
            (Reason::Reacquiring, AGRINAV_REASON_REACQUIRING),
            (Reason::TrackLost, AGRINAV_REASON_TRACK_LOST),
            (Reason::CameraUnavailable, AGRINAV_REASON_CAMERA_UNAVAILABLE),
            (
                Reason::ObstacleInStopDistance,
                AGRINAV_REASON_OBSTACLE_IN_STOP_DISTANCE,
            ),
            (
                Reason::NoPassableDirection,
                AGRINAV_REASON_NO_PASSABLE_DIRECTION,
            ),
            (Reason::ScanStale, AGRINAV_REASON_SCAN_STALE),
            (Reason::CameraStale, AGRINAV_REASON_CAMERA_STALE),
            (Reason::InvalidInput, AGRINAV_REASON_INVALID_INPUT),
        ];
        for (r, c) in reasons {
            assert_eq!(r as u32, c, "{r:?}");
        }
        let faults = [
            (InputFaults::TIME_BACKWARDS, AGRINAV_FAULT_TIME_BACKWARDS),
            (InputFaults::SCAN_INVALID, AGRINAV_FAULT_SCAN_INVALID),
            (InputFaults::SCAN_STALE, AGRINAV_FAULT_SCAN_STALE),
            (InputFaults::SCAN_MISSING, AGRINAV_FAULT_SCAN_MISSING),
            (InputFaults::CAMERA_INVALID, AGRINAV_FAULT_CAMERA_INVALID),
            (InputFaults::CAMERA_STALE, AGRINAV_FAULT_CAMERA_STALE),
            (InputFaults::CAMERA_MISSING, AGRINAV_FAULT_CAMERA_MISSING),
            (
                InputFaults::ODOMETRY_INVALID,
                AGRINAV_FAULT_ODOMETRY_INVALID,
            ),
            (InputFaults::STAMP_IN_FUTURE, AGRINAV_FAULT_STAMP_IN_FUTURE),
        ];
        for (f, c) in faults {
            assert_eq!(f.0, c);
        }
        let safety = [
            (SafetyFlags::STOP_OBSTACLE, AGRINAV_SAFETY_STOP_OBSTACLE),
            (SafetyFlags::STOP_SCAN_STALE, AGRINAV_SAFETY_STOP_SCAN_STALE),
            (
                SafetyFlags::STOP_CAMERA_STALE,
                AGRINAV_SAFETY_STOP_CAMERA_STALE,
            ),
            (
                SafetyFlags::STOP_NO_DIRECTION,
                AGRINAV_SAFETY_STOP_NO_DIRECTION,
            ),
            (
                SafetyFlags::STOP_INPUT_FAULT,
                AGRINAV_SAFETY_STOP_INPUT_FAULT,
            ),
            (SafetyFlags::SPEED_LIMITED, AGRINAV_SAFETY_SPEED_LIMITED),
            (SafetyFlags::ACCEL_LIMITED, AGRINAV_SAFETY_ACCEL_LIMITED),
            (
                SafetyFlags::YAW_RATE_LIMITED,
                AGRINAV_SAFETY_YAW_RATE_LIMITED,
            ),
        ];
        for (f, c) in safety {
            assert_eq!(f.0, c);
        }
        let pixels = [
            (PixelFormat::Gray8, AGRINAV_PIXEL_GRAY8),
            (PixelFormat::Rgb8, AGRINAV_PIXEL_RGB8),
            (PixelFormat::Bgr8, AGRINAV_PIXEL_BGR8),
            (PixelFormat::Rgba8, AGRINAV_PIXEL_RGBA8),
            (PixelFormat::Bgra8, AGRINAV_PIXEL_BGRA8),
        ];
        for (p, c) in pixels {
            assert_eq!(p as u32, c);
            assert_eq!(pixel_format_from_code(c), Some(p));
        }
    }
}
