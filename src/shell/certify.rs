//! Field-certified ellipsoids: one ellipsoid fitted to the true ε-support `{ f_i >= ε }` and
//! proved to contain it; far tighter than ellipsoids around offset bodies of the skeleton.
//!
//! **Why the boundary suffices.** Let `E` be convex and contain the skeleton `K`. For `p`
//! outside `E` let `q` be its nearest point of `E` and `n = (p - q)/|p - q|`; `E`, hence
//! `K`, lies in `{ x : (x - q)·n <= 0 }`, so `|p - k| >= |q - k|` for every `k ∈ K`, and the
//! kernel decreases with distance: `f(p) <= f(q)`. So `f < ε` on `∂E` implies `f < ε`
//! outside `E`.
//!
//! **How the boundary is checked.** `∂E = { o + L y : |y| = 1 }` is covered by the cells of
//! a cube-sphere grid, refined where needed. On a cell around `y_c` (every `y` within angle
//! `α`, every world point within `ρ` of `x_c = o + L y_c`), Taylor's theorem gives
//! `f(x) <= f(x_c) + max_cap (Lᵀ∇f(x_c))·(y - y_c) + ½ ρ² H`, where the middle term is the
//! exact maximum of a linear function over the spherical cap (the cell lies in the cap of
//! its corners' largest angle) and `H` bounds `‖∇²f‖` over the cell with `Ĥ`, a decreasing
//! majorant of the kernel's `‖∇²h‖`, integrated by rearrangement over a centred segment or
//! disc of the skeleton's measure at the cell's distance (segment, triangle), or summed over
//! small sub-arcs held in balls (arc). The cell passes when that bound is below
//! `ε (1 - 1e-6)`; otherwise it is split, up to a depth limit.

use super::mvee::{self, Ellipsoid};
use crate::arith::V3;
use crate::field::{Primitive, Skeleton};
use glam::DVec3;
use std::f64::consts::PI;

/// Relative margin below ε the boundary bound must keep (covers the closed forms' rounding).
const MARGIN: f64 = 1e-6;

/// Scales tried, in order, on the fitted ellipsoid until one is certified.
const SCALES: [f64; 8] = [1.0, 1.004, 1.01, 1.02, 1.04, 1.08, 1.16, 1.32];

/// Cells one certification may look at before it gives up (the next scale is cheaper).
const CELL_BUDGET: usize = 150_000;

/// Rays along which the level set is sampled for the fit.
const RAYS: usize = 480;

/// Pieces an arc is cut into for the Hessian bound.
const PIECES: usize = 32;

/// The certified ellipsoid for `p` at level `eps`, given a radius `d` beyond which
/// `f_p < eps` for sure (to start the search from); `None` for kinds it does not apply to
/// (point, plane: their exact shells are simpler) or when certification fails.
pub fn certified_ellipsoid(p: &Primitive, eps: f64, d: f64) -> Option<Ellipsoid> {
    let geo = Geometry::of(&p.skeleton)?;
    let fit = fit(&level_set(p, eps, d, &geo), &geo.hull)?;
    SCALES.iter().map(|t| fit.scaled(*t)).find(|e| {
        geo.hull.iter().all(|k| e.norm2(*k) <= 1.0 - 1e-12) && certify_surface(p, eps, e, &geo)
    })
}

/// What the certificate needs of the skeleton: points whose hull contains it, and how to
/// bound the field's Hessian norm near a point.
struct Geometry {
    hull: Vec<DVec3>,
    /// Points of the skeleton the level set is sampled from (ends and middle).
    anchors: Vec<DVec3>,
    hessian: HessianBound,
}

/// Bounds of `‖∇²f‖ / w` over a ball of radius `ρ` around `x`, by rearrangement: the
/// skeleton's measure packed as close as its distance allows (segments: a centred segment
/// of the same length; triangles: a centred disc of the same area), or summed over small
/// pieces each held in a ball (arcs).
enum HessianBound {
    Segment { a: DVec3, b: DVec3 },
    Triangle { v: [DVec3; 3], area: f64 },
    Pieces(Vec<(DVec3, f64, f64)>),
}

