//! `convpipe simulate`: golden, bit-accurate and timing models on one scene, with the
//! reports an architect reads.

use super::args::load_config;
use convpipe::simulate::diff::{self, Figures};
use convpipe::simulate::{Provenance, SimulateOptions, simulate};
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
    /// Also measure the error budget against the reference. It renders several more
    /// models (the reference, the exact-root golden model, one bit-accurate model per
    /// datapath and two more), so it is asked for, not paid by every run.
    #[arg(long)]
    pub budget: bool,
    /// Also simulate with this configuration as the baseline (A): its reports go to
    /// OUT/baseline/, the diff of it and this run (B) to the terminal and OUT/diff.html.
    #[arg(long, value_name = "CONFIG")]
    pub baseline: Option<PathBuf>,
    #[command(flatten)]
    pub progress: super::progress::ProgressArgs,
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

/// Run it; returns the exit code.
pub fn run(args: Args) -> Result<i32, convpipe::Error> {
    convpipe::io::check_output_dir(&args.out, "--out")?;
    if let Some(p) = &args.vcd {
        convpipe::io::check_output_file(p, "--vcd")?;
    }
    let scene = args.size.load(&args.scene)?;
    let loaded = load_config(&args.hw)?;
    let baseline = args.baseline.as_deref().map(load_config).transpose()?;
    let vcd = match &args.vcd {
        Some(p) => Some((
            p.clone(),
            window(args.vcd_window.as_deref().unwrap_or("0..10000"))?,
        )),
        None => None,
    };
    let command_line: Vec<String> = std::env::args().collect();
    let display = super::progress::Display::new(&args.progress, "simulate");
    let opts = SimulateOptions {
        vcd,
        progress: display.progress(),
        provenance: Provenance::new(&command_line, &loaded.text),
        budget: args.budget,
        trace: args.trace.clone(),
    };
    let sim = simulate(&scene, &loaded.config, &loaded.source, &opts)?;
    sim.write(&args.out)?;
    display.finish();
    out!("{}", sim.summary());
    outln!("reports in {}", args.out.display());
    if let Some(base) = baseline {
        let display = super::progress::Display::new(&args.progress, "simulate baseline");
        let opts = SimulateOptions {
            vcd: None,
            progress: display.progress(),
            provenance: Provenance::new(&command_line, &base.text),
            budget: false,
            trace: None,
        };
        let a = simulate(&scene, &base.config, &base.source, &opts)?;
        let dir = args.out.join("baseline");
        a.write(&dir)?;
        display.finish();
        let fa = Figures::from_json(&a.report_json(), &dir.join("report.json"))?;
        let fb = Figures::from_json(&sim.report_json(), &args.out.join("report.json"))?;
        let page = args.out.join("diff.html");
        convpipe::io::write_bytes(&page, diff::html(&fa, &fb).as_bytes())?;
        outln!();
        out!("{}", diff::text(&fa, &fb));
        outln!(
            "\nbaseline reports in {}; diff page {}",
            dir.display(),
            page.display()
        );
    }
    Ok(0)
}
