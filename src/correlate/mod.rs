//! `correlate`: the timing model against the pipeline top in RTL (`hw_model/rtl/pipeline/`)
//! on the same frame's work, item for item (docs/correlate.md).
//!
//! The bit-accurate model renders the frame and records its work; the timing model
//! replays it and keeps its event log; the trace of both ([`crate::timing::trace`]) is
//! what the RTL pipeline top reads. Built once per RTL and parameter set under
//! Verilator, the top runs the same work with each unit's slot a shell (the unit's
//! work per item from the trace, its lanes, interval, latency and items in flight) or
//! the unit's reference RTL, and writes its own event log and counters. Both logs are
//! compared item for item: a cycle model that agrees with RTL on every item's issue
//! and retire cycle is one a chip team can believe.

pub mod events;
pub mod real;
pub mod verilator;

use crate::Error;
use crate::hw::{self, HwConfig};
use crate::pipeline::UnitId;
use crate::progress::Progress;
use crate::scene::Scene;
use crate::timing::Machine;
use events::Event;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use verilator::{Build, Verilator};

/// What to run besides the defaults.
#[derive(Clone, Debug, Default)]
pub struct CorrelateOptions<'a> {
    /// Units whose slot holds their reference RTL rather than a shell.
    pub rtl_units: Vec<UnitId>,
    /// Extra `-GNAME=VALUE` parameters of the top, after the configuration's (a changed
    /// latency in the RTL, to see the comparison catch it).
    pub overrides: Vec<String>,
    /// Keep the trace and the RTL's outputs here (default: a temporary directory).
    pub keep: Option<PathBuf>,
    /// Where builds are cached (default [`verilator::default_build_root`]).
    pub build_root: Option<PathBuf>,
    /// Told each stage as it starts.
    pub progress: Progress<'a>,
}

/// The stages of [`correlate`], as its progress names them.
pub const STAGES: [&str; 4] = [
    "bit-accurate model",
    "timing model",
    "Verilator build",
    "RTL pipeline",
];

/// One unit's cycles as each simulator counted them.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct Cycles {
    /// Cycles issuing work.
    pub busy: u64,
    /// Cycles held by a full output.
    pub stalled: u64,
    /// Cycles without input.
    pub starved: u64,
}

/// A unit in both simulators.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct UnitCompare {
    /// The timing model's counts.
    pub model: Cycles,
    /// The RTL's counts.
    pub rtl: Cycles,
    /// Whether the unit ran as its reference RTL (else a shell).
    pub real: bool,
}

/// A FIFO's occupancy in both simulators.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct FifoCompare {
    /// The timing model's maximum occupancy, beats.
    pub model_max: u64,
    /// The RTL's.
    pub rtl_max: u64,
    /// The timing model's mean occupancy over the frame.
    pub model_mean: f64,
    /// The RTL's.
    pub rtl_mean: f64,
}

/// A real unit's results against the bit-accurate model's, as the frame went.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize)]
pub struct UnitCheck {
    /// The unit's transactions in the frame (each must be checked).
    pub expected: u64,
    /// Results the RTL compared.
    pub checked: u64,
    /// Results that differed from the bit-accurate model's.
    pub mismatched: u64,
    /// The line of its stimulus (`ct.stim.hex`, `et.stim.hex`) of the first that differed.
    pub first_mismatch: Option<u64>,
    /// The unit's measured latency: cycles from a lane's take of an operation to its
    /// result, the least, the most and the mean over the frame.
    pub latency_min: u64,
    /// See `latency_min`.
    pub latency_max: u64,
    /// See `latency_min`.
    pub latency_mean: f64,
    /// The unit's measured interval: the fewest cycles between two takes of one lane.
    pub interval_min: u64,
    /// The configuration's latency and interval for the unit, beside the measured ones.
    pub configured: (u32, u32),
    /// The timing model's operations of the unit in the frame (the binary-depth unit's
    /// depth cells, against which its searches' cycles are spread when learned).
    pub model_ops: u64,
}