impl HessianBound {
    fn at(&self, s: f64, x: DVec3, rho: f64) -> f64 {
        match self {
            HessianBound::Segment { a, b } => {
                let d = (dist_segment(x, *a, *b) - rho).max(0.0);
                // 2 ∫_0^{L/2} Ĥ(√(D² + t²)) dt, upper Riemann sum (Ĥ decreases in t).
                const M: usize = 16;
                let dt = 0.5 * (*b - *a).length() / M as f64;
                2.0 * dt
                    * (0..M)
                        .map(|j| {
                            let t = dt * j as f64;
                            hessian_majorant(s, (d * d + t * t).sqrt())
                        })
                        .sum::<f64>()
            }
            HessianBound::Triangle { v, area } => {
                let d = (dist_triangle(x, *v) - rho).max(0.0);
                // π ∫_{D²}^{D²+A/π} Ĥ(√X) dX = 4π ∫ φ(max(u, 1/15)) du, u = s²X,
                // φ(u) = (1+5u)/(1+u)⁴ = dΦ/du, Φ = -5/(2(1+u)²) + 4/(3(1+u)³).
                let (u0, u1) = (s * s * d * d, s * s * (d * d + area / PI));
                let uh = 1.0 / 15.0;
                let phi = |u: f64| (1.0 + 5.0 * u) / (1.0 + u).powi(4);
                let big_phi = |u: f64| -2.5 / (1.0 + u).powi(2) + 4.0 / (3.0 * (1.0 + u).powi(3));
                let flat = (u1.min(uh) - u0).max(0.0) * phi(uh);
                let tail = (big_phi(u1) - big_phi(u0.max(uh))).max(0.0);
                4.0 * PI * (flat + tail)
            }
            HessianBound::Pieces(pieces) => pieces
                .iter()
                .map(|(c, r, m)| m * hessian_majorant(s, ((x - *c).length() - r - rho).max(0.0)))
                .sum(),
        }
    }
}

