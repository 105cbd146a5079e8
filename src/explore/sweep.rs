//! `convpipe sweep`: every point of a grid of configurations through the hardware and
//! timing models, one table row each, in point order whatever the parallelism.
//!
//! With a CSV file, each row is appended (and flushed) as its point finishes, so a killed
//! sweep keeps what it computed; when every point is done the file is rewritten in point
//! order with the Pareto columns. [`Resume`] reads such a file back and computes only the
//! points it lacks.

use super::run::{GoldenCache, PointResult, Pricing, evaluate_with, run_indexed};
use super::shard::Shard;
use super::table::{Table, float_cell, header, metric_cells};
use super::vary::{Grid, base_table, check_keys, value_text};
use crate::Error;
use crate::cost::CostModel;
use crate::hw::HwConfig;
use crate::scene::Scene;
use crate::synth::Synthesizer;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::Mutex;

/// A sweep to run.
pub struct Sweep<'a> {
    /// The scene every point renders.
    pub scene: &'a Scene,
    /// The configuration every point starts from, and the file it came from.
    pub config: &'a HwConfig,
    /// The configuration's file, for errors.
    pub config_source: &'a Path,
    /// The values each varied key takes.
    pub grid: Grid,
    /// Which part of the grid this run computes.
    pub shard: Shard,
    /// Points at once, each in its own rayon pool.
    pub jobs: usize,
    /// The cost constants.
    pub cost_model: CostModel,
    /// Area from Yosys where RTL exists (`--cost synth`); the model when `None`.
    pub synth: Option<&'a Synthesizer>,
}

/// One computed point.
pub struct Point {
    /// Index in the whole grid.
    pub index: usize,
    /// The point's configuration.
    pub config: HwConfig,
    /// What it measured.
    pub result: PointResult,
}

/// What a sweep produced: the table (Pareto columns over this run's rows, resumed ones
/// included) and the points computed now.
pub struct Outcome {
    /// The rows, in point order.
    pub table: Table,
    /// The points computed now, in point order.
    pub points: Vec<Point>,
    /// Rows taken from the CSV being resumed.
    pub resumed: usize,
    /// Golden renders the points needed (distinct algorithm settings).
    pub golden_renders: usize,
}

/// Where rows go as points finish.
pub struct Sink<'a> {
    /// The CSV: rows appended as points finish, rewritten in order at the end.
    pub csv: Option<&'a Path>,
    /// Keep the rows the CSV already holds and compute only the missing points.
    pub resume: bool,
}

/// The rows of a CSV being resumed.
pub struct Resume {
    /// The rows kept, as the file has them.
    pub rows: Vec<Vec<String>>,
    /// A last line cut short (the sweep was killed while writing it) was dropped.
    pub dropped_partial: bool,
}

