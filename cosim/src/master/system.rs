//! A co-simulation system: FMUs, start values and connections from a small TOML file, run at a
//! fixed communication step, recording chosen outputs each step. Coupling `jacobi` (the
//! default): every connection is read from the sources, then written to the targets, then every
//! FMU steps. Coupling `gauss-seidel`: FMUs step in file order, each right after the connections
//! into it are propagated, so a later FMU sees an earlier one's outputs of the same step (a
//! controller listed before its plant drives the plant with the command it just computed, as
//! `agrinav sim` does). Deterministic: FMUs step in file order, connections propagate in file
//! order.
//!
//! ```toml
//! step_s = 0.1
//! stop_s = 10.0
//! coupling = "jacobi"         # or "gauss-seidel"
//! [[fmu]]
//! name = "plant"
//! path = "plant.fmu"          # relative to the system file
//! [fmu.start]                  # start values, set before initialisation
//! "robot.x0" = 1.0
//! [[connection]]
//! from = "plant.v"             # output
//! to = "controller.odometry.v" # input
//! [[connection]]
//! from = "plant.*"             # every output of plant ...
//! to = "controller.*"          # ... to the controller input of the same name
//! [record]
//! signals = ["controller.v", "plant.x"]   # empty: every output of every FMU
//! ```

use super::MasterError;
use super::description::{VarType, Variable};
use super::import::{Slave, Value};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// The system file.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct SystemFile {
    /// Communication step (s).
    pub step_s: f64,
    /// Stop time (s).
    pub stop_s: f64,
    /// Start time (s).
    #[serde(default)]
    pub start_s: f64,
    /// How outputs reach inputs within a step.
    #[serde(default)]
    pub coupling: Coupling,
    /// FMUs, stepped in this order.
    pub fmu: Vec<FmuEntry>,
    /// Connections.
    #[serde(default)]
    pub connection: Vec<Connection>,
    /// What to record.
    #[serde(default)]
    pub record: Record,
}

/// The master algorithm.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Coupling {
    /// Exchange every connection, then step every FMU.
    #[default]
    Jacobi,
    /// Step FMUs in file order, each after the connections into it are exchanged.
    GaussSeidel,
}

/// One FMU of the system.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct FmuEntry {
    /// Instance name (used in connection names).
    pub name: String,
    /// Path of the `.fmu`, relative to the system file.
    pub path: PathBuf,
    /// Start values (parameters and inputs) by variable name.
    #[serde(default)]
    pub start: BTreeMap<String, toml::Value>,
}

/// One connection `from` (an output) to `to` (an input); `a.*` -> `b.*` connects by name.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Connection {
    /// `instance.variable` of an output.
    pub from: String,
    /// `instance.variable` of an input.
    pub to: String,
}

/// Recording choice.
#[derive(Debug, Clone, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Record {
    /// `instance.variable` names; empty records every output.
    #[serde(default)]
    pub signals: Vec<String>,
}

/// The recorded run: one row per communication point (start time included).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Recording {
    /// Column names (`instance.variable`, array elements as `name[i]`).
    pub columns: Vec<String>,
    /// Times (s).
    pub time_s: Vec<f64>,
    /// Rows of values (non-numeric values as NaN; strings and binaries are not recorded).
    pub rows: Vec<Vec<f64>>,
}

impl Recording {
    /// CSV text: `time,<columns>` then one line per row, floats in shortest round-trip form.
    pub fn to_csv(&self) -> String {
        let mut s = String::from("time");
        for c in &self.columns {
            s.push(',');
            s.push_str(c);
        }
        s.push('\n');
        for (t, row) in self.time_s.iter().zip(&self.rows) {
            s.push_str(&format!("{t:?}"));
            for v in row {
                s.push_str(&format!(",{v:?}"));
            }
            s.push('\n');
        }
        s
    }

    /// The column named `name`.
    pub fn column(&self, name: &str) -> Option<Vec<f64>> {
        let i = self.columns.iter().position(|c| c == name)?;
        Some(self.rows.iter().map(|r| r[i]).collect())
    }
}

struct Link {
    from: (usize, Variable),
    to: (usize, Variable),
}

/// A loaded system, ready to run.
pub struct System {
    file: SystemFile,
    slaves: Vec<Slave>,
    links: Vec<Link>,
    record: Vec<(usize, Variable)>,
}

fn split(name: &str) -> Result<(&str, &str), MasterError> {
    name.split_once('.')
        .ok_or_else(|| MasterError::System(format!("`{name}` is not `instance.variable`")))
}