impl UnitCheck {
    /// Every transaction checked, none different.
    pub fn passed(&self) -> bool {
        self.checked == self.expected && self.mismatched == 0
    }
}

/// The largest `|delta_frac|` with real units in their slots that still agrees: the
/// correlation goal of a cycle model against RTL.
pub const REAL_DELTA_TOL: f64 = 0.02;

/// What [`correlate`] found (its JSON is `--json`'s file).
#[derive(Clone, Debug, serde::Serialize)]
pub struct Correlation {
    /// The scene file.
    pub scene: String,
    /// The configuration file.
    pub config: String,
    /// Image size.
    pub width: u32,
    /// Image size.
    pub height: u32,
    /// The timing model's cycles for the frame.
    pub model_cycles: u64,
    /// The RTL pipeline's.
    pub rtl_cycles: u64,
    /// `(rtl - model) / model`.
    pub delta_frac: f64,
    /// Every unit's issue and retire cycle of every item the same in both.
    pub items_equal: bool,
    /// The issue and retire events compared.
    pub items: events::Agreement,
    /// Every event kind the RTL logs, compared the same way (FIFO pushes and pops,
    /// stack events, framebuffer writes), by kind name.
    pub event_kinds: BTreeMap<String, events::Agreement>,
    /// Per unit, both simulators' busy, stalled and starved cycles.
    pub units: BTreeMap<String, UnitCompare>,
    /// Per FIFO, both simulators' maximum and mean occupancy.
    pub fifos: BTreeMap<String, FifoCompare>,
    /// The unit busiest in the timing model's run (most busy cycles).
    pub model_busiest: String,
    /// The unit busiest in the RTL's.
    pub rtl_busiest: String,
    /// Units that ran as their reference RTL.
    pub rtl_units: Vec<String>,
    /// Per real unit, its results against the bit-accurate model's.
    pub checks: BTreeMap<String, UnitCheck>,
    /// Extra parameters given to the top.
    pub overrides: Vec<String>,
    /// The timing model's simulated cycles per CPU second.
    pub model_cycles_per_s: f64,
    /// The bit-accurate and timing models together: frame cycles per CPU second of both.
    pub model_and_hw_cycles_per_s: f64,
    /// Verilator's simulated cycles per CPU second of its simulation loop.
    pub rtl_cycles_per_s: f64,
    /// `model_cycles_per_s / rtl_cycles_per_s`.
    pub speed_ratio: f64,
    /// `model_and_hw_cycles_per_s / rtl_cycles_per_s`.
    pub speed_ratio_with_hw: f64,
    /// Verilator's version line.
    pub verilator: String,
    /// Seconds the Verilator build took (0 when cached).
    pub build_seconds: f64,
    /// Whether the build came from the cache.
    pub build_cached: bool,
}

impl Correlation {
    /// Whether the two agree (and so the command succeeds): with shells only, item for
    /// item; with real units, every real result equal to the bit-accurate model's, the
    /// frame within [`REAL_DELTA_TOL`] and the same busiest unit.
    pub fn agrees(&self) -> bool {
        if self.rtl_units.is_empty() {
            self.items_equal && self.model_cycles == self.rtl_cycles
        } else {
            self.checks.values().all(UnitCheck::passed)
                && self.checks.len() == self.rtl_units.len()
                && self.delta_frac.abs() <= REAL_DELTA_TOL
                && self.model_busiest == self.rtl_busiest
        }
    }
}

/// CPU time of the whole process so far (every thread).
fn process_cpu() -> f64 {
    #[cfg(unix)]
    {
        let mut ts = libc::timespec {
            tv_sec: 0,
            tv_nsec: 0,
        };
        // SAFETY: `ts` is a valid timespec that the call only writes.
        if unsafe { libc::clock_gettime(libc::CLOCK_PROCESS_CPUTIME_ID, &mut ts) } == 0 {
            return ts.tv_sec as f64 + ts.tv_nsec as f64 * 1e-9;
        }
    }
    0.0
}

