//! `convpipe vectors`: golden test vectors for RTL, per unit, with a manifest.

use convpipe::Error;
use convpipe::pipeline::UnitId;
use convpipe::vectors::{self, Options};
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
    /// Only these units, comma-separated (e.g. `coefficient_transformer,envelope_tester`).
    #[arg(long, value_name = "LIST")]
    pub units: Option<String>,
    /// At most N transactions per unit.
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u64).range(1..))]
    pub limit: Option<u64>,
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

fn parse_units(s: &str) -> Result<Vec<UnitId>, Error> {
    s.split(',')
        .map(str::trim)
        .filter(|n| !n.is_empty())
        .map(|n| {
            UnitId::from_name(n).ok_or_else(|| {
                let all: Vec<&str> = UnitId::ALL.iter().map(|u| u.name()).collect();
                bad(
                    "--units",
                    format!("unknown unit `{n}`; the units are {}", all.join(", ")),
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
        tiles: args.tiles.as_deref().map(parse_tiles).transpose()?,
    };
    let display = super::progress::Display::new(&args.progress, "vectors");
    let set = vectors::generate_with(
        &scene,
        &loaded.text,
        &loaded.source,
        &opts,
        display.progress(),
    )?;
    vectors::write(&set, &args.out)?;
    display.finish();
    for v in &set.units {
        println!(
            "{:<24} {:>9} transactions, stimulus {} bits, response {} bits",
            v.unit.name(),
            v.count,
            v.stim.word_bits(),
            v.resp.word_bits()
        );
    }
    println!("wrote {}", args.out.display());
    Ok(0)
}
