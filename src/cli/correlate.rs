//! `convpipe correlate`: the timing model against the RTL pipeline top on one frame,
//! item for item (docs/correlate.md).

use super::args::load_config;
use convpipe::Error;
use convpipe::correlate::{self, CorrelateOptions};
use convpipe::explore::vary::{base_table, check_keys};
use convpipe::explore::{Grid, Vary};
use convpipe::pipeline::UnitId;
use std::path::{Path, PathBuf};

/// Arguments of `convpipe correlate`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// The scene files: each is correlated under every configuration.
    #[arg(required = true)]
    pub scenes: Vec<PathBuf>,
    /// Hardware configurations (formats, algorithm parameters, timing); repeatable.
    #[arg(long = "hw", default_value = "hw_model/default.toml")]
    pub hw: Vec<PathBuf>,
    /// `KEY=LO..HI[:STEP]` or `KEY=a,b,c`, as for `sweep`: every point of the cross
    /// product is correlated (`timing.contexts=1,8,32`).
    #[arg(long, value_name = "KEY=VALUES")]
    pub vary: Vec<String>,
    #[command(flatten)]
    pub size: super::args::SizeArgs,
    /// Units whose slot holds their reference RTL: a comma-separated list of unit names,
    /// `all` (every unit whose RTL is wired into its slot) or `none` (default: every slot
    /// a shell).
    #[arg(long = "rtl-units", value_name = "LIST", default_value = "none")]
    pub rtl_units: String,
    /// Write the comparison as JSON (an object for one run, `{"runs": [...]}` for
    /// several).
    #[arg(long)]
    pub json: Option<PathBuf>,
    /// Keep the trace and the RTL's outputs in this directory (one subdirectory per run
    /// when there are several).
    #[arg(long, value_name = "DIR")]
    pub keep: Option<PathBuf>,
    /// Write the run's configuration with every real unit's latency and interval as its
    /// RTL measured them (one run only): the timing model learning the RTL's timing.
    #[arg(long, value_name = "CONFIG")]
    pub learn: Option<PathBuf>,
    /// Override a parameter of the RTL top, `NAME=VALUE` (repeatable): a unit's latency
    /// changed in the RTL alone, to see the comparison catch it.
    #[arg(long = "rtl-param", value_name = "NAME=VALUE")]
    pub rtl_param: Vec<String>,
    #[command(flatten)]
    pub progress: super::progress::ProgressArgs,
}

fn cl_err(field: &str, msg: impl Into<String>) -> Error {
    Error::input(Path::new("<command line>"), field, msg)
}

/// `--rtl-units` as units.
fn parse_units(s: &str) -> Result<Vec<UnitId>, Error> {
    match s.trim() {
        "none" | "" => Ok(Vec::new()),
        "all" => Ok(correlate::real::WIRED.to_vec()),
        list => list
            .split(',')
            .map(|n| {
                UnitId::from_name(n.trim()).ok_or_else(|| {
                    let names: Vec<_> = UnitId::ALL.iter().map(|u| u.name()).collect();
                    cl_err(
                        "--rtl-units",
                        format!(
                            "unknown unit `{}` (one of {}, all, none)",
                            n.trim(),
                            names.join(", ")
                        ),
                    )
                })
            })
            .collect(),
    }
}

