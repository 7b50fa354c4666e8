//! Shared by the lcm-types integration tests: the test-only generated types, the sample values
//! (mirrored field by field in `peer/driver.c` and `peer/peer.py`), and the peers' locations.
#![allow(dead_code)]

use agrinav_lcm_types::lcm::{agrinav, bot_core};
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;

/// Types generated from `tests/lcm/*.lcm` (every feature of the type language).
pub mod generated {
    include!(concat!(env!("OUT_DIR"), "/lcm_test_types.rs"));
}
pub use generated::lcmtest;

pub fn crate_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// Every `.lcm` file the tests know: the product's and the test-only ones.
pub fn lcm_files() -> Vec<PathBuf> {
    let mut v = Vec::new();
    for dir in ["lcm", "tests/lcm"] {
        for e in std::fs::read_dir(crate_dir().join(dir)).expect("lcm dir") {
            let p = e.expect("dir entry").path();
            if p.extension().is_some_and(|x| x == "lcm") {
                v.push(p);
            }
        }
    }
    v.sort();
    v
}

/// A fresh scratch directory under cargo's target tmpdir.
pub fn scratch(name: &str) -> PathBuf {
    let d = PathBuf::from(env!("CARGO_TARGET_TMPDIR"))
        .join(format!("lcm-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).expect("scratch dir");
    d
}

/// Runs `cmd` with `stdin` as its standard input; it must succeed. Returns its stdout.
pub fn run_with_stdin(cmd: &mut Command, stdin: &[u8]) -> Vec<u8> {
    use std::io::Write;
    use std::process::Stdio;
    let mut child = cmd
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap_or_else(|e| panic!("spawning {cmd:?}: {e}"));
    child
        .stdin
        .take()
        .expect("stdin")
        .write_all(stdin)
        .expect("write stdin");
    let out = child.wait_with_output().expect("wait");
    assert!(
        out.status.success(),
        "{cmd:?} failed ({}):\n{}",
        out.status,
        String::from_utf8_lossy(&out.stderr)
    );
    out.stdout
}

pub fn run_ok(cmd: &mut Command) -> Vec<u8> {
    let out = cmd
        .output()
        .unwrap_or_else(|e| panic!("running {cmd:?}: {e}"));
    assert!(
        out.status.success(),
        "{cmd:?} failed ({}):\n{}",
        out.status,
        String::from_utf8_lossy(&out.stderr)
    );
    out.stdout
}

/// The C peer: lcm-gen -c on every .lcm file, compiled with gcc against liblcm with
/// `tests/peer/driver.c`. Built once per test binary.
pub fn c_driver() -> &'static Path {
    static DRIVER: OnceLock<PathBuf> = OnceLock::new();
    DRIVER.get_or_init(|| {
        let dir = scratch("c-peer");
        run_ok(
            Command::new("lcm-gen")
                .arg("-c")
                .arg("--c-cpath")
                .arg(&dir)
                .arg("--c-hpath")
                .arg(&dir)
                .args(lcm_files()),
        );
        let mut cc = Command::new("gcc");
        cc.arg("-O1")
            .arg("-Wall")
            .arg("-I")
            .arg(&dir)
            .arg("-o")
            .arg(dir.join("driver"));
        cc.arg(crate_dir().join("tests/peer/driver.c"));
        for e in std::fs::read_dir(&dir).expect("c dir") {
            let p = e.expect("entry").path();
            if p.extension().is_some_and(|x| x == "c") {
                cc.arg(p);
            }
        }
        cc.arg("-llcm");
        run_ok(&mut cc);
        dir.join("driver")
    })
}

/// Python with PyPI `lcm` (the project's `.venv`, or `AGRINAV_PYTHON`), and a directory with
/// Debian `lcm-gen -p` output for every .lcm file.
pub fn python_peer() -> (PathBuf, &'static Path) {
    static TYPES: OnceLock<PathBuf> = OnceLock::new();
    let py = std::env::var_os("AGRINAV_PYTHON")
        .map(PathBuf::from)
        .unwrap_or_else(|| {
            crate_dir()
                .parent()
                .expect("workspace")
                .join(".venv/bin/python")
        });
    assert!(
        py.exists(),
        "{} missing: create the venv (scripts/test.sh does)",
        py.display()
    );
    let types = TYPES.get_or_init(|| {
        let dir = scratch("py-peer");
        run_ok(
            Command::new("lcm-gen")
                .arg("-p")
                .arg("--ppath")
                .arg(&dir)
                .args(lcm_files()),
        );
        dir
    });
    (py, types)
}

// ---- sample values (the same values are written out in driver.c and peer.py) ----

pub fn planar_lidar() -> bot_core::planar_lidar_t {
    bot_core::planar_lidar_t {
        utime: 1_700_000_000_123_456,
        nranges: 5,
        ranges: (0..5).map(|i| 0.5 + 0.25 * i as f32).collect(),
        nintensities: 5,
        intensities: (0..5).map(|i| 10.0 * i as f32).collect(),
        rad0: -2.25,
        radstep: 0.007_812_5,
    }
}

pub fn image() -> bot_core::image_t {
    bot_core::image_t {
        utime: 42,
        width: 4,
        height: 2,
        row_stride: 12,
        pixelformat: bot_core::image_t::PIXEL_FORMAT_RGB,
        size: 24,
        data: (0..24).map(|i| ((i * 7) & 0xff) as u8).collect(),
        nmetadata: 2,
        metadata: vec![
            bot_core::image_metadata_t {
                key: "exposure".into(),
                n: 2,
                value: vec![1, 2],
            },
            bot_core::image_metadata_t {
                key: String::new(),
                n: 0,
                value: vec![],
            },
        ],
    }
}

pub fn drive_command() -> agrinav::drive_command_t {
    agrinav::drive_command_t {
        utime: 123,
        v_mps: 0.25,
        omega_radps: -0.5,
        left_wheel_radps: 1.5,
        right_wheel_radps: 2.5,
        left_wheel_rpm: 14.25,
        right_wheel_rpm: 23.875,
        mode: agrinav::drive_command_t::MODE_AVOID,
    }
}

pub fn status() -> agrinav::status_t {
    agrinav::status_t {
        utime: 9,
        mode: 2,
        reason: agrinav::status_t::REASON_SCAN_STALE,
        mode_reason: "scan stale: 0.5 s old".into(),
        input_faults: agrinav::status_t::FAULT_SCAN_STALE | agrinav::status_t::FAULT_CAMERA_MISSING,
        safety_flags: agrinav::status_t::SAFETY_STOP_SCAN_STALE,
        track_found: true,
        lateral_offset_m: -0.125,
        track_angle_rad: 0.0625,
        steps: 1,
        scans_received: 2,
        images_received: 3,
        malformed_scans: 4,
        malformed_images: 5,
        stale_stops: 6,
    }
}

pub fn obstacle_list() -> agrinav::obstacle_list_t {
    agrinav::obstacle_list_t {
        utime: 77,
        scan_utime: 70,
        nobstacles: 2,
        obstacles: vec![
            agrinav::obstacle_t {
                x_m: 1.0,
                y_m: -0.5,
                danger_radius_m: 0.375,
                diameter_m: 0.25,
                point_count: 12,
            },
            agrinav::obstacle_t {
                x_m: 2.5,
                y_m: 0.75,
                danger_radius_m: 0.5,
                diameter_m: 0.5,
                point_count: 30,
            },
        ],
    }
}

pub fn primitives() -> lcmtest::primitives_t {
    lcmtest::primitives_t {
        i8: -5,
        i16: -300,
        i32: -70000,
        i64: -5_000_000_000,
        b: 250,
        f: 3.5,
        d: -1e-300,
        s: "héllo".into(),
        flag: true,
    }
}

pub fn arrays() -> lcmtest::arrays_t {
    use lcmtest::inner::point_t;
    lcmtest::arrays_t {
        n: 2,
        m: 3,
        k: 1,
        fixed2: [
            [1.0 / 8.0, 2.0 / 8.0, 3.0 / 8.0],
            [4.0 / 8.0, 5.0 / 8.0, 6.0 / 8.0],
        ],
        var: vec![0.5, -0.5],
        mixed: vec![[1, -1], [2, -2]],
        mixed2: [vec![1, 2, 3], vec![4, 5, 6]],
        vv: vec![vec![-1, -2, -3], vec![-4, -5, -6]],
        names: vec!["a".into(), String::new(), "xyz".into()],
        bits: vec![true],
        prims: [lcmtest::primitives_t::default(), primitives()],
        meta: vec![bot_core::image_metadata_t {
            key: "k".into(),
            n: 1,
            value: vec![9],
        }],
        pts: (0..2)
            .map(|i| {
                [0, 1].map(|j| point_t {
                    xy: [f64::from(i), f64::from(j)],
                    r#type: i * 2 + j,
                })
            })
            .collect(),
        a: 1,
        b: [2, 3, 4],
        c: 5,
    }
}

pub fn tree() -> lcmtest::tree_t {
    let leaf = |l: &str| lcmtest::tree_t {
        label: l.into(),
        nchildren: 0,
        children: vec![],
    };
    lcmtest::tree_t {
        label: "root".into(),
        nchildren: 2,
        children: vec![
            lcmtest::tree_t {
                label: "a".into(),
                nchildren: 1,
                children: vec![leaf("a1")],
            },
            leaf("b"),
        ],
    }
}

pub fn point() -> lcmtest::inner::point_t {
    lcmtest::inner::point_t {
        xy: [-1.5, 2.0],
        r#type: 7,
    }
}

/// Every sample: (LCM name, our encoding, our decode-then-re-encode of given bytes).
pub type Sample = (&'static str, Vec<u8>, fn(&[u8]) -> Result<Vec<u8>, String>);

/// lcm-gen's C name of a dotted LCM type name.
pub fn c_name(dotted: &str) -> String {
    dotted.replace('.', "_")
}

fn redo<T: agrinav_lcm_types::lcm::LcmType>(b: &[u8]) -> Result<Vec<u8>, String> {
    let v = T::decode(b).map_err(|e| e.to_string())?;
    v.encode().map_err(|e| e.to_string())
}

pub fn samples() -> Vec<Sample> {
    use agrinav_lcm_types::lcm::LcmType;
    fn enc<T: LcmType>(v: &T) -> Vec<u8> {
        v.encode().expect("sample encodes")
    }
    vec![
        (
            <bot_core::planar_lidar_t>::LCM_NAME,
            enc(&planar_lidar()),
            redo::<bot_core::planar_lidar_t>,
        ),
        (
            <bot_core::image_t>::LCM_NAME,
            enc(&image()),
            redo::<bot_core::image_t>,
        ),
        (
            <agrinav::drive_command_t>::LCM_NAME,
            enc(&drive_command()),
            redo::<agrinav::drive_command_t>,
        ),
        (
            <agrinav::status_t>::LCM_NAME,
            enc(&status()),
            redo::<agrinav::status_t>,
        ),
        (
            <agrinav::obstacle_list_t>::LCM_NAME,
            enc(&obstacle_list()),
            redo::<agrinav::obstacle_list_t>,
        ),
        (
            <lcmtest::primitives_t>::LCM_NAME,
            enc(&primitives()),
            redo::<lcmtest::primitives_t>,
        ),
        (
            <lcmtest::arrays_t>::LCM_NAME,
            enc(&arrays()),
            redo::<lcmtest::arrays_t>,
        ),
        (
            <lcmtest::tree_t>::LCM_NAME,
            enc(&tree()),
            redo::<lcmtest::tree_t>,
        ),
        (
            <lcmtest::inner::point_t>::LCM_NAME,
            enc(&point()),
            redo::<lcmtest::inner::point_t>,
        ),
    ]
}
