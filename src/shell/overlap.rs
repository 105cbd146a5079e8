//! Overlap counts for the automatic shells' cut (`docs/stability.md`).
//!
//! Each automatic shell holds its primitive's field down to its cut ε_i and drops the
//! rest. Where `n` shells overlap, up to `Σ ε_i` of the field sum is lost: 1000 coincident
//! points with ε_i = ε lose 1000 ε = 10 T and draw the shells instead of the surface. With
//! `ε_i = ε / ⌈m_i / CROWD⌉`, `m_i` the number of primitive cores (where the surface can
//! lie) that primitive `i`'s support ball meets, the loss where the surface lies stays
//! below about `CROWD · ε`; 1000 coincident points cut at `ε / 125 < T / 1000`, so their
//! surface lies inside every shell and nothing is lost there. A few blending primitives
//! (`m_i <= 64`) also cut at most at `BLEND_LOSS · T / m_i`, so that together they lose
//! at most [`BLEND_LOSS`] `· T` however coarse the scene's cutoff (a grazing ray turns a
//! field loss into a depth error `1 / cos` times larger). The count is a fixed point: a
//! smaller cut grows the shells, which may meet more neighbours, so it is iterated a few
//! rounds (non-decreasing), capped at [`MAX_DIVISOR`].

use super::core_grid::CoreGrid;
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

/// The default of the scene's `blend_loss`: together, the few blending primitives whose
/// supports reach a core lose at most this fraction of T there (the divisor from it is capped at [`CROWD`], so crowds keep
/// `⌈m / CROWD⌉`). At the format's default cutoff 1e-2, `⌈m / CROWD⌉` let five blending
/// shells lose 0.025 T on `near_plane_cross`, 63 LSB16 of depth at grazing incidence;
/// `scenes/uniform.toml` (cutoff 1e-3) already meets this bound.
pub const BLEND_LOSS: f64 = 8e-3;

/// The cut's divisor for a primitive whose support reaches `c` cores, with the scene's
/// cutoff `ratio = ε / (BLEND_LOSS · T)`: `⌈c / CROWD⌉`, and for a blend (`c >= 2`) at
/// least `⌈c · ratio⌉` up to [`CROWD`].
fn divisor(c: u32, ratio: f64) -> u32 {
    let crowd = c.div_ceil(CROWD);
    let blend = if c >= 2 && ratio.is_finite() && ratio > 0.0 {
        // The margin keeps exact multiples (uniform.toml: c / 8) from rounding up.
        (f64::from(c) * ratio - 1e-9)
            .ceil()
            .clamp(1.0, f64::from(CROWD)) as u32
    } else {
        1
    };
    crowd.max(blend).clamp(1, MAX_DIVISOR)
}

