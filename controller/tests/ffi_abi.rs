//! The C ABI's contract at its edges, exercised through the cdylib loaded with libloading:
//! every misuse gets a status code, never undefined behaviour or a panic, and a refused step
//! leaves the caller's outputs untouched.

mod common;

use agrinav_controller::ffi::*;
use common::abi::{Abi, CStep};
use std::ffi::{CStr, c_char};

fn sentinel() -> AgrinavOutputs {
    AgrinavOutputs {
        time_us: -42,
        mode: 77,
        ..AgrinavOutputs::default()
    }
}

fn one_step() -> agrinav_controller::step::recording::RecordedStep {
    common::sequence(1, 90, 16, 12).remove(0)
}

#[test]
fn version_and_status_messages() {
    let abi = Abi::load();
    // SAFETY: static NUL-terminated strings from the library.
    unsafe {
        assert_eq!(
            CStr::from_ptr((abi.version)()).to_str().unwrap(),
            env!("CARGO_PKG_VERSION")
        );
        assert_eq!((abi.abi_version)(), AGRINAV_ABI_VERSION);
        assert_eq!(
            CStr::from_ptr((abi.status_message)(AgrinavStatus::Misaligned as i32))
                .to_str()
                .unwrap(),
            "a pointer is not aligned for its type"
        );
        assert_eq!(
            CStr::from_ptr((abi.status_message)(12345))
                .to_str()
                .unwrap(),
            "unknown status"
        );
    }
}

#[test]
fn create_reports_config_errors_and_null_pointers() {
    let abi = Abi::load();
    let (st, msg) = abi
        .new_controller("[safety]\nstop_distance_m = -1\n")
        .unwrap_err();
    assert_eq!(st, AgrinavStatus::Config);
    assert_eq!(
        msg,
        "config: `safety.stop_distance_m` must be finite and > 0, got -1"
    );
    let (st, msg) = abi.new_controller("[bogus]\n").unwrap_err();
    assert_eq!(st, AgrinavStatus::Config);
    assert!(msg.contains("unknown field `bogus`"), "{msg}");

    let mut h = std::ptr::null_mut();
    // SAFETY: NULL text is refused before anything is read.
    let st = unsafe { (abi.create)(std::ptr::null(), &mut h, std::ptr::null_mut(), 0) };
    assert_eq!(st, AgrinavStatus::NullPointer);
    // SAFETY: NULL out pointer is refused.
    let st = unsafe { (abi.create)(c"".as_ptr(), std::ptr::null_mut(), std::ptr::null_mut(), 0) };
    assert_eq!(st, AgrinavStatus::NullPointer);

    // a short error buffer gets a truncated, NUL-terminated message
    let mut err = [0x55 as c_char; 8];
    // SAFETY: valid text, out pointer and an 8-byte buffer.
    let st = unsafe {
        (abi.create)(
            c"[step]\nperiod_s = 0\n".as_ptr(),
            &mut h,
            err.as_mut_ptr(),
            err.len(),
        )
    };
    assert_eq!(st, AgrinavStatus::Config);
    assert!(h.is_null());
    // SAFETY: the library NUL-terminated it within 8 bytes.
    assert_eq!(
        unsafe { CStr::from_ptr(err.as_ptr()) }.to_str().unwrap(),
        "config:"
    );
}

