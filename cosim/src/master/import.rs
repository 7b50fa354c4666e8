//! Loads an FMU's shared library with libloading and drives one Co-Simulation instance through
//! the FMI 2.0 or 3.0 C API. Checks the platform folder and that every API symbol is exported
//! (what third-party masters require too); preloads libpython with `RTLD_GLOBAL` for FMUs that
//! declare `needsExecutionTool` (pythonfmu: its binary leaves the `Py*` symbols undefined).

use super::MasterError;
use super::archive::{Unpacked, unpack};
use super::description::{ModelDescription, VarType, Variable, Version, parse};
use crate::fmu::fmi2::{self as f2, Fmi2CallbackFunctions};
use crate::fmu::fmi3 as f3;
use libloading::os::unix::{Library, RTLD_GLOBAL, RTLD_LOCAL, RTLD_NOW, Symbol};
use std::ffi::{CStr, CString, c_char, c_int, c_void};
use std::path::Path;
use std::sync::{Arc, Mutex, OnceLock};

/// A value exchanged with an FMU variable.
#[derive(Debug, Clone, PartialEq)]
pub enum Value {
    /// Real / Float64 elements.
    Real(Vec<f64>),
    /// Integer / Int32 elements.
    Integer(Vec<i32>),
    /// Boolean elements.
    Boolean(Vec<bool>),
    /// A string.
    String(String),
    /// Bytes (FMI 3 Binary).
    Binary(Vec<u8>),
}

/// Messages an FMU sent through its logger callback.
pub type LogSink = Arc<Mutex<Vec<String>>>;

struct Env {
    name: String,
    sink: LogSink,
}

fn push_log(env: *mut c_void, status: c_int, msg: *const c_char) {
    if env.is_null() || msg.is_null() {
        return;
    }
    // SAFETY: `env` is the `Env` we passed at instantiation (kept alive by the slave).
    let env = unsafe { &*(env as *const Env) };
    // SAFETY: FMUs pass NUL-terminated messages.
    let text = unsafe { CStr::from_ptr(msg) }.to_string_lossy();
    if let Ok(mut s) = env.sink.lock() {
        s.push(format!("[{}] status {status}: {text}", env.name));
    }
}

unsafe extern "C" fn logger2(
    env: *mut c_void,
    _name: *const c_char,
    status: c_int,
    _category: *const c_char,
    msg: *const c_char,
) {
    push_log(env, status, msg);
}

unsafe extern "C" fn logger3(
    env: *mut c_void,
    status: c_int,
    _category: *const c_char,
    msg: *const c_char,
) {
    push_log(env, status, msg);
}

/// Finds and loads libpython once per process with `RTLD_GLOBAL`.
///
/// Order: `$AGRINAV_LIBPYTHON`; the library of `$AGRINAV_PYTHON` (default `python3`) as its
/// `sysconfig` reports it; then `libpython3.X.so.1.0` on the loader's search path.
fn preload_libpython() -> Result<(), MasterError> {
    static LOADED: OnceLock<Result<(), String>> = OnceLock::new();
    let r = LOADED.get_or_init(|| {
        let mut candidates: Vec<String> = Vec::new();
        if let Ok(p) = std::env::var("AGRINAV_LIBPYTHON") {
            candidates.push(p);
        }
        let py = std::env::var("AGRINAV_PYTHON").unwrap_or_else(|_| "python3".into());
        if let Ok(out) = std::process::Command::new(&py)
            .args([
                "-c",
                "import sysconfig as s, os; print(os.path.join(s.get_config_var('LIBDIR') or '', s.get_config_var('INSTSONAME') or s.get_config_var('LDLIBRARY') or ''))",
            ])
            .output()
            && out.status.success()
        {
            candidates.push(String::from_utf8_lossy(&out.stdout).trim().to_string());
        }
        for minor in (8..=14).rev() {
            candidates.push(format!("libpython3.{minor}.so.1.0"));
        }
        let mut tried = Vec::new();
        for c in candidates {
            // SAFETY: loading libpython runs no initialiser with preconditions we must uphold.
            match unsafe { Library::open(Some(&c), RTLD_NOW | RTLD_GLOBAL) } {
                Ok(lib) => {
                    // Keep libpython loaded for the life of the process.
                    std::mem::forget(lib);
                    return Ok(());
                }
                Err(e) => tried.push(format!("{c}: {e}")),
            }
        }
        Err(tried.join("; "))
    });
    r.clone().map_err(|tried| MasterError::Load {
        path: "libpython".into(),
        reason: format!("FMU needs an execution tool (Python); none loaded: {tried}"),
    })
}

