//! Ellipsoids for automatic shells: the minimum-volume enclosing ellipsoid of a point set
//! (Khachiyan's algorithm with Todd–Yildirim away steps) and an exact certificate that an
//! ellipsoid contains a ball, which is what makes the shells conservative by construction.
//!
//! Containment of a ball `B(v, d)` in `E = { x : (x-o)ᵀA(x-o) <= 1 }` is decided with the
//! S-lemma: it holds iff some `λ > μ_max(A)` makes
//! `φ(λ) = 1 - λ d² - λ Σ_i μ_i c_i² / (λ - μ_i) >= 0`, where `μ_i` are the eigenvalues of `A`
//! and `c_i` the components of `v - o` along its eigenvectors. `φ` is concave, so its maximum
//! is found by bisection on `φ'`. No direction sampling is involved.

use super::Quadric;
use glam::{DMat4, DVec3, DVec4};

/// An ellipsoid `center + Σ_k y_k radii_k axes_k`, `|y| <= 1`, with orthonormal axes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ellipsoid {
    /// The centre, scene units.
    pub center: DVec3,
    /// Orthonormal.
    pub axes: [DVec3; 3],
    /// Semi-axes, `> 0`.
    pub radii: [f64; 3],
}

impl Ellipsoid {
    /// A sphere.
    pub fn sphere(center: DVec3, r: f64) -> Self {
        Self {
            center,
            axes: [DVec3::X, DVec3::Y, DVec3::Z],
            radii: [r; 3],
        }
    }

    /// `4/3 π r1 r2 r3`.
    pub fn volume(&self) -> f64 {
        4.0 / 3.0 * std::f64::consts::PI * self.radii[0] * self.radii[1] * self.radii[2]
    }

    /// The quadric `1 - Σ ((p - c)·a_k / r_k)²` (inside where `>= 0`, 1 at the centre).
    pub fn quadric(&self) -> Quadric {
        Quadric::ellipsoid(self.center, self.axes, self.radii)
    }

    /// The same ellipsoid with every radius times `t` (about its centre).
    pub fn scaled(&self, t: f64) -> Self {
        Self {
            radii: self.radii.map(|r| r * t),
            ..*self
        }
    }

    /// `(p - c)ᵀ A (p - c)`: below 1 inside.
    pub fn norm2(&self, p: DVec3) -> f64 {
        let q = p - self.center;
        (0..3)
            .map(|k| (q.dot(self.axes[k]) / self.radii[k]).powi(2))
            .sum()
    }

    /// `sup_λ φ(λ)` of the S-lemma (module doc): `>= 0` iff `B(v, d) ⊆ self`.
    pub fn ball_certificate(&self, v: DVec3, d: f64) -> f64 {
        let q = v - self.center;
        let mu = self.radii.map(|r| 1.0 / (r * r));
        let c2 = [0, 1, 2].map(|k| q.dot(self.axes[k]).powi(2));
        let mu_max = mu[0].max(mu[1]).max(mu[2]);
        let phi = |lam: f64| {
            let mut s = 0.0;
            for k in 0..3 {
                if c2[k] > 0.0 {
                    s += mu[k] * c2[k] / (lam - mu[k]);
                }
            }
            1.0 - lam * d * d - lam * s
        };
        // φ'(λ) = -d² + Σ μ_i² c_i² / (λ - μ_i)²; decreasing in λ.
        let dphi = |lam: f64| {
            let mut s = 0.0;
            for k in 0..3 {
                if c2[k] > 0.0 {
                    s += (mu[k] * mu[k] * c2[k]) / ((lam - mu[k]) * (lam - mu[k]));
                }
            }
            s - d * d
        };
        let m2: f64 = (0..3).map(|k| mu[k] * mu[k] * c2[k]).sum();
        let x_lo = mu_max * 1e-15;
        if d <= 0.0 {
            // A point: inside iff its norm is at most 1.
            return 1.0 - self.norm2(v);
        }
        let x_hi = (2.0 * m2.sqrt() / d).max(2.0 * x_lo);
        if dphi(mu_max + x_lo) <= 0.0 {
            return phi(mu_max + x_lo);
        }
        let (mut lo, mut hi) = (x_lo.ln(), x_hi.ln());
        for _ in 0..200 {
            let mid = 0.5 * (lo + hi);
            if dphi(mu_max + mid.exp()) > 0.0 {
                lo = mid;
            } else {
                hi = mid;
            }
            if hi - lo < 1e-13 {
                break;
            }
        }
        phi(mu_max + (0.5 * (lo + hi)).exp())
    }

