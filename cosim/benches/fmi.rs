//! doStep overhead of the controller FMU over the direct Rust step, at 720 beams.
//!
//! Three paths run the same controller on the same inputs: `Controller::step_into` directly;
//! the FMI 2.0 shell (fmi2SetReal of 720 ranges + 2 odometry values, fmi2SetBoolean of the two
//! valid flags, fmi2DoStep, fmi2GetReal of 6 command values, fmi2GetInteger of mode/reason/
//! faults/safety); and the FMI 3.0 shell (one fmi3SetFloat64 of the range array, the same
//! scalars). The shells are called in-process through the same generic functions the exported
//! symbols forward to, so the only thing missing against a dlopen'd FMU is one indirect call.
//! Overhead = FMU path - direct path. A second pass times single steps for median and p99.
//!
//!   cargo bench -p agrinav-cosim --bench fmi

use agrinav_controller::Config;
use agrinav_controller::lidar::ScanView;
use agrinav_controller::step::{Controller, Inputs, Odometry, Outputs, ScanInput};
use agrinav_cosim::fmu::controller::{ControllerModel, Layout};
use agrinav_cosim::fmu::model::{Model, instantiation_token};
use agrinav_cosim::fmu::ports::FmiVersion;
use agrinav_cosim::fmu::{fmi2, fmi3};
use criterion::{Criterion, criterion_group};
use std::ffi::{CString, c_void};
use std::hint::black_box;
use std::time::Instant;

const BEAMS: usize = 720;
const H_S: f64 = 0.1;
const SCALARS: [&str; 4] = [
    "scan.angle_min",
    "scan.angle_increment",
    "odometry.v",
    "odometry.yaw_rate",
];
const BOOLS: [&str; 2] = ["scan.valid", "odometry.valid"];
const OUT_REAL: [&str; 6] = [
    "v",
    "omega",
    "wheel.left",
    "wheel.right",
    "wheel.left_rpm",
    "wheel.right_rpm",
];
const OUT_INT: [&str; 4] = ["mode", "reason", "faults", "safety"];

fn ranges(k: usize) -> Vec<f32> {
    (0..BEAMS)
        .map(|i| {
            let a = -std::f64::consts::PI + i as f64 * std::f64::consts::TAU / BEAMS as f64;
            let d = if a.abs() < 0.15 {
                1.5 + 0.01 * (k % 10) as f64
            } else {
                4.0 + a.cos()
            };
            d as f32
        })
        .collect()
}

struct Fmu2 {
    c: *mut c_void,
    range_vrs: Vec<u32>,
    scalar_vrs: [u32; 4],
    bool_vrs: [u32; 2],
    out_real: [u32; 6],
    out_int: [u32; 4],
    t: f64,
}

fn vr(ports: &agrinav_cosim::fmu::ports::PortList, n: &str) -> u32 {
    ports.by_name(n).unwrap_or_else(|| panic!("port {n}")).vr
}

impl Fmu2 {
    fn new() -> Fmu2 {
        let layout = Layout {
            beams: BEAMS,
            obstacles: 8,
        };
        let ports = ControllerModel::ports(FmiVersion::Fmi2, &layout).unwrap();
        let guid = CString::new(
            instantiation_token::<ControllerModel>(FmiVersion::Fmi2, &layout).unwrap(),
        )
        .unwrap();
        // SAFETY: valid strings, no callbacks.
        let c = unsafe {
            fmi2::instantiate::<ControllerModel>(
                c"b".as_ptr(),
                fmi2::FMI2_COSIMULATION,
                guid.as_ptr(),
                std::ptr::null(),
                std::ptr::null(),
                0,
                0,
            )
        };
        assert!(!c.is_null());
        // SAFETY: live instance.
        unsafe {
            assert_eq!(
                fmi2::setup_experiment::<ControllerModel>(c, 0, 0.0, 0.0, 0, 0.0),
                0
            );
            assert_eq!(fmi2::enter_initialization_mode::<ControllerModel>(c), 0);
            assert_eq!(fmi2::exit_initialization_mode::<ControllerModel>(c), 0);
        }
        Fmu2 {
            c,
            range_vrs: (0..BEAMS)
                .map(|i| vr(&ports, &format!("scan.range[{i}]")))
                .collect(),
            scalar_vrs: SCALARS.map(|n| vr(&ports, n)),
            bool_vrs: BOOLS.map(|n| vr(&ports, n)),
            out_real: OUT_REAL.map(|n| vr(&ports, n)),
            out_int: OUT_INT.map(|n| vr(&ports, n)),
            t: 0.0,
        }
    }

