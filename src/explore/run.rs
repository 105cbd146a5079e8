//! Running many configurations of one scene: each point in its own rayon pool, the golden
//! frames shared between points with the same algorithm settings.
//!
//! The fixed-point counters are thread-local and travel with each render's blocks to the
//! render's own thread ([`crate::arith::stats::Tally`]), so points cannot mix them.
//! `jobs` points run at once, each inside a pool of its own (`threads / jobs` threads),
//! and every result is a pure function of its point: the same numbers whatever `jobs`.

use crate::Error;
use crate::arith::stats::DatapathStats;
use crate::cost::{CostModel, CostReport, estimate_with};
use crate::frame::Frame;
use crate::hw::{self, HwConfig};
use crate::pipeline::Options;
use crate::report::{Comparison, compare};
use crate::scene::Scene;
use crate::synth::Synthesizer;
use crate::timing::{Machine, TimingReport};
use std::collections::HashMap;
use std::path::Path;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};

/// What one configuration gave.
#[derive(Clone, Debug)]
pub struct PointResult {
    /// hw against golden.
    pub error: Comparison,
    /// Timing figures; `None` when the point ran without the timing model.
    pub timing: Option<TimingReport>,
    /// Area and clock of the configuration.
    pub cost: CostReport,
    /// Counters of every datapath.
    pub datapaths: DatapathStats,
    /// Host time of this point's hardware and timing models, ms (the golden render it
    /// shares with other points is not included).
    pub wall_ms: f64,
}

impl PointResult {
    /// Wraps plus saturations over every datapath.
    pub fn overflows(&self) -> u64 {
        self.datapaths.overflows()
    }

    /// Cycles per frame (0 without the timing model).
    pub fn cycles(&self) -> u64 {
        self.timing.as_ref().map_or(0, |t| t.cycles)
    }
}

/// How a point's area is priced: by the calibrated model, or from Yosys where RTL exists
/// (the model elsewhere) when a synthesizer is given.
#[derive(Clone, Copy)]
pub struct Pricing<'a> {
    /// The calibrated cost model.
    pub model: &'a CostModel,
    /// Yosys (with its cache), when `--cost synth`.
    pub synth: Option<&'a Synthesizer>,
}

/// Render `cfg`'s hardware model of `scene`, optionally time it, and compare with `golden`;
/// area from the model.
pub fn evaluate(
    scene: &Scene,
    cfg: &HwConfig,
    source: &Path,
    golden: &Frame,
    cost_model: &CostModel,
    with_timing: bool,
) -> Result<PointResult, Error> {
    let pricing = Pricing {
        model: cost_model,
        synth: None,
    };
    evaluate_with(scene, cfg, source, golden, pricing, with_timing)
}

/// [`evaluate`] with the area priced as `pricing` says.
pub fn evaluate_with(
    scene: &Scene,
    cfg: &HwConfig,
    source: &Path,
    golden: &Frame,
    pricing: Pricing,
    with_timing: bool,
) -> Result<PointResult, Error> {
    let start = std::time::Instant::now();
    // Each point's own copy of the primitives' constant caches (`arith::Lits` keeps one
    // datapath's words: shared, only the first point's formats would get them).
    let scene = &scene.clone();
    let hwr = hw::render(scene, cfg, source, with_timing)?;
    let timing = match &hwr.work {
        Some(work) if with_timing => {
            let has_pmu = crate::hw::has_pmu(&hwr.units);
            let tcfg = cfg.timing();
            let (run, _) = Machine::new(work, &tcfg, has_pmu)
                .run()
                .map_err(|e| Error::input(source, "", e.to_string()))?;
            Some(TimingReport::new(&run, &tcfg, work, has_pmu))
        }
        _ => None,
    };
    let error = compare(golden, &hwr.frame, scene.camera.far - scene.camera.near);
    let cost = match pricing.synth {
        Some(s) => {
            crate::cost::synthesized::estimate(pricing.model, s, cfg, &hwr.units, hwr.tree_nodes)?
        }
        None => estimate_with(pricing.model, cfg, &hwr.units, hwr.tree_nodes),
    };
    Ok(PointResult {
        error,
        timing,
        cost,
        datapaths: hwr.datapaths,
        wall_ms: start.elapsed().as_secs_f64() * 1e3,
    })
}