/// Distance from `x` to the segment `ab`.
fn dist_segment(x: DVec3, a: DVec3, b: DVec3) -> f64 {
    let ab = b - a;
    let l2 = ab.length_squared();
    let t = if l2 > 0.0 {
        ((x - a).dot(ab) / l2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (x - (a + ab * t)).length()
}

/// Distance from `x` to the triangle `v` (interior of the face, else the nearest edge).
fn dist_triangle(x: DVec3, v: [DVec3; 3]) -> f64 {
    let [a, b, c] = v;
    let n = (b - a).cross(c - a);
    let n2 = n.length_squared();
    if n2 > 0.0 {
        // Barycentric coordinates of the projection.
        let q = x - n * ((x - a).dot(n) / n2);
        let inside = [(a, b), (b, c), (c, a)]
            .iter()
            .all(|(p0, p1)| (*p1 - *p0).cross(q - *p0).dot(n) >= 0.0);
        if inside {
            return (x - q).length();
        }
    }
    dist_segment(x, a, b)
        .min(dist_segment(x, b, c))
        .min(dist_segment(x, c, a))
}

impl Geometry {
    fn of(sk: &Skeleton) -> Option<Self> {
        match sk {
            Skeleton::Segment { a, b } => Some(Self {
                hull: vec![*a, *b],
                anchors: vec![0.5 * (*a + *b), *a, *b],
                hessian: HessianBound::Segment { a: *a, b: *b },
            }),
            Skeleton::Triangle { vertices: v } => {
                let area = 0.5 * (v[1] - v[0]).cross(v[2] - v[0]).length();
                Some(Self {
                    hull: v.to_vec(),
                    anchors: vec![(v[0] + v[1] + v[2]) / 3.0, v[0], v[1], v[2]],
                    hessian: HessianBound::Triangle { v: *v, area },
                })
            }
            Skeleton::Arc {
                center,
                normal,
                start,
                angle,
            } => {
                let r = start.length();
                let e1 = *start / r;
                let e2 = normal.cross(e1);
                let at = |phi: f64, rad: f64| *center + (e1 * phi.cos() + e2 * phi.sin()) * rad;
                let m = PIECES;
                let step = angle / m as f64;
                let pieces = (0..m)
                    .map(|j| {
                        let c = at(step * (j as f64 + 0.5), r);
                        // Every point of a sub-arc of angle α is within 2r sin(α/4) of its middle.
                        (c, 2.0 * r * (0.25 * step).sin() * (1.0 + 1e-12), r * step)
                    })
                    .collect();
                // Hull: points every ≤ 5° and the tangents' intersections between them.
                let n = (angle / 5f64.to_radians()).ceil().max(2.0) as usize;
                let h = angle / n as f64;
                let mut hull: Vec<DVec3> = (0..=n).map(|j| at(h * j as f64, r)).collect();
                let r_tan = r / (0.5 * h).cos() * (1.0 + 1e-12);
                hull.extend((0..n).map(|j| at(h * (j as f64 + 0.5), r_tan)));
                let anchors = (0..5).map(|j| at(angle * j as f64 / 4.0, r)).collect();
                Some(Self {
                    hull,
                    anchors,
                    hessian: HessianBound::Pieces(pieces),
                })
            }
            Skeleton::Point { .. } | Skeleton::Plane { .. } => None,
        }
    }
}

/// Outer crossings of `f = eps` along rays from a few points of the skeleton (its middle
/// and ends, so that elongated regions are sampled at their ends too).
fn level_set(p: &Primitive, eps: f64, d: f64, geo: &Geometry) -> Vec<DVec3> {
    let f = |x: DVec3| p.field(V3::from(x));
    let rays = RAYS.div_ceil(geo.anchors.len());
    let dirs = mvee::sphere_points(rays);
    let mut points = Vec::new();
    for anchor in &geo.anchors {
        let reach = geo
            .hull
            .iter()
            .map(|k| (*k - *anchor).length())
            .fold(0.0, f64::max);
        // Beyond `reach + d` from the anchor every point is farther than d from the skeleton.
        let t_far = reach + d;
        let steps = 32;
        for u in &dirs {
            let mut out_t = t_far;
            for k in (0..steps).rev() {
                let t = t_far * k as f64 / steps as f64;
                if f(*anchor + *u * t) >= eps {
                    let mut a = t;
                    for _ in 0..30 {
                        let m = 0.5 * (a + out_t);
                        if f(*anchor + *u * m) >= eps {
                            a = m;
                        } else {
                            out_t = m;
                        }
                    }
                    points.push(*anchor + *u * out_t);
                    break;
                }
                out_t = t;
            }
        }
    }
    points
}

/// The minimum-volume ellipsoid of `points` and `hull`, grown about its centre until it
/// contains the hull (not yet certified).
fn fit(points: &[DVec3], hull: &[DVec3]) -> Option<Ellipsoid> {
    let all: Vec<DVec3> = points.iter().chain(hull).copied().collect();
    let e = mvee::khachiyan(&all, 1e-3)?;
    let t = hull.iter().map(|g| e.norm2(*g).sqrt()).fold(1.0, f64::max);
    Some(e.scaled(t * (1.0 + 1e-9)))
}

/// A decreasing majorant of the Cauchy kernel's Hessian norm at distance `r`:
/// `‖∇²h‖ = max(|h''|, |h'|/r) <= 4s²(1 + 5u)/(1 + u)⁴`, `u = s²r²`, which decreases for
/// `u >= 1/15`; below that it is held at its maximum.
fn hessian_majorant(s: f64, r: f64) -> f64 {
    let u = (s * s * r * r).max(1.0 / 15.0);
    4.0 * s * s * (1.0 + 5.0 * u) / (1.0 + u).powi(4)
}

/// Is `f_p < eps` on all of `∂e`? See the module doc.
fn certify_surface(p: &Primitive, eps: f64, e: &Ellipsoid, geo: &Geometry) -> bool {
    const N: usize = 16;
    const MAX_DEPTH: u32 = 8;
    let r_max = e.radii.iter().copied().fold(0.0, f64::max);
    let level = eps * (1.0 - MARGIN);
    let on_surface = |y: DVec3| {
        e.center
            + (0..3)
                .map(|k| e.axes[k] * (e.radii[k] * y[k]))
                .sum::<DVec3>()
    };
    // Fail fast: a point of a finer grid already too close to ε (the full check would need
    // very deep cells there; the next scale is cheaper).
    let fine = 2 * N;
    for face in 0..6 {
        for i in 0..fine {
            for j in 0..fine {
                let h = 2.0 / fine as f64;
                let a = -1.0 + h * (i as f64 + 0.5);
                let b = -1.0 + h * (j as f64 + 0.5);
                let x = on_surface(face_point(face, a, b).normalize());
                if p.field(V3::from(x)) >= eps * (1.0 - 5e-4) {
                    return false;
                }
            }
        }
    }
    let mut stack: Vec<(usize, f64, f64, f64, u32)> = Vec::new();
    for face in 0..6 {
        let h = 2.0 / N as f64;
        for i in 0..N {
            for j in 0..N {
                stack.push((face, -1.0 + h * i as f64, -1.0 + h * j as f64, h, 0));
            }
        }
    }
    let mut budget = CELL_BUDGET;
    while let Some((face, a0, b0, h, depth)) = stack.pop() {
        budget = match budget.checked_sub(1) {
            Some(b) => b,
            None => return false,
        };
        let yc = face_point(face, a0 + 0.5 * h, b0 + 0.5 * h).normalize();
        let mut cos_a: f64 = 1.0;
        let mut chord: f64 = 0.0;
        for (da, db) in [(0.0, 0.0), (h, 0.0), (0.0, h), (h, h)] {
            let c = face_point(face, a0 + da, b0 + db).normalize();
            cos_a = cos_a.min(c.dot(yc));
            chord = chord.max((c - yc).length());
        }
        let alpha = cos_a.clamp(-1.0, 1.0).acos() * (1.0 + 1e-9) + 1e-15;
        let xc = on_surface(yc);
        let rho = r_max * chord * (1.0 + 1e-9);
        let (f, g) = p.field_grad(xc);
        let v = DVec3::new(
            e.radii[0] * e.axes[0].dot(g),
            e.radii[1] * e.axes[1].dot(g),
            e.radii[2] * e.axes[2].dot(g),
        );
        let vn = v.length();
        let lin = if vn > 0.0 {
            let beta = (v.dot(yc) / vn).clamp(-1.0, 1.0).acos();
            vn * (beta - alpha).max(0.0).cos() - v.dot(yc)
        } else {
            0.0
        };
        let hess = geo.hessian.at(p.s, xc, rho) * p.w;
        let bound = f + lin.max(0.0) + 0.5 * rho * rho * hess;
        if bound < level {
            continue;
        }
        if depth >= MAX_DEPTH || f >= level {
            return false;
        }
        let h2 = 0.5 * h;
        for (da, db) in [(0.0, 0.0), (h2, 0.0), (0.0, h2), (h2, h2)] {
            stack.push((face, a0 + da, b0 + db, h2, depth + 1));
        }
    }
    true
}

/// The point `(a, b)` of cube face `face` (`±x, ±y, ±z`), `a, b ∈ [-1, 1]`.
fn face_point(face: usize, a: f64, b: f64) -> DVec3 {
    match face {
        0 => DVec3::new(1.0, a, b),
        1 => DVec3::new(-1.0, a, b),
        2 => DVec3::new(a, 1.0, b),
        3 => DVec3::new(a, -1.0, b),
        4 => DVec3::new(a, b, 1.0),
        _ => DVec3::new(a, b, -1.0),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::field::{Kind, Material};

    fn prim(sk: Skeleton, r: f64, b: f64) -> Primitive {
        let m = Material {
            radius: r,
            roundness: b,
            color: [0.5; 3],
        };
        Primitive::new(sk.kind(), sk, m, 1.0).unwrap()
    }

    /// Largest eigenvalue magnitude of the field's Hessian by central differences of the
    /// exact gradient.
    fn hessian_norm(p: &Primitive, x: DVec3) -> f64 {
        let h = 1e-5;
        let mut m = [[0.0; 3]; 3];
        for (k, e) in [DVec3::X, DVec3::Y, DVec3::Z].iter().enumerate() {
            let d = (p.field_grad(x + *e * h).1 - p.field_grad(x - *e * h).1) / (2.0 * h);
            for i in 0..3 {
                m[i][k] = d[i];
            }
        }
        let sym = [0, 1, 2].map(|i| [0, 1, 2].map(|j| 0.5 * (m[i][j] + m[j][i])));
        mvee::sym_eigen(sym)
            .0
            .iter()
            .map(|v| v.abs())
            .fold(0.0, f64::max)
    }

    #[test]
    fn hessian_bounds_hold_at_random_points() {
        let sks = [
            Skeleton::Segment {
                a: DVec3::new(-1.0, 0.2, 0.0),
                b: DVec3::new(2.0, 0.0, 0.5),
            },
            Skeleton::Triangle {
                vertices: [
                    DVec3::ZERO,
                    DVec3::new(2.0, 0.0, 0.0),
                    DVec3::new(0.5, 1.5, 0.2),
                ],
            },
            Skeleton::Arc {
                center: DVec3::ZERO,
                normal: DVec3::Z,
                start: DVec3::new(1.5, 0.0, 0.0),
                angle: 4.0,
            },
        ];
        let mut rng = crate::shell::rng::SplitMix64::new(4);
        for sk in sks {
            for b in [0.1, 1.0, 5.0] {
                let p = prim(sk.clone(), 0.3, b);
                let geo = Geometry::of(&p.skeleton).unwrap();
                let mut checked = 0;
                for _ in 0..300 {
                    let x = (DVec3::new(rng.unit(), rng.unit(), rng.unit()) - 0.5) * 8.0;
                    let rho = 0.1 * rng.unit();
                    // Any point within rho of x obeys the bound at x.
                    let y = x + rng.direction() * rho * rng.unit();
                    let bound = geo.hessian.at(p.s, x, rho) * p.w;
                    let got = hessian_norm(&p, y);
                    if dist_skeleton(y, &p.skeleton) > 0.05 {
                        assert!(
                            got <= bound * (1.0 + 1e-6) + 1e-9,
                            "{sk:?} B={b}: {got} > {bound}"
                        );
                        checked += 1;
                    }
                }
                assert!(checked > 200);
            }
        }
    }

    fn dist_skeleton(x: DVec3, sk: &Skeleton) -> f64 {
        match sk {
            Skeleton::Segment { a, b } => dist_segment(x, *a, *b),
            Skeleton::Triangle { vertices } => dist_triangle(x, *vertices),
            _ => (0..2000)
                .map(|j| {
                    let f = 4.0 * j as f64 / 1999.0;
                    (x - DVec3::new(1.5 * f.cos(), 1.5 * f.sin(), 0.0)).length()
                })
                .fold(f64::INFINITY, f64::min),
        }
    }

    #[test]
    fn certified_ellipsoid_is_tight_and_a_smaller_one_is_rejected() {
        let p = prim(
            Skeleton::Segment {
                a: DVec3::ZERO,
                b: DVec3::new(3.0, 0.0, 0.0),
            },
            0.4,
            1.0,
        );
        assert_eq!(p.declared, Kind::Segment);
        let eps = 0.01;
        let d = crate::shell::support::support_radius(&p, eps).unwrap();
        let e = certified_ellipsoid(&p, eps, d).unwrap();
        let geo = Geometry::of(&p.skeleton).unwrap();
        assert!(!certify_surface(&p, eps, &e.scaled(0.98), &geo));
        // Some point just outside the certified surface comes within 3 % of ε.
        let near = mvee::sphere_points(2000)
            .iter()
            .map(|y| {
                let x = e.center
                    + (0..3)
                        .map(|k| e.axes[k] * (e.radii[k] * y[k]))
                        .sum::<DVec3>();
                p.field(V3::from(x))
            })
            .fold(0.0, f64::max);
        assert!(near < eps && near > 0.97 * eps, "{near}");
    }

    #[test]
    fn distances_to_triangles() {
        let v = [DVec3::ZERO, DVec3::X, DVec3::Y];
        assert!((dist_triangle(DVec3::new(0.2, 0.2, 0.5), v) - 0.5).abs() < 1e-12);
        assert!((dist_triangle(DVec3::new(-1.0, 0.5, 0.0), v) - 1.0).abs() < 1e-12);
        assert!((dist_triangle(DVec3::new(1.0, 1.0, 0.0), v) - 0.5f64.sqrt()).abs() < 1e-12);
        assert!((dist_triangle(DVec3::new(-3.0, -4.0, 0.0), v) - 5.0).abs() < 1e-12);
    }
}
