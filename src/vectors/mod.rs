//! Golden test vectors for RTL (`docs/test-vectors.md`): per unit and per sub-unit of the
//! root solver, the inputs and expected outputs of every transaction the bit-accurate
//! model ran, as hex words that Verilog `$readmemh` reads as they are, the memory images
//! the RTL reads besides, and a JSON manifest of the fields, their formats and the
//! corner cases the transactions cover.
//!
//! ```no_run
//! use convpipe::vectors::{self, Options};
//! # fn main() -> Result<(), convpipe::Error> {
//! let scene = convpipe::scene::Scene::load("scenes/fig8.toml".as_ref())?;
//! let path = std::path::Path::new("hw_model/default.toml");
//! let text = std::fs::read_to_string(path).unwrap();
//! let m = vectors::run(&scene, &text, path, &Options::default(), "out/vectors".as_ref())?;
//! println!("{} targets", m.units.len());
//! # Ok(()) }
//! ```
//!
//! The layouts follow from the configuration alone (its formats and `[limits]`), the
//! walk is the traversal's own on the tapped arithmetic ([`tap`]), and the files are
//! written as the walk goes ([`sink`]). `hw_model/rtl/` holds the reference RTL and
//! benches that prove the files usable.

pub mod coverage;
pub mod directed;
pub mod funits;
pub mod layout;
pub mod memory;
pub mod pack;
pub mod record;
pub mod sha256;
pub mod sink;
pub mod subunits;
pub mod tap;
pub mod target;

use crate::Error;
use crate::arith::fixed::Format;
use crate::hw::{self, HwConfig};
use crate::pipeline::{Datapaths, FunctionUnit, Stage, UnitId};
use crate::scene::Scene;
use crate::traversal::{Setup, Traversal};
use coverage::{Cases, Coverage};
use layout::{Field, Layout};
use record::{Dps, Recorder, Shared};
use serde::Serialize;
use sink::{Out, Take};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use tap::Tap;
pub use target::Target;

/// What to write.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Options {
    /// Only these targets (each one the scene instantiates); all of them when `None`.
    pub units: Option<Vec<Target>>,
    /// The first `N` transactions of each target in walk order.
    pub limit: Option<u64>,
    /// `N` transactions of each target spread over the frame, with a seed: a uniform
    /// sample, the same for the same seed.
    pub sample: Option<(u64, u64)>,
    /// Only tiles overlapping this pixel rectangle `[x0, y0, x1, y1]` (inclusive).
    pub tiles: Option<[u32; 4]>,
    /// Add directed transactions that hit the corner cases the frame may miss.
    pub directed: bool,
}

/// `manifest.json`.
#[derive(Clone, Debug, Serialize)]
pub struct Manifest {
    /// Always `"convpipe vectors"`: marks a directory this tool may replace.
    pub generator: String,
    /// The version that wrote it.
    pub convpipe_version: String,
    /// The scene.
    pub scene: SceneInfo,
    /// The configuration, verbatim.
    pub config: ConfigInfo,
    /// The pixel rectangle `[x0, y0, x1, y1]` (inclusive) whose tiles were walked.
    pub region: [u32; 4],
    /// `--limit`.
    pub limit: Option<u64>,
    /// `--sample N --seed S`.
    pub sample: Option<SampleInfo>,
    /// Whether directed transactions were added (`--directed`).
    pub directed: bool,
    /// The order transactions appear in.
    pub order: String,
    /// Every unit and sub-unit the scene instantiates (not only those written).
    pub instantiated: Vec<Target>,
    /// The configuration's hardware limits and what the scene needed of each.
    pub limits: BTreeMap<String, LimitInfo>,
    /// The targets written, by name.
    pub units: BTreeMap<String, UnitEntry>,
}

/// `--sample`.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct SampleInfo {
    /// Transactions per target.
    pub n: u64,
    /// The seed.
    pub seed: u64,
}

/// One hardware limit.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct LimitInfo {
    /// The configuration's value.
    pub limit: u64,
    /// The most the scene's walk needed.
    pub needed: u64,
}

/// Where the vectors came from.
#[derive(Clone, Debug, Serialize)]
pub struct SceneInfo {
    /// The scene file.
    pub path: PathBuf,
    /// Its name.
    pub name: String,
    /// The image size walked.
    pub width: u32,
    /// See `width`.
    pub height: u32,
    /// The threshold `T` as the scene file gives it (the memory images hold its word).
    pub threshold: f64,
}

