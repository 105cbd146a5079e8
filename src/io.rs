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

/// Why an output cannot be made, in words (the OS's error alone says too little).
fn reason(e: &std::io::Error) -> String {
    use std::io::ErrorKind as K;
    match e.kind() {
        K::PermissionDenied => "permission denied".into(),
        K::ReadOnlyFilesystem => "the file system is read-only".into(),
        K::StorageFull => "the disk is full".into(),
        _ => e.to_string(),
    }
}

/// The error of an output `what` (`output directory`, `output file`) at `path` given by
/// `flag` that cannot be created: the operation, why, and the fix.
fn refused(flag: &str, what: &str, path: &Path, why: String) -> Error {
    Error::input(
        Path::new("<command line>"),
        flag,
        format!(
            "cannot create {what} '{}': {why}; choose another {flag}",
            path.display()
        ),
    )
}

/// Whether a file can be created in the existing directory `dir`: creates and removes a
/// probe file (registered like a temporary, so an interrupt removes it too).
fn probe_dir(dir: &Path) -> std::io::Result<()> {
    let probe = dir.join(format!(".convpipe-probe-{}", std::process::id()));
    create_registered(&probe)?;
    retire(&probe, None)
}

/// The nearest ancestor of `path` (or `path` itself) that exists, and the component
/// below it that does not.
fn existing_ancestor(path: &Path) -> PathBuf {
    let mut p = path.to_path_buf();
    loop {
        if p.as_os_str().is_empty() {
            return PathBuf::from(".");
        }
        if std::fs::symlink_metadata(&p).is_ok() {
            return p;
        }
        if !p.pop() {
            return PathBuf::from(".");
        }
    }
}

/// Check, before any work, that the directory `dir` (given by `flag`) can be created or
/// written into, without creating it: the first existing ancestor must be a directory
/// that accepts a new file. The error says what is in the way and to choose another
/// `flag`, e.g. `cannot create output directory 'afile': a file of that name exists;
/// choose another --out`.
pub fn check_output_dir(dir: &Path, flag: &str) -> Result<(), Error> {
    let what = "output directory";
    let at = existing_ancestor(dir);
    if !at.is_dir() {
        let why = if at == dir {
            "a file of that name exists".to_string()
        } else {
            format!("'{}' is a file, not a directory", at.display())
        };
        return Err(refused(flag, what, dir, why));
    }
    probe_dir(&at).map_err(|e| {
        let why = if at == dir {
            format!("it cannot be written into ({})", reason(&e))
        } else {
            format!("'{}' cannot be written into ({})", at.display(), reason(&e))
        };
        refused(flag, what, dir, why)
    })
}

/// Check, before any work, that the file `path` (given by `flag`) can be written: it is
/// not a directory, and its directory exists or can be created and accepts a new file
/// (outputs are written to a temporary sibling and renamed, see [`write_atomic`]).
pub fn check_output_file(path: &Path, flag: &str) -> Result<(), Error> {
    let what = "output file";
    if path.is_dir() {
        return Err(refused(
            flag,
            what,
            path,
            "a directory of that name exists".into(),
        ));
    }
    if path.file_name().is_none() {
        return Err(refused(flag, what, path, "it names no file".into()));
    }
    let parent = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    let at = existing_ancestor(parent);
    if !at.is_dir() {
        return Err(refused(
            flag,
            what,
            path,
            format!("'{}' is a file, not a directory", at.display()),
        ));
    }
    probe_dir(&at).map_err(|e| {
        refused(
            flag,
            what,
            path,
            format!("'{}' cannot be written into ({})", at.display(), reason(&e)),
        )
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn temp(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("convpipe-io-{}-{name}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    #[test]
    fn outputs_in_the_way_are_refused_with_the_fix_and_nothing_is_created() {
        let d = temp("check");
        let file = d.join("afile");
        std::fs::write(&file, "x").unwrap();
        let e = check_output_dir(&file, "--out").unwrap_err().to_string();
        assert!(
            e.ends_with(&format!(
                "--out: cannot create output directory '{}': a file of that name exists; choose another --out",
                file.display()
            )),
            "{e}"
        );
        let e = check_output_dir(&file.join("sub/dir"), "--out")
            .unwrap_err()
            .to_string();
        assert!(e.contains("is a file, not a directory"), "{e}");
        let e = check_output_file(&d, "--json").unwrap_err().to_string();
        assert!(e.contains("a directory of that name exists; choose another --json"));
        let e = check_output_file(&file.join("x.png"), "-o")
            .unwrap_err()
            .to_string();
        assert!(e.contains("is a file, not a directory"), "{e}");
        // What can be made passes, and nothing is made.
        check_output_dir(&d.join("new/deeper"), "--out").unwrap();
        check_output_file(&d.join("new/x.png"), "-o").unwrap();
        check_output_file(&file, "-o").unwrap();
        let left: Vec<_> = std::fs::read_dir(&d).unwrap().flatten().collect();
        assert_eq!(left.len(), 1, "{left:?}");
    }
}
