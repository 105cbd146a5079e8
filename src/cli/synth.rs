//! `convpipe synth`: each unit's reference RTL through Yosys at a configuration, reported
//! as cells, gates, flip-flops, logic depth and the achievable clock beside the cost
//! model's figures; `--fit` recalibrates the cost model against Yosys.

use convpipe::Error;
use convpipe::cost::fit::{self, UnitFit};
use convpipe::cost::{CostModel, synthesized};
use convpipe::field::Kind;
use convpipe::pipeline::{FunctionUnit, Instance, UnitId};
use convpipe::synth::{Synthesizer, Target, Yosys, default_cache_dir};
use std::io::IsTerminal;
use std::path::{Path, PathBuf};

/// Arguments of `convpipe synth`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// The configuration whose formats, modes, latencies and tables the units take.
    #[arg(long = "hw", default_value = "hw_model/default.toml")]
    pub hw: PathBuf,
    /// Only the units this scene instantiates, its largest perturbation tree in the
    /// perturbation max and binary-depth units (default: every unit, lone quadrics).
    #[arg(long)]
    pub scene: Option<PathBuf>,
    /// Comma-separated units: coefficient_transformer, perturbation_max,
    /// envelope_tester, binary_depth, recip, sqrt, atan2, root_solver (composed), fx_add,
    /// fx_mul (default: all).
    #[arg(long, value_delimiter = ',')]
    pub units: Vec<String>,
    /// Write the report (or, with --fit, the fit) as JSON.
    #[arg(long)]
    pub json: Option<PathBuf>,
    /// Where results are kept between runs (default: CONVPIPE_SYNTH_CACHE or
    /// ~/.cache/convpipe/synth).
    #[arg(long)]
    pub cache: Option<PathBuf>,
    /// Yosys runs at once (default: one per core).
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..=256))]
    pub jobs: Option<u32>,
    /// Cost constants the model figures come from (default: the bundled
    /// hw_model/cost.toml).
    #[arg(long = "cost-model", value_name = "FILE")]
    pub cost_model: Option<PathBuf>,
    /// Calibrate the cost model: synthesize each unit's design of experiments and
    /// held-out points, fit, report the fit's quality.
    #[arg(long)]
    pub fit: bool,
    /// With --fit: rewrite the calibrated block of this cost file (hw_model/cost.toml).
    #[arg(long, value_name = "COST_TOML", requires = "fit")]
    pub write: Option<PathBuf>,
    /// With --fit: fit only the points already in the cache (synthesize nothing).
    #[arg(long, requires = "fit")]
    pub cached: bool,
    /// With --fit: held-out points per unit.
    #[arg(long, default_value_t = 4, value_parser = clap::value_parser!(u32).range(0..=50))]
    pub held_out: u32,
}

fn cl_err(field: &str, msg: impl Into<String>) -> Error {
    Error::input(Path::new("<command line>"), field, msg)
}

/// What `--units` may name.
const CHOICES: &str = "coefficient_transformer, perturbation_max, envelope_tester, \
                       binary_depth, recip, sqrt, atan2, root_solver, fx_add, fx_mul";

/// A `--units` entry as a target (`None`: the composed root solver).
fn parse_unit(s: &str) -> Result<Option<Target>, Error> {
    let s = s.trim();
    if s == "root_solver" {
        return Ok(None);
    }
    let full = if matches!(s, "recip" | "sqrt" | "atan2") {
        format!("root_solver.{s}")
    } else {
        s.to_string()
    };
    Target::from_name(&full)
        .map(Some)
        .ok_or_else(|| cl_err("--units", format!("unknown unit `{s}` (one of {CHOICES})")))
}

/// Every instance a configuration can have, for a report without a scene.
fn all_instances() -> Vec<Instance> {
    let mut v: Vec<Instance> = UnitId::ALL.map(Instance::Unit).to_vec();
    v.extend(Kind::ALL.map(Instance::Field));
    v.push(Instance::Polynomial);
    v.extend(FunctionUnit::ALL.map(Instance::Function));
    v
}

fn bar(total: usize, what: &str) -> Option<indicatif::ProgressBar> {
    (std::io::stderr().is_terminal() && total > 0).then(|| {
        let b = indicatif::ProgressBar::new(total as u64);
        if let Ok(style) = indicatif::ProgressStyle::with_template(&format!(
            "{{bar:40}} {{pos}}/{{len}} {what}, {{elapsed}} elapsed"
        )) {
            b.set_style(style);
        }
        b
    })
}