/// The abbreviation the top's parameters use for a unit's slot (`CT_RTL`, …).
pub fn slot_name(u: UnitId) -> &'static str {
    match u {
        UnitId::CoefficientTransformer => "CT",
        UnitId::PerturbationMax => "PMU",
        UnitId::EnvelopeTester => "ET",
        UnitId::BinaryDepth => "BDU",
        UnitId::RootSolver => "RS",
    }
}

/// What the RTL's summary says, read from `rtl_summary.json`.
struct RtlSummary {
    cycles: u64,
    units: BTreeMap<String, Cycles>,
    fifos: BTreeMap<String, (u64, f64)>,
    checks: BTreeMap<String, UnitCheck>,
    sim_seconds: f64,
}

/// `params.f`'s lines with `extra`'s in place of those of the same parameter.
fn merge_params(params: &str, extra: &str) -> String {
    let name = |l: &str| l.split('=').next().unwrap_or("").to_string();
    let over: BTreeMap<String, &str> = extra.lines().map(|l| (name(l), l)).collect();
    let mut out = String::new();
    let mut seen = std::collections::BTreeSet::new();
    for l in params.lines() {
        let n = name(l);
        out += over.get(&n).copied().unwrap_or(l);
        out.push('\n');
        seen.insert(n);
    }
    for l in extra.lines() {
        if !seen.contains(&name(l)) {
            out += l;
            out.push('\n');
        }
    }
    out
}

fn read_summary(path: &Path) -> Result<RtlSummary, Error> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
    let v: serde_json::Value =
        serde_json::from_str(&text).map_err(|e| Error::input(path, "", e.to_string()))?;
    let bad = |f: &str| Error::input(path, f, "missing or not a number");
    let num = |v: &serde_json::Value, f: &str| v.get(f).and_then(|x| x.as_u64()).ok_or(bad(f));
    let mut units = BTreeMap::new();
    if let Some(m) = v.get("units").and_then(|u| u.as_object()) {
        for (name, u) in m {
            let f = |k: &str| num(u, k).map_err(|_| bad(&format!("units.{name}.{k}")));
            units.insert(
                name.clone(),
                Cycles {
                    busy: f("busy")?,
                    stalled: f("stalled")?,
                    starved: f("starved")?,
                },
            );
        }
    }
    let mut fifos = BTreeMap::new();
    if let Some(m) = v.get("fifos").and_then(|u| u.as_object()) {
        for (name, f) in m {
            let max = num(f, "max").map_err(|_| bad(&format!("fifos.{name}.max")))?;
            let mean = f.get("mean").and_then(|x| x.as_f64()).unwrap_or(0.0);
            fifos.insert(name.clone(), (max, mean));
        }
    }
    let mut checks = BTreeMap::new();
    if let Some(m) = v.get("checks").and_then(|u| u.as_object()) {
        for (name, c) in m {
            let f = |k: &str| num(c, k).map_err(|_| bad(&format!("checks.{name}.{k}")));
            checks.insert(
                name.clone(),
                UnitCheck {
                    expected: 0,
                    checked: f("checked")?,
                    mismatched: f("mismatched")?,
                    first_mismatch: c.get("first_mismatch").and_then(|x| x.as_u64()),
                    latency_min: f("latency_min")?,
                    latency_max: f("latency_max")?,
                    latency_mean: c
                        .get("latency_mean")
                        .and_then(|x| x.as_f64())
                        .unwrap_or(0.0),
                    interval_min: f("interval_min")?,
                    configured: (0, 0),
                    model_ops: 0,
                },
            );
        }
    }
    Ok(RtlSummary {
        checks,
        cycles: num(&v, "cycles")?,
        units,
        fifos,
        sim_seconds: v.get("sim_seconds").and_then(|x| x.as_f64()).unwrap_or(0.0),
    })
}

