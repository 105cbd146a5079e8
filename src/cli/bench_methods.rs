//! `convpipe bench-methods`: one scene drawn three ways (march, per-ray bounding shells,
//! subdivision), each judged against the reference, in one table.

use super::args::{SizeArgs, write_json};
use convpipe::Error;
use convpipe::bench::{self, Method, MethodResult};
use std::path::PathBuf;

/// Arguments of `convpipe bench-methods`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// The scene file.
    pub scene: PathBuf,
    /// Write `{"methods": [...]}` with every row of the table, as JSON.
    #[arg(long)]
    pub json: Option<PathBuf>,
    /// Which methods, comma-separated (default all three: march, rays-bv, subdivision).
    #[arg(long, value_delimiter = ',')]
    pub methods: Vec<Method>,
    /// March: steps per feature length `L = min R·min(1, B)`.
    #[arg(long, default_value_t = bench::march::Options::default().steps_per_feature,
          value_parser = clap::value_parser!(u32).range(1..))]
    pub march_steps: u32,
    #[command(flatten)]
    pub size: SizeArgs,
    #[command(flatten)]
    pub progress: super::progress::ProgressArgs,
}

/// The JSON `--json` writes: the rows under `methods`, then the context.
#[derive(serde::Serialize)]
struct Json<'a> {
    methods: &'a [MethodResult],
    scene: &'a str,
    width: u32,
    height: u32,
    primitives: usize,
    shells: usize,
    shells_ms: f64,
    reference_ms: f64,
}

/// Run it; returns the exit code.
pub fn run(args: Args) -> Result<i32, Error> {
    if let Some(p) = &args.json {
        convpipe::io::check_output_file(p, "--json")?;
    }
    let scene = args.size.load(&args.scene)?;
    let methods = if args.methods.is_empty() {
        Method::ALL.to_vec()
    } else {
        args.methods.clone()
    };
    let mut opts = bench::Options::default();
    opts.march.steps_per_feature = args.march_steps;
    let display = super::progress::Display::new(&args.progress, "bench-methods");
    let report = bench::run_with(&scene, &methods, &opts, |_| {}, display.progress())?;
    display.finish();
    out!("{}", report.table());
    if let Some(p) = &args.json {
        write_json(
            p,
            &Json {
                methods: &report.methods,
                scene: &report.scene,
                width: report.width,
                height: report.height,
                primitives: report.primitives,
                shells: report.shells,
                shells_ms: report.shells_ms,
                reference_ms: report.reference_ms,
            },
        )?;
    }
    Ok(0)
}
