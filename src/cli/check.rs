//! `convpipe check`: validate a scene and sample every shell for conservativeness.
//!
//! Exit codes: 0 when no shell has a violation, 1 when any has one, 2 for bad input
//! (the scene file or the options).

use convpipe::Error;
use convpipe::check::{ShellCheck, check_shell};
use convpipe::scene::Scene;
use convpipe::shell::{Shell, ShellOrigin};
use rayon::prelude::*;
use serde::Serialize;
use std::io::Write;
use std::path::{Path, PathBuf};

/// Arguments of `convpipe check`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// The scene file.
    pub scene: PathBuf,
    /// Random sample points per shell.
    #[arg(long, default_value_t = 20_000)]
    pub samples: u64,
    /// Seed of the sampler (the same seed gives the same table).
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Also write the table as JSON to this file (atomically).
    #[arg(long, value_name = "FILE")]
    pub json: Option<PathBuf>,
}

/// Most sample points per shell: keeps a typo from running for hours.
const MAX_SAMPLES: u64 = 100_000_000;

/// One row of the table, as written to `--json`.
#[derive(Serialize)]
struct Row {
    index: usize,
    kind: String,
    /// `auto`, or `explicit` with the `[[shell]]` number.
    origin: String,
    primitives: Vec<usize>,
    samples: u64,
    violations: u64,
    /// Largest field of the shell's primitives found outside it, as a fraction of T.
    max_field_outside: f64,
    tightness: Option<f64>,
}

/// The `--json` document.
#[derive(Serialize)]
struct Report<'a> {
    scene: &'a str,
    file: String,
    samples_per_shell: u64,
    seed: u64,
    shells: &'a [Row],
    total_violations: u64,
    ok: bool,
}

fn origin_name(o: ShellOrigin) -> String {
    match o {
        ShellOrigin::Auto => "auto".into(),
        ShellOrigin::Explicit(k) => format!("explicit shell[{k}]"),
    }
}

/// A short list of primitive indices for the table.
fn primitives_cell(p: &[usize]) -> String {
    if p.len() <= 4 {
        p.iter()
            .map(|i| i.to_string())
            .collect::<Vec<_>>()
            .join(",")
    } else {
        format!("{},{},…({} in all)", p[0], p[1], p.len())
    }
}

fn row(index: usize, shell: &Shell, c: ShellCheck) -> Row {
    Row {
        index,
        kind: c.kind,
        origin: origin_name(shell.origin),
        primitives: shell.primitives.clone(),
        samples: c.samples,
        violations: c.violations,
        max_field_outside: c.max_field_outside,
        tightness: c.tightness,
    }
}

fn write_table(w: &mut dyn Write, scene: &Scene, rows: &[Row]) -> std::io::Result<()> {
    writeln!(
        w,
        "scene {:?}: {} primitives, {} shells ({} explicit)",
        scene.name,
        scene.primitives.len(),
        rows.len(),
        scene.shells.len()
    )?;
    writeln!(
        w,
        "{:>6}  {:<20} {:<22} {:<20} {:>10} {:>10} {:>12} {:>10}",
        "shell", "kind", "origin", "primitives", "samples", "violations", "max out/T", "tightness"
    )?;
    for r in rows {
        let tight = r
            .tightness
            .map_or_else(|| "-".to_string(), |t| format!("{t:.4}"));
        writeln!(
            w,
            "{:>6}  {:<20} {:<22} {:<20} {:>10} {:>10} {:>12.4e} {:>10}",
            r.index,
            r.kind,
            r.origin,
            primitives_cell(&r.primitives),
            r.samples,
            r.violations,
            r.max_field_outside,
            tight
        )?;
    }
    let total: u64 = rows.iter().map(|r| r.violations).sum();
    let bad = rows.iter().filter(|r| r.violations > 0).count();
    if total == 0 {
        writeln!(w, "ok: no violations in {} shells", rows.len())
    } else {
        writeln!(
            w,
            "FAIL: {total} violations in {bad} of {} shells",
            rows.len()
        )
    }
}

/// Run it; returns the exit code (1 on any violation).
pub fn run(args: Args) -> Result<i32, Error> {
    let cmd = Path::new("<command line>");
    if args.samples == 0 || args.samples > MAX_SAMPLES {
        return Err(Error::input(
            cmd,
            "--samples",
            format!("must be in 1..={MAX_SAMPLES}, got {}", args.samples),
        ));
    }
    if let Some(p) = &args.json {
        convpipe::io::check_output_file(p, "--json")?;
    }
    let scene = Scene::load(&args.scene)?;
    let shells = scene.shells();
    let rows: Vec<Row> = shells
        .par_iter()
        .enumerate()
        .map(|(i, s)| {
            let seed = args
                .seed
                .wrapping_add((i as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15));
            row(i, s, check_shell(&scene, s, args.samples, seed))
        })
        .collect();
    let total: u64 = rows.iter().map(|r| r.violations).sum();
    let stdout_err = |e| Error::io(Path::new("<stdout>"), e);
    let mut out = std::io::stdout().lock();
    write_table(&mut out, &scene, &rows).map_err(stdout_err)?;
    out.flush().map_err(stdout_err)?;
    if let Some(path) = &args.json {
        let report = Report {
            scene: &scene.name,
            file: scene.source.display().to_string(),
            samples_per_shell: args.samples,
            seed: args.seed,
            shells: &rows,
            total_violations: total,
            ok: total == 0,
        };
        convpipe::io::write_atomic(path, |w| {
            serde_json::to_writer_pretty(&mut *w, &report).map_err(std::io::Error::other)?;
            writeln!(w)
        })?;
    }
    Ok(if total == 0 { 0 } else { 1 })
}