/// Runs the frame on the bit-accurate and timing models, then on the RTL pipeline
/// top, and compares them. Fails (before any work) when Verilator or the top's
/// sources are missing, and when the RTL cannot finish the frame.
pub fn correlate(
    scene: &Scene,
    cfg: &HwConfig,
    cfg_source: &Path,
    opts: &CorrelateOptions,
) -> Result<Correlation, Error> {
    let v = Verilator::find()?;
    let rtl = verilator::rtl_dir();
    if !rtl.join("pipeline/files.f").exists() {
        return Err(Error::input(
            &rtl.join("pipeline/files.f"),
            "",
            "the pipeline top's source list is missing: set CONVPIPE_RTL_DIR to a \
             checkout's hw_model/rtl",
        ));
    }
    real::check(cfg, cfg_source, &opts.rtl_units)?;
    let stage = |k: usize| opts.progress.stage(STAGES[k], k + 1, STAGES.len());
    stage(0);
    let cpu0 = process_cpu();
    let shells = scene.shells();
    let setup = crate::traversal::Setup::new(scene, &shells)?;
    let hwr = hw::render_prepared(
        scene,
        (&shells, &setup),
        cfg,
        cfg_source,
        true,
        Progress::NONE,
    )?;
    let hw_cpu = process_cpu() - cpu0;
    stage(1);
    let work = hwr.work.as_ref().expect("recorded");
    let has_pmu = hw::has_pmu(&hwr.units);
    let tcfg = cfg.timing();
    let mut machine = Machine::new(work, &tcfg, has_pmu);
    machine.record_trace();
    let t0 = crate::timing::thread_cpu();
    let (run, _) = machine
        .run()
        .map_err(|e| Error::input(cfg_source, "", e.to_string()))?;
    let t1 = crate::timing::thread_cpu();
    let timing_cpu = match (t0, t1) {
        (Some(a), Some(b)) => (b - a).as_secs_f64(),
        _ => 0.0,
    };
    let tmp;
    let dir = match &opts.keep {
        Some(d) => d.clone(),
        None => {
            tmp = TempDir::new()?;
            tmp.0.clone()
        }
    };
    let trace = dir.join("trace");
    let header = serde_json::json!({
        "scene": scene.source.display().to_string(),
        "config": cfg_source.display().to_string(),
    });
    crate::timing::trace::write(&trace, work, &run, &tcfg, has_pmu, header)?;
    stage(2);
    let params_path = trace.join("params.f");
    let params = std::fs::read_to_string(&params_path).map_err(|e| Error::io(&params_path, e))?;
    let real = real::write(&trace, scene, cfg, cfg_source, work, &opts.rtl_units)?;
    let params = merge_params(&params, &real.params);
    // The kept trace's params.f is the one the RTL ran with, real units included.
    if !real.params.is_empty() {
        std::fs::write(&params_path, &params).map_err(|e| Error::io(&params_path, e))?;
    }
    let build = Build {
        rtl,
        params,
        overrides: opts.overrides.iter().map(|o| format!("-G{o}")).collect(),
    };
    let root = opts
        .build_root
        .clone()
        .unwrap_or_else(verilator::default_build_root);
    let built = build.build(&v, &root)?;
    stage(3);
    let out = dir.join("rtl");
    verilator::run(&built, &trace, &out)?;
    let ev_path = out.join("rtl_events.hex");
    let rtl_text = std::fs::read_to_string(&ev_path).map_err(|e| Error::io(&ev_path, e))?;
    let rtl_events = events::parse(&rtl_text, &ev_path)?;
    let summary = read_summary(&out.join("rtl_summary.json"))?;
    let mut checks = BTreeMap::new();
    for u in &opts.rtl_units {
        let mut c = summary.checks.get(u.name()).cloned().unwrap_or_default();
        c.expected = real
            .expected
            .iter()
            .find(|(id, _)| id == u)
            .map_or(0, |&(_, n)| n);
        let t = tcfg.units.get(*u);
        c.configured = (t.latency, t.interval);
        c.model_ops = run
            .units
            .iter()
            .find(|(id, _, _)| id == u)
            .map_or(0, |(_, _, n)| n.ops);
        checks.insert(u.name().to_string(), c);
    }
    let model_events: Vec<Event> = run.events.iter().map(Event::from).collect();
    let levels = work.levels;
    let items = events::agree(&model_events, &rtl_events, &[1, 2], levels, has_pmu);
    let mut event_kinds = BTreeMap::new();
    for (k, name) in events::KINDS {
        let k = k as u8;
        if rtl_events.iter().any(|e| e.kind == k) {
            event_kinds.insert(
                name.to_string(),
                events::agree(&model_events, &rtl_events, &[k], levels, has_pmu),
            );
        }
    }
    let mut units = BTreeMap::new();
    for (id, _, c) in &run.units {
        let name = id.name().to_string();
        units.insert(
            name.clone(),
            UnitCompare {
                model: Cycles {
                    busy: c.busy,
                    stalled: c.stalled,
                    starved: c.starved,
                },
                rtl: summary.units.get(&name).copied().unwrap_or_default(),
                real: opts.rtl_units.contains(id),
            },
        );
    }
    let mut fifos = BTreeMap::new();
    for (name, s) in &run.fifos {
        let (rmax, rmean) = summary.fifos.get(*name).copied().unwrap_or_default();
        fifos.insert(
            name.to_string(),
            FifoCompare {
                model_max: u64::from(s.max_occupancy),
                rtl_max: rmax,
                model_mean: s.occupancy_sum as f64 / run.cycles.max(1) as f64,
                rtl_mean: rmean,
            },
        );
    }
    let busiest = |f: &dyn Fn(&UnitCompare) -> u64| {
        units
            .iter()
            .max_by_key(|(_, u)| f(u))
            .map(|(n, _)| n.clone())
            .unwrap_or_default()
    };
    let rate = |secs: f64| {
        if secs > 0.0 {
            run.cycles as f64 / secs
        } else {
            0.0
        }
    };
    let (model_rate, both_rate) = (rate(timing_cpu), rate(timing_cpu + hw_cpu));
    let rtl_rate = if summary.sim_seconds > 0.0 {
        summary.cycles as f64 / summary.sim_seconds
    } else {
        0.0
    };
    let ratio = |a: f64| if rtl_rate > 0.0 { a / rtl_rate } else { 0.0 };
    Ok(Correlation {
        scene: scene.source.display().to_string(),
        config: cfg_source.display().to_string(),
        width: scene.image.width,
        height: scene.image.height,
        model_cycles: run.cycles,
        rtl_cycles: summary.cycles,
        delta_frac: (summary.cycles as f64 - run.cycles as f64) / run.cycles.max(1) as f64,
        items_equal: items.equal,
        items,
        event_kinds,
        model_busiest: busiest(&|u| u.model.busy),
        rtl_busiest: busiest(&|u| u.rtl.busy),
        units,
        fifos,
        rtl_units: opts
            .rtl_units
            .iter()
            .map(|u| u.name().to_string())
            .collect(),
        checks,
        overrides: opts.overrides.clone(),
        model_cycles_per_s: model_rate,
        model_and_hw_cycles_per_s: both_rate,
        rtl_cycles_per_s: rtl_rate,
        speed_ratio: ratio(model_rate),
        speed_ratio_with_hw: ratio(both_rate),
        verilator: v.version.clone(),
        build_seconds: built.build_seconds,
        build_cached: built.cached,
    })
}

