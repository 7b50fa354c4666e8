//! `modelDescription.xml` for FMI 2.0 and 3.0 Co-Simulation, written with quick-xml from the same
//! [`PortList`] the shell dispatches through.
//!
//! Rules followed (fmpy's and fmutool's validators enforce them, see the FMI reference notes):
//! XSD element order; no `initial` on inputs; start values on inputs and exact/approx variables,
//! none on calculated ones; every unit declared in `UnitDefinitions`; every output listed exactly
//! once in `ModelStructure` with explicit `dependencies`; `InitialUnknowns` exactly the outputs
//! with initial approx/calculated; FMI 3 Binary/String start values as `<Start value=.../>` children
//! and arrays with a `<Dimension start=N/>`.

use super::instance::LOG_CATEGORIES;
use super::ports::{
    Causality, FmiVersion, Initial, Port, PortList, PortType, Start, causality_str, initial_str,
    variability_str,
};
use quick_xml::Writer;
use quick_xml::events::{BytesDecl, BytesEnd, BytesStart, Event};

/// What the XML says beyond the ports.
#[derive(Debug, Clone, PartialEq)]
pub struct XmlOptions {
    /// `modelName`.
    pub model_name: String,
    /// `modelIdentifier` (the shared library's basename).
    pub model_identifier: String,
    /// `guid` / `instantiationToken`.
    pub token: String,
    /// `description`.
    pub description: String,
    /// `generationTool`.
    pub generation_tool: String,
    /// `DefaultExperiment stepSize`.
    pub default_step_s: f64,
    /// `DefaultExperiment stopTime`.
    pub default_stop_s: f64,
}

/// Formats a double as xs:double (shortest round-trip form; `INF`, `-INF`, `NaN`).
pub fn xs_double(x: f64) -> String {
    if x.is_nan() {
        "NaN".into()
    } else if x == f64::INFINITY {
        "INF".into()
    } else if x == f64::NEG_INFINITY {
        "-INF".into()
    } else {
        format!("{x:?}")
    }
}

fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

fn start_attr(start: &Start) -> Option<String> {
    let join = |v: Vec<String>| v.join(" ");
    match start {
        Start::None | Start::String(_) | Start::Binary(_) => None,
        Start::Real(v) => Some(join(v.iter().map(|x| xs_double(*x)).collect())),
        Start::Integer(v) => Some(join(v.iter().map(|x| x.to_string()).collect())),
        Start::Boolean(v) => Some(join(v.iter().map(|x| x.to_string()).collect())),
    }
}

type W = Writer<Vec<u8>>;

fn write(w: &mut W, ev: Event<'_>) {
    // Writing into a Vec cannot fail.
    w.write_event(ev).expect("in-memory XML write");
}

/// The units the ports use, sorted, each once.
fn units(ports: &PortList) -> Vec<&'static str> {
    let mut u: Vec<&'static str> = ports.ports().iter().filter_map(|p| p.unit).collect();
    u.sort_unstable();
    u.dedup();
    u
}

fn push_common(e: &mut BytesStart<'_>, p: &Port) {
    e.push_attribute(("name", p.name.as_str()));
    e.push_attribute(("valueReference", p.vr.to_string().as_str()));
    if !p.description.is_empty() {
        e.push_attribute(("description", p.description.as_str()));
    }
    e.push_attribute(("causality", causality_str(p.causality)));
    e.push_attribute(("variability", variability_str(p.variability)));
    if let Some(i) = p.initial {
        e.push_attribute(("initial", initial_str(i)));
    }
}

/// Whether FMI lists this port among the initial unknowns.
fn is_initial_unknown(p: &Port) -> bool {
    match p.causality {
        Causality::Output => matches!(
            p.initial,
            Some(Initial::Calculated | Initial::Approx) | None
        ),
        Causality::CalculatedParameter => true,
        _ => false,
    }
}

fn deps_attr(deps: &[u32], version: FmiVersion) -> String {
    deps.iter()
        .map(|vr| match version {
            // FMI 2: 1-based index into ModelVariables; our VR is the 0-based position.
            FmiVersion::Fmi2 => (vr + 1).to_string(),
            FmiVersion::Fmi3 => vr.to_string(),
        })
        .collect::<Vec<_>>()
        .join(" ")
}

