//! Calibrating the cost model against Yosys: a design of experiments per RTL unit (at
//! least 20 format points: widths, rounding and overflow modes, pipeline registers, tree,
//! depth and table sizes), each synthesized ([`crate::synth`]), and a least-squares fit of
//! the unit's area and logic-depth terms to them, weighted so that the *relative* error
//! is what is minimised, with every coefficient non-negative (a free constant aside).
//! Points the fit did not see ([`held_out`]) measure how well the model predicts.
//!
//! `convpipe synth --fit` runs it and rewrites the calibrated block of
//! `hw_model/cost.toml` ([`rewrite`]).

use super::{Calibrated, CostModel};
use crate::Error;
use crate::arith::format::{Format, Overflow, Round};
use crate::hw::HwConfig;
use crate::synth::{Shape, Synthesizer, Target};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// The terms of a unit's area and depth models (products of [`Shape`] variables).
pub struct Form {
    /// Terms of the area model.
    pub area: &'static [&'static str],
    /// Terms of the logic-depth model.
    pub depth: &'static [&'static str],
}

/// The model form of `t`, read off its RTL: datapath operators scale with the word (`w`),
/// saturation and rounding add logic per bit (`w*sat`, `w*rnd`, `w*conv`), products with
/// the square of their width (`p*p`), the handshake's registers with latency × word
/// (`lat*w`), a tree's node registers with nodes × word, the depth search's stack with
/// levels × nodes × word, the function units' Newton–Raphson and CORDIC steps, register
/// stages and tables with their counts (their datapaths are 64 bits at any operand).
pub fn form(t: Target) -> Form {
    match t {
        Target::CoefficientTransformer => Form {
            area: &["1", "w", "w*sat", "w*rnd", "w*conv", "lat*w", "lat"],
            depth: &["1", "w", "sat", "rnd", "conv", "w*sat"],
        },
        Target::EnvelopeTester => Form {
            area: &["1", "w", "w*sat", "cw", "lat*w", "lat"],
            depth: &["1", "w", "sat", "cw", "w*sat"],
        },
        // Node registers and their read multiplexers (`nodes*w`, `nodes*p`), the envelope
        // bound's adders, the cast between the formats (its shift `sh`, the integer bits
        // a saturation checks), the squarer (`p*p`) and its requantiser.
        Target::PerturbationMax => Form {
            area: &[
                "1",
                "w",
                "w*sat",
                "w*rnd",
                "int*sat",
                "sh",
                "p",
                "p*p",
                "p*psat",
                "pint*psat",
                "p*prnd",
                "p*pconv",
                "nodes*w",
                "nodes*p",
            ],
            depth: &[
                "1", "w", "sat", "w*sat", "p", "psat", "prnd", "pconv", "p*psat", "sh",
            ],
        },
        Target::BinaryDepth => Form {
            area: &[
                "1",
                "w",
                "w*sat",
                "w*rnd",
                "w*conv",
                "levels*nodes*w",
                "levels*w",
                "levels",
                "nodes*w",
                "nodes*w*sat",
                "nodes*w*rnd",
                "p",
                "p*psat",
                "pmu*p*p",
                "pmu*p",
                "pmu*nodes*p",
                "renorm*nodes*w",
                "renorm*nodes*w*sat",
            ],
            depth: &[
                "1", "w", "sat", "rnd", "conv", "w*sat", "levels", "pmu*p", "pmu*w", "renorm*w",
            ],
        },
        // Their Newton–Raphson datapath is 64 bits whatever the operand: a first step on a
        // table word (narrow products, growing with the table), full-width steps after it.
        Target::Recip | Target::Sqrt => Form {
            area: &[
                "1", "w", "p", "p*psat", "p*prnd", "p*pconv", "table", "nr1", "nrf",
            ],
            depth: &["1", "nr1", "nrf", "w", "p", "psat", "prnd", "pconv"],
        },
        // The CORDIC datapath is 66 bits whatever the operand: area per rotation and per
        // register stage, depth per rotation between two registers (`siters`), the
        // operand normalisation on the path only when nothing registers it (`comb`).
        Target::Atan2 => Form {
            area: &[
                "1", "w", "p", "p*psat", "p*prnd", "p*pconv", "iters", "stages",
            ],
            depth: &[
                "1", "siters", "comb", "comb*w", "w", "p", "psat", "prnd", "pconv",
            ],
        },
        Target::Add => Form {
            area: &["1", "w", "w*sat"],
            depth: &["1", "w", "sat", "w*sat"],
        },
        Target::Mul => Form {
            area: &["1", "w", "w*w", "w*sat", "w*rnd", "w*conv"],
            depth: &["1", "w", "sat", "rnd", "conv"],
        },
    }
}