/// A loaded, instantiated FMU.
pub struct Slave {
    /// Instance name.
    pub name: String,
    /// Its model description.
    pub md: ModelDescription,
    /// Log messages it sent.
    pub log: LogSink,
    api: Api,
    inst: *mut c_void,
    _env: Box<Env>,
    _callbacks: Box<Fmi2CallbackFunctions>,
    strings: Vec<CString>,
    lib: Option<Library>,
    _unpacked: Unpacked,
}

/// Typed entry points (only those the master calls; all 34/75 are checked to exist).
enum Api {
    V2 {
        free: unsafe extern "C" fn(*mut c_void),
        setup: unsafe extern "C" fn(*mut c_void, c_int, f64, f64, c_int, f64) -> c_int,
        enter_init: unsafe extern "C" fn(*mut c_void) -> c_int,
        exit_init: unsafe extern "C" fn(*mut c_void) -> c_int,
        terminate: unsafe extern "C" fn(*mut c_void) -> c_int,
        do_step: unsafe extern "C" fn(*mut c_void, f64, f64, c_int) -> c_int,
        get_real: unsafe extern "C" fn(*mut c_void, *const u32, usize, *mut f64) -> c_int,
        set_real: unsafe extern "C" fn(*mut c_void, *const u32, usize, *const f64) -> c_int,
        get_int: unsafe extern "C" fn(*mut c_void, *const u32, usize, *mut c_int) -> c_int,
        set_int: unsafe extern "C" fn(*mut c_void, *const u32, usize, *const c_int) -> c_int,
        get_bool: unsafe extern "C" fn(*mut c_void, *const u32, usize, *mut c_int) -> c_int,
        set_bool: unsafe extern "C" fn(*mut c_void, *const u32, usize, *const c_int) -> c_int,
        get_str: unsafe extern "C" fn(*mut c_void, *const u32, usize, *mut *const c_char) -> c_int,
        set_str:
            unsafe extern "C" fn(*mut c_void, *const u32, usize, *const *const c_char) -> c_int,
    },
    V3 {
        free: unsafe extern "C" fn(*mut c_void),
        enter_init: unsafe extern "C" fn(*mut c_void, bool, f64, f64, bool, f64) -> c_int,
        exit_init: unsafe extern "C" fn(*mut c_void) -> c_int,
        terminate: unsafe extern "C" fn(*mut c_void) -> c_int,
        do_step: unsafe extern "C" fn(
            *mut c_void,
            f64,
            f64,
            bool,
            *mut bool,
            *mut bool,
            *mut bool,
            *mut f64,
        ) -> c_int,
        get_f64: unsafe extern "C" fn(*mut c_void, *const u32, usize, *mut f64, usize) -> c_int,
        set_f64: unsafe extern "C" fn(*mut c_void, *const u32, usize, *const f64, usize) -> c_int,
        get_i32: unsafe extern "C" fn(*mut c_void, *const u32, usize, *mut i32, usize) -> c_int,
        set_i32: unsafe extern "C" fn(*mut c_void, *const u32, usize, *const i32, usize) -> c_int,
        get_bool: unsafe extern "C" fn(*mut c_void, *const u32, usize, *mut u8, usize) -> c_int,
        set_bool: unsafe extern "C" fn(*mut c_void, *const u32, usize, *const u8, usize) -> c_int,
        get_str: unsafe extern "C" fn(
            *mut c_void,
            *const u32,
            usize,
            *mut *const c_char,
            usize,
        ) -> c_int,
        set_str: unsafe extern "C" fn(
            *mut c_void,
            *const u32,
            usize,
            *const *const c_char,
            usize,
        ) -> c_int,
        get_bin: unsafe extern "C" fn(
            *mut c_void,
            *const u32,
            usize,
            *mut usize,
            *mut *const u8,
            usize,
        ) -> c_int,
        set_bin: unsafe extern "C" fn(
            *mut c_void,
            *const u32,
            usize,
            *const usize,
            *const *const u8,
            usize,
        ) -> c_int,
    },
}

