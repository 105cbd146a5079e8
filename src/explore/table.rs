//! The sweep table: one CSV row per point, kept as text cells so `merge` can join parts
//! written by other runs without losing a digit, and the Pareto columns recomputed from
//! whatever rows are present.
//!
//! Columns: `point` (the index in the whole sweep), the varied keys (their TOML paths),
//! every [`Comparison`] metric against golden, `cycles`, `fps`, `fmax_mhz`,
//! `fps_at_fmax`, `area`, `area_source`, `overflows`, `wall_ms`, `sweep_points`,
//! `pareto`, `pareto_area`. Floats are written in Rust's shortest form that reads back to
//! the same number.

use super::pareto::{ErrorKey, frontier};
use crate::Error;
use crate::report::Comparison;
use std::path::{Path, PathBuf};

/// The [`Comparison`] metrics, in the struct's order.
pub const METRIC_COLUMNS: [&str; 12] = [
    "pixels",
    "pixels_both_hit",
    "coverage_mismatch",
    "coverage_mismatch_frac",
    "depth_rmse",
    "depth_p99_abs",
    "depth_max_abs",
    "depth_range",
    "depth_p99_lsb16",
    "normal_mean_deg",
    "normal_max_deg",
    "psnr_db",
];

/// The columns after the metrics: cycles per frame, frames per second at the configured
/// clock, the achievable clock and the frames per second at it, the area (gates) and
/// whether it came from the model or from synthesis, overflows, host time, the number of
/// points of the whole sweep (so `merge` can name the missing ones), the Pareto columns.
pub const TAIL_COLUMNS: [&str; 11] = [
    "cycles",
    "fps",
    "fmax_mhz",
    "fps_at_fmax",
    "area",
    "area_source",
    "overflows",
    "wall_ms",
    "sweep_points",
    "pareto",
    "pareto_area",
];

/// A float as a CSV cell: plain decimals in the usual range, exponent form outside it;
/// both read back exactly.
pub fn float_cell(x: f64) -> String {
    let a = x.abs();
    if a == 0.0 || (1e-4..1e15).contains(&a) || !x.is_finite() {
        format!("{x}")
    } else {
        format!("{x:e}")
    }
}

/// The metric cells of one comparison, in [`METRIC_COLUMNS`] order.
pub fn metric_cells(c: &Comparison) -> Vec<String> {
    vec![
        c.pixels.to_string(),
        c.pixels_both_hit.to_string(),
        c.coverage_mismatch.to_string(),
        float_cell(c.coverage_mismatch_frac),
        float_cell(c.depth_rmse),
        float_cell(c.depth_p99_abs),
        float_cell(c.depth_max_abs),
        float_cell(c.depth_range),
        float_cell(c.depth_p99_lsb16),
        float_cell(c.normal_mean_deg),
        float_cell(c.normal_max_deg),
        float_cell(c.psnr_db),
    ]
}

/// A sweep table.
#[derive(Clone, Debug, PartialEq)]
pub struct Table {
    /// Column names.
    pub header: Vec<String>,
    /// Cells, one vector per row, in the header's order.
    pub rows: Vec<Vec<String>>,
}

/// The header of a sweep over `keys`.
pub fn header(keys: &[String]) -> Vec<String> {
    let mut h = vec!["point".to_string()];
    h.extend(keys.iter().cloned());
    h.extend(METRIC_COLUMNS.iter().map(|s| s.to_string()));
    h.extend(TAIL_COLUMNS.iter().map(|s| s.to_string()));
    h
}

impl Table {
    /// The index of column `name`.
    pub fn column(&self, name: &str) -> Option<usize> {
        self.header.iter().position(|h| h == name)
    }

    /// The varied keys: the columns between `point` and the metrics.
    pub fn keys(&self) -> Vec<String> {
        let end = self.column(METRIC_COLUMNS[0]).unwrap_or(self.header.len());
        self.header.get(1..end).unwrap_or(&[]).to_vec()
    }

    /// Column `name` of every row as numbers; the error names the file, row and column.
    pub fn floats(&self, name: &str, source: &Path) -> Result<Vec<f64>, Error> {
        let c = self
            .column(name)
            .ok_or_else(|| Error::input(source, name, "column missing"))?;
        self.rows
            .iter()
            .enumerate()
            .map(|(r, row)| {
                let cell = row.get(c).map(String::as_str).unwrap_or("");
                cell.trim().parse::<f64>().map_err(|_| {
                    Error::input(
                        source,
                        format!("row {} {name}", r + 1),
                        format!("`{cell}` is not a number"),
                    )
                })
            })
            .collect()
    }

    /// Each row's Pareto error (see [`super::pareto`]).
    pub fn error_keys(&self, source: &Path) -> Result<Vec<ErrorKey>, Error> {
        let d = self.floats("depth_p99_abs", source)?;
        let c = self.floats("coverage_mismatch_frac", source)?;
        let b = self.floats("pixels_both_hit", source)?;
        let m = self.floats("coverage_mismatch", source)?;
        Ok((0..self.rows.len())
            .map(|i| ErrorKey::from_metrics(d[i], c[i], b[i] as u64, m[i] as u64))
            .collect())
    }

