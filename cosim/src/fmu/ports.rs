//! The one list of ports an FMU model declares.
//!
//! A model builds a [`PortList`] once; from it the shell derives the value-reference table it
//! dispatches `fmi2Get*`/`fmi3Set*` calls through ([`PortList::slot`]) and
//! [`super::model_description`] writes `modelDescription.xml`. Value references are assigned in
//! declaration order, so the XML and the binary cannot disagree.

use std::fmt;

/// FMI version a port list (and the FMU) targets.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FmiVersion {
    /// FMI 2.0 Co-Simulation: scalars only.
    Fmi2,
    /// FMI 3.0 Co-Simulation: arrays (`Dimension`) and `Binary` as well.
    Fmi3,
}

impl FmiVersion {
    /// The `fmiVersion` attribute.
    pub fn as_str(self) -> &'static str {
        match self {
            FmiVersion::Fmi2 => "2.0",
            FmiVersion::Fmi3 => "3.0",
        }
    }

    /// The platform folder under `binaries/` for x86-64 Linux.
    pub fn platform_dir(self) -> &'static str {
        match self {
            FmiVersion::Fmi2 => "linux64",
            FmiVersion::Fmi3 => "x86_64-linux",
        }
    }
}

/// FMI causality.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Causality {
    /// Set by the user before or between steps.
    Parameter,
    /// Computed from parameters.
    CalculatedParameter,
    /// Set by the master before each step.
    Input,
    /// Computed by the FMU.
    Output,
    /// Internal, visible for inspection.
    Local,
    /// The independent variable (time; FMI 3 requires exactly one).
    Independent,
}

impl Causality {
    fn as_str(self) -> &'static str {
        match self {
            Causality::Parameter => "parameter",
            Causality::CalculatedParameter => "calculatedParameter",
            Causality::Input => "input",
            Causality::Output => "output",
            Causality::Local => "local",
            Causality::Independent => "independent",
        }
    }
}

/// FMI variability.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Variability {
    /// Never changes.
    Constant,
    /// Fixed after initialisation.
    Fixed,
    /// May change between steps.
    Tunable,
    /// Changes only at events (every communication point, for a sampled controller).
    Discrete,
    /// Changes continuously (Real/Float64 only).
    Continuous,
}

impl Variability {
    fn as_str(self) -> &'static str {
        match self {
            Variability::Constant => "constant",
            Variability::Fixed => "fixed",
            Variability::Tunable => "tunable",
            Variability::Discrete => "discrete",
            Variability::Continuous => "continuous",
        }
    }
}

/// FMI `initial` attribute.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Initial {
    /// The start value is the initial value.
    Exact,
    /// The start value is a guess.
    Approx,
    /// Computed during initialisation (no start value allowed).
    Calculated,
}

impl Initial {
    fn as_str(self) -> &'static str {
        match self {
            Initial::Exact => "exact",
            Initial::Approx => "approx",
            Initial::Calculated => "calculated",
        }
    }
}

/// Value type of a port. FMI 2 names in the variants; FMI 3 maps `Real` to `Float64`,
/// `Integer` to `Int32`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum PortType {
    /// `fmi2Real` / `fmi3Float64`.
    Real,
    /// `fmi2Integer` / `fmi3Int32`.
    Integer,
    /// `fmi2Boolean` / `fmi3Boolean`.
    Boolean,
    /// `fmi2String` / `fmi3String`.
    String,
    /// `fmi3Binary` (FMI 3 only).
    Binary,
}

impl PortType {
    /// Element name in modelDescription.xml for `version`.
    pub fn xml_name(self, version: FmiVersion) -> &'static str {
        match (self, version) {
            (PortType::Real, FmiVersion::Fmi2) => "Real",
            (PortType::Real, FmiVersion::Fmi3) => "Float64",
            (PortType::Integer, FmiVersion::Fmi2) => "Integer",
            (PortType::Integer, FmiVersion::Fmi3) => "Int32",
            (PortType::Boolean, _) => "Boolean",
            (PortType::String, _) => "String",
            (PortType::Binary, _) => "Binary",
        }
    }
}

/// Start value of a port (one per element for arrays).
#[derive(Debug, Clone, PartialEq)]
pub enum Start {
    /// No start value (outputs with `initial="calculated"`, the independent variable).
    None,
    /// Real start values.
    Real(Vec<f64>),
    /// Integer start values.
    Integer(Vec<i32>),
    /// Boolean start values.
    Boolean(Vec<bool>),
    /// String start value.
    String(String),
    /// Binary start value (written as hex).
    Binary(Vec<u8>),
}