/// Binds `name` as a function pointer of type `T`.
///
/// # Safety
/// `T` must be the C signature of `name` in the FMI header.
unsafe fn bind<T: Copy>(lib: &Library, name: &str) -> Result<T, MasterError> {
    // SAFETY: per the contract `T` matches the symbol's real type.
    let sym: Symbol<T> = unsafe { lib.get(name.as_bytes()) }.map_err(|e| MasterError::Load {
        path: name.into(),
        reason: e.to_string(),
    })?;
    Ok(*sym)
}

impl Slave {
    /// Unpacks, checks and loads `fmu`, and instantiates it as `name`.
    pub fn load(fmu: &Path, name: &str) -> Result<Slave, MasterError> {
        let unpacked = unpack(fmu)?;
        let md_path = unpacked.dir.join("modelDescription.xml");
        let text = std::fs::read_to_string(&md_path).map_err(|source| MasterError::Io {
            path: md_path.display().to_string(),
            source,
        })?;
        let md = parse(&text)?;
        let platform = match md.version {
            Version::V2 => "linux64",
            Version::V3 => "x86_64-linux",
        };
        let so = unpacked
            .dir
            .join("binaries")
            .join(platform)
            .join(format!("{}.so", md.model_identifier));
        if !so.is_file() {
            return Err(MasterError::Platform(format!(
                "{}: no binaries/{platform}/{}.so",
                fmu.display(),
                md.model_identifier
            )));
        }
        if md.needs_execution_tool {
            preload_libpython()?;
        }
        // SAFETY: loading the FMU's library runs its initialisers; FMUs are trusted code by
        // the nature of co-simulation (the user chose to run them).
        let lib = unsafe { Library::open(Some(&so), RTLD_NOW | RTLD_LOCAL) }.map_err(|e| {
            MasterError::Load {
                path: so.display().to_string(),
                reason: e.to_string(),
            }
        })?;
        let required: &[&str] = match md.version {
            Version::V2 => &f2::SYMBOLS,
            Version::V3 => &f3::SYMBOLS,
        };
        let missing: Vec<&str> = required
            .iter()
            .copied()
            // SAFETY: only probing for presence; the pointer is not called.
            .filter(|s| unsafe { lib.get::<*const c_void>(s.as_bytes()) }.is_err())
            .collect();
        if !missing.is_empty() {
            return Err(MasterError::Symbols {
                path: so.display().to_string(),
                missing: missing.join(", "),
            });
        }
        let log: LogSink = Arc::new(Mutex::new(Vec::new()));
        let env = Box::new(Env {
            name: name.to_string(),
            sink: log.clone(),
        });
        let env_ptr = &*env as *const Env as *mut c_void;
        let name_c = CString::new(name)
            .map_err(|_| MasterError::System(format!("instance name `{name}` has a NUL")))?;
        let token_c = CString::new(md.token.clone())
            .map_err(|_| MasterError::Description("token has a NUL".into()))?;
        let resources = unpacked.dir.join("resources");
        // SAFETY: x86-64 SysV: our non-variadic logger may be called through the header's
        // variadic pointer type; we only read the fixed arguments.
        let logger: f2::Fmi2Logger = unsafe {
            std::mem::transmute::<
                unsafe extern "C" fn(
                    *mut c_void,
                    *const c_char,
                    c_int,
                    *const c_char,
                    *const c_char,
                ),
                f2::Fmi2Logger,
            >(logger2)
        };
        let callbacks = Box::new(Fmi2CallbackFunctions {
            logger: Some(logger),
            allocate_memory: Some(calloc_cb),
            free_memory: Some(free_cb),
            step_finished: None,
            component_environment: env_ptr,
        });
        // SAFETY (whole block): each `bind` uses the header's signature for that symbol; the
        // instantiate calls pass valid NUL-terminated strings and live callback/env pointers.
        let (api, inst) = unsafe {
            match md.version {
                Version::V2 => {
                    type Inst2 = unsafe extern "C" fn(
                        *const c_char,
                        c_int,
                        *const c_char,
                        *const c_char,
                        *const Fmi2CallbackFunctions,
                        c_int,
                        c_int,
                    ) -> *mut c_void;
                    let instantiate: Inst2 = bind(&lib, "fmi2Instantiate")?;
                    let uri =
                        CString::new(format!("file://{}", resources.display())).unwrap_or_default();
                    let inst = instantiate(
                        name_c.as_ptr(),
                        f2::FMI2_COSIMULATION,
                        token_c.as_ptr(),
                        uri.as_ptr(),
                        &*callbacks,
                        0,
                        0,
                    );
                    let api = Api::V2 {
                        free: bind(&lib, "fmi2FreeInstance")?,
                        setup: bind(&lib, "fmi2SetupExperiment")?,
                        enter_init: bind(&lib, "fmi2EnterInitializationMode")?,
                        exit_init: bind(&lib, "fmi2ExitInitializationMode")?,
                        terminate: bind(&lib, "fmi2Terminate")?,
                        do_step: bind(&lib, "fmi2DoStep")?,
                        get_real: bind(&lib, "fmi2GetReal")?,
                        set_real: bind(&lib, "fmi2SetReal")?,
                        get_int: bind(&lib, "fmi2GetInteger")?,
                        set_int: bind(&lib, "fmi2SetInteger")?,
                        get_bool: bind(&lib, "fmi2GetBoolean")?,
                        set_bool: bind(&lib, "fmi2SetBoolean")?,
                        get_str: bind(&lib, "fmi2GetString")?,
                        set_str: bind(&lib, "fmi2SetString")?,
                    };
                    (api, inst)
                }
                Version::V3 => {
                    type Inst3 = unsafe extern "C" fn(
                        *const c_char,
                        *const c_char,
                        *const c_char,
                        bool,
                        bool,
                        bool,
                        bool,
                        *const u32,
                        usize,
                        *mut c_void,
                        Option<f3::Fmi3LogMessage>,
                        *mut c_void,
                    ) -> *mut c_void;
                    let instantiate: Inst3 = bind(&lib, "fmi3InstantiateCoSimulation")?;
                    let path =
                        CString::new(format!("{}/", resources.display())).unwrap_or_default();
                    let inst = instantiate(
                        name_c.as_ptr(),
                        token_c.as_ptr(),
                        path.as_ptr(),
                        false,
                        false,
                        false,
                        false,
                        std::ptr::null(),
                        0,
                        env_ptr,
                        Some(logger3),
                        std::ptr::null_mut(),
                    );
                    let api = Api::V3 {
                        free: bind(&lib, "fmi3FreeInstance")?,
                        enter_init: bind(&lib, "fmi3EnterInitializationMode")?,
                        exit_init: bind(&lib, "fmi3ExitInitializationMode")?,
                        terminate: bind(&lib, "fmi3Terminate")?,
                        do_step: bind(&lib, "fmi3DoStep")?,
                        get_f64: bind(&lib, "fmi3GetFloat64")?,
                        set_f64: bind(&lib, "fmi3SetFloat64")?,
                        get_i32: bind(&lib, "fmi3GetInt32")?,
                        set_i32: bind(&lib, "fmi3SetInt32")?,
                        get_bool: bind(&lib, "fmi3GetBoolean")?,
                        set_bool: bind(&lib, "fmi3SetBoolean")?,
                        get_str: bind(&lib, "fmi3GetString")?,
                        set_str: bind(&lib, "fmi3SetString")?,
                        get_bin: bind(&lib, "fmi3GetBinary")?,
                        set_bin: bind(&lib, "fmi3SetBinary")?,
                    };
                    (api, inst)
                }
            }
        };
        if inst.is_null() {
            let msgs = log.lock().map(|l| l.join("\n")).unwrap_or_default();
            return Err(MasterError::Instantiate {
                name: name.to_string(),
                log: msgs,
            });
        }
        Ok(Slave {
            name: name.to_string(),
            md: md.clone(),
            log,
            api,
            inst,
            _env: env,
            _callbacks: callbacks,
            strings: Vec::new(),
            // pythonfmu libraries embed Python state that does not survive dlclose.
            lib: Some(lib),
            _unpacked: unpacked,
        })
        .map(|mut s| {
            if md.needs_execution_tool {
                std::mem::forget(s.lib.take());
            }
            s
        })
    }

