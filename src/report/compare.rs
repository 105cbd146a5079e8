//! The distance between two renders of one scene (docs/hardware.md §Error against run time).
//!
//! Depth and normal metrics run over the pixels both frames hit; coverage over all pixels;
//! PSNR over the shaded images as 8-bit sRGB (what a PNG shows), all three channels.
//! Identical images have no finite PSNR: it is reported as [`PSNR_CAP_DB`], higher than
//! any single 1-level difference can give below 10¹⁴ pixels, and a plain JSON number.

use crate::frame::{Frame, srgb};
use std::fmt::Write as _;

/// PSNR reported for identical shaded images.
pub const PSNR_CAP_DB: f64 = 200.0;

/// How far frame `b` is from frame `a`.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Comparison {
    /// Pixels in each frame.
    pub pixels: u64,
    /// Pixels both frames hit (the population of the depth and normal metrics).
    pub pixels_both_hit: u64,
    /// Pixels exactly one frame hit.
    pub coverage_mismatch: u64,
    /// `coverage_mismatch / pixels`.
    pub coverage_mismatch_frac: f64,
    /// Root mean square of `|t_a − t_b|`, scene units.
    pub depth_rmse: f64,
    /// 99th percentile (nearest rank) of `|t_a − t_b|`.
    pub depth_p99_abs: f64,
    /// Largest `|t_a − t_b|`.
    pub depth_max_abs: f64,
    /// `far − near`, the scale of the relative figures.
    pub depth_range: f64,
    /// `depth_p99_abs` in units of a 16-bit depth LSB, `depth_range / 65535`.
    pub depth_p99_lsb16: f64,
    /// Mean angle between the normals, degrees.
    pub normal_mean_deg: f64,
    /// Largest angle between the normals, degrees.
    pub normal_max_deg: f64,
    /// `10 log10(255² / MSE)` of the 8-bit sRGB images; [`PSNR_CAP_DB`] when identical.
    pub psnr_db: f64,
}

/// One 16-bit depth LSB of a depth range `far − near`: `(far − near) / 65535`.
pub fn lsb16(depth_range: f64) -> f64 {
    depth_range / 65535.0
}

/// The `q`-quantile of sorted values by nearest rank (`⌈q n⌉`-th smallest); 0 when empty.
pub(crate) fn nearest_rank(sorted: &[f64], q: f64) -> f64 {
    if sorted.is_empty() {
        return 0.0;
    }
    let rank = (q * sorted.len() as f64).ceil() as usize;
    sorted[rank.clamp(1, sorted.len()) - 1]
}

/// Compare two frames of one size; `depth_range` is the scene's `far − near`.
///
/// # Panics
/// If the frames differ in size: every caller renders both from one scene.
pub fn compare(a: &Frame, b: &Frame, depth_range: f64) -> Comparison {
    assert_eq!(
        (a.width, a.height),
        (b.width, b.height),
        "compare: frames of different sizes"
    );
    let pixels = a.pixels.len() as u64;
    let mut mismatch = 0u64;
    let mut errs = Vec::new();
    let (mut ang_sum, mut ang_max) = (0.0f64, 0.0f64);
    for (pa, pb) in a.pixels.iter().zip(&b.pixels) {
        match (pa.hit(), pb.hit()) {
            (true, true) => {
                errs.push((pa.t - pb.t).abs());
                let ang = pa
                    .normal
                    .cross(pb.normal)
                    .length()
                    .atan2(pa.normal.dot(pb.normal))
                    .to_degrees();
                ang_sum += ang;
                ang_max = ang_max.max(ang);
            }
            (false, false) => {}
            _ => mismatch += 1,
        }
    }
    let both = errs.len();
    let rmse = if both > 0 {
        (errs.iter().map(|e| e * e).sum::<f64>() / both as f64).sqrt()
    } else {
        0.0
    };
    errs.sort_by(f64::total_cmp);
    let p99 = nearest_rank(&errs, 0.99);
    let (ia, ib) = (srgb::rgb8(a), srgb::rgb8(b));
    let sq: u64 = ia
        .iter()
        .zip(&ib)
        .map(|(x, y)| (x.abs_diff(*y) as u64).pow(2))
        .sum();
    let psnr = if sq == 0 || ia.is_empty() {
        PSNR_CAP_DB
    } else {
        let mse = sq as f64 / ia.len() as f64;
        (10.0 * (255.0f64 * 255.0 / mse).log10()).min(PSNR_CAP_DB)
    };
    Comparison {
        pixels,
        pixels_both_hit: both as u64,
        coverage_mismatch: mismatch,
        coverage_mismatch_frac: if pixels > 0 {
            mismatch as f64 / pixels as f64
        } else {
            0.0
        },
        depth_rmse: rmse,
        depth_p99_abs: p99,
        depth_max_abs: errs.last().copied().unwrap_or(0.0),
        depth_range,
        depth_p99_lsb16: p99 / lsb16(depth_range),
        normal_mean_deg: if both > 0 { ang_sum / both as f64 } else { 0.0 },
        normal_max_deg: ang_max,
        psnr_db: psnr,
    }
}

impl Comparison {
    /// The metrics as an aligned two-column table, one per line, in field order.
    pub fn table(&self) -> String {
        let rows: [(&str, String); 12] = [
            ("pixels", self.pixels.to_string()),
            ("pixels_both_hit", self.pixels_both_hit.to_string()),
            ("coverage_mismatch", self.coverage_mismatch.to_string()),
            (
                "coverage_mismatch_frac",
                format!("{:.3e}", self.coverage_mismatch_frac),
            ),
            ("depth_rmse", format!("{:.3e}", self.depth_rmse)),
            ("depth_p99_abs", format!("{:.3e}", self.depth_p99_abs)),
            ("depth_max_abs", format!("{:.3e}", self.depth_max_abs)),
            ("depth_range", format!("{}", self.depth_range)),
            ("depth_p99_lsb16", format!("{:.3}", self.depth_p99_lsb16)),
            ("normal_mean_deg", format!("{:.3e}", self.normal_mean_deg)),
            ("normal_max_deg", format!("{:.3e}", self.normal_max_deg)),
            ("psnr_db", format!("{:.2}", self.psnr_db)),
        ];
        let w = rows.iter().map(|r| r.0.len()).max().unwrap_or(0);
        let mut s = String::new();
        for (k, v) in rows {
            let _ = writeln!(s, "{k:<w$}  {v:>12}");
        }
        s
    }
}
