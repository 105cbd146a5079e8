//! Automatic conservative shells per primitive kind (docs/algorithm.md §2; `docs/shells.md`
//! has the proofs and the measured tightness).
//!
//! - point: the sphere of radius `D` ([`support::support_radius`]), exactly `{ f >= ε }`;
//! - plane: the slab `|n·(x - p)| <= D`, a quadric, exactly `{ f >= ε }`;
//! - segment, triangle, arc: one ellipsoid fitted to `{ f >= ε }` itself and proved to
//!   contain it ([`certify`]), 1.01–1.5 times the region's volume.
//!
//! Fallback when certification fails (not seen in the measured range): a cover of the
//! offset body `K ⊕ B(D)`. The skeleton is cut into pieces; each piece's offset body is
//! `conv(∪ B(g, D))` over a few points `g` whose hull contains it, and gets the
//! minimum-volume ellipsoid of samples of that body, scaled until the S-lemma certificate of
//! [`mvee`] proves every ball inside. One ellipsoid is the base quadric, the others become
//! perturbations ([`perturbation`]); the cut with the least inside volume wins, each extra
//! perturbation having to earn [`GAIN_PER_PERTURBATION`].
//!
//! Everything is deterministic: no random numbers, fixed sample sets, fixed candidate order.

use super::mvee::{self, Ellipsoid};
use super::{FreeForm, Quadric};
use super::{certify, support};
use crate::field::{Primitive, Skeleton};
use glam::DVec3;
use std::collections::HashMap;
use std::sync::{Mutex, OnceLock};

/// Perturbation ellipsoids are the piece's ellipsoid with radii times this; the gap lets a
/// finite `κ` cover the piece (larger: smaller `κ`, more volume).
pub const GROW: f64 = 1.02;

/// A cut into more pieces is taken only if each extra perturbation shrinks the inside volume
/// by this factor at least (perturbations cost hardware work per tile).
pub const GAIN_PER_PERTURBATION: f64 = 0.9;

/// The automatic shell of `p`, containing `{ f_p >= eps }`; `None` when that set is empty.
///
/// Point and plane: the exact sphere and slab. Segment, triangle, arc: the field-certified
/// ellipsoid of [`certify`] when it is found (in every case measured it is the tightest),
/// else the best offset-body cover of [`candidates`]. The certified kinds' results are
/// memoised per process (the construction is deterministic, so the cache changes nothing
/// but time; a render, `simulate` and `bench-methods` build a scene's shells more than
/// once); a point's and a plane's shells cost less to build than to look up.
pub fn shell_for(p: &Primitive, eps: f64) -> Option<FreeForm> {
    if matches!(p.skeleton, Skeleton::Point { .. } | Skeleton::Plane { .. }) {
        return build(p, eps);
    }
    let key = cache_key(p, eps);
    let cache = CACHE.get_or_init(|| Mutex::new(HashMap::new()));
    if let Some(hit) = cache.lock().ok().and_then(|c| c.get(&key).cloned()) {
        return hit;
    }
    let out = build(p, eps);
    if let Ok(mut c) = cache.lock() {
        if c.len() >= CACHE_LIMIT {
            c.clear();
        }
        c.insert(key, out.clone());
    }
    out
}

/// Memo of [`shell_for`], keyed by the bits of everything the shell depends on.
static CACHE: OnceLock<Mutex<HashMap<Vec<u64>, Option<FreeForm>>>> = OnceLock::new();
/// Entries kept (a few hundred bytes each); above it the memo starts again. 4096 made the
/// second build of a scene of 10 000 segments miss nearly every entry (25–50 ms each).
const CACHE_LIMIT: usize = 1 << 17;