impl Sweep<'_> {
    /// The points this run computes.
    pub fn points(&self) -> Vec<usize> {
        self.shard.points(self.grid.len()).collect()
    }

    /// The table's header.
    pub fn header(&self) -> Vec<String> {
        let keys: Vec<String> = self.grid.varies.iter().map(|v| v.key.clone()).collect();
        header(&keys)
    }

    /// The rows of `path` this sweep can keep: the header must be this sweep's, every row a
    /// point of this part with this sweep's key values, no point twice. A missing or empty
    /// file has none.
    pub fn read_resume(&self, path: &Path) -> Result<Resume, Error> {
        let bytes = match std::fs::read(path) {
            Ok(b) => b,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => Vec::new(),
            Err(e) => return Err(Error::io(path, e)),
        };
        let (bytes, dropped_partial) = match bytes.iter().rposition(|&b| b == b'\n') {
            Some(i) => (&bytes[..=i], i + 1 < bytes.len()),
            None => (&bytes[..0], !bytes.is_empty()),
        };
        if bytes.is_empty() {
            return Ok(Resume {
                rows: Vec::new(),
                dropped_partial,
            });
        }
        let t = Table::parse(bytes, path)?;
        if t.header != self.header() {
            return Err(Error::input(
                path,
                "",
                "its columns are not this sweep's (another sweep, or another version): \
                 remove it or leave out --resume",
            ));
        }
        let n = self.grid.len();
        let mut seen = std::collections::BTreeSet::new();
        for (p, row) in t.points(path)?.into_iter().zip(&t.rows) {
            if p >= n || !self.shard.contains(p) {
                return Err(Error::input(
                    path,
                    format!("point {p}"),
                    format!(
                        "not a point of this sweep (part {} of {n} points)",
                        self.shard
                    ),
                ));
            }
            let of = t.column("sweep_points").map(|c| row[c].trim().to_string());
            if of.as_deref() != Some(n.to_string().as_str()) {
                return Err(Error::input(
                    path,
                    format!("point {p}"),
                    format!(
                        "from a sweep of {} points, not this sweep of {n}: remove the file or leave out --resume",
                        of.unwrap_or_default()
                    ),
                ));
            }
            let want: Vec<String> = self.grid.point(p).into_iter().map(value_text).collect();
            if row[1..1 + want.len()] != want[..] {
                return Err(Error::input(
                    path,
                    format!("point {p}"),
                    "its key values are not this sweep's point: remove the file or leave out --resume",
                ));
            }
            if !seen.insert(p) {
                return Err(Error::input(path, format!("point {p}"), "appears twice"));
            }
        }
        Ok(Resume {
            rows: t.rows,
            dropped_partial,
        })
    }

    /// Run it; `progress(done, total)` after each point computed now.
    pub fn run(
        &self,
        sink: &Sink,
        progress: impl Fn(usize, usize) + Sync,
    ) -> Result<Outcome, Error> {
        let base = base_table(self.config);
        check_keys(&base, &self.grid.varies, self.config_source)?;
        if self.grid.len() == usize::MAX {
            return Err(Error::input(
                Path::new("<command line>"),
                "--vary",
                "the cross product has too many points",
            ));
        }
        let all = self.points();
        // Every configuration is validated before any point runs.
        let configs: Vec<HwConfig> = all
            .iter()
            .map(|&i| self.grid.config(&base, i, self.config_source))
            .collect::<Result<_, _>>()?;
        let resumed = match (sink.csv, sink.resume) {
            (Some(p), true) => self.read_resume(p)?.rows,
            (None, true) => {
                return Err(Error::input(
                    Path::new("<command line>"),
                    "--resume",
                    "needs --csv (the table to resume)",
                ));
            }
            _ => Vec::new(),
        };
        let done_points: std::collections::BTreeSet<usize> = resumed
            .iter()
            .filter_map(|r| r[0].trim().parse().ok())
            .collect();
        let (idx, configs): (Vec<usize>, Vec<HwConfig>) = all
            .into_iter()
            .zip(configs)
            .filter(|(i, _)| !done_points.contains(i))
            .unzip();
        let writer = match sink.csv {
            Some(p) => Some(Mutex::new(RowWriter::start(p, &self.header(), &resumed)?)),
            None => None,
        };
        let golden = GoldenCache::new(self.scene, configs.iter().map(HwConfig::options).collect());
        let done = std::sync::atomic::AtomicUsize::new(0);
        let total = idx.len();
        let pricing = Pricing {
            model: &self.cost_model,
            synth: self.synth,
        };
        let results = run_indexed(
            self.jobs,
            total,
            |k| {
                let g = golden.get(k)?;
                let r = evaluate_with(
                    self.scene,
                    &configs[k],
                    self.config_source,
                    &g,
                    pricing,
                    true,
                );
                drop(g);
                golden.release(k);
                let r = r?;
                if let Some(w) = &writer {
                    let row = self.row(idx[k], &r);
                    w.lock().unwrap_or_else(|e| e.into_inner()).append(&row)?;
                }
                Ok(r)
            },
            || {
                let d = done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1;
                progress(d, total);
            },
        )?;
        drop(writer);
        let points: Vec<Point> = idx
            .into_iter()
            .zip(configs)
            .zip(results)
            .map(|((index, config), result)| Point {
                index,
                config,
                result,
            })
            .collect();
        let mut rows: Vec<Vec<String>> = resumed;
        let n_resumed = rows.len();
        rows.extend(points.iter().map(|p| self.row(p.index, &p.result)));
        rows.sort_by_key(|r| r[0].trim().parse::<usize>().unwrap_or(usize::MAX));
        let mut table = Table {
            header: self.header(),
            rows,
        };
        table.recompute_pareto(Path::new("<sweep>"))?;
        if let Some(p) = sink.csv {
            table.write(p)?;
        }
        Ok(Outcome {
            table,
            points,
            resumed: n_resumed,
            golden_renders: golden.groups(),
        })
    }

    /// The row of point `index` (Pareto cells empty until the table is complete).
    fn row(&self, index: usize, r: &PointResult) -> Vec<String> {
        let mut row = vec![index.to_string()];
        row.extend(self.grid.point(index).into_iter().map(value_text));
        row.extend(metric_cells(&r.error));
        let (cycles, fps) = r.timing.as_ref().map_or((0, 0.0), |t| (t.cycles, t.fps));
        row.push(cycles.to_string());
        row.push(float_cell(fps));
        let fmax = r.cost.clock.fmax_mhz.unwrap_or(0.0);
        row.push(float_cell(fmax));
        row.push(float_cell(if cycles > 0 {
            fmax * 1e6 / cycles as f64
        } else {
            0.0
        }));
        row.push(float_cell(r.cost.total));
        row.push(r.cost.source.name().to_string());
        row.push(r.overflows().to_string());
        row.push(format!("{:.1}", r.wall_ms));
        row.push(self.grid.len().to_string());
        row.push(String::new());
        row.push(String::new());
        row
    }
}

/// Appends rows to the CSV as they come, each flushed to the file at once.
struct RowWriter {
    path: PathBuf,
    file: std::fs::File,
}

impl RowWriter {
    /// The file holding `header` and the `kept` rows (written atomically), open to append.
    fn start(path: &Path, header: &[String], kept: &[Vec<String>]) -> Result<Self, Error> {
        let t = Table {
            header: header.to_vec(),
            rows: kept.to_vec(),
        };
        t.write(path)?;
        let file = std::fs::OpenOptions::new()
            .append(true)
            .open(path)
            .map_err(|e| Error::io(path, e))?;
        Ok(RowWriter {
            path: path.to_path_buf(),
            file,
        })
    }

    fn append(&mut self, row: &[String]) -> Result<(), Error> {
        let mut w = csv::Writer::from_writer(Vec::new());
        let _ = w.write_record(row);
        let bytes = w.into_inner().unwrap_or_default();
        self.file
            .write_all(&bytes)
            .and_then(|_| self.file.flush())
            .map_err(|e| Error::io(&self.path, e))
    }
}
