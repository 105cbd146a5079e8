//! `convpipe vectors`: golden test vectors for RTL, per unit, with a manifest.

use convpipe::Error;
use convpipe::vectors::{self, Options, Target};
use std::path::{Path, PathBuf};

/// Arguments of `convpipe vectors`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// The scene file.
    pub scene: PathBuf,
    /// Hardware configuration (formats, algorithm parameters).
    #[arg(long = "hw", default_value = "hw_model/default.toml")]
    pub hw: PathBuf,
    /// Directory for `<unit>.stim.hex`, `<unit>.resp.hex` and `manifest.json`; replaced
    /// as a whole (only if empty or an earlier vector set).
    #[arg(long, short = 'o')]
    pub out: PathBuf,
    /// Only these units and sub-units, comma-separated (e.g. `envelope_tester`,
    /// `root_solver.recip`, `root_solver.field.arc`, `root_solver.polynomial.split`).
    #[arg(long, value_name = "LIST")]
    pub units: Option<String>,
    /// The first N transactions of each unit.
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u64).range(1..))]
    pub limit: Option<u64>,
    /// N transactions of each unit spread over the frame (a seeded uniform sample).
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u64).range(1..), conflicts_with = "limit")]
    pub sample: Option<u64>,
    /// The sample's seed.
    #[arg(long, value_name = "S", default_value_t = 1, requires = "sample")]
    pub seed: u64,
    /// Add directed transactions that hit the corner cases the frame may miss.
    #[arg(long)]
    pub directed: bool,
    /// Only tiles overlapping the pixel rectangle X0,Y0,X1,Y1 (inclusive, row 0 at the top).
    #[arg(long, value_name = "X0,Y0,X1,Y1")]
    pub tiles: Option<String>,
    #[command(flatten)]
    pub size: super::args::SizeArgs,
    #[command(flatten)]
    pub progress: super::progress::ProgressArgs,
}

fn bad(flag: &str, msg: String) -> Error {
    Error::input(Path::new("<command line>"), flag, msg)
}

fn parse_units(s: &str) -> Result<Vec<Target>, Error> {
    s.split(',')
        .map(str::trim)
        .filter(|n| !n.is_empty())
        .map(|n| {
            Target::from_name(n).ok_or_else(|| {
                bad(
                    "--units",
                    format!(
                        "unknown unit `{n}`; the units are coefficient_transformer, \
                         perturbation_max, envelope_tester, binary_depth, root_solver and \
                         the root solver's root_solver.{{recip,sqrt,atan2}}, \
                         root_solver.field.<kind>, root_solver.polynomial.{{bernstein,split,isolate}}"
                    ),
                )
            })
        })
        .collect()
}

fn parse_tiles(s: &str) -> Result<[u32; 4], Error> {
    let err = || {
        bad(
            "--tiles",
            format!("expected X0,Y0,X1,Y1 (four pixel coordinates), got `{s}`"),
        )
    };
    let v: Vec<u32> = s
        .split(',')
        .map(|x| x.trim().parse::<u32>().map_err(|_| err()))
        .collect::<Result<_, _>>()?;
    v.try_into().map_err(|_| err())
}

/// Run it; returns the exit code.
pub fn run(args: Args) -> Result<i32, Error> {
    vectors::check_out_dir(&args.out)?;
    let scene = args.size.load(&args.scene)?;
    let loaded = super::args::load_config(&args.hw)?;
    let opts = Options {
        units: args.units.as_deref().map(parse_units).transpose()?,
        limit: args.limit,
        sample: args.sample.map(|n| (n, args.seed)),
        tiles: args.tiles.as_deref().map(parse_tiles).transpose()?,
        directed: args.directed,
    };
    let display = super::progress::Display::new(&args.progress, "vectors");
    let m = vectors::run_with(
        &scene,
        &loaded.text,
        &loaded.source,
        &opts,
        &args.out,
        display.progress(),
    )?;
    display.finish();
    for (name, u) in &m.units {
        outln!(
            "{name:<36} {:>9} transactions, stimulus {} bits, response {} bits",
            u.count,
            u.stimulus.word_bits,
            u.response.word_bits
        );
    }
    outln!("wrote {}", args.out.display());
    Ok(0)
}
