//! Shell tests over a tiny model defined here (test code only, not shipped): drives the exported
//! `extern "C"` functions in-process exactly as a master would, including the misuse cases.

use super::model::{Model, ModelError, instantiation_token};
use super::ports::{FmiVersion, Initial, PortList, PortSpec, Slot, Start, Variability};
use super::values::{ByteReader, ByteWriter, Values};
use std::cell::RefCell;
use std::ffi::{CStr, CString, c_char, c_int, c_void};

/// y = k*u computed at each step; x integrates k*u; n counts steps; FMI 3 adds an array and a
/// Binary input whose sum/length are outputs.
pub struct Gain {
    k_s: Slot,
    u: Slot,
    y: Slot,
    x_s: Slot,
    n_s: Slot,
    fmi3: Option<(Slot, Slot, Slot, Slot)>,
    x: f64,
    n: i32,
    k: f64,
}

impl Model for Gain {
    type Layout = usize;
    const MODEL_NAME: &'static str = "gain";

    fn encode_layout(l: &usize) -> String {
        format!("n{l}")
    }
    fn decode_layout(t: &str) -> Option<usize> {
        t.strip_prefix('n')?.parse().ok()
    }

    fn ports(version: FmiVersion, n: &usize) -> Result<PortList, ModelError> {
        let mut l = PortList::new(version);
        l.add(PortSpec::parameter(
            "k",
            Variability::Tunable,
            Start::Real(vec![2.0]),
            "gain",
        ))?;
        let u = l.add(PortSpec::input("u", Start::Real(vec![0.0]), "input").unit("m"))?;
        l.add(
            PortSpec::output("y", Start::None, "k*u")
                .initial(Some(Initial::Calculated))
                .depends_on(vec![u]),
        )?;
        l.add(PortSpec::output(
            "x",
            Start::Real(vec![0.0]),
            "integral of k*u",
        ))?;
        l.add(PortSpec::output("n", Start::Integer(vec![0]), "steps"))?;
        if version == FmiVersion::Fmi3 {
            l.add(PortSpec::input("s", Start::Real(vec![1.0; *n]), "array").array(*n))?;
            l.add(PortSpec::output(
                "s_sum",
                Start::Real(vec![0.0]),
                "sum of s",
            ))?;
            l.add(
                PortSpec::input("b", Start::Binary(vec![]), "bytes")
                    .mime("application/octet-stream"),
            )?;
            l.add(PortSpec::output(
                "b_len",
                Start::Integer(vec![0]),
                "len of b",
            ))?;
        }
        Ok(l)
    }

    fn new(
        version: FmiVersion,
        _n: &usize,
        ports: &PortList,
        _v: &Values,
    ) -> Result<Self, ModelError> {
        let slot = |n: &str| {
            ports
                .by_name(n)
                .and_then(|p| ports.slot(p.vr).copied())
                .ok_or(ModelError::Parameter(n.into()))
        };
        Ok(Gain {
            k_s: slot("k")?,
            u: slot("u")?,
            y: slot("y")?,
            x_s: slot("x")?,
            n_s: slot("n")?,
            fmi3: if version == FmiVersion::Fmi3 {
                Some((slot("s")?, slot("s_sum")?, slot("b")?, slot("b_len")?))
            } else {
                None
            },
            x: 0.0,
            n: 0,
            k: 0.0,
        })
    }

    fn initialize(&mut self, v: &mut Values) -> Result<(), ModelError> {
        self.parameters_changed(v)?;
        v.real[self.y.offset] = self.k * v.real[self.u.offset];
        Ok(())
    }

    fn do_step(&mut self, _t: f64, h: f64, v: &mut Values) -> Result<(), ModelError> {
        if h > 1.0 {
            return Err(ModelError::StepSize {
                h_s: h,
                reason: "must be <= 1 s".into(),
            });
        }
        let u = v.real[self.u.offset];
        v.real[self.y.offset] = self.k * u;
        self.x += self.k * u * h;
        v.real[self.x_s.offset] = self.x;
        self.n += 1;
        v.integer[self.n_s.offset] = self.n;
        if let Some((s, sum, b, blen)) = self.fmi3 {
            v.real[sum.offset] = v.reals(&s).iter().sum();
            v.integer[blen.offset] = v.binary[b.offset].len() as i32;
        }
        Ok(())
    }