/// The hardware configuration, verbatim.
#[derive(Clone, Debug, Serialize)]
pub struct ConfigInfo {
    /// Its path.
    pub path: PathBuf,
    /// SHA-256 of `text` (what `sha256sum` prints for the file).
    pub sha256: String,
    /// The text.
    pub text: String,
}

/// One target's files.
#[derive(Clone, Debug, Serialize)]
pub struct UnitEntry {
    /// The function a function unit computes (`recip`, `sqrt`, `atan2`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub function: Option<String>,
    /// One line per transaction.
    pub stimulus: WordInfo,
    /// One line per transaction.
    pub response: WordInfo,
    /// Items that follow the transactions in a file of their own: transaction `k`'s
    /// are the next `count_field` of them (the root solver's spans).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub stream: Option<StreamInfo>,
    /// The memory images the RTL reads.
    pub memories: Vec<MemoryInfo>,
    /// The datapath formats the target computes in, by datapath name.
    pub formats: BTreeMap<String, Format>,
    /// The RTL's parameters (table bits, iterations, …), where it has some.
    #[serde(skip_serializing_if = "BTreeMap::is_empty")]
    pub params: BTreeMap<String, i64>,
    /// Transactions: lines in each file.
    pub count: u64,
    /// More transactions of the frame exist than were written (`--limit`, `--sample`).
    pub limited: bool,
    /// Of `count`, the frame's transactions seen (before `--limit`/`--sample`).
    pub frame_count: u64,
    /// The directed transactions (`--directed`): the last `count` lines.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub directed: Option<DirectedInfo>,
    /// Corner cases hit.
    pub coverage: Coverage,
}

/// Where the directed transactions are.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct DirectedInfo {
    /// The first one's line (0-based).
    pub first: u64,
    /// How many.
    pub count: u64,
}

/// One file's word.
#[derive(Clone, Debug, Serialize)]
pub struct WordInfo {
    /// The file.
    pub file: String,
    /// Sum of the field widths.
    pub word_bits: u32,
    /// Hex digits per line (`word_bits` rounded up to whole digits, zero-extended).
    pub hex_digits: u32,
    /// Most significant first.
    pub fields: Vec<Field>,
}

impl WordInfo {
    /// The entry of `file` holding words of `l`.
    pub fn of(file: &str, l: &Layout) -> WordInfo {
        WordInfo {
            file: file.to_string(),
            word_bits: l.word_bits(),
            hex_digits: l.hex_digits(),
            fields: l.fields().to_vec(),
        }
    }
}

/// A stream of items.
#[derive(Clone, Debug, Serialize)]
pub struct StreamInfo {
    /// Its name.
    pub name: String,
    /// The stimulus field holding each transaction's number of items.
    pub count_field: String,
    /// Items in the file.
    pub count: u64,
    /// The item word.
    #[serde(flatten)]
    pub word: WordInfo,
}

/// A memory image.
#[derive(Clone, Debug, Serialize)]
pub struct MemoryInfo {
    /// Its name (`<target>.<name>.mem.hex`).
    pub name: String,
    /// Words.
    pub depth: usize,
    /// The word.
    #[serde(flatten)]
    pub word: WordInfo,
}

fn cli_error(flag: &str, msg: String) -> Error {
    Error::input(Path::new("<command line>"), flag, msg)
}

/// The datapaths a target computes in, with the names reports give them and whether each
/// is a function unit's output.
fn datapaths_of(t: Target, dp: &Dps) -> Vec<(crate::arith::fixed::Datapath, String, bool)> {
    let field_out = |dps: &mut Vec<(crate::arith::fixed::Datapath, String, bool)>| {
        for (k, d) in dp.outs.iter().enumerate() {
            if *d != dp.field && !dps.iter().any(|(x, _, _)| x == d) {
                let n = ["recip", "sqrt", "atan2"][k];
                dps.push((*d, format!("field.{n}"), true));
            }
        }
    };
    let mut v = Vec::new();
    match t {
        Target::Unit(UnitId::CoefficientTransformer | UnitId::EnvelopeTester) => {
            v.push((dp.coef, "coefficient".into(), false));
        }
        Target::Unit(UnitId::PerturbationMax | UnitId::BinaryDepth) => {
            v.push((dp.coef, "coefficient".into(), false));
            v.push((dp.pert, "perturbation".into(), false));
        }
        Target::Function(f) => {
            let k = match f {
                FunctionUnit::Recip => 0,
                FunctionUnit::Sqrt => 1,
                FunctionUnit::Atan2 => 2,
            };
            let out = dp.outs[k];
            let name = if out == dp.field {
                "field".to_string()
            } else {
                format!("field.{}", f.name())
            };
            v.push((out, name, true));
        }
        _ => {
            v.push((dp.field, "field".into(), false));
            field_out(&mut v);
        }
    }
    v
}

