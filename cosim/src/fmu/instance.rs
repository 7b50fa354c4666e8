//! One FMU instance, version-neutral: the state machine, value-reference dispatch, step checks
//! and FMU-state snapshots shared by the FMI 2 and FMI 3 shells. Safe Rust only; the shells
//! translate C arguments into these calls and [`ShellError`]s into a status plus a log message.

use super::model::{Model, ModelError, layout_from_token};
use super::ports::{Causality, FmiVersion, PortList, PortType, Slot, Variability};
use super::values::{ByteReader, ByteWriter, StateError, Values};
use std::fmt;

/// Where an instance is in the FMI state machine.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Phase {
    /// After instantiate (and reset): parameters and inputs may be set.
    Instantiated,
    /// FMI 3 configuration mode (no structural parameters here; entered and left only).
    Configuration,
    /// Between enter- and exitInitializationMode.
    Initialization,
    /// Stepping.
    Step,
    /// After terminate: only get, reset and free.
    Terminated,
    /// A step failed; get, reset, set-FMU-state and free remain.
    Error,
}

impl Phase {
    fn as_str(self) -> &'static str {
        match self {
            Phase::Instantiated => "instantiated",
            Phase::Configuration => "configuration mode",
            Phase::Initialization => "initialization mode",
            Phase::Step => "step mode",
            Phase::Terminated => "terminated",
            Phase::Error => "error",
        }
    }
    fn code(self) -> u8 {
        match self {
            Phase::Instantiated => 0,
            Phase::Configuration => 1,
            Phase::Initialization => 2,
            Phase::Step => 3,
            Phase::Terminated => 4,
            Phase::Error => 5,
        }
    }
    fn from_code(c: u8) -> Option<Phase> {
        Some(match c {
            0 => Phase::Instantiated,
            1 => Phase::Configuration,
            2 => Phase::Initialization,
            3 => Phase::Step,
            4 => Phase::Terminated,
            5 => Phase::Error,
            _ => return None,
        })
    }
}

impl fmt::Display for Phase {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

/// A refused FMI call; the message is what the logger callback receives.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ShellError {
    /// Called in a state where FMI does not allow it.
    #[error("{func}: not allowed in state `{phase}`")]
    WrongState {
        /// C function name.
        func: &'static str,
        /// Current phase.
        phase: Phase,
    },
    /// No port has this value reference.
    #[error("{func}: unknown value reference {vr}")]
    UnknownVr {
        /// C function name.
        func: &'static str,
        /// The value reference.
        vr: u32,
    },
    /// The value reference belongs to a port of another type.
    #[error("{func}: value reference {vr} (`{name}`) is {actual}, not {asked}")]
    WrongType {
        /// C function name.
        func: &'static str,
        /// The value reference.
        vr: u32,
        /// Port name.
        name: String,
        /// The port's type.
        actual: PortType,
        /// The type the function handles.
        asked: PortType,
    },
    /// The port cannot be set now (output, fixed parameter after initialisation, ...).
    #[error("{func}: `{name}` ({causality}, {variability}) cannot be set in state `{phase}`")]
    NotSettable {
        /// C function name.
        func: &'static str,
        /// Port name.
        name: String,
        /// Its causality.
        causality: &'static str,
        /// Its variability.
        variability: &'static str,
        /// Current phase.
        phase: Phase,
    },
    /// A count argument does not match what the value references need.
    #[error("{func}: {what}")]
    Size {
        /// C function name.
        func: &'static str,
        /// What does not match.
        what: String,
    },
    /// A required pointer argument is null.
    #[error("{func}: argument `{arg}` is NULL")]
    Null {
        /// C function name.
        func: &'static str,
        /// Argument name.
        arg: &'static str,
    },
    /// A value is not acceptable (non-UTF-8 string, bad time, ...).
    #[error("{func}: {what}")]
    Invalid {
        /// C function name.
        func: &'static str,
        /// What is wrong.
        what: String,
    },
    /// The FMU does not provide this function (its capability flag is false).
    #[error("{func}: not supported by this FMU")]
    Unsupported {
        /// C function name.
        func: &'static str,
    },
    /// The model refused.
    #[error("{func}: {source}")]
    Model {
        /// C function name.
        func: &'static str,
        /// The model's reason.
        source: ModelError,
    },
}