#[test]
fn step_refuses_contract_violations_and_leaves_outputs_untouched() {
    let abi = Abi::load();
    let h = abi.new_controller("").unwrap();
    let st = one_step();
    let base = CStep::new(&st, 0);
    let mut out = sentinel();
    let check = |c: &CStep, out: &mut AgrinavOutputs, want: AgrinavStatus| {
        let inputs = c.inputs();
        // SAFETY: every pointer is either valid or exactly the violation under test, which the
        // library checks before reading.
        let got = unsafe { (abi.step)(h, &inputs, out) };
        assert_eq!(got, want);
        assert_eq!(
            (out.time_us, out.mode),
            (-42, 77),
            "outputs touched on {want:?}"
        );
    };

    // SAFETY: NULL inputs / outputs are refused.
    unsafe {
        assert_eq!(
            (abi.step)(h, std::ptr::null(), &mut out),
            AgrinavStatus::NullPointer
        );
        assert_eq!(
            (abi.step)(h, &base.inputs(), std::ptr::null_mut()),
            AgrinavStatus::NullPointer
        );
        assert_eq!(
            (abi.step)(std::ptr::null_mut(), &base.inputs(), &mut out),
            AgrinavStatus::NullPointer
        );
    }

    let ranges = st.scan.as_ref().unwrap().0.ranges_m.clone();
    let mut c = CStep::new(&st, 0);
    c.scan.as_mut().unwrap().ranges_m = std::ptr::null();
    check(&c, &mut out, AgrinavStatus::NullPointer);

    let mut c = CStep::new(&st, 0);
    let misaligned = (ranges.as_ptr() as *const u8).wrapping_add(1) as *const f32;
    c.scan.as_mut().unwrap().ranges_m = misaligned;
    c.scan.as_mut().unwrap().ranges_len = ranges.len() - 1;
    check(&c, &mut out, AgrinavStatus::Misaligned);

    let mut c = CStep::new(&st, 0);
    c.scan.as_mut().unwrap().intensities = ranges.as_ptr();
    c.scan.as_mut().unwrap().intensities_len = ranges.len() - 1;
    check(&c, &mut out, AgrinavStatus::InvalidArgument);

    let mut c = CStep::new(&st, 0);
    c.scan.as_mut().unwrap().ranges_len = AGRINAV_MAX_BEAMS + 1;
    check(&c, &mut out, AgrinavStatus::TooLarge);

    let frame = base.frame.unwrap();
    let mut c = CStep::new(&st, 0);
    c.frame.as_mut().unwrap().data_len = frame.data_len - 1;
    check(&c, &mut out, AgrinavStatus::InvalidArgument);

    let mut c = CStep::new(&st, 0);
    c.frame.as_mut().unwrap().pixel_format = 99;
    check(&c, &mut out, AgrinavStatus::InvalidArgument);

    let mut c = CStep::new(&st, 0);
    c.frame.as_mut().unwrap().height = u32::MAX;
    c.frame.as_mut().unwrap().stride_bytes = usize::MAX / 2;
    check(&c, &mut out, AgrinavStatus::TooLarge);

    let mut c = CStep::new(&st, 0);
    c.frame.as_mut().unwrap().data = std::ptr::null();
    check(&c, &mut out, AgrinavStatus::NullPointer);

    // a misaligned inputs struct
    let mut raw = vec![0u8; std::mem::size_of::<AgrinavInputs>() + 8];
    let p = raw.as_mut_ptr().wrapping_add(1) as *const AgrinavInputs;
    // SAFETY: refused for misalignment before being read.
    assert_eq!(
        unsafe { (abi.step)(h, p, &mut out) },
        AgrinavStatus::Misaligned
    );

    // the valid step still works afterwards, and content problems are faults, not statuses
    let inputs = base.inputs();
    // SAFETY: valid handle, inputs and outputs.
    assert_eq!(
        unsafe { (abi.step)(h, &inputs, &mut out) },
        AgrinavStatus::Ok
    );
    assert_eq!(out.time_us, 0);
    let mut c = CStep::new(&st, 100_000);
    c.scan.as_mut().unwrap().angle_increment_rad = -1.0;
    let inputs = c.inputs();
    // SAFETY: valid handle, inputs and outputs.
    assert_eq!(
        unsafe { (abi.step)(h, &inputs, &mut out) },
        AgrinavStatus::Ok
    );
    assert_ne!(out.faults & AGRINAV_FAULT_SCAN_INVALID, 0);
    // SAFETY: live handle destroyed once.
    assert_eq!(unsafe { (abi.destroy)(h) }, AgrinavStatus::Ok);
}

#[test]
fn list_reads_report_counts_and_small_buffers() {
    let abi = Abi::load();
    let h = abi.new_controller("").unwrap();
    let mut n = 99usize;
    // SAFETY: capacity 0 with NULL buffer is the documented way to ask for the count.
    unsafe {
        assert_eq!(
            (abi.obstacles)(h, std::ptr::null_mut(), 0, &mut n),
            AgrinavStatus::Ok
        );
        assert_eq!(n, 0);
        assert_eq!(
            (abi.intervals)(h, std::ptr::null_mut(), 0, std::ptr::null_mut()),
            AgrinavStatus::NullPointer
        );
        assert_eq!(
            (abi.intervals)(h, std::ptr::null_mut(), 3, &mut n),
            AgrinavStatus::NullPointer
        );
        assert_eq!((abi.destroy)(h), AgrinavStatus::Ok);
    }
}