/// Every check of the command line and the scene against the configuration that can be
/// made before the walk, and the targets to write.
fn plan(
    scene: &Scene,
    cfg: &HwConfig,
    cfg_path: &Path,
    setup: &Setup,
    available: &[Target],
    opts: &Options,
) -> Result<(Vec<Target>, [u32; 4], Take), Error> {
    let lim = &cfg.limits;
    if scene.primitives.len() as u64 > u64::from(lim.primitives) {
        return Err(Error::input(
            cfg_path,
            "limits.primitives",
            format!(
                "the scene needs {} (it has {} primitives), the configuration allows {}",
                scene.primitives.len(),
                scene.primitives.len(),
                lim.primitives
            ),
        ));
    }
    let most = setup
        .shells
        .iter()
        .map(|s| s.tree.len() as u64 - 1)
        .max()
        .unwrap_or(0);
    if most > u64::from(lim.perturbations_per_shell) {
        return Err(Error::input(
            cfg_path,
            "limits.perturbations_per_shell",
            format!(
                "the scene needs {most} (a shell with {most} perturbations), the configuration \
                 allows {}",
                lim.perturbations_per_shell
            ),
        ));
    }
    let want = match &opts.units {
        None => available.to_vec(),
        Some(list) => {
            if list.is_empty() {
                return Err(cli_error("--units", "names no unit".into()));
            }
            for u in list {
                if !available.contains(u) {
                    let names: Vec<String> = available.iter().map(|u| u.name()).collect();
                    return Err(cli_error(
                        "--units",
                        format!(
                            "`{u}` is not instantiated by this scene (it has {})",
                            names.join(", ")
                        ),
                    ));
                }
            }
            available
                .iter()
                .copied()
                .filter(|u| list.contains(u))
                .collect()
        }
    };
    let (w, h) = (scene.image.width, scene.image.height);
    let region = match opts.tiles {
        None => [0, 0, w - 1, h - 1],
        Some(r) => {
            if r[0] > r[2] || r[1] > r[3] || r[2] >= w || r[3] >= h {
                return Err(cli_error(
                    "--tiles",
                    format!(
                        "need X0 <= X1 < {w} and Y0 <= Y1 < {h} (the image), got {},{},{},{}",
                        r[0], r[1], r[2], r[3]
                    ),
                ));
            }
            r
        }
    };
    let take = match (opts.limit, opts.sample) {
        (Some(_), Some(_)) => {
            return Err(cli_error(
                "--sample",
                "takes N spread over the frame; --limit takes the first N: give one".into(),
            ));
        }
        (Some(0), _) => return Err(cli_error("--limit", "must be at least 1".into())),
        (_, Some((0, _))) => return Err(cli_error("--sample", "must be at least 1".into())),
        (Some(n), None) => Take::First(n),
        (None, Some((n, seed))) => Take::Sample { n, seed },
        (None, None) => Take::All,
    };
    Ok((want, region, take))
}

