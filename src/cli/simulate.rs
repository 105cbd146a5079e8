//! `convpipe simulate`: golden, bit-accurate and timing models on one scene, with the
//! reports an architect reads.

use super::args::load_config;
use convpipe::simulate::{SimulateOptions, simulate};
use std::io::IsTerminal;
use std::path::{Path, PathBuf};

/// Arguments of `convpipe simulate`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// The scene file.
    pub scene: PathBuf,
    /// Hardware configuration (formats, algorithm parameters, timing).
    #[arg(long = "hw", default_value = "hw_model/default.toml")]
    pub hw: PathBuf,
    /// Directory for golden.png, hw.png, diff.png, report.json, stats.txt, report.html.
    #[arg(long, short = 'o', default_value = "out")]
    pub out: PathBuf,
    #[command(flatten)]
    pub size: super::args::SizeArgs,
    /// Write waveforms (per-unit valid/busy/stall, FIFO occupancy) to this VCD file.
    #[arg(long)]
    pub vcd: Option<PathBuf>,
    /// Cycles to record in the VCD, `START..END` (default the first 10000).
    #[arg(long, value_name = "START..END")]
    pub vcd_window: Option<String>,
    /// Write the replayed work and the per-item event log (`$readmemh` files and a
    /// manifest, docs/simulate.md §Trace) into this directory.
    #[arg(long, value_name = "DIR")]
    pub trace: Option<PathBuf>,
}

/// Parse `START..END`.
fn window(s: &str) -> Result<std::ops::Range<u64>, convpipe::Error> {
    let bad = || {
        convpipe::Error::input(
            Path::new("<command line>"),
            "--vcd-window",
            format!("expected START..END with START < END, got `{s}`"),
        )
    };
    let (a, b) = s.split_once("..").ok_or_else(bad)?;
    let a: u64 = a.trim().parse().map_err(|_| bad())?;
    let b: u64 = b.trim().parse().map_err(|_| bad())?;
    if a >= b {
        return Err(bad());
    }
    Ok(a..b)
}

fn phase(p: &str) {
    if std::io::stderr().is_terminal() {
        eprint!("\r\x1b[2K{p}…");
    }
}

/// Run it; returns the exit code.
pub fn run(args: Args) -> Result<i32, convpipe::Error> {
    let scene = args.size.load(&args.scene)?;
    let cfg = load_config(&args.hw)?;
    let vcd = match &args.vcd {
        Some(p) => Some((
            p.clone(),
            window(args.vcd_window.as_deref().unwrap_or("0..10000"))?,
        )),
        None => None,
    };
    let bar = std::io::stderr().is_terminal().then(|| {
        let b = indicatif::ProgressBar::new_spinner();
        b.enable_steady_tick(std::time::Duration::from_millis(120));
        b
    });
    let opts = SimulateOptions {
        vcd,
        trace: args.trace.clone(),
        progress: if bar.is_some() { Some(phase) } else { None },
    };
    let sim = simulate(&scene, &cfg, &args.hw, &opts)?;
    if let Some(b) = bar {
        b.finish_and_clear();
        eprint!("\r\x1b[2K");
    }
    sim.write(&args.out)?;
    print!("{}", sim.summary());
    println!("reports in {}", args.out.display());
    Ok(0)
}
