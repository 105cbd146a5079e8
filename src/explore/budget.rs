//! Measuring the error budget (docs/rendering.md §The error budget): the models of
//! [`crate::report::budget`]'s chain rendered, the independent ones at once.
//!
//! The wide model is the range probe of [`super::ranges`]: every datapath a 64-bit
//! saturating word with the integer bits its values need plus two and every other bit
//! fractional, its integer bits found from a first pass at 40. It depends on the scene
//! and the algorithm settings only (and on each format's rounding mode), not on any
//! datapath's width, so a datapath's own entry is the only one its format moves.
//!
//! Independent renders run at once, each in a rayon pool of its own (the fixed-point
//! counters are gathered per pool, [`super::run::run_indexed`]): first the reference, the
//! exact-root model and the probe's first pass (with golden and hw when the caller has
//! not rendered them), then the wide model and the datapaths' models.

use super::ranges::{
    PROBE_PASSES, Slot, next_probe_bits, probe_config, probe_settled, probe_start,
};
use super::run::run_indexed;
use crate::Error;
use crate::frame::Frame;
use crate::hw::{self, HwConfig, HwRender};
use crate::report::budget::{ErrorBudget, Frames, split};
use crate::scene::Scene;
use crate::{golden, reference};
use std::collections::BTreeMap;
use std::path::Path;

/// How the budget runs its models.
#[derive(Clone, Debug, PartialEq)]
pub struct BudgetOptions {
    /// The reference model's options.
    pub reference: reference::Options,
    /// Models rendered at once, each in its own pool (`threads / jobs` threads each).
    pub jobs: usize,
}

impl Default for BudgetOptions {
    fn default() -> Self {
        Self {
            reference: reference::Options::default(),
            jobs: super::run::default_jobs(),
        }
    }
}

/// Frames of the chain the caller has already rendered (`simulate` has golden and hw).
#[derive(Clone, Copy, Default)]
pub struct Known<'a> {
    /// The golden model under the configuration's algorithm settings.
    pub golden: Option<&'a Frame>,
    /// The hardware model of the configuration.
    pub hw: Option<&'a Frame>,
}

/// The wide model and, per datapath, the wide model with that datapath in its given
/// format.
pub struct WideModels {
    /// The wide model's integer bits per slot.
    pub bits: Vec<(Slot, i32)>,
    /// The wide model's configuration.
    pub config: HwConfig,
    /// Its render.
    pub wide: HwRender,
    /// The datapaths the scene uses, each with the render of the wide model with that
    /// datapath in its given format.
    pub datapaths: Vec<(Slot, HwRender)>,
}

/// `wide` with `slot` back in its format in `cfg`.
pub fn with_given(wide: &HwConfig, cfg: &HwConfig, slot: Slot) -> HwConfig {
    let mut c = wide.clone();
    if let Some(f) = slot.get(cfg) {
        slot.set(&mut c, f);
    }
    c
}

/// The slots whose datapaths formed a result in `r`, in slot order.
fn used_slots(cfg: &HwConfig, r: &HwRender) -> Vec<Slot> {
    Slot::all(cfg)
        .into_iter()
        .filter(|&s| {
            r.datapaths
                .datapaths
                .keys()
                .any(|n| Slot::of_datapath(n) == Some(s))
        })
        .collect()
}

/// Render the hardware model of `cfg` on a clone of `scene` (each configuration gets the
/// constant caches of its own formats, `arith::Lits`).
fn render_hw(scene: &Scene, cfg: &HwConfig, source: &Path) -> Result<HwRender, Error> {
    hw::render(&scene.clone(), cfg, source, false)
}

/// The wide model and the datapaths' models, starting from the probe's first pass
/// `first` (run with `bits`); later passes are run while the wide model overflows, as the
/// range probe does.
fn wide_from(
    scene: &Scene,
    cfg: &HwConfig,
    source: &Path,
    first: &HwRender,
    bits: Vec<(Slot, i32)>,
    jobs: usize,
) -> Result<WideModels, Error> {
    let all = Slot::all(cfg);
    let slots = used_slots(cfg, first);
    let mut bits = next_probe_bits(&all, &first.datapaths, &bits);
    for pass in 1..PROBE_PASSES {
        let config = probe_config(cfg, &bits);
        let mut renders = run_indexed(
            jobs,
            slots.len() + 1,
            |k| match k {
                0 => render_hw(scene, &config, source),
                k => render_hw(scene, &with_given(&config, cfg, slots[k - 1]), source),
            },
            || {},
        )?;
        let datapaths: Vec<(Slot, HwRender)> =
            slots.iter().copied().zip(renders.drain(1..)).collect();
        let wide = renders.pop().expect("the wide model");
        let next = next_probe_bits(&all, &wide.datapaths, &bits);
        let overflows = wide.datapaths.overflows();
        if probe_settled(pass, overflows, &bits, &next) || pass + 1 == PROBE_PASSES {
            return Ok(WideModels {
                bits,
                config,
                wide,
                datapaths,
            });
        }
        bits = next;
    }
    unreachable!("the last pass returns")
}

