//! Overlap counts for the automatic shells' cut (issue 8, `docs/stability.md`).
//!
//! Each automatic shell holds its primitive's field down to its cut ε_i and drops the
//! rest. Where `n` shells overlap, up to `Σ ε_i` of the field sum is lost: 1000 coincident
//! points with ε_i = ε lose 1000 ε = 10 T and draw the shells instead of the surface. With
//! `ε_i = ε / ⌈m_i / CROWD⌉`, `m_i` the number of primitive cores (where the surface can
//! lie) that primitive `i`'s support ball meets, the loss where the surface lies stays
//! below about `CROWD · ε`; 1000 coincident points cut at `ε / 125 < T / 1000`, so their
//! surface lies inside every shell and nothing is lost there. The count is a fixed point: a
//! smaller cut grows the shells, which may meet more neighbours, so it is iterated a few
//! rounds (non-decreasing), capped at [`MAX_DIVISOR`].

use super::support::support_radius_of;
use crate::field::{Primitive, Skeleton};
use glam::DVec3;

/// Overlaps tolerated at the full cut: the divisor is `⌈n / CROWD⌉`, so the truncations
/// where the surface lies sum to at most about `CROWD · ε` (0.08 T at the default cutoff),
/// and scenes of separate primitives (counts of a few) keep their shells. Dividing by `n`
/// itself made 1000 scattered small points draw 4× the spans for no visible gain.
pub const CROWD: u32 = 8;

/// Largest divisor of the cut (a point's shell radius grows as `n^{1/4}`).
pub const MAX_DIVISOR: u32 = 4096;

/// Rounds of the fixed-point iteration.
const ROUNDS: usize = 4;

/// A ball containing the skeleton (`None`: unbounded, a plane).
fn skeleton_ball(sk: &Skeleton) -> Option<(DVec3, f64)> {
    match sk {
        Skeleton::Point { center } => Some((*center, 0.0)),
        Skeleton::Segment { a, b } => Some(((*a + *b) * 0.5, (*b - *a).length() * 0.5)),
        Skeleton::Arc { center, start, .. } => Some((*center, start.length())),
        Skeleton::Triangle { vertices } => {
            let c = (vertices[0] + vertices[1] + vertices[2]) / 3.0;
            let r = vertices
                .iter()
                .map(|v| (*v - c).length())
                .fold(0.0, f64::max);
            Some((c, r))
        }
        Skeleton::Plane { .. } => None,
    }
}

/// Factor (`<= 1`) of the cut of each primitive `prims[idx[k]]`, in the order of `idx`:
/// `1 / ⌈m / CROWD⌉` (times [`softness`] when `m >= 2`), `m` the number of primitive cores (skeleton ball grown by `CORE · R`, where the surface
/// lies) that its support ball at the cut `ε / n_i` meets, its own included. Only there
/// does its truncation move the surface; counting every support-support overlap instead
/// made dense but separate scenes (1000 small points) draw 10× more spans for nothing.
pub fn cut_factors(prims: &[Primitive], idx: &[usize], eps: f64) -> Vec<f64> {
    let n = idx.len();
    let mut div = vec![1u32; n];
    let mut blended = vec![false; n];
    if n <= 1 || eps.is_nan() || eps <= 0.0 {
        return vec![1.0; n];
    }
    let balls: Vec<Option<(DVec3, f64)>> = idx
        .iter()
        .map(|&i| skeleton_ball(&prims[i].skeleton))
        .collect();
    let core: Vec<f64> = (0..n)
        .map(|k| balls[k].map_or(0.0, |b| b.1 + CORE * prims[idx[k]].material.radius))
        .collect();
    let unbounded = balls.iter().filter(|b| b.is_none()).count() as u32;
    for _ in 0..ROUNDS {
        // Support balls at the current cuts (a primitive that never reaches its cut has
        // no shell and truncates nothing).
        let support: Vec<Option<(DVec3, f64, f64)>> = (0..n)
            .map(|k| {
                let p = &prims[idx[k]];
                let ball = balls[k]?;
                let cut = eps * factor(p, div[k], blended[k]);
                let d = support_radius_of(&p.skeleton, p.s, p.w, cut)?;
                d.is_finite().then_some((ball.0, ball.1 + d, core[k]))
            })
            .collect();
        let counts = count_overlaps(&support, unbounded);
        let mut changed = false;
        for k in 0..n {
            let c = if balls[k].is_none() {
                // A plane's support meets every core.
                n as u32
            } else {
                counts[k]
            };
            if c >= 2 && !blended[k] {
                blended[k] = true;
                changed = true;
            }
            let c = c.div_ceil(CROWD).clamp(1, MAX_DIVISOR);
            if c > div[k] {
                div[k] = c;
                changed = true;
            }
        }
        if !changed {
            break;
        }
    }
    (0..n)
        .map(|k| factor(&prims[idx[k]], div[k], blended[k]))
        .collect()
}