fn toml_to_value(var: &Variable, v: &toml::Value) -> Result<Value, MasterError> {
    let err = || MasterError::System(format!("start value for `{}` has the wrong type", var.name));
    let list = |v: &toml::Value| -> Vec<toml::Value> {
        match v {
            toml::Value::Array(a) => a.clone(),
            other => vec![other.clone()],
        }
    };
    Ok(match var.ty {
        VarType::Real => Value::Real(
            list(v)
                .iter()
                .map(|x| x.as_float().or_else(|| x.as_integer().map(|i| i as f64)))
                .collect::<Option<Vec<_>>>()
                .ok_or_else(err)?,
        ),
        VarType::Integer => Value::Integer(
            list(v)
                .iter()
                .map(|x| x.as_integer().and_then(|i| i32::try_from(i).ok()))
                .collect::<Option<Vec<_>>>()
                .ok_or_else(err)?,
        ),
        VarType::Boolean => Value::Boolean(
            list(v)
                .iter()
                .map(toml::Value::as_bool)
                .collect::<Option<Vec<_>>>()
                .ok_or_else(err)?,
        ),
        VarType::String => Value::String(v.as_str().ok_or_else(err)?.to_string()),
        VarType::Binary => Value::Binary(v.as_str().ok_or_else(err)?.as_bytes().to_vec()),
    })
}

impl System {
    /// Reads and loads a system file (FMU paths relative to it).
    pub fn from_file(path: &Path) -> Result<System, MasterError> {
        let text = std::fs::read_to_string(path).map_err(|source| MasterError::Io {
            path: path.display().to_string(),
            source,
        })?;
        let file: SystemFile = toml::from_str(&text)
            .map_err(|e| MasterError::System(format!("{}: {e}", path.display())))?;
        let base = path.parent().unwrap_or(Path::new("."));
        System::load(file, base)
    }

    /// Loads every FMU of `file` (paths relative to `base`) and resolves connections.
    pub fn load(file: SystemFile, base: &Path) -> Result<System, MasterError> {
        if !(file.step_s.is_finite() && file.step_s > 0.0) {
            return Err(MasterError::System(format!(
                "step_s must be > 0, got {}",
                file.step_s
            )));
        }
        if !(file.stop_s.is_finite() && file.stop_s >= file.start_s) {
            return Err(MasterError::System(format!(
                "stop_s {} is before start_s",
                file.stop_s
            )));
        }
        let mut slaves: Vec<Slave> = Vec::new();
        for f in &file.fmu {
            if slaves.iter().any(|s| s.name == f.name) {
                return Err(MasterError::System(format!(
                    "FMU name `{}` used twice",
                    f.name
                )));
            }
            slaves.push(Slave::load(&base.join(&f.path), &f.name)?);
        }
        let index = |inst: &str| {
            slaves
                .iter()
                .position(|s| s.name == inst)
                .ok_or_else(|| MasterError::System(format!("no FMU named `{inst}`")))
        };
        let mut links = Vec::new();
        for c in &file.connection {
            let (fi, fv) = split(&c.from)?;
            let (ti, tv) = split(&c.to)?;
            let (a, b) = (index(fi)?, index(ti)?);
            if fv == "*" && tv == "*" {
                for out in slaves[a]
                    .md
                    .variables
                    .iter()
                    .filter(|v| v.causality == "output")
                {
                    if let Some(inp) = slaves[b]
                        .md
                        .variables
                        .iter()
                        .find(|v| v.name == out.name && v.causality == "input")
                    {
                        links.push(Link {
                            from: (a, out.clone()),
                            to: (b, inp.clone()),
                        });
                    }
                }
                continue;
            }
            let from = slaves[a].variable(fv)?;
            let to = slaves[b].variable(tv)?;
            if from.causality != "output" {
                return Err(MasterError::System(format!(
                    "`{}` is not an output",
                    c.from
                )));
            }
            if to.causality != "input" {
                return Err(MasterError::System(format!("`{}` is not an input", c.to)));
            }
            if from.ty != to.ty || from.len != to.len {
                return Err(MasterError::System(format!(
                    "`{}` ({:?}[{}]) cannot feed `{}` ({:?}[{}])",
                    c.from, from.ty, from.len, c.to, to.ty, to.len
                )));
            }
            links.push(Link {
                from: (a, from),
                to: (b, to),
            });
        }
        let mut record = Vec::new();
        if file.record.signals.is_empty() {
            for (i, s) in slaves.iter().enumerate() {
                for v in s.md.variables.iter().filter(|v| v.causality == "output") {
                    if matches!(v.ty, VarType::Real | VarType::Integer | VarType::Boolean) {
                        record.push((i, v.clone()));
                    }
                }
            }
        } else {
            for name in &file.record.signals {
                let (inst, var) = split(name)?;
                let i = index(inst)?;
                record.push((i, slaves[i].variable(var)?));
            }
        }
        Ok(System {
            file,
            slaves,
            links,
            record,
        })
    }