    /// Does `self` contain the ball `B(v, d)`? (Exact up to rounding, see module doc.)
    pub fn contains_ball(&self, v: DVec3, d: f64) -> bool {
        self.ball_certificate(v, d) >= 0.0
    }

    /// The least `t` with `B(v, d) ⊆ self.scaled(t)`, from above (to 1e-12 relative).
    pub fn ball_scale(&self, v: DVec3, d: f64) -> f64 {
        let rmin = self.radii[0].min(self.radii[1]).min(self.radii[2]);
        // The sphere of radius |v - c| + d about the centre contains the ball.
        let mut hi = ((v - self.center).length() + d) / rmin * (1.0 + 1e-12);
        let mut lo = 0.0;
        while hi - lo > 1e-12 * hi {
            let mid = 0.5 * (lo + hi);
            if self.scaled(mid).contains_ball(v, d) {
                hi = mid;
            } else {
                lo = mid;
            }
        }
        hi
    }
}

/// Eigen-decomposition of a symmetric 3×3 matrix (cyclic Jacobi): eigenvalues and
/// orthonormal eigenvectors, deterministic.
pub fn sym_eigen(m: [[f64; 3]; 3]) -> ([f64; 3], [DVec3; 3]) {
    let mut a = m;
    let mut v = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
    for _sweep in 0..64 {
        let off = a[0][1].abs() + a[0][2].abs() + a[1][2].abs();
        let diag = a[0][0].abs() + a[1][1].abs() + a[2][2].abs();
        if off <= 1e-300 || off <= 1e-17 * diag {
            break;
        }
        for (p, q) in [(0, 1), (0, 2), (1, 2)] {
            if a[p][q] == 0.0 {
                continue;
            }
            let theta = (a[q][q] - a[p][p]) / (2.0 * a[p][q]);
            let t = theta.signum() / (theta.abs() + (theta * theta + 1.0).sqrt());
            let t = if theta == 0.0 { 1.0 } else { t };
            let c = 1.0 / (t * t + 1.0).sqrt();
            let s = t * c;
            for row in a.iter_mut() {
                let (akp, akq) = (row[p], row[q]);
                row[p] = c * akp - s * akq;
                row[q] = s * akp + c * akq;
            }
            let (rp, rq) = (a[p], a[q]);
            for k in 0..3 {
                a[p][k] = c * rp[k] - s * rq[k];
                a[q][k] = s * rp[k] + c * rq[k];
            }
            for row in v.iter_mut() {
                let (vp, vq) = (row[p], row[q]);
                row[p] = c * vp - s * vq;
                row[q] = s * vp + c * vq;
            }
        }
    }
    let vals = [a[0][0], a[1][1], a[2][2]];
    let vecs = [0, 1, 2].map(|k| DVec3::new(v[0][k], v[1][k], v[2][k]).normalize());
    // Re-orthonormalise (Gram–Schmidt) so that the quadric built from them is exact.
    let e0 = vecs[0];
    let e1 = (vecs[1] - e0 * e0.dot(vecs[1])).normalize();
    let e2 = e0.cross(e1);
    let e2 = if e2.dot(vecs[2]) < 0.0 { -e2 } else { e2 };
    (vals, [e0, e1, e2])
}

/// `n` points spread evenly over the unit sphere (Fibonacci lattice), deterministic.
pub fn sphere_points(n: usize) -> Vec<DVec3> {
    let golden = std::f64::consts::PI * (3.0 - 5f64.sqrt());
    (0..n)
        .map(|i| {
            let z = 1.0 - (2 * i + 1) as f64 / n as f64;
            let r = (1.0 - z * z).max(0.0).sqrt();
            let phi = golden * i as f64;
            DVec3::new(r * phi.cos(), r * phi.sin(), z)
        })
        .collect()
}

/// The minimum-volume ellipsoid enclosing `points` to relative tolerance `tol` (Khachiyan
/// with away steps). `None` when the points do not span space.
pub fn khachiyan(points: &[DVec3], tol: f64) -> Option<Ellipsoid> {
    khachiyan_from(points, Vec::new(), tol).map(|(e, _)| e)
}

