//! The FMI 3.0 Co-Simulation shell: the C types of `fmi3FunctionTypes.h` and one generic
//! implementation of each of the 75 API functions (loaders bind all of them, even for a CS-only
//! FMU). Model-Exchange, Scheduled-Execution, clock and event-mode functions return `fmi3Error`
//! with a message. [`crate::export_fmi3!`] stamps out the symbols in a cdylib.

use super::ffi::{
    copy_state_out, free_state, log_text, put_state, slice, slice_mut, state_mut, state_size,
    string,
};
use super::instance::{Instance, Phase, Severity, ShellError};
use super::model::Model;
use super::ports::{Causality, FmiVersion, PortType};
use std::ffi::{CString, c_char, c_int, c_void};
use std::panic::{AssertUnwindSafe, catch_unwind};

/// `fmi3Status`.
pub type Fmi3Status = c_int;
/// `fmi3OK`.
pub const FMI3_OK: Fmi3Status = 0;
/// `fmi3Warning`.
pub const FMI3_WARNING: Fmi3Status = 1;
/// `fmi3Discard`.
pub const FMI3_DISCARD: Fmi3Status = 2;
/// `fmi3Error`.
pub const FMI3_ERROR: Fmi3Status = 3;
/// `fmi3Fatal`.
pub const FMI3_FATAL: Fmi3Status = 4;
/// `fmi3Instance`.
pub type Fmi3Instance = *mut c_void;
/// `fmi3FMUState`.
pub type Fmi3FmuState = *mut c_void;
/// `fmi3ValueReference`.
pub type Fmi3Vr = u32;
/// `fmi3Boolean` in arrays, read as a byte so any non-zero value is `true`.
pub type Fmi3BoolByte = u8;
/// `fmi3LogMessageCallback`.
pub type Fmi3LogMessage = unsafe extern "C" fn(
    env: *mut c_void,
    status: Fmi3Status,
    category: *const c_char,
    message: *const c_char,
);

const MAGIC: u64 = 0x4147_524e_4156_3346; // "AGRNAV3F"
const STATE_MAGIC: u64 = 0x4147_524e_5354_3346;

/// What an `fmi3Instance` points to.
pub struct Component<M: Model> {
    magic: u64,
    /// The version-neutral instance.
    pub inst: Instance<M>,
    strings: Vec<CString>,
}

fn status_code(sev: Severity) -> Fmi3Status {
    match sev {
        Severity::Info => FMI3_OK,
        Severity::Warning => FMI3_WARNING,
        Severity::Error => FMI3_ERROR,
    }
}

/// Runs `f` on the instance behind `c`; errors and panics become `fmi3Error` plus a log line.
///
/// # Safety
/// `c` must be NULL or a live instance created by [`instantiate_co_simulation`] for `M`.
pub unsafe fn with<M: Model>(
    c: Fmi3Instance,
    func: &'static str,
    f: impl FnOnce(&mut Component<M>) -> Result<Fmi3Status, ShellError>,
) -> Fmi3Status {
    if c.is_null() {
        return FMI3_ERROR;
    }
    // SAFETY: per the contract `c` is a live Box-allocated component of `M`.
    let comp = unsafe { &mut *(c as *mut Component<M>) };
    if comp.magic != MAGIC {
        return FMI3_ERROR;
    }
    match catch_unwind(AssertUnwindSafe(|| f(&mut *comp))) {
        Ok(Ok(status)) => {
            if comp.inst.logging_on {
                comp.inst.log(Severity::Info, &format!("fmi3{func}: ok"));
            }
            status
        }
        Ok(Err(e)) => {
            comp.inst.log(Severity::Error, &format!("fmi3{e}"));
            FMI3_ERROR
        }
        Err(_) => {
            comp.inst.phase = Phase::Error;
            comp.inst.log(
                Severity::Error,
                &format!("fmi3{func}: internal error (panic caught)"),
            );
            FMI3_ERROR
        }
    }
}

/// `fmi3GetVersion`.
pub fn get_version() -> *const c_char {
    c"3.0".as_ptr()
}

fn report(log: Option<Fmi3LogMessage>, env: *mut c_void, msg: &str) {
    if let Some(l) = log {
        let m = log_text(msg);
        // SAFETY: the master's callback with valid NUL-terminated strings.
        unsafe { l(env, FMI3_ERROR, c"logStatusError".as_ptr(), m.as_ptr()) };
    }
}

/// `fmi3InstantiateModelExchange` / `fmi3InstantiateScheduledExecution`: not supported; logs
/// why and returns NULL.
pub fn instantiate_unsupported(
    kind: &str,
    log: Option<Fmi3LogMessage>,
    env: *mut c_void,
) -> Fmi3Instance {
    report(
        log,
        env,
        &format!("fmi3Instantiate{kind}: this FMU supports Co-Simulation only"),
    );
    std::ptr::null_mut()
}

