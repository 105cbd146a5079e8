//! `convpipe stability` (placeholder).

use std::path::PathBuf;

/// Arguments of `convpipe stability`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Input file.
    pub input: PathBuf,
}

/// Run it; returns the exit code.
pub fn run(_args: Args) -> Result<i32, convpipe::Error> {
    Ok(0)
}