/// Run it; returns the exit code.
pub fn run(args: Args) -> Result<i32, Error> {
    let picked = args
        .units
        .iter()
        .filter(|u| !u.trim().is_empty())
        .map(|u| parse_unit(u))
        .collect::<Result<Vec<_>, _>>()?;
    let loaded = super::args::load_config(&args.hw)?;
    let cfg = loaded.config;
    let model = match &args.cost_model {
        Some(p) => CostModel::load(p)?,
        None => CostModel::bundled(),
    };
    if let Some(p) = &args.write {
        let text = std::fs::read_to_string(p).map_err(|e| Error::io(p, e))?;
        fit::rewrite(&text, &model, &[]).map_err(|m| Error::input(p, "", m))?;
    }
    let scene = match &args.scene {
        Some(p) => Some(convpipe::scene::Scene::load(p)?),
        None => None,
    };
    let yosys = Yosys::find()?;
    let synth = Synthesizer::new(yosys, args.cache.clone().unwrap_or_else(default_cache_dir));
    let jobs = args
        .jobs
        .map_or_else(convpipe::explore::run::default_jobs, |j| j as usize);
    if args.fit {
        return run_fit(&args, &synth, &model, &picked, jobs);
    }
    let (mut units, nodes) = match &scene {
        Some(s) => {
            let shells = s.shells();
            (
                convpipe::hw::instantiated_units(s, &shells),
                convpipe::hw::tree_nodes(&shells),
            )
        }
        None => (all_instances(), 1),
    };
    let mut operators = Vec::new();
    if !picked.is_empty() {
        let composed = picked.contains(&None);
        units.retain(|&u| match convpipe::cost::target_of(u) {
            Some(t) => picked.contains(&Some(t)),
            None => composed,
        });
        operators = [Target::Add, Target::Mul]
            .into_iter()
            .filter(|t| picked.contains(&Some(*t)))
            .collect();
    }
    let b = bar(units.len() + operators.len(), "units synthesized");
    let req = synthesized::Request {
        cfg: &cfg,
        cfg_source: &loaded.source,
        units: &units,
        operators: &operators,
        nodes,
        jobs,
    };
    let report = synthesized::report(&model, &synth, &req, |d, _| {
        if let Some(b) = &b {
            b.set_position(d as u64);
        }
    });
    if let Some(b) = &b {
        b.finish_and_clear();
    }
    let report = report?;
    out!("{}", report.table());
    if let Some(p) = &args.json {
        super::args::write_json(p, &report)?;
        outln!("report in {}", p.display());
    }
    Ok(0)
}

fn run_fit(
    args: &Args,
    synth: &Synthesizer,
    model: &CostModel,
    picked: &[Option<Target>],
    jobs: usize,
) -> Result<i32, Error> {
    let targets: Vec<Target> = if picked.is_empty() {
        Target::ALL.to_vec()
    } else {
        if picked.contains(&None) {
            return Err(cl_err(
                "--units",
                "root_solver has no RTL to fit (fit fx_add and fx_mul, its operators)",
            ));
        }
        picked.iter().flatten().copied().collect()
    };
    let total: usize = targets
        .iter()
        .map(|&t| fit::design(t).len() + fit::held_out(t, args.held_out as usize).len())
        .sum();
    let b = bar(total, "points synthesized");
    let fits = fit::fit(
        synth,
        &targets,
        args.held_out as usize,
        jobs,
        args.cached,
        |d, _| {
            if let Some(b) = &b {
                b.set_position(d as u64);
            }
        },
    );
    if let Some(b) = &b {
        b.finish_and_clear();
    }
    let fits = fits?;
    out!("{}", fit_table(&fits));
    if let Some(p) = &args.json {
        let v: Vec<serde_json::Value> = fits
            .iter()
            .map(|f| {
                serde_json::json!({
                    "unit": f.target.name(),
                    "area": f.calibrated.area,
                    "depth": f.calibrated.depth,
                    "fit": f.stats,
                    "synthesized": f.synthesized,
                    "yosys_seconds": f.synth_seconds,
                    "points": f.points,
                })
            })
            .collect();
        super::args::write_json(p, &v)?;
    }
    if let Some(p) = &args.write {
        let text = std::fs::read_to_string(p).map_err(|e| Error::io(p, e))?;
        let new = fit::rewrite(&text, model, &fits).map_err(|m| Error::input(p, "", m))?;
        convpipe::io::write_bytes(p, new.as_bytes())?;
        outln!("calibrated block of {} rewritten", p.display());
    }
    Ok(0)
}

/// The fit's quality per unit.
fn fit_table(fits: &[UnitFit]) -> String {
    let mut s = format!(
        "{:<26} {:>6} {:>9} {:>9} {:>11} {:>9} {:>9} {:>11} {:>9}\n",
        "unit",
        "points",
        "area R2",
        "worst",
        "held worst",
        "depth R2",
        "worst",
        "held worst",
        "yosys s"
    );
    for f in fits {
        let st = &f.stats;
        s += &format!(
            "{:<26} {:>6} {:>9.4} {:>8.1}% {:>10.1}% {:>9.3} {:>8.1}% {:>10.1}% {:>9.1}\n",
            f.target.name(),
            st.area.points,
            st.area.r2,
            100.0 * st.area.worst,
            100.0 * st.held_out_area.worst,
            st.depth.r2,
            100.0 * st.depth.worst,
            100.0 * st.held_out_depth.worst,
            f.synth_seconds
        );
    }
    s += "worst: largest |model - yosys| / yosys; held worst: over points the fit did not see; \
          yosys s: seconds of the runs made now (cached points cost none)\n";
    s
}