/// How well a model fits, over some points: R² of the values and the worst relative error
/// `|model − yosys| / yosys`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Quality {
    /// Points measured.
    pub points: usize,
    /// Coefficient of determination of the model's values against Yosys's.
    pub r2: f64,
    /// Largest `|model − yosys| / yosys`.
    pub worst: f64,
}

/// A unit's fit: over the design's points and over the held-out ones.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FitStats {
    /// Area over the design's points.
    pub area: Quality,
    /// Logic depth over the design's points.
    pub depth: Quality,
    /// Area over the held-out points.
    pub held_out_area: Quality,
    /// Logic depth over the held-out points.
    pub held_out_depth: Quality,
}

/// A small deterministic generator (a 64-bit LCG), so the design is the same every run.
struct Pick(u64);

impl Pick {
    fn new(seed: u64) -> Self {
        Pick(seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1)
    }
    fn next(&mut self) -> u64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        self.0 >> 33
    }
    fn of<T: Copy>(&mut self, xs: &[T]) -> T {
        xs[self.next() as usize % xs.len()]
    }
}

const ROUNDS: [Round; 3] = [Round::Trn, Round::Rnd, Round::RndConv];
const OVERFLOWS: [Overflow; 2] = [Overflow::Wrap, Overflow::Sat];

fn format(g: &mut Pick, widths: &[u8]) -> Format {
    let bits = g.of(widths);
    let int = g.of(&[2u8, 4, 6, 8]).min(bits - 1);
    Format {
        bits,
        frac: (bits - int) as i8,
        signed: true,
        round: g.of(&ROUNDS),
        overflow: g.of(&OVERFLOWS),
    }
}