/// The cut's factor: `1 / divisor`, times [`softness`] when the primitive blends with
/// another (alone, its truncation below ε < T never moves its own surface).
fn factor(p: &Primitive, div: u32, blended: bool) -> f64 {
    let soft = if blended { softness(p) } else { 1.0 };
    soft / f64::from(div)
}

/// The cut's factor for a primitive of roundness `B`: `min(1, 2 / (1 + B²))`. A cut `ε`
/// where the surface lies moves it by about `ε / |∇f|`, and at a primitive's own surface
/// `R |∇f| / T = 4 / (1 + B²)` (2 at the default `B = 1`, 0.06 at `B = 8`): scaling the cut
/// by this keeps the depth error of soft blends at that of `B = 1`.
pub fn softness(p: &Primitive) -> f64 {
    let b = p.material.roundness;
    if b.is_finite() && b > 1.0 {
        2.0 / (1.0 + b * b)
    } else {
        1.0
    }
}

/// Cores are the skeleton ball grown by this many radii `R` (the surface of a blend lies
/// within about `R` of some skeleton).
const CORE: f64 = 2.0;

/// For each ball `(centre, support radius, core radius)`, how many cores its support
/// meets (its own included), plus `extra` unbounded ones; a ball stops counting at
/// [`MAX_DIVISOR`]. Sweep over x: scattered scenes cost ~`n log n`.
fn count_overlaps(balls: &[Option<(DVec3, f64, f64)>], extra: u32) -> Vec<u32> {
    let mut order: Vec<usize> = (0..balls.len()).filter(|&k| balls[k].is_some()).collect();
    let reach = |k: usize| balls[k].map_or(0.0, |(_, r, c)| r.max(c));
    let lo = |k: usize| balls[k].map_or(f64::INFINITY, |(c, _, _)| c.x - reach(k));
    order.sort_by(|&a, &b| lo(a).total_cmp(&lo(b)));
    let mut counts = vec![extra; balls.len()];
    let cap = MAX_DIVISOR;
    for (pos, &k) in order.iter().enumerate() {
        let Some((ck, sk, rk)) = balls[k] else {
            continue;
        };
        counts[k] = counts[k].saturating_add(1);
        for &j in &order[pos + 1..] {
            let Some((cj, sj, rj)) = balls[j] else {
                continue;
            };
            if cj.x - reach(j) > ck.x + reach(k) {
                break;
            }
            if counts[k] >= cap {
                // Enough: the divisor is capped (keeps 10⁶ coincident points ~n·cap).
                break;
            }
            let d2 = (ck - cj).length_squared();
            if d2 <= (sk + rj) * (sk + rj) {
                counts[k] = counts[k].saturating_add(1);
            }
            if d2 <= (sj + rk) * (sj + rk) {
                counts[j] = counts[j].saturating_add(1);
            }
        }
    }
    counts
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn disjoint_balls_count_themselves_and_coincident_ones_all() {
        let far = [
            Some((DVec3::ZERO, 1.0, 0.5)),
            Some((DVec3::new(10.0, 0.0, 0.0), 1.0, 0.5)),
        ];
        assert_eq!(count_overlaps(&far, 0), vec![1, 1]);
        let same = vec![Some((DVec3::ONE, 0.5, 0.2)); 5];
        assert_eq!(count_overlaps(&same, 1), vec![6; 5]);
        // A wide support reaches a small core; the small support does not reach back.
        let pair = [
            Some((DVec3::ZERO, 5.0, 0.5)),
            Some((DVec3::new(4.0, 0.0, 0.0), 1.0, 0.5)),
        ];
        assert_eq!(count_overlaps(&pair, 0), vec![2, 1]);
    }
}
