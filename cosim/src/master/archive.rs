//! Unpacks an `.fmu` into a private directory, refusing entries that would escape it.

use super::MasterError;
use std::io::Read;
use std::path::{Component, Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

static COUNTER: AtomicU64 = AtomicU64::new(0);

/// An unpacked FMU; the directory is removed on drop.
#[derive(Debug)]
pub struct Unpacked {
    /// Directory holding `modelDescription.xml`, `binaries/`, `resources/`.
    pub dir: PathBuf,
}

impl Drop for Unpacked {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.dir);
    }
}

fn io(path: &Path, source: std::io::Error) -> MasterError {
    MasterError::Io {
        path: path.display().to_string(),
        source,
    }
}

/// Unpacks `fmu` under `std::env::temp_dir()`.
pub fn unpack(fmu: &Path) -> Result<Unpacked, MasterError> {
    let file = std::fs::File::open(fmu).map_err(|e| io(fmu, e))?;
    let mut zip = zip::ZipArchive::new(file).map_err(|e| MasterError::Zip {
        path: fmu.display().to_string(),
        source: e,
    })?;
    let dir = std::env::temp_dir().join(format!(
        "agrinav-fmu-{}-{}",
        std::process::id(),
        COUNTER.fetch_add(1, Ordering::Relaxed)
    ));
    std::fs::create_dir_all(&dir).map_err(|e| io(&dir, e))?;
    let out = Unpacked { dir };
    for i in 0..zip.len() {
        let mut entry = zip.by_index(i).map_err(|e| MasterError::Zip {
            path: fmu.display().to_string(),
            source: e,
        })?;
        let name = entry
            .name()
            .map_err(|e| MasterError::Zip {
                path: fmu.display().to_string(),
                source: e,
            })?
            .to_string();
        let rel = Path::new(&name);
        if name.contains('\\')
            || rel
                .components()
                .any(|c| !matches!(c, Component::Normal(_) | Component::CurDir))
        {
            return Err(MasterError::Description(format!(
                "{}: archive entry `{name}` is not a plain relative path",
                fmu.display()
            )));
        }
        let target = out.dir.join(rel);
        if entry.is_dir() {
            std::fs::create_dir_all(&target).map_err(|e| io(&target, e))?;
            continue;
        }
        if let Some(parent) = target.parent() {
            std::fs::create_dir_all(parent).map_err(|e| io(parent, e))?;
        }
        let mut bytes = Vec::with_capacity(entry.size().min(1 << 30) as usize);
        entry.read_to_end(&mut bytes).map_err(|e| io(&target, e))?;
        std::fs::write(&target, bytes).map_err(|e| io(&target, e))?;
    }
    Ok(out)
}