/// `n` shapes of `t` drawn from `widths` (and the other factors' ranges) with `seed`.
fn draw(t: Target, n: usize, seed: u64, widths: &[u8], small: bool) -> Vec<Shape> {
    let mut g = Pick::new(seed);
    let mut out: Vec<Shape> = Vec::new();
    let mut tries = 0;
    while out.len() < n && tries < 50 * n {
        tries += 1;
        let mut cfg = HwConfig::default_config();
        let mut nodes = 1;
        match t {
            Target::CoefficientTransformer | Target::EnvelopeTester => {
                cfg.formats.coefficient = format(&mut g, widths);
                cfg.formats.perturbation = format(&mut g, widths);
                let lat = g.of(&[0u32, 1, 2, 3, 4]);
                let ii = g.of(&[1u32, 1, 2, 3]);
                let u = if t == Target::EnvelopeTester {
                    &mut cfg.units.envelope_tester
                } else {
                    &mut cfg.units.coefficient_transformer
                };
                u.latency = lat;
                u.interval = ii;
            }
            Target::PerturbationMax => {
                cfg.formats.coefficient = format(&mut g, widths);
                cfg.formats.perturbation = format(&mut g, widths);
                nodes = g.of(if small {
                    &[2usize, 3, 4]
                } else {
                    &[2, 3, 4, 5]
                });
            }
            Target::BinaryDepth => {
                cfg.formats.coefficient = format(&mut g, widths);
                cfg.formats.perturbation = format(&mut g, widths);
                nodes = g.of(&[1usize, 1, 1, 4]);
                // A tree multiplies the stack: keep those instances small. The stack's
                // cost per level is the same at every depth: shallow searches price it.
                let levels: &[u32] = if small || nodes > 1 {
                    &[3, 4, 5]
                } else {
                    &[3, 4, 6, 8, 10]
                };
                cfg.depth.levels = g.of(levels);
                cfg.algorithm.renormalize = g.of(&[false, false, true]);
                if nodes > 1 {
                    cfg.formats.coefficient.bits = cfg.formats.coefficient.bits.min(32);
                    cfg.formats.perturbation.bits = cfg.formats.perturbation.bits.min(32);
                    let c = &mut cfg.formats;
                    for f in [&mut c.coefficient, &mut c.perturbation] {
                        f.frac = f.frac.min(f.bits as i8 - 2);
                    }
                }
            }
            Target::Recip | Target::Sqrt | Target::Atan2 => {
                cfg.formats.field = format(&mut g, widths);
                let out = g.of(&[false, true]).then(|| format(&mut g, widths));
                let fu = &mut cfg.function_units;
                let iters: &[u8] = if small { &[0, 1] } else { &[0, 1, 1, 2] };
                let tbits: &[u8] = if small { &[3, 4, 5] } else { &[3, 4, 5, 6] };
                match t {
                    Target::Recip => {
                        fu.recip.iterations = g.of(iters);
                        fu.recip.table_bits = g.of(tbits);
                        fu.recip.out = out;
                    }
                    Target::Sqrt => {
                        fu.sqrt.iterations = g.of(iters);
                        fu.sqrt.table_bits = g.of(tbits);
                        fu.sqrt.out = out;
                    }
                    _ => {
                        // A rotation costs the same at any count (the datapath is 66 bits
                        // whatever the operand): short units price it.
                        let it: &[u8] = if small { &[4, 6] } else { &[4, 6, 8, 10] };
                        fu.atan2.iterations = g.of(it);
                        let k = g.of(&[0u8, 4, 6, 8]);
                        fu.atan2.stage_iterations = k.min(fu.atan2.iterations);
                        fu.atan2.out = out;
                    }
                }
            }
            Target::Add | Target::Mul => {
                cfg.formats.field = format(&mut g, widths);
            }
        }
        if cfg.validate(std::path::Path::new("doe")).is_err() {
            continue;
        }
        let s = Shape::of(t, &cfg, nodes);
        if !out
            .iter()
            .any(|o| o.params == s.params && o.memories == s.memories)
        {
            out.push(s);
        }
    }
    out
}

/// Word widths of the design; the held-out points use widths it does not.
const DESIGN_WIDTHS: [u8; 10] = [12, 16, 20, 24, 28, 32, 40, 48, 56, 64];
const HELD_OUT_WIDTHS: [u8; 6] = [14, 18, 22, 26, 30, 36];

/// The design of experiments the fit of `t` synthesizes: 24 points (20 for the tree units
/// and the function units, whose synthesis is slowest).
pub fn design(t: Target) -> Vec<Shape> {
    let n = match t {
        Target::CoefficientTransformer | Target::EnvelopeTester | Target::Add | Target::Mul => 24,
        _ => 20,
    };
    let widths: &[u8] = match t {
        // A Yosys run of the tree units and the function units grows fast with the word
        // (minutes a point at 40 bits: node registers, the stack, the 64-bit
        // multipliers), so their designs stop at 28 bits; wider words are the model's
        // extrapolation along terms that follow the RTL's structure (per bit, per node,
        // level, rotation and register stage).
        Target::PerturbationMax
        | Target::BinaryDepth
        | Target::Recip
        | Target::Sqrt
        | Target::Atan2 => &DESIGN_WIDTHS[..5],
        _ => &DESIGN_WIDTHS,
    };
    draw(t, n, 1 + t as u64, widths, false)
}