/// Everything a target's manifest entry says beside its files.
fn entry_extras(t: Target, cfg: &HwConfig, dp: &Dps) -> (Option<String>, BTreeMap<String, i64>) {
    let mut params = BTreeMap::new();
    let function = match t {
        Target::Function(f) => {
            let u = dp.field.units();
            match f {
                FunctionUnit::Recip => {
                    params.insert("table_bits".into(), i64::from(u.recip.table_bits));
                    params.insert("iterations".into(), i64::from(u.recip.iterations));
                }
                FunctionUnit::Sqrt => {
                    params.insert("table_bits".into(), i64::from(u.sqrt.table_bits));
                    params.insert("iterations".into(), i64::from(u.sqrt.iterations));
                }
                FunctionUnit::Atan2 => {
                    params.insert("iterations".into(), i64::from(u.atan2.iterations));
                    params.insert("stage_iters".into(), i64::from(u.atan2.stage_iterations));
                }
            }
            Some(f.name().to_string())
        }
        Target::Stage(Stage::Isolate) => {
            params.insert("levels".into(), i64::from(cfg.root_solver.root_levels));
            None
        }
        Target::Unit(UnitId::PerturbationMax | UnitId::BinaryDepth) => {
            params.insert("nodes".into(), cfg.limits.nodes() as i64);
            None
        }
        Target::Unit(UnitId::RootSolver) => {
            params.insert("spans".into(), i64::from(cfg.limits.spans_per_ray));
            params.insert("primitives".into(), i64::from(cfg.limits.primitives));
            None
        }
        _ => None,
    };
    (function, params)
}

/// Run the hardware model of configuration `cfg_text` (read from `cfg_path`) over
/// `scene` and write the vector set into `dir`, atomically: the files are written into a
/// temporary sibling directory as the walk goes, which is renamed into place at the end,
/// so `dir` never holds a partial set. An existing `dir` is replaced only when it is
/// empty or an earlier vector set (its manifest names this generator).
pub fn run(
    scene: &Scene,
    cfg_text: &str,
    cfg_path: &Path,
    opts: &Options,
    dir: &Path,
) -> Result<Manifest, Error> {
    run_with(
        scene,
        cfg_text,
        cfg_path,
        opts,
        dir,
        crate::progress::Progress::NONE,
    )
}

/// [`run`], telling `progress` the blocks of the frame the walk has done (for a
/// progress display).
pub fn run_with(
    scene: &Scene,
    cfg_text: &str,
    cfg_path: &Path,
    opts: &Options,
    dir: &Path,
    progress: crate::progress::Progress<'_>,
) -> Result<Manifest, Error> {
    let cfg = HwConfig::parse(cfg_text, cfg_path)?;
    let fx = hw::datapaths(&cfg, cfg_path)?;
    let shells = scene.shells();
    let setup = Setup::new(scene, &shells)?;
    let instantiated = hw::instantiated_units(scene, &shells);
    let available = Target::of(&instantiated);
    let (want, region, take) = plan(scene, &cfg, cfg_path, &setup, &available, opts)?;
    let (parent, name) = out_parent(dir)?;
    let tag = format!(
        "{}-{}",
        std::process::id(),
        std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map_or(0, |d| d.as_nanos())
    );
    std::fs::create_dir_all(&parent).map_err(|e| Error::io(&parent, e))?;
    let tmp = parent.join(format!(".{name}.partial-{tag}"));
    std::fs::create_dir(&tmp).map_err(|e| Error::io(&tmp, e))?;
    let result = fill(
        scene, &cfg, cfg_text, cfg_path, &fx, &setup, available, want, region, take, opts, &tmp,
        progress,
    )
    .and_then(|m| swap_in(&tmp, dir, &parent.join(format!(".{name}.old-{tag}"))).map(|()| m));
    if result.is_err() {
        let _ = std::fs::remove_dir_all(&tmp);
    }
    result
}

