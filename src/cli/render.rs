//! `convpipe render`: one model, one scene, to PNG and optionally depth, stats and cost.

use super::args::{ModelArgs, SizeArgs, write_json};
use convpipe::Error;
use convpipe::frame::heat::{self, CostMetric};
use convpipe::frame::{pfm, png};
use convpipe::io::check_output_file;
use convpipe::report::Model;
use std::path::{Path, PathBuf};

/// Arguments of `convpipe render`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// The scene file.
    pub scene: PathBuf,
    /// Which renderer.
    #[arg(long, value_parser = super::args::model_parser(), default_value = "golden")]
    pub model: Model,
    /// Shaded image (PNG); default `<scene stem>.png` in the current directory.
    #[arg(short = 'o', long = "output")]
    pub output: Option<PathBuf>,
    /// Depth map: PFM of the hit distance t along each ray, +inf on a miss.
    #[arg(long)]
    pub depth: Option<PathBuf>,
    /// Work counters as JSON.
    #[arg(long)]
    pub stats: Option<PathBuf>,
    /// Per-pixel cost heat map (PNG).
    #[arg(long)]
    pub cost: Option<PathBuf>,
    /// Which counter the cost map shows.
    #[arg(long, value_parser = super::args::cost_metric_parser(), default_value = "total")]
    pub cost_metric: CostMetric,
    #[command(flatten)]
    pub size: SizeArgs,
    #[command(flatten)]
    pub models: ModelArgs,
}

/// Run it; returns the exit code.
pub fn run(args: Args) -> Result<i32, Error> {
    let output = match &args.output {
        Some(p) => p.clone(),
        None => {
            let stem = args.scene.file_stem().ok_or_else(|| {
                Error::input(Path::new("<command line>"), "SCENE", "has no file name")
            })?;
            PathBuf::from(format!("{}.png", stem.to_string_lossy()))
        }
    };
    check_output_file(&output, "-o")?;
    for (p, flag) in [
        (&args.depth, "--depth"),
        (&args.stats, "--stats"),
        (&args.cost, "--cost"),
    ] {
        if let Some(p) = p {
            check_output_file(p, flag)?;
        }
    }
    let scene = args.size.load(&args.scene)?;
    let (frame, stats) = args
        .model
        .render(&scene, &args.models.options_for(&[args.model])?)?;
    png::write_shaded(&output, &frame)?;
    if let Some(p) = &args.depth {
        pfm::write_depth(p, &frame)?;
    }
    if let Some(p) = &args.stats {
        write_json(p, &stats)?;
    }
    if let Some(p) = &args.cost {
        heat::write_cost(p, &frame, args.cost_metric)?;
    }
    outln!(
        "{} {}×{} with {}: {} pixels hit, {} field evaluations, {:.0} ms -> {}",
        scene.name,
        frame.width,
        frame.height,
        args.model,
        stats.pixels_hit,
        stats.field_evals,
        stats.wall_ms,
        output.display()
    );
    Ok(0)
}
