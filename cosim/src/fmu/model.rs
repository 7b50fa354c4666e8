//! What a model provides to the FMI shells: its ports and its equations. Nothing FMI-specific
//! (states, callbacks, C types) lives in a model; [`super::instance`] and the per-version shells
//! handle that once for every model.

use super::ports::{FmiVersion, PortError, PortList};
use super::values::{ByteReader, ByteWriter, StateError, Values};

/// Why a model refused a call. The shell turns it into `fmi2Error`/`fmi3Error` plus a log line.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ModelError {
    /// The communication step size cannot be taken.
    #[error("step size {h_s} s refused: {reason}")]
    StepSize {
        /// Requested step (s).
        h_s: f64,
        /// Why.
        reason: String,
    },
    /// A parameter value (or the configuration it builds) is invalid.
    #[error("parameter: {0}")]
    Parameter(String),
    /// An input value is unusable (e.g. an OSMP pointer without a size).
    #[error("input: {0}")]
    Input(String),
    /// The port list could not be built.
    #[error(transparent)]
    Ports(#[from] PortError),
    /// A serialised state could not be restored.
    #[error(transparent)]
    State(#[from] StateError),
}

/// A co-simulation model the shells can export.
pub trait Model: Sized + Send + 'static {
    /// The packaging choices that change the port list (beam count, obstacle count, ...).
    type Layout: Clone + Send + PartialEq + std::fmt::Debug;

    /// `modelName` and the first field of the instantiation token.
    const MODEL_NAME: &'static str;

    /// Encodes a layout into the token (no `:`), e.g. `b720-k8`.
    fn encode_layout(layout: &Self::Layout) -> String;
    /// Decodes what [`Model::encode_layout`] wrote.
    fn decode_layout(text: &str) -> Option<Self::Layout>;

    /// The model's ports for `version` and `layout`.
    fn ports(version: FmiVersion, layout: &Self::Layout) -> Result<PortList, ModelError>;

    /// A fresh model; `values` holds the start values.
    fn new(
        version: FmiVersion,
        layout: &Self::Layout,
        ports: &PortList,
        values: &Values,
    ) -> Result<Self, ModelError>;

    /// End of initialisation mode: apply parameters, compute initial outputs.
    fn initialize(&mut self, values: &mut Values) -> Result<(), ModelError>;

    /// One communication step from `t_s` to `t_s + h_s`: read inputs from `values`, write outputs.
    fn do_step(&mut self, t_s: f64, h_s: f64, values: &mut Values) -> Result<(), ModelError>;

    /// A tunable parameter changed between steps; re-apply parameters.
    fn parameters_changed(&mut self, values: &mut Values) -> Result<(), ModelError>;

    /// Appends the model's internal state (not the port values; the shell saves those).
    fn save_state(&self, w: &mut ByteWriter);

    /// Restores what [`Model::save_state`] wrote, reading only its own bytes. `values` are the
    /// restored port values; the model may rewrite outputs that point into itself (OSMP
    /// addresses of buffers the restored model owns).
    fn restore_state(
        &mut self,
        r: &mut ByteReader<'_>,
        values: &mut Values,
    ) -> Result<(), ModelError>;
}

/// The instantiation token (FMI 2 `guid`) of `layout`: model, version, layout, fingerprint.
pub fn instantiation_token<M: Model>(
    version: FmiVersion,
    layout: &M::Layout,
) -> Result<String, ModelError> {
    let ports = M::ports(version, layout)?;
    Ok(format!(
        "{{{}:{}:{}:{:016x}}}",
        M::MODEL_NAME,
        version.as_str(),
        M::encode_layout(layout),
        ports.layout_fingerprint()
    ))
}

/// Decodes a token, rebuilds the port list and checks the fingerprint, so that an FMU whose XML
/// and binary came from different builds fails at instantiation instead of misreading values.
pub fn layout_from_token<M: Model>(
    version: FmiVersion,
    token: &str,
) -> Result<(M::Layout, PortList), String> {
    let inner = token
        .strip_prefix('{')
        .and_then(|t| t.strip_suffix('}'))
        .ok_or_else(|| format!("instantiation token `{token}` is not `{{...}}`"))?;
    let parts: Vec<&str> = inner.split(':').collect();
    let [model, ver, layout, fp] = parts.as_slice() else {
        return Err(format!("instantiation token `{token}` has no 4 fields"));
    };
    if *model != M::MODEL_NAME {
        return Err(format!(
            "instantiation token names model `{model}`, this binary is `{}`",
            M::MODEL_NAME
        ));
    }
    if *ver != version.as_str() {
        return Err(format!(
            "instantiation token is for FMI {ver}, called through FMI {}",
            version.as_str()
        ));
    }
    let layout = M::decode_layout(layout)
        .ok_or_else(|| format!("instantiation token layout `{layout}` not understood"))?;
    let ports = M::ports(version, &layout).map_err(|e| e.to_string())?;
    let ours = format!("{:016x}", ports.layout_fingerprint());
    if *fp != ours {
        return Err(format!(
            "instantiation token fingerprint {fp} differs from this binary's {ours}: \
             modelDescription.xml and binary come from different builds"
        ));
    }
    Ok((layout, ports))
}

/// What a packaged model says about itself beyond its ports.
#[derive(Debug, Clone)]
pub struct Packaging<'a> {
    /// `modelName`.
    pub model_name: &'a str,
    /// `modelIdentifier`: the library's basename in `binaries/<platform>/`.
    pub model_identifier: &'a str,
    /// `description`.
    pub description: String,
    /// `DefaultExperiment` step size (s).
    pub default_step_s: f64,
}

/// `modelDescription.xml` of model `M` for `version` and `layout`.
pub fn model_description_of<M: Model>(
    version: FmiVersion,
    layout: &M::Layout,
    pkg: &Packaging<'_>,
) -> Result<String, ModelError> {
    let ports = M::ports(version, layout)?;
    let opts = super::model_description::XmlOptions {
        model_name: pkg.model_name.into(),
        model_identifier: pkg.model_identifier.into(),
        token: instantiation_token::<M>(version, layout)?,
        description: pkg.description.clone(),
        generation_tool: format!("agrinav {}", env!("CARGO_PKG_VERSION")),
        default_step_s: pkg.default_step_s,
        default_stop_s: 10.0,
    };
    Ok(super::model_description::model_description(&ports, &opts))
}

/// Why an FMU could not be packaged.
#[derive(Debug, thiserror::Error)]
pub enum BuildError {
    /// The layout is out of range.
    #[error(transparent)]
    Model(#[from] ModelError),
    /// Writing the archive failed.
    #[error(transparent)]
    Package(#[from] super::package::PackageError),
}

/// The whole `.fmu` archive of model `M` around `library` (its cdylib's bytes).
pub fn fmu_archive_of<M: Model>(
    version: FmiVersion,
    layout: &M::Layout,
    pkg: &Packaging<'_>,
    library: &[u8],
) -> Result<Vec<u8>, BuildError> {
    let xml = model_description_of::<M>(version, layout, pkg)?;
    Ok(super::package::fmu_bytes(&super::package::FmuContents {
        version,
        model_identifier: pkg.model_identifier,
        model_description: &xml,
        library,
        resources: Vec::new(),
    })?)
}
