//! The error budget of a hardware image against the reference: its depth and coverage
//! error split into sources, each the distance between two models that differ in that
//! source alone (docs/rendering.md §The error budget).
//!
//! The models form a chain from the reference to the hardware model:
//!
//! | entry | from | to | what differs |
//! | --- | --- | --- | --- |
//! | `truncation` | reference | exact | the shells' cut: only live primitives, each on its depth interval |
//! | `interpolation` | exact | golden | the root solver's piecewise cubics instead of exact roots |
//! | `quantization.floor` | golden | wide | every datapath a 64-bit word (and the function units as configured) |
//! | `quantization.<datapath>` | wide | wide with that datapath in its given format | that datapath's format |
//! | `interaction` | | | what the parts leave of the total, pixel by pixel |
//! | `total` | reference | hw | everything |
//!
//! Every part is [`compare`](super::compare()) of its two models. Per pixel where every model
//! hits, the signed depth errors of the parts add up to the total's but for what the
//! datapaths do to each other (the first four rows telescope from the reference to the
//! wide model; the datapaths do not), and `interaction` is that remainder: its metrics are
//! those of `total − Σ parts` pixel by pixel, so the parts and the interaction add up to
//! the total by construction. Coverage is split the same way with each model's hit as 0
//! or 1: `interaction` counts the pixels whose hit changes are not the sum of the parts'.

use super::compare::{Comparison, compare, lsb16, nearest_rank};
use crate::frame::Frame;
use std::collections::BTreeMap;
use std::fmt::Write as _;

/// One entry's figures: the `compare` metrics that a budget adds up.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Metrics {
    /// The population of the depth figures: pixels both models hit (every model, for
    /// `interaction`).
    pub pixels_both_hit: u64,
    /// Pixels whose hit differs (for `interaction`: whose hit change the parts do not sum
    /// to).
    pub coverage_mismatch: u64,
    /// `coverage_mismatch / pixels`.
    pub coverage_mismatch_frac: f64,
    /// 99th percentile (nearest rank) of the absolute depth error, scene units.
    pub depth_p99_abs: f64,
    /// `depth_p99_abs` in 16-bit depth LSBs, `(far − near) / 65535`.
    pub depth_p99_lsb16: f64,
    /// Largest absolute depth error, scene units.
    pub depth_max_abs: f64,
    /// `depth_max_abs` in 16-bit depth LSBs.
    pub depth_max_lsb16: f64,
    /// Mean angle between the normals, degrees (for `interaction`: of the residual
    /// chord, see [`Residual::normal_deg`]).
    pub normal_mean_deg: f64,
    /// Largest angle between the normals, degrees.
    pub normal_max_deg: f64,
}

impl Metrics {
    /// The figures of a comparison.
    pub fn of(c: &Comparison) -> Self {
        Metrics {
            pixels_both_hit: c.pixels_both_hit,
            coverage_mismatch: c.coverage_mismatch,
            coverage_mismatch_frac: c.coverage_mismatch_frac,
            depth_p99_abs: c.depth_p99_abs,
            depth_p99_lsb16: c.depth_p99_lsb16,
            depth_max_abs: c.depth_max_abs,
            depth_max_lsb16: c.depth_max_abs / lsb16(c.depth_range),
            normal_mean_deg: c.normal_mean_deg,
            normal_max_deg: c.normal_max_deg,
        }
    }
}

/// One row of the budget.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Entry {
    /// `truncation`, `interpolation`, `quantization`, `interaction` or `total`.
    pub source: &'static str,
    /// For a quantization entry: the datapath (`floor` for the wide model itself).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub datapath: Option<String>,
    /// For a datapath's entry: its format in the configuration.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub format: Option<String>,
    /// The two models compared (empty for `interaction`).
    pub from: &'static str,
    /// The model judged against `from`.
    pub to: &'static str,
    /// Its figures.
    #[serde(flatten)]
    pub metrics: Metrics,
}

