//! The bit-accurate hardware model: the same traversal and units as the golden model,
//! instantiated with the runtime fixed-point formats of a [`HwConfig`].

pub mod config;

pub use config::HwConfig;

use crate::arith::datapath::Datapath;
use crate::arith::fixed::Fx;
use crate::arith::stats::{self, DatapathStats};
use crate::field::Kind;
use crate::frame::{Frame, RenderStats};
use crate::pipeline::{Datapaths, FunctionUnit, Instance, UnitId, WorkTree};
use crate::scene::Scene;
use crate::shell::Shell;
use crate::traversal::{Setup, Traversal};
use std::collections::BTreeSet;
use std::path::Path;

/// What one hardware-model render produced.
pub struct HwRender {
    /// The rendered frame.
    pub frame: Frame,
    /// What the render counted.
    pub stats: RenderStats,
    /// Overflows, saturations and ranges per datapath.
    pub datapaths: DatapathStats,
    /// The work the timing model replays, when asked for.
    pub work: Option<WorkTree>,
    /// The units and sub-units this scene instantiates.
    pub units: Vec<Instance>,
    /// Nodes of the scene's largest perturbation tree (1 when no shell has
    /// perturbations): the tree the perturbation max and binary-depth units hold.
    pub tree_nodes: usize,
}

/// Nodes of the largest perturbation tree of `shells` (a base and its perturbations).
pub fn tree_nodes(shells: &[Shell]) -> usize {
    shells
        .iter()
        .map(|s| 1 + s.form.perturbation_count())
        .max()
        .unwrap_or(1)
}

/// The datapaths of a configuration.
pub fn datapaths(cfg: &HwConfig, source: &Path) -> Result<Datapaths<Fx>, crate::Error> {
    let fu = &cfg.function_units;
    let mk = |name: &str, f| {
        Datapath::new(name, f, fu)
            .map_err(|e| crate::Error::input(source, format!("formats.{name}"), e.to_string()))
    };
    let coef = mk("coefficient", cfg.formats.coefficient)?;
    let pert = mk("perturbation", cfg.formats.perturbation)?;
    let field = mk("field", cfg.formats.field)?;
    Ok(Datapaths {
        coef: Fx::from_f64(0.0, coef),
        pert: Fx::from_f64(0.0, pert),
        field: Fx::from_f64(0.0, field),
    })
}

/// The units and sub-units `scene` needs, in pipeline order: no perturbation max unit
/// without perturbations, a field datapath only for the primitive kinds present, and only
/// the function units those kinds use.
pub fn instantiated_units(scene: &Scene, shells: &[Shell]) -> Vec<Instance> {
    let mut v = vec![Instance::Unit(UnitId::CoefficientTransformer)];
    if shells.iter().any(|s| s.form.perturbation_count() > 0) {
        v.push(Instance::Unit(UnitId::PerturbationMax));
    }
    v.push(Instance::Unit(UnitId::EnvelopeTester));
    v.push(Instance::Unit(UnitId::BinaryDepth));
    v.push(Instance::Unit(UnitId::RootSolver));
    let kinds: BTreeSet<Kind> = scene.primitives.iter().map(|p| p.kind()).collect();
    let mut funits = BTreeSet::new();
    for &k in &kinds {
        v.push(Instance::Field(k));
        funits.extend(FunctionUnit::used_by(k));
    }
    v.push(Instance::Polynomial);
    v.extend(funits.into_iter().map(Instance::Function));
    v
}

/// Whether `units` (as [`instantiated_units`] gives them) include the perturbation max
/// unit: the timing model then has the unit and its link.
pub fn has_pmu(units: &[Instance]) -> bool {
    units.contains(&Instance::Unit(UnitId::PerturbationMax))
}

/// Render `scene` with the hardware model of `cfg`; `record` keeps the work tree for the
/// timing model.
pub fn render(
    scene: &Scene,
    cfg: &HwConfig,
    cfg_source: &Path,
    record: bool,
) -> Result<HwRender, crate::Error> {
    render_with(
        scene,
        cfg,
        cfg_source,
        record,
        crate::progress::Progress::NONE,
    )
}

/// [`render`], telling `progress` how many of the frame's blocks are done.
pub fn render_with(
    scene: &Scene,
    cfg: &HwConfig,
    cfg_source: &Path,
    record: bool,
    progress: crate::progress::Progress<'_>,
) -> Result<HwRender, crate::Error> {
    let start = std::time::Instant::now();
    let shells = scene.shells();
    let setup = Setup::new(scene, &shells)?;
    let mut r = render_prepared(scene, (&shells, &setup), cfg, cfg_source, record, progress)?;
    r.stats.wall_ms = start.elapsed().as_secs_f64() * 1e3;
    Ok(r)
}

/// [`render`] with the scene's shells built and projected into the root box already, so
/// that models rendering one scene build its shells once; `progress` is told the blocks
/// done.
pub fn render_prepared(
    scene: &Scene,
    (shells, setup): (&[Shell], &Setup),
    cfg: &HwConfig,
    cfg_source: &Path,
    record: bool,
    progress: crate::progress::Progress<'_>,
) -> Result<HwRender, crate::Error> {
    let start = std::time::Instant::now();
    let dp = datapaths(cfg, cfg_source)?;
    let opts = cfg.options();
    // This thread's counters before the render are put back afterwards: the render's
    // blocks bring their counts here (see `Traversal::render_recorded`), so `take` holds
    // this render's work and nothing of renders sharing the rayon pool.
    let outer = stats::take_tally();
    let t = Traversal::new(scene, setup, &opts, dp).with_progress(progress);
    let (frame, counters, work) = if record {
        let (frame, counters, work) = t.render_recorded();
        (frame, counters, Some(work))
    } else {
        let (frame, counters) = t.render();
        (frame, counters, None)
    };
    let datapaths = stats::take();
    stats::absorb(&outer);
    let ms = start.elapsed().as_secs_f64() * 1e3;
    Ok(HwRender {
        frame,
        stats: counters.to_stats("hw", ms),
        datapaths,
        work,
        units: instantiated_units(scene, shells),
        tree_nodes: tree_nodes(shells),
    })
}
