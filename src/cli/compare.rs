//! `convpipe compare`: render one scene with two models and print how far apart they are;
//! with `--budget`, the hardware model's error against the reference split into its
//! sources.

use super::args::{ModelArgs, SizeArgs, write_json};
use convpipe::Error;
use convpipe::explore::budget::{self, BudgetOptions, Known};
use convpipe::frame::{RenderStats, heat};
use convpipe::report::{self, Comparison, ErrorBudget, Model};
use std::path::PathBuf;

/// Arguments of `convpipe compare`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// The scene file.
    pub scene: PathBuf,
    /// The first model (the one judged); optional with `--budget`.
    #[arg(long, value_parser = super::args::model_parser(), required_unless_present = "budget", requires = "b")]
    pub a: Option<Model>,
    /// The second model (the judge); optional with `--budget`.
    #[arg(long, value_parser = super::args::model_parser(), required_unless_present = "budget", requires = "a")]
    pub b: Option<Model>,
    /// Also split the hw model's error against the reference into its sources
    /// (truncation, interpolation, quantization per datapath, interaction), under the
    /// `--hw` configuration; see docs/rendering.md.
    #[arg(long)]
    pub budget: bool,
    /// Write the metrics, with both renders' stats, as JSON.
    #[arg(long)]
    pub json: Option<PathBuf>,
    /// Write a diff heat map of depth error and coverage mismatch (PNG) of `--a`
    /// against `--b`.
    #[arg(long, requires = "a")]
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
    #[serde(skip_serializing_if = "Option::is_none")]
    error_budget: Option<&'a ErrorBudget>,
}

/// The JSON of `--budget` alone.
#[derive(serde::Serialize)]
struct BudgetReport<'a> {
    scene: &'a str,
    config_file: String,
    width: u32,
    height: u32,
    error_budget: &'a ErrorBudget,
}

/// Run it; returns the exit code.
pub fn run(args: Args) -> Result<i32, Error> {
    for (p, flag) in [(&args.json, "--json"), (&args.diff, "--diff")] {
        if let Some(p) = p {
            convpipe::io::check_output_file(p, flag)?;
        }
    }
    let scene = args.size.load(&args.scene)?;
    let pair = args.a.zip(args.b);
    let mut models: Vec<Model> = pair.map(|(a, b)| vec![a, b]).unwrap_or_default();
    if args.budget {
        models.push(Model::Hw);
    }
    let opts = args.models.options_for(&models)?;
    let budget = if args.budget {
        let bopts = BudgetOptions {
            reference: opts.reference.clone(),
            ..BudgetOptions::default()
        };
        Some(budget::measure(
            &scene,
            &opts.hw,
            &opts.hw_source,
            Known::default(),
            &bopts,
        )?)
    } else {
        None
    };
    let range = scene.camera.far - scene.camera.near;
    let mut pair_report = None;
    if let Some((a, b)) = pair {
        let (fa, sa) = a.render(&scene, &opts)?;
        let (fb, sb) = b.render(&scene, &opts)?;
        let cmp = report::compare(&fa, &fb, range);
        outln!(
            "{} {}×{}: a = {} ({:.0} ms), b = {} ({:.0} ms)",
            scene.name,
            fa.width,
            fa.height,
            a,
            sa.wall_ms,
            b,
            sb.wall_ms
        );
        out!("{}", cmp.table());
        if let Some(p) = &args.diff {
            heat::write_diff(p, &fa, &fb, range)?;
        }
        pair_report = Some((a, b, fa.width, fa.height, cmp, sa, sb));
    }
    if let Some(b) = &budget {
        if pair.is_some() {
            outln!();
        }
        outln!(
            "{} {}×{}: error budget of hw ({}) against the reference",
            scene.name,
            scene.image.width,
            scene.image.height,
            args.models.hw.display()
        );
        out!("{}", b.table());
    }
    if let Some(p) = &args.json {
        match &pair_report {
            Some((a, b, width, height, cmp, sa, sb)) => write_json(
                p,
                &Report {
                    scene: &scene.name,
                    a: *a,
                    b: *b,
                    width: *width,
                    height: *height,
                    metrics: cmp,
                    stats_a: sa,
                    stats_b: sb,
                    error_budget: budget.as_ref(),
                },
            )?,
            None => write_json(
                p,
                &BudgetReport {
                    scene: &scene.name,
                    config_file: args.models.hw.display().to_string(),
                    width: scene.image.width,
                    height: scene.image.height,
                    error_budget: budget.as_ref().expect("--budget without --a and --b"),
                },
            )?,
        }
    }
    Ok(0)
}
