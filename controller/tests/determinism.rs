//! Same config + same input sequence => bit-identical outputs, whatever the path: two fresh Rust
//! controllers, a reset one, one restored from a serialised snapshot half-way, and the C ABI
//! (cdylib loaded with libloading).

mod common;

use agrinav_controller::Config;
use agrinav_controller::step::{Controller, ControllerState, Outputs};

const STEPS: usize = 400;

fn lines_from(
    ctrl: &mut Controller,
    steps: &[agrinav_controller::step::recording::RecordedStep],
) -> String {
    let mut out = Outputs::default();
    let mut text = String::new();
    for st in steps {
        ctrl.step_into(&st.inputs(), &mut out);
        out.write_canonical_line(&mut text);
    }
    text
}

#[test]
fn replays_twice_reset_restore_and_c_abi_give_identical_bytes() {
    let steps = common::sequence(STEPS, 360, 160, 120);
    let first = common::rust_lines(Config::default(), &steps, 1);
    let second = common::rust_lines(Config::default(), &steps, 1);
    assert_eq!(first.lines().count(), STEPS);
    assert!(first == second, "two Rust replays differ");

    // a reset controller behaves like a fresh one
    let mut ctrl = Controller::new(Config::default()).unwrap();
    let _ = lines_from(&mut ctrl, &steps[..137]);
    ctrl.reset();
    assert!(
        lines_from(&mut ctrl, &steps) == first,
        "reset controller differs"
    );

    // snapshot half-way, through JSON, into a fresh controller
    let half = STEPS / 2;
    let mut ctrl = Controller::new(Config::default()).unwrap();
    let head = lines_from(&mut ctrl, &steps[..half]);
    let json = serde_json::to_string(&ctrl.snapshot()).unwrap();
    let state: ControllerState = serde_json::from_str(&json).unwrap();
    let mut restored = Controller::new(Config::default()).unwrap();
    restored.restore(&state);
    let tail = lines_from(&mut restored, &steps[half..]);
    assert!(
        head + &tail == first,
        "snapshot/restore changes the outputs"
    );

    // the C ABI
    let abi = common::abi::Abi::load();
    let c = common::abi::c_lines(&abi, "", &steps);
    assert!(c == first, "C ABI and Rust outputs differ");
}

#[test]
fn outputs_do_not_depend_on_the_outputs_buffer_history() {
    // Reusing one Outputs (warm, with old obstacles) or a fresh one per step: same bytes.
    let steps = common::sequence(120, 360, 64, 48);
    let mut a = Controller::new(Config::default()).unwrap();
    let mut b = Controller::new(Config::default()).unwrap();
    let mut reused = Outputs::default();
    for st in &steps {
        a.step_into(&st.inputs(), &mut reused);
        let fresh = b.step(&st.inputs());
        assert_eq!(reused, fresh);
    }
}

#[test]
fn frames_prepared_between_steps_give_the_same_bytes_as_frames_in_the_inputs() {
    // A message loop hands frames over on arrival (`prepare_frame`) and steps on scans only:
    // the outputs must not differ from giving each frame in its step's inputs.
    let steps = common::sequence(STEPS, 360, 160, 120);
    let first = common::rust_lines(Config::default(), &steps, 1);
    assert!(steps.iter().filter(|s| s.inputs().frame.is_some()).count() > 10);
    let mut ctrl = Controller::new(Config::default()).unwrap();
    let mut out = Outputs::default();
    let mut text = String::new();
    for st in &steps {
        let mut inputs = st.inputs();
        if let Some(frame) = inputs.frame.take() {
            ctrl.prepare_frame(&frame);
        }
        ctrl.step_into(&inputs, &mut out);
        out.write_canonical_line(&mut text);
    }
    assert!(text == first, "prepared frames change the outputs");
    // The same through the C ABI's agrinav_prepare_frame.
    let abi = common::abi::Abi::load();
    let c = common::abi::c_lines_with(&abi, "", &steps, true);
    assert!(c == first, "C ABI prepared frames change the outputs");
}
