//! Golden test vectors for RTL (docs/hardware.md §Test vectors): per unit, the inputs and
//! expected outputs of every transaction the bit-accurate model ran, as hex words that
//! Verilog `$readmemh` reads as they are, with a JSON manifest of the fields.
//!
//! ```no_run
//! use convpipe::vectors::{self, Options};
//! # fn main() -> Result<(), convpipe::Error> {
//! let scene = convpipe::scene::Scene::load("scenes/fig8.toml".as_ref())?;
//! let path = std::path::Path::new("hw_model/default.toml");
//! let text = std::fs::read_to_string(path).unwrap();
//! let set = vectors::generate(&scene, &text, path, &Options::default())?;
//! vectors::write(&set, "out/vectors".as_ref())?;
//! # Ok(()) }
//! ```
//!
//! `docs/test-vectors.md` shows how a test bench reads them; `hw_model/rtl/` holds the
//! reference RTL and benches that prove the files usable.

pub mod funits;
pub mod layout;
pub mod pack;
pub mod record;
pub mod sha256;

use crate::Error;
use crate::hw::{self, HwConfig};
use crate::pipeline::{Instance, UnitId};
use crate::scene::Scene;
use crate::traversal::Setup;
use layout::Field;
use pack::UnitVectors;
use serde::Serialize;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// What to dump.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Options {
    /// Only these units (each must be one the scene instantiates); all of those when `None`.
    pub units: Option<Vec<UnitId>>,
    /// Most transactions per unit.
    pub limit: Option<u64>,
    /// Only tiles overlapping this pixel rectangle `[x0, y0, x1, y1]` (inclusive).
    pub tiles: Option<[u32; 4]>,
}

/// A whole vector set: the files' contents and the manifest that describes them.
#[derive(Clone, Debug)]
pub struct VectorSet {
    pub units: Vec<UnitVectors>,
    pub manifest: Manifest,
}

/// `manifest.json`.
#[derive(Clone, Debug, Serialize)]
pub struct Manifest {
    /// Always `"convpipe vectors"`: marks a directory this tool may replace.
    pub generator: String,
    pub convpipe_version: String,
    pub scene: SceneInfo,
    pub config: ConfigInfo,
    /// The pixel rectangle `[x0, y0, x1, y1]` (inclusive) whose tiles were walked.
    pub region: [u32; 4],
    pub limit: Option<u64>,
    /// The order transactions appear in.
    pub order: String,
    /// Every unit and sub-unit the scene instantiates (not only those written).
    pub instantiated: Vec<Instance>,
    /// The units written, by name.
    pub units: BTreeMap<String, UnitEntry>,
}

/// Where the vectors came from.
#[derive(Clone, Debug, Serialize)]
pub struct SceneInfo {
    pub path: PathBuf,
    pub name: String,
    pub width: u32,
    pub height: u32,
}

/// The hardware configuration, verbatim.
#[derive(Clone, Debug, Serialize)]
pub struct ConfigInfo {
    pub path: PathBuf,
    /// SHA-256 of `text` (what `sha256sum` prints for the file).
    pub sha256: String,
    pub text: String,
}

/// One unit's two files.
#[derive(Clone, Debug, Serialize)]
pub struct UnitEntry {
    pub stimulus: WordInfo,
    pub response: WordInfo,
    /// Transactions: lines in each file.
    pub count: usize,
    /// `count` reached `limit` (more transactions may exist).
    pub limited: bool,
}

/// One file's word.
#[derive(Clone, Debug, Serialize)]
pub struct WordInfo {
    pub file: String,
    /// Sum of the field widths.
    pub word_bits: u32,
    /// Hex digits per line (`word_bits` rounded up to whole digits, zero-extended).
    pub hex_digits: u32,
    /// Most significant first.
    pub fields: Vec<Field>,
}

fn cli_error(flag: &str, msg: String) -> Error {
    Error::input(Path::new("<command line>"), flag, msg)
}

/// Run the hardware model of configuration `cfg_text` (read from `cfg_path`) over
/// `scene` and collect every instantiated unit's transactions.
pub fn generate(
    scene: &Scene,
    cfg_text: &str,
    cfg_path: &Path,
    opts: &Options,
) -> Result<VectorSet, Error> {
    generate_with(
        scene,
        cfg_text,
        cfg_path,
        opts,
        crate::progress::Progress::NONE,
    )
}

/// The stages of [`generate_with`], in order, as its progress names them.
pub const STAGES: [&str; 2] = ["recording transactions", "packing vectors"];

