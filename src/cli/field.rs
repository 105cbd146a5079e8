//! `convpipe field`: the exact field of a scene at one point, as JSON, for checking the
//! closed forms against an independent quadrature and for debugging scenes.

use convpipe::Error;
use convpipe::scene::Scene;
use glam::DVec3;
use serde::Serialize;
use std::io::Write;
use std::path::{Path, PathBuf};

/// Arguments of `convpipe field`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// The scene file.
    pub scene: PathBuf,
    /// The point to evaluate at, in scene units (e.g. `--at 0.5,-1,2`).
    #[arg(long, value_name = "X,Y,Z", allow_hyphen_values = true)]
    pub at: String,
}

/// One primitive's share of the field.
#[derive(Serialize)]
struct PrimitiveValue {
    index: usize,
    /// The kind the file declares.
    kind: &'static str,
    value: f64,
    gradient: [f64; 3],
}

/// The JSON printed on stdout (its keys are a contract).
#[derive(Serialize)]
struct FieldValue {
    value: f64,
    gradient: [f64; 3],
    primitives: Vec<PrimitiveValue>,
}

/// Parse `X,Y,Z` into a finite point; errors name `--at` on the command line.
pub fn parse_point(text: &str) -> Result<DVec3, Error> {
    let cmd = Path::new("<command line>");
    let parts: Vec<&str> = text.split(',').map(str::trim).collect();
    if parts.len() != 3 {
        return Err(Error::input(
            cmd,
            "--at",
            format!(
                "expected three comma-separated numbers X,Y,Z, got `{text}` ({} parts)",
                parts.len()
            ),
        ));
    }
    let mut v = [0.0; 3];
    for (k, p) in parts.iter().enumerate() {
        let x: f64 = p.parse().map_err(|_| {
            Error::input(cmd, "--at", format!("`{p}` is not a number (in `{text}`)"))
        })?;
        if !x.is_finite() {
            return Err(Error::input(
                cmd,
                "--at",
                format!("coordinates must be finite, got `{p}`"),
            ));
        }
        v[k] = x;
    }
    Ok(DVec3::from_array(v))
}

/// Evaluate every primitive at `p`: the exact weighted closed forms, no shell truncation.
fn evaluate(scene: &Scene, p: DVec3) -> FieldValue {
    let mut value = 0.0;
    let mut gradient = DVec3::ZERO;
    let primitives = scene
        .primitives
        .iter()
        .enumerate()
        .map(|(index, prim)| {
            let (f, g) = prim.field_grad(p);
            value += f;
            gradient += g;
            PrimitiveValue {
                index,
                kind: prim.declared.name(),
                value: f,
                gradient: g.to_array(),
            }
        })
        .collect();
    FieldValue {
        value,
        gradient: gradient.to_array(),
        primitives,
    }
}

/// Run it; returns the exit code.
pub fn run(args: Args) -> Result<i32, Error> {
    let p = parse_point(&args.at)?;
    let scene = Scene::load(&args.scene)?;
    let out = evaluate(&scene, p);
    let json = serde_json::to_string(&out).map_err(|e| {
        Error::io(
            Path::new("<stdout>"),
            std::io::Error::new(std::io::ErrorKind::InvalidData, e),
        )
    })?;
    let mut stdout = std::io::stdout().lock();
    writeln!(stdout, "{json}")
        .and_then(|_| stdout.flush())
        .map_err(|e| Error::io(Path::new("<stdout>"), e))?;
    Ok(0)
}
