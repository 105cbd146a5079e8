//! `convpipe compare`: render one scene with two models and print how far apart they are.

use super::args::{ModelArgs, SizeArgs, write_json};
use convpipe::Error;
use convpipe::frame::{RenderStats, heat};
use convpipe::report::{self, Comparison, Model};
use std::path::PathBuf;

/// Arguments of `convpipe compare`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// The scene file.
    pub scene: PathBuf,
    /// The first model (the one judged).
    #[arg(long, value_parser = super::args::model_parser())]
    pub a: Model,
    /// The second model (the judge).
    #[arg(long, value_parser = super::args::model_parser())]
    pub b: Model,
    /// Write the metrics, with both renders' stats, as JSON.
    #[arg(long)]
    pub json: Option<PathBuf>,
    /// Write a diff heat map of depth error and coverage mismatch (PNG).
    #[arg(long)]
    pub diff: Option<PathBuf>,
    #[command(flatten)]
    pub size: SizeArgs,
    #[command(flatten)]
    pub models: ModelArgs,
}

/// The JSON `--json` writes: the metrics at the top level, then the context.
#[derive(serde::Serialize)]
struct Report<'a> {
    scene: &'a str,
    a: Model,
    b: Model,
    width: u32,
    height: u32,
    #[serde(flatten)]
    metrics: &'a Comparison,
    stats_a: &'a RenderStats,
    stats_b: &'a RenderStats,
}

/// Run it; returns the exit code.
pub fn run(args: Args) -> Result<i32, Error> {
    for (p, flag) in [(&args.json, "--json"), (&args.diff, "--diff")] {
        if let Some(p) = p {
            convpipe::io::check_output_file(p, flag)?;
        }
    }
    let scene = args.size.load(&args.scene)?;
    let opts = args.models.options_for(&[args.a, args.b])?;
    let (fa, sa) = args.a.render(&scene, &opts)?;
    let (fb, sb) = args.b.render(&scene, &opts)?;
    let range = scene.camera.far - scene.camera.near;
    let cmp = report::compare(&fa, &fb, range);
    println!(
        "{} {}×{}: a = {} ({:.0} ms), b = {} ({:.0} ms)",
        scene.name, fa.width, fa.height, args.a, sa.wall_ms, args.b, sb.wall_ms
    );
    print!("{}", cmp.table());
    if let Some(p) = &args.diff {
        heat::write_diff(p, &fa, &fb, range)?;
    }
    if let Some(p) = &args.json {
        write_json(
            p,
            &Report {
                scene: &scene.name,
                a: args.a,
                b: args.b,
                width: fa.width,
                height: fa.height,
                metrics: &cmp,
                stats_a: &sa,
                stats_b: &sb,
            },
        )?;
    }
    Ok(0)
}