#[cfg(debug_assertions)]
#[test]
fn destroyed_and_foreign_handles_are_refused_in_debug_builds() {
    let abi = Abi::load();
    let h = abi.new_controller("").unwrap();
    let st = one_step();
    let c = CStep::new(&st, 0);
    let inputs = c.inputs();
    let mut out = sentinel();
    // SAFETY: debug builds keep destroyed handles' memory and check a registry before any read.
    unsafe {
        assert_eq!((abi.destroy)(h), AgrinavStatus::Ok);
        assert_eq!(
            (abi.step)(h, &inputs, &mut out),
            AgrinavStatus::InvalidHandle
        );
        assert_eq!((abi.reset)(h), AgrinavStatus::InvalidHandle);
        assert_eq!((abi.destroy)(h), AgrinavStatus::InvalidHandle);
        let mut n = 0;
        assert_eq!(
            (abi.obstacles)(h, std::ptr::null_mut(), 0, &mut n),
            AgrinavStatus::InvalidHandle
        );
        let mut foreign = [0u64; 16];
        let fake = foreign.as_mut_ptr() as *mut AgrinavController;
        assert_eq!(
            (abi.step)(fake, &inputs, &mut out),
            AgrinavStatus::InvalidHandle
        );
        let odd = (foreign.as_mut_ptr() as *mut u8).wrapping_add(3) as *mut AgrinavController;
        assert_eq!((abi.reset)(odd), AgrinavStatus::Misaligned);
    }
    assert_eq!((out.time_us, out.mode), (-42, 77));
}

#[test]
fn reset_through_the_abi_replays_like_new() {
    let abi = Abi::load();
    let steps = common::sequence(40, 90, 16, 12);
    let fresh = common::abi::c_lines(&abi, "", &steps);
    let h = abi.new_controller("").unwrap();
    for st in &steps[..17] {
        let c = CStep::new(st, 0);
        let mut out = AgrinavOutputs::default();
        // SAFETY: valid handle, inputs, outputs.
        assert_eq!(
            unsafe { (abi.step)(h, &c.inputs(), &mut out) },
            AgrinavStatus::Ok
        );
    }
    // SAFETY: valid handle.
    assert_eq!(unsafe { (abi.reset)(h) }, AgrinavStatus::Ok);
    let mut text = String::new();
    for st in &steps {
        let c = CStep::new(st, 0);
        let mut out = AgrinavOutputs::default();
        // SAFETY: valid handle, inputs, outputs.
        assert_eq!(
            unsafe { (abi.step)(h, &c.inputs(), &mut out) },
            AgrinavStatus::Ok
        );
        common::abi::canonical_line(&out, &[], &[], &mut text);
    }
    // SAFETY: destroyed once.
    assert_eq!(unsafe { (abi.destroy)(h) }, AgrinavStatus::Ok);
    // compare without the lists (read separately above): strip list sections from `fresh`
    assert_eq!(text.lines().count(), fresh.lines().count());
    for (a, b) in text.lines().zip(fresh.lines()) {
        assert_eq!(a.split(" obs=").next(), b.split(" obs=").next());
    }
}

#[test]
fn prepare_frame_refuses_misuse_and_leaves_nothing_pending() {
    let abi = Abi::load();
    let h = abi.new_controller("").unwrap();
    let st = one_step();
    let c = CStep::new(&st, 0);
    let frame = c.frame.expect("step 0 has a frame");
    // SAFETY: every pointer is valid or exactly the violation under test.
    unsafe {
        assert_eq!(
            (abi.prepare_frame)(h, std::ptr::null()),
            AgrinavStatus::NullPointer
        );
        assert_eq!(
            (abi.prepare_frame)(std::ptr::null_mut(), &frame),
            AgrinavStatus::NullPointer
        );
        let bad_format = AgrinavFrame {
            pixel_format: 99,
            ..frame
        };
        assert_eq!(
            (abi.prepare_frame)(h, &bad_format),
            AgrinavStatus::InvalidArgument
        );
        let truncated = AgrinavFrame {
            data_len: frame.data_len / 2,
            ..frame
        };
        assert_eq!(
            (abi.prepare_frame)(h, &truncated),
            AgrinavStatus::InvalidArgument
        );
    }
    // Nothing was accepted: a frame-less step sees no camera at all.
    let mut inputs = c.inputs();
    inputs.frame = std::ptr::null();
    let mut out = AgrinavOutputs::default();
    // SAFETY: live handle, valid inputs and outputs.
    assert_eq!(
        unsafe { (abi.step)(h, &inputs, &mut out) },
        AgrinavStatus::Ok
    );
    assert_ne!(out.faults & AGRINAV_FAULT_CAMERA_MISSING, 0);
    // A good frame prepared now reaches the next step.
    // SAFETY: live handle, frame pointing into `c`.
    assert_eq!(unsafe { (abi.prepare_frame)(h, &frame) }, AgrinavStatus::Ok);
    inputs.time_us += 100_000;
    // SAFETY: as above.
    assert_eq!(
        unsafe { (abi.step)(h, &inputs, &mut out) },
        AgrinavStatus::Ok
    );
    assert_eq!(out.faults & AGRINAV_FAULT_CAMERA_MISSING, 0);
    // SAFETY: live handle, destroyed once.
    assert_eq!(unsafe { (abi.destroy)(h) }, AgrinavStatus::Ok);
}
