//! Reads the parts of a `modelDescription.xml` (FMI 2.0 or 3.0) a co-simulation master needs.
//! Tolerant: unknown elements and attributes are ignored (third-party FMUs carry many).

use super::MasterError;

/// FMI major version of an imported FMU.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Version {
    /// FMI 2.0.
    V2,
    /// FMI 3.0.
    V3,
}

/// Value type of an imported variable.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum VarType {
    /// FMI 2 Real / FMI 3 Float64 (also Float32 read as f64 is not supported: refused).
    Real,
    /// FMI 2 Integer / FMI 3 Int32 (FMI 2 Enumeration is read as Integer).
    Integer,
    /// Boolean.
    Boolean,
    /// String.
    String,
    /// FMI 3 Binary.
    Binary,
}

/// One variable.
#[derive(Debug, Clone, PartialEq)]
pub struct Variable {
    /// Name.
    pub name: String,
    /// Value reference.
    pub vr: u32,
    /// Type.
    pub ty: VarType,
    /// `causality` (FMI default `local`).
    pub causality: String,
    /// Number of elements (FMI 3 arrays with a fixed `Dimension start`; 1 otherwise).
    pub len: usize,
    /// Raw `start` text, if any.
    pub start: Option<String>,
}

/// What the master uses from a model description.
#[derive(Debug, Clone, PartialEq)]
pub struct ModelDescription {
    /// FMI version.
    pub version: Version,
    /// `modelName`.
    pub model_name: String,
    /// `guid` / `instantiationToken`.
    pub token: String,
    /// `CoSimulation/@modelIdentifier`.
    pub model_identifier: String,
    /// `needsExecutionTool` (pythonfmu FMUs set it: they need libpython in the process).
    pub needs_execution_tool: bool,
    /// `canHandleVariableCommunicationStepSize`.
    pub variable_step: bool,
    /// `DefaultExperiment/@stepSize`.
    pub default_step_s: Option<f64>,
    /// Variables in document order.
    pub variables: Vec<Variable>,
}

impl ModelDescription {
    /// The variable named `name`.
    pub fn variable(&self, name: &str) -> Option<&Variable> {
        self.variables.iter().find(|v| v.name == name)
    }
}

fn bad(what: impl Into<String>) -> MasterError {
    MasterError::Description(what.into())
}

fn truthy(v: Option<&str>) -> bool {
    matches!(v, Some("true") | Some("1"))
}

/// Parses a model description.
pub fn parse(text: &str) -> Result<ModelDescription, MasterError> {
    let doc = roxmltree::Document::parse(text).map_err(|e| bad(format!("XML: {e}")))?;
    let root = doc.root_element();
    if root.tag_name().name() != "fmiModelDescription" {
        return Err(bad("root element is not fmiModelDescription"));
    }
    let fmi_version = root
        .attribute("fmiVersion")
        .ok_or_else(|| bad("fmiVersion missing"))?;
    let version = if fmi_version.starts_with("2.") {
        Version::V2
    } else if fmi_version.starts_with("3.") {
        Version::V3
    } else {
        return Err(bad(format!("fmiVersion {fmi_version} is not supported")));
    };
    let token = match version {
        Version::V2 => root.attribute("guid"),
        Version::V3 => root.attribute("instantiationToken"),
    }
    .ok_or_else(|| bad("guid / instantiationToken missing"))?
    .to_string();
    let cs = root
        .children()
        .find(|n| n.has_tag_name("CoSimulation"))
        .ok_or_else(|| bad("no CoSimulation element: not a co-simulation FMU"))?;
    let model_identifier = cs
        .attribute("modelIdentifier")
        .ok_or_else(|| bad("CoSimulation/@modelIdentifier missing"))?
        .to_string();
    let default_step_s = root
        .children()
        .find(|n| n.has_tag_name("DefaultExperiment"))
        .and_then(|n| n.attribute("stepSize"))
        .and_then(|s| s.parse().ok());
    let mv = root
        .children()
        .find(|n| n.has_tag_name("ModelVariables"))
        .ok_or_else(|| bad("ModelVariables missing"))?;
    let mut variables = Vec::new();
    for node in mv.children().filter(|n| n.is_element()) {
        let (ty_node, ty_name) = match version {
            Version::V2 => {
                if !node.has_tag_name("ScalarVariable") {
                    continue;
                }
                let t = node
                    .children()
                    .find(|n| n.is_element())
                    .ok_or_else(|| bad("ScalarVariable without a type element"))?;
                (t, t.tag_name().name())
            }
            Version::V3 => (node, node.tag_name().name()),
        };
        let ty = match (version, ty_name) {
            (Version::V2, "Real") | (Version::V3, "Float64") => VarType::Real,
            (Version::V2, "Integer" | "Enumeration") | (Version::V3, "Int32") => VarType::Integer,
            (_, "Boolean") => VarType::Boolean,
            (_, "String") => VarType::String,
            (Version::V3, "Binary") => VarType::Binary,
            // Types this master does not exchange: skipped, and refused if connected.
            _ => continue,
        };
        let name = node
            .attribute("name")
            .ok_or_else(|| bad("variable without a name"))?
            .to_string();
        let vr = node
            .attribute("valueReference")
            .and_then(|v| v.parse().ok())
            .ok_or_else(|| bad(format!("`{name}`: valueReference missing or not a number")))?;
        let mut len = 1usize;
        for d in node.children().filter(|n| n.has_tag_name("Dimension")) {
            let n: usize = d
                .attribute("start")
                .and_then(|s| s.parse().ok())
                .ok_or_else(|| bad(format!("`{name}`: only fixed Dimension start is supported")))?;
            len *= n;
        }
        let start = ty_node.attribute("start").map(str::to_string).or_else(|| {
            ty_node
                .children()
                .find(|n| n.has_tag_name("Start"))
                .and_then(|n| n.attribute("value"))
                .map(str::to_string)
        });
        variables.push(Variable {
            name,
            vr,
            ty,
            causality: node.attribute("causality").unwrap_or("local").to_string(),
            len,
            start,
        });
    }
    Ok(ModelDescription {
        version,
        model_name: root.attribute("modelName").unwrap_or("").to_string(),
        token,
        model_identifier,
        needs_execution_tool: truthy(cs.attribute("needsExecutionTool")),
        variable_step: truthy(cs.attribute("canHandleVariableCommunicationStepSize")),
        default_step_s,
        variables,
    })
}
