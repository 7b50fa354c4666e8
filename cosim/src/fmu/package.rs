//! Writes an `.fmu`: a zip with `modelDescription.xml`, `binaries/<platform>/<id>.so` and
//! optional `resources/` files. Entries are deflated, in a fixed order, with a fixed timestamp,
//! so the same inputs give the same bytes.

use super::ports::FmiVersion;
use std::io::Write;
use std::path::Path;

/// Why an FMU could not be written.
#[derive(Debug, thiserror::Error)]
pub enum PackageError {
    /// Reading the shared library or writing the zip failed.
    #[error("{path}: {source}")]
    Io {
        /// File involved.
        path: String,
        /// Cause.
        source: std::io::Error,
    },
    /// The zip writer failed.
    #[error("zip: {0}")]
    Zip(#[from] zip::result::ZipError),
}

/// Contents of one FMU archive.
#[derive(Debug, Clone)]
pub struct FmuContents<'a> {
    /// FMI version (selects the platform folder).
    pub version: FmiVersion,
    /// `modelIdentifier`: the library's basename inside the archive.
    pub model_identifier: &'a str,
    /// The modelDescription.xml text.
    pub model_description: &'a str,
    /// The shared library bytes.
    pub library: &'a [u8],
    /// Extra files under `resources/` (name, bytes).
    pub resources: Vec<(String, Vec<u8>)>,
}

/// Builds the archive in memory.
pub fn fmu_bytes(c: &FmuContents<'_>) -> Result<Vec<u8>, PackageError> {
    let mut zw = zip::ZipWriter::new(std::io::Cursor::new(Vec::new()));
    let opts = zip::write::SimpleFileOptions::default()
        .compression_method(zip::CompressionMethod::Deflated)
        .last_modified_time(zip::DateTime::default())
        .unix_permissions(0o644);
    zw.start_file("modelDescription.xml", opts)?;
    zw.write_all(c.model_description.as_bytes())
        .map_err(|source| PackageError::Io {
            path: "modelDescription.xml".into(),
            source,
        })?;
    let lib = format!(
        "binaries/{}/{}.so",
        c.version.platform_dir(),
        c.model_identifier
    );
    zw.start_file(lib.as_str(), opts.unix_permissions(0o755))?;
    zw.write_all(c.library).map_err(|source| PackageError::Io {
        path: lib.clone(),
        source,
    })?;
    for (name, bytes) in &c.resources {
        let path = format!("resources/{name}");
        zw.start_file(path.as_str(), opts)?;
        zw.write_all(bytes).map_err(|source| PackageError::Io {
            path: path.clone(),
            source,
        })?;
    }
    Ok(zw.finish()?.into_inner())
}

/// Builds the archive and writes it to `out`.
pub fn write_fmu(out: &Path, c: &FmuContents<'_>) -> Result<(), PackageError> {
    let bytes = fmu_bytes(c)?;
    std::fs::write(out, bytes).map_err(|source| PackageError::Io {
        path: out.display().to_string(),
        source,
    })
}