    fn step(&mut self, r: &[f64], out: &mut [f64; 6], ints: &mut [i32; 4]) {
        let scalars = [
            -std::f64::consts::PI,
            std::f64::consts::TAU / BEAMS as f64,
            0.2,
            0.0,
        ];
        // SAFETY: live instance; every buffer matches its VR count.
        unsafe {
            assert_eq!(
                fmi2::set_real::<ControllerModel>(
                    self.c,
                    self.range_vrs.as_ptr(),
                    BEAMS,
                    r.as_ptr()
                ),
                0
            );
            assert_eq!(
                fmi2::set_real::<ControllerModel>(
                    self.c,
                    self.scalar_vrs.as_ptr(),
                    4,
                    scalars.as_ptr()
                ),
                0
            );
            assert_eq!(
                fmi2::set_boolean::<ControllerModel>(
                    self.c,
                    self.bool_vrs.as_ptr(),
                    2,
                    [1, 1].as_ptr()
                ),
                0
            );
            assert_eq!(fmi2::do_step::<ControllerModel>(self.c, self.t, H_S, 1), 0);
            assert_eq!(
                fmi2::get_real::<ControllerModel>(
                    self.c,
                    self.out_real.as_ptr(),
                    6,
                    out.as_mut_ptr()
                ),
                0
            );
            assert_eq!(
                fmi2::get_integer::<ControllerModel>(
                    self.c,
                    self.out_int.as_ptr(),
                    4,
                    ints.as_mut_ptr()
                ),
                0
            );
        }
        self.t += H_S;
    }
}

struct Fmu3 {
    c: *mut c_void,
    range_vr: [u32; 1],
    scalar_vrs: [u32; 4],
    bool_vrs: [u32; 2],
    out_real: [u32; 6],
    out_int: [u32; 4],
    t: f64,
}

impl Fmu3 {
    fn new() -> Fmu3 {
        let layout = Layout {
            beams: BEAMS,
            obstacles: 8,
        };
        let ports = ControllerModel::ports(FmiVersion::Fmi3, &layout).unwrap();
        let token = CString::new(
            instantiation_token::<ControllerModel>(FmiVersion::Fmi3, &layout).unwrap(),
        )
        .unwrap();
        // SAFETY: valid strings, no callback.
        let c = unsafe {
            fmi3::instantiate_co_simulation::<ControllerModel>(
                c"b".as_ptr(),
                token.as_ptr(),
                std::ptr::null(),
                false,
                false,
                false,
                false,
                std::ptr::null_mut(),
                None,
            )
        };
        assert!(!c.is_null());
        // SAFETY: live instance.
        unsafe {
            assert_eq!(
                fmi3::enter_initialization_mode::<ControllerModel>(c, false, 0.0, 0.0, false, 0.0),
                0
            );
            assert_eq!(
                fmi3::lifecycle::<ControllerModel>(c, "ExitInitializationMode"),
                0
            );
        }
        Fmu3 {
            c,
            range_vr: [vr(&ports, "scan.range")],
            scalar_vrs: SCALARS.map(|n| vr(&ports, n)),
            bool_vrs: BOOLS.map(|n| vr(&ports, n)),
            out_real: OUT_REAL.map(|n| vr(&ports, n)),
            out_int: OUT_INT.map(|n| vr(&ports, n)),
            t: 0.0,
        }
    }