impl Entry {
    /// The row's name in tables and `stats.txt`: `truncation`, `quantization.field`, …
    pub fn name(&self) -> String {
        match &self.datapath {
            Some(d) => format!("{}.{d}", self.source),
            None => self.source.to_string(),
        }
    }
}

/// The error budget of one scene and configuration.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct ErrorBudget {
    /// hw against the reference.
    pub total: Entry,
    /// Exact roots against the reference: the shells' cut.
    pub truncation: Entry,
    /// Golden against exact roots: the root solver's piecewise cubics.
    pub interpolation: Entry,
    /// The wide model against golden (`floor`), then one entry per datapath against the
    /// wide model.
    pub quantization: Vec<Entry>,
    /// What the parts leave of the total.
    pub interaction: Entry,
    /// The wide model's format per datapath.
    pub wide_formats: BTreeMap<String, String>,
    /// The parts' depth p99 added as independent errors: `√(Σ p99²)` over truncation,
    /// interpolation and the quantization entries, what the total's p99 is when the
    /// sources' errors are independent noise (the plain sum is the stack-up bound).
    pub parts_rss: Rss,
    /// Rays of the exact-root model whose split budget ran out (0: its roots are exact).
    pub exact_refine_budget_hits: u64,
}

/// The parts' depth p99 in root-sum-square.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Rss {
    /// Scene units.
    pub depth_p99_abs: f64,
    /// 16-bit depth LSBs.
    pub depth_p99_lsb16: f64,
}

/// The frames a budget is split from, all of one scene at one size.
pub struct Frames<'a> {
    /// The reference model (`reference::render_with`).
    pub reference: &'a Frame,
    /// The golden model with exact roots (`golden::exact_roots`).
    pub exact: &'a Frame,
    /// The golden model under the configuration's algorithm settings.
    pub golden: &'a Frame,
    /// The hardware model with every datapath wide.
    pub wide: &'a Frame,
    /// Per datapath: its name, its given format, and the wide model with that datapath
    /// in the given format.
    pub datapaths: Vec<(String, String, &'a Frame)>,
    /// The hardware model of the configuration.
    pub hw: &'a Frame,
}

/// `frames.reference` → … → `frames.hw` as a chain of models, for the per-pixel split.
struct Chain<'a> {
    /// The parts' (from, to) frames, in budget order.
    parts: Vec<(&'a Frame, &'a Frame)>,
    total: (&'a Frame, &'a Frame),
}

impl<'a> Chain<'a> {
    fn of(f: &Frames<'a>) -> Self {
        let mut parts = vec![
            (f.reference, f.exact),
            (f.exact, f.golden),
            (f.golden, f.wide),
        ];
        parts.extend(f.datapaths.iter().map(|(_, _, d)| (f.wide, *d)));
        Chain {
            parts,
            total: (f.reference, f.hw),
        }
    }
}

/// What the parts leave of the total at one pixel.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Residual {
    /// `total − Σ parts` of the hits counted 0 or 1.
    pub coverage: i32,
    /// `total − Σ parts` of the signed depth errors `t_to − t_from`; `None` unless every
    /// model hits.
    pub depth: Option<f64>,
    /// The same of the normals' chords `n_to − n_from`, as the angle whose chord is that
    /// long (`2 asin(|r| / 2)`, degrees): a chord is its angle to first order, so small
    /// angles add as the chords do. `None` unless every model hits.
    pub normal_deg: Option<f64>,
}

