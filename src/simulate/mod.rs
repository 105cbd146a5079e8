//! `simulate`, the tool's main job: the golden model, the bit-accurate model and the
//! timing model on one scene and configuration, and the reports an architect reads.

pub mod diff;
mod html;
mod page;
mod stats_txt;

pub use html::notation;

use crate::frame::{Frame, RenderStats};
use crate::hw::{self, HwConfig, HwRender};
use crate::progress::Progress;
use crate::report::{Comparison, ErrorBudget, compare};
use crate::scene::Scene;
use crate::timing::{Machine, TimingReport};
use std::path::{Path, PathBuf};

/// What to record besides the reports.
#[derive(Clone, Debug, Default)]
pub struct SimulateOptions<'a> {
    /// Write a VCD of this window of cycles to this file.
    pub vcd: Option<(PathBuf, std::ops::Range<u64>)>,
    /// Told each stage ([`STAGES`] of them) as it starts, and the blocks of the frame done.
    pub progress: Progress<'a>,
    /// What the caller knows of how the run was made (the reports carry it).
    pub provenance: Provenance,
    /// Also measure the error budget against the reference ([`crate::explore::budget`]):
    /// several more models, so it is asked for (`--budget`), not paid by every run.
    pub budget: bool,
    /// Write the work the timing model replays and its per-item event log into this
    /// directory ([`crate::timing::trace`]).
    pub trace: Option<PathBuf>,
}

/// What made a report, so that one found in a directory months later says so: the
/// command line, the configuration's digest and the scene's (`report.json`'s
/// `provenance`, the page's first table).
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize)]
pub struct Provenance {
    /// The command line that ran the simulation, shell-quoted where needed; empty when
    /// the library was called directly.
    pub command_line: String,
    /// SHA-256 (hex) of the configuration text read; `None` when the caller did not say.
    pub config_sha256: Option<String>,
    /// SHA-256 (hex) of the scene file as read when the run ended; `None` when it could
    /// not be read.
    pub scene_sha256: Option<String>,
    /// SHA-256 of each file the scene imported, in the scene's order.
    pub imports: Vec<ImportDigest>,
}

/// A file a scene imported and its digest.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct ImportDigest {
    /// The file, as the scene resolved it.
    pub file: PathBuf,
    /// SHA-256 (hex) of its bytes; `None` when it could not be read.
    pub sha256: Option<String>,
}

impl Provenance {
    /// The provenance of a run with this command line and configuration text.
    pub fn new(command_line: &[String], config_text: &str) -> Self {
        Provenance {
            command_line: shell_words(command_line),
            config_sha256: Some(sha256_hex(config_text.as_bytes())),
            scene_sha256: None,
            imports: Vec::new(),
        }
    }
}

/// SHA-256 of `bytes` as lowercase hex, as `sha256sum` prints it.
pub fn sha256_hex(bytes: &[u8]) -> String {
    crate::vectors::sha256::hex_digest(bytes)
}

/// Words joined as a POSIX shell would read them back: words with characters the shell
/// treats specially are single-quoted.
pub fn shell_words(words: &[String]) -> String {
    let plain = |w: &str| {
        !w.is_empty()
            && w.chars()
                .all(|c| c.is_ascii_alphanumeric() || "-_./=:,+@%".contains(c))
    };
    words
        .iter()
        .map(|w| {
            if plain(w) {
                w.clone()
            } else {
                format!("'{}'", w.replace('\'', "'\\''"))
            }
        })
        .collect::<Vec<_>>()
        .join(" ")
}

/// The stages of [`simulate`], in order, as its progress names them (the first stage's
/// blocks are the bit-accurate model's). The golden model runs beside the last two.
pub const STAGES: [&str; 3] = [
    "bit-accurate model",
    "timing model, golden model beside it",
    "FIFO depths",
];

