//! The FMI 2.0 Co-Simulation shell: the C types of `fmi2FunctionTypes.h` and one generic
//! implementation of each of the 34 common + co-simulation functions, shared by every model.
//! [`crate::export_fmi2!`] stamps out the `#[no_mangle] extern "C"` symbols for one model in a
//! cdylib. Every function null-checks its pointers, runs inside `catch_unwind`, and reports a
//! refusal as `fmi2Error` plus a message through the logger callback.

use super::ffi::{
    copy_state_out, free_state, log_text, put_state, slice, slice_mut, state_mut, state_size,
    string,
};
use super::instance::{Instance, LogFn, Phase, Severity, ShellError};
use super::model::Model;
use super::ports::{FmiVersion, PortType};
use std::ffi::{CString, c_char, c_int, c_uint, c_void};
use std::panic::{AssertUnwindSafe, catch_unwind};

/// `fmi2Status`.
pub type Fmi2Status = c_int;
/// `fmi2OK`.
pub const FMI2_OK: Fmi2Status = 0;
/// `fmi2Warning`.
pub const FMI2_WARNING: Fmi2Status = 1;
/// `fmi2Discard`.
pub const FMI2_DISCARD: Fmi2Status = 2;
/// `fmi2Error`.
pub const FMI2_ERROR: Fmi2Status = 3;
/// `fmi2Fatal`.
pub const FMI2_FATAL: Fmi2Status = 4;
/// `fmi2CoSimulation` (the `fmi2Type` value).
pub const FMI2_COSIMULATION: c_int = 1;
/// `fmi2Component`.
pub type Fmi2Component = *mut c_void;
/// `fmi2FMUstate`.
pub type Fmi2FmuState = *mut c_void;
/// `fmi2ValueReference`.
pub type Fmi2Vr = c_uint;
/// `fmi2Boolean` (an `int`).
pub type Fmi2Boolean = c_int;

/// `fmi2CallbackLogger` (variadic; we pass a pre-formatted, `%`-escaped message).
pub type Fmi2Logger = unsafe extern "C" fn(
    env: *mut c_void,
    instance_name: *const c_char,
    status: Fmi2Status,
    category: *const c_char,
    message: *const c_char,
    ...
);

/// `fmi2CallbackFunctions`.
#[repr(C)]
#[derive(Debug, Clone, Copy)]
pub struct Fmi2CallbackFunctions {
    /// `logger`.
    pub logger: Option<Fmi2Logger>,
    /// `allocateMemory` (not used: `canNotUseMemoryManagementFunctions="true"`).
    pub allocate_memory: Option<unsafe extern "C" fn(usize, usize) -> *mut c_void>,
    /// `freeMemory` (not used).
    pub free_memory: Option<unsafe extern "C" fn(*mut c_void)>,
    /// `stepFinished` (not used: no asynchronous doStep).
    pub step_finished: Option<unsafe extern "C" fn(*mut c_void, Fmi2Status)>,
    /// `componentEnvironment`.
    pub component_environment: *mut c_void,
}

const MAGIC: u64 = 0x4147_524e_4156_3246; // "AGRNAV2F"
const STATE_MAGIC: u64 = 0x4147_524e_5354_3246; // "AGRNST2F"

/// What an `fmi2Component` points to.
pub struct Component<M: Model> {
    magic: u64,
    /// The version-neutral instance.
    pub inst: Instance<M>,
    strings: Vec<CString>,
}

fn status_code(sev: Severity) -> Fmi2Status {
    match sev {
        Severity::Info => FMI2_OK,
        Severity::Warning => FMI2_WARNING,
        Severity::Error => FMI2_ERROR,
    }
}

/// Runs `f` on the component behind `c`, mapping errors and panics to `fmi2Error`.
///
/// # Safety
/// `c` must be NULL or a pointer returned by [`instantiate`] for the same `M` and not yet freed.
unsafe fn with<M: Model>(
    c: Fmi2Component,
    func: &'static str,
    f: impl FnOnce(&mut Component<M>) -> Result<Fmi2Status, ShellError>,
) -> Fmi2Status {
    if c.is_null() {
        return FMI2_ERROR;
    }
    // SAFETY: per the contract, `c` came from `instantiate::<M>` (a leaked Box) and is live.
    let comp = unsafe { &mut *(c as *mut Component<M>) };
    if comp.magic != MAGIC {
        return FMI2_ERROR;
    }
    match catch_unwind(AssertUnwindSafe(|| f(&mut *comp))) {
        Ok(Ok(status)) => {
            if comp.inst.logging_on {
                comp.inst.log(Severity::Info, &format!("fmi2{func}: ok"));
            }
            status
        }
        Ok(Err(e)) => {
            comp.inst.log(Severity::Error, &format!("fmi2{e}"));
            FMI2_ERROR
        }
        Err(_) => {
            comp.inst.phase = Phase::Error;
            comp.inst.log(
                Severity::Error,
                &format!("fmi2{func}: internal error (panic caught)"),
            );
            FMI2_ERROR
        }
    }
}