/// `fmi3InstantiateCoSimulation`. Event mode and early return are not offered; a request for
/// event mode is refused.
///
/// # Safety
/// String arguments NULL or NUL-terminated.
#[allow(clippy::too_many_arguments)]
pub unsafe fn instantiate_co_simulation<M: Model>(
    name: *const c_char,
    token: *const c_char,
    _resource_path: *const c_char,
    _visible: bool,
    logging_on: bool,
    event_mode_used: bool,
    _early_return_allowed: bool,
    env: *mut c_void,
    log: Option<Fmi3LogMessage>,
) -> Fmi3Instance {
    let r = catch_unwind(AssertUnwindSafe(|| {
        // SAFETY: NULL or NUL-terminated per the contract.
        let name_s = match unsafe { string("InstantiateCoSimulation", "instanceName", name) } {
            Ok(s) => s,
            Err(e) => {
                report(log, env, &format!("fmi3{e}"));
                return std::ptr::null_mut();
            }
        };
        if event_mode_used {
            report(
                log,
                env,
                "fmi3InstantiateCoSimulation: eventModeUsed requested, but hasEventMode is false",
            );
            return std::ptr::null_mut();
        }
        // SAFETY: as above.
        let token_s =
            match unsafe { string("InstantiateCoSimulation", "instantiationToken", token) } {
                Ok(s) => s,
                Err(e) => {
                    report(log, env, &format!("fmi3{e}"));
                    return std::ptr::null_mut();
                }
            };
        let logger = log.map(|l| {
            Box::new(move |sev: Severity, cat: &str, msg: &str| {
                let c = log_text(cat);
                let m = log_text(msg);
                // SAFETY: the master's callback with valid NUL-terminated strings.
                unsafe { l(env, status_code(sev), c.as_ptr(), m.as_ptr()) }
            }) as super::instance::LogFn
        });
        match Instance::<M>::new(&name_s, FmiVersion::Fmi3, &token_s, logging_on, logger) {
            Ok(inst) => Box::into_raw(Box::new(Component {
                magic: MAGIC,
                inst,
                strings: Vec::new(),
            })) as Fmi3Instance,
            Err(msg) => {
                report(log, env, &format!("fmi3InstantiateCoSimulation: {msg}"));
                std::ptr::null_mut()
            }
        }
    }));
    r.unwrap_or(std::ptr::null_mut())
}

/// `fmi3FreeInstance`.
///
/// # Safety
/// `c` NULL or a live instance of `M`; invalid afterwards.
pub unsafe fn free_instance<M: Model>(c: Fmi3Instance) {
    if c.is_null() {
        return;
    }
    // SAFETY: per the contract.
    let comp = unsafe { &mut *(c as *mut Component<M>) };
    if comp.magic != MAGIC {
        return;
    }
    comp.magic = 0;
    let _ = catch_unwind(AssertUnwindSafe(|| {
        // SAFETY: created by Box::into_raw in `instantiate_co_simulation::<M>`.
        drop(unsafe { Box::from_raw(c as *mut Component<M>) });
    }));
}

/// `fmi3SetDebugLogging`.
///
/// # Safety
/// `categories` holds `n` NUL-terminated strings.
pub unsafe fn set_debug_logging<M: Model>(
    c: Fmi3Instance,
    on: bool,
    n: usize,
    categories: *const *const c_char,
) -> Fmi3Status {
    // SAFETY: contracts as documented.
    unsafe {
        with::<M>(c, "SetDebugLogging", |comp| {
            let func = "SetDebugLogging";
            let mut names = Vec::new();
            for p in slice(func, "categories", categories, n)? {
                names.push(string(func, "categories[i]", *p)?);
            }
            let refs: Vec<&str> = names.iter().map(String::as_str).collect();
            comp.inst.set_debug_logging(on, &refs)?;
            Ok(FMI3_OK)
        })
    }
}

/// `fmi3EnterInitializationMode` (carries the experiment's start and stop time).
///
/// # Safety
/// `c` as for [`with`].
pub unsafe fn enter_initialization_mode<M: Model>(
    c: Fmi3Instance,
    _tol_defined: bool,
    _tol: f64,
    start: f64,
    stop_defined: bool,
    stop: f64,
) -> Fmi3Status {
    // SAFETY: `c` per contract.
    unsafe {
        with::<M>(c, "EnterInitializationMode", |comp| {
            if comp.inst.phase != Phase::Instantiated {
                return Err(ShellError::WrongState {
                    func: "EnterInitializationMode",
                    phase: comp.inst.phase,
                });
            }
            comp.inst.setup_experiment(
                "EnterInitializationMode",
                start,
                stop_defined.then_some(stop),
            )?;
            comp.inst.enter_initialization()?;
            Ok(FMI3_OK)
        })
    }
}

/// A zero-argument lifecycle call.
///
/// # Safety
/// `c` as for [`with`].
pub unsafe fn lifecycle<M: Model>(c: Fmi3Instance, func: &'static str) -> Fmi3Status {
    // SAFETY: `c` per contract.
    unsafe {
        with::<M>(c, func, |comp| {
            match func {
                "ExitInitializationMode" => comp.inst.exit_initialization()?,
                "Terminate" => comp.inst.terminate()?,
                "Reset" => comp.inst.reset()?,
                "EnterConfigurationMode" => comp.inst.enter_configuration()?,
                "ExitConfigurationMode" => comp.inst.exit_configuration()?,
                "EnterStepMode" => {
                    return Err(ShellError::WrongState {
                        func,
                        phase: comp.inst.phase,
                    });
                }
                _ => return Err(ShellError::Unsupported { func }),
            }
            Ok(FMI3_OK)
        })
    }
}

/// Refuses any non-empty access through a type this FMU has no variables of.
///
/// # Safety
/// `vrs` holds `nvr` elements.
pub unsafe fn absent_type<M: Model>(
    c: Fmi3Instance,
    func: &'static str,
    type_name: &'static str,
    vrs: *const Fmi3Vr,
    nvr: usize,
) -> Fmi3Status {
    // SAFETY: contracts as documented.
    unsafe {
        with::<M>(c, func, |comp| {
            let vrs = slice(func, "valueReferences", vrs, nvr)?;
            if let Some(vr) = vrs.first() {
                let ports = comp.inst.ports.ports();
                return Err(match ports.get(*vr as usize) {
                    None => ShellError::UnknownVr { func, vr: *vr },
                    Some(p) => ShellError::Invalid {
                        func,
                        what: format!(
                            "value reference {vr} (`{}`) is {}, not {type_name}",
                            p.name,
                            p.ty.xml_name(FmiVersion::Fmi3)
                        ),
                    },
                });
            }
            Ok(FMI3_OK)
        })
    }
}