/// Everything one simulation produced.
pub struct Simulation {
    /// The scene's name.
    pub scene_name: String,
    /// The scene's file.
    pub scene_source: PathBuf,
    /// The hardware configuration simulated.
    pub config: HwConfig,
    /// Its file.
    pub config_source: PathBuf,
    /// The float model's frame.
    pub golden: Frame,
    /// What the float model counted.
    pub golden_stats: RenderStats,
    /// The bit-accurate model's render.
    pub hw: HwRender,
    /// The timing model's report.
    pub timing: TimingReport,
    /// FIFO names and occupancies sampled every `history_stride` cycles.
    pub fifo_names: Vec<String>,
    /// FIFO occupancies sampled every `history_stride` cycles.
    pub history: Vec<Vec<u32>>,
    /// Cycles between two samples of `history`.
    pub history_stride: u64,
    /// hw against golden.
    pub error: Comparison,
    /// hw against the reference, split into its sources (when asked for).
    pub error_budget: Option<ErrorBudget>,
    /// Host time of the error budget's models, ms (0 without it).
    pub budget_ms: f64,
    /// Area (gates) and achievable clock of the units this scene instantiates
    /// ([`crate::cost`]).
    pub cost: crate::cost::CostReport,
    /// Host time of the timing model alone, ms.
    pub timing_ms: f64,
    /// CPU time of the timing model's thread, ms (0 where unknown).
    pub timing_cpu_ms: f64,
    /// Host time of the whole simulation, ms.
    pub wall_ms: f64,
    /// What made it (the caller's part, and the scene's digest).
    pub provenance: Provenance,
}

/// What the timing model's replay of the bit-accurate model's work gives: the run, its
/// configuration, the waveform if asked, and its host and CPU times in ms.
type Timed = (
    crate::timing::Run,
    crate::timing::TimingConfig,
    Option<crate::timing::vcd::VcdRecorder>,
    f64,
    f64,
);

/// Replays the recorded work of `hwr` on the timing model, timing its host and CPU time.
fn run_timing(
    hwr: &hw::HwRender,
    cfg: &HwConfig,
    cfg_source: &Path,
    opts: &SimulateOptions,
) -> Result<Timed, crate::Error> {
    let t0 = std::time::Instant::now();
    let cpu0 = crate::timing::thread_cpu();
    let work = hwr.work.as_ref().expect("recorded");
    let has_pmu = hw::has_pmu(&hwr.units);
    let tcfg = cfg.timing();
    let mut machine = Machine::new(work, &tcfg, has_pmu);
    if let Some((_, window)) = &opts.vcd {
        machine.record_vcd(window.clone());
    }
    if opts.trace.is_some() {
        machine.record_trace();
    }
    let (run, vcd) = machine
        .run()
        .map_err(|e| crate::Error::input(cfg_source, "", e.to_string()))?;
    // The CPU interval inside the wall one.
    let cpu1 = crate::timing::thread_cpu();
    let timing_ms = t0.elapsed().as_secs_f64() * 1e3;
    let timing_cpu_ms = match (cpu0, cpu1) {
        (Some(a), Some(b)) => (b - a).as_secs_f64() * 1e3,
        _ => 0.0,
    };
    Ok((run, tcfg, vcd, timing_ms, timing_cpu_ms))
}

