//! `convpipe sweep`: a grid of configurations, one CSV row of error, cycles, clock and
//! area per point, optionally plotted; `--shard` runs one part of it for a job array,
//! `--resume` finishes a sweep that was killed.

use convpipe::Error;
use convpipe::cost::CostModel;
use convpipe::explore::sweep::Sink;
use convpipe::explore::{Grid, Shard, Sweep, Vary, plot};
use convpipe::synth::{Synthesizer, Yosys, default_cache_dir};
use std::io::{IsTerminal, Write};
use std::path::PathBuf;

/// Arguments of `convpipe sweep`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// The scene file.
    pub scene: PathBuf,
    /// The configuration every point starts from.
    #[arg(long = "hw", default_value = "hw_model/default.toml")]
    pub hw: PathBuf,
    /// `KEY=LO..HI[:STEP]` (inclusive) or `KEY=a,b,c`; KEY is a TOML path into the
    /// configuration (`formats.coefficient.frac`, `root_solver.subintervals`,
    /// `units.root_solver.lanes`). Several form the cross product, the last fastest.
    #[arg(long = "vary", value_name = "KEY=VALUES")]
    pub vary: Vec<String>,
    /// The table (CSV); standard output when absent.
    #[arg(long)]
    pub csv: Option<PathBuf>,
    /// Plots of error against cycles, cost and each key (`.svg` or `.png`).
    #[arg(long)]
    pub plot: Option<PathBuf>,
    /// Points computed at once, each in its own thread pool (default: one per core).
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=1024))]
    pub jobs: Option<u32>,
    /// Run part K of N (`K/N`, 1-based), or `auto` from SLURM_ARRAY_TASK_ID /
    /// SLURM_ARRAY_TASK_COUNT or LSB_JOBINDEX / LSB_JOBINDEX_END.
    #[arg(long, value_name = "K/N|auto")]
    pub shard: Option<String>,
    /// Cost constants (default: the bundled hw_model/cost.toml).
    #[arg(long = "cost-model", value_name = "FILE")]
    pub cost_model: Option<PathBuf>,
    /// Where the `area` column comes from: `model` (the calibrated cost model) or `synth`
    /// (Yosys on each unit's RTL, the model for what has none; needs yosys).
    #[arg(long, value_enum, default_value_t = CostSource::Model)]
    pub cost: CostSource,
    /// With --cost synth: where synthesis results are kept (default: CONVPIPE_SYNTH_CACHE
    /// or ~/.cache/convpipe/synth).
    #[arg(long)]
    pub cache: Option<PathBuf>,
    /// Keep the rows already in --csv (a killed sweep, a failed shard) and compute only
    /// the points it lacks.
    #[arg(long)]
    pub resume: bool,
    #[command(flatten)]
    pub size: super::args::SizeArgs,
}

/// `--cost`: how the area column is priced.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum CostSource {
    /// The calibrated cost model (hw_model/cost.toml).
    Model,
    /// Yosys on each unit's reference RTL; the model where there is none.
    Synth,
}

/// The synthesizer `--cost synth` asks for (Yosys found before any work), or `None`.
pub fn synthesizer(
    cost: CostSource,
    cache: &Option<PathBuf>,
) -> Result<Option<Synthesizer>, Error> {
    Ok(match cost {
        CostSource::Model => None,
        CostSource::Synth => Some(Synthesizer::new(
            Yosys::find()?,
            cache.clone().unwrap_or_else(default_cache_dir),
        )),
    })
}

/// Run it; returns the exit code.
pub fn run(args: Args) -> Result<i32, Error> {
    if let Some(p) = &args.csv {
        convpipe::io::check_output_file(p, "--csv")?;
    }
    if let Some(p) = &args.plot {
        plot::check_path(p)?;
    }
    if args.resume && args.csv.is_none() {
        return Err(Error::input(
            std::path::Path::new("<command line>"),
            "--resume",
            "needs --csv (the table to resume)",
        ));
    }
    let varies = args
        .vary
        .iter()
        .map(|v| Vary::parse(v))
        .collect::<Result<Vec<_>, _>>()?;
    let shard = match &args.shard {
        Some(s) => Shard::from_arg(s)?,
        None => Shard::ALL,
    };
    let scene = args.size.load(&args.scene)?;
    let loaded = super::args::load_config(&args.hw)?;
    let cfg = loaded.config;
    let cost_model = match &args.cost_model {
        Some(p) => CostModel::load(p)?,
        None => CostModel::bundled(),
    };
    let synth = synthesizer(args.cost, &args.cache)?;
    let sweep = Sweep {
        scene: &scene,
        config: &cfg,
        config_source: &loaded.source,
        grid: Grid { varies },
        shard,
        jobs: args
            .jobs
            .map_or_else(convpipe::explore::run::default_jobs, |j| j as usize),
        cost_model,
        synth: synth.as_ref(),
    };
    let total = sweep.points().len();
    let bar = (std::io::stderr().is_terminal() && total > 0).then(|| {
        let b = indicatif::ProgressBar::new(total as u64);
        if let Ok(style) = indicatif::ProgressStyle::with_template(
            "{bar:40} {pos}/{len} points, {elapsed} elapsed, ETA {eta}",
        ) {
            b.set_style(style);
        }
        b
    });
    let sink = Sink {
        csv: args.csv.as_deref(),
        resume: args.resume,
    };
    let outcome = sweep.run(&sink, |d, t| {
        if let Some(b) = &bar {
            // Resumed points are not computed: the bar counts the others.
            b.set_length(t as u64);
            b.set_position(d as u64);
        }
    });
    if let Some(b) = &bar {
        b.finish_and_clear();
    }
    let outcome = outcome?;
    if args.csv.is_none() {
        let _ = std::io::stdout().write_all(&outcome.table.to_csv());
    }
    let mut note = format!(
        "{} of {} points (shard {shard}), {} golden render(s)",
        outcome.points.len() + outcome.resumed,
        sweep.grid.len(),
        outcome.golden_renders
    );
    if outcome.resumed > 0 {
        note += &format!(" ({} resumed from the CSV)", outcome.resumed);
    }
    // Each Pareto point by its number and the configuration it stands for.
    let keys = outcome.table.keys();
    let key_cols: Vec<usize> = keys
        .iter()
        .filter_map(|k| outcome.table.column(k))
        .collect();
    let on = |col: &str| {
        let c = outcome.table.column(col).expect("pareto columns");
        let names: Vec<String> = outcome
            .table
            .rows
            .iter()
            .filter(|r| r[c] == "true")
            .map(|r| {
                let cfg: Vec<String> = keys
                    .iter()
                    .zip(&key_cols)
                    .map(|(k, &i)| format!("{k} = {}", r[i]))
                    .collect();
                format!("#{} ({})", r[0], cfg.join(", "))
            })
            .collect();
        if names.is_empty() {
            "none".to_string()
        } else {
            names.join(", ")
        }
    };
    note += &format!(
        "; Pareto front against cycles: {}; against area: {}",
        on("pareto"),
        on("pareto_area")
    );
    if let Some(p) = &args.csv {
        note += &format!("; table in {}", p.display());
    }
    if let Some(p) = &args.plot {
        let w = plot::write(&outcome.table, std::path::Path::new("<sweep>"), p)?;
        note += &format!("; plots in {}", p.display());
        if w.without_text {
            note += " (no system font found: drawn without labels)";
        }
    }
    // The table may be on standard output; the note goes where it cannot mix with it.
    if args.csv.is_some() {
        outln!("{note}");
    } else {
        eprintln!("{note}");
    }
    Ok(0)
}
