//! `convpipe sweep`: every point of a grid of configurations through the hardware and
//! timing models, one table row each, in point order whatever the parallelism.

use super::run::{GoldenCache, PointResult, evaluate, run_indexed};
use super::shard::Shard;
use super::table::{Table, float_cell, header, metric_cells};
use super::vary::{Grid, base_table, check_keys, value_text};
use crate::Error;
use crate::cost::CostModel;
use crate::hw::HwConfig;
use crate::scene::Scene;
use std::path::Path;

/// A sweep to run.
pub struct Sweep<'a> {
    pub scene: &'a Scene,
    /// The configuration every point starts from, and the file it came from.
    pub config: &'a HwConfig,
    pub config_source: &'a Path,
    pub grid: Grid,
    /// Which part of the grid this run computes.
    pub shard: Shard,
    /// Points at once, each in its own rayon pool.
    pub jobs: usize,
    pub cost_model: CostModel,
}

/// One computed point.
pub struct Point {
    /// Index in the whole grid.
    pub index: usize,
    pub config: HwConfig,
    pub result: PointResult,
}

/// What a sweep produced: the table (Pareto columns over this run's rows) and the points.
pub struct Outcome {
    pub table: Table,
    pub points: Vec<Point>,
    /// Golden renders the points needed (distinct algorithm settings).
    pub golden_renders: usize,
}

impl Sweep<'_> {
    /// The points this run computes.
    pub fn points(&self) -> Vec<usize> {
        self.shard.points(self.grid.len()).collect()
    }

    /// Run it; `progress(done, total)` after each point.
    pub fn run(&self, progress: impl Fn(usize, usize) + Sync) -> Result<Outcome, Error> {
        let base = base_table(self.config);
        check_keys(&base, &self.grid.varies, self.config_source)?;
        if self.grid.len() == usize::MAX {
            return Err(Error::input(
                Path::new("<command line>"),
                "--vary",
                "the cross product has too many points",
            ));
        }
        let idx = self.points();
        // Every configuration is validated before any point runs.
        let configs: Vec<HwConfig> = idx
            .iter()
            .map(|&i| self.grid.config(&base, i, self.config_source))
            .collect::<Result<_, _>>()?;
        let golden = GoldenCache::new(self.scene, configs.iter().map(HwConfig::options).collect());
        let done = std::sync::atomic::AtomicUsize::new(0);
        let total = idx.len();
        let results = run_indexed(
            self.jobs,
            total,
            |k| {
                let g = golden.get(k)?;
                let r = evaluate(
                    self.scene,
                    &configs[k],
                    self.config_source,
                    &g,
                    &self.cost_model,
                    true,
                );
                drop(g);
                golden.release(k);
                r
            },
            || {
                let d = done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1;
                progress(d, total);
            },
        )?;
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
        let table = self.table(&points)?;
        Ok(Outcome {
            table,
            points,
            golden_renders: golden.groups(),
        })
    }

    /// The rows of `points`, Pareto columns computed over them.
    fn table(&self, points: &[Point]) -> Result<Table, Error> {
        let keys: Vec<String> = self.grid.varies.iter().map(|v| v.key.clone()).collect();
        let mut rows = Vec::with_capacity(points.len());
        for p in points {
            let r = &p.result;
            let mut row = vec![p.index.to_string()];
            row.extend(self.grid.point(p.index).into_iter().map(value_text));
            row.extend(metric_cells(&r.error));
            let (cycles, fps) = r.timing.as_ref().map_or((0, 0.0), |t| (t.cycles, t.fps));
            row.push(cycles.to_string());
            row.push(float_cell(fps));
            row.push(float_cell(r.cost.total));
            row.push(r.overflows().to_string());
            row.push(format!("{:.1}", r.wall_ms));
            row.push(String::new());
            row.push(String::new());
            rows.push(row);
        }
        let mut t = Table {
            header: header(&keys),
            rows,
        };
        t.recompute_pareto(Path::new("<sweep>"))?;
        Ok(t)
    }
}