/// Run the three models.
pub fn simulate(
    scene: &Scene,
    cfg: &HwConfig,
    cfg_source: &Path,
    opts: &SimulateOptions,
) -> Result<Simulation, crate::Error> {
    let start = std::time::Instant::now();
    let progress = opts.progress;
    let stages = STAGES.len() + usize::from(opts.budget);
    let phase = |k: usize| progress.stage(STAGES[k], k + 1, stages);
    // One set of shells for both models. The bit-accurate model runs first, on every
    // core; the timing model replays its work and the FIFO-depth search replays it again,
    // one run or a few links at a time, so the golden model (which needs neither) runs
    // beside them and fills the cores they leave. Each render brings its own counters
    // home (see `hw::render_prepared`), so the bits do not depend on which core ran what.
    let shells = scene.shells();
    let setup = crate::traversal::Setup::new(scene, &shells)?;
    phase(0);
    let hwr = hw::render_prepared(scene, (&shells, &setup), cfg, cfg_source, true, progress)?;
    let work = hwr.work.as_ref().expect("recorded");
    let has_pmu = hw::has_pmu(&hwr.units);
    phase(1);
    let (timed, (golden, golden_stats)) = rayon::join(
        || -> Result<_, crate::Error> {
            let timed = run_timing(&hwr, cfg, cfg_source, opts)?;
            phase(2);
            let depths = fifo_depths_for_1pct(work, &timed.1, has_pmu, &timed.0);
            Ok((timed, depths))
        },
        || crate::golden::render_prepared(scene, &setup, &cfg.options(), Progress::NONE),
    );
    let ((run, tcfg, vcd, timing_ms, timing_cpu_ms), depths) = timed?;
    let mut timing = TimingReport::new(&run, &tcfg, work, has_pmu);
    for (l, f) in depths {
        if let Some(r) = timing.fifos.get_mut(l.name_in(has_pmu)) {
            r.depth_for_1pct = Some(f);
        }
    }
    timing.sim_cycles_per_s = run.cycles as f64 / (timing_ms / 1e3).max(1e-9);
    if timing_cpu_ms > 0.0 {
        timing.sim_cycles_per_cpu_s = run.cycles as f64 / (timing_cpu_ms / 1e3);
    }
    if let (Some((path, _)), Some(v)) = (&opts.vcd, vcd) {
        let comment = format!(
            "scene {} config {}",
            scene.source.display(),
            cfg_source.display()
        );
        crate::io::write_atomic(path, |w| v.write(w, &comment, tcfg.clock_mhz))?;
    }
    if let Some(dir) = &opts.trace {
        let header = serde_json::json!({
            "scene": scene.source.display().to_string(),
            "config": cfg_source.display().to_string(),
        });
        crate::timing::trace::write(dir, work, &run, &tcfg, has_pmu, header)?;
    }
    let depth_range = scene.camera.far - scene.camera.near;
    let error = compare(&golden, &hwr.frame, depth_range);
    let cost = crate::cost::estimate(cfg, &hwr.units, hwr.tree_nodes);
    let b0 = std::time::Instant::now();
    let error_budget = if opts.budget {
        progress.stage("error budget", STAGES.len() + 1, STAGES.len() + 1);
        let known = crate::explore::budget::Known {
            golden: Some(&golden),
            hw: Some(&hwr.frame),
        };
        let bopts = crate::explore::BudgetOptions::default();
        Some(crate::explore::budget::measure(
            scene, cfg, cfg_source, known, &bopts,
        )?)
    } else {
        None
    };
    let budget_ms = if opts.budget {
        b0.elapsed().as_secs_f64() * 1e3
    } else {
        0.0
    };
    let digest = |p: &Path| std::fs::read(p).ok().map(|b| sha256_hex(&b));
    let mut provenance = opts.provenance.clone();
    provenance.scene_sha256 = digest(&scene.source);
    provenance.imports = scene
        .imports
        .iter()
        .map(|f| ImportDigest {
            file: f.clone(),
            sha256: digest(f),
        })
        .collect();
    Ok(Simulation {
        scene_name: scene.name.clone(),
        scene_source: scene.source.clone(),
        config: cfg.clone(),
        config_source: cfg_source.to_path_buf(),
        golden,
        golden_stats,
        fifo_names: run.fifos.iter().map(|(n, _)| n.to_string()).collect(),
        history: run.history,
        history_stride: run.history_stride,
        hw: hwr,
        timing,
        error,
        error_budget,
        budget_ms,
        cost,
        timing_ms,
        timing_cpu_ms,
        wall_ms: start.elapsed().as_secs_f64() * 1e3,
        provenance,
    })
}

/// Per link, the smallest depth at which `work` takes at most 1 % more than `run`'s
/// cycles under `cfg` with every other link as configured (a binary search over
/// `1..=depth`, re-running the timing model, as if a shallower FIFO never made the frame
/// faster). The search asks what it always asked, but answers without a run where the
/// answer is known: a depth from a run's [`crate::timing::Run::depth_needed`] up to its
/// own gives that same run (`run`, the configured depths, is the first such), and a run
/// stops as soon as it is sure to miss the budget ([`Machine::give_up_after`]).
fn fifo_depths_for_1pct(
    work: &crate::pipeline::WorkTree,
    cfg: &crate::timing::TimingConfig,
    has_pmu: bool,
    run: &crate::timing::Run,
) -> Vec<(crate::pipeline::LinkId, u32)> {
    use rayon::prelude::*;
    let limit = run.cycles + run.cycles / 100;
    // Each link's search is independent of the others': they run side by side, and each
    // gives the same depth whichever core ran it.
    let links: Vec<crate::pipeline::LinkId> = crate::pipeline::LinkId::ALL
        .into_iter()
        .filter(|&l| has_pmu || l != crate::pipeline::LinkId::PmuToEt)
        .collect();
    links
        .into_par_iter()
        .map(|l| {
            let depth = cfg.fifos.get(l).max(1);
            // Depths known to give a run within the budget: `lo..=hi`, each the range of
            // one run that was.
            let mut within = vec![(run.depth_needed[l.index()], depth)];
            let (mut lo, mut hi) = (1u32, depth);
            while lo < hi {
                let mid = lo + (hi - lo) / 2;
                let ok = within.iter().any(|&(a, b)| (a..=b).contains(&mid)) || {
                    let mut c = *cfg;
                    *c.fifos.get_mut(l) = mid;
                    let mut m = Machine::new(work, &c, has_pmu);
                    m.give_up_after(limit);
                    match m.run() {
                        Ok((r, _)) if r.cycles <= limit => {
                            within.push((r.depth_needed[l.index()], mid));
                            true
                        }
                        _ => false,
                    }
                };
                if ok {
                    hi = mid;
                } else {
                    lo = mid + 1;
                }
            }
            (l, lo)
        })
        .collect()
}