/// Points of `t` the fit does not see, at small sizes (odd widths, small trees, depths
/// and tables), so synthesizing them is quick: what the held-out check of the model
/// runs. None of them is a [`design`] point.
pub fn held_out(t: Target, n: usize) -> Vec<Shape> {
    let seen = design(t);
    // The slowest units to synthesize get the narrowest words.
    let widths: &[u8] = match t {
        Target::CoefficientTransformer | Target::EnvelopeTester | Target::Add | Target::Mul => {
            &HELD_OUT_WIDTHS
        }
        _ => &HELD_OUT_WIDTHS[..3],
    };
    draw(t, n + 4, 1000 + t as u64, widths, true)
        .into_iter()
        .filter(|s| !seen.iter().any(|d| d.params == s.params))
        .take(n)
        .collect()
}

/// Non-negative least squares (Lawson–Hanson): `x ≥ 0` minimising `|A x − b|`, `a` by rows.
pub fn nnls(a: &[Vec<f64>], b: &[f64]) -> Vec<f64> {
    let n = a.first().map_or(0, Vec::len);
    let mut x = vec![0.0; n];
    let mut passive = vec![false; n];
    let grad = |x: &[f64]| -> Vec<f64> {
        let r: Vec<f64> = a
            .iter()
            .zip(b)
            .map(|(row, bi)| bi - row.iter().zip(x).map(|(p, q)| p * q).sum::<f64>())
            .collect();
        (0..n)
            .map(|j| a.iter().zip(&r).map(|(row, ri)| row[j] * ri).sum())
            .collect()
    };
    let scale = b.iter().map(|v| v.abs()).fold(0.0, f64::max).max(1e-300);
    let tol = 1e-12 * scale * (a.len() as f64);
    // A column that leaves the passive set as soon as it enters (collinear with it, as
    // the constant's two signs are) is not tried again until another one enters.
    let mut bounced = vec![false; n];
    for _ in 0..(5 * n + 20) {
        let w = grad(&x);
        let Some(j) = (0..n)
            .filter(|&j| !passive[j] && !bounced[j] && w[j] > tol)
            .max_by(|&p, &q| w[p].total_cmp(&w[q]))
        else {
            break;
        };
        passive[j] = true;
        loop {
            let s = solve_on(a, b, &passive);
            if (0..n).all(|i| !passive[i] || s[i] > 0.0) {
                x = s;
                break;
            }
            let mut alpha = f64::INFINITY;
            for i in 0..n {
                if passive[i] && s[i] <= 0.0 {
                    alpha = alpha.min(x[i] / (x[i] - s[i]));
                }
            }
            for i in 0..n {
                x[i] += alpha * (s[i] - x[i]);
                if passive[i] && x[i] <= 1e-15 * scale {
                    passive[i] = false;
                    x[i] = 0.0;
                }
            }
        }
        if passive[j] {
            bounced.iter_mut().for_each(|b| *b = false);
        } else {
            bounced[j] = true;
        }
    }
    x
}

/// Least squares over the columns in `on` (the others 0), by the normal equations with
/// each column scaled to unit length.
fn solve_on(a: &[Vec<f64>], b: &[f64], on: &[bool]) -> Vec<f64> {
    let cols: Vec<usize> = (0..on.len()).filter(|&j| on[j]).collect();
    let k = cols.len();
    let norm: Vec<f64> = cols
        .iter()
        .map(|&j| {
            a.iter()
                .map(|r| r[j] * r[j])
                .sum::<f64>()
                .sqrt()
                .max(1e-300)
        })
        .collect();
    let mut m = vec![vec![0.0; k + 1]; k];
    for (p, &i) in cols.iter().enumerate() {
        for (q, &j) in cols.iter().enumerate() {
            m[p][q] = a.iter().map(|r| r[i] * r[j]).sum::<f64>() / (norm[p] * norm[q]);
        }
        m[p][k] = a.iter().zip(b).map(|(r, bi)| r[i] * bi).sum::<f64>() / norm[p];
        m[p][p] += 1e-12;
    }
    // Gaussian elimination with partial pivoting.
    for c in 0..k {
        let piv = (c..k)
            .max_by(|&p, &q| m[p][c].abs().total_cmp(&m[q][c].abs()))
            .unwrap_or(c);
        m.swap(c, piv);
        let d = m[c][c];
        if d.abs() < 1e-300 {
            continue;
        }
        let pivot = m[c].clone();
        for (r, row) in m.iter_mut().enumerate() {
            if r != c {
                let f = row[c] / d;
                for (x, p) in row.iter_mut().zip(&pivot).skip(c) {
                    *x -= f * p;
                }
            }
        }
    }
    let mut x = vec![0.0; on.len()];
    for (p, &j) in cols.iter().enumerate() {
        x[j] = if m[p][p].abs() > 1e-300 {
            m[p][k] / m[p][p] / norm[p]
        } else {
            0.0
        };
    }
    x
}