/// Severity of a log message.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Severity {
    /// Debug trace of calls (only when logging is on).
    Info,
    /// Something was adjusted.
    Warning,
    /// A call failed.
    Error,
}

/// The log categories every FMU of this shell declares.
pub const LOG_CATEGORIES: [(&str, &str); 3] = [
    ("logStatusError", "Calls that returned an error"),
    ("logStatusWarning", "Calls that returned a warning"),
    ("logCalls", "Every FMI call (debug)"),
];

/// A logger: (severity, category, message).
pub type LogFn = Box<dyn Fn(Severity, &str, &str)>;

/// One instance of model `M`.
pub struct Instance<M: Model> {
    /// Instance name given at instantiation.
    pub name: String,
    /// FMI version of the calling shell.
    pub version: FmiVersion,
    /// Current phase.
    pub phase: Phase,
    /// The port list (value-reference table).
    pub ports: PortList,
    /// Port values.
    pub values: Values,
    /// The model.
    pub model: M,
    layout: M::Layout,
    /// Current communication time (s).
    pub time_s: f64,
    start_time_s: f64,
    stop_time_s: Option<f64>,
    tunable_dirty: bool,
    /// Whether debug logging (category `logCalls`) is on.
    pub logging_on: bool,
    logger: Option<LogFn>,
}

const STATE_MAGIC: &[u8; 8] = b"AGFMUST1";

impl<M: Model> Instance<M> {
    /// Instantiates from a token; the port list is rebuilt from it and checked.
    pub fn new(
        name: &str,
        version: FmiVersion,
        token: &str,
        logging_on: bool,
        logger: Option<LogFn>,
    ) -> Result<Self, String> {
        let (layout, ports) = layout_from_token::<M>(version, token)?;
        let values = Values::from_ports(&ports);
        let model = M::new(version, &layout, &ports, &values).map_err(|e| e.to_string())?;
        Ok(Instance {
            name: name.to_string(),
            version,
            phase: Phase::Instantiated,
            ports,
            values,
            model,
            layout,
            time_s: 0.0,
            start_time_s: 0.0,
            stop_time_s: None,
            tunable_dirty: false,
            logging_on,
            logger,
        })
    }

    /// Sends a message to the logger callback (debug messages only when logging is on).
    pub fn log(&self, severity: Severity, message: &str) {
        if severity == Severity::Info && !self.logging_on {
            return;
        }
        let category = match severity {
            Severity::Info => "logCalls",
            Severity::Warning => "logStatusWarning",
            Severity::Error => "logStatusError",
        };
        if let Some(l) = &self.logger {
            l(severity, category, message);
        }
    }

    fn require(&self, func: &'static str, allowed: &[Phase]) -> Result<(), ShellError> {
        if allowed.contains(&self.phase) {
            Ok(())
        } else {
            Err(ShellError::WrongState {
                func,
                phase: self.phase,
            })
        }
    }

    /// Checks debug-logging categories.
    pub fn set_debug_logging(&mut self, on: bool, categories: &[&str]) -> Result<(), ShellError> {
        for c in categories {
            if !LOG_CATEGORIES.iter().any(|(n, _)| n == c) {
                return Err(ShellError::Invalid {
                    func: "SetDebugLogging",
                    what: format!("unknown log category `{c}`"),
                });
            }
        }
        self.logging_on = on;
        Ok(())
    }