/// The walk and every file, into `tmp`.
#[allow(clippy::too_many_arguments)]
fn fill(
    scene: &Scene,
    cfg: &HwConfig,
    cfg_text: &str,
    cfg_path: &Path,
    fx: &Datapaths<crate::arith::fixed::Fx>,
    setup: &Setup,
    available: Vec<Target>,
    want: Vec<Target>,
    region: [u32; 4],
    take: Take,
    opts: &Options,
    tmp: &Path,
    progress: crate::progress::Progress<'_>,
) -> Result<Manifest, Error> {
    let options = cfg.options();
    let field = fx.field.datapath();
    let dp = Dps {
        coef: fx.coef.datapath(),
        pert: fx.pert.datapath(),
        field,
        outs: pack::funit_outputs(field),
    };
    let shape = pack::Shape::new(cfg, field);
    let spill = tmp.join(".spill");
    std::fs::create_dir(&spill).map_err(|e| Error::io(&spill, e))?;
    let src = memory::Sources {
        shape: &shape,
        field,
        coef: dp.coef,
        prims: &scene.primitives,
        threshold: scene.threshold,
        setup,
        root: &options.root,
    };
    let mut memories = Vec::new();
    let mut outs = Vec::new();
    let mut targets = Vec::new();
    for &t in &want {
        let cases = Cases::new(
            t,
            &datapaths_of(t, &dp)
                .iter()
                .map(|(d, n, o)| (*d, n.as_str(), *o))
                .collect::<Vec<_>>(),
        );
        let words = pack::words(t, &shape);
        let infos = memory::of(t, &src)
            .iter()
            .map(|m| m.write(tmp, &t.name()))
            .collect::<Result<Vec<_>, _>>()?;
        memories.push(infos);
        outs.push(Out::create(
            tmp,
            &t.name(),
            words.stream.as_ref().map(|(n, _)| *n),
            take,
            cases.len(),
        )?);
        targets.push((t, cases, words));
    }
    let coherence = crate::pipeline::coherence_level(setup.levels, options.depth_tile_levels);
    let shared = Arc::new(Shared::new(
        targets,
        region,
        options.envelope,
        options.depth_levels,
        coherence.map(|l| 1u32 << (setup.levels - l)),
        shape,
        dp,
        &scene.primitives,
        scene.threshold,
        options.root.root_levels,
        spill.clone(),
    ));
    let tdp = Datapaths {
        coef: Tap(fx.coef),
        pert: Tap(fx.pert),
        field: Tap(fx.field),
    };
    let mut rec = Recorder::new(Arc::clone(&shared), outs);
    progress.stage("recording and writing vectors", 1, 1);
    Traversal::new(scene, setup, &options, tdp)
        .with_progress(progress)
        .walk(&mut rec);
    tap::log_funits(false);
    if let Some(e) = rec.error.take() {
        return Err(e);
    }
    let lim = &cfg.limits;
    for (key, needed, limit) in [
        ("limits.shells_per_tile", rec.max_live, lim.shells_per_tile),
        ("limits.spans_per_ray", rec.max_spans, lim.spans_per_ray),
    ] {
        if needed > limit {
            return Err(Error::input(
                cfg_path,
                key,
                format!("the scene needs {needed}, the configuration allows {limit}"),
            ));
        }
    }
    let mut outs = rec.outs.take().unwrap_or_default();
    for o in &mut outs {
        o.end_frame()?;
    }
    if opts.directed {
        directed::add(&shared, &mut outs, setup, &options, &tdp)?;
    }
    for o in &mut outs {
        o.finish()?;
    }
    std::fs::remove_dir_all(&spill).map_err(|e| Error::io(&spill, e))?;
    let mut units = BTreeMap::new();
    for (k, (o, mems)) in outs.iter().zip(memories).enumerate() {
        let t = shared.targets[k];
        let words = &shared.words[k];
        let n = t.name();
        let (function, params) = entry_extras(t, cfg, &dp);
        let formats = datapaths_of(t, &dp)
            .into_iter()
            .map(|(d, name, _)| (name, d.format()))
            .chain(match t {
                Target::Unit(
                    UnitId::BinaryDepth | UnitId::PerturbationMax | UnitId::EnvelopeTester,
                ) => {
                    vec![("perturbation".to_string(), dp.pert.format())]
                }
                _ => Vec::new(),
            })
            .collect();
        units.insert(
            n.clone(),
            UnitEntry {
                function,
                stimulus: WordInfo::of(&format!("{n}.stim.hex"), &words.stim),
                response: WordInfo::of(&format!("{n}.resp.hex"), &words.resp),
                stream: words.stream.as_ref().map(|(s, l)| StreamInfo {
                    name: s.to_string(),
                    count_field: s.to_string(),
                    count: o.stream_count,
                    word: WordInfo::of(&format!("{n}.{s}.hex"), l),
                }),
                memories: mems,
                formats,
                params,
                count: o.count,
                limited: o.limited(),
                frame_count: o.seen,
                directed: (o.directed > 0).then(|| DirectedInfo {
                    first: o.count - o.directed,
                    count: o.directed,
                }),
                coverage: shared.cases[k].report(&o.cov_frame, &o.cov_directed),
            },
        );
    }
    let mut limits = BTreeMap::new();
    let most_pert = setup
        .shells
        .iter()
        .map(|s| s.tree.len() as u64 - 1)
        .max()
        .unwrap_or(0);
    for (k, limit, needed) in [
        (
            "shells_per_tile",
            lim.shells_per_tile,
            u64::from(rec.max_live),
        ),
        ("spans_per_ray", lim.spans_per_ray, u64::from(rec.max_spans)),
        ("primitives", lim.primitives, scene.primitives.len() as u64),
        (
            "perturbations_per_shell",
            lim.perturbations_per_shell,
            most_pert,
        ),
    ] {
        limits.insert(
            k.to_string(),
            LimitInfo {
                limit: u64::from(limit),
                needed,
            },
        );
    }
    let coherent = coherence.is_some();
    let manifest = Manifest {
        generator: GENERATOR.into(),
        convpipe_version: env!("CARGO_PKG_VERSION").into(),
        scene: SceneInfo {
            path: scene.source.clone(),
            name: scene.name.clone(),
            width: scene.image.width,
            height: scene.image.height,
            threshold: scene.threshold,
        },
        config: ConfigInfo {
            path: cfg_path.to_path_buf(),
            sha256: sha256::hex_digest(cfg_text.as_bytes()),
            text: cfg_text.to_string(),
        },
        region,
        limit: opts.limit,
        sample: opts.sample.map(|(n, seed)| SampleInfo { n, seed }),
        directed: opts.directed,
        order: ORDER.to_string()
            + if coherent {
                "; a depth-coherence tile's own binary-depth searches precede those of the \
                 first pixel of it that is reached"
            } else {
                ""
            },
        instantiated: available,
        limits,
        units,
    };
    let p = tmp.join("manifest.json");
    let json = serde_json::to_string_pretty(&manifest).unwrap_or_default() + "\n";
    std::fs::write(&p, json).map_err(|e| Error::io(&p, e))?;
    Ok(manifest)
}