/// Fit `terms` to `(shape, value)` pairs: minimise the relative error, coefficients ≥ 0
/// except the constant term `1`, which may take either sign.
pub fn fit_terms(terms: &[&str], data: &[(&Shape, f64)]) -> BTreeMap<String, f64> {
    // Each row divided by its value: the residuals are relative errors. The constant
    // appears twice, as +1 and -1, so that its sign is free.
    let mut cols: Vec<(&str, f64)> = terms.iter().map(|t| (*t, 1.0)).collect();
    if terms.contains(&"1") {
        cols.push(("1", -1.0));
    }
    let a: Vec<Vec<f64>> = data
        .iter()
        .map(|(s, y)| {
            cols.iter()
                .map(|(t, sign)| sign * s.term(t) / y.max(1e-9))
                .collect()
        })
        .collect();
    let b = vec![1.0; data.len()];
    let x = nnls(&a, &b);
    let mut out: BTreeMap<String, f64> = terms.iter().map(|t| (t.to_string(), 0.0)).collect();
    for ((t, sign), c) in cols.iter().zip(x) {
        *out.entry(t.to_string()).or_default() += sign * c;
    }
    out.into_iter().map(|(t, c)| (t, significant(c))).collect()
}

/// `x` to 6 significant digits (what the cost file keeps).
fn significant(x: f64) -> f64 {
    if x == 0.0 || !x.is_finite() {
        return 0.0;
    }
    let e = 10f64.powi(5 - x.abs().log10().floor() as i32);
    (x * e).round() / e
}

/// R² and the worst relative error of `model` against `data`.
pub fn quality(model: &BTreeMap<String, f64>, data: &[(&Shape, f64)]) -> Quality {
    if data.is_empty() {
        return Quality::default();
    }
    let mean = data.iter().map(|d| d.1).sum::<f64>() / data.len() as f64;
    let (mut res, mut tot, mut worst) = (0.0, 0.0, 0.0f64);
    for (s, y) in data {
        let p = super::evaluate(model, s);
        res += (p - y) * (p - y);
        tot += (y - mean) * (y - mean);
        worst = worst.max((p - y).abs() / y.max(1e-9));
    }
    Quality {
        points: data.len(),
        r2: if tot > 0.0 { 1.0 - res / tot } else { 1.0 },
        worst,
    }
}

/// One unit's calibration.
#[derive(Clone, Debug)]
pub struct UnitFit {
    /// The unit fitted.
    pub target: Target,
    /// Its fitted terms, with the fit's quality.
    pub calibrated: Calibrated,
    /// The fit's quality.
    pub stats: FitStats,
    /// Host seconds of the Yosys runs this fit made (0 for cached points).
    pub synth_seconds: f64,
    /// Points synthesized now (the others came from the cache).
    pub synthesized: usize,
    /// Every point: Yosys's figures beside the fitted model's (what `--json` lists).
    pub points: Vec<PointFit>,
}

/// One design or held-out point: its variables, Yosys's area and depth and the model's.
#[derive(Clone, Debug, Serialize)]
pub struct PointFit {
    /// A held-out point (the fit did not see it).
    pub held_out: bool,
    /// The RTL parameters of the instance.
    pub params: BTreeMap<String, i64>,
    /// The model's variables of the instance.
    pub vars: BTreeMap<&'static str, f64>,
    /// Area in NAND2 equivalents, by Yosys.
    pub area: f64,
    /// The calibrated model's area.
    pub model_area: f64,
    /// Logic depth, by Yosys.
    pub depth: f64,
    /// The calibrated model's depth.
    pub model_depth: f64,
}