/// The configuration `cfg` with each real unit's `latency` and `interval` as its RTL
/// measured them in `c` (TOML text, with a header saying so): the latency the mean
/// (rounded) over the frame's operations, the interval the least between two takes of a
/// lane, or the latency plus one for a unit that takes nothing until its result leaves
/// (a sequential one: the perturbation max unit). The binary-depth unit, a lane per pixel
/// running its searches in sequence, gets a latency per depth cell of its searches'
/// cycles over the frame's cells, times the contexts a lane serves (so a lane's
/// throughput is the RTL's). A frame whose operations
/// differ in latency (trees of different sizes, searches of different lengths) is
/// matched on average, not item for item.
pub fn learned(cfg: &HwConfig, source: &Path, c: &Correlation) -> Result<String, Error> {
    let mut t = crate::explore::vary::base_table(cfg);
    let mut head = format!(
        "# {} with the latencies and intervals its units' RTL measured on {} at {}x{}\n\
         # (convpipe correlate --learn):\n",
        source.display(),
        c.scene,
        c.width,
        c.height
    );
    for (name, k) in &c.checks {
        let mut keys = Vec::new();
        if name == UnitId::BinaryDepth.name() {
            // A lane per pixel, its searches in sequence, a depth cell costing the
            // searches' cycles spread over the frame's cells; the model's lane serves
            // its `slot` contexts round robin, so a cell's latency of that many slots
            // gives the lane the RTL's throughput.
            let t = cfg.timing().units.get(UnitId::BinaryDepth);
            let cells = k.model_ops.max(1) as f64;
            let per_cell = k.latency_mean * k.checked as f64 / cells;
            let slot = t.in_flight().div_ceil(t.lanes.max(1)) * t.interval.max(1);
            // The model charges a lane whole cycles a cell: the nearest number.
            let latency = (per_cell.round().max(1.0) as u32 * slot) as i64;
            keys.extend([("latency", latency), ("interval", t.interval.max(1) as i64)]);
        } else {
            let latency = k.latency_mean.round() as i64;
            let sequential = k.interval_min == k.latency_min + 1;
            let interval = if sequential {
                latency + 1
            } else {
                k.interval_min.max(1) as i64
            };
            keys.extend([("latency", latency), ("interval", interval)]);
        }
        let (latency, interval) = (keys[0].1, keys[1].1);
        for (key, v) in keys {
            crate::explore::vary::set(
                &mut t,
                &format!("units.{name}.{key}"),
                &toml::Value::Integer(v),
                source,
            )?;
        }
        head += &format!(
            "#   units.{name}: latency {latency}, interval {interval} (the configuration's: {}, {})\n",
            k.configured.0, k.configured.1
        );
    }
    let body = toml::to_string(&t).map_err(|e| Error::input(source, "", e.to_string()))?;
    Ok(head + &body)
}