    /// FMI 2 `fmi2SetupExperiment` / the time arguments of FMI 3 `EnterInitializationMode`.
    pub fn setup_experiment(
        &mut self,
        func: &'static str,
        start_time_s: f64,
        stop_time_s: Option<f64>,
    ) -> Result<(), ShellError> {
        if !start_time_s.is_finite() {
            return Err(ShellError::Invalid {
                func,
                what: format!("start time {start_time_s} is not finite"),
            });
        }
        if let Some(stop) = stop_time_s
            && !(stop.is_finite() && stop >= start_time_s)
        {
            return Err(ShellError::Invalid {
                func,
                what: format!("stop time {stop} is before start time {start_time_s}"),
            });
        }
        self.start_time_s = start_time_s;
        self.stop_time_s = stop_time_s;
        self.time_s = start_time_s;
        Ok(())
    }

    /// FMI 3 configuration mode (nothing is structural; entered for conformance).
    pub fn enter_configuration(&mut self) -> Result<(), ShellError> {
        self.require("EnterConfigurationMode", &[Phase::Instantiated])?;
        self.phase = Phase::Configuration;
        Ok(())
    }

    /// Leaves configuration mode.
    pub fn exit_configuration(&mut self) -> Result<(), ShellError> {
        self.require("ExitConfigurationMode", &[Phase::Configuration])?;
        self.phase = Phase::Instantiated;
        Ok(())
    }

    /// Enters initialisation mode.
    pub fn enter_initialization(&mut self) -> Result<(), ShellError> {
        self.require("EnterInitializationMode", &[Phase::Instantiated])?;
        self.phase = Phase::Initialization;
        Ok(())
    }

    /// Leaves initialisation mode: the model applies parameters and computes initial outputs.
    pub fn exit_initialization(&mut self) -> Result<(), ShellError> {
        let func = "ExitInitializationMode";
        self.require(func, &[Phase::Initialization])?;
        self.model
            .initialize(&mut self.values)
            .map_err(|source| ShellError::Model { func, source })?;
        self.tunable_dirty = false;
        self.phase = Phase::Step;
        Ok(())
    }

    /// Terminates.
    pub fn terminate(&mut self) -> Result<(), ShellError> {
        self.require("Terminate", &[Phase::Step, Phase::Initialization])?;
        self.phase = Phase::Terminated;
        Ok(())
    }

    /// Back to the state right after instantiation, with start values.
    pub fn reset(&mut self) -> Result<(), ShellError> {
        let values = Values::from_ports(&self.ports);
        let model = M::new(self.version, &self.layout, &self.ports, &values).map_err(|source| {
            ShellError::Model {
                func: "Reset",
                source,
            }
        })?;
        self.values = values;
        self.model = model;
        self.phase = Phase::Instantiated;
        self.time_s = 0.0;
        self.start_time_s = 0.0;
        self.stop_time_s = None;
        self.tunable_dirty = false;
        Ok(())
    }

    /// Phases in which values may be read.
    pub fn check_get(&self, func: &'static str) -> Result<(), ShellError> {
        self.require(
            func,
            &[
                Phase::Initialization,
                Phase::Step,
                Phase::Terminated,
                Phase::Error,
            ],
        )
    }