    fn check(&self, func: &str, status: c_int) -> Result<(), MasterError> {
        // OK and Warning continue; Discard, Error, Fatal stop the run.
        if status <= 1 {
            return Ok(());
        }
        let log = self
            .log
            .lock()
            .map(|l| {
                l.iter()
                    .rev()
                    .take(5)
                    .rev()
                    .cloned()
                    .collect::<Vec<_>>()
                    .join("\n")
            })
            .unwrap_or_default();
        Err(MasterError::Call {
            fmu: self.name.clone(),
            func: func.to_string(),
            status,
            log,
        })
    }

    /// Looks up a variable by name.
    pub fn variable(&self, name: &str) -> Result<Variable, MasterError> {
        self.md.variable(name).cloned().ok_or_else(|| {
            MasterError::System(format!("FMU `{}` has no variable `{name}`", self.name))
        })
    }

    /// Setup and initialisation mode (FMI 2: SetupExperiment + EnterInitializationMode).
    pub fn enter_initialization(&mut self, start_s: f64, stop_s: f64) -> Result<(), MasterError> {
        // SAFETY: `inst` is live; the functions were bound with the header's signatures.
        match &self.api {
            Api::V2 {
                setup, enter_init, ..
            } => {
                let st = unsafe { setup(self.inst, 0, 0.0, start_s, 1, stop_s) };
                self.check("fmi2SetupExperiment", st)?;
                // SAFETY: as above.
                let st = unsafe { enter_init(self.inst) };
                self.check("fmi2EnterInitializationMode", st)
            }
            Api::V3 { enter_init, .. } => {
                // SAFETY: as above.
                let st = unsafe { enter_init(self.inst, false, 0.0, start_s, true, stop_s) };
                self.check("fmi3EnterInitializationMode", st)
            }
        }
    }