/// [`khachiyan`] from starting weights `u0` (padded with zeros, uniform when all zero);
/// returns the ellipsoid and the final weights, for warm starts.
fn khachiyan_from(points: &[DVec3], u0: Vec<f64>, tol: f64) -> Option<(Ellipsoid, Vec<f64>)> {
    let n = points.len();
    if n < 4 {
        return None;
    }
    let mean = points.iter().copied().sum::<DVec3>() / n as f64;
    let scale = points
        .iter()
        .map(|p| (*p - mean).length())
        .fold(0.0, f64::max);
    if scale.is_nan() || scale <= 0.0 || !scale.is_finite() {
        return None;
    }
    let q: Vec<DVec4> = points
        .iter()
        .map(|p| ((*p - mean) / scale).extend(1.0))
        .collect();
    let mut u = u0;
    u.resize(n, 0.0);
    let total: f64 = u.iter().sum();
    if total > 0.0 {
        u.iter_mut().for_each(|v| *v /= total);
    } else {
        u = vec![1.0 / n as f64; n];
    }
    let mut omega = vec![0.0; n];
    let mut xi = DMat4::ZERO;
    for iter in 0..100_000 {
        if iter % 64 == 0 {
            // Refresh X⁻¹ and ω from scratch (the rank-one updates drift).
            let mut x = DMat4::ZERO;
            for (qi, ui) in q.iter().zip(&u) {
                if *ui > 0.0 {
                    x += outer(*qi, *qi) * *ui;
                }
            }
            let det = x.determinant().abs();
            if det.is_nan() || det <= 1e-300 {
                return None;
            }
            xi = x.inverse();
            for i in 0..n {
                omega[i] = q[i].dot(xi * q[i]);
            }
        }
        let (mut j, mut k) = (0, usize::MAX);
        for i in 0..n {
            if omega[i] > omega[j] {
                j = i;
            }
            if u[i] > 0.0 && (k == usize::MAX || omega[i] < omega[k]) {
                k = i;
            }
        }
        let up = omega[j] / 4.0 - 1.0;
        // No point with weight left (weights that are all 0 or NaN, degenerate input): only
        // the step towards `j` is possible.
        let down = if k == usize::MAX {
            f64::NEG_INFINITY
        } else {
            1.0 - omega[k] / 4.0
        };
        if up.max(down) <= tol {
            break;
        }
        // X' = a X + b q qᵀ with (a, b) = (1-β, β) towards j or (1+β, -β) away from k;
        // Sherman–Morrison gives X'⁻¹ and every ω in O(n).
        let (i0, a, b) = if up >= down {
            let beta = (omega[j] - 4.0) / (4.0 * (omega[j] - 1.0));
            u.iter_mut().for_each(|v| *v *= 1.0 - beta);
            u[j] += beta;
            (j, 1.0 - beta, beta)
        } else {
            let beta = ((4.0 - omega[k]) / (4.0 * (omega[k] - 1.0))).min(u[k] / (1.0 - u[k]));
            u.iter_mut().for_each(|v| *v *= 1.0 + beta);
            u[k] = (u[k] - beta).max(0.0);
            (k, 1.0 + beta, -beta)
        };
        let g = b / a;
        let v = xi * q[i0];
        let den = 1.0 + g * omega[i0];
        if den.is_nan() || den <= 0.0 {
            return None;
        }
        xi = (xi - outer(v, v) * (g / den)) * (1.0 / a);
        for i in 0..n {
            let qv = q[i].dot(v);
            omega[i] = (omega[i] - g * qv * qv / den) / a;
        }
    }
    // Centre and covariance of the weights; E = { (x-c)ᵀ (3 Σ)⁻¹ (x-c) <= 1 }.
    let mut c = DVec3::ZERO;
    for (qi, ui) in q.iter().zip(&u) {
        c += qi.truncate() * *ui;
    }
    let mut s = [[0.0; 3]; 3];
    for (qi, ui) in q.iter().zip(&u) {
        let p = qi.truncate() - c;
        let pa = p.to_array();
        for a in 0..3 {
            for b in 0..3 {
                s[a][b] += ui * pa[a] * pa[b];
            }
        }
    }
    let (vals, axes) = sym_eigen(s);
    if vals.iter().any(|v| v.is_nan() || *v <= 0.0) {
        return None;
    }
    let e = Ellipsoid {
        center: mean + c * scale,
        axes,
        radii: vals.map(|v| (3.0 * v).sqrt() * scale),
    };
    Some((e, u))
}

fn outer(a: DVec4, b: DVec4) -> DMat4 {
    DMat4::from_cols(a * b.x, a * b.y, a * b.z, a * b.w)
}

/// The point of the ball `B(g, d)` farthest out in `e`'s norm (ascent `u ← ∇/|∇|`, which
/// increases a convex function on the sphere at every step) and its `norm2`.
pub fn farthest_on_ball(e: &Ellipsoid, g: DVec3, d: f64) -> (DVec3, f64) {
    let grad = |x: DVec3| {
        let q = x - e.center;
        (0..3)
            .map(|k| e.axes[k] * (q.dot(e.axes[k]) / (e.radii[k] * e.radii[k])))
            .sum::<DVec3>()
    };
    let mut u = grad(g).try_normalize().unwrap_or_else(|| {
        // At the centre: the shortest axis.
        let k = (0..3)
            .min_by(|&a, &b| e.radii[a].total_cmp(&e.radii[b]))
            .unwrap_or(0);
        e.axes[k]
    });
    for _ in 0..40 {
        match grad(g + u * d).try_normalize() {
            Some(v) if (v - u).length_squared() > 1e-24 => u = v,
            _ => break,
        }
    }
    let x = g + u * d;
    (x, e.norm2(x))
}