/// One FMI variable.
#[derive(Debug, Clone, PartialEq)]
pub struct Port {
    /// Variable name (unique), e.g. `scan.range[0]`.
    pub name: String,
    /// Value reference (assigned by [`PortList::add`]).
    pub vr: u32,
    /// Value type.
    pub ty: PortType,
    /// Causality.
    pub causality: Causality,
    /// Variability.
    pub variability: Variability,
    /// `initial`, when written.
    pub initial: Option<Initial>,
    /// Array length (FMI 3 `Dimension start`); `None` for a scalar.
    pub dimension: Option<usize>,
    /// Start value(s).
    pub start: Start,
    /// One-line description.
    pub description: String,
    /// Unit name, declared in `UnitDefinitions` (Real only).
    pub unit: Option<&'static str>,
    /// For outputs: value references of the inputs it depends on directly (feedthrough).
    /// Always written, `""` meaning no direct feedthrough.
    pub dependencies: Vec<u32>,
    /// MIME type for Binary ports.
    pub mime_type: Option<&'static str>,
}

impl Port {
    /// Number of elements (1 for scalars).
    pub fn len(&self) -> usize {
        self.dimension.unwrap_or(1)
    }

    /// True for a zero-length array.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// Where a port's values live in [`super::values::Values`]: which typed store and at which offset.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Slot {
    /// Value type (selects the store).
    pub ty: PortType,
    /// Offset of element 0 in that store.
    pub offset: usize,
    /// Number of elements.
    pub len: usize,
    /// Causality, for the shell's "may this be set now" checks.
    pub causality: Causality,
    /// Variability, for the same checks.
    pub variability: Variability,
}

/// A port that cannot be declared as asked.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PortError {
    /// The name is already taken.
    #[error("port `{0}` declared twice")]
    DuplicateName(String),
    /// The combination is illegal in FMI (e.g. a continuous Integer).
    #[error("port `{name}`: {reason}")]
    Illegal {
        /// Port name.
        name: String,
        /// What FMI forbids.
        reason: String,
    },
}

/// The ordered port list of one model; value reference = position.
#[derive(Debug, Clone, PartialEq)]
pub struct PortList {
    version: FmiVersion,
    ports: Vec<Port>,
    slots: Vec<Slot>,
    store_len: [usize; 5],
}

fn store_index(ty: PortType) -> usize {
    match ty {
        PortType::Real => 0,
        PortType::Integer => 1,
        PortType::Boolean => 2,
        PortType::String => 3,
        PortType::Binary => 4,
    }
}

/// A port as declared, before [`PortList::add`] assigns its value reference (the `vr` field is
/// overwritten there). The builder methods below start every declaration.
pub type PortSpec = Port;

impl Port {
    /// A discrete input with a start value.
    pub fn input(name: impl Into<String>, start: Start, description: impl Into<String>) -> Self {
        let ty = start_type(&start);
        Port {
            name: name.into(),
            vr: 0,
            ty,
            causality: Causality::Input,
            variability: Variability::Discrete,
            initial: None,
            dimension: None,
            start,
            description: description.into(),
            unit: None,
            dependencies: Vec::new(),
            mime_type: None,
        }
    }

    /// A discrete output with an exact start value and no direct feedthrough.
    pub fn output(name: impl Into<String>, start: Start, description: impl Into<String>) -> Self {
        let ty = start_type(&start);
        Port {
            name: name.into(),
            vr: 0,
            ty,
            causality: Causality::Output,
            variability: Variability::Discrete,
            initial: Some(Initial::Exact),
            dimension: None,
            start,
            description: description.into(),
            unit: None,
            dependencies: Vec::new(),
            mime_type: None,
        }
    }

    /// A parameter (`initial="exact"`) of the given variability.
    pub fn parameter(
        name: impl Into<String>,
        variability: Variability,
        start: Start,
        description: impl Into<String>,
    ) -> Self {
        let ty = start_type(&start);
        Port {
            name: name.into(),
            vr: 0,
            ty,
            causality: Causality::Parameter,
            variability,
            initial: Some(Initial::Exact),
            dimension: None,
            start,
            description: description.into(),
            unit: None,
            dependencies: Vec::new(),
            mime_type: None,
        }
    }

    /// Sets the unit.
    pub fn unit(mut self, unit: &'static str) -> Self {
        self.unit = Some(unit);
        self
    }