    /// Leaves initialisation mode.
    pub fn exit_initialization(&mut self) -> Result<(), MasterError> {
        let (f, name) = match &self.api {
            Api::V2 { exit_init, .. } => (*exit_init, "fmi2ExitInitializationMode"),
            Api::V3 { exit_init, .. } => (*exit_init, "fmi3ExitInitializationMode"),
        };
        // SAFETY: `inst` is live; bound with the header's signature.
        let st = unsafe { f(self.inst) };
        self.check(name, st)
    }

    /// One communication step.
    pub fn do_step(&mut self, t_s: f64, h_s: f64) -> Result<(), MasterError> {
        match &self.api {
            Api::V2 { do_step, .. } => {
                // SAFETY: `inst` is live; bound with the header's signature.
                let st = unsafe { do_step(self.inst, t_s, h_s, 1) };
                self.check("fmi2DoStep", st)
            }
            Api::V3 { do_step, .. } => {
                let (mut ev, mut term, mut early, mut last) = (false, false, false, 0.0);
                // SAFETY: as above; the out-pointers are live locals.
                let st = unsafe {
                    do_step(
                        self.inst, t_s, h_s, true, &mut ev, &mut term, &mut early, &mut last,
                    )
                };
                self.check("fmi3DoStep", st)?;
                if term {
                    return Err(MasterError::Call {
                        fmu: self.name.clone(),
                        func: "fmi3DoStep".into(),
                        status: st,
                        log: "the FMU asked to terminate the simulation".into(),
                    });
                }
                Ok(())
            }
        }
    }

    /// Terminates the instance.
    pub fn terminate(&mut self) -> Result<(), MasterError> {
        let (f, name) = match &self.api {
            Api::V2 { terminate, .. } => (*terminate, "fmi2Terminate"),
            Api::V3 { terminate, .. } => (*terminate, "fmi3Terminate"),
        };
        // SAFETY: `inst` is live; bound with the header's signature.
        let st = unsafe { f(self.inst) };
        self.check(name, st)
    }