/// The ellipsoid containing every ball `B(g, d)`, `g` in `hull`, fitted to the balls
/// around the points `on` (points of the body's skeleton). Fit: the minimum-volume
/// ellipsoid of points on those balls, refined by adding each ball's farthest-out point
/// until none sticks out (an active-set Khachiyan). Guarantee: the result is scaled about
/// its centre until the S-lemma certificate holds for every ball around `hull` (with a
/// relative margin of `1e-9`); the fit only steers the shape.
pub fn enclose_balls(on: &[DVec3], hull: &[DVec3], d: f64) -> Option<Ellipsoid> {
    const TOL: f64 = 1e-3;
    let dirs = sphere_points(32);
    let mut pts: Vec<DVec3> = on
        .iter()
        .flat_map(|g| dirs.iter().map(move |u| *g + *u * d))
        .collect();
    let mut u = Vec::new();
    let mut e = None;
    for _round in 0..16 {
        let (fit, w) = khachiyan_from(&pts, u, TOL)?;
        u = w;
        let before = pts.len();
        for g in on {
            let (x, n2) = farthest_on_ball(&fit, *g, d);
            if n2 > 1.0 + 2.0 * TOL {
                pts.push(x);
            }
        }
        e = Some(fit);
        if pts.len() == before {
            break;
        }
    }
    let e = e?;
    let d_check = d * (1.0 + 1e-9);
    let mut t: f64 = 0.0;
    for g in hull {
        if !e.scaled(t).contains_ball(*g, d_check) {
            t = t.max(e.ball_scale(*g, d_check));
        }
    }
    let out = e.scaled(t * (1.0 + 1e-9));
    hull.iter()
        .all(|g| out.contains_ball(*g, d_check))
        .then_some(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn certificate_matches_sphere_geometry() {
        let e = Ellipsoid::sphere(DVec3::ZERO, 1.0);
        for (c, d) in [(0.3, 0.69), (0.5, 0.49), (0.0, 0.99)] {
            assert!(e.contains_ball(DVec3::new(c, 0.0, 0.0), d));
            assert!(!e.contains_ball(DVec3::new(c, 0.0, 0.0), d + 0.02));
        }
        // t such that 0.5 + 0.3 = t.
        let t = e.ball_scale(DVec3::new(0.0, 0.5, 0.0), 0.3);
        assert!((t - 0.8).abs() < 1e-9, "{t}");
    }

    #[test]
    fn certificate_matches_dense_sampling_on_an_ellipsoid() {
        let e = Ellipsoid {
            center: DVec3::new(0.2, -0.1, 0.3),
            axes: sym_eigen([[2.0, 0.3, 0.1], [0.3, 1.0, -0.2], [0.1, -0.2, 0.5]]).1,
            radii: [2.0, 1.0, 0.4],
        };
        let dirs = sphere_points(20_000);
        for v in [DVec3::new(0.5, 0.1, 0.2), DVec3::new(-1.0, 0.3, 0.3)] {
            let t = e.ball_scale(v, 0.2);
            // Just above t every sampled ball point is inside; just below one is not.
            let inside = |t: f64| dirs.iter().all(|u| e.scaled(t).norm2(v + *u * 0.2) <= 1.0);
            assert!(inside(t * (1.0 + 1e-9)));
            assert!(!inside(t * (1.0 - 1e-3)));
        }
    }

    #[test]
    fn khachiyan_of_a_box_is_its_circumscribed_ellipsoid() {
        let mut pts = Vec::new();
        for i in 0..8 {
            let s = |b: usize| if i >> b & 1 == 1 { 1.0 } else { -1.0 };
            pts.push(DVec3::new(3.0 * s(0), 2.0 * s(1), s(2)));
        }
        let e = khachiyan(&pts, 1e-9).unwrap();
        // The minimum ellipsoid of a box has semi-axes √3 times its half-sides.
        let mut r = e.radii;
        r.sort_by(f64::total_cmp);
        for (got, want) in r.iter().zip([1.0, 2.0, 3.0]) {
            assert!((got / (want * 3f64.sqrt()) - 1.0).abs() < 1e-6, "{r:?}");
        }
    }
}
