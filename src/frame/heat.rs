//! Heat maps: per-pixel cost of a render, and per-pixel disagreement of two renders.
//!
//! Both use one colour ramp, close to matplotlib's *inferno*: piecewise linear through
//! black `(0,0,0)`, purple `(87,16,110)`, red `(188,55,84)`, orange `(249,142,9)` and pale
//! yellow `(252,255,164)` at 0, ¼, ½, ¾ and 1. Colours outside the ramp (pure green and
//! cyan) mark coverage mismatches in diff maps, so they cannot be mistaken for values.

use super::{Frame, Pixel};
use crate::Error;
use std::path::Path;

const STOPS: [[f64; 3]; 5] = [
    [0.0, 0.0, 0.0],
    [87.0, 16.0, 110.0],
    [188.0, 55.0, 84.0],
    [249.0, 142.0, 9.0],
    [252.0, 255.0, 164.0],
];

/// Diff map colour of a pixel only the first frame hit.
pub const ONLY_A: [u8; 3] = [0, 255, 0];
/// Diff map colour of a pixel only the second frame hit.
pub const ONLY_B: [u8; 3] = [0, 255, 255];

/// The ramp's colour at `x ∈ [0, 1]` (clamped; NaN is 0).
pub fn ramp(x: f64) -> [u8; 3] {
    let x = if x.is_nan() { 0.0 } else { x.clamp(0.0, 1.0) };
    let pos = x * (STOPS.len() - 1) as f64;
    let k = (pos.floor() as usize).min(STOPS.len() - 2);
    let f = pos - k as f64;
    let (a, b) = (STOPS[k], STOPS[k + 1]);
    [0, 1, 2].map(|c| (a[c] + f * (b[c] - a[c])).round() as u8)
}

/// Which per-pixel counter a cost map shows.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum CostMetric {
    /// Quadtree tiles visited over the pixel.
    Tiles,
    /// Envelope tests spent on the pixel.
    Tests,
    /// Primitive field evaluations along the pixel's ray.
    FieldEvals,
    /// `tiles + tests + field_evals`: every counted operation, one unit each.
    #[default]
    Total,
}

impl CostMetric {
    /// Every metric, in the order help texts list them.
    pub const ALL: [CostMetric; 4] = [
        CostMetric::Tiles,
        CostMetric::Tests,
        CostMetric::FieldEvals,
        CostMetric::Total,
    ];

    /// The name on the command line.
    pub fn name(self) -> &'static str {
        match self {
            CostMetric::Tiles => "tiles",
            CostMetric::Tests => "tests",
            CostMetric::FieldEvals => "field-evals",
            CostMetric::Total => "total",
        }
    }

    /// The metric of a name.
    pub fn from_name(s: &str) -> Option<CostMetric> {
        CostMetric::ALL.into_iter().find(|m| m.name() == s)
    }

    /// The metric's value at a pixel.
    pub fn of(self, p: &Pixel) -> u64 {
        let c = p.cost;
        match self {
            CostMetric::Tiles => c.tiles as u64,
            CostMetric::Tests => c.tests as u64,
            CostMetric::FieldEvals => c.field_evals as u64,
            CostMetric::Total => c.tiles as u64 + c.tests as u64 + c.field_evals as u64,
        }
    }
}

/// The cost heat map as row-major RGB on a log scale between the frame's smallest and
/// largest value: `ramp((ln(1 + v) − ln(1 + v_min)) / (ln(1 + v_max) − ln(1 + v_min)))`,
/// so costs spanning orders of magnitude stay visible; a uniform frame is black.
pub fn cost_rgb8(frame: &Frame, metric: CostMetric) -> Vec<u8> {
    let vals = || frame.pixels.iter().map(|p| (metric.of(p) as f64).ln_1p());
    let lo = vals().fold(f64::INFINITY, f64::min);
    let hi = vals().fold(f64::NEG_INFINITY, f64::max);
    vals()
        .flat_map(|v| ramp(if hi > lo { (v - lo) / (hi - lo) } else { 0.0 }))
        .collect()
}

/// Write the cost heat map as a PNG.
pub fn write_cost(path: &Path, frame: &Frame, metric: CostMetric) -> Result<(), Error> {
    super::png::write_rgb8(path, frame.width, frame.height, &cost_rgb8(frame, metric))
}

/// Decades of relative depth error the diff ramp spans, from `1e-10` to `1e-2` of the
/// depth range (the report's colour scale labels them).
pub const DIFF_DECADES: (f64, f64) = (-10.0, -2.0);

/// The diff heat map of two frames of one size as row-major RGB: black where both miss,
/// [`ONLY_A`] / [`ONLY_B`] where one hits, and where both hit
/// `ramp(0.1 + 0.9 · x)` with `x` the position of `log10(|t_a − t_b| / depth_range)` between
/// −10 and −2 (so an exact match is dark purple, not black).
pub fn diff_rgb8(a: &Frame, b: &Frame, depth_range: f64) -> Vec<u8> {
    assert_eq!(
        (a.width, a.height),
        (b.width, b.height),
        "diff of frames of different sizes"
    );
    let (lo, hi) = DIFF_DECADES;
    a.pixels
        .iter()
        .zip(&b.pixels)
        .flat_map(|(pa, pb)| match (pa.hit(), pb.hit()) {
            (false, false) => [0, 0, 0],
            (true, false) => ONLY_A,
            (false, true) => ONLY_B,
            (true, true) => {
                let rel = (pa.t - pb.t).abs() / depth_range;
                let x = if rel > 0.0 {
                    ((rel.log10() - lo) / (hi - lo)).clamp(0.0, 1.0)
                } else {
                    0.0
                };
                ramp(0.1 + 0.9 * x)
            }
        })
        .collect()
}

/// Write the diff heat map of two frames as a PNG.
pub fn write_diff(path: &Path, a: &Frame, b: &Frame, depth_range: f64) -> Result<(), Error> {
    super::png::write_rgb8(path, a.width, a.height, &diff_rgb8(a, b, depth_range))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ramp_passes_through_its_stops_and_is_brighter_upwards() {
        assert_eq!(ramp(0.0), [0, 0, 0]);
        assert_eq!(ramp(0.5), [188, 55, 84]);
        assert_eq!(ramp(1.0), [252, 255, 164]);
        assert_eq!(ramp(7.0), ramp(1.0));
        let lum = |c: [u8; 3]| 0.2126 * c[0] as f64 + 0.7152 * c[1] as f64 + 0.0722 * c[2] as f64;
        for i in 0..100 {
            assert!(lum(ramp(i as f64 / 100.0)) <= lum(ramp((i + 1) as f64 / 100.0)) + 1.0);
        }
    }
}