fn cache_key(p: &Primitive, eps: f64) -> Vec<u64> {
    let mut k = vec![p.s.to_bits(), p.w.to_bits(), eps.to_bits()];
    let mut v = |x: DVec3| k.extend([x.x.to_bits(), x.y.to_bits(), x.z.to_bits()]);
    match &p.skeleton {
        Skeleton::Point { center } => v(*center),
        Skeleton::Segment { a, b } => {
            v(*a);
            v(*b);
        }
        Skeleton::Triangle { vertices } => vertices.iter().for_each(|x| v(*x)),
        Skeleton::Arc {
            center,
            normal,
            start,
            angle,
        } => {
            v(*center);
            v(*normal);
            v(*start);
            v(DVec3::splat(*angle));
        }
        Skeleton::Plane { point, normal } => {
            v(*point);
            v(*normal);
            v(DVec3::ZERO);
        }
    }
    k.push(p.kind() as u64);
    k
}

fn build(p: &Primitive, eps: f64) -> Option<FreeForm> {
    let d = support::support_radius(p, eps)?;
    match certify::certified_ellipsoid(p, eps, d) {
        Some(e) => {
            let small = e.radii.iter().copied().fold(f64::INFINITY, f64::min);
            Some(FreeForm::plain(
                e.scaled(far_pad(e.center.length(), small)).quadric(),
            ))
        }
        None => shell_for_skeleton(&p.skeleton, d),
    }
}

/// Factor (`>= 1`) that grows a quadric shell of radius `r` centred `c` from the origin so
/// that its world-space coefficients, which mix terms of order `(c / r)²` into a value of
/// order 1 at the boundary, still put the region inside after rounding: the relative error
/// of the value is a few `ulp · (c / r + 1)²`, of the radius half that (`tiny_far`: a point
/// of R = 8e-3 at 1.7e4 from the origin, `(c / r)² = 1.2e11`, lost 1e-5 of its field).
/// Exactly 1 where the padding would be below 1e-12 (every scene near the origin).
pub fn far_pad(c: f64, r: f64) -> f64 {
    let k = c.abs() / r + 1.0;
    let eta = 8.0 * f64::EPSILON * k * k;
    if eta.is_finite() && eta >= 1e-12 {
        1.0 + eta
    } else {
        1.0
    }
}

/// The better of two shells: the smaller inside, each extra perturbation having to earn
/// [`GAIN_PER_PERTURBATION`].
fn choose(best: FreeForm, c: FreeForm) -> FreeForm {
    let extra = c.perturbation_count() as i32 - best.perturbation_count() as i32;
    if volume(&c) < volume(&best) * GAIN_PER_PERTURBATION.powi(extra) {
        c
    } else {
        best
    }
}

/// A free form containing the offset body `skeleton ⊕ B(d)`.
pub fn shell_for_skeleton(skeleton: &Skeleton, d: f64) -> Option<FreeForm> {
    candidates(skeleton, d).into_iter().reduce(choose)
}

/// Every construction tried for `skeleton ⊕ B(d)`, fewest pieces first.
pub fn candidates(skeleton: &Skeleton, d: f64) -> Vec<FreeForm> {
    if !(d > 0.0 && d.is_finite()) {
        return Vec::new();
    }
    match skeleton {
        Skeleton::Point { center } => {
            let d = d * far_pad(center.length(), d);
            vec![FreeForm::plain(Ellipsoid::sphere(*center, d).quadric())]
        }
        Skeleton::Plane { point, normal } => {
            let d = d * far_pad(normal.normalize().dot(*point), d);
            vec![FreeForm::plain(slab(*point, *normal, d))]
        }
        Skeleton::Segment { a, b } => (1..=4)
            .filter_map(|n| {
                let pieces: Vec<Piece> = (0..n)
                    .map(|k| {
                        let p0 = a.lerp(*b, k as f64 / n as f64);
                        let p1 = a.lerp(*b, (k + 1) as f64 / n as f64);
                        Piece::convex(vec![p0, p1])
                    })
                    .collect();
                cover(&pieces, d)
            })
            .collect(),
        Skeleton::Triangle { vertices } => triangle_cuts(*vertices)
            .into_iter()
            .filter_map(|pieces| cover(&pieces, d))
            .collect(),
        Skeleton::Arc {
            center,
            normal,
            start,
            angle,
        } => (1..=6)
            .filter_map(|n| {
                let pieces: Vec<Piece> = (0..n)
                    .map(|k| {
                        let f0 = angle * k as f64 / n as f64;
                        let f1 = angle * (k + 1) as f64 / n as f64;
                        Piece::arc(*center, *normal, *start, f0, f1)
                    })
                    .collect();
                cover(&pieces, d)
            })
            .collect(),
    }
}

