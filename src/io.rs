//! Atomic output: every file is written to a temporary sibling and renamed into place, so
//! a failed or interrupted run never leaves a half-written file under the user's name.
//! Temporaries are registered while they exist, so that an interrupt (SIGINT) can remove
//! them before the process exits: see [`remove_temporaries_and_exit`].

use crate::Error;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::Mutex;

/// Temporaries that exist now. Creating, renaming and removing one happen under this lock,
/// so the interrupt handler never races a writer between `create` and `rename`.
static TEMPORARIES: Mutex<Vec<PathBuf>> = Mutex::new(Vec::new());

/// The temporary sibling a file is written to before the rename.
fn temp_path(path: &Path) -> PathBuf {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "out".into());
    path.with_file_name(format!(".{name}.convpipe-tmp-{}", std::process::id()))
}

fn registry() -> std::sync::MutexGuard<'static, Vec<PathBuf>> {
    TEMPORARIES.lock().unwrap_or_else(|p| p.into_inner())
}

/// Create `tmp` and register it, atomically with respect to the interrupt handler.
fn create_registered(tmp: &Path) -> std::io::Result<std::fs::File> {
    let mut reg = registry();
    let f = std::fs::File::create(tmp)?;
    reg.push(tmp.to_path_buf());
    Ok(f)
}

/// Rename (`to = Some`) or remove `tmp`, and forget it.
fn retire(tmp: &Path, to: Option<&Path>) -> std::io::Result<()> {
    let mut reg = registry();
    let r = match to {
        Some(path) => std::fs::rename(tmp, path),
        None => std::fs::remove_file(tmp),
    };
    if let Some(i) = reg.iter().position(|p| p == tmp) {
        reg.swap_remove(i);
    }
    r
}

/// Remove every registered temporary and exit with `code` (130 after SIGINT). Holds the
/// registry's lock until the exit, so no writer creates or renames a file meanwhile.
pub fn remove_temporaries_and_exit(code: i32) -> ! {
    let reg = registry();
    for p in reg.iter() {
        let _ = std::fs::remove_file(p);
    }
    std::process::exit(code)
}

/// Write `path` atomically with whatever `fill` writes.
pub fn write_atomic(
    path: &Path,
    fill: impl FnOnce(&mut dyn Write) -> std::io::Result<()>,
) -> Result<(), Error> {
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    }
    let tmp = temp_path(path);
    let result = (|| {
        let f = create_registered(&tmp)?;
        let mut w = std::io::BufWriter::new(f);
        fill(&mut w)?;
        let f = w.into_inner().map_err(|e| e.into_error())?;
        f.sync_all()?;
        drop(f);
        retire(&tmp, Some(path))
    })();
    if let Err(e) = result {
        let _ = retire(&tmp, None);
        return Err(Error::io(path, e));
    }
    Ok(())
}

/// Write bytes atomically.
pub fn write_bytes(path: &Path, bytes: &[u8]) -> Result<(), Error> {
    write_atomic(path, |w| w.write_all(bytes))
}