impl Simulation {
    /// `report.json`: the timing figures, the error against golden (and its budget
    /// against the reference, when measured), the units, the datapaths' counters and the
    /// configuration.
    pub fn report_json(&self) -> serde_json::Value {
        let t = &self.timing;
        let units: serde_json::Map<String, serde_json::Value> = t
            .units
            .iter()
            .map(|(k, v)| (k.clone(), serde_json::to_value(v).unwrap_or_default()))
            .collect();
        let mut v = serde_json::json!({
            "scene": self.scene_name,
            "scene_file": self.scene_source.display().to_string(),
            "config_file": self.config_source.display().to_string(),
            "width": self.golden.width,
            "height": self.golden.height,
            "cycles": t.cycles,
            "clock_mhz": t.clock_mhz,
            "fps": t.fps,
            "pixels_per_cycle": t.pixels_per_cycle,
            "bottleneck": t.bottleneck,
            "efficiency": t.efficiency,
            "bounds": t.bounds,
            "contexts": t.contexts,
            "context_stats": t.context_stats,
            "memory": t.memory,
            "function_units": t.function_units,
            "pixels_written": t.pixels_written,
            "background_written": t.background_written,
            "sim_cycles_per_s": t.sim_cycles_per_s,
            "sim_cycles_per_cpu_s": t.sim_cycles_per_cpu_s,
            "units": units,
            "fifos": t.fifos,
            "error": self.error,
            "cost": self.cost,
            "fmax_mhz": self.cost.clock.fmax_mhz,
            "clock_warning": self.clock_warning(),
            "instantiated_units": self.hw.units,
            "datapaths": self.hw.datapaths.datapaths,
            "golden_stats": self.golden_stats,
            "hw_stats": self.hw.stats,
            "wall_ms": self.wall_ms,
            "timing_ms": self.timing_ms,
            "timing_cpu_ms": self.timing_cpu_ms,
            "config": self.config,
            "provenance": self.provenance_json(),
        });
        if let (Some(b), Some(obj)) = (&self.error_budget, v.as_object_mut()) {
            obj.insert(
                "error_budget".into(),
                serde_json::to_value(b).unwrap_or_default(),
            );
        }
        v
    }

    /// When `timing.clock_mhz` is above the clock the units' logic depths allow: what to
    /// say about it.
    pub fn clock_warning(&self) -> Option<String> {
        let c = &self.cost.clock;
        let f = c.fmax_mhz?;
        (self.timing.clock_mhz > f).then(|| {
            format!(
                "timing.clock_mhz {} exceeds the achievable clock {f:.0} MHz of {} \
                 (more pipeline registers, a shorter gate delay or a lower clock)",
                self.timing.clock_mhz,
                c.limit.as_deref().unwrap_or("a unit")
            )
        })
    }

    /// `report.json`'s `provenance`: what made the report.
    fn provenance_json(&self) -> serde_json::Value {
        serde_json::json!({
            "scene_file": self.scene_source.display().to_string(),
            "scene_sha256": self.provenance.scene_sha256,
            "imports": self.provenance.imports,
            "config_file": self.config_source.display().to_string(),
            "config_sha256": self.provenance.config_sha256,
            "command_line": self.provenance.command_line,
            "convpipe_version": env!("CARGO_PKG_VERSION"),
        })
    }

    /// `stats.txt`: one `name value # description` line per figure, as gem5 writes.
    pub fn stats_txt(&self) -> String {
        stats_txt::render(self)
    }

    /// The self-contained `report.html`.
    pub fn report_html(&self) -> String {
        html::render(self)
    }