    /// Fill `pareto` (error against cycles) and `pareto_area` (error against area).
    pub fn recompute_pareto(&mut self, source: &Path) -> Result<(), Error> {
        let err = self.error_keys(source)?;
        for (col, price) in [("pareto", "cycles"), ("pareto_area", "area")] {
            let p = self.floats(price, source)?;
            let pts: Vec<(ErrorKey, f64)> = err.iter().copied().zip(p).collect();
            let on = frontier(&pts);
            let c = self
                .column(col)
                .ok_or_else(|| Error::input(source, col, "column missing"))?;
            for (row, on) in self.rows.iter_mut().zip(on) {
                row[c] = on.to_string();
            }
        }
        Ok(())
    }

    /// The table as CSV text.
    pub fn to_csv(&self) -> Vec<u8> {
        let mut w = csv::Writer::from_writer(Vec::new());
        let _ = w.write_record(&self.header);
        for r in &self.rows {
            let _ = w.write_record(r);
        }
        w.into_inner().unwrap_or_default()
    }

    /// Write the table to `path` atomically.
    pub fn write(&self, path: &Path) -> Result<(), Error> {
        crate::io::write_bytes(path, &self.to_csv())
    }

    /// Parse CSV text; `source` names it in errors.
    pub fn parse(bytes: &[u8], source: &Path) -> Result<Self, Error> {
        let mut r = csv::ReaderBuilder::new()
            .has_headers(true)
            .from_reader(bytes);
        let header: Vec<String> = r
            .headers()
            .map_err(|e| Error::input(source, "", e.to_string()))?
            .iter()
            .map(String::from)
            .collect();
        if header.first().map(String::as_str) != Some("point") {
            return Err(Error::input(
                source,
                "",
                "not a sweep table (no `point` column first)",
            ));
        }
        let mut rows = Vec::new();
        for rec in r.records() {
            let rec = rec.map_err(|e| Error::input(source, "", e.to_string()))?;
            rows.push(rec.iter().map(String::from).collect());
        }
        Ok(Table { header, rows })
    }

    /// Read a CSV file.
    pub fn read(path: &Path) -> Result<Self, Error> {
        let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
        Self::parse(&bytes, path)
    }

    /// Point numbers of the rows.
    pub fn points(&self, source: &Path) -> Result<Vec<usize>, Error> {
        self.rows
            .iter()
            .enumerate()
            .map(|(r, row)| {
                row[0].trim().parse().map_err(|_| {
                    Error::input(
                        source,
                        format!("row {} point", r + 1),
                        format!("`{}` is not a point number", row[0]),
                    )
                })
            })
            .collect()
    }
}

/// What `merge` found besides the joined table.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct MergeReport {
    /// Point numbers of the sweep that no part had: below its `sweep_points` (below the
    /// largest one present in tables without that column).
    pub missing: Vec<usize>,
    /// Points of the whole sweep, when the parts say.
    pub sweep_points: Option<usize>,
}

