//! `convpipe ranges`: per datapath, the range the float model needs, the integer bits
//! that takes, and the given configuration's overflows.

use convpipe::Error;
use convpipe::explore::analyze;
use std::path::PathBuf;

/// Arguments of `convpipe ranges`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// The scene file.
    pub scene: PathBuf,
    /// The configuration whose overflows are counted.
    #[arg(long = "hw", default_value = "hw_model/default.toml")]
    pub hw: PathBuf,
    /// Integer bits added to what the range probe needed.
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(i32).range(0..=16))]
    pub margin: i32,
    /// The report as JSON too.
    #[arg(long)]
    pub json: Option<PathBuf>,
    #[command(flatten)]
    pub size: super::args::SizeArgs,
}

/// Run it; returns the exit code.
pub fn run(args: Args) -> Result<i32, Error> {
    if let Some(p) = &args.json {
        convpipe::io::check_output_file(p, "--json")?;
    }
    let scene = args.size.load(&args.scene)?;
    let loaded = super::args::load_config(&args.hw)?;
    let report = analyze(&scene, &loaded.config, &loaded.source, args.margin)?;
    out!("{}", report.table());
    if let Some(p) = &args.json {
        super::args::write_json(p, &report)?;
    }
    Ok(0)
}
