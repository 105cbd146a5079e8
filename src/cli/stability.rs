//! `convpipe stability`: run the stress suite and write its table (Markdown).
//!
//! Exit codes: 0 when every scene ran (whatever it measured), 1 when a scene errored or
//! panicked, 2 for bad input (the options or the configuration).

use convpipe::stability::{self, Options};
use std::path::PathBuf;

/// Arguments of `convpipe stability`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Hardware configuration for the bit-accurate model (and the algorithm parameters of
    /// the golden model).
    #[arg(long = "hw", default_value = "hw_model/default.toml")]
    pub hw: PathBuf,
    /// Write the Markdown document here (atomically); default: print it.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// The suite: every `*.toml` in this directory.
    #[arg(long, default_value = "scenes/stress")]
    pub scenes: PathBuf,
    #[command(flatten)]
    pub size: super::args::SizeArgs,
    #[command(flatten)]
    pub progress: super::progress::ProgressArgs,
}

/// Run it; returns the exit code.
pub fn run(args: Args) -> Result<i32, convpipe::Error> {
    if let Some(p) = &args.out {
        convpipe::io::check_output_file(p, "--out")?;
    }
    let loaded = super::args::load_config(&args.hw)?;
    let display = super::progress::Display::new(&args.progress, "stability");
    let opts = Options {
        scenes_dir: args.scenes.clone(),
        hw: loaded.config,
        hw_source: loaded.source,
        width: args.size.width,
        height: args.size.height,
        reference: convpipe::reference::Options::default(),
        progress: display.progress(),
    };
    let suite = stability::run(&opts)?;
    display.finish();
    match &args.out {
        Some(p) => {
            suite.write_markdown(p)?;
            outln!(
                "{} scenes, {} broken -> {}",
                suite.rows.len(),
                suite.broken(),
                p.display()
            );
        }
        None => out!("{}", suite.markdown()),
    }
    Ok(if suite.broken() > 0 { 1 } else { 0 })
}