/// Synthesize the design and `held` held-out points of each of `targets` (`jobs` Yosys
/// runs at once; `progress(done, total)` after each) and fit their models.
///
/// With `cached_only`, only the points the cache holds are fitted (nothing is
/// synthesized): a quick refit after a change of the model's terms, or a fit from a
/// design that has not finished; the stats record how many points it had.
pub fn fit(
    synth: &Synthesizer,
    targets: &[Target],
    held: usize,
    jobs: usize,
    cached_only: bool,
    progress: impl Fn(usize, usize) + Sync,
) -> Result<Vec<UnitFit>, Error> {
    let mut shapes: Vec<(Target, bool, Shape)> = Vec::new();
    for &t in targets {
        shapes.extend(design(t).into_iter().map(|s| (t, false, s)));
        shapes.extend(held_out(t, held).into_iter().map(|s| (t, true, s)));
    }
    if cached_only {
        shapes.retain(|(_, _, s)| synth.is_cached(s));
    }
    let done = std::sync::atomic::AtomicUsize::new(0);
    let total = shapes.len();
    let results = crate::synth::parallel(
        jobs,
        total,
        |i| synth.synthesize(&shapes[i].2),
        || {
            progress(
                done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1,
                total,
            )
        },
    )?;
    let mut out = Vec::new();
    for &t in targets {
        let mut fit_area = Vec::new();
        let mut fit_depth = Vec::new();
        let mut held_area = Vec::new();
        let mut held_depth = Vec::new();
        let mut seconds = 0.0;
        let mut fresh = 0;
        let mut raw = Vec::new();
        for ((tt, held, s), r) in shapes.iter().zip(&results) {
            if *tt != t {
                continue;
            }
            let area = r
                .netlist
                .area()
                .map_err(|m| Error::input(std::path::Path::new("yosys"), t.name(), m))?;
            let depth = r.netlist.logic_depth as f64;
            if !r.cached {
                seconds += r.netlist.seconds;
                fresh += 1;
            }
            raw.push((*held, s, area, depth));
            if *held {
                held_area.push((s, area));
                held_depth.push((s, depth));
            } else {
                fit_area.push((s, area));
                fit_depth.push((s, depth));
            }
        }
        let f = form(t);
        let calibrated = Calibrated {
            area: fit_terms(f.area, &fit_area),
            depth: fit_terms(f.depth, &fit_depth),
            fit: None,
        };
        let stats = FitStats {
            area: quality(&calibrated.area, &fit_area),
            depth: quality(&calibrated.depth, &fit_depth),
            held_out_area: quality(&calibrated.area, &held_area),
            held_out_depth: quality(&calibrated.depth, &held_depth),
        };
        let points = raw
            .into_iter()
            .map(|(held_out, s, area, depth)| PointFit {
                held_out,
                params: s.params.clone(),
                vars: s.vars.clone(),
                area,
                model_area: super::evaluate(&calibrated.area, s),
                depth,
                model_depth: super::evaluate(&calibrated.depth, s),
            })
            .collect();
        out.push(UnitFit {
            target: t,
            calibrated: Calibrated {
                fit: Some(stats),
                ..calibrated
            },
            stats,
            synth_seconds: seconds,
            synthesized: fresh,
            points,
        });
    }
    Ok(out)
}

/// The lines that open and close the calibrated block of `hw_model/cost.toml`.
pub const BEGIN: &str = "# >>> calibrated: written by `convpipe synth --fit`; edit by refitting";
/// The line that closes the calibrated block.
pub const END: &str = "# <<< calibrated";

fn toml_key(k: &str) -> String {
    format!("\"{k}\"")
}

fn terms_text(t: &BTreeMap<String, f64>) -> String {
    let cells: Vec<String> = t
        .iter()
        .map(|(k, v)| format!("{} = {}", toml_key(k), v))
        .collect();
    format!("{{ {} }}", cells.join(", "))
}