/// Runs the command: exit 0 when the RTL agrees with the timing model item for item,
/// 1 when it does not.
pub fn run(args: Args) -> Result<i32, Error> {
    let rtl_units = parse_units(&args.rtl_units)?;
    for p in &args.rtl_param {
        let ok = p.split_once('=').is_some_and(|(k, v)| {
            !k.is_empty()
                && k.chars().all(|c| c.is_ascii_alphanumeric() || c == '_')
                && !v.is_empty()
        });
        if !ok {
            return Err(cl_err(
                "--rtl-param",
                format!("expected NAME=VALUE, got `{p}`"),
            ));
        }
    }
    if let Some(p) = &args.json {
        convpipe::io::check_output_file(p, "--json")?;
    }
    if let Some(d) = &args.keep {
        convpipe::io::check_output_dir(d, "--keep")?;
    }
    if let Some(p) = &args.learn {
        convpipe::io::check_output_file(p, "--learn")?;
        if rtl_units.is_empty() {
            return Err(cl_err(
                "--learn",
                "needs real units to measure: give --rtl-units".to_string(),
            ));
        }
    }
    let varies = args
        .vary
        .iter()
        .map(|v| Vary::parse(v))
        .collect::<Result<Vec<_>, _>>()?;
    let grid = Grid { varies };
    // Everything read and checked before the first frame runs.
    let mut scenes = Vec::new();
    for s in &args.scenes {
        scenes.push(args.size.load(s)?);
    }
    let mut configs = Vec::new();
    for hw in &args.hw {
        let loaded = load_config(hw)?;
        let base = base_table(&loaded.config);
        check_keys(&base, &grid.varies, &loaded.source)?;
        for i in 0..grid.len() {
            let cfg = if grid.varies.is_empty() {
                loaded.config.clone()
            } else {
                grid.config(&base, i, &loaded.source)?
            };
            let label = grid.label(i);
            let source = if label.is_empty() {
                loaded.source.clone()
            } else {
                PathBuf::from(format!("{} [{label}]", loaded.source.display()))
            };
            configs.push((cfg, source));
        }
    }
    for (cfg, source) in &configs {
        correlate::real::check(cfg, source, &rtl_units)?;
    }
    // The real units of each scene: `all` takes the wired units the scene instantiates
    // (a scene without perturbations has no perturbation max unit); a list must name
    // units the scene has.
    let all = args.rtl_units.trim() == "all";
    let mut scene_units = Vec::new();
    for (scene, path) in scenes.iter().zip(&args.scenes) {
        let has: Vec<UnitId> = convpipe::hw::instantiated_units(scene, &scene.shells())
            .into_iter()
            .filter_map(|i| match i {
                convpipe::pipeline::Instance::Unit(u) => Some(u),
                _ => None,
            })
            .collect();
        let mut units = Vec::new();
        for &u in &rtl_units {
            if has.contains(&u) {
                units.push(u);
            } else if !all {
                return Err(cl_err(
                    "--rtl-units",
                    format!(
                        "{}: {} has no such unit (no shell with perturbations); leave it out \
                         or use `all`",
                        u.name(),
                        path.display()
                    ),
                ));
            }
        }
        scene_units.push(units);
    }
    let runs = scenes.len() * configs.len();
    if args.learn.is_some() && runs != 1 {
        return Err(cl_err(
            "--learn",
            format!("measures one run; this command makes {runs} (one scene, one configuration)"),
        ));
    }
    let mut results = Vec::new();
    for (scene, rtl_units) in scenes.iter().zip(&scene_units) {
        for (cfg, source) in &configs {
            let keep = args.keep.as_ref().map(|d| {
                if runs == 1 {
                    d.clone()
                } else {
                    d.join(format!("run{}", results.len() + 1))
                }
            });
            let display = super::progress::Display::new(&args.progress, "correlate");
            let opts = CorrelateOptions {
                rtl_units: rtl_units.clone(),
                overrides: args.rtl_param.clone(),
                keep,
                build_root: None,
                progress: display.progress(),
            };
            let c = correlate::correlate(scene, cfg, source, &opts)?;
            display.finish();
            if runs == 1 {
                out!("{}", correlate::summary(&c));
            } else {
                if results.is_empty() {
                    outln!("{}", correlate::row_header());
                }
                outln!("{}", correlate::row(&c));
            }
            results.push(c);
        }
    }
    if let Some(p) = &args.json {
        let v = if results.len() == 1 {
            serde_json::to_value(&results[0])
        } else {
            serde_json::to_value(serde_json::json!({ "runs": results }))
        }
        .expect("serializable");
        let text = serde_json::to_string_pretty(&v).expect("serializable");
        convpipe::io::write_bytes(p, format!("{text}\n").as_bytes())?;
    }
    if let (Some(p), Some(c), Some((cfg, source))) = (&args.learn, results.first(), configs.first())
    {
        let text = correlate::learned(cfg, source, c)?;
        convpipe::io::write_bytes(p, text.as_bytes())?;
        outln!(
            "learned: {} (the RTL's latencies and intervals)",
            p.display()
        );
    }
    let bad = results.iter().filter(|c| !c.agrees()).count();
    if runs > 1 {
        outln!(
            "{} of {runs} runs agree {}{}",
            runs - bad,
            if rtl_units.is_empty() {
                "item for item".to_string()
            } else {
                format!(
                    "(real results equal, frames within {} %, the same busiest unit)",
                    100.0 * correlate::REAL_DELTA_TOL
                )
            },
            if bad > 0 { "; DISAGREE" } else { "" }
        );
    }
    Ok(if bad == 0 { 0 } else { 1 })
}