    /// Checks value references for an access of type `ty` without allocating: each exists, has
    /// that type (and is a scalar under FMI 2), may be set now when `for_set`, and together they
    /// need exactly `n_values` elements. Returns whether a tunable parameter is being set in
    /// step mode. Nothing is written, so a refused call changes nothing.
    fn validate(
        &self,
        func: &'static str,
        vrs: &[u32],
        ty: PortType,
        n_values: usize,
        for_set: bool,
    ) -> Result<bool, ShellError> {
        let slots = self.ports.slots();
        let mut total = 0usize;
        let mut dirty = false;
        for &vr in vrs {
            let Some(s) = slots.get(vr as usize) else {
                return Err(ShellError::UnknownVr { func, vr });
            };
            if s.ty != ty {
                return Err(ShellError::WrongType {
                    func,
                    vr,
                    name: self.ports.ports()[vr as usize].name.clone(),
                    actual: s.ty,
                    asked: ty,
                });
            }
            if self.version == FmiVersion::Fmi2 && s.len != 1 {
                return Err(ShellError::Size {
                    func,
                    what: format!("value reference {vr} is an array; FMI 2 has none"),
                });
            }
            if for_set {
                let ok = matches!(
                    (s.causality, s.variability, self.phase),
                    (
                        Causality::Input,
                        _,
                        Phase::Instantiated | Phase::Initialization | Phase::Step
                    ) | (
                        Causality::Parameter,
                        Variability::Fixed | Variability::Tunable,
                        Phase::Instantiated | Phase::Initialization | Phase::Configuration
                    ) | (Causality::Parameter, Variability::Tunable, Phase::Step)
                );
                if !ok {
                    let p = &self.ports.ports()[vr as usize];
                    return Err(ShellError::NotSettable {
                        func,
                        name: p.name.clone(),
                        causality: super::ports::causality_str(p.causality),
                        variability: super::ports::variability_str(p.variability),
                        phase: self.phase,
                    });
                }
                dirty |= s.causality == Causality::Parameter && self.phase == Phase::Step;
            }
            total += s.len;
        }
        if total != n_values {
            return Err(ShellError::Size {
                func,
                what: format!(
                    "{} value reference(s) need {total} value(s), caller passed {n_values}",
                    vrs.len()
                ),
            });
        }
        Ok(dirty)
    }

    /// Resolves value references for a read (strings and binaries; numbers use
    /// [`Instance::get_real`] and friends, which do not allocate).
    pub fn resolve_get(
        &self,
        func: &'static str,
        vrs: &[u32],
        ty: PortType,
        n_values: usize,
    ) -> Result<Vec<Slot>, ShellError> {
        self.check_get(func)?;
        self.validate(func, vrs, ty, n_values, false)?;
        Ok(vrs
            .iter()
            .map(|vr| self.ports.slots()[*vr as usize])
            .collect())
    }

    /// Resolves value references for a write and checks each may be set in this phase.
    pub fn resolve_set(
        &mut self,
        func: &'static str,
        vrs: &[u32],
        ty: PortType,
        n_values: usize,
    ) -> Result<Vec<Slot>, ShellError> {
        self.tunable_dirty |= self.validate(func, vrs, ty, n_values, true)?;
        Ok(vrs
            .iter()
            .map(|vr| self.ports.slots()[*vr as usize])
            .collect())
    }

    fn gather<T: Copy>(slots: &[Slot], store: &[T], vrs: &[u32], out: &mut [T]) {
        let mut k = 0;
        for vr in vrs {
            let s = &slots[*vr as usize];
            if s.len == 1 {
                out[k] = store[s.offset];
            } else {
                out[k..k + s.len].copy_from_slice(&store[s.offset..s.offset + s.len]);
            }
            k += s.len;
        }
    }

    fn scatter<T: Copy>(slots: &[Slot], store: &mut [T], vrs: &[u32], vals: &[T]) {
        let mut k = 0;
        for vr in vrs {
            let s = &slots[*vr as usize];
            if s.len == 1 {
                store[s.offset] = vals[k];
            } else {
                store[s.offset..s.offset + s.len].copy_from_slice(&vals[k..k + s.len]);
            }
            k += s.len;
        }
    }

    fn get_typed<T: Copy>(
        &self,
        func: &'static str,
        vrs: &[u32],
        ty: PortType,
        out: &mut [T],
        store: impl Fn(&Values) -> &[T],
    ) -> Result<(), ShellError> {
        self.check_get(func)?;
        self.validate(func, vrs, ty, out.len(), false)?;
        Self::gather(self.ports.slots(), store(&self.values), vrs, out);
        Ok(())
    }