/// The slab `d² - (n·(x - point))² >= 0` (exact ε-support of a plane).
fn slab(point: DVec3, normal: DVec3, d: f64) -> Quadric {
    let n = normal.normalize();
    let c = n.dot(point);
    Quadric::new([
        -n.x * n.x,
        -n.y * n.y,
        -n.z * n.z,
        -2.0 * n.x * n.y,
        -2.0 * n.x * n.z,
        -2.0 * n.y * n.z,
        2.0 * c * n.x,
        2.0 * c * n.y,
        2.0 * c * n.z,
        d * d - c * c,
    ])
}

/// A piece of skeleton: `hull` are points whose convex hull contains it (what the
/// certificate checks), `on` are points of it (what the fit samples).
struct Piece {
    hull: Vec<DVec3>,
    on: Vec<DVec3>,
}

impl Piece {
    /// A convex piece given by its extreme points.
    fn convex(points: Vec<DVec3>) -> Self {
        Self {
            on: points.clone(),
            hull: points,
        }
    }

    /// The arc `center + r(cos φ e1 + sin φ e2)`, `φ ∈ [f0, f1]`: points every ≤ 5° and,
    /// between each two, the tangents' intersection, so that the hull contains the arc.
    fn arc(center: DVec3, normal: DVec3, start: DVec3, f0: f64, f1: f64) -> Self {
        let r = start.length();
        let e1 = start / r;
        let e2 = normal.normalize().cross(e1);
        let at = |phi: f64, rad: f64| center + (e1 * phi.cos() + e2 * phi.sin()) * rad;
        let m = ((f1 - f0) / 5f64.to_radians()).ceil().max(2.0) as usize;
        let step = (f1 - f0) / m as f64;
        let on: Vec<DVec3> = (0..=m).map(|j| at(f0 + step * j as f64, r)).collect();
        let mut hull = on.clone();
        let r_tan = r / (0.5 * step).cos() * (1.0 + 1e-12);
        hull.extend((0..m).map(|j| at(f0 + step * (j as f64 + 0.5), r_tan)));
        // The fit needs only a few of the points on the arc.
        let stride = m.div_ceil(8);
        let on = on
            .iter()
            .enumerate()
            .filter(|(j, _)| j % stride == 0 || *j == m)
            .map(|(_, p)| *p)
            .collect();
        Self { hull, on }
    }

    /// An ellipsoid containing this piece's offset by `d`.
    fn ellipsoid(&self, d: f64) -> Option<Ellipsoid> {
        mvee::enclose_balls(&self.on, &self.hull, d)
    }
}

/// Cuts of a triangle tried: whole; halved at the longest edge's midpoint; four by the
/// edge midpoints.
fn triangle_cuts(v: [DVec3; 3]) -> Vec<Vec<Piece>> {
    let tri = |a: DVec3, b: DVec3, c: DVec3| Piece::convex(vec![a, b, c]);
    // Longest edge v[i] v[j], opposite vertex v[k].
    let len = |i: usize, j: usize| (v[i] - v[j]).length_squared();
    let (i, j, k) = [(0, 1, 2), (1, 2, 0), (2, 0, 1)]
        .into_iter()
        .fold(
            (0, 1, 2),
            |b, e| {
                if len(e.0, e.1) > len(b.0, b.1) { e } else { b }
            },
        );
    let m = 0.5 * (v[i] + v[j]);
    let (m01, m12, m20) = (
        0.5 * (v[0] + v[1]),
        0.5 * (v[1] + v[2]),
        0.5 * (v[2] + v[0]),
    );
    vec![
        vec![tri(v[0], v[1], v[2])],
        vec![tri(v[i], m, v[k]), tri(m, v[j], v[k])],
        vec![
            tri(m01, m12, m20),
            tri(v[0], m01, m20),
            tri(v[1], m12, m01),
            tri(v[2], m20, m12),
        ],
    ]
}