/// Golden frames by algorithm settings, rendered on first use and dropped after the last
/// point that needs one (so a sweep over the root solver does not hold every frame).
pub struct GoldenCache<'s> {
    scene: &'s Scene,
    slots: Vec<Mutex<Slot>>,
    group_of: Vec<usize>,
}

struct Slot {
    options: Options,
    frame: Option<Arc<Frame>>,
    remaining: usize,
}

impl<'s> GoldenCache<'s> {
    /// A cache for points whose algorithm settings are `options[i]`.
    pub fn new(scene: &'s Scene, options: Vec<Options>) -> Self {
        let mut by_key: HashMap<String, usize> = HashMap::new();
        let mut slots: Vec<Slot> = Vec::new();
        let mut group_of = Vec::with_capacity(options.len());
        for o in options {
            let key = format!("{o:?}");
            let g = *by_key.entry(key).or_insert_with(|| {
                slots.push(Slot {
                    options: o.clone(),
                    frame: None,
                    remaining: 0,
                });
                slots.len() - 1
            });
            slots[g].remaining += 1;
            group_of.push(g);
        }
        GoldenCache {
            scene,
            slots: slots.into_iter().map(Mutex::new).collect(),
            group_of,
        }
    }

    /// Distinct algorithm settings (golden renders needed).
    pub fn groups(&self) -> usize {
        self.slots.len()
    }

    /// The golden frame of point `i`, rendering it (in the caller's pool) if needed.
    pub fn get(&self, i: usize) -> Result<Arc<Frame>, Error> {
        let mut s = self.slots[self.group_of[i]]
            .lock()
            .unwrap_or_else(|e| e.into_inner());
        if let Some(f) = &s.frame {
            return Ok(f.clone());
        }
        let (f, _) = crate::golden::render(self.scene, &s.options)?;
        let f = Arc::new(f);
        s.frame = Some(f.clone());
        Ok(f)
    }

    /// Point `i` is done with its frame.
    pub fn release(&self, i: usize) {
        let mut s = self.slots[self.group_of[i]]
            .lock()
            .unwrap_or_else(|e| e.into_inner());
        s.remaining = s.remaining.saturating_sub(1);
        if s.remaining == 0 {
            s.frame = None;
        }
    }
}

/// Run `f(0..n)` with up to `jobs` at once, each call inside its own rayon pool; results
/// in index order. `done` is called after each item (for a progress bar). The first error
/// (by index) stops the run.
pub fn run_indexed<T: Send>(
    jobs: usize,
    n: usize,
    f: impl Fn(usize) -> Result<T, Error> + Sync,
    done: impl Fn() + Sync,
) -> Result<Vec<T>, Error> {
    if n == 0 {
        return Ok(Vec::new());
    }
    let jobs = jobs.clamp(1, n);
    let threads = rayon::current_num_threads().max(1);
    let per_pool = (threads / jobs).max(1);
    let pools: Vec<rayon::ThreadPool> = (0..jobs)
        .map(|_| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(per_pool)
                .build()
                .map_err(|e| Error::input(Path::new("<command line>"), "--jobs", e.to_string()))
        })
        .collect::<Result<_, _>>()?;
    let next = AtomicUsize::new(0);
    let failed = AtomicBool::new(false);
    let results: Vec<Mutex<Option<Result<T, Error>>>> = (0..n).map(|_| Mutex::new(None)).collect();
    std::thread::scope(|s| {
        for pool in &pools {
            s.spawn(|| {
                loop {
                    if failed.load(Ordering::Relaxed) {
                        break;
                    }
                    let i = next.fetch_add(1, Ordering::Relaxed);
                    if i >= n {
                        break;
                    }
                    let r = pool.install(|| f(i));
                    if r.is_err() {
                        failed.store(true, Ordering::Relaxed);
                    }
                    *results[i].lock().unwrap_or_else(|e| e.into_inner()) = Some(r);
                    done();
                }
            });
        }
    });
    let mut out = Vec::with_capacity(n);
    for r in results {
        match r.into_inner().unwrap_or_else(|e| e.into_inner()) {
            Some(Ok(v)) => out.push(v),
            Some(Err(e)) => return Err(e),
            None => {}
        }
    }
    Ok(out)
}

/// Worker threads in every pool together: the global pool's size (`RAYON_NUM_THREADS` or
/// the cores).
pub fn default_jobs() -> usize {
    rayon::current_num_threads().max(1)
}