    fn set_typed<T: Copy>(
        &mut self,
        func: &'static str,
        vrs: &[u32],
        ty: PortType,
        vals: &[T],
        store: impl Fn(&mut Values) -> &mut [T],
    ) -> Result<(), ShellError> {
        self.tunable_dirty |= self.validate(func, vrs, ty, vals.len(), true)?;
        Self::scatter(self.ports.slots(), store(&mut self.values), vrs, vals);
        Ok(())
    }

    /// Reads Real values into `out` (`out.len()` = element count).
    pub fn get_real(
        &self,
        func: &'static str,
        vrs: &[u32],
        out: &mut [f64],
    ) -> Result<(), ShellError> {
        self.get_typed(func, vrs, PortType::Real, out, |v| &v.real)
    }

    /// Writes Real values.
    pub fn set_real(
        &mut self,
        func: &'static str,
        vrs: &[u32],
        vals: &[f64],
    ) -> Result<(), ShellError> {
        self.set_typed(func, vrs, PortType::Real, vals, |v| &mut v.real)
    }

    /// Reads Integer values.
    pub fn get_integer(
        &self,
        func: &'static str,
        vrs: &[u32],
        out: &mut [i32],
    ) -> Result<(), ShellError> {
        self.get_typed(func, vrs, PortType::Integer, out, |v| &v.integer)
    }

    /// Writes Integer values.
    pub fn set_integer(
        &mut self,
        func: &'static str,
        vrs: &[u32],
        vals: &[i32],
    ) -> Result<(), ShellError> {
        self.set_typed(func, vrs, PortType::Integer, vals, |v| &mut v.integer)
    }

    /// Reads Boolean values.
    pub fn get_boolean(
        &self,
        func: &'static str,
        vrs: &[u32],
        out: &mut [bool],
    ) -> Result<(), ShellError> {
        self.get_typed(func, vrs, PortType::Boolean, out, |v| &v.boolean)
    }

    /// Writes Boolean values.
    pub fn set_boolean(
        &mut self,
        func: &'static str,
        vrs: &[u32],
        vals: &[bool],
    ) -> Result<(), ShellError> {
        self.set_typed(func, vrs, PortType::Boolean, vals, |v| &mut v.boolean)
    }

    /// Writes String values (already decoded from C).
    pub fn set_string(
        &mut self,
        func: &'static str,
        vrs: &[u32],
        vals: Vec<String>,
    ) -> Result<(), ShellError> {
        let slots = self.resolve_set(func, vrs, PortType::String, vals.len())?;
        for (s, v) in slots.into_iter().zip(vals) {
            self.values.string[s.offset] = v;
        }
        Ok(())
    }

    /// Writes Binary values.
    pub fn set_binary(
        &mut self,
        func: &'static str,
        vrs: &[u32],
        vals: Vec<Vec<u8>>,
    ) -> Result<(), ShellError> {
        let slots = self.resolve_set(func, vrs, PortType::Binary, vals.len())?;
        for (s, v) in slots.into_iter().zip(vals) {
            self.values.binary[s.offset] = v;
        }
        Ok(())
    }