/// The wide model and the datapaths' models of `cfg` on `scene`: the range probe from
/// its first pass, `jobs` renders at once.
pub fn wide_models(
    scene: &Scene,
    cfg: &HwConfig,
    source: &Path,
    jobs: usize,
) -> Result<WideModels, Error> {
    let bits = probe_start(&Slot::all(cfg));
    let first = render_hw(scene, &probe_config(cfg, &bits), source)?;
    wide_from(scene, cfg, source, &first, bits, jobs)
}

/// What the first stage renders.
enum Stage1 {
    Reference,
    Exact,
    Probe,
    Golden,
    Hw,
}

/// A first-stage result.
enum Rendered {
    Frame(Frame),
    Exact(Frame, u64),
    Hw(Box<HwRender>),
}

impl Rendered {
    fn frame(self) -> Frame {
        match self {
            Rendered::Frame(f) | Rendered::Exact(f, _) => f,
            Rendered::Hw(r) => r.frame,
        }
    }
}

/// The error budget of `cfg`'s hardware model on `scene` against the reference; the
/// frames in `known` are used, not rendered again.
pub fn measure(
    scene: &Scene,
    cfg: &HwConfig,
    source: &Path,
    known: Known,
    opts: &BudgetOptions,
) -> Result<ErrorBudget, Error> {
    let mut jobs = vec![Stage1::Reference, Stage1::Exact, Stage1::Probe];
    if known.golden.is_none() {
        jobs.push(Stage1::Golden);
    }
    if known.hw.is_none() {
        jobs.push(Stage1::Hw);
    }
    let start = probe_start(&Slot::all(cfg));
    let mut out = run_indexed(
        opts.jobs,
        jobs.len(),
        |k| {
            Ok(match jobs[k] {
                Stage1::Reference => {
                    Rendered::Frame(reference::render_with(scene, &opts.reference).0)
                }
                Stage1::Exact => {
                    let (f, s) = golden::render(scene, &golden::exact_roots(&cfg.options()))?;
                    let hits = s.extra.get("refine_budget_hits").copied().unwrap_or(0);
                    Rendered::Exact(f, hits)
                }
                Stage1::Probe => Rendered::Hw(Box::new(render_hw(
                    scene,
                    &probe_config(cfg, &start),
                    source,
                )?)),
                Stage1::Golden => Rendered::Frame(golden::render(scene, &cfg.options())?.0),
                Stage1::Hw => Rendered::Hw(Box::new(render_hw(scene, cfg, source)?)),
            })
        },
        || {},
    )?
    .into_iter();
    let reference = out.next().expect("reference").frame();
    let (exact, exact_hits) = match out.next() {
        Some(Rendered::Exact(f, h)) => (f, h),
        _ => unreachable!("the second job is the exact-root model"),
    };
    let Some(Rendered::Hw(first)) = out.next() else {
        unreachable!("the third job is the probe")
    };
    let golden_own = known
        .golden
        .is_none()
        .then(|| out.next().expect("golden").frame());
    let hw_own = known.hw.is_none().then(|| out.next().expect("hw").frame());
    let golden = known.golden.or(golden_own.as_ref()).expect("golden");
    let hw = known.hw.or(hw_own.as_ref()).expect("hw");
    let wide = wide_from(scene, cfg, source, &first, start, opts.jobs)?;
    let datapaths = wide
        .datapaths
        .iter()
        .map(|(s, r)| {
            let given = s.get(cfg).map(|f| f.to_string()).unwrap_or_default();
            (s.name().to_string(), given, &r.frame)
        })
        .collect();
    let frames = Frames {
        reference: &reference,
        exact: &exact,
        golden,
        wide: &wide.wide.frame,
        datapaths,
        hw,
    };
    let wide_formats = wide
        .datapaths
        .iter()
        .filter_map(|(s, _)| Some((s.name().to_string(), s.get(&wide.config)?.to_string())))
        .collect::<BTreeMap<_, _>>();
    Ok(split(
        &frames,
        scene.camera.far - scene.camera.near,
        wide_formats,
        exact_hits,
    ))
}