    /// Reads a variable.
    pub fn get(&mut self, var: &Variable) -> Result<Value, MasterError> {
        let vr = [var.vr];
        let n = var.len;
        // SAFETY (whole match): `inst` is live, functions bound with the header's signatures,
        // and every buffer passed holds exactly the `n` elements the VR needs.
        unsafe {
            match (&self.api, var.ty) {
                (Api::V2 { get_real, .. }, VarType::Real) => {
                    let mut v = vec![0.0; 1];
                    self.check(
                        "fmi2GetReal",
                        get_real(self.inst, vr.as_ptr(), 1, v.as_mut_ptr()),
                    )?;
                    Ok(Value::Real(v))
                }
                (Api::V2 { get_int, .. }, VarType::Integer) => {
                    let mut v = vec![0; 1];
                    self.check(
                        "fmi2GetInteger",
                        get_int(self.inst, vr.as_ptr(), 1, v.as_mut_ptr()),
                    )?;
                    Ok(Value::Integer(v))
                }
                (Api::V2 { get_bool, .. }, VarType::Boolean) => {
                    let mut v = [0 as c_int; 1];
                    self.check(
                        "fmi2GetBoolean",
                        get_bool(self.inst, vr.as_ptr(), 1, v.as_mut_ptr()),
                    )?;
                    Ok(Value::Boolean(vec![v[0] != 0]))
                }
                (Api::V2 { get_str, .. }, VarType::String) => {
                    let mut p = [std::ptr::null::<c_char>(); 1];
                    self.check(
                        "fmi2GetString",
                        get_str(self.inst, vr.as_ptr(), 1, p.as_mut_ptr()),
                    )?;
                    Ok(Value::String(cstr(p[0])))
                }
                (Api::V3 { get_f64, .. }, VarType::Real) => {
                    let mut v = vec![0.0; n];
                    self.check(
                        "fmi3GetFloat64",
                        get_f64(self.inst, vr.as_ptr(), 1, v.as_mut_ptr(), n),
                    )?;
                    Ok(Value::Real(v))
                }
                (Api::V3 { get_i32, .. }, VarType::Integer) => {
                    let mut v = vec![0; n];
                    self.check(
                        "fmi3GetInt32",
                        get_i32(self.inst, vr.as_ptr(), 1, v.as_mut_ptr(), n),
                    )?;
                    Ok(Value::Integer(v))
                }
                (Api::V3 { get_bool, .. }, VarType::Boolean) => {
                    let mut v = vec![0u8; n];
                    self.check(
                        "fmi3GetBoolean",
                        get_bool(self.inst, vr.as_ptr(), 1, v.as_mut_ptr(), n),
                    )?;
                    Ok(Value::Boolean(v.into_iter().map(|b| b != 0).collect()))
                }
                (Api::V3 { get_str, .. }, VarType::String) => {
                    let mut p = [std::ptr::null::<c_char>(); 1];
                    self.check(
                        "fmi3GetString",
                        get_str(self.inst, vr.as_ptr(), 1, p.as_mut_ptr(), 1),
                    )?;
                    Ok(Value::String(cstr(p[0])))
                }
                (Api::V3 { get_bin, .. }, VarType::Binary) => {
                    let mut sz = [0usize; 1];
                    let mut p = [std::ptr::null::<u8>(); 1];
                    self.check(
                        "fmi3GetBinary",
                        get_bin(
                            self.inst,
                            vr.as_ptr(),
                            1,
                            sz.as_mut_ptr(),
                            p.as_mut_ptr(),
                            1,
                        ),
                    )?;
                    let bytes = if p[0].is_null() || sz[0] == 0 {
                        Vec::new()
                    } else {
                        std::slice::from_raw_parts(p[0], sz[0]).to_vec()
                    };
                    Ok(Value::Binary(bytes))
                }
                (_, ty) => Err(MasterError::System(format!(
                    "`{}.{}`: type {ty:?} is not exchanged through FMI {:?}",
                    self.name, var.name, self.md.version
                ))),
            }
        }
    }