/// The per-pixel remainder of the split: the total's signed error minus the sum of the
/// parts' (the `interaction` entry is its metrics).
pub fn residuals(frames: &Frames) -> Vec<Residual> {
    let chain = Chain::of(frames);
    let n = frames.hw.pixels.len();
    let hit = |f: &Frame, i: usize| f.pixels[i].hit() as i32;
    let t = |f: &Frame, i: usize| f.pixels[i].t;
    (0..n)
        .map(|i| {
            let (a, b) = chain.total;
            let mut coverage = hit(b, i) - hit(a, i);
            let both = |a: &Frame, b: &Frame| a.pixels[i].hit() && b.pixels[i].hit();
            let chord = |a: &Frame, b: &Frame| b.pixels[i].normal - a.pixels[i].normal;
            let mut depth = both(a, b).then(|| (t(b, i) - t(a, i), chord(a, b)));
            for &(pa, pb) in &chain.parts {
                coverage -= hit(pb, i) - hit(pa, i);
                depth = match depth {
                    Some((d, n)) if both(pa, pb) => {
                        Some((d - (t(pb, i) - t(pa, i)), n - chord(pa, pb)))
                    }
                    _ => None,
                };
            }
            Residual {
                coverage,
                depth: depth.map(|d| d.0),
                normal_deg: depth
                    .map(|d| (2.0 * (d.1.length() / 2.0).min(1.0).asin()).to_degrees()),
            }
        })
        .collect()
}

/// Split the error of `frames.hw` against `frames.reference`; `depth_range` is the
/// scene's `far − near`, `wide_formats` the wide model's format per datapath.
///
/// # Panics
/// If the frames differ in size (every caller renders them from one scene).
pub fn split(
    frames: &Frames,
    depth_range: f64,
    wide_formats: BTreeMap<String, String>,
    exact_refine_budget_hits: u64,
) -> ErrorBudget {
    let entry = |source, from, to, a: &Frame, b: &Frame| Entry {
        source,
        datapath: None,
        format: None,
        from,
        to,
        metrics: Metrics::of(&compare(a, b, depth_range)),
    };
    let mut quantization = vec![Entry {
        datapath: Some("floor".into()),
        ..entry("quantization", "golden", "wide", frames.golden, frames.wide)
    }];
    for (name, format, f) in &frames.datapaths {
        quantization.push(Entry {
            datapath: Some(name.clone()),
            format: Some(format.clone()),
            ..entry("quantization", "wide", "wide+datapath", frames.wide, f)
        });
    }
    let res = residuals(frames);
    let mut depth: Vec<f64> = res.iter().filter_map(|r| r.depth.map(f64::abs)).collect();
    depth.sort_by(f64::total_cmp);
    let pixels = res.len().max(1) as f64;
    let mismatch = res.iter().filter(|r| r.coverage != 0).count() as u64;
    let p99 = nearest_rank(&depth, 0.99);
    let max = depth.last().copied().unwrap_or(0.0);
    let lsb = lsb16(depth_range);
    let normals: Vec<f64> = res.iter().filter_map(|r| r.normal_deg).collect();
    let normal_max = normals.iter().copied().fold(0.0, f64::max);
    let normal_mean = normals.iter().sum::<f64>() / normals.len().max(1) as f64;
    let truncation = entry(
        "truncation",
        "reference",
        "exact",
        frames.reference,
        frames.exact,
    );
    let interpolation = entry(
        "interpolation",
        "exact",
        "golden",
        frames.exact,
        frames.golden,
    );
    let rss = quantization
        .iter()
        .chain([&truncation, &interpolation])
        .map(|e| e.metrics.depth_p99_abs.powi(2))
        .sum::<f64>()
        .sqrt();
    ErrorBudget {
        total: entry("total", "reference", "hw", frames.reference, frames.hw),
        truncation,
        interpolation,
        quantization,
        interaction: Entry {
            source: "interaction",
            datapath: None,
            format: None,
            from: "",
            to: "",
            metrics: Metrics {
                pixels_both_hit: depth.len() as u64,
                coverage_mismatch: mismatch,
                coverage_mismatch_frac: mismatch as f64 / pixels,
                depth_p99_abs: p99,
                depth_p99_lsb16: p99 / lsb,
                depth_max_abs: max,
                depth_max_lsb16: max / lsb,
                normal_mean_deg: normal_mean,
                normal_max_deg: normal_max,
            },
        },
        wide_formats,
        parts_rss: Rss {
            depth_p99_abs: rss,
            depth_p99_lsb16: rss / lsb,
        },
        exact_refine_budget_hits,
    }
}