    fn parameters_changed(&mut self, v: &mut Values) -> Result<(), ModelError> {
        let k = v.real[self.k_s.offset];
        if !k.is_finite() {
            return Err(ModelError::Parameter(format!("k must be finite, got {k}")));
        }
        self.k = k;
        Ok(())
    }

    fn save_state(&self, w: &mut ByteWriter) {
        w.f64(self.x);
        w.i32(self.n);
        w.f64(self.k);
    }

    fn restore_state(&mut self, r: &mut ByteReader<'_>, _v: &mut Values) -> Result<(), ModelError> {
        self.x = r.f64()?;
        self.n = r.i32()?;
        self.k = r.f64()?;
        Ok(())
    }
}

crate::export_fmi2!(Gain);
crate::export_fmi3!(Gain);

use super::fmi2::{FMI2_DISCARD, FMI2_ERROR, FMI2_OK, Fmi2CallbackFunctions};
use super::fmi3::{FMI3_ERROR, FMI3_OK};
use __agrinav_fmi2_exports as f2;
use __agrinav_fmi3_exports as f3;

thread_local! {
    static LOG: RefCell<Vec<String>> = const { RefCell::new(Vec::new()) };
}

unsafe extern "C" fn logger2(
    _env: *mut c_void,
    _name: *const c_char,
    status: c_int,
    _cat: *const c_char,
    msg: *const c_char,
) {
    // SAFETY: the shell passes a NUL-terminated message.
    let m = unsafe { CStr::from_ptr(msg) }
        .to_string_lossy()
        .into_owned();
    LOG.with(|l| l.borrow_mut().push(format!("{status}:{m}")));
}

unsafe extern "C" fn logger3(
    _env: *mut c_void,
    status: c_int,
    _cat: *const c_char,
    msg: *const c_char,
) {
    // SAFETY: the shell passes a NUL-terminated message.
    let m = unsafe { CStr::from_ptr(msg) }
        .to_string_lossy()
        .into_owned();
    LOG.with(|l| l.borrow_mut().push(format!("{status}:{m}")));
}

fn last_log() -> String {
    LOG.with(|l| l.borrow().last().cloned().unwrap_or_default())
}

fn callbacks() -> Fmi2CallbackFunctions {
    Fmi2CallbackFunctions {
        // SAFETY: x86-64 SysV: a non-variadic callee may be called through a variadic pointer
        // (the caller's extra %al setting is ignored); the shell passes no variadic arguments.
        logger: Some(unsafe {
            std::mem::transmute::<
                unsafe extern "C" fn(
                    *mut c_void,
                    *const c_char,
                    c_int,
                    *const c_char,
                    *const c_char,
                ),
                super::fmi2::Fmi2Logger,
            >(logger2)
        }),
        allocate_memory: None,
        free_memory: None,
        step_finished: None,
        component_environment: std::ptr::null_mut(),
    }
}

fn inst2(guid: &str) -> *mut c_void {
    let g = CString::new(guid).unwrap();
    let cb = callbacks();
    // SAFETY: valid strings and callbacks.
    unsafe { f2::fmi2Instantiate(c"g".as_ptr(), 1, g.as_ptr(), std::ptr::null(), &cb, 0, 0) }
}