/// `fmi2GetTypesPlatform`.
pub fn get_types_platform() -> *const c_char {
    c"default".as_ptr()
}

/// `fmi2GetVersion`.
pub fn get_version() -> *const c_char {
    c"2.0".as_ptr()
}

/// `fmi2Instantiate`. Returns NULL (after logging why, if a logger was given) on a wrong type,
/// NULL arguments, or a `guid` this binary does not match.
///
/// # Safety
/// String arguments must be NULL or NUL-terminated; `callbacks` NULL or a valid struct.
pub unsafe fn instantiate<M: Model>(
    name: *const c_char,
    fmu_type: c_int,
    guid: *const c_char,
    _resource_location: *const c_char,
    callbacks: *const Fmi2CallbackFunctions,
    _visible: Fmi2Boolean,
    logging_on: Fmi2Boolean,
) -> Fmi2Component {
    let result = catch_unwind(AssertUnwindSafe(|| {
        // SAFETY: `callbacks` is NULL or valid per the contract; we copy it.
        let cb = if callbacks.is_null() {
            None
        } else {
            Some(unsafe { *callbacks })
        };
        // SAFETY: NULL or NUL-terminated per the contract.
        let name_s = unsafe { string("Instantiate", "instanceName", name) }
            .unwrap_or_else(|_| "agrinav".to_string());
        let name_c = CString::new(name_s.clone()).unwrap_or_default();
        let logger: Option<LogFn> = cb
            .and_then(|cb| cb.logger.map(|l| (l, cb.component_environment)))
            .map(|(l, env)| {
                Box::new(move |sev: Severity, cat: &str, msg: &str| {
                    let cat = log_text(cat);
                    let msg = log_text(msg);
                    // SAFETY: the master's logger, called with valid NUL-terminated strings
                    // and no variadic arguments (the message has no unescaped `%`).
                    unsafe {
                        l(
                            env,
                            name_c.as_ptr(),
                            status_code(sev),
                            cat.as_ptr(),
                            msg.as_ptr(),
                        )
                    }
                }) as LogFn
            });
        let fail = |msg: String| {
            if let Some(l) = &logger {
                l(Severity::Error, "logStatusError", &msg);
            }
            std::ptr::null_mut::<c_void>()
        };
        if name.is_null() {
            return fail("fmi2Instantiate: instanceName is NULL".into());
        }
        if fmu_type != FMI2_COSIMULATION {
            return fail(format!(
                "fmi2Instantiate: fmuType {fmu_type} requested; this FMU supports Co-Simulation only"
            ));
        }
        // SAFETY: NULL or NUL-terminated per the contract.
        let token = match unsafe { string("Instantiate", "fmuGUID", guid) } {
            Ok(t) => t,
            Err(e) => return fail(format!("fmi2{e}")),
        };
        match Instance::<M>::new(&name_s, FmiVersion::Fmi2, &token, logging_on != 0, logger) {
            Ok(inst) => Box::into_raw(Box::new(Component {
                magic: MAGIC,
                inst,
                strings: Vec::new(),
            })) as Fmi2Component,
            Err(msg) => {
                // The logger moved into the failed constructor call; report via a fresh one.
                if let Some(cb) = cb
                    && let Some(l) = cb.logger
                {
                    let n = log_text(&name_s);
                    let m = log_text(&format!("fmi2Instantiate: {msg}"));
                    // SAFETY: as above.
                    unsafe {
                        l(
                            cb.component_environment,
                            n.as_ptr(),
                            FMI2_ERROR,
                            c"logStatusError".as_ptr(),
                            m.as_ptr(),
                        )
                    };
                }
                std::ptr::null_mut()
            }
        }
    }));
    result.unwrap_or(std::ptr::null_mut())
}

/// `fmi2FreeInstance`.
///
/// # Safety
/// `c` must be NULL or a live component of `M`; it is invalid afterwards.
pub unsafe fn free_instance<M: Model>(c: Fmi2Component) {
    if c.is_null() {
        return;
    }
    // SAFETY: per the contract `c` is a live component of `M`.
    let comp = unsafe { &mut *(c as *mut Component<M>) };
    if comp.magic != MAGIC {
        return;
    }
    comp.magic = 0;
    let _ = catch_unwind(AssertUnwindSafe(|| {
        // SAFETY: `c` was created by Box::into_raw in `instantiate::<M>`.
        drop(unsafe { Box::from_raw(c as *mut Component<M>) });
    }));
}