    fn step(&mut self, r: &[f64], out: &mut [f64; 6], ints: &mut [i32; 4]) {
        let scalars = [
            -std::f64::consts::PI,
            std::f64::consts::TAU / BEAMS as f64,
            0.2,
            0.0,
        ];
        let (mut a, mut b, mut c, mut last) = (false, false, false, 0.0);
        // SAFETY: live instance; every buffer matches its element count.
        unsafe {
            assert_eq!(
                fmi3::set_float64::<ControllerModel>(
                    self.c,
                    self.range_vr.as_ptr(),
                    1,
                    r.as_ptr(),
                    BEAMS
                ),
                0
            );
            assert_eq!(
                fmi3::set_float64::<ControllerModel>(
                    self.c,
                    self.scalar_vrs.as_ptr(),
                    4,
                    scalars.as_ptr(),
                    4
                ),
                0
            );
            assert_eq!(
                fmi3::set_boolean::<ControllerModel>(
                    self.c,
                    self.bool_vrs.as_ptr(),
                    2,
                    [1u8, 1].as_ptr(),
                    2
                ),
                0
            );
            assert_eq!(
                fmi3::do_step::<ControllerModel>(
                    self.c, self.t, H_S, true, &mut a, &mut b, &mut c, &mut last
                ),
                0
            );
            assert_eq!(
                fmi3::get_float64::<ControllerModel>(
                    self.c,
                    self.out_real.as_ptr(),
                    6,
                    out.as_mut_ptr(),
                    6
                ),
                0
            );
            assert_eq!(
                fmi3::get_int32::<ControllerModel>(
                    self.c,
                    self.out_int.as_ptr(),
                    4,
                    ints.as_mut_ptr(),
                    4
                ),
                0
            );
        }
        self.t += H_S;
    }
}

struct Direct {
    ctrl: Controller,
    out: Outputs,
    k: i64,
}

impl Direct {
    fn step(&mut self, r: &[f32]) {
        let t = self.k * 100_000;
        let inputs = Inputs {
            time_us: t,
            scan: Some(ScanInput {
                scan: ScanView {
                    stamp_us: t,
                    angle_min_rad: -std::f64::consts::PI,
                    angle_increment_rad: std::f64::consts::TAU / BEAMS as f64,
                    range_min_m: 0.05,
                    range_max_m: 30.0,
                    ranges_m: r,
                    intensities: None,
                },
                sensor_pose: None,
            }),
            frame: None,
            odometry: Some(Odometry {
                v_mps: 0.2,
                yaw_rate_radps: 0.0,
            }),
        };
        self.ctrl.step_into(&inputs, &mut self.out);
        self.k += 1;
    }
}

fn scans() -> (Vec<Vec<f32>>, Vec<Vec<f64>>) {
    let f: Vec<Vec<f32>> = (0..10).map(ranges).collect();
    let d = f
        .iter()
        .map(|r| r.iter().map(|x| f64::from(*x)).collect())
        .collect();
    (f, d)
}