/// Factor (`<= 1`) of the cut of each primitive `prims[idx[k]]`, in the order of `idx`,
/// for the cut `eps`, a blend of a few losing at most `blend` (the scene's `blend_loss · T`,
/// [`BLEND_LOSS`] by default): `1 / divisor(m)` (times the [`softness`]
/// of the softest core it reaches when `m >= 2`), `m` the number of primitive cores
/// (skeleton ball grown by `CORE · R`, where the surface lies) that its support ball at
/// its current cut meets, its own included. Only there does its truncation move the
/// surface; counting every support-support overlap instead made dense but separate
/// scenes (1000 small points) draw 10× more spans for nothing.
pub fn cut_factors(prims: &[Primitive], idx: &[usize], eps: f64, blend: f64) -> Vec<f64> {
    let n = idx.len();
    let mut div = vec![1u32; n];
    let mut soft = vec![1.0f64; n];
    if n <= 1 || eps.is_nan() || eps <= 0.0 {
        return vec![1.0; n];
    }
    let ratio = eps / blend;
    let balls: Vec<Option<(DVec3, f64)>> = idx
        .iter()
        .map(|&i| skeleton_ball(&prims[i].skeleton))
        .collect();
    let core: Vec<f64> = (0..n)
        .map(|k| balls[k].map_or(0.0, |b| b.1 + CORE * prims[idx[k]].material.radius))
        .collect();
    let own_soft: Vec<f64> = idx.iter().map(|&i| softness(&prims[i])).collect();
    let planes: Vec<Slab> = (0..n)
        .filter_map(|k| match prims[idx[k]].skeleton {
            Skeleton::Plane { point, normal } => Some(Slab {
                point,
                normal,
                half: CORE * prims[idx[k]].material.radius,
                soft: own_soft[k],
            }),
            _ => None,
        })
        .collect();
    // A plane's support meets every core, so it blends with the softest of them all.
    let softest = own_soft.iter().copied().fold(1.0, f64::min);
    for _ in 0..ROUNDS {
        // Support balls at the current cuts (a primitive that never reaches its cut has
        // no shell and truncates nothing).
        let support: Vec<Option<(DVec3, f64, f64)>> = (0..n)
            .map(|k| {
                let p = &prims[idx[k]];
                let ball = balls[k]?;
                let cut = eps * soft[k] / f64::from(div[k]);
                let d = support_radius_of(&p.skeleton, p.s, p.w, cut)?;
                d.is_finite().then_some((ball.0, ball.1 + d, core[k]))
            })
            .collect();
        let (counts, reached_soft) = count_overlaps(&support, &own_soft, &planes);
        let mut changed = false;
        for k in 0..n {
            let (c, sk) = if balls[k].is_none() {
                (n as u32, softest)
            } else {
                (counts[k], reached_soft[k])
            };
            let sk = if c >= 2 { sk } else { 1.0 };
            if sk < soft[k] {
                soft[k] = sk;
                changed = true;
            }
            let d = divisor(c, ratio);
            if d > div[k] {
                div[k] = d;
                changed = true;
            }
        }
        if !changed {
            break;
        }
    }
    (0..n).map(|k| soft[k] / f64::from(div[k])).collect()
}

/// A plane's core: the slab `|n·(x − point)| <= half`, and the plane's [`softness`].
struct Slab {
    point: DVec3,
    normal: DVec3,
    half: f64,
    soft: f64,
}