/// Writes the whole document.
pub fn model_description(ports: &PortList, opts: &XmlOptions) -> String {
    let version = ports.version();
    let mut w = Writer::new_with_indent(Vec::new(), b' ', 2);
    write(
        &mut w,
        Event::Decl(BytesDecl::new("1.0", Some("UTF-8"), None)),
    );
    let mut root = BytesStart::new("fmiModelDescription");
    root.push_attribute(("fmiVersion", version.as_str()));
    root.push_attribute(("modelName", opts.model_name.as_str()));
    match version {
        FmiVersion::Fmi2 => root.push_attribute(("guid", opts.token.as_str())),
        FmiVersion::Fmi3 => root.push_attribute(("instantiationToken", opts.token.as_str())),
    }
    root.push_attribute(("description", opts.description.as_str()));
    root.push_attribute(("generationTool", opts.generation_tool.as_str()));
    root.push_attribute(("variableNamingConvention", "structured"));
    if version == FmiVersion::Fmi2 {
        root.push_attribute(("numberOfEventIndicators", "0"));
    }
    write(&mut w, Event::Start(root));

    let mut cs = BytesStart::new("CoSimulation");
    cs.push_attribute(("modelIdentifier", opts.model_identifier.as_str()));
    cs.push_attribute(("canHandleVariableCommunicationStepSize", "true"));
    match version {
        FmiVersion::Fmi2 => {
            cs.push_attribute(("canGetAndSetFMUstate", "true"));
            cs.push_attribute(("canSerializeFMUstate", "true"));
            cs.push_attribute(("canNotUseMemoryManagementFunctions", "true"));
        }
        FmiVersion::Fmi3 => {
            cs.push_attribute(("canGetAndSetFMUState", "true"));
            cs.push_attribute(("canSerializeFMUState", "true"));
            cs.push_attribute(("hasEventMode", "false"));
        }
    }
    write(&mut w, Event::Empty(cs));

    let units = units(ports);
    if !units.is_empty() {
        write(&mut w, Event::Start(BytesStart::new("UnitDefinitions")));
        for u in units {
            let mut e = BytesStart::new("Unit");
            e.push_attribute(("name", u));
            write(&mut w, Event::Empty(e));
        }
        write(&mut w, Event::End(BytesEnd::new("UnitDefinitions")));
    }

    write(&mut w, Event::Start(BytesStart::new("LogCategories")));
    for (name, desc) in LOG_CATEGORIES {
        let mut e = BytesStart::new("Category");
        e.push_attribute(("name", name));
        e.push_attribute(("description", desc));
        write(&mut w, Event::Empty(e));
    }
    write(&mut w, Event::End(BytesEnd::new("LogCategories")));

    let mut de = BytesStart::new("DefaultExperiment");
    de.push_attribute(("startTime", "0.0"));
    de.push_attribute(("stopTime", xs_double(opts.default_stop_s).as_str()));
    de.push_attribute(("stepSize", xs_double(opts.default_step_s).as_str()));
    write(&mut w, Event::Empty(de));

    write(&mut w, Event::Start(BytesStart::new("ModelVariables")));
    for p in ports.ports() {
        match version {
            FmiVersion::Fmi2 => write_var2(&mut w, p),
            FmiVersion::Fmi3 => write_var3(&mut w, p),
        }
    }
    write(&mut w, Event::End(BytesEnd::new("ModelVariables")));

    write(&mut w, Event::Start(BytesStart::new("ModelStructure")));
    let outputs: Vec<&Port> = ports
        .ports()
        .iter()
        .filter(|p| p.causality == Causality::Output)
        .collect();
    let initial: Vec<&Port> = ports
        .ports()
        .iter()
        .filter(|p| is_initial_unknown(p))
        .collect();
    match version {
        FmiVersion::Fmi2 => {
            if !outputs.is_empty() {
                write(&mut w, Event::Start(BytesStart::new("Outputs")));
                for p in &outputs {
                    let mut e = BytesStart::new("Unknown");
                    e.push_attribute(("index", (p.vr + 1).to_string().as_str()));
                    e.push_attribute((
                        "dependencies",
                        deps_attr(&p.dependencies, version).as_str(),
                    ));
                    write(&mut w, Event::Empty(e));
                }
                write(&mut w, Event::End(BytesEnd::new("Outputs")));
            }
            if !initial.is_empty() {
                write(&mut w, Event::Start(BytesStart::new("InitialUnknowns")));
                for p in &initial {
                    let mut e = BytesStart::new("Unknown");
                    e.push_attribute(("index", (p.vr + 1).to_string().as_str()));
                    write(&mut w, Event::Empty(e));
                }
                write(&mut w, Event::End(BytesEnd::new("InitialUnknowns")));
            }
        }
        FmiVersion::Fmi3 => {
            for p in &outputs {
                let mut e = BytesStart::new("Output");
                e.push_attribute(("valueReference", p.vr.to_string().as_str()));
                e.push_attribute(("dependencies", deps_attr(&p.dependencies, version).as_str()));
                write(&mut w, Event::Empty(e));
            }
            for p in &initial {
                let mut e = BytesStart::new("InitialUnknown");
                e.push_attribute(("valueReference", p.vr.to_string().as_str()));
                write(&mut w, Event::Empty(e));
            }
        }
    }
    write(&mut w, Event::End(BytesEnd::new("ModelStructure")));
    write(&mut w, Event::End(BytesEnd::new("fmiModelDescription")));
    let mut out = String::from_utf8(w.into_inner()).expect("quick-xml writes UTF-8");
    out.push('\n');
    out
}

