//! `convpipe render` (placeholder).

use std::path::PathBuf;

/// Arguments of `convpipe render`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// The scene file.
    pub scene: PathBuf,
}

/// Run it; returns the exit code.
pub fn run(_args: Args) -> Result<i32, convpipe::Error> {
    Ok(0)
}