/// [`generate`], telling `progress` each of [`STAGES`] as it starts and the blocks of
/// the frame the walk has done.
pub fn generate_with(
    scene: &Scene,
    cfg_text: &str,
    cfg_path: &Path,
    opts: &Options,
    progress: crate::progress::Progress<'_>,
) -> Result<VectorSet, Error> {
    let cfg = HwConfig::parse(cfg_text, cfg_path)?;
    let dp = hw::datapaths(&cfg, cfg_path)?;
    let shells = scene.shells();
    let setup = Setup::new(scene, &shells)?;
    let instantiated = hw::instantiated_units(scene, &shells);
    let present: Vec<UnitId> = UnitId::ALL
        .into_iter()
        .filter(|&u| instantiated.contains(&Instance::Unit(u)))
        .collect();
    let want = match &opts.units {
        None => present.clone(),
        Some(list) => {
            if list.is_empty() {
                return Err(cli_error("--units", "names no unit".into()));
            }
            for u in list {
                if !present.contains(u) {
                    let names: Vec<&str> = present.iter().map(|u| u.name()).collect();
                    return Err(cli_error(
                        "--units",
                        format!(
                            "`{}` is not instantiated by this scene (it has {})",
                            u.name(),
                            names.join(", ")
                        ),
                    ));
                }
            }
            present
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
    if opts.limit == Some(0) {
        return Err(cli_error("--limit", "must be at least 1".into()));
    }
    let limit = opts.limit.unwrap_or(u64::MAX);
    let options = cfg.options();
    let filter = record::Filter::new(want.clone(), region, limit, &options, setup.levels);
    let mut recorder = record::Recorder::new(filter);
    progress.stage(STAGES[0], 1, STAGES.len());
    crate::traversal::Traversal::new(scene, &setup, &options, dp)
        .with_progress(progress)
        .walk(&mut recorder);
    progress.stage(STAGES[1], 2, STAGES.len());
    let tx = recorder.tx;
    let coherent =
        crate::pipeline::coherence_level(setup.levels, options.depth_tile_levels).is_some();
    let coef = dp.coef.format();
    let pert = dp.pert.format();
    let field = dp.field.format();
    // The largest free-form tree (1 when no shell has perturbations).
    let nmax = setup.shells.iter().map(|s| s.tree.len()).max().unwrap_or(1);
    let units: Vec<UnitVectors> = want
        .iter()
        .map(|u| match u {
            UnitId::CoefficientTransformer => pack::coefficient_transformer(&tx, coef),
            UnitId::PerturbationMax => pack::perturbation_max(&tx, coef, pert, nmax),
            UnitId::EnvelopeTester => pack::envelope_tester(&tx, coef, pert),
            UnitId::BinaryDepth => {
                pack::binary_depth(&tx, coef, nmax, options.depth_levels, coherent)
            }
            UnitId::RootSolver => pack::root_solver(&tx, field, scene.primitives.len()),
        })
        .collect();
    let entries = units
        .iter()
        .map(|v| {
            let info = |l: &layout::Layout, ext: &str| WordInfo {
                file: format!("{}.{ext}.hex", v.unit.name()),
                word_bits: l.word_bits(),
                hex_digits: l.hex_digits(),
                fields: l.fields().to_vec(),
            };
            (
                v.unit.name().to_string(),
                UnitEntry {
                    stimulus: info(&v.stim, "stim"),
                    response: info(&v.resp, "resp"),
                    count: v.count,
                    limited: v.count as u64 >= limit,
                },
            )
        })
        .collect();
    let manifest = Manifest {
        generator: GENERATOR.into(),
        convpipe_version: env!("CARGO_PKG_VERSION").into(),
        scene: SceneInfo {
            path: scene.source.clone(),
            name: scene.name.clone(),
            width: w,
            height: h,
        },
        config: ConfigInfo {
            path: cfg_path.to_path_buf(),
            sha256: sha256::hex_digest(cfg_text.as_bytes()),
            text: cfg_text.to_string(),
        },
        region,
        limit: opts.limit,
        order: "depth first over the quadtree from the root, children (i, j) in the order \
                (-1, 1), (1, 1), (-1, -1), (1, -1) (top left, top right, bottom left, bottom \
                right); within a tile, shells in scene order and nodes in tree pre-order; \
                a pixel's binary-depth searches precede its root solve"
            .to_string()
            + if coherent {
                "; a depth-coherence tile's own binary-depth searches precede those of the \
                 first pixel of it that is reached"
            } else {
                ""
            },
        instantiated,
        units: entries,
    };
    Ok(VectorSet { units, manifest })
}

const GENERATOR: &str = "convpipe vectors";

/// Write `set` as `dir/<unit>.stim.hex`, `dir/<unit>.resp.hex` and `dir/manifest.json`,
/// atomically: the files are written into a temporary sibling directory that is renamed
/// into place, so `dir` never holds a partial set. An existing `dir` is replaced only
/// when it is empty or an earlier vector set (its manifest names this generator).
pub fn write(set: &VectorSet, dir: &Path) -> Result<(), Error> {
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
    std::fs::create_dir_all(&parent).map_err(|e| Error::io(&parent, e))?;
    let tag = format!(
        "{}-{}",
        std::process::id(),
        std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map_or(0, |d| d.as_nanos())
    );
    let tmp = parent.join(format!(".{name}.partial-{tag}"));
    let result = fill(set, &tmp)
        .and_then(|()| swap_in(&tmp, dir, &parent.join(format!(".{name}.old-{tag}"))));
    if result.is_err() {
        let _ = std::fs::remove_dir_all(&tmp);
    }
    result
}

/// Check, before any work, that [`write()`] can put a vector set at `dir`: it is absent,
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

fn fill(set: &VectorSet, tmp: &Path) -> Result<(), Error> {
    std::fs::create_dir(tmp).map_err(|e| Error::io(tmp, e))?;
    let put = |name: &str, text: &str| {
        let p = tmp.join(name);
        std::fs::write(&p, text).map_err(|e| Error::io(&p, e))
    };
    for v in &set.units {
        put(&format!("{}.stim.hex", v.unit.name()), &v.stim_hex)?;
        put(&format!("{}.resp.hex", v.unit.name()), &v.resp_hex)?;
    }
    let json = serde_json::to_string_pretty(&set.manifest).unwrap_or_default();
    put("manifest.json", &(json + "\n"))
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