    /// One communication step. Refuses a step that does not start at the FMU's time, a
    /// non-positive or non-finite size, or one past the stop time, without changing anything.
    pub fn do_step(&mut self, func: &'static str, t_s: f64, h_s: f64) -> Result<(), ShellError> {
        self.require(func, &[Phase::Step])?;
        if !(h_s.is_finite() && h_s > 0.0) {
            return Err(ShellError::Model {
                func,
                source: ModelError::StepSize {
                    h_s,
                    reason: "must be finite and > 0".into(),
                },
            });
        }
        let tol = 1e-9 * self.time_s.abs().max(1.0);
        if !t_s.is_finite() || (t_s - self.time_s).abs() > tol {
            return Err(ShellError::Invalid {
                func,
                what: format!(
                    "communication point {t_s} s differs from the FMU's time {} s",
                    self.time_s
                ),
            });
        }
        if let Some(stop) = self.stop_time_s
            && t_s + h_s > stop + 1e-9 * stop.abs().max(1.0)
        {
            return Err(ShellError::Model {
                func,
                source: ModelError::StepSize {
                    h_s,
                    reason: format!("step would pass the stop time {stop} s"),
                },
            });
        }
        if self.tunable_dirty {
            self.tunable_dirty = false;
            if let Err(source) = self.model.parameters_changed(&mut self.values) {
                self.phase = Phase::Error;
                return Err(ShellError::Model { func, source });
            }
        }
        match self.model.do_step(t_s, h_s, &mut self.values) {
            Ok(()) => {
                // Accumulate from the start so long runs do not drift: t = t0 + n*h is what
                // masters compute too.
                self.time_s = t_s + h_s;
                Ok(())
            }
            Err(source @ (ModelError::StepSize { .. } | ModelError::Input(_))) => {
                // Refused before anything changed: the instance stays usable.
                Err(ShellError::Model { func, source })
            }
            Err(source) => {
                self.phase = Phase::Error;
                Err(ShellError::Model { func, source })
            }
        }
    }

    /// A self-contained image of the whole instance state (phase, time, values, model).
    pub fn snapshot(&self) -> Vec<u8> {
        let mut w = ByteWriter::default();
        w.buf.extend_from_slice(STATE_MAGIC);
        w.u64(self.ports.layout_fingerprint());
        w.u8(self.phase.code());
        w.f64(self.time_s);
        w.f64(self.start_time_s);
        w.f64(self.stop_time_s.unwrap_or(f64::NAN));
        w.u8(u8::from(self.tunable_dirty));
        self.values.write_to(&mut w);
        self.model.save_state(&mut w);
        w.buf
    }

    /// Checks that `bytes` is a snapshot of this FMU's layout (cheap; full check on restore).
    pub fn check_snapshot(&self, bytes: &[u8]) -> Result<(), StateError> {
        let mut r = ByteReader::new(bytes);
        let magic = r.bytes_fixed(8)?;
        if magic != STATE_MAGIC {
            return Err(StateError::Corrupt("magic"));
        }
        if r.u64()? != self.ports.layout_fingerprint() {
            return Err(StateError::Corrupt("layout fingerprint"));
        }
        Ok(())
    }

    /// Restores a [`Instance::snapshot`]; on failure nothing changes.
    pub fn restore(&mut self, func: &'static str, bytes: &[u8]) -> Result<(), ShellError> {
        let bad = |e: StateError| ShellError::Model {
            func,
            source: ModelError::State(e),
        };
        self.check_snapshot(bytes).map_err(bad)?;
        let mut r = ByteReader::new(&bytes[16..]);
        let phase =
            Phase::from_code(r.u8().map_err(bad)?).ok_or(bad(StateError::Corrupt("phase")))?;
        let time_s = r.f64().map_err(bad)?;
        let start = r.f64().map_err(bad)?;
        let stop = r.f64().map_err(bad)?;
        let dirty = r.u8().map_err(bad)? != 0;
        let mut values = self.values.clone();
        values.read_from(&mut r).map_err(bad)?;
        // Restore the model on a scratch copy via a fresh model, so a failure leaves us intact.
        let mut model = M::new(self.version, &self.layout, &self.ports, &values)
            .map_err(|source| ShellError::Model { func, source })?;
        model
            .restore_state(&mut r, &mut values)
            .map_err(|source| ShellError::Model { func, source })?;
        self.phase = phase;
        self.time_s = time_s;
        self.start_time_s = start;
        self.stop_time_s = if stop.is_nan() { None } else { Some(stop) };
        self.tunable_dirty = dirty;
        self.values = values;
        self.model = model;
        Ok(())
    }
}

impl ByteReader<'_> {
    fn bytes_fixed(&mut self, n: usize) -> Result<Vec<u8>, StateError> {
        let mut v = Vec::with_capacity(n);
        for _ in 0..n {
            v.push(self.u8()?);
        }
        Ok(v)
    }
}