    /// The loaded FMUs (for their logs).
    pub fn slaves(&self) -> &[Slave] {
        &self.slaves
    }

    /// The loaded FMU named `name` (to read or set its variables between steps).
    pub fn slave_mut(&mut self, name: &str) -> Result<&mut Slave, MasterError> {
        self.slaves
            .iter_mut()
            .find(|s| s.name == name)
            .ok_or_else(|| MasterError::System(format!("no FMU named `{name}`")))
    }

    /// Propagates the connections into FMU `to` (every FMU when `None`).
    fn propagate_into(&mut self, to: Option<usize>) -> Result<(), MasterError> {
        let mut values = Vec::with_capacity(self.links.len());
        for l in &self.links {
            if to.is_none_or(|t| t == l.to.0) {
                values.push(self.slaves[l.from.0].get(&l.from.1)?);
            }
        }
        let targets = self.links.iter().filter(|l| to.is_none_or(|t| t == l.to.0));
        for (l, v) in targets.zip(values) {
            self.slaves[l.to.0].set(&l.to.1, &v)?;
        }
        Ok(())
    }

    fn propagate(&mut self) -> Result<(), MasterError> {
        self.propagate_into(None)
    }

    /// Sets the start values, initialises every FMU and exchanges the initial outputs.
    pub fn initialize(&mut self) -> Result<(), MasterError> {
        let (t0, t1) = (self.file.start_s, self.file.stop_s);
        for (slave, entry) in self.slaves.iter_mut().zip(&self.file.fmu) {
            for (name, val) in &entry.start {
                let var = slave.variable(name)?;
                let value = toml_to_value(&var, val)?;
                slave.set(&var, &value)?;
            }
            slave.enter_initialization(t0, t1)?;
        }
        self.propagate()?;
        for s in &mut self.slaves {
            s.exit_initialization()?;
        }
        Ok(())
    }

    /// One communication step from `t_s` to `t_s + h_s` with the file's coupling.
    pub fn step(&mut self, t_s: f64, h_s: f64) -> Result<(), MasterError> {
        match self.file.coupling {
            Coupling::Jacobi => {
                self.propagate()?;
                for s in &mut self.slaves {
                    s.do_step(t_s, h_s)?;
                }
            }
            Coupling::GaussSeidel => {
                for i in 0..self.slaves.len() {
                    self.propagate_into(Some(i))?;
                    self.slaves[i].do_step(t_s, h_s)?;
                }
            }
        }
        Ok(())
    }

    /// Terminates every FMU.
    pub fn terminate(&mut self) -> Result<(), MasterError> {
        for s in &mut self.slaves {
            s.terminate()?;
        }
        Ok(())
    }

    fn sample(&mut self, rec: &mut Recording, t: f64) -> Result<(), MasterError> {
        let mut row = Vec::with_capacity(rec.columns.len());
        for (i, var) in &self.record {
            match self.slaves[*i].get(var)? {
                Value::Real(v) => row.extend(v),
                Value::Integer(v) => row.extend(v.into_iter().map(f64::from)),
                Value::Boolean(v) => row.extend(v.into_iter().map(|b| f64::from(u8::from(b)))),
                Value::String(_) | Value::Binary(_) => row.push(f64::NAN),
            }
        }
        rec.time_s.push(t);
        rec.rows.push(row);
        Ok(())
    }

    /// Initialises every FMU and runs to the stop time.
    pub fn run(&mut self) -> Result<Recording, MasterError> {
        let (t0, t1, h) = (self.file.start_s, self.file.stop_s, self.file.step_s);
        let mut rec = Recording::default();
        for (i, v) in &self.record {
            let base = format!("{}.{}", self.slaves[*i].name, v.name);
            if v.len == 1 {
                rec.columns.push(base);
            } else {
                rec.columns
                    .extend((0..v.len).map(|k| format!("{base}[{k}]")));
            }
        }
        self.initialize()?;
        self.sample(&mut rec, t0)?;
        // Bounded: the number of steps is fixed up front (t = t0 + k*h, no accumulation).
        let n_steps = ((t1 - t0) / h + 1e-9).floor() as u64;
        for k in 0..n_steps {
            self.step(t0 + k as f64 * h, h)?;
            self.sample(&mut rec, t0 + (k + 1) as f64 * h)?;
        }
        self.terminate()?;
        Ok(rec)
    }
}
