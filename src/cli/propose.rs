//! `convpipe propose`: the fewest fractional bits per datapath that meet an error target,
//! written as a configuration file.

use convpipe::Error;
use convpipe::explore::{Target, propose};
use std::path::{Path, PathBuf};

/// Arguments of `convpipe propose`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// The scene file.
    pub scene: PathBuf,
    /// The configuration to start from (its other settings are kept).
    #[arg(long = "hw", default_value = "hw_model/default.toml")]
    pub hw: PathBuf,
    /// Largest accepted depth error against golden: 99th percentile in 16-bit depth LSBs.
    #[arg(long)]
    pub target_depth_lsb: f64,
    /// Largest accepted fraction of pixels whose coverage differs from golden.
    #[arg(long, default_value_t = 0.0005)]
    pub target_coverage: f64,
    /// Integer bits added to what the range probe needed.
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(i32).range(0..=16))]
    pub margin: i32,
    /// Where the proposed configuration goes.
    #[arg(short = 'o', long = "output", default_value = "proposed.toml")]
    pub output: PathBuf,
    /// Datapaths searched at once, each in its own thread pool (default: one per core).
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=1024))]
    pub jobs: Option<u32>,
    /// Where the area of the given and proposed configurations comes from: `model` or
    /// `synth` (Yosys on each unit's RTL, the model for what has none).
    #[arg(long, value_enum, default_value_t = super::sweep::CostSource::Model)]
    pub cost: super::sweep::CostSource,
    /// With --cost synth: where synthesis results are kept.
    #[arg(long)]
    pub cache: Option<PathBuf>,
    #[command(flatten)]
    pub size: super::args::SizeArgs,
}

/// Run it; returns the exit code: 1 when no configuration met the target (the best one
/// found is written all the same).
pub fn run(args: Args) -> Result<i32, Error> {
    let bad = |flag: &str, v: f64| {
        Error::input(
            Path::new("<command line>"),
            flag,
            format!("must be a finite number >= 0, got {v}"),
        )
    };
    if !(args.target_depth_lsb.is_finite() && args.target_depth_lsb >= 0.0) {
        return Err(bad("--target-depth-lsb", args.target_depth_lsb));
    }
    if !(args.target_coverage.is_finite() && args.target_coverage >= 0.0) {
        return Err(bad("--target-coverage", args.target_coverage));
    }
    convpipe::io::check_output_file(&args.output, "-o")?;
    let scene = args.size.load(&args.scene)?;
    let loaded = super::args::load_config(&args.hw)?;
    let (cfg, hw) = (loaded.config, loaded.source);
    let synth = super::sweep::synthesizer(args.cost, &args.cache)?;
    let target = Target {
        depth_lsb16: args.target_depth_lsb,
        coverage: args.target_coverage,
    };
    let jobs = args
        .jobs
        .map_or_else(convpipe::explore::run::default_jobs, |j| j as usize);
    let mut p = propose(&scene, &cfg, &hw, target, args.margin, jobs)?;
    let shells = scene.shells();
    let units = convpipe::hw::instantiated_units(&scene, &shells);
    let nodes = convpipe::hw::tree_nodes(&shells);
    let model = convpipe::cost::CostModel::bundled();
    let price = |c: &convpipe::hw::HwConfig| match &synth {
        Some(s) => convpipe::cost::synthesized::estimate(&model, s, c, &units, nodes),
        None => Ok(convpipe::cost::estimate_with(&model, c, &units, nodes)),
    };
    let given = price(&cfg)?;
    p.check.cost = price(&p.config)?;
    convpipe::io::write_bytes(&args.output, p.config_text(&args.scene, &hw).as_bytes())?;
    out!("{}", p.summary());
    outln!(
        "area ({}): {:.0} gates given, {:.0} proposed",
        p.check.cost.source.name(),
        given.total,
        p.check.cost.total
    );
    outln!("proposed configuration in {}", args.output.display());
    Ok(if p.met { 0 } else { 1 })
}