/// A scratch directory removed when dropped.
struct TempDir(PathBuf);

impl TempDir {
    fn new() -> Result<TempDir, Error> {
        let d = std::env::temp_dir().join(format!("convpipe-correlate-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).map_err(|e| Error::io(&d, e))?;
        Ok(TempDir(d))
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// The correlation as a table for the terminal.
pub fn summary(c: &Correlation) -> String {
    use std::fmt::Write as _;
    let mut s = String::new();
    let _ = writeln!(s, "{} at {}x{}, {}", c.scene, c.width, c.height, c.config);
    let _ = writeln!(
        s,
        "frame cycles: model {}, RTL {} (delta {:+.3} %)",
        c.model_cycles,
        c.rtl_cycles,
        100.0 * c.delta_frac
    );
    let _ = writeln!(
        s,
        "items: {} issue/retire events, {} disagree{}",
        c.items.model_events,
        c.items.mismatches,
        c.items
            .first
            .as_ref()
            .map_or(String::new(), |f| format!("; first: {f}"))
    );
    for (k, a) in &c.event_kinds {
        if k != "issue" && k != "retire" {
            let _ = writeln!(
                s,
                "  {k}: {} events, {} disagree",
                a.model_events, a.mismatches
            );
        }
    }
    let _ = writeln!(
        s,
        "{:<24} {:>5} {:>10} {:>10} {:>10} {:>10} {:>10} {:>10}",
        "unit", "slot", "busy", "RTL", "stalled", "RTL", "starved", "RTL"
    );
    for (name, u) in &c.units {
        let _ = writeln!(
            s,
            "{:<24} {:>5} {:>10} {:>10} {:>10} {:>10} {:>10} {:>10}",
            name,
            if u.real { "RTL" } else { "shell" },
            u.model.busy,
            u.rtl.busy,
            u.model.stalled,
            u.rtl.stalled,
            u.model.starved,
            u.rtl.starved
        );
    }
    let _ = writeln!(
        s,
        "{:<24} {:>10} {:>10} {:>10} {:>10}",
        "fifo", "max", "RTL", "mean", "RTL"
    );
    for (name, f) in &c.fifos {
        let _ = writeln!(
            s,
            "{:<24} {:>10} {:>10} {:>10.3} {:>10.3}",
            name, f.model_max, f.rtl_max, f.model_mean, f.rtl_mean
        );
    }
    for (name, k) in &c.checks {
        let _ = writeln!(
            s,
            "{name} (RTL): {} of {} results checked against the bit-accurate model, {} differ{}",
            k.checked,
            k.expected,
            k.mismatched,
            k.first_mismatch.map_or(String::new(), |l| format!(
                "; first: line {l} of its stimulus"
            ))
        );
        let lat = if k.latency_min == k.latency_max {
            k.latency_min.to_string()
        } else {
            format!(
                "{}..{} (mean {:.2})",
                k.latency_min, k.latency_max, k.latency_mean
            )
        };
        let _ = writeln!(
            s,
            "  measured: latency {lat}, interval {}; the configuration: latency {}, interval {}",
            k.interval_min, k.configured.0, k.configured.1
        );
    }
    let _ = writeln!(
        s,
        "busiest unit: model {}, RTL {}",
        c.model_busiest, c.rtl_busiest
    );
    let _ = writeln!(
        s,
        "speed: timing model {:.3e} cycles/CPU s, with the bit-accurate model {:.3e}, \
         Verilator {:.3e} ({:.0}x, {:.1}x)",
        c.model_cycles_per_s,
        c.model_and_hw_cycles_per_s,
        c.rtl_cycles_per_s,
        c.speed_ratio,
        c.speed_ratio_with_hw
    );
    let _ = writeln!(
        s,
        "{}",
        match (c.agrees(), c.rtl_units.is_empty()) {
            (true, true) => "agree: every item at the same cycles".to_string(),
            (true, false) => format!(
                "agree: every real result equal, the frame within {} %, the same busiest unit",
                100.0 * REAL_DELTA_TOL
            ),
            (false, _) => "DISAGREE".to_string(),
        }
    );
    s
}

/// The columns of [`row`].
pub fn row_header() -> String {
    format!(
        "{:<28} {:<40} {:>10} {:>10} {:>9} {:>6} {:>16} {:>16} {:>7} {:>7}",
        "scene",
        "config",
        "model",
        "RTL",
        "delta %",
        "items",
        "busiest model",
        "busiest RTL",
        "speed",
        "results"
    )
}

/// One line of a table of runs: scene, configuration, cycles, Δ, whether every item
/// agrees, the busiest unit on each side, the timing model's speed against Verilator's,
/// and whether the real units' results equal the bit-accurate model's (`-`: none ran).
pub fn row(c: &Correlation) -> String {
    let short = |n: &str| {
        n.split('_')
            .map(|w| w.chars().next().unwrap_or(' ').to_ascii_uppercase())
            .collect::<String>()
    };
    format!(
        "{:<28} {:<40} {:>10} {:>10} {:>+9.3} {:>6} {:>16} {:>16} {:>6.0}x {:>7}",
        c.scene,
        c.config,
        c.model_cycles,
        c.rtl_cycles,
        100.0 * c.delta_frac,
        if c.items_equal { "equal" } else { "DIFF" },
        short(&c.model_busiest),
        short(&c.rtl_busiest),
        c.speed_ratio,
        if c.checks.is_empty() {
            "-"
        } else if c.checks.values().all(UnitCheck::passed) {
            "equal"
        } else {
            "DIFF"
        }
    )
}