#[test]
fn fmi2_runs_and_refuses_misuse_with_a_logged_error() {
    let guid = instantiation_token::<Gain>(FmiVersion::Fmi2, &0).unwrap();
    // Wrong guid and wrong type are refused with a message, not a crash.
    assert!(inst2("{gain:2.0:n0:0000000000000000}").is_null());
    assert!(last_log().contains("fingerprint"), "{}", last_log());
    let c = inst2(&guid);
    assert!(!c.is_null());
    // SAFETY: `c` is a live instance; all pointers below are valid or deliberately NULL.
    unsafe {
        let mut v = [0.0f64; 2];
        // get before initialisation is illegal
        assert_eq!(
            f2::fmi2GetReal(c, [0u32].as_ptr(), 1, v.as_mut_ptr()),
            FMI2_ERROR
        );
        assert!(
            last_log().contains("not allowed in state `instantiated`"),
            "{}",
            last_log()
        );
        assert_eq!(f2::fmi2DoStep(c, 0.0, 0.1, 1), FMI2_ERROR);
        assert_eq!(f2::fmi2SetupExperiment(c, 0, 0.0, 0.0, 1, 1.0), FMI2_OK);
        assert_eq!(
            f2::fmi2SetReal(c, [0u32, 1].as_ptr(), 2, [3.0, 1.0].as_ptr()),
            FMI2_OK
        );
        assert_eq!(f2::fmi2EnterInitializationMode(c), FMI2_OK);
        assert_eq!(f2::fmi2ExitInitializationMode(c), FMI2_OK);
        // unknown VR, wrong type, null pointer, output not settable
        assert_eq!(
            f2::fmi2GetReal(c, [99u32].as_ptr(), 1, v.as_mut_ptr()),
            FMI2_ERROR
        );
        assert!(last_log().contains("unknown value reference 99"));
        assert_eq!(
            f2::fmi2GetReal(c, [4u32].as_ptr(), 1, v.as_mut_ptr()),
            FMI2_ERROR
        );
        assert!(
            last_log().contains("is Integer, not Real"),
            "{}",
            last_log()
        );
        assert_eq!(
            f2::fmi2GetReal(c, [0u32].as_ptr(), 1, std::ptr::null_mut()),
            FMI2_ERROR
        );
        assert!(last_log().contains("NULL"));
        assert_eq!(
            f2::fmi2SetReal(c, [2u32].as_ptr(), 1, [1.0].as_ptr()),
            FMI2_ERROR
        );
        assert!(last_log().contains("cannot be set"));
        // bad step sizes and a wrong communication point leave the instance usable
        assert_eq!(f2::fmi2DoStep(c, 0.0, -0.1, 1), FMI2_ERROR);
        assert_eq!(f2::fmi2DoStep(c, 0.0, f64::NAN, 1), FMI2_ERROR);
        assert_eq!(f2::fmi2DoStep(c, 0.0, 2.0, 1), FMI2_ERROR);
        assert!(last_log().contains("step"), "{}", last_log());
        assert_eq!(f2::fmi2DoStep(c, 0.5, 0.1, 1), FMI2_ERROR);
        assert!(last_log().contains("differs from the FMU's time"));
        for i in 0..5 {
            assert_eq!(f2::fmi2DoStep(c, f64::from(i) * 0.1, 0.1, 1), FMI2_OK);
        }
        // past stop time
        assert_eq!(f2::fmi2DoStep(c, 0.5, 0.6, 1), FMI2_ERROR);
        assert_eq!(
            f2::fmi2GetReal(c, [2u32, 3].as_ptr(), 2, v.as_mut_ptr()),
            FMI2_OK
        );
        assert_eq!(v[0], 3.0);
        assert!((v[1] - 1.5).abs() < 1e-12);

        // FMU state: save, step, restore, and the same again through serialisation
        let mut st: *mut c_void = std::ptr::null_mut();
        assert_eq!(f2::fmi2GetFMUstate(c, &mut st), FMI2_OK);
        let mut size = 0usize;
        assert_eq!(f2::fmi2SerializedFMUstateSize(c, st, &mut size), FMI2_OK);
        let mut buf = vec![0 as c_char; size];
        assert_eq!(
            f2::fmi2SerializeFMUstate(c, st, buf.as_mut_ptr(), size - 1),
            FMI2_ERROR
        );
        assert_eq!(
            f2::fmi2SerializeFMUstate(c, st, buf.as_mut_ptr(), size),
            FMI2_OK
        );
        assert_eq!(f2::fmi2DoStep(c, 0.5, 0.1, 1), FMI2_OK);
        assert_eq!(f2::fmi2SetFMUstate(c, st), FMI2_OK);
        let mut n = [0 as c_int];
        assert_eq!(
            f2::fmi2GetInteger(c, [4u32].as_ptr(), 1, n.as_mut_ptr()),
            FMI2_OK
        );
        assert_eq!(n[0], 5);
        let mut st2: *mut c_void = std::ptr::null_mut();
        assert_eq!(
            f2::fmi2DeSerializeFMUstate(c, buf.as_ptr(), 3, &mut st2),
            FMI2_ERROR
        );
        assert_eq!(
            f2::fmi2DeSerializeFMUstate(c, buf.as_ptr(), size, &mut st2),
            FMI2_OK
        );
        assert_eq!(f2::fmi2DoStep(c, 0.5, 0.1, 1), FMI2_OK);
        assert_eq!(f2::fmi2SetFMUstate(c, st2), FMI2_OK);
        assert_eq!(
            f2::fmi2GetInteger(c, [4u32].as_ptr(), 1, n.as_mut_ptr()),
            FMI2_OK
        );
        assert_eq!(n[0], 5);
        assert_eq!(f2::fmi2SetFMUstate(c, std::ptr::null_mut()), FMI2_ERROR);
        assert_eq!(f2::fmi2FreeFMUstate(c, &mut st), FMI2_OK);
        assert!(st.is_null());
        assert_eq!(f2::fmi2FreeFMUstate(c, &mut st2), FMI2_OK);

        // tunable parameter in step mode takes effect at the next step
        assert_eq!(
            f2::fmi2SetReal(c, [0u32].as_ptr(), 1, [f64::INFINITY].as_ptr()),
            FMI2_OK
        );
        assert_eq!(f2::fmi2DoStep(c, 0.5, 0.1, 1), FMI2_ERROR);
        assert!(last_log().contains("k must be finite"));
        let mut st3 = 0;
        assert_eq!(f2::fmi2GetStatus(c, 0, &mut st3), FMI2_DISCARD);
        assert_eq!(
            f2::fmi2GetDirectionalDerivative(
                c,
                std::ptr::null(),
                0,
                std::ptr::null(),
                0,
                std::ptr::null(),
                std::ptr::null_mut()
            ),
            FMI2_ERROR
        );
        assert_eq!(f2::fmi2Reset(c), FMI2_OK);
        assert_eq!(f2::fmi2EnterInitializationMode(c), FMI2_OK);
        assert_eq!(f2::fmi2ExitInitializationMode(c), FMI2_OK);
        assert_eq!(
            f2::fmi2GetInteger(c, [4u32].as_ptr(), 1, n.as_mut_ptr()),
            FMI2_OK
        );
        assert_eq!(n[0], 0);
        assert_eq!(f2::fmi2Terminate(c), FMI2_OK);
        assert_eq!(f2::fmi2DoStep(c, 0.0, 0.1, 1), FMI2_ERROR);
        f2::fmi2FreeInstance(c);
        // NULL instance: an error, not a crash
        assert_eq!(
            f2::fmi2DoStep(std::ptr::null_mut(), 0.0, 0.1, 1),
            FMI2_ERROR
        );
        f2::fmi2FreeInstance(std::ptr::null_mut());
    }
}