impl ErrorBudget {
    /// The parts in order: truncation, interpolation, the quantization entries.
    pub fn parts(&self) -> impl Iterator<Item = &Entry> {
        [&self.truncation, &self.interpolation]
            .into_iter()
            .chain(&self.quantization)
    }

    /// Every row in table order: the parts, the interaction, the total.
    pub fn rows(&self) -> impl Iterator<Item = &Entry> {
        self.parts().chain([&self.interaction, &self.total])
    }

    /// The quantization entry of datapath `name` (`coefficient`, `field`, `floor`, …).
    pub fn quantization_of(&self, name: &str) -> Option<&Entry> {
        self.quantization
            .iter()
            .find(|e| e.datapath.as_deref() == Some(name))
    }

    /// An aligned table: one row per entry, then the sum of the parts' and the
    /// interaction's figures (the worst-case stack-up) under the total.
    pub fn table(&self) -> String {
        let mut s = format!(
            "{:<26} {:<24} {:>9} {:>11} {:>10} {:>11} {:>10} {:>9}\n",
            "source",
            "models",
            "coverage",
            "depth p99",
            "p99 LSB16",
            "depth max",
            "max LSB16",
            "normal°"
        );
        let row = |s: &mut String, name: &str, models: &str, m: &Metrics| {
            let _ = writeln!(
                s,
                "{name:<26} {models:<24} {:>9} {:>11.3e} {:>10.4} {:>11.3e} {:>10.4} {:>9.4}",
                m.coverage_mismatch,
                m.depth_p99_abs,
                m.depth_p99_lsb16,
                m.depth_max_abs,
                m.depth_max_lsb16,
                m.normal_max_deg
            );
        };
        let mut sum = Metrics {
            pixels_both_hit: 0,
            coverage_mismatch: 0,
            coverage_mismatch_frac: 0.0,
            depth_p99_abs: 0.0,
            depth_p99_lsb16: 0.0,
            depth_max_abs: 0.0,
            depth_max_lsb16: 0.0,
            normal_mean_deg: 0.0,
            normal_max_deg: 0.0,
        };
        for e in self.parts().chain([&self.interaction]) {
            let models = match (&e.format, e.source) {
                (Some(f), _) => format!("wide -> {f}"),
                (None, "interaction") => "total - sum of parts".to_string(),
                (None, _) => format!("{} -> {}", e.from, e.to),
            };
            row(&mut s, &e.name(), &models, &e.metrics);
            let m = &e.metrics;
            sum.coverage_mismatch += m.coverage_mismatch;
            sum.depth_p99_abs += m.depth_p99_abs;
            sum.depth_p99_lsb16 += m.depth_p99_lsb16;
            sum.depth_max_abs += m.depth_max_abs;
            sum.depth_max_lsb16 += m.depth_max_lsb16;
            sum.normal_mean_deg += m.normal_mean_deg;
            sum.normal_max_deg += m.normal_max_deg;
        }
        row(&mut s, "sum of the rows above", "", &sum);
        let _ = writeln!(
            s,
            "{:<26} {:<24} {:>9} {:>11.3e} {:>10.4}",
            "root-sum-square of parts",
            "",
            "",
            self.parts_rss.depth_p99_abs,
            self.parts_rss.depth_p99_lsb16
        );
        row(&mut s, "total", "reference -> hw", &self.total.metrics);
        let wide: Vec<String> = self
            .wide_formats
            .iter()
            .map(|(d, f)| format!("{d} {f}"))
            .collect();
        let _ = writeln!(s, "wide model: {}", wide.join(", "));
        if self.exact_refine_budget_hits > 0 {
            let _ = writeln!(
                s,
                "warning: {} ray(s) of the exact-root model ran out of splits; their roots are not exact",
                self.exact_refine_budget_hits
            );
        }
        s
    }
}