fn bench(c: &mut Criterion) {
    let (f32s, f64s) = scans();
    let mut direct = Direct {
        ctrl: Controller::new(Config::default()).unwrap(),
        out: Outputs::default(),
        k: 0,
    };
    let mut f2 = Fmu2::new();
    let mut f3 = Fmu3::new();
    let (mut o, mut i) = ([0.0; 6], [0; 4]);
    let mut g = c.benchmark_group("step_720_beams");
    let mut n = 0usize;
    g.bench_function("direct_rust", |b| {
        b.iter(|| {
            n += 1;
            direct.step(black_box(&f32s[n % 10]))
        })
    });
    g.bench_function("fmi2_shell", |b| {
        b.iter(|| {
            n += 1;
            f2.step(black_box(&f64s[n % 10]), &mut o, &mut i)
        })
    });
    g.bench_function("fmi3_shell", |b| {
        b.iter(|| {
            n += 1;
            f3.step(black_box(&f64s[n % 10]), &mut o, &mut i)
        })
    });
    g.finish();

    // Median / p99 of single steps, interleaved so machine load hits all paths alike.
    let reps = 3000;
    let (mut td, mut t2, mut t3) = (
        Vec::with_capacity(reps),
        Vec::with_capacity(reps),
        Vec::with_capacity(reps),
    );
    for k in 0..reps {
        let s = Instant::now();
        direct.step(black_box(&f32s[k % 10]));
        td.push(s.elapsed().as_nanos() as f64);
        let s = Instant::now();
        f2.step(black_box(&f64s[k % 10]), &mut o, &mut i);
        t2.push(s.elapsed().as_nanos() as f64);
        let s = Instant::now();
        f3.step(black_box(&f64s[k % 10]), &mut o, &mut i);
        t3.push(s.elapsed().as_nanos() as f64);
    }
    let q = |v: &mut Vec<f64>, p: f64| {
        v.sort_by(f64::total_cmp);
        v[((v.len() - 1) as f64 * p) as usize]
    };
    let (dm, d99) = (q(&mut td, 0.5), q(&mut td, 0.99));
    let (m2, p2) = (q(&mut t2, 0.5), q(&mut t2, 0.99));
    let (m3, p3) = (q(&mut t3, 0.5), q(&mut t3, 0.99));
    println!("single steps ({reps}), 720 beams: median / p99 in µs");
    println!("  direct Rust step  {:8.2} / {:8.2}", dm / 1e3, d99 / 1e3);
    println!(
        "  FMI 2 shell       {:8.2} / {:8.2}   overhead median {:.2} µs",
        m2 / 1e3,
        p2 / 1e3,
        (m2 - dm) / 1e3
    );
    println!(
        "  FMI 3 shell       {:8.2} / {:8.2}   overhead median {:.2} µs",
        m3 / 1e3,
        p3 / 1e3,
        (m3 - dm) / 1e3
    );
    // SAFETY: live instances, freed once.
    unsafe {
        fmi2::free_instance::<ControllerModel>(f2.c);
        fmi3::free_instance::<ControllerModel>(f3.c);
    }
}

criterion_group!(benches, bench);

fn main() {
    benches();
    master_rtf();
    Criterion::default().configure_from_args().final_summary();
}

/// The master's real-time factor: agrinav's master running the release controller FMU (FMI 2,
/// 720 beams, a fixed scan as start values) for 60 s of simulated time. Needs
/// `target/release/libagrinav.so` (`cargo build --release -p agrinav-fmu`); skipped otherwise.
fn master_rtf() {
    use agrinav_cosim::fmu::controller::fmu_archive;
    use agrinav_cosim::master::{System, SystemFile};
    let lib =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../target/release/libagrinav.so");
    let Ok(bytes) = std::fs::read(&lib) else {
        println!(
            "master RTF: {} missing (cargo build --release -p agrinav-fmu)",
            lib.display()
        );
        return;
    };
    let dir = std::env::temp_dir().join(format!("agrinav-bench-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let fmu = dir.join("agrinav.fmu");
    let layout = Layout {
        beams: BEAMS,
        obstacles: 8,
    };
    std::fs::write(
        &fmu,
        fmu_archive(FmiVersion::Fmi2, &layout, &bytes).unwrap(),
    )
    .unwrap();
    let r = ranges(0);
    let mut start = String::from("\"scan.valid\" = true\n\"odometry.valid\" = true\n");
    for (i, x) in r.iter().enumerate() {
        start.push_str(&format!("\"scan.range[{i}]\" = {:?}\n", f64::from(*x)));
    }
    let text = format!(
        "step_s = 0.1\nstop_s = 60.0\n[[fmu]]\nname = \"c\"\npath = \"{}\"\n[fmu.start]\n{start}[record]\nsignals = [\"c.v\", \"c.omega\", \"c.mode\"]\n",
        fmu.display()
    );
    let file: SystemFile = toml::from_str(&text).unwrap();
    let mut sys = System::load(file, &dir).unwrap();
    let t = Instant::now();
    let rec = sys.run().unwrap();
    let wall = t.elapsed().as_secs_f64();
    println!(
        "master RTF: 600 steps (60 s simulated) in {:.3} s wall -> real-time factor {:.0} ({:.1} µs per step incl. recording)",
        wall,
        60.0 / wall,
        wall / 600.0 * 1e6
    );
    assert_eq!(rec.time_s.len(), 601);
    drop(sys);
    let _ = std::fs::remove_dir_all(&dir);
}
