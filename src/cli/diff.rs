//! `convpipe diff A/report.json B/report.json`: two simulations side by side, what an
//! architect reads after every change of a key.

use convpipe::simulate::diff::{self, Figures};
use std::path::PathBuf;

/// Arguments of `convpipe diff`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// The baseline's report.json (A), or the directory `simulate --out` wrote it to.
    pub a: PathBuf,
    /// The report.json compared with it (B), or its directory.
    pub b: PathBuf,
    /// Also write the diff as one self-contained page.
    #[arg(long)]
    pub html: Option<PathBuf>,
}

/// `path`, or its `report.json` when it is a directory.
fn report(path: PathBuf) -> PathBuf {
    if path.is_dir() {
        path.join("report.json")
    } else {
        path
    }
}

/// Run it; returns the exit code.
pub fn run(args: Args) -> Result<i32, convpipe::Error> {
    if let Some(p) = &args.html {
        convpipe::io::check_output_file(p, "--html")?;
    }
    let a = Figures::read(&report(args.a))?;
    let b = Figures::read(&report(args.b))?;
    let mut text = diff::text(&a, &b);
    if let Some(p) = &args.html {
        convpipe::io::write_bytes(p, diff::html(&a, &b).as_bytes())?;
        text += &format!("\npage in {}\n", p.display());
    }
    out!("{text}");
    Ok(0)
}