/// A free form containing every piece's offset body.
fn cover(pieces: &[Piece], d: f64) -> Option<FreeForm> {
    let ells: Vec<Ellipsoid> = pieces
        .iter()
        .map(|p| p.ellipsoid(d))
        .collect::<Option<_>>()?;
    Some(union_form(&ells))
}

/// A free form whose inside contains every ellipsoid of `ells` (non-empty): base = the one
/// nearest the middle, perturbations ([`perturbation`]) for the others not inside it.
pub fn union_form(ells: &[Ellipsoid]) -> FreeForm {
    let mid = ells.iter().map(|e| e.center).sum::<DVec3>() / ells.len().max(1) as f64;
    let base = (0..ells.len())
        .min_by(|&a, &b| {
            let da = (ells[a].center - mid).length_squared();
            let db = (ells[b].center - mid).length_squared();
            da.total_cmp(&db)
        })
        .unwrap_or(0);
    let mut form = FreeForm::plain(ells[base].quadric());
    for (k, e) in ells.iter().enumerate() {
        if let Some(q) = (k != base)
            .then(|| perturbation(&ells[base], e, GROW))
            .flatten()
        {
            form.perturbations.push(FreeForm::plain(q));
        }
    }
    form
}

/// A perturbation `κ·q_P`, `P = g` grown by `grow`, such that base `+ (κ q_P)²₊ >= 0` on all
/// of `g`; `None` when `g` lies inside the base already.
///
/// On `g`, `q_P >= τ = 1 - 1/grow²`; the base quadric `1 - |x|²_base` is at least `-M` there
/// with `√(M + 1) = |c_g - c_base|_base + ‖L_base⁻¹ L_g‖` (triangle inequality), so
/// `κ = √M / τ` suffices.
pub fn perturbation(base: &Ellipsoid, g: &Ellipsoid, grow: f64) -> Option<Quadric> {
    let to_base = |x: DVec3| {
        DVec3::new(
            x.dot(base.axes[0]) / base.radii[0],
            x.dot(base.axes[1]) / base.radii[1],
            x.dot(base.axes[2]) / base.radii[2],
        )
    };
    let c = to_base(g.center - base.center).length();
    // M = L_base⁻¹ L_g; its spectral norm from the eigenvalues of MᵀM.
    let cols = [0, 1, 2].map(|j| to_base(g.axes[j] * g.radii[j]));
    let mut mtm = [[0.0; 3]; 3];
    for a in 0..3 {
        for b in 0..3 {
            mtm[a][b] = cols[a].dot(cols[b]);
        }
    }
    let (vals, _) = mvee::sym_eigen(mtm);
    let sigma = vals.iter().copied().fold(0.0, f64::max).sqrt() * (1.0 + 1e-9);
    let reach = c + sigma;
    if reach <= 1.0 - 1e-9 {
        return None;
    }
    let m = reach * reach - 1.0;
    let tau = 1.0 - 1.0 / (grow * grow);
    let kappa = m.max(0.0).sqrt() / tau * (1.0 + 1e-9) + 1e-9;
    Some(g.scaled(grow).quadric().scaled(kappa))
}

/// Inside volume of a bounded free form whose base and perturbations are ellipsoids,
/// estimated on a fixed Halton point set in their joint bounding box (about 1 % error).
pub fn volume(form: &FreeForm) -> f64 {
    let Some((lo, hi)) = super::bounds::free_form_box(form) else {
        return f64::INFINITY;
    };
    let n: u64 = 16_384;
    let ext = hi - lo;
    let inside = (1..=n)
        .filter(|&i| {
            let u = DVec3::new(halton(i, 2), halton(i, 3), halton(i, 5));
            form.contains(lo + u * ext)
        })
        .count();
    ext.x * ext.y * ext.z * inside as f64 / n as f64
}

/// The `i`-th element of the van der Corput sequence in `base`.
pub fn halton(mut i: u64, base: u64) -> f64 {
    let (mut f, mut r) = (1.0, 0.0);
    while i > 0 {
        f /= base as f64;
        r += f * (i % base) as f64;
        i /= base;
    }
    r
}