    /// Makes this an FMI 3 array of `len` elements (the start value must have `len` elements).
    pub fn array(mut self, len: usize) -> Self {
        self.dimension = Some(len);
        self
    }

    /// Sets the variability.
    pub fn variability(mut self, v: Variability) -> Self {
        self.variability = v;
        self
    }

    /// Sets `initial`.
    pub fn initial(mut self, i: Option<Initial>) -> Self {
        self.initial = i;
        self
    }

    /// Declares direct feedthrough from these input VRs.
    pub fn depends_on(mut self, vrs: Vec<u32>) -> Self {
        self.dependencies = vrs;
        self
    }

    /// Sets the MIME type (Binary).
    pub fn mime(mut self, m: &'static str) -> Self {
        self.mime_type = Some(m);
        self
    }
}

fn start_type(start: &Start) -> PortType {
    match start {
        Start::None | Start::Real(_) => PortType::Real,
        Start::Integer(_) => PortType::Integer,
        Start::Boolean(_) => PortType::Boolean,
        Start::String(_) => PortType::String,
        Start::Binary(_) => PortType::Binary,
    }
}

impl PortList {
    /// An empty list for `version`. FMI 3 lists get the independent `time` at VR 0.
    pub fn new(version: FmiVersion) -> Self {
        let mut list = PortList {
            version,
            ports: Vec::new(),
            slots: Vec::new(),
            store_len: [0; 5],
        };
        if version == FmiVersion::Fmi3 {
            let time = Port {
                name: "time".into(),
                vr: 0,
                ty: PortType::Real,
                causality: Causality::Independent,
                variability: Variability::Continuous,
                initial: None,
                dimension: None,
                start: Start::None,
                description: "Simulation time".into(),
                unit: Some("s"),
                dependencies: Vec::new(),
                mime_type: None,
            };
            list.add(time)
                .expect("time is a legal independent variable");
        }
        list
    }

    /// The FMI version.
    pub fn version(&self) -> FmiVersion {
        self.version
    }

    /// Appends a port, checks it against FMI's rules and returns its value reference.
    pub fn add(&mut self, spec: PortSpec) -> Result<u32, PortError> {
        if self.ports.iter().any(|p| p.name == spec.name) {
            return Err(PortError::DuplicateName(spec.name));
        }
        let illegal = |reason: &str| PortError::Illegal {
            name: spec.name.clone(),
            reason: reason.to_string(),
        };
        if spec.ty != PortType::Real && spec.variability == Variability::Continuous {
            return Err(illegal("only Real variables may be continuous"));
        }
        if spec.ty == PortType::Binary && self.version == FmiVersion::Fmi2 {
            return Err(illegal("FMI 2 has no Binary type"));
        }
        if spec.dimension.is_some() && self.version == FmiVersion::Fmi2 {
            return Err(illegal("FMI 2 has no arrays; declare scalars"));
        }
        if spec.causality == Causality::Input && spec.initial.is_some() {
            return Err(illegal("inputs must not carry `initial`"));
        }
        let needs_start = spec.causality == Causality::Input
            || matches!(spec.initial, Some(Initial::Exact | Initial::Approx));
        let len = spec.dimension.unwrap_or(1);
        let start_len = match &spec.start {
            Start::None => 0,
            Start::Real(v) => v.len(),
            Start::Integer(v) => v.len(),
            Start::Boolean(v) => v.len(),
            Start::String(_) | Start::Binary(_) => 1,
        };
        if needs_start && start_len != len {
            return Err(illegal(&format!(
                "needs {len} start value(s), has {start_len}"
            )));
        }
        if spec.initial == Some(Initial::Calculated) && start_len != 0 {
            return Err(illegal("initial=calculated forbids a start value"));
        }
        if !matches!(spec.start, Start::None) && start_type(&spec.start) != spec.ty {
            return Err(illegal("start value type differs from the port type"));
        }
        if !spec.dependencies.is_empty() && spec.causality != Causality::Output {
            return Err(illegal("only outputs declare dependencies"));
        }
        let vr = u32::try_from(self.ports.len()).map_err(|_| illegal("too many ports"))?;
        let si = store_index(spec.ty);
        self.slots.push(Slot {
            ty: spec.ty,
            offset: self.store_len[si],
            len,
            causality: spec.causality,
            variability: spec.variability,
        });
        self.store_len[si] += len;
        self.ports.push(Port { vr, ..spec });
        Ok(vr)
    }

