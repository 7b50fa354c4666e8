//! Pins the exact text of configuration errors: a user reads these, so they must name the key or
//! field at fault. Also pins that the default document round-trips.

use agrinav_controller::Config;

fn err(text: &str) -> String {
    Config::from_toml_str(text).unwrap_err().to_string()
}

#[test]
fn unknown_key_in_a_section_is_named_with_the_keys_it_may_be() {
    assert_eq!(
        err("[safety]\nstop_distance_m = 0.3\nstop_distanse_m = 0.2\n"),
        "config: TOML parse error at line 3, column 1\n  |\n3 | stop_distanse_m = 0.2\n  | \
         ^^^^^^^^^^^^^^^\nunknown field `stop_distanse_m`, expected one of `max_accel_mps2`, \
         `stop_distance_m`, `scan_timeout_s`, `camera_timeout_s`\n"
    );
}

#[test]
fn unknown_section_is_named() {
    let e = err("[safty]\nstop_distance_m = 0.3\n");
    assert!(
        e.starts_with("config: TOML parse error at line 1, column 2\n"),
        "{e}"
    );
    assert!(e.contains("unknown field `safty`, expected one of "), "{e}");
}

#[test]
fn unknown_override_key_is_named() {
    let e = Config::default()
        .with_overrides(&["safety.stop_distanse_m=0.3"])
        .unwrap_err()
        .to_string();
    assert_eq!(
        e,
        "config override `safety.stop_distanse_m=0.3`: unknown key `safety.stop_distanse_m`"
    );
}

#[test]
fn zero_period_names_the_field() {
    assert_eq!(
        err("[step]\nperiod_s = 0.0\n"),
        "config: `step.period_s` must be finite and > 0, got 0"
    );
    let e = Config::default()
        .with_overrides(&["step.period_s=-0.1"])
        .unwrap_err()
        .to_string();
    assert_eq!(
        e,
        "config: `step.period_s` must be finite and > 0, got -0.1"
    );
}

#[test]
fn negative_stop_distance_and_inverted_hysteresis_name_the_field() {
    assert_eq!(
        err("[safety]\nstop_distance_m = -0.2\n"),
        "config: `safety.stop_distance_m` must be finite and > 0, got -0.2"
    );
    assert_eq!(
        err("[arbiter]\navoid_distance_m = 1.5\n"),
        "config: `arbiter.release_distance_m` must be >= arbiter.avoid_distance_m (1.5), got 1"
    );
}

#[test]
fn wrong_type_names_the_key() {
    let e = err("[step]\nperiod_s = \"fast\"\n");
    assert!(e.contains("period_s"), "{e}");
    assert!(
        e.contains("invalid type: string \"fast\", expected f64"),
        "{e}"
    );
}

#[test]
fn default_document_round_trips() {
    let text = Config::default().to_toml_string();
    let back = Config::from_toml_str(&text).expect("default config parses");
    assert_eq!(back, Config::default());
    assert_eq!(back.to_toml_string(), text);
    for section in ["[arbiter]", "[safety]", "[step]"] {
        assert!(text.contains(section), "{section} missing from\n{text}");
    }
    assert!(text.contains("period_s = 0.1"), "{text}");
    assert!(text.contains("stop_distance_m = 0.2"), "{text}");
}

#[test]
fn negative_widths_name_the_field() {
    assert_eq!(
        err("[control]\nrobot_width_m = -0.45\n"),
        "config: `control.robot_width_m` must be finite and > 0, got -0.45"
    );
    assert_eq!(
        err("[vision]\ntrack_width_m = -0.35\n"),
        "config: `vision.track_width_m` must be finite and > 0, got -0.35"
    );
}

#[test]
fn mean_window_larger_than_the_frame_names_the_field() {
    assert_eq!(
        err("[vision]\nmean_window_px = 101\n[vision.camera]\nwidth_px = 160\nheight_px = 90\n"),
        "config: `vision.mean_window_px` must fit in the 160x90 px camera frame, got 101"
    );
}