    /// A few lines for the terminal.
    pub fn summary(&self) -> String {
        let t = &self.timing;
        let e = &self.error;
        let mut s = String::new();
        s += &format!(
            "{}: {}x{} in {} cycles = {:.1} fps at {} MHz ({:.3} pixels/cycle)\n",
            self.scene_name,
            self.golden.width,
            self.golden.height,
            t.cycles,
            t.fps,
            t.clock_mhz,
            t.pixels_per_cycle
        );
        s += &format!(
            "bottleneck: {} (efficiency {:.2}); contexts {}\n",
            t.bottleneck, t.efficiency, t.contexts
        );
        let b = &t.bounds;
        let split = &b.efficiency;
        s += &format!(
            "bounds: largest {} = {} cycles ({:.1}% of the frame); context loop {}, memory {}\n",
            b.largest_name,
            b.largest,
            100.0 * b.largest as f64 / t.cycles.max(1) as f64,
            b.context_loop,
            b.memory
        );
        s += &format!(
            "cycles split: work {:.1}%, lane fragmentation {:.1}%, dependency {:.1}%, memory {:.1}%, pipeline {:.1}%\n",
            100.0 * split.work,
            100.0 * split.lane_fragmentation,
            100.0 * split.dependency,
            100.0 * split.memory,
            100.0 * split.pipeline
        );
        s += "where the cycles went (busy / stalled / starved):\n";
        for (name, u) in &t.units {
            let c = t.cycles.max(1) as f64;
            s += &format!(
                "  {:<24} {:>5.1}% / {:>5.1}% / {:>5.1}%   {} ops on {} lanes\n",
                name,
                100.0 * u.busy as f64 / c,
                100.0 * u.stalled as f64 / c,
                100.0 * u.starved as f64 / c,
                u.ops,
                u.lanes
            );
        }
        s += &format!(
            "hw vs golden: coverage mismatch {} ({:.4}%), depth p99 {:.3e} ({:.2} LSB16), max {:.3e}, normal mean {:.3} deg, PSNR {:.1} dB\n",
            e.coverage_mismatch,
            100.0 * e.coverage_mismatch_frac,
            e.depth_p99_abs,
            e.depth_p99_lsb16,
            e.depth_max_abs,
            e.normal_mean_deg,
            e.psnr_db
        );
        if let Some(b) = &self.error_budget {
            s += &format!(
                "error budget of hw against the reference ({:.0} ms):\n",
                self.budget_ms
            );
            for l in b.table().lines() {
                s += &format!("  {l}\n");
            }
        }
        s += &format!(
            "area: {:.0} gates (NAND2 equivalents; hw_model/cost.toml, calibrated against Yosys)\n",
            self.cost.total
        );
        s += &format!("achievable clock: {}\n", self.cost.clock.summary());
        if let Some(w) = self.clock_warning() {
            s += &format!("warning: {w}\n");
        }
        let ovf = self.hw.datapaths.overflows();
        s += &format!("overflows: {ovf}\n");
        // Where the host time went: the functional models dominate; the timing model's own
        // rate is what a longer trace of the same work would run at.
        s += &format!(
            "simulator {:.0} ms: golden {:.0} ms, bit-accurate {:.0} ms, timing model {:.1} ms{} ({:.1} M simulated cycles/s; {:.2} M/s over the whole run)\n",
            self.wall_ms,
            self.golden_stats.wall_ms,
            self.hw.stats.wall_ms,
            self.timing_ms,
            if self.error_budget.is_some() {
                format!(", error budget {:.0} ms", self.budget_ms)
            } else {
                String::new()
            },
            t.sim_cycles_per_s / 1e6,
            t.cycles as f64 / (self.wall_ms / 1e3).max(1e-9) / 1e6
        );
        // On a shared machine the wall time includes time the host gave to others.
        if self.timing_cpu_ms > 0.0 {
            s += &format!(
                "timing model thread CPU {:.1} ms ({:.1} M simulated cycles per CPU second)\n",
                self.timing_cpu_ms,
                t.sim_cycles_per_cpu_s / 1e6
            );
        }
        s
    }

    /// Write `golden.png`, `hw.png`, `diff.png`, `report.json`, `stats.txt` and
    /// `report.html` into `dir`, each atomically.
    pub fn write(&self, dir: &Path) -> Result<(), crate::Error> {
        std::fs::create_dir_all(dir).map_err(|e| crate::Error::io(dir, e))?;
        let depth_range = self.error.depth_range;
        crate::frame::png::write_shaded(&dir.join("golden.png"), &self.golden)?;
        crate::frame::png::write_shaded(&dir.join("hw.png"), &self.hw.frame)?;
        crate::frame::heat::write_diff(
            &dir.join("diff.png"),
            &self.golden,
            &self.hw.frame,
            depth_range,
        )?;
        let json = serde_json::to_string_pretty(&self.report_json()).unwrap_or_default();
        crate::io::write_bytes(&dir.join("report.json"), json.as_bytes())?;
        crate::io::write_bytes(&dir.join("stats.txt"), self.stats_txt().as_bytes())?;
        crate::io::write_bytes(&dir.join("report.html"), self.report_html().as_bytes())?;
        Ok(())
    }
}