#[test]
fn fmi3_arrays_binary_and_sizes() {
    let token = CString::new(instantiation_token::<Gain>(FmiVersion::Fmi3, &4).unwrap()).unwrap();
    // SAFETY: valid strings and callback; pointers below valid or deliberately wrong-sized.
    unsafe {
        let c = f3::fmi3InstantiateCoSimulation(
            c"g".as_ptr(),
            token.as_ptr(),
            std::ptr::null(),
            false,
            false,
            false,
            false,
            std::ptr::null(),
            0,
            std::ptr::null_mut(),
            Some(logger3),
            std::ptr::null_mut(),
        );
        assert!(!c.is_null());
        assert!(
            f3::fmi3InstantiateModelExchange(
                c"g".as_ptr(),
                token.as_ptr(),
                std::ptr::null(),
                false,
                false,
                std::ptr::null_mut(),
                Some(logger3)
            )
            .is_null()
        );
        assert!(last_log().contains("Co-Simulation only"));
        assert_eq!(
            f3::fmi3EnterInitializationMode(c, false, 0.0, 0.0, false, 0.0),
            FMI3_OK
        );
        // array VR 6 (`s`) needs 4 values
        let s = [1.0, 2.0, 3.0, 4.5];
        assert_eq!(
            f3::fmi3SetFloat64(c, [6u32].as_ptr(), 1, s.as_ptr(), 3),
            FMI3_ERROR
        );
        assert!(last_log().contains("need 4 value(s)"), "{}", last_log());
        assert_eq!(
            f3::fmi3SetFloat64(
                c,
                [2u32, 6].as_ptr(),
                2,
                [1.0, 1.0, 2.0, 3.0, 4.5].as_ptr(),
                5
            ),
            FMI3_OK
        );
        let img = vec![7u8; 1000];
        assert_eq!(
            f3::fmi3SetBinary(
                c,
                [8u32].as_ptr(),
                1,
                [img.len()].as_ptr(),
                [img.as_ptr()].as_ptr(),
                1
            ),
            FMI3_OK
        );
        assert_eq!(
            f3::fmi3SetBinary(
                c,
                [8u32].as_ptr(),
                1,
                [5usize].as_ptr(),
                [std::ptr::null()].as_ptr(),
                1
            ),
            FMI3_ERROR
        );
        assert_eq!(f3::fmi3ExitInitializationMode(c), FMI3_OK);
        assert_eq!(f3::fmi3EnterStepMode(c), FMI3_ERROR);
        let (mut ev, mut term, mut early, mut last) = (true, true, true, -1.0);
        assert_eq!(
            f3::fmi3DoStep(
                c, 0.0, 0.25, true, &mut ev, &mut term, &mut early, &mut last
            ),
            FMI3_OK
        );
        assert!(!ev && !term && !early && last == 0.25);
        assert_eq!(
            f3::fmi3DoStep(
                c,
                0.25,
                0.25,
                true,
                &mut ev,
                &mut term,
                std::ptr::null_mut(),
                &mut last
            ),
            FMI3_ERROR
        );
        let mut out = [0.0; 2];
        assert_eq!(
            f3::fmi3GetFloat64(c, [0u32, 7].as_ptr(), 2, out.as_mut_ptr(), 2),
            FMI3_OK
        );
        assert_eq!(out, [0.25, 10.5]);
        let mut len = [0i32];
        assert_eq!(
            f3::fmi3GetInt32(c, [9u32].as_ptr(), 1, len.as_mut_ptr(), 1),
            FMI3_OK
        );
        assert_eq!(len[0], 1000);
        let (mut sz, mut ptr) = ([0usize], [std::ptr::null::<u8>()]);
        assert_eq!(
            f3::fmi3GetBinary(c, [8u32].as_ptr(), 1, sz.as_mut_ptr(), ptr.as_mut_ptr(), 1),
            FMI3_OK
        );
        assert_eq!(std::slice::from_raw_parts(ptr[0], sz[0]), &img[..]);
        assert_eq!(
            f3::fmi3GetUInt64(c, [9u32].as_ptr(), 1, [0u64].as_mut_ptr(), 1),
            FMI3_ERROR
        );
        assert!(last_log().contains("not UInt64"), "{}", last_log());
        assert_eq!(
            f3::fmi3GetInt8(c, std::ptr::null(), 0, std::ptr::null_mut(), 0),
            FMI3_OK
        );
        let mut nd = 9usize;
        assert_eq!(
            f3::fmi3GetNumberOfVariableDependencies(c, 3, &mut nd),
            FMI3_OK
        );
        assert_eq!(nd, 1);
        assert_eq!(f3::fmi3EnterEventMode(c), FMI3_ERROR);
        assert_eq!(
            f3::fmi3UpdateDiscreteStates(
                c,
                std::ptr::null_mut(),
                std::ptr::null_mut(),
                std::ptr::null_mut(),
                std::ptr::null_mut(),
                std::ptr::null_mut(),
                std::ptr::null_mut()
            ),
            FMI3_ERROR
        );
        // state round trip through serialisation
        let mut st: *mut c_void = std::ptr::null_mut();
        assert_eq!(f3::fmi3GetFMUState(c, &mut st), FMI3_OK);
        let mut size = 0;
        assert_eq!(f3::fmi3SerializedFMUStateSize(c, st, &mut size), FMI3_OK);
        let mut buf = vec![0u8; size];
        assert_eq!(
            f3::fmi3SerializeFMUState(c, st, buf.as_mut_ptr(), size),
            FMI3_OK
        );
        assert_eq!(
            f3::fmi3DoStep(
                c, 0.25, 0.25, true, &mut ev, &mut term, &mut early, &mut last
            ),
            FMI3_OK
        );
        let mut st2: *mut c_void = std::ptr::null_mut();
        assert_eq!(
            f3::fmi3DeserializeFMUState(c, buf.as_ptr(), size, &mut st2),
            FMI3_OK
        );
        assert_eq!(f3::fmi3SetFMUState(c, st2), FMI3_OK);
        assert_eq!(
            f3::fmi3GetFloat64(c, [0u32].as_ptr(), 1, out.as_mut_ptr(), 1),
            FMI3_OK
        );
        assert_eq!(out[0], 0.25);
        assert_eq!(f3::fmi3FreeFMUState(c, &mut st), FMI3_OK);
        assert_eq!(f3::fmi3FreeFMUState(c, &mut st2), FMI3_OK);
        assert_eq!(f3::fmi3Terminate(c), FMI3_OK);
        f3::fmi3FreeInstance(c);
    }
}

#[test]
fn exported_symbol_lists_are_complete() {
    assert_eq!(super::fmi2::SYMBOLS.len(), 34);
    let mut s3 = super::fmi3::SYMBOLS.to_vec();
    s3.sort_unstable();
    s3.dedup();
    assert_eq!(s3.len(), 75);
}
