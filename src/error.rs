//! The errors users see: one line naming the file, the field and what to do.

use std::path::{Path, PathBuf};

/// Every failure convpipe reports. Input errors exit with code 2.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// Bad input: a malformed or invalid file, or an impossible option.
    #[error("{}: {}{}", file.display(), if field.is_empty() { String::new() } else { format!("{field}: ") }, message)]
    Input {
        /// The file (or `<command line>`).
        file: PathBuf,
        /// The TOML path of the field, e.g. `primitive[3].radius`; empty when not one field.
        field: String,
        /// What is wrong.
        message: String,
    },
    /// Reading or writing a file failed.
    #[error("{}: {source}", file.display())]
    Io {
        /// The file that could not be read or written.
        file: PathBuf,
        /// The operating system's error.
        #[source]
        source: std::io::Error,
    },
}

impl Error {
    /// An input error at `field` of `file`.
    pub fn input(file: &Path, field: impl Into<String>, message: impl Into<String>) -> Self {
        Error::Input {
            file: file.to_path_buf(),
            field: field.into(),
            message: message.into(),
        }
    }

    /// An I/O error on `file`.
    pub fn io(file: &Path, source: std::io::Error) -> Self {
        Error::Io {
            file: file.to_path_buf(),
            source,
        }
    }

    /// The process exit code this error maps to.
    pub fn exit_code(&self) -> i32 {
        match self {
            Error::Input { .. } => 2,
            Error::Io { .. } => 2,
        }
    }
}