/// Join sweep parts (written by `sweep --shard`) into one table in point order, with the
/// Pareto columns recomputed over all rows. Parts must share one header; a point in two
/// parts is an error.
pub fn merge(parts: &[(PathBuf, Table)]) -> Result<(Table, MergeReport), Error> {
    let Some((first_path, first)) = parts.first() else {
        return Err(Error::input(
            Path::new("<command line>"),
            "",
            "no input tables",
        ));
    };
    let mut rows: Vec<(usize, Vec<String>, &Path)> = Vec::new();
    for (path, t) in parts {
        if t.header != first.header {
            return Err(Error::input(
                path,
                "",
                format!(
                    "its columns differ from {}'s (parts of one sweep share them)",
                    first_path.display()
                ),
            ));
        }
        for (p, row) in t.points(path)?.into_iter().zip(&t.rows) {
            rows.push((p, row.clone(), path));
        }
    }
    rows.sort_by_key(|r| r.0);
    for w in rows.windows(2) {
        if w[0].0 == w[1].0 {
            return Err(Error::input(
                w[1].2,
                format!("point {}", w[1].0),
                format!("also in {}", w[0].2.display()),
            ));
        }
    }
    // Every part names the size of the sweep it belongs to; they must agree.
    let mut sweep_points = None;
    if let Some(c) = first.column("sweep_points") {
        for (p, row, path) in &rows {
            let n: usize = row[c].trim().parse().map_err(|_| {
                Error::input(
                    path,
                    format!("point {p} sweep_points"),
                    format!("`{}` is not a count", row[c]),
                )
            })?;
            match sweep_points {
                None => sweep_points = Some((n, *path)),
                Some((m, other)) if m != n => {
                    return Err(Error::input(
                        path,
                        format!("point {p}"),
                        format!(
                            "from a sweep of {n} points, {} is from one of {m} (parts of one sweep only)",
                            other.display()
                        ),
                    ));
                }
                _ => {}
            }
            if *p >= n {
                return Err(Error::input(
                    path,
                    format!("point {p}"),
                    format!("beyond its sweep's {n} points"),
                ));
            }
        }
    }
    let sweep_points = sweep_points.map(|(n, _)| n);
    let mut missing = Vec::new();
    let mut next = 0;
    for (p, _, _) in &rows {
        missing.extend(next..*p);
        next = p + 1;
    }
    if let Some(n) = sweep_points {
        missing.extend(next..n);
    }
    let mut table = Table {
        header: first.header.clone(),
        rows: rows.into_iter().map(|r| r.1).collect(),
    };
    table.recompute_pareto(Path::new("<merged>"))?;
    Ok((
        table,
        MergeReport {
            missing,
            sweep_points,
        },
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn metric_columns_are_every_comparison_field() {
        let c = crate::report::compare(
            &crate::frame::Frame::new(2, 2, [0.0; 3]),
            &crate::frame::Frame::new(2, 2, [0.0; 3]),
            1.0,
        );
        let v = serde_json::to_value(&c).unwrap();
        let mut fields: Vec<&str> = v.as_object().unwrap().keys().map(String::as_str).collect();
        let mut cols = METRIC_COLUMNS.to_vec();
        fields.sort();
        cols.sort();
        assert_eq!(fields, cols);
        assert_eq!(metric_cells(&c).len(), METRIC_COLUMNS.len());
    }

    #[test]
    fn floats_round_trip_through_cells() {
        for x in [0.0, 1.5, 8.474e-7, 1e-300, 123456.789, 3e20, -2.5e-9, 200.0] {
            assert_eq!(float_cell(x).parse::<f64>().unwrap(), x, "{x}");
        }
        assert_eq!(
            float_cell(f64::INFINITY).parse::<f64>().unwrap(),
            f64::INFINITY
        );
    }

    fn table(rows: &[(usize, f64, f64, f64)]) -> Table {
        let h = header(&["k".to_string()]);
        let col = |n: &str| h.iter().position(|x| x == n).unwrap();
        let rows = rows
            .iter()
            .map(|&(p, err, cycles, cost)| {
                let mut r = vec!["0".to_string(); h.len()];
                r[0] = p.to_string();
                r[col("pixels_both_hit")] = "10".into();
                r[col("depth_p99_abs")] = float_cell(err);
                r[col("cycles")] = float_cell(cycles);
                r[col("area")] = float_cell(cost);
                r[col("sweep_points")] = "6".into();
                r
            })
            .collect();
        Table { header: h, rows }
    }

    fn column(t: &Table, name: &str) -> Vec<String> {
        let c = t.column(name).unwrap();
        t.rows.iter().map(|r| r[c].clone()).collect()
    }

    #[test]
    fn pareto_columns_on_a_constructed_table() {
        // err, cycles, cost
        let mut t = table(&[
            (0, 4.0, 10.0, 50.0),
            (1, 2.0, 20.0, 40.0),
            (2, 3.0, 30.0, 10.0),
            (3, 1.0, 40.0, 60.0),
            (4, 2.0, 25.0, 45.0),
        ]);
        t.recompute_pareto(Path::new("t")).unwrap();
        assert_eq!(
            column(&t, "pareto"),
            ["true", "true", "false", "true", "false"]
        );
        assert_eq!(
            column(&t, "pareto_area"),
            ["false", "true", "true", "true", "false"]
        );
        assert_eq!(t.keys(), ["k"]);
        let back = Table::parse(&t.to_csv(), Path::new("t")).unwrap();
        assert_eq!(back, t);
    }

    #[test]
    fn merge_sorts_recomputes_and_reports_gaps_and_duplicates() {
        let a = table(&[(0, 4.0, 10.0, 1.0), (3, 1.0, 40.0, 1.0)]);
        let b = table(&[(1, 2.0, 20.0, 1.0), (4, 0.5, 50.0, 1.0)]);
        let (m, rep) = merge(&[("a".into(), a.clone()), ("b".into(), b.clone())]).unwrap();
        assert_eq!(column(&m, "point"), ["0", "1", "3", "4"]);
        assert_eq!(column(&m, "pareto"), ["true", "true", "true", "true"]);
        // Point 2 between the parts, point 5 after them: the sweep has 6.
        assert_eq!(rep.missing, [2, 5]);
        assert_eq!(rep.sweep_points, Some(6));
        let e = merge(&[("a".into(), a.clone()), ("a2".into(), a.clone())]).unwrap_err();
        assert!(e.to_string().contains("point 0"), "{e}");
        let mut other_sweep = b.clone();
        let c = other_sweep.column("sweep_points").unwrap();
        for r in &mut other_sweep.rows {
            r[c] = "9".into();
        }
        let e = merge(&[("a".into(), a.clone()), ("b".into(), other_sweep)]).unwrap_err();
        assert!(e.to_string().contains("sweep of 9 points"), "{e}");
        let mut other = b.clone();
        other.header[1] = "j".into();
        assert!(merge(&[("a".into(), a), ("b".into(), other)]).is_err());
        assert!(merge(&[]).is_err());
    }
}