    /// All ports in value-reference order.
    pub fn ports(&self) -> &[Port] {
        &self.ports
    }

    /// The storage slot of value reference `vr`, if it exists.
    pub fn slot(&self, vr: u32) -> Option<&Slot> {
        self.slots.get(vr as usize)
    }

    /// All slots, indexed by value reference.
    pub fn slots(&self) -> &[Slot] {
        &self.slots
    }

    /// The port named `name`.
    pub fn by_name(&self, name: &str) -> Option<&Port> {
        self.ports.iter().find(|p| p.name == name)
    }

    /// Number of elements each typed store needs: [real, integer, boolean, string, binary].
    pub fn store_lengths(&self) -> [usize; 5] {
        self.store_len
    }

    /// A stable 64-bit fingerprint of the layout (names, types, causalities, sizes, in VR order).
    /// Start values are not part of it: they may differ between packagings of the same binary.
    pub fn layout_fingerprint(&self) -> u64 {
        // FNV-1a: tiny, deterministic across runs and platforms.
        let mut h: u64 = 0xcbf2_9ce4_8422_2325;
        let mut eat = |bytes: &[u8]| {
            for b in bytes {
                h ^= u64::from(*b);
                h = h.wrapping_mul(0x0000_0100_0000_01b3);
            }
        };
        eat(self.version.as_str().as_bytes());
        for p in &self.ports {
            eat(p.name.as_bytes());
            eat(&[
                0,
                store_index(p.ty) as u8,
                p.causality as u8,
                p.variability as u8,
            ]);
            eat(&(p.len() as u64).to_le_bytes());
        }
        h
    }
}

impl fmt::Display for PortType {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.xml_name(FmiVersion::Fmi2))
    }
}

pub(crate) fn causality_str(c: Causality) -> &'static str {
    c.as_str()
}
pub(crate) fn variability_str(v: Variability) -> &'static str {
    v.as_str()
}
pub(crate) fn initial_str(i: Initial) -> &'static str {
    i.as_str()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn value_references_follow_declaration_and_slots_pack_per_type() {
        let mut l = PortList::new(FmiVersion::Fmi2);
        let a = l
            .add(PortSpec::input("a", Start::Real(vec![0.0]), "a"))
            .unwrap();
        let n = l
            .add(PortSpec::input("n", Start::Integer(vec![0]), "n"))
            .unwrap();
        let b = l
            .add(PortSpec::output("b", Start::Real(vec![1.0]), "b"))
            .unwrap();
        assert_eq!((a, n, b), (0, 1, 2));
        assert_eq!(l.slot(b).unwrap().offset, 1);
        assert_eq!(l.slot(n).unwrap().offset, 0);
        assert_eq!(l.store_lengths(), [2, 1, 0, 0, 0]);
        assert!(l.slot(3).is_none());
    }

    #[test]
    fn illegal_combinations_are_refused_with_the_port_name() {
        let mut l = PortList::new(FmiVersion::Fmi2);
        let e = l
            .add(
                PortSpec::input("k", Start::Integer(vec![0]), "")
                    .variability(Variability::Continuous),
            )
            .unwrap_err();
        assert!(e.to_string().contains("`k`"), "{e}");
        let e = l
            .add(PortSpec::input("s", Start::Real(vec![0.0]), "").array(3))
            .unwrap_err();
        assert!(matches!(e, PortError::Illegal { .. }));
        l.add(PortSpec::input("x", Start::Real(vec![0.0]), ""))
            .unwrap();
        assert_eq!(
            l.add(PortSpec::input("x", Start::Real(vec![0.0]), "")),
            Err(PortError::DuplicateName("x".into()))
        );
        let mut l3 = PortList::new(FmiVersion::Fmi3);
        assert_eq!(l3.ports()[0].name, "time");
        let e = l3
            .add(PortSpec::input("s", Start::Real(vec![0.0; 2]), "").array(3))
            .unwrap_err();
        assert!(e.to_string().contains("3 start value"), "{e}");
    }

    #[test]
    fn fingerprint_ignores_start_values_but_not_layout() {
        let mk = |start: f64, len: usize| {
            let mut l = PortList::new(FmiVersion::Fmi3);
            l.add(PortSpec::input("s", Start::Real(vec![start; len]), "").array(len))
                .unwrap();
            l.layout_fingerprint()
        };
        assert_eq!(mk(0.0, 4), mk(1.0, 4));
        assert_ne!(mk(0.0, 4), mk(0.0, 5));
    }
}