type GetFn<M, T> = fn(&Instance<M>, &'static str, &[u32], &mut [T]) -> Result<(), ShellError>;
type SetFn<M, T> = fn(&mut Instance<M>, &'static str, &[u32], &[T]) -> Result<(), ShellError>;

/// Shared body of `fmi3GetFloat64`/`fmi3GetInt32`.
///
/// # Safety
/// `vrs` holds `nvr`, `values` `n_values` elements.
unsafe fn get_values<M: Model, T>(
    c: Fmi3Instance,
    func: &'static str,
    vrs: *const Fmi3Vr,
    nvr: usize,
    values: *mut T,
    n_values: usize,
    get: GetFn<M, T>,
) -> Fmi3Status {
    // SAFETY: contracts as documented.
    unsafe {
        with::<M>(c, func, |comp| {
            let vrs = slice(func, "valueReferences", vrs, nvr)?;
            let out = slice_mut(func, "values", values, n_values)?;
            // The independent variable (VR 0, real slot 0) reads as the current time.
            comp.inst.values.real[0] = comp.inst.time_s;
            get(&comp.inst, func, vrs, out)?;
            Ok(FMI3_OK)
        })
    }
}

/// Shared body of `fmi3SetFloat64`/`fmi3SetInt32`.
///
/// # Safety
/// As for [`get_values`].
unsafe fn set_values<M: Model, T>(
    c: Fmi3Instance,
    func: &'static str,
    vrs: *const Fmi3Vr,
    nvr: usize,
    values: *const T,
    n_values: usize,
    set: SetFn<M, T>,
) -> Fmi3Status {
    // SAFETY: contracts as documented.
    unsafe {
        with::<M>(c, func, |comp| {
            let vrs = slice(func, "valueReferences", vrs, nvr)?;
            let v = slice(func, "values", values, n_values)?;
            set(&mut comp.inst, func, vrs, v)?;
            Ok(FMI3_OK)
        })
    }
}

/// `fmi3GetFloat64`.
///
/// # Safety
/// `vrs` holds `nvr`, `values` `n_values` elements.
pub unsafe fn get_float64<M: Model>(
    c: Fmi3Instance,
    vrs: *const Fmi3Vr,
    nvr: usize,
    values: *mut f64,
    n_values: usize,
) -> Fmi3Status {
    // SAFETY: forwarded contract.
    unsafe {
        get_values::<M, f64>(
            c,
            "GetFloat64",
            vrs,
            nvr,
            values,
            n_values,
            Instance::get_real,
        )
    }
}

/// `fmi3SetFloat64`.
///
/// # Safety
/// As for [`get_float64`].
pub unsafe fn set_float64<M: Model>(
    c: Fmi3Instance,
    vrs: *const Fmi3Vr,
    nvr: usize,
    values: *const f64,
    n_values: usize,
) -> Fmi3Status {
    // SAFETY: forwarded contract.
    unsafe {
        set_values::<M, f64>(
            c,
            "SetFloat64",
            vrs,
            nvr,
            values,
            n_values,
            Instance::set_real,
        )
    }
}

/// `fmi3GetInt32`.
///
/// # Safety
/// As for [`get_float64`].
pub unsafe fn get_int32<M: Model>(
    c: Fmi3Instance,
    vrs: *const Fmi3Vr,
    nvr: usize,
    values: *mut i32,
    n_values: usize,
) -> Fmi3Status {
    // SAFETY: forwarded contract.
    unsafe {
        get_values::<M, i32>(
            c,
            "GetInt32",
            vrs,
            nvr,
            values,
            n_values,
            Instance::get_integer,
        )
    }
}

/// `fmi3SetInt32`.
///
/// # Safety
/// As for [`get_float64`].
pub unsafe fn set_int32<M: Model>(
    c: Fmi3Instance,
    vrs: *const Fmi3Vr,
    nvr: usize,
    values: *const i32,
    n_values: usize,
) -> Fmi3Status {
    // SAFETY: forwarded contract.
    unsafe {
        set_values::<M, i32>(
            c,
            "SetInt32",
            vrs,
            nvr,
            values,
            n_values,
            Instance::set_integer,
        )
    }
}

/// `fmi3GetBoolean`.
///
/// # Safety
/// As for [`get_float64`].
pub unsafe fn get_boolean<M: Model>(
    c: Fmi3Instance,
    vrs: *const Fmi3Vr,
    nvr: usize,
    values: *mut Fmi3BoolByte,
    n_values: usize,
) -> Fmi3Status {
    // SAFETY: contracts as documented.
    unsafe {
        with::<M>(c, "GetBoolean", |comp| {
            let vrs = slice("GetBoolean", "valueReferences", vrs, nvr)?;
            let out = slice_mut("GetBoolean", "values", values, n_values)?;
            let mut tmp = vec![false; n_values];
            comp.inst.get_boolean("GetBoolean", vrs, &mut tmp)?;
            for (o, b) in out.iter_mut().zip(tmp) {
                *o = u8::from(b);
            }
            Ok(FMI3_OK)
        })
    }
}

/// `fmi3SetBoolean`.
///
/// # Safety
/// As for [`get_float64`].
pub unsafe fn set_boolean<M: Model>(
    c: Fmi3Instance,
    vrs: *const Fmi3Vr,
    nvr: usize,
    values: *const Fmi3BoolByte,
    n_values: usize,
) -> Fmi3Status {
    // SAFETY: contracts as documented.
    unsafe {
        with::<M>(c, "SetBoolean", |comp| {
            let vrs = slice("SetBoolean", "valueReferences", vrs, nvr)?;
            let v: Vec<bool> = slice("SetBoolean", "values", values, n_values)?
                .iter()
                .map(|b| *b != 0)
                .collect();
            comp.inst.set_boolean("SetBoolean", vrs, &v)?;
            Ok(FMI3_OK)
        })
    }
}

/// `fmi3GetString`: pointers valid until the next call on this instance.
///
/// # Safety
/// As for [`get_float64`].
pub unsafe fn get_string<M: Model>(
    c: Fmi3Instance,
    vrs: *const Fmi3Vr,
    nvr: usize,
    values: *mut *const c_char,
    n_values: usize,
) -> Fmi3Status {
    // SAFETY: contracts as documented.
    unsafe {
        with::<M>(c, "GetString", |comp| {
            let func = "GetString";
            let vrs = slice(func, "valueReferences", vrs, nvr)?;
            let out = slice_mut(func, "values", values, n_values)?;
            let slots = comp
                .inst
                .resolve_get(func, vrs, PortType::String, n_values)?;
            comp.strings.clear();
            for s in slots {
                comp.strings.push(
                    CString::new(comp.inst.values.string[s.offset].replace('\0', " "))
                        .unwrap_or_default(),
                );
            }
            for (o, s) in out.iter_mut().zip(&comp.strings) {
                *o = s.as_ptr();
            }
            Ok(FMI3_OK)
        })
    }
}

/// `fmi3SetString`.
///
/// # Safety
/// `values` holds `n_values` NUL-terminated strings.
pub unsafe fn set_string<M: Model>(
    c: Fmi3Instance,
    vrs: *const Fmi3Vr,
    nvr: usize,
    values: *const *const c_char,
    n_values: usize,
) -> Fmi3Status {
    // SAFETY: contracts as documented.
    unsafe {
        with::<M>(c, "SetString", |comp| {
            let func = "SetString";
            let vrs = slice(func, "valueReferences", vrs, nvr)?;
            let mut v = Vec::with_capacity(n_values);
            for p in slice(func, "values", values, n_values)? {
                v.push(string(func, "values[i]", *p)?);
            }
            comp.inst.set_string(func, vrs, v)?;
            Ok(FMI3_OK)
        })
    }
}

/// `fmi3GetBinary`: pointers into the instance's buffers, valid until the next call.
///
/// # Safety
/// `sizes` and `values` hold `n_values` elements.
pub unsafe fn get_binary<M: Model>(
    c: Fmi3Instance,
    vrs: *const Fmi3Vr,
    nvr: usize,
    sizes: *mut usize,
    values: *mut *const u8,
    n_values: usize,
) -> Fmi3Status {
    // SAFETY: contracts as documented.
    unsafe {
        with::<M>(c, "GetBinary", |comp| {
            let func = "GetBinary";
            let vrs = slice(func, "valueReferences", vrs, nvr)?;
            let sz = slice_mut(func, "valueSizes", sizes, n_values)?;
            let out = slice_mut(func, "values", values, n_values)?;
            let slots = comp
                .inst
                .resolve_get(func, vrs, PortType::Binary, n_values)?;
            for (k, s) in slots.iter().enumerate() {
                let b = &comp.inst.values.binary[s.offset];
                sz[k] = b.len();
                out[k] = b.as_ptr();
            }
            Ok(FMI3_OK)
        })
    }
}

/// `fmi3SetBinary`: copies each buffer.
///
/// # Safety
/// `sizes`/`values` hold `n_values` elements; `values[i]` is readable for `sizes[i]` bytes.
pub unsafe fn set_binary<M: Model>(
    c: Fmi3Instance,
    vrs: *const Fmi3Vr,
    nvr: usize,
    sizes: *const usize,
    values: *const *const u8,
    n_values: usize,
) -> Fmi3Status {
    // SAFETY: contracts as documented.
    unsafe {
        with::<M>(c, "SetBinary", |comp| {
            let func = "SetBinary";
            let vrs = slice(func, "valueReferences", vrs, nvr)?;
            let sz = slice(func, "valueSizes", sizes, n_values)?;
            let ptrs = slice(func, "values", values, n_values)?;
            let mut v = Vec::with_capacity(n_values);
            for (p, n) in ptrs.iter().zip(sz) {
                v.push(slice(func, "values[i]", *p, *n)?.to_vec());
            }
            comp.inst.set_binary(func, vrs, v)?;
            Ok(FMI3_OK)
        })
    }
}

/// `fmi3GetNumberOfVariableDependencies`.
///
/// # Safety
/// `n` writable.
pub unsafe fn get_number_of_variable_dependencies<M: Model>(
    c: Fmi3Instance,
    vr: Fmi3Vr,
    n: *mut usize,
) -> Fmi3Status {
    // SAFETY: contracts as documented.
    unsafe {
        with::<M>(c, "GetNumberOfVariableDependencies", |comp| {
            let func = "GetNumberOfVariableDependencies";
            let p = comp
                .inst
                .ports
                .ports()
                .get(vr as usize)
                .ok_or(ShellError::UnknownVr { func, vr })?;
            if p.causality != Causality::Output {
                return Err(ShellError::Invalid {
                    func,
                    what: format!("`{}` is not an output", p.name),
                });
            }
            if n.is_null() {
                return Err(ShellError::Null {
                    func,
                    arg: "nDependencies",
                });
            }
            *n = p.dependencies.len();
            Ok(FMI3_OK)
        })
    }
}

/// `fmi3GetVariableDependencies` (no per-element dependencies: element indices are 0).
///
/// # Safety
/// The four arrays hold `n` elements.
#[allow(clippy::too_many_arguments)]
pub unsafe fn get_variable_dependencies<M: Model>(
    c: Fmi3Instance,
    vr: Fmi3Vr,
    elem_dep: *mut usize,
    indep: *mut Fmi3Vr,
    elem_indep: *mut usize,
    kinds: *mut c_int,
    n: usize,
) -> Fmi3Status {
    // SAFETY: contracts as documented.
    unsafe {
        with::<M>(c, "GetVariableDependencies", |comp| {
            let func = "GetVariableDependencies";
            let p = comp
                .inst
                .ports
                .ports()
                .get(vr as usize)
                .ok_or(ShellError::UnknownVr { func, vr })?;
            if p.dependencies.len() != n {
                return Err(ShellError::Size {
                    func,
                    what: format!(
                        "`{}` has {} dependencies, caller passed {n}",
                        p.name,
                        p.dependencies.len()
                    ),
                });
            }
            let a = slice_mut(func, "elementIndicesOfDependent", elem_dep, n)?;
            let b = slice_mut(func, "independents", indep, n)?;
            let d = slice_mut(func, "elementIndicesOfIndependents", elem_indep, n)?;
            let k = slice_mut(func, "dependencyKinds", kinds, n)?;
            for (i, dep) in p.dependencies.iter().enumerate() {
                a[i] = 0;
                b[i] = *dep;
                d[i] = 0;
                k[i] = 5; // fmi3Dependent
            }
            Ok(FMI3_OK)
        })
    }
}

/// `fmi3GetFMUState`.
///
/// # Safety
/// `state` NULL, or pointing to NULL or a state of this FMU.
pub unsafe fn get_fmu_state<M: Model>(c: Fmi3Instance, state: *mut Fmi3FmuState) -> Fmi3Status {
    // SAFETY: contracts as documented.
    unsafe {
        with::<M>(c, "GetFMUState", |comp| {
            put_state("GetFMUState", state, STATE_MAGIC, comp.inst.snapshot())?;
            Ok(FMI3_OK)
        })
    }
}

/// `fmi3SetFMUState`.
///
/// # Safety
/// `state` a state of this FMU.
pub unsafe fn set_fmu_state<M: Model>(c: Fmi3Instance, state: Fmi3FmuState) -> Fmi3Status {
    // SAFETY: contracts as documented.
    unsafe {
        with::<M>(c, "SetFMUState", |comp| {
            let s = state_mut("SetFMUState", state, STATE_MAGIC)?;
            comp.inst.restore("SetFMUState", &s.bytes)?;
            Ok(FMI3_OK)
        })
    }
}

/// `fmi3FreeFMUState`.
///
/// # Safety
/// `state` NULL, or pointing to NULL or a state of this FMU.
pub unsafe fn free_fmu_state<M: Model>(c: Fmi3Instance, state: *mut Fmi3FmuState) -> Fmi3Status {
    // SAFETY: contracts as documented.
    unsafe {
        with::<M>(c, "FreeFMUState", |_| {
            free_state("FreeFMUState", state, STATE_MAGIC)?;
            Ok(FMI3_OK)
        })
    }
}

/// `fmi3SerializedFMUStateSize`.
///
/// # Safety
/// `size` writable.
pub unsafe fn serialized_fmu_state_size<M: Model>(
    c: Fmi3Instance,
    state: Fmi3FmuState,
    size: *mut usize,
) -> Fmi3Status {
    // SAFETY: contracts as documented.
    unsafe {
        with::<M>(c, "SerializedFMUStateSize", |_| {
            state_size("SerializedFMUStateSize", state, STATE_MAGIC, size)?;
            Ok(FMI3_OK)
        })
    }
}

/// `fmi3SerializeFMUState`.
///
/// # Safety
/// `bytes` writable for `size` bytes.
pub unsafe fn serialize_fmu_state<M: Model>(
    c: Fmi3Instance,
    state: Fmi3FmuState,
    bytes: *mut u8,
    size: usize,
) -> Fmi3Status {
    // SAFETY: contracts as documented.
    unsafe {
        with::<M>(c, "SerializeFMUState", |_| {
            copy_state_out("SerializeFMUState", state, STATE_MAGIC, bytes, size)?;
            Ok(FMI3_OK)
        })
    }
}

/// `fmi3DeserializeFMUState`.
///
/// # Safety
/// `bytes` readable for `size` bytes; `state` writable.
pub unsafe fn deserialize_fmu_state<M: Model>(
    c: Fmi3Instance,
    bytes: *const u8,
    size: usize,
    state: *mut Fmi3FmuState,
) -> Fmi3Status {
    // SAFETY: contracts as documented.
    unsafe {
        with::<M>(c, "DeserializeFMUState", |comp| {
            let func = "DeserializeFMUState";
            let data = slice(func, "serializedState", bytes, size)?;
            comp.inst
                .check_snapshot(data)
                .map_err(|e| ShellError::Invalid {
                    func,
                    what: e.to_string(),
                })?;
            put_state(func, state, STATE_MAGIC, data.to_vec())?;
            Ok(FMI3_OK)
        })
    }
}

/// `fmi3DoStep`. Never returns early and never asks for event handling.
///
/// # Safety
/// The four out-pointers are NULL or writable.
#[allow(clippy::too_many_arguments)]
pub unsafe fn do_step<M: Model>(
    c: Fmi3Instance,
    t: f64,
    h: f64,
    _no_prior: bool,
    event: *mut bool,
    terminate: *mut bool,
    early: *mut bool,
    last: *mut f64,
) -> Fmi3Status {
    // SAFETY: contracts as documented.
    unsafe {
        with::<M>(c, "DoStep", |comp| {
            let func = "DoStep";
            for (p, arg) in [
                (event, "eventHandlingNeeded"),
                (terminate, "terminateSimulation"),
                (early, "earlyReturn"),
            ] {
                if p.is_null() {
                    return Err(ShellError::Null { func, arg });
                }
            }
            if last.is_null() {
                return Err(ShellError::Null {
                    func,
                    arg: "lastSuccessfulTime",
                });
            }
            let r = comp.inst.do_step(func, t, h);
            *event = false;
            *terminate = false;
            *early = false;
            *last = comp.inst.time_s;
            r?;
            Ok(FMI3_OK)
        })
    }
}

/// A function this CS-only FMU does not provide (ME, SE, clocks, event mode, derivatives).
///
/// # Safety
/// `c` as for [`with`].
pub unsafe fn unsupported<M: Model>(c: Fmi3Instance, func: &'static str) -> Fmi3Status {
    // SAFETY: `c` per contract.
    unsafe { with::<M>(c, func, |_| Err(ShellError::Unsupported { func })) }
}

/// The 75 FMI 3.0 symbol names loaders bind.
pub const SYMBOLS: [&str; 75] = [
    "fmi3GetVersion",
    "fmi3SetDebugLogging",
    "fmi3InstantiateModelExchange",
    "fmi3InstantiateCoSimulation",
    "fmi3InstantiateScheduledExecution",
    "fmi3FreeInstance",
    "fmi3EnterInitializationMode",
    "fmi3ExitInitializationMode",
    "fmi3EnterEventMode",
    "fmi3Terminate",
    "fmi3Reset",
    "fmi3GetFloat32",
    "fmi3GetFloat64",
    "fmi3GetInt8",
    "fmi3GetUInt8",
    "fmi3GetInt16",
    "fmi3GetUInt16",
    "fmi3GetInt32",
    "fmi3GetUInt32",
    "fmi3GetInt64",
    "fmi3GetUInt64",
    "fmi3GetBoolean",
    "fmi3GetString",
    "fmi3GetBinary",
    "fmi3GetClock",
    "fmi3SetFloat32",
    "fmi3SetFloat64",
    "fmi3SetInt8",
    "fmi3SetUInt8",
    "fmi3SetInt16",
    "fmi3SetUInt16",
    "fmi3SetInt32",
    "fmi3SetUInt32",
    "fmi3SetInt64",
    "fmi3SetUInt64",
    "fmi3SetBoolean",
    "fmi3SetString",
    "fmi3SetBinary",
    "fmi3SetClock",
    "fmi3GetNumberOfVariableDependencies",
    "fmi3GetVariableDependencies",
    "fmi3GetFMUState",
    "fmi3SetFMUState",
    "fmi3FreeFMUState",
    "fmi3SerializedFMUStateSize",
    "fmi3SerializeFMUState",
    "fmi3DeserializeFMUState",
    "fmi3GetDirectionalDerivative",
    "fmi3GetAdjointDerivative",
    "fmi3EnterConfigurationMode",
    "fmi3ExitConfigurationMode",
    "fmi3GetIntervalDecimal",
    "fmi3GetIntervalFraction",
    "fmi3GetShiftDecimal",
    "fmi3GetShiftFraction",
    "fmi3SetIntervalDecimal",
    "fmi3SetIntervalFraction",
    "fmi3SetShiftDecimal",
    "fmi3SetShiftFraction",
    "fmi3EvaluateDiscreteStates",
    "fmi3UpdateDiscreteStates",
    "fmi3EnterContinuousTimeMode",
    "fmi3CompletedIntegratorStep",
    "fmi3SetTime",
    "fmi3SetContinuousStates",
    "fmi3GetContinuousStateDerivatives",
    "fmi3GetEventIndicators",
    "fmi3GetContinuousStates",
    "fmi3GetNominalsOfContinuousStates",
    "fmi3GetNumberOfEventIndicators",
    "fmi3GetNumberOfContinuousStates",
    "fmi3EnterStepMode",
    "fmi3GetOutputDerivatives",
    "fmi3DoStep",
    "fmi3ActivateModelPartition",
];

/// Exports the 75 FMI 3.0 symbols for model type `$model` (use once, in a cdylib).
#[macro_export]
macro_rules! export_fmi3 {
    ($model:ty) => {
        mod __agrinav_fmi3_exports {
            #![allow(non_snake_case, clippy::missing_safety_doc, clippy::too_many_arguments)]
            use super::*;
            use std::ffi::{c_char, c_int, c_void};
            use $crate::fmu::fmi3 as s;
            type M = $model;
            type I = s::Fmi3Instance;
            type Vr = s::Fmi3Vr;
            type Log = Option<s::Fmi3LogMessage>;

            $crate::__fmi3_absent!(M, I, Vr, fmi3GetFloat32, fmi3SetFloat32, f32, "Float32");
            $crate::__fmi3_absent!(M, I, Vr, fmi3GetInt8, fmi3SetInt8, i8, "Int8");
            $crate::__fmi3_absent!(M, I, Vr, fmi3GetUInt8, fmi3SetUInt8, u8, "UInt8");
            $crate::__fmi3_absent!(M, I, Vr, fmi3GetInt16, fmi3SetInt16, i16, "Int16");
            $crate::__fmi3_absent!(M, I, Vr, fmi3GetUInt16, fmi3SetUInt16, u16, "UInt16");
            $crate::__fmi3_absent!(M, I, Vr, fmi3GetUInt32, fmi3SetUInt32, u32, "UInt32");
            $crate::__fmi3_absent!(M, I, Vr, fmi3GetInt64, fmi3SetInt64, i64, "Int64");
            $crate::__fmi3_absent!(M, I, Vr, fmi3GetUInt64, fmi3SetUInt64, u64, "UInt64");
            $crate::__fmi3_unsupported!(M, I, Vr, fmi3GetClock(vr: *const Vr, n: usize, v: *mut u8));
            $crate::__fmi3_unsupported!(M, I, Vr, fmi3SetClock(vr: *const Vr, n: usize, v: *const u8));
            $crate::__fmi3_unsupported!(M, I, Vr, fmi3EnterEventMode());
            $crate::__fmi3_unsupported!(M, I, Vr, fmi3GetDirectionalDerivative(u: *const Vr, nu: usize, k: *const Vr, nk: usize, seed: *const f64, ns: usize, sens: *mut f64, nsens: usize));
            $crate::__fmi3_unsupported!(M, I, Vr, fmi3GetAdjointDerivative(u: *const Vr, nu: usize, k: *const Vr, nk: usize, seed: *const f64, ns: usize, sens: *mut f64, nsens: usize));
            $crate::__fmi3_unsupported!(M, I, Vr, fmi3GetIntervalDecimal(vr: *const Vr, n: usize, iv: *mut f64, q: *mut c_int));
            $crate::__fmi3_unsupported!(M, I, Vr, fmi3GetIntervalFraction(vr: *const Vr, n: usize, cnt: *mut u64, res: *mut u64, q: *mut c_int));
            $crate::__fmi3_unsupported!(M, I, Vr, fmi3GetShiftDecimal(vr: *const Vr, n: usize, sh: *mut f64));
            $crate::__fmi3_unsupported!(M, I, Vr, fmi3GetShiftFraction(vr: *const Vr, n: usize, cnt: *mut u64, res: *mut u64));
            $crate::__fmi3_unsupported!(M, I, Vr, fmi3SetIntervalDecimal(vr: *const Vr, n: usize, iv: *const f64));
            $crate::__fmi3_unsupported!(M, I, Vr, fmi3SetIntervalFraction(vr: *const Vr, n: usize, cnt: *const u64, res: *const u64));
            $crate::__fmi3_unsupported!(M, I, Vr, fmi3SetShiftDecimal(vr: *const Vr, n: usize, sh: *const f64));
            $crate::__fmi3_unsupported!(M, I, Vr, fmi3SetShiftFraction(vr: *const Vr, n: usize, cnt: *const u64, res: *const u64));
            $crate::__fmi3_unsupported!(M, I, Vr, fmi3EvaluateDiscreteStates());
            $crate::__fmi3_unsupported!(M, I, Vr, fmi3UpdateDiscreteStates(a: *mut bool, b: *mut bool, d: *mut bool, e: *mut bool, f: *mut bool, t: *mut f64));
            $crate::__fmi3_unsupported!(M, I, Vr, fmi3EnterContinuousTimeMode());
            $crate::__fmi3_unsupported!(M, I, Vr, fmi3CompletedIntegratorStep(np: bool, a: *mut bool, b: *mut bool));
            $crate::__fmi3_unsupported!(M, I, Vr, fmi3SetTime(t: f64));
            $crate::__fmi3_unsupported!(M, I, Vr, fmi3SetContinuousStates(x: *const f64, n: usize));
            $crate::__fmi3_unsupported!(M, I, Vr, fmi3GetContinuousStateDerivatives(x: *mut f64, n: usize));
            $crate::__fmi3_unsupported!(M, I, Vr, fmi3GetEventIndicators(x: *mut f64, n: usize));
            $crate::__fmi3_unsupported!(M, I, Vr, fmi3GetContinuousStates(x: *mut f64, n: usize));
            $crate::__fmi3_unsupported!(M, I, Vr, fmi3GetNominalsOfContinuousStates(x: *mut f64, n: usize));
            $crate::__fmi3_unsupported!(M, I, Vr, fmi3GetNumberOfEventIndicators(n: *mut usize));
            $crate::__fmi3_unsupported!(M, I, Vr, fmi3GetNumberOfContinuousStates(n: *mut usize));
            $crate::__fmi3_unsupported!(M, I, Vr, fmi3GetOutputDerivatives(vr: *const Vr, n: usize, o: *const i32, v: *mut f64, nv: usize));
            $crate::__fmi3_unsupported!(M, I, Vr, fmi3ActivateModelPartition(clock: Vr, t: f64));

            #[unsafe(no_mangle)]
            pub extern "C" fn fmi3GetVersion() -> *const c_char { s::get_version() }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3SetDebugLogging(c: I, on: bool, n: usize, cats: *const *const c_char) -> c_int {
                // SAFETY: forwarded under the FMI caller's contract.
                unsafe { s::set_debug_logging::<M>(c, on, n, cats) }
            }
            #[unsafe(no_mangle)]
            pub extern "C" fn fmi3InstantiateModelExchange(_n: *const c_char, _t: *const c_char, _r: *const c_char, _v: bool, _l: bool, env: *mut c_void, log: Log) -> I {
                s::instantiate_unsupported("ModelExchange", log, env)
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3InstantiateCoSimulation(name: *const c_char, token: *const c_char, res: *const c_char, visible: bool, logging: bool, event_mode: bool, early: bool, _req: *const Vr, _nreq: usize, env: *mut c_void, log: Log, _iu: *mut c_void) -> I {
                // SAFETY: forwarded under the FMI caller's contract.
                unsafe { s::instantiate_co_simulation::<M>(name, token, res, visible, logging, event_mode, early, env, log) }
            }
            #[unsafe(no_mangle)]
            pub extern "C" fn fmi3InstantiateScheduledExecution(_n: *const c_char, _t: *const c_char, _r: *const c_char, _v: bool, _l: bool, env: *mut c_void, log: Log, _cu: *mut c_void, _lp: *mut c_void, _up: *mut c_void) -> I {
                s::instantiate_unsupported("ScheduledExecution", log, env)
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3FreeInstance(c: I) {
                // SAFETY: forwarded under the FMI caller's contract.
                unsafe { s::free_instance::<M>(c) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3EnterInitializationMode(c: I, td: bool, tol: f64, t0: f64, sd: bool, t1: f64) -> c_int {
                // SAFETY: forwarded under the FMI caller's contract.
                unsafe { s::enter_initialization_mode::<M>(c, td, tol, t0, sd, t1) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3ExitInitializationMode(c: I) -> c_int {
                // SAFETY: forwarded under the FMI caller's contract.
                unsafe { s::lifecycle::<M>(c, "ExitInitializationMode") }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3Terminate(c: I) -> c_int {
                // SAFETY: forwarded under the FMI caller's contract.
                unsafe { s::lifecycle::<M>(c, "Terminate") }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3Reset(c: I) -> c_int {
                // SAFETY: forwarded under the FMI caller's contract.
                unsafe { s::lifecycle::<M>(c, "Reset") }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3EnterConfigurationMode(c: I) -> c_int {
                // SAFETY: forwarded under the FMI caller's contract.
                unsafe { s::lifecycle::<M>(c, "EnterConfigurationMode") }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3ExitConfigurationMode(c: I) -> c_int {
                // SAFETY: forwarded under the FMI caller's contract.
                unsafe { s::lifecycle::<M>(c, "ExitConfigurationMode") }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3EnterStepMode(c: I) -> c_int {
                // SAFETY: forwarded under the FMI caller's contract.
                unsafe { s::lifecycle::<M>(c, "EnterStepMode") }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3GetFloat64(c: I, vr: *const Vr, n: usize, v: *mut f64, nv: usize) -> c_int {
                // SAFETY: forwarded under the FMI caller's contract.
                unsafe { s::get_float64::<M>(c, vr, n, v, nv) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3SetFloat64(c: I, vr: *const Vr, n: usize, v: *const f64, nv: usize) -> c_int {
                // SAFETY: forwarded under the FMI caller's contract.
                unsafe { s::set_float64::<M>(c, vr, n, v, nv) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3GetInt32(c: I, vr: *const Vr, n: usize, v: *mut i32, nv: usize) -> c_int {
                // SAFETY: forwarded under the FMI caller's contract.
                unsafe { s::get_int32::<M>(c, vr, n, v, nv) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3SetInt32(c: I, vr: *const Vr, n: usize, v: *const i32, nv: usize) -> c_int {
                // SAFETY: forwarded under the FMI caller's contract.
                unsafe { s::set_int32::<M>(c, vr, n, v, nv) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3GetBoolean(c: I, vr: *const Vr, n: usize, v: *mut u8, nv: usize) -> c_int {
                // SAFETY: forwarded under the FMI caller's contract.
                unsafe { s::get_boolean::<M>(c, vr, n, v, nv) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3SetBoolean(c: I, vr: *const Vr, n: usize, v: *const u8, nv: usize) -> c_int {
                // SAFETY: forwarded under the FMI caller's contract.
                unsafe { s::set_boolean::<M>(c, vr, n, v, nv) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3GetString(c: I, vr: *const Vr, n: usize, v: *mut *const c_char, nv: usize) -> c_int {
                // SAFETY: forwarded under the FMI caller's contract.
                unsafe { s::get_string::<M>(c, vr, n, v, nv) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3SetString(c: I, vr: *const Vr, n: usize, v: *const *const c_char, nv: usize) -> c_int {
                // SAFETY: forwarded under the FMI caller's contract.
                unsafe { s::set_string::<M>(c, vr, n, v, nv) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3GetBinary(c: I, vr: *const Vr, n: usize, sz: *mut usize, v: *mut *const u8, nv: usize) -> c_int {
                // SAFETY: forwarded under the FMI caller's contract.
                unsafe { s::get_binary::<M>(c, vr, n, sz, v, nv) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3SetBinary(c: I, vr: *const Vr, n: usize, sz: *const usize, v: *const *const u8, nv: usize) -> c_int {
                // SAFETY: forwarded under the FMI caller's contract.
                unsafe { s::set_binary::<M>(c, vr, n, sz, v, nv) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3GetNumberOfVariableDependencies(c: I, vr: Vr, n: *mut usize) -> c_int {
                // SAFETY: forwarded under the FMI caller's contract.
                unsafe { s::get_number_of_variable_dependencies::<M>(c, vr, n) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3GetVariableDependencies(c: I, vr: Vr, ed: *mut usize, ind: *mut Vr, ei: *mut usize, k: *mut c_int, n: usize) -> c_int {
                // SAFETY: forwarded under the FMI caller's contract.
                unsafe { s::get_variable_dependencies::<M>(c, vr, ed, ind, ei, k, n) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3GetFMUState(c: I, st: *mut *mut c_void) -> c_int {
                // SAFETY: forwarded under the FMI caller's contract.
                unsafe { s::get_fmu_state::<M>(c, st) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3SetFMUState(c: I, st: *mut c_void) -> c_int {
                // SAFETY: forwarded under the FMI caller's contract.
                unsafe { s::set_fmu_state::<M>(c, st) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3FreeFMUState(c: I, st: *mut *mut c_void) -> c_int {
                // SAFETY: forwarded under the FMI caller's contract.
                unsafe { s::free_fmu_state::<M>(c, st) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3SerializedFMUStateSize(c: I, st: *mut c_void, size: *mut usize) -> c_int {
                // SAFETY: forwarded under the FMI caller's contract.
                unsafe { s::serialized_fmu_state_size::<M>(c, st, size) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3SerializeFMUState(c: I, st: *mut c_void, b: *mut u8, size: usize) -> c_int {
                // SAFETY: forwarded under the FMI caller's contract.
                unsafe { s::serialize_fmu_state::<M>(c, st, b, size) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3DeserializeFMUState(c: I, b: *const u8, size: usize, st: *mut *mut c_void) -> c_int {
                // SAFETY: forwarded under the FMI caller's contract.
                unsafe { s::deserialize_fmu_state::<M>(c, b, size, st) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3DoStep(c: I, t: f64, h: f64, np: bool, ev: *mut bool, term: *mut bool, early: *mut bool, last: *mut f64) -> c_int {
                // SAFETY: forwarded under the FMI caller's contract.
                unsafe { s::do_step::<M>(c, t, h, np, ev, term, early, last) }
            }
        }
    };
}

/// Internal to [`export_fmi3!`]: getter and setter for a type this FMU has no variables of.
#[doc(hidden)]
#[macro_export]
macro_rules! __fmi3_absent {
    ($m:ty, $i:ty, $vr:ty, $get:ident, $set:ident, $t:ty, $name:literal) => {
        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn $get(
            c: $i,
            vr: *const $vr,
            n: usize,
            _v: *mut $t,
            _nv: usize,
        ) -> std::ffi::c_int {
            // SAFETY: forwarded under the FMI caller's contract.
            unsafe { $crate::fmu::fmi3::absent_type::<$m>(c, &stringify!($get)[4..], $name, vr, n) }
        }
        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn $set(
            c: $i,
            vr: *const $vr,
            n: usize,
            _v: *const $t,
            _nv: usize,
        ) -> std::ffi::c_int {
            // SAFETY: forwarded under the FMI caller's contract.
            unsafe { $crate::fmu::fmi3::absent_type::<$m>(c, &stringify!($set)[4..], $name, vr, n) }
        }
    };
}

/// Internal to [`export_fmi3!`]: a function this CS-only FMU refuses with `fmi3Error`.
#[doc(hidden)]
#[macro_export]
macro_rules! __fmi3_unsupported {
    ($m:ty, $i:ty, $vr:ty, $name:ident ( $($arg:ident : $t:ty),* )) => {
        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn $name(c: $i, $($arg: $t),*) -> std::ffi::c_int {
            $(let _ = $arg;)*
            // SAFETY: forwarded under the FMI caller's contract.
            unsafe { $crate::fmu::fmi3::unsupported::<$m>(c, &stringify!($name)[4..]) }
        }
    };
}