fn quality_text(q: &Quality) -> String {
    format!(
        "{{ points = {}, r2 = {}, worst = {} }}",
        q.points,
        significant(q.r2),
        significant(q.worst)
    )
}

/// The calibrated block for `model`'s RTL units, in [`Target::ALL`] order.
pub fn block(model: &CostModel) -> String {
    let mut s = format!("{BEGIN}\n");
    for t in Target::ALL {
        let Some(c) = model.calibrated(t) else {
            continue;
        };
        s += &format!("\n[rtl.{}]\n", toml_key(t.name()));
        s += &format!("area = {}\n", terms_text(&c.area));
        s += &format!("depth = {}\n", terms_text(&c.depth));
        if let Some(f) = &c.fit {
            s += &format!(
                "fit = {{ area = {}, depth = {}, held_out_area = {}, held_out_depth = {} }}\n",
                quality_text(&f.area),
                quality_text(&f.depth),
                quality_text(&f.held_out_area),
                quality_text(&f.held_out_depth)
            );
        }
    }
    s += &format!("\n{END}\n");
    s
}

/// `text` (a cost file) with its calibrated block replaced by `fits` over `model`'s
/// calibration (units not refitted keep theirs); the error says the markers are missing.
pub fn rewrite(text: &str, model: &CostModel, fits: &[UnitFit]) -> Result<String, String> {
    let (Some(a), Some(b)) = (text.find(BEGIN), text.find(END)) else {
        return Err(format!("no calibrated block (`{BEGIN}` … `{END}`)"));
    };
    let end = b + END.len() + text[b + END.len()..].find('\n').map_or(0, |i| i + 1);
    let mut m = model.clone();
    for f in fits {
        m.rtl
            .insert(f.target.name().to_string(), f.calibrated.clone());
    }
    Ok(format!("{}{}{}", &text[..a], block(&m), &text[end..]))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nnls_recovers_a_nonnegative_model_and_clips_a_negative_one() {
        let a: Vec<Vec<f64>> = (1..8)
            .map(|i| vec![1.0, i as f64, (i * i) as f64])
            .collect();
        let b: Vec<f64> = (1..8).map(|i| 2.0 + 3.0 * (i * i) as f64).collect();
        let x = nnls(&a, &b);
        assert!((x[0] - 2.0).abs() < 1e-6 && x[1].abs() < 1e-6 && (x[2] - 3.0).abs() < 1e-6);
        let b: Vec<f64> = (1..8).map(|i| 10.0 - i as f64).collect();
        assert!(nnls(&a, &b).iter().all(|&v| v >= 0.0));
    }

    #[test]
    fn designs_have_enough_distinct_valid_points_and_held_out_ones_are_new() {
        for t in Target::ALL {
            let d = design(t);
            assert!(d.len() >= 20, "{} {}", t.name(), d.len());
            let h = held_out(t, 3);
            assert_eq!(h.len(), 3, "{}", t.name());
            for s in &h {
                assert!(!d.iter().any(|x| x.params == s.params));
            }
            // The model's terms are defined for every point.
            let f = form(t);
            for s in &d {
                for term in f.area.iter().chain(f.depth) {
                    assert!(s.term(term).is_finite());
                }
            }
        }
    }

    #[test]
    fn a_fit_reproduces_exact_data_and_the_block_round_trips() {
        let d = design(Target::Add);
        let data: Vec<(&Shape, f64)> = d
            .iter()
            .map(|s| (s, 5.0 + 7.0 * s.var("w") + 3.0 * s.term("w*sat")))
            .collect();
        let m = fit_terms(form(Target::Add).area, &data);
        let q = quality(&m, &data);
        assert!(q.worst < 1e-4 && q.r2 > 0.9999, "{m:?} {q:?}");
        let model = CostModel::bundled();
        let text = crate::cost::DEFAULT_COST_TOML;
        let again = rewrite(text, &model, &[]).unwrap();
        let back = CostModel::parse(&again, std::path::Path::new("t")).unwrap();
        assert_eq!(back, model);
        assert!(rewrite("x = 1", &model, &[]).is_err());
    }
}
