//! The Pareto frontier of a sweep: the points no other point beats in both error and
//! price (cycles, or cost).
//!
//! The error is compared as the pair (`depth_p99_abs`, `coverage_mismatch_frac`) in that
//! order: depth first, coverage breaking ties (a narrow format that only moves depths
//! keeps its coverage; among equal depth errors the one losing fewer pixels wins). Point
//! `a` dominates `b` when `a`'s error ≤ `b`'s and `a`'s price ≤ `b`'s with one of them
//! strictly smaller; identical points do not dominate each other, so both stay on the
//! frontier.
//!
//! A point whose frame shares no hit pixel with golden while golden hit something (the
//! configuration drew nothing of the surface: an overflowing format) has no depth error
//! to measure; its `depth_p99_abs` of 0 would make it look exact. Its error counts as
//! infinite, and a point of infinite error is never on the frontier: it is not a design,
//! and as the cheapest point it would otherwise always sit at the frontier's end. NaN
//! counts as infinite too.

use std::cmp::Ordering;

/// The error a frontier ranks by.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ErrorKey {
    /// 99th-percentile depth error against golden over the pixels both hit, scene units;
    /// infinite when it cannot be measured (see the module text). Ranked first.
    pub depth_p99_abs: f64,
    /// Fraction of the pixels exactly one of the point and golden hit; breaks ties.
    pub coverage_mismatch_frac: f64,
}

fn finite_or_inf(x: f64) -> f64 {
    if x.is_nan() { f64::INFINITY } else { x }
}

impl ErrorKey {
    /// From a row's metrics; `pixels_both_hit == 0` with mismatches makes the depth error
    /// infinite.
    pub fn from_metrics(
        depth_p99_abs: f64,
        coverage_mismatch_frac: f64,
        pixels_both_hit: u64,
        coverage_mismatch: u64,
    ) -> Self {
        let depth = if pixels_both_hit == 0 && coverage_mismatch > 0 {
            f64::INFINITY
        } else {
            finite_or_inf(depth_p99_abs)
        };
        ErrorKey {
            depth_p99_abs: depth,
            coverage_mismatch_frac: finite_or_inf(coverage_mismatch_frac),
        }
    }

    /// Depth error first, coverage on ties.
    pub fn order(&self, o: &Self) -> Ordering {
        finite_or_inf(self.depth_p99_abs)
            .total_cmp(&finite_or_inf(o.depth_p99_abs))
            .then(
                finite_or_inf(self.coverage_mismatch_frac)
                    .total_cmp(&finite_or_inf(o.coverage_mismatch_frac)),
            )
    }
}

/// Whether `a` dominates `b` (the definition; [`frontier`] computes the same faster).
pub fn dominates(a: (ErrorKey, f64), b: (ErrorKey, f64)) -> bool {
    let e = a.0.order(&b.0);
    let p = finite_or_inf(a.1).total_cmp(&finite_or_inf(b.1));
    e != Ordering::Greater && p != Ordering::Greater && (e == Ordering::Less || p == Ordering::Less)
}

/// Whether a point's error can be measured at all (see the module text).
pub fn measurable(e: &ErrorKey) -> bool {
    e.depth_p99_abs.is_finite() && e.coverage_mismatch_frac.is_finite()
}

/// For each `(error, price)`, whether it is on the frontier. `O(n log n)`: sorted by
/// price, a point survives when its error is below every error at a strictly lower price
/// and it has the least error at its own price; points of unmeasurable error never do.
pub fn frontier(points: &[(ErrorKey, f64)]) -> Vec<bool> {
    let price = |i: usize| finite_or_inf(points[i].1);
    let mut order: Vec<usize> = (0..points.len())
        .filter(|&i| measurable(&points[i].0))
        .collect();
    order.sort_by(|&a, &b| {
        price(a)
            .total_cmp(&price(b))
            .then(points[a].0.order(&points[b].0))
    });
    let mut on = vec![false; points.len()];
    let mut best: Option<ErrorKey> = None;
    let mut g = 0;
    while g < order.len() {
        let p = price(order[g]);
        let mut end = g;
        while end < order.len() && price(order[end]).total_cmp(&p) == Ordering::Equal {
            end += 1;
        }
        let least = points[order[g]].0;
        let beats_cheaper = best.is_none_or(|b| least.order(&b) == Ordering::Less);
        for &i in &order[g..end] {
            if beats_cheaper && points[i].0.order(&least) == Ordering::Equal {
                on[i] = true;
            }
        }
        if beats_cheaper {
            best = Some(least);
        }
        g = end;
    }
    on
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn k(d: f64, c: f64) -> ErrorKey {
        ErrorKey {
            depth_p99_abs: d,
            coverage_mismatch_frac: c,
        }
    }

    fn brute(points: &[(ErrorKey, f64)]) -> Vec<bool> {
        (0..points.len())
            .map(|i| {
                measurable(&points[i].0)
                    && !(0..points.len()).any(|j| j != i && dominates(points[j], points[i]))
            })
            .collect()
    }

    #[test]
    fn a_constructed_table() {
        let pts = [
            (k(1.0, 0.0), 100.0), // on: cheapest
            (k(0.5, 0.0), 200.0), // on
            (k(0.5, 0.1), 200.0), // off: same depth and price, worse coverage
            (k(0.7, 0.0), 300.0), // off: dearer and worse than the one above
            (k(0.1, 0.0), 300.0), // on
            (k(0.1, 0.0), 300.0), // on: identical twin
            (k(0.1, 0.0), 400.0), // off: same error, dearer
            (k(0.0, 0.0), 500.0), // on: exact
        ];
        let want = [true, true, false, false, true, true, false, true];
        assert_eq!(frontier(&pts), want);
        assert_eq!(brute(&pts), want);
    }

    #[test]
    fn drawing_nothing_is_not_exact() {
        let none = ErrorKey::from_metrics(0.0, 1.0, 0, 40);
        assert_eq!(none.depth_p99_abs, f64::INFINITY);
        let pts = [(none, 1.0), (k(0.3, 0.0), 2.0), (k(0.4, 0.0), 3.0)];
        // The empty frame is cheapest, yet not a design: the frontier starts after it.
        assert_eq!(frontier(&pts), [false, true, false]);
        assert_eq!(ErrorKey::from_metrics(0.0, 0.0, 0, 0).depth_p99_abs, 0.0);
    }

    proptest! {
        #[test]
        fn frontier_matches_the_definition(
            raw in prop::collection::vec((0u8..5, 0u8..3, 0u8..6), 0..40)
        ) {
            let pts: Vec<(ErrorKey, f64)> = raw
                .iter()
                .map(|&(d, c, p)| {
                    let d = if d == 4 { f64::INFINITY } else { d as f64 };
                    (k(d, c as f64), p as f64)
                })
                .collect();
            prop_assert_eq!(frontier(&pts), brute(&pts));
        }
    }
}
