//! `convpipe merge`: join the parts of a sharded sweep, recompute the Pareto columns and
//! name the points no part has.

use convpipe::Error;
use convpipe::explore::{Table, merge, plot};
use std::path::PathBuf;

/// Arguments of `convpipe merge`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// The parts (CSV files written by `sweep --shard`).
    #[arg(required = true)]
    pub parts: Vec<PathBuf>,
    /// The joined table.
    #[arg(short = 'o', long = "output")]
    pub output: PathBuf,
    /// Plots of the joined table (`.svg` or `.png`).
    #[arg(long)]
    pub plot: Option<PathBuf>,
}

/// Run it; returns the exit code: 1 when point numbers are missing (a part failed).
pub fn run(args: Args) -> Result<i32, Error> {
    convpipe::io::check_output_file(&args.output, "-o")?;
    if let Some(p) = &args.plot {
        plot::check_path(p)?;
    }
    let parts = args
        .parts
        .iter()
        .map(|p| Table::read(p).map(|t| (p.clone(), t)))
        .collect::<Result<Vec<_>, _>>()?;
    let (table, report) = merge(&parts)?;
    table.write(&args.output)?;
    if let Some(p) = &args.plot {
        let w = plot::write(&table, &args.output, p)?;
        if w.without_text {
            eprintln!(
                "convpipe: no system font found: {} drawn without labels",
                p.display()
            );
        }
    }
    outln!(
        "{} rows from {} parts -> {}",
        table.rows.len(),
        parts.len(),
        args.output.display()
    );
    if report.missing.is_empty() {
        return Ok(0);
    }
    let shown: Vec<String> = report
        .missing
        .iter()
        .take(20)
        .map(|p| p.to_string())
        .collect();
    let of = match report.sweep_points {
        Some(n) => format!("of the sweep's {n}"),
        None => "below the last one".into(),
    };
    eprintln!(
        "convpipe: {} point(s) missing ({}{}) {of}: is a part absent? `sweep --shard K/N \
         --resume` computes only the points its part lacks",
        report.missing.len(),
        shown.join(", "),
        if report.missing.len() > 20 {
            ", …"
        } else {
            ""
        }
    );
    Ok(1)
}