const ORDER: &str = "depth first over the quadtree from the root, children (i, j) in the \
    order (-1, 1), (1, 1), (-1, -1), (1, -1) (top left, top right, bottom left, bottom \
    right); within a tile, shells in scene order and nodes in tree pre-order; a pixel's \
    binary-depth searches precede its root solve; the root solver's sub-units' \
    transactions follow in the order of its solves";

const GENERATOR: &str = "convpipe vectors";

/// `dir`'s parent and name, after checking that `dir` may be replaced.
fn out_parent(dir: &Path) -> Result<(PathBuf, String), Error> {
    let name = dir
        .file_name()
        .ok_or_else(|| cli_error("--out", format!("`{}` names no directory", dir.display())))?
        .to_string_lossy()
        .into_owned();
    let parent = match dir.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    if dir.exists() && !replaceable(dir) {
        return Err(cli_error(
            "--out",
            format!(
                "`{}` exists and is not a vector set; remove it or choose another directory",
                dir.display()
            ),
        ));
    }
    Ok((parent, name))
}

/// Check, before any work, that [`run`] can put a vector set at `dir`: it is absent,
/// empty or an earlier vector set, and its parent accepts a new directory.
pub fn check_out_dir(dir: &Path) -> Result<(), Error> {
    if dir.is_dir() && !replaceable(dir) {
        return Err(cli_error(
            "--out",
            format!(
                "`{}` exists and is not a vector set; remove it or choose another directory",
                dir.display()
            ),
        ));
    }
    crate::io::check_output_dir(dir, "--out")
}

/// An empty directory, or one holding a manifest of ours.
fn replaceable(dir: &Path) -> bool {
    let Ok(mut entries) = std::fs::read_dir(dir) else {
        return false;
    };
    if entries.next().is_none() {
        return true;
    }
    std::fs::read_to_string(dir.join("manifest.json"))
        .ok()
        .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok())
        .is_some_and(|v| v["generator"] == GENERATOR)
}

/// Rename `tmp` to `dir`, moving an existing `dir` aside to `old` first and deleting it
/// after (a directory cannot be renamed over a non-empty one).
fn swap_in(tmp: &Path, dir: &Path, old: &Path) -> Result<(), Error> {
    if dir.exists() {
        std::fs::rename(dir, old).map_err(|e| Error::io(dir, e))?;
        if let Err(e) = std::fs::rename(tmp, dir) {
            let _ = std::fs::rename(old, dir);
            return Err(Error::io(dir, e));
        }
        std::fs::remove_dir_all(old).map_err(|e| Error::io(old, e))
    } else {
        std::fs::rename(tmp, dir).map_err(|e| Error::io(dir, e))
    }
}