fn write_var2(w: &mut W, p: &Port) {
    let mut sv = BytesStart::new("ScalarVariable");
    push_common(&mut sv, p);
    write(w, Event::Start(sv));
    let mut t = BytesStart::new(p.ty.xml_name(FmiVersion::Fmi2));
    match &p.start {
        Start::String(s) => t.push_attribute(("start", s.as_str())),
        other => {
            if let Some(s) = start_attr(other) {
                t.push_attribute(("start", s.as_str()));
            }
        }
    }
    if let Some(u) = p.unit {
        t.push_attribute(("unit", u));
    }
    write(w, Event::Empty(t));
    write(w, Event::End(BytesEnd::new("ScalarVariable")));
}

fn write_var3(w: &mut W, p: &Port) {
    let tag = p.ty.xml_name(FmiVersion::Fmi3);
    let mut e = BytesStart::new(tag);
    push_common(&mut e, p);
    if let Some(s) = start_attr(&p.start) {
        e.push_attribute(("start", s.as_str()));
    }
    if let Some(u) = p.unit {
        e.push_attribute(("unit", u));
    }
    if let Some(m) = p.mime_type {
        e.push_attribute(("mimeType", m));
    }
    let child_start = match &p.start {
        Start::String(s) => Some(s.clone()),
        Start::Binary(b) => Some(hex(b)),
        _ => None,
    };
    if child_start.is_none() && p.dimension.is_none() {
        write(w, Event::Empty(e));
        return;
    }
    write(w, Event::Start(e));
    if let Some(n) = p.dimension {
        let mut d = BytesStart::new("Dimension");
        d.push_attribute(("start", n.to_string().as_str()));
        write(w, Event::Empty(d));
    }
    if let Some(v) = child_start {
        let mut s = BytesStart::new("Start");
        s.push_attribute(("value", v.as_str()));
        write(w, Event::Empty(s));
    }
    write(w, Event::End(BytesEnd::new(tag)));
}

/// True when the port's type has a `start` attribute form in FMI 3 (not Binary/String).
pub fn has_start_attribute(ty: PortType) -> bool {
    !matches!(ty, PortType::String | PortType::Binary)
}

#[cfg(test)]
mod tests {
    use super::super::ports::{PortSpec, Variability};
    use super::*;

    fn opts() -> XmlOptions {
        XmlOptions {
            model_name: "t".into(),
            model_identifier: "t".into(),
            token: "{t}".into(),
            description: "d & <x>".into(),
            generation_tool: "test".into(),
            default_step_s: 0.1,
            default_stop_s: 1.0,
        }
    }

    #[test]
    fn fmi2_document_has_outputs_with_one_based_dependencies_and_escapes_text() {
        let mut l = PortList::new(FmiVersion::Fmi2);
        let u = l
            .add(PortSpec::input("u", Start::Real(vec![0.0]), ""))
            .unwrap();
        l.add(
            PortSpec::output("y", Start::None, "")
                .initial(Some(Initial::Calculated))
                .depends_on(vec![u]),
        )
        .unwrap();
        l.add(PortSpec::parameter(
            "cfg",
            Variability::Fixed,
            Start::String("a = \"b\"".into()),
            "",
        ))
        .unwrap();
        let x = model_description(&l, &opts());
        let doc = roxmltree::Document::parse(&x).unwrap();
        let unknown = doc
            .descendants()
            .find(|n| n.has_tag_name("Unknown"))
            .unwrap();
        assert_eq!(unknown.attribute("index"), Some("2"));
        assert_eq!(unknown.attribute("dependencies"), Some("1"));
        assert_eq!(doc.root_element().attribute("description"), Some("d & <x>"));
        let s = doc
            .descendants()
            .find(|n| n.has_tag_name("String"))
            .unwrap();
        assert_eq!(s.attribute("start"), Some("a = \"b\""));
        assert!(doc.descendants().any(|n| n.has_tag_name("InitialUnknowns")));
    }

    #[test]
    fn fmi3_arrays_get_a_dimension_and_binary_a_start_child() {
        let mut l = PortList::new(FmiVersion::Fmi3);
        l.add(PortSpec::input("s", Start::Real(vec![1.5, f64::INFINITY]), "").array(2))
            .unwrap();
        l.add(
            PortSpec::input("img", Start::Binary(vec![0xab]), "").mime("application/octet-stream"),
        )
        .unwrap();
        let x = model_description(&l, &opts());
        let doc = roxmltree::Document::parse(&x).unwrap();
        let s = doc
            .descendants()
            .find(|n| n.has_tag_name("Float64") && n.attribute("name") == Some("s"))
            .unwrap();
        assert_eq!(s.tag_name().name(), "Float64");
        assert_eq!(s.attribute("start"), Some("1.5 INF"));
        assert_eq!(
            s.children()
                .find(|n| n.has_tag_name("Dimension"))
                .unwrap()
                .attribute("start"),
            Some("2")
        );
        let b = doc
            .descendants()
            .find(|n| n.has_tag_name("Binary"))
            .unwrap();
        assert_eq!(b.attribute("start"), None);
        assert_eq!(
            b.children()
                .find(|n| n.has_tag_name("Start"))
                .unwrap()
                .attribute("value"),
            Some("ab")
        );
        assert_eq!(
            doc.root_element().attribute("instantiationToken"),
            Some("{t}")
        );
    }
}