/// `fmi2SetDebugLogging`.
///
/// # Safety
/// `categories` must hold `n` NUL-terminated strings (or be NULL with `n == 0`).
pub unsafe fn set_debug_logging<M: Model>(
    c: Fmi2Component,
    on: Fmi2Boolean,
    n: usize,
    categories: *const *const c_char,
) -> Fmi2Status {
    // SAFETY: `c` per `with`'s contract, `categories` per ours.
    unsafe {
        with::<M>(c, "SetDebugLogging", |comp| {
            let func = "SetDebugLogging";
            let ptrs = slice(func, "categories", categories, n)?;
            let mut names = Vec::with_capacity(n);
            for p in ptrs {
                names.push(string(func, "categories[i]", *p)?);
            }
            let refs: Vec<&str> = names.iter().map(String::as_str).collect();
            comp.inst.set_debug_logging(on != 0, &refs)?;
            Ok(FMI2_OK)
        })
    }
}

/// `fmi2SetupExperiment`.
///
/// # Safety
/// `c` as for [`with`].
pub unsafe fn setup_experiment<M: Model>(
    c: Fmi2Component,
    _tolerance_defined: Fmi2Boolean,
    _tolerance: f64,
    start: f64,
    stop_defined: Fmi2Boolean,
    stop: f64,
) -> Fmi2Status {
    // SAFETY: `c` per contract.
    unsafe {
        with::<M>(c, "SetupExperiment", |comp| {
            if comp.inst.phase != Phase::Instantiated {
                return Err(ShellError::WrongState {
                    func: "SetupExperiment",
                    phase: comp.inst.phase,
                });
            }
            comp.inst.setup_experiment(
                "SetupExperiment",
                start,
                (stop_defined != 0).then_some(stop),
            )?;
            Ok(FMI2_OK)
        })
    }
}

