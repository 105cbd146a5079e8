//! `convpipe correlate`: the timing model against the RTL pipeline top on one frame,
//! item for item (docs/correlate.md).

use super::args::load_config;
use convpipe::Error;
use convpipe::correlate::{self, CorrelateOptions};
use convpipe::pipeline::UnitId;
use std::path::{Path, PathBuf};

/// Arguments of `convpipe correlate`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// The scene file.
    pub scene: PathBuf,
    /// Hardware configuration (formats, algorithm parameters, timing).
    #[arg(long = "hw", default_value = "hw_model/default.toml")]
    pub hw: PathBuf,
    #[command(flatten)]
    pub size: super::args::SizeArgs,
    /// Units whose slot holds their reference RTL: a comma-separated list of unit names,
    /// `all` or `none` (default: none, every slot a shell).
    #[arg(long = "rtl-units", value_name = "LIST", default_value = "none")]
    pub rtl_units: String,
    /// Write the comparison as JSON.
    #[arg(long)]
    pub json: Option<PathBuf>,
    /// Keep the trace and the RTL's outputs in this directory.
    #[arg(long, value_name = "DIR")]
    pub keep: Option<PathBuf>,
    /// Override a parameter of the RTL top, `NAME=VALUE` (repeatable): a unit's latency
    /// changed in the RTL alone, to see the comparison catch it.
    #[arg(long = "rtl-param", value_name = "NAME=VALUE")]
    pub rtl_param: Vec<String>,
    #[command(flatten)]
    pub progress: super::progress::ProgressArgs,
}

fn cl_err(field: &str, msg: impl Into<String>) -> Error {
    Error::input(Path::new("<command line>"), field, msg)
}

/// `--rtl-units` as units.
fn parse_units(s: &str) -> Result<Vec<UnitId>, Error> {
    match s.trim() {
        "none" | "" => Ok(Vec::new()),
        "all" => Ok(UnitId::ALL.to_vec()),
        list => list
            .split(',')
            .map(|n| {
                UnitId::from_name(n.trim()).ok_or_else(|| {
                    let names: Vec<_> = UnitId::ALL.iter().map(|u| u.name()).collect();
                    cl_err(
                        "--rtl-units",
                        format!(
                            "unknown unit `{}` (one of {}, all, none)",
                            n.trim(),
                            names.join(", ")
                        ),
                    )
                })
            })
            .collect(),
    }
}

/// Runs the command: exit 0 when the RTL agrees with the timing model item for item,
/// 1 when it does not.
pub fn run(args: Args) -> Result<i32, Error> {
    let rtl_units = parse_units(&args.rtl_units)?;
    for p in &args.rtl_param {
        let ok = p.split_once('=').is_some_and(|(k, v)| {
            !k.is_empty()
                && k.chars().all(|c| c.is_ascii_alphanumeric() || c == '_')
                && !v.is_empty()
        });
        if !ok {
            return Err(cl_err(
                "--rtl-param",
                format!("expected NAME=VALUE, got `{p}`"),
            ));
        }
    }
    if let Some(p) = &args.json {
        convpipe::io::check_output_file(p, "--json")?;
    }
    let scene = args.size.load(&args.scene)?;
    let loaded = load_config(&args.hw)?;
    let display = super::progress::Display::new(&args.progress, "correlate");
    let opts = CorrelateOptions {
        rtl_units,
        overrides: args.rtl_param.clone(),
        keep: args.keep.clone(),
        build_root: None,
        progress: display.progress(),
    };
    let c = correlate::correlate(&scene, &loaded.config, &loaded.source, &opts)?;
    display.finish();
    print!("{}", correlate::summary(&c));
    if let Some(p) = &args.json {
        let text = serde_json::to_string_pretty(&c).expect("serializable");
        convpipe::io::write_bytes(p, format!("{text}\n").as_bytes())?;
    }
    Ok(if c.agrees() { 0 } else { 1 })
}