    /// Writes a variable; the value must have the variable's type and element count.
    pub fn set(&mut self, var: &Variable, value: &Value) -> Result<(), MasterError> {
        let vr = [var.vr];
        let count = match value {
            Value::Real(v) => v.len(),
            Value::Integer(v) => v.len(),
            Value::Boolean(v) => v.len(),
            Value::String(_) | Value::Binary(_) => 1,
        };
        if count != var.len {
            return Err(MasterError::System(format!(
                "`{}.{}` has {} element(s), value has {count}",
                self.name, var.name, var.len
            )));
        }
        // SAFETY (whole match): `inst` is live, functions bound with the header's signatures,
        // and every buffer holds exactly the elements the VR needs.
        unsafe {
            match (&self.api, value) {
                (Api::V2 { set_real, .. }, Value::Real(v)) if var.ty == VarType::Real => self
                    .check(
                        "fmi2SetReal",
                        set_real(self.inst, vr.as_ptr(), 1, v.as_ptr()),
                    ),
                (Api::V2 { set_int, .. }, Value::Integer(v)) if var.ty == VarType::Integer => self
                    .check(
                        "fmi2SetInteger",
                        set_int(self.inst, vr.as_ptr(), 1, v.as_ptr()),
                    ),
                (Api::V2 { set_bool, .. }, Value::Boolean(v)) if var.ty == VarType::Boolean => {
                    let b = [c_int::from(v[0])];
                    self.check(
                        "fmi2SetBoolean",
                        set_bool(self.inst, vr.as_ptr(), 1, b.as_ptr()),
                    )
                }
                (Api::V2 { set_str, .. }, Value::String(s)) if var.ty == VarType::String => {
                    self.strings = vec![
                        CString::new(s.as_str())
                            .map_err(|_| MasterError::System("string has a NUL".into()))?,
                    ];
                    let p = [self.strings[0].as_ptr()];
                    self.check(
                        "fmi2SetString",
                        set_str(self.inst, vr.as_ptr(), 1, p.as_ptr()),
                    )
                }
                (Api::V3 { set_f64, .. }, Value::Real(v)) if var.ty == VarType::Real => self.check(
                    "fmi3SetFloat64",
                    set_f64(self.inst, vr.as_ptr(), 1, v.as_ptr(), v.len()),
                ),
                (Api::V3 { set_i32, .. }, Value::Integer(v)) if var.ty == VarType::Integer => self
                    .check(
                        "fmi3SetInt32",
                        set_i32(self.inst, vr.as_ptr(), 1, v.as_ptr(), v.len()),
                    ),
                (Api::V3 { set_bool, .. }, Value::Boolean(v)) if var.ty == VarType::Boolean => {
                    let b: Vec<u8> = v.iter().map(|x| u8::from(*x)).collect();
                    self.check(
                        "fmi3SetBoolean",
                        set_bool(self.inst, vr.as_ptr(), 1, b.as_ptr(), b.len()),
                    )
                }
                (Api::V3 { set_str, .. }, Value::String(s)) if var.ty == VarType::String => {
                    self.strings = vec![
                        CString::new(s.as_str())
                            .map_err(|_| MasterError::System("string has a NUL".into()))?,
                    ];
                    let p = [self.strings[0].as_ptr()];
                    self.check(
                        "fmi3SetString",
                        set_str(self.inst, vr.as_ptr(), 1, p.as_ptr(), 1),
                    )
                }
                (Api::V3 { set_bin, .. }, Value::Binary(b)) if var.ty == VarType::Binary => {
                    let sz = [b.len()];
                    let p = [b.as_ptr()];
                    self.check(
                        "fmi3SetBinary",
                        set_bin(self.inst, vr.as_ptr(), 1, sz.as_ptr(), p.as_ptr(), 1),
                    )
                }
                _ => Err(MasterError::System(format!(
                    "`{}.{}` is {:?}; the value has another type",
                    self.name, var.name, var.ty
                ))),
            }
        }
    }
}

fn cstr(p: *const c_char) -> String {
    if p.is_null() {
        return String::new();
    }
    // SAFETY: FMUs return NUL-terminated strings valid until their next call.
    unsafe { CStr::from_ptr(p) }.to_string_lossy().into_owned()
}

unsafe extern "C" fn calloc_cb(n: usize, size: usize) -> *mut c_void {
    // SAFETY: libc's calloc is the allocator FMI 2's allocateMemory describes.
    unsafe { libc_calloc(n, size) }
}

unsafe extern "C" fn free_cb(p: *mut c_void) {
    // SAFETY: `p` came from `calloc_cb` (FMI 2 contract) or is NULL.
    unsafe { libc_free(p) }
}

unsafe extern "C" {
    #[link_name = "calloc"]
    fn libc_calloc(n: usize, size: usize) -> *mut c_void;
    #[link_name = "free"]
    fn libc_free(p: *mut c_void);
}

impl Drop for Slave {
    fn drop(&mut self) {
        let f = match &self.api {
            Api::V2 { free, .. } => *free,
            Api::V3 { free, .. } => *free,
        };
        // SAFETY: `inst` is live and freed exactly once, before the library is unloaded
        // (`lib` is dropped after this body runs).
        unsafe { f(self.inst) };
    }
}