/// The cut's factor for a primitive of roundness `B`: `min(1, 2 / (1 + B²))`. A cut `ε`
/// where the surface lies moves it by about `ε / |∇f|`, and at a primitive's own surface
/// `R |∇f| / T = 4 / (1 + B²)` (2 at the default `B = 1`, 0.06 at `B = 8`): scaling the cut
/// by this keeps the depth error of soft blends at that of `B = 1`. A primitive takes the
/// factor of the softest core its support reaches: a stiff point's tail cut off on a soft
/// floor moves the floor's surface.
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
/// meets (its own included, plus one per plane), and the smallest `soft` of the cores it
/// meets (balls and the `planes` slabs). A ball stops counting at [`MAX_DIVISOR`] (below
/// that the counts are exact, whatever the order). The cores are filed in a grid of
/// about one support radius ([`CoreGrid`]), so each ball looks at its neighbours only:
/// `n` times the neighbours, deep scenes included.
fn count_overlaps(
    balls: &[Option<(DVec3, f64, f64)>],
    soft: &[f64],
    planes: &[Slab],
) -> (Vec<u32>, Vec<f64>) {
    let mut counts = vec![planes.len() as u32; balls.len()];
    let mut softest = soft.to_vec();
    let mut reach: Vec<f64> = balls.iter().flatten().map(|&(_, r, c)| r.max(c)).collect();
    if reach.is_empty() {
        return (counts, softest);
    }
    let mid = reach.len() / 2;
    let (_, &mut cell, _) = reach.select_nth_unstable_by(mid, f64::total_cmp);
    let cores: Vec<Option<(DVec3, f64)>> =
        balls.iter().map(|b| b.map(|(c, _, r)| (c, r))).collect();
    let grid = CoreGrid::new(&cores, cell);
    let cap = MAX_DIVISOR;
    for (k, ball) in balls.iter().enumerate() {
        let Some((ck, sk, _)) = *ball else {
            continue;
        };
        counts[k] = counts[k].saturating_add(1);
        for pl in planes {
            if pl.normal.dot(ck - pl.point).abs() <= sk + pl.half {
                softest[k] = softest[k].min(pl.soft);
            }
        }
        let (mut count, mut least) = (counts[k], softest[k]);
        grid.near(ck, sk, |core| {
            if count >= cap {
                // Enough: the divisor is capped (keeps 10⁶ coincident points ~n·cap).
                return false;
            }
            let (cj, rj) = (core.center, core.radius);
            if core.index as usize != k && (ck - cj).length_squared() <= (sk + rj) * (sk + rj) {
                count = count.saturating_add(1);
                least = least.min(soft[core.index as usize]);
            }
            true
        });
        counts[k] = count;
        softest[k] = least;
    }
    (counts, softest)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The one-axis sweep [`count_overlaps`] replaced (`n²` on scenes deep in z), kept as
    /// the reference: below the cap both count every pair exactly.
    fn count_overlaps_sweep(
        balls: &[Option<(DVec3, f64, f64)>],
        soft: &[f64],
        planes: &[Slab],
    ) -> (Vec<u32>, Vec<f64>) {
        let mut order: Vec<usize> = (0..balls.len()).filter(|&k| balls[k].is_some()).collect();
        let reach = |k: usize| balls[k].map_or(0.0, |(_, r, c)| r.max(c));
        let lo = |k: usize| balls[k].map_or(f64::INFINITY, |(c, _, _)| c.x - reach(k));
        order.sort_by(|&a, &b| lo(a).total_cmp(&lo(b)));
        let mut counts = vec![planes.len() as u32; balls.len()];
        let mut softest = soft.to_vec();
        let cap = MAX_DIVISOR;
        for (pos, &k) in order.iter().enumerate() {
            let Some((ck, sk, rk)) = balls[k] else {
                continue;
            };
            counts[k] = counts[k].saturating_add(1);
            for pl in planes {
                if pl.normal.dot(ck - pl.point).abs() <= sk + pl.half {
                    softest[k] = softest[k].min(pl.soft);
                }
            }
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
                    softest[k] = softest[k].min(soft[j]);
                }
                if d2 <= (sj + rk) * (sj + rk) {
                    counts[j] = counts[j].saturating_add(1);
                    softest[j] = softest[j].min(soft[k]);
                }
            }
        }
        (counts, softest)
    }

    #[test]
    fn disjoint_balls_count_themselves_and_coincident_ones_all() {
        let far = [
            Some((DVec3::ZERO, 1.0, 0.5)),
            Some((DVec3::new(10.0, 0.0, 0.0), 1.0, 0.5)),
        ];
        assert_eq!(count_overlaps(&far, &[1.0; 2], &[]).0, vec![1, 1]);
        let same = vec![Some((DVec3::ONE, 0.5, 0.2)); 5];
        let floor = Slab {
            point: DVec3::new(0.0, -6.0, 0.0),
            normal: DVec3::Y,
            half: 0.2,
            soft: 0.2,
        };
        assert_eq!(
            count_overlaps(&same, &[1.0; 5], std::slice::from_ref(&floor)).0,
            vec![6; 5]
        );
        // A wide support reaches a small core; the small support does not reach back.
        let pair = [
            Some((DVec3::ZERO, 5.0, 0.5)),
            Some((DVec3::new(4.0, 0.0, 0.0), 1.0, 0.5)),
        ];
        let (c, soft) = count_overlaps(&pair, &[1.0, 0.5], &[]);
        assert_eq!(c, vec![2, 1]);
        // The wide support takes the small core's softness, not the other way round.
        assert_eq!(soft, vec![0.5, 0.5]);
        let (_, soft) = count_overlaps(&pair, &[1.0, 1.0], &[floor]);
        assert_eq!(soft, vec![1.0, 1.0], "the floor's core is out of reach");
        let near_floor = Slab {
            point: DVec3::new(0.0, -5.1, 0.0),
            normal: DVec3::Y,
            half: 0.2,
            soft: 0.2,
        };
        let (_, soft) = count_overlaps(&pair, &[1.0, 1.0], &[near_floor]);
        assert_eq!(soft, vec![0.2, 1.0]);
    }

    #[test]
    fn few_blends_share_the_blend_loss_and_crowds_keep_their_divisor() {
        // Cutoff 1e-2: five blending shells cut 7× deeper, a lone one not at all.
        let r = 1e-2 / BLEND_LOSS;
        assert_eq!(divisor(1, r), 1);
        assert_eq!(divisor(2, r), 3);
        assert_eq!(divisor(5, r), 7);
        assert_eq!(divisor(40, r), CROWD);
        assert_eq!(divisor(1000, r), 125);
        // Cutoff 1e-3 (scenes/uniform.toml): exactly ⌈m / 8⌉ as before.
        let r = (1e-3 * 0.5) / (BLEND_LOSS * 0.5);
        for m in 1..200 {
            assert_eq!(divisor(m, r), m.div_ceil(CROWD), "m = {m}");
        }
    }

    type Balls = Vec<Option<(DVec3, f64, f64)>>;

    /// Balls like the automatic shells' of a deep scene: points uniform in depth through
    /// a view pyramid (crowded near the eye), some wide, some far and tiny, some without
    /// a support, with the support and core radii of real cuts.
    fn deep_scene(n: usize, seed: u64) -> (Balls, Vec<f64>) {
        let mut rng = crate::shell::rng::SplitMix64::new(seed);
        let t = 20f64.to_radians().tan();
        let mut balls = Vec::with_capacity(n);
        let mut soft = Vec::with_capacity(n);
        for k in 0..n {
            let z = 1.2 + 17.8 * rng.unit();
            let r = 0.03 * (1.0 + 3.0 * rng.unit());
            let c = DVec3::new(
                t * z * (2.0 * rng.unit() - 1.0),
                t * z * (2.0 * rng.unit() - 1.0),
                z,
            );
            let ball = match k % 97 {
                0 => None,
                1 => Some((c, 40.0 * r, 20.0 * r)),
                2 => Some((c + DVec3::splat(1.7e4), 4.4 * 8e-3, 2.0 * 8e-3)),
                3 | 4 => Some((DVec3::new(0.0, 0.0, 5.0), 4.4 * r, 2.0 * r)),
                _ => Some((c, (4.4 + 3.0 * rng.unit()) * r, 2.0 * r)),
            };
            balls.push(ball);
            soft.push(if k % 5 == 0 {
                0.25 + 0.5 * rng.unit()
            } else {
                1.0
            });
        }
        (balls, soft)
    }

    #[test]
    fn the_grid_counts_exactly_what_the_sweep_counted() {
        let floor = Slab {
            point: DVec3::new(0.0, -3.0, 0.0),
            normal: DVec3::Y,
            half: 0.1,
            soft: 0.2,
        };
        for (n, seed) in [(1, 1), (2, 2), (50, 3), (3000, 4)] {
            let (balls, soft) = deep_scene(n, seed);
            for planes in [&[][..], std::slice::from_ref(&floor)] {
                let grid = count_overlaps(&balls, &soft, planes);
                let sweep = count_overlaps_sweep(&balls, &soft, planes);
                assert!(sweep.0.iter().all(|&c| c < MAX_DIVISOR), "below the cap");
                assert_eq!(grid, sweep, "n = {n}, {} planes", planes.len());
                if n == 3000 {
                    assert!(sweep.0.iter().any(|&c| c > 20), "the scene is crowded");
                }
            }
        }
    }

    #[test]
    fn a_crowd_beyond_the_cap_counts_the_cap() {
        let same = vec![Some((DVec3::ONE, 0.5, 0.2)); MAX_DIVISOR as usize + 50];
        let (counts, _) = count_overlaps(&same, &vec![1.0; same.len()], &[]);
        assert!(counts.iter().all(|&c| c == MAX_DIVISOR));
    }
}