macro_rules! simple {
    ($(#[$m:meta])* $fn_name:ident, $func:literal, $method:ident) => {
        $(#[$m])*
        ///
        /// # Safety
        /// `c` must be NULL or a live component of `M`.
        pub unsafe fn $fn_name<M: Model>(c: Fmi2Component) -> Fmi2Status {
            // SAFETY: `c` per contract.
            unsafe {
                with::<M>(c, $func, |comp| {
                    comp.inst.$method()?;
                    Ok(FMI2_OK)
                })
            }
        }
    };
}

simple!(
    /// `fmi2EnterInitializationMode`.
    enter_initialization_mode, "EnterInitializationMode", enter_initialization
);
simple!(
    /// `fmi2ExitInitializationMode`.
    exit_initialization_mode, "ExitInitializationMode", exit_initialization
);
simple!(
    /// `fmi2Terminate`.
    terminate, "Terminate", terminate
);
simple!(
    /// `fmi2Reset`.
    reset, "Reset", reset
);

type GetFn<M, T> = fn(&Instance<M>, &'static str, &[u32], &mut [T]) -> Result<(), ShellError>;
type SetFn<M, T> = fn(&mut Instance<M>, &'static str, &[u32], &[T]) -> Result<(), ShellError>;

/// Shared body of `fmi2GetReal`/`fmi2GetInteger`.
///
/// # Safety
/// `vr` and `value` must hold `nvr` elements (or be NULL with `nvr == 0`).
unsafe fn get_values<M: Model, T>(
    c: Fmi2Component,
    func: &'static str,
    vr: *const Fmi2Vr,
    nvr: usize,
    value: *mut T,
    get: GetFn<M, T>,
) -> Fmi2Status {
    // SAFETY: pointer contracts as documented.
    unsafe {
        with::<M>(c, func, |comp| {
            let vrs = slice(func, "vr", vr, nvr)?;
            let out = slice_mut(func, "value", value, nvr)?;
            get(&comp.inst, func, vrs, out)?;
            Ok(FMI2_OK)
        })
    }
}

/// Shared body of `fmi2SetReal`/`fmi2SetInteger`.
///
/// # Safety
/// As for [`get_values`].
unsafe fn set_values<M: Model, T>(
    c: Fmi2Component,
    func: &'static str,
    vr: *const Fmi2Vr,
    nvr: usize,
    value: *const T,
    set: SetFn<M, T>,
) -> Fmi2Status {
    // SAFETY: pointer contracts as documented.
    unsafe {
        with::<M>(c, func, |comp| {
            let vrs = slice(func, "vr", vr, nvr)?;
            let vals = slice(func, "value", value, nvr)?;
            set(&mut comp.inst, func, vrs, vals)?;
            Ok(FMI2_OK)
        })
    }
}

/// `fmi2GetReal`.
///
/// # Safety
/// `vr` and `value` must hold `nvr` elements (or be NULL with `nvr == 0`).
pub unsafe fn get_real<M: Model>(
    c: Fmi2Component,
    vr: *const Fmi2Vr,
    nvr: usize,
    value: *mut f64,
) -> Fmi2Status {
    // SAFETY: forwarded contract.
    unsafe { get_values::<M, f64>(c, "GetReal", vr, nvr, value, Instance::get_real) }
}

/// `fmi2SetReal`.
///
/// # Safety
/// As for [`get_real`].
pub unsafe fn set_real<M: Model>(
    c: Fmi2Component,
    vr: *const Fmi2Vr,
    nvr: usize,
    value: *const f64,
) -> Fmi2Status {
    // SAFETY: forwarded contract.
    unsafe { set_values::<M, f64>(c, "SetReal", vr, nvr, value, Instance::set_real) }
}

/// `fmi2GetInteger`.
///
/// # Safety
/// As for [`get_real`].
pub unsafe fn get_integer<M: Model>(
    c: Fmi2Component,
    vr: *const Fmi2Vr,
    nvr: usize,
    value: *mut c_int,
) -> Fmi2Status {
    // SAFETY: forwarded contract.
    unsafe { get_values::<M, c_int>(c, "GetInteger", vr, nvr, value, Instance::get_integer) }
}

/// `fmi2SetInteger`.
///
/// # Safety
/// As for [`get_real`].
pub unsafe fn set_integer<M: Model>(
    c: Fmi2Component,
    vr: *const Fmi2Vr,
    nvr: usize,
    value: *const c_int,
) -> Fmi2Status {
    // SAFETY: forwarded contract.
    unsafe { set_values::<M, c_int>(c, "SetInteger", vr, nvr, value, Instance::set_integer) }
}

/// `fmi2GetBoolean`.
///
/// # Safety
/// As for [`get_real`].
pub unsafe fn get_boolean<M: Model>(
    c: Fmi2Component,
    vr: *const Fmi2Vr,
    nvr: usize,
    value: *mut Fmi2Boolean,
) -> Fmi2Status {
    // SAFETY: pointer contracts as documented.
    unsafe {
        with::<M>(c, "GetBoolean", |comp| {
            let vrs = slice("GetBoolean", "vr", vr, nvr)?;
            let out = slice_mut("GetBoolean", "value", value, nvr)?;
            let mut tmp = vec![false; nvr];
            comp.inst.get_boolean("GetBoolean", vrs, &mut tmp)?;
            for (o, b) in out.iter_mut().zip(tmp) {
                *o = Fmi2Boolean::from(b);
            }
            Ok(FMI2_OK)
        })
    }
}

/// `fmi2SetBoolean`.
///
/// # Safety
/// As for [`get_real`].
pub unsafe fn set_boolean<M: Model>(
    c: Fmi2Component,
    vr: *const Fmi2Vr,
    nvr: usize,
    value: *const Fmi2Boolean,
) -> Fmi2Status {
    // SAFETY: pointer contracts as documented.
    unsafe {
        with::<M>(c, "SetBoolean", |comp| {
            let vrs = slice("SetBoolean", "vr", vr, nvr)?;
            let vals: Vec<bool> = slice("SetBoolean", "value", value, nvr)?
                .iter()
                .map(|b| *b != 0)
                .collect();
            comp.inst.set_boolean("SetBoolean", vrs, &vals)?;
            Ok(FMI2_OK)
        })
    }
}

/// `fmi2GetString`. The returned pointers stay valid until the next call on this instance.
///
/// # Safety
/// As for [`get_real`].
pub unsafe fn get_string<M: Model>(
    c: Fmi2Component,
    vr: *const Fmi2Vr,
    nvr: usize,
    value: *mut *const c_char,
) -> Fmi2Status {
    // SAFETY: pointer contracts as documented.
    unsafe {
        with::<M>(c, "GetString", |comp| {
            let func = "GetString";
            let vrs = slice(func, "vr", vr, nvr)?;
            let out = slice_mut(func, "value", value, nvr)?;
            let slots = comp.inst.resolve_get(func, vrs, PortType::String, nvr)?;
            comp.strings.clear();
            for s in slots {
                let text = &comp.inst.values.string[s.offset];
                comp.strings
                    .push(CString::new(text.replace('\0', " ")).unwrap_or_default());
            }
            for (o, s) in out.iter_mut().zip(&comp.strings) {
                *o = s.as_ptr();
            }
            Ok(FMI2_OK)
        })
    }
}

/// `fmi2SetString`.
///
/// # Safety
/// `vr`/`value` hold `nvr` elements; each `value[i]` is NUL-terminated.
pub unsafe fn set_string<M: Model>(
    c: Fmi2Component,
    vr: *const Fmi2Vr,
    nvr: usize,
    value: *const *const c_char,
) -> Fmi2Status {
    // SAFETY: pointer contracts as documented.
    unsafe {
        with::<M>(c, "SetString", |comp| {
            let func = "SetString";
            let vrs = slice(func, "vr", vr, nvr)?;
            let ptrs = slice(func, "value", value, nvr)?;
            let mut vals = Vec::with_capacity(nvr);
            for p in ptrs {
                vals.push(string(func, "value[i]", *p)?);
            }
            comp.inst.set_string(func, vrs, vals)?;
            Ok(FMI2_OK)
        })
    }
}

/// `fmi2DoStep`.
///
/// # Safety
/// `c` as for [`with`].
pub unsafe fn do_step<M: Model>(
    c: Fmi2Component,
    t: f64,
    h: f64,
    _no_prior: Fmi2Boolean,
) -> Fmi2Status {
    // SAFETY: `c` per contract.
    unsafe {
        with::<M>(c, "DoStep", |comp| {
            comp.inst.do_step("DoStep", t, h)?;
            Ok(FMI2_OK)
        })
    }
}

/// `fmi2CancelStep`: doStep never returns `fmi2Pending`, so there is nothing to cancel.
///
/// # Safety
/// `c` as for [`with`].
pub unsafe fn cancel_step<M: Model>(c: Fmi2Component) -> Fmi2Status {
    // SAFETY: `c` per contract.
    unsafe {
        with::<M>(c, "CancelStep", |_| {
            Err(ShellError::Invalid {
                func: "CancelStep",
                what: "no asynchronous step is pending".into(),
            })
        })
    }
}

/// `fmi2GetFMUstate`: saves a snapshot (reusing `*state` when it is one of ours).
///
/// # Safety
/// `state` must be NULL or point to NULL or to an FMU state of this FMU.
pub unsafe fn get_fmu_state<M: Model>(c: Fmi2Component, state: *mut Fmi2FmuState) -> Fmi2Status {
    // SAFETY: pointer contracts as documented.
    unsafe {
        with::<M>(c, "GetFMUstate", |comp| {
            put_state("GetFMUstate", state, STATE_MAGIC, comp.inst.snapshot())?;
            Ok(FMI2_OK)
        })
    }
}

/// `fmi2SetFMUstate`.
///
/// # Safety
/// `state` must be an FMU state of this FMU.
pub unsafe fn set_fmu_state<M: Model>(c: Fmi2Component, state: Fmi2FmuState) -> Fmi2Status {
    // SAFETY: pointer contracts as documented.
    unsafe {
        with::<M>(c, "SetFMUstate", |comp| {
            let s = state_mut("SetFMUstate", state, STATE_MAGIC)?;
            comp.inst.restore("SetFMUstate", &s.bytes)?;
            Ok(FMI2_OK)
        })
    }
}

/// `fmi2FreeFMUstate`.
///
/// # Safety
/// `state` must be NULL, or point to NULL or an FMU state of this FMU.
pub unsafe fn free_fmu_state<M: Model>(c: Fmi2Component, state: *mut Fmi2FmuState) -> Fmi2Status {
    // SAFETY: pointer contracts as documented.
    unsafe {
        with::<M>(c, "FreeFMUstate", |_| {
            free_state("FreeFMUstate", state, STATE_MAGIC)?;
            Ok(FMI2_OK)
        })
    }
}

/// `fmi2SerializedFMUstateSize`.
///
/// # Safety
/// `state` an FMU state of this FMU; `size` writable.
pub unsafe fn serialized_fmu_state_size<M: Model>(
    c: Fmi2Component,
    state: Fmi2FmuState,
    size: *mut usize,
) -> Fmi2Status {
    // SAFETY: pointer contracts as documented.
    unsafe {
        with::<M>(c, "SerializedFMUstateSize", |_| {
            state_size("SerializedFMUstateSize", state, STATE_MAGIC, size)?;
            Ok(FMI2_OK)
        })
    }
}

/// `fmi2SerializeFMUstate`.
///
/// # Safety
/// `bytes` writable for `size` bytes.
pub unsafe fn serialize_fmu_state<M: Model>(
    c: Fmi2Component,
    state: Fmi2FmuState,
    bytes: *mut c_char,
    size: usize,
) -> Fmi2Status {
    // SAFETY: pointer contracts as documented.
    unsafe {
        with::<M>(c, "SerializeFMUstate", |_| {
            copy_state_out(
                "SerializeFMUstate",
                state,
                STATE_MAGIC,
                bytes as *mut u8,
                size,
            )?;
            Ok(FMI2_OK)
        })
    }
}

/// `fmi2DeSerializeFMUstate`.
///
/// # Safety
/// `bytes` readable for `size` bytes; `state` as for [`get_fmu_state`].
pub unsafe fn deserialize_fmu_state<M: Model>(
    c: Fmi2Component,
    bytes: *const c_char,
    size: usize,
    state: *mut Fmi2FmuState,
) -> Fmi2Status {
    // SAFETY: pointer contracts as documented.
    unsafe {
        with::<M>(c, "DeSerializeFMUstate", |comp| {
            let func = "DeSerializeFMUstate";
            let data = slice(func, "serializedState", bytes as *const u8, size)?;
            comp.inst
                .check_snapshot(data)
                .map_err(|e| ShellError::Invalid {
                    func,
                    what: e.to_string(),
                })?;
            put_state(func, state, STATE_MAGIC, data.to_vec())?;
            Ok(FMI2_OK)
        })
    }
}

/// `fmi2GetDirectionalDerivative`: not provided (`providesDirectionalDerivative` is false).
///
/// # Safety
/// `c` as for [`with`].
pub unsafe fn unsupported<M: Model>(c: Fmi2Component, func: &'static str) -> Fmi2Status {
    // SAFETY: `c` per contract.
    unsafe { with::<M>(c, func, |_| Err(ShellError::Unsupported { func })) }
}

/// `fmi2GetStatus`: doStep is synchronous, so there is no pending status to report.
///
/// # Safety
/// `c` as for [`with`]; `value` writable.
pub unsafe fn get_status<M: Model>(
    c: Fmi2Component,
    _kind: c_int,
    value: *mut Fmi2Status,
) -> Fmi2Status {
    // SAFETY: pointer contracts as documented.
    unsafe {
        with::<M>(c, "GetStatus", |_| {
            if value.is_null() {
                return Err(ShellError::Null {
                    func: "GetStatus",
                    arg: "value",
                });
            }
            *value = FMI2_OK;
            Ok(FMI2_DISCARD)
        })
    }
}

/// `fmi2GetRealStatus`: `fmi2LastSuccessfulTime` (kind 2) gives the FMU's time.
///
/// # Safety
/// `c` as for [`with`]; `value` writable.
pub unsafe fn get_real_status<M: Model>(
    c: Fmi2Component,
    kind: c_int,
    value: *mut f64,
) -> Fmi2Status {
    // SAFETY: pointer contracts as documented.
    unsafe {
        with::<M>(c, "GetRealStatus", |comp| {
            if value.is_null() {
                return Err(ShellError::Null {
                    func: "GetRealStatus",
                    arg: "value",
                });
            }
            if kind == 2 {
                *value = comp.inst.time_s;
                Ok(FMI2_OK)
            } else {
                Ok(FMI2_DISCARD)
            }
        })
    }
}

/// `fmi2GetIntegerStatus`: no integer status is defined for co-simulation.
///
/// # Safety
/// `c` as for [`with`].
pub unsafe fn get_integer_status<M: Model>(
    c: Fmi2Component,
    _kind: c_int,
    _value: *mut c_int,
) -> Fmi2Status {
    // SAFETY: `c` per contract.
    unsafe { with::<M>(c, "GetIntegerStatus", |_| Ok(FMI2_DISCARD)) }
}

/// `fmi2GetBooleanStatus`: `fmi2Terminated` (kind 3) is always false (the FMU never ends a run).
///
/// # Safety
/// `c` as for [`with`]; `value` writable.
pub unsafe fn get_boolean_status<M: Model>(
    c: Fmi2Component,
    kind: c_int,
    value: *mut Fmi2Boolean,
) -> Fmi2Status {
    // SAFETY: pointer contracts as documented.
    unsafe {
        with::<M>(c, "GetBooleanStatus", |_| {
            if value.is_null() {
                return Err(ShellError::Null {
                    func: "GetBooleanStatus",
                    arg: "value",
                });
            }
            if kind == 3 {
                *value = 0;
                Ok(FMI2_OK)
            } else {
                Ok(FMI2_DISCARD)
            }
        })
    }
}

/// `fmi2GetStringStatus`: `fmi2PendingStatus` never applies.
///
/// # Safety
/// `c` as for [`with`].
pub unsafe fn get_string_status<M: Model>(
    c: Fmi2Component,
    _kind: c_int,
    _value: *mut *const c_char,
) -> Fmi2Status {
    // SAFETY: `c` per contract.
    unsafe { with::<M>(c, "GetStringStatus", |_| Ok(FMI2_DISCARD)) }
}

/// The 34 FMI 2.0 common + co-simulation symbol names, as loaders bind them.
pub const SYMBOLS: [&str; 34] = [
    "fmi2GetTypesPlatform",
    "fmi2GetVersion",
    "fmi2SetDebugLogging",
    "fmi2Instantiate",
    "fmi2FreeInstance",
    "fmi2SetupExperiment",
    "fmi2EnterInitializationMode",
    "fmi2ExitInitializationMode",
    "fmi2Terminate",
    "fmi2Reset",
    "fmi2GetReal",
    "fmi2GetInteger",
    "fmi2GetBoolean",
    "fmi2GetString",
    "fmi2SetReal",
    "fmi2SetInteger",
    "fmi2SetBoolean",
    "fmi2SetString",
    "fmi2GetFMUstate",
    "fmi2SetFMUstate",
    "fmi2FreeFMUstate",
    "fmi2SerializedFMUstateSize",
    "fmi2SerializeFMUstate",
    "fmi2DeSerializeFMUstate",
    "fmi2GetDirectionalDerivative",
    "fmi2SetRealInputDerivatives",
    "fmi2GetRealOutputDerivatives",
    "fmi2DoStep",
    "fmi2CancelStep",
    "fmi2GetStatus",
    "fmi2GetRealStatus",
    "fmi2GetIntegerStatus",
    "fmi2GetBooleanStatus",
    "fmi2GetStringStatus",
];

/// Exports the 34 FMI 2.0 CS symbols for model type `$model` (use once, in a cdylib).
#[macro_export]
macro_rules! export_fmi2 {
    ($model:ty) => {
        mod __agrinav_fmi2_exports {
            #![allow(non_snake_case, clippy::missing_safety_doc)]
            use super::*;
            use std::ffi::{c_char, c_int, c_void};
            use $crate::fmu::fmi2 as s;
            type M = $model;
            type C = s::Fmi2Component;
            type Vr = s::Fmi2Vr;

            #[unsafe(no_mangle)]
            pub extern "C" fn fmi2GetTypesPlatform() -> *const c_char {
                s::get_types_platform()
            }
            #[unsafe(no_mangle)]
            pub extern "C" fn fmi2GetVersion() -> *const c_char {
                s::get_version()
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2SetDebugLogging(
                c: C,
                on: c_int,
                n: usize,
                cats: *const *const c_char,
            ) -> c_int {
                // SAFETY: forwarded under the FMI caller's contract.
                unsafe { s::set_debug_logging::<M>(c, on, n, cats) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2Instantiate(
                name: *const c_char,
                ty: c_int,
                guid: *const c_char,
                res: *const c_char,
                cb: *const s::Fmi2CallbackFunctions,
                visible: c_int,
                log: c_int,
            ) -> C {
                // SAFETY: forwarded under the FMI caller's contract.
                unsafe { s::instantiate::<M>(name, ty, guid, res, cb, visible, log) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2FreeInstance(c: C) {
                // SAFETY: forwarded under the FMI caller's contract.
                unsafe { s::free_instance::<M>(c) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2SetupExperiment(
                c: C,
                td: c_int,
                tol: f64,
                t0: f64,
                sd: c_int,
                t1: f64,
            ) -> c_int {
                // SAFETY: forwarded under the FMI caller's contract.
                unsafe { s::setup_experiment::<M>(c, td, tol, t0, sd, t1) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2EnterInitializationMode(c: C) -> c_int {
                // SAFETY: forwarded under the FMI caller's contract.
                unsafe { s::enter_initialization_mode::<M>(c) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2ExitInitializationMode(c: C) -> c_int {
                // SAFETY: forwarded under the FMI caller's contract.
                unsafe { s::exit_initialization_mode::<M>(c) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2Terminate(c: C) -> c_int {
                // SAFETY: forwarded under the FMI caller's contract.
                unsafe { s::terminate::<M>(c) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2Reset(c: C) -> c_int {
                // SAFETY: forwarded under the FMI caller's contract.
                unsafe { s::reset::<M>(c) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2GetReal(
                c: C,
                vr: *const Vr,
                n: usize,
                v: *mut f64,
            ) -> c_int {
                // SAFETY: forwarded under the FMI caller's contract.
                unsafe { s::get_real::<M>(c, vr, n, v) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2GetInteger(
                c: C,
                vr: *const Vr,
                n: usize,
                v: *mut c_int,
            ) -> c_int {
                // SAFETY: forwarded under the FMI caller's contract.
                unsafe { s::get_integer::<M>(c, vr, n, v) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2GetBoolean(
                c: C,
                vr: *const Vr,
                n: usize,
                v: *mut c_int,
            ) -> c_int {
                // SAFETY: forwarded under the FMI caller's contract.
                unsafe { s::get_boolean::<M>(c, vr, n, v) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2GetString(
                c: C,
                vr: *const Vr,
                n: usize,
                v: *mut *const c_char,
            ) -> c_int {
                // SAFETY: forwarded under the FMI caller's contract.
                unsafe { s::get_string::<M>(c, vr, n, v) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2SetReal(
                c: C,
                vr: *const Vr,
                n: usize,
                v: *const f64,
            ) -> c_int {
                // SAFETY: forwarded under the FMI caller's contract.
                unsafe { s::set_real::<M>(c, vr, n, v) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2SetInteger(
                c: C,
                vr: *const Vr,
                n: usize,
                v: *const c_int,
            ) -> c_int {
                // SAFETY: forwarded under the FMI caller's contract.
                unsafe { s::set_integer::<M>(c, vr, n, v) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2SetBoolean(
                c: C,
                vr: *const Vr,
                n: usize,
                v: *const c_int,
            ) -> c_int {
                // SAFETY: forwarded under the FMI caller's contract.
                unsafe { s::set_boolean::<M>(c, vr, n, v) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2SetString(
                c: C,
                vr: *const Vr,
                n: usize,
                v: *const *const c_char,
            ) -> c_int {
                // SAFETY: forwarded under the FMI caller's contract.
                unsafe { s::set_string::<M>(c, vr, n, v) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2GetFMUstate(c: C, st: *mut *mut c_void) -> c_int {
                // SAFETY: forwarded under the FMI caller's contract.
                unsafe { s::get_fmu_state::<M>(c, st) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2SetFMUstate(c: C, st: *mut c_void) -> c_int {
                // SAFETY: forwarded under the FMI caller's contract.
                unsafe { s::set_fmu_state::<M>(c, st) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2FreeFMUstate(c: C, st: *mut *mut c_void) -> c_int {
                // SAFETY: forwarded under the FMI caller's contract.
                unsafe { s::free_fmu_state::<M>(c, st) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2SerializedFMUstateSize(
                c: C,
                st: *mut c_void,
                size: *mut usize,
            ) -> c_int {
                // SAFETY: forwarded under the FMI caller's contract.
                unsafe { s::serialized_fmu_state_size::<M>(c, st, size) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2SerializeFMUstate(
                c: C,
                st: *mut c_void,
                b: *mut c_char,
                size: usize,
            ) -> c_int {
                // SAFETY: forwarded under the FMI caller's contract.
                unsafe { s::serialize_fmu_state::<M>(c, st, b, size) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2DeSerializeFMUstate(
                c: C,
                b: *const c_char,
                size: usize,
                st: *mut *mut c_void,
            ) -> c_int {
                // SAFETY: forwarded under the FMI caller's contract.
                unsafe { s::deserialize_fmu_state::<M>(c, b, size, st) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2GetDirectionalDerivative(
                c: C,
                _u: *const Vr,
                _nu: usize,
                _k: *const Vr,
                _nk: usize,
                _dk: *const f64,
                _du: *mut f64,
            ) -> c_int {
                // SAFETY: forwarded under the FMI caller's contract.
                unsafe { s::unsupported::<M>(c, "GetDirectionalDerivative") }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2SetRealInputDerivatives(
                c: C,
                _vr: *const Vr,
                _n: usize,
                _o: *const c_int,
                _v: *const f64,
            ) -> c_int {
                // SAFETY: forwarded under the FMI caller's contract.
                unsafe { s::unsupported::<M>(c, "SetRealInputDerivatives") }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2GetRealOutputDerivatives(
                c: C,
                _vr: *const Vr,
                _n: usize,
                _o: *const c_int,
                _v: *mut f64,
            ) -> c_int {
                // SAFETY: forwarded under the FMI caller's contract.
                unsafe { s::unsupported::<M>(c, "GetRealOutputDerivatives") }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2DoStep(c: C, t: f64, h: f64, np: c_int) -> c_int {
                // SAFETY: forwarded under the FMI caller's contract.
                unsafe { s::do_step::<M>(c, t, h, np) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2CancelStep(c: C) -> c_int {
                // SAFETY: forwarded under the FMI caller's contract.
                unsafe { s::cancel_step::<M>(c) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2GetStatus(c: C, k: c_int, v: *mut c_int) -> c_int {
                // SAFETY: forwarded under the FMI caller's contract.
                unsafe { s::get_status::<M>(c, k, v) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2GetRealStatus(c: C, k: c_int, v: *mut f64) -> c_int {
                // SAFETY: forwarded under the FMI caller's contract.
                unsafe { s::get_real_status::<M>(c, k, v) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2GetIntegerStatus(c: C, k: c_int, v: *mut c_int) -> c_int {
                // SAFETY: forwarded under the FMI caller's contract.
                unsafe { s::get_integer_status::<M>(c, k, v) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2GetBooleanStatus(c: C, k: c_int, v: *mut c_int) -> c_int {
                // SAFETY: forwarded under the FMI caller's contract.
                unsafe { s::get_boolean_status::<M>(c, k, v) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2GetStringStatus(
                c: C,
                k: c_int,
                v: *mut *const c_char,
            ) -> c_int {
                // SAFETY: forwarded under the FMI caller's contract.
                unsafe { s::get_string_status::<M>(c, k, v) }
            }
        }
    };
}
