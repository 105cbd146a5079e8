//! The fidget trees of [`crate::fields`] against convpipe's `Primitive::field` (`f64`), at
//! sample points around each primitive, with fidget's JIT point and bulk (SIMD, the
//! renderer's) evaluators (`f32`).
//!
//! Samples: a point of the skeleton (a little beyond a segment's or arc's ends and a
//! triangle's edges, anywhere on a plane's patch), moved by a random direction times a
//! log-uniform distance from 1e-3 kernel widths to the ε-support radius at `ε = 1e-6 ×
//! peak`; a quarter of them kept in the skeleton's own plane (arc, triangle), a few on the
//! arc's axis; each rounded to `f32`, the precision fidget takes its inputs in. Errors are taken where convpipe's field is above `FLOOR × peak`.

use crate::fields;
use anyhow::{Result, bail};
use convpipe::arith::vec3::V3;
use convpipe::field::{Primitive, Skeleton};
use fidget::jit::JitShape;
use fidget::shape::EzShape;
use fidget::types::Interval;
use glam::DVec3;

/// Errors count where convpipe's field exceeds this fraction of its peak.
pub const FLOOR: f64 = 1e-6;
/// The largest relative error accepted there.
pub const MAX_REL: f64 = 1e-4;

/// One primitive's agreement.
pub struct Agreement {
    pub index: usize,
    pub kind: &'static str,
    /// Samples above the floor.
    pub counted: usize,
    /// max |fidget − convpipe| / convpipe over those.
    pub max_rel: f64,
    /// Where it is reached.
    pub worst: DVec3,
    /// max |fidget − convpipe| / T over all samples.
    pub max_abs_t: f64,
    /// fidget's interval width over a box of `BOX_WIDTHS` kernel widths, divided by the
    /// field's range sampled in the box: median and 90th percentile over `BOXES` boxes.
    pub looseness: [f64; 2],
}

/// Boxes for the looseness of fidget's interval bounds.
const BOXES: usize = 400;
/// Their side, in kernel widths `1/s` (about a 4³-voxel tile of a 1024² fig8 render).
pub const BOX_WIDTHS: f64 = 1.0;

/// xorshift64*: reproducible samples without a dependency.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        (self.0.wrapping_mul(0x2545_f491_4f6c_dd1d) >> 11) as f64 / (1u64 << 53) as f64
    }

    fn range(&mut self, a: f64, b: f64) -> f64 {
        a + (b - a) * self.next()
    }

    fn unit(&mut self) -> DVec3 {
        loop {
            let v = DVec3::new(
                self.range(-1.0, 1.0),
                self.range(-1.0, 1.0),
                self.range(-1.0, 1.0),
            );
            let l = v.length();
            if l > 1e-3 && l <= 1.0 {
                return v / l;
            }
        }
    }
}

/// A point of the skeleton (or just beyond it) and the normal of its plane, if it has one.
fn base(sk: &Skeleton, rng: &mut Rng, reach: f64) -> (DVec3, Option<DVec3>) {
    match sk {
        Skeleton::Point { center } => (*center, None),
        Skeleton::Segment { a, b } => (a.lerp(*b, rng.range(-0.3, 1.3)), None),
        Skeleton::Arc {
            center,
            normal,
            start,
            angle,
        } => {
            let e2 = normal.cross(*start);
            let phi = rng.range(-0.3, angle + 0.3);
            (*center + phi.cos() * *start + phi.sin() * e2, Some(*normal))
        }
        Skeleton::Triangle {
            vertices: [a, b, c],
        } => {
            let (mut u, mut v) = (rng.next(), rng.next());
            if u + v > 1.0 {
                (u, v) = (1.0 - u, 1.0 - v);
            }
            let centroid = (*a + *b + *c) / 3.0;
            let p = *a + u * (*b - *a) + v * (*c - *a);
            let n = (*b - *a).cross(*c - *a).normalize();
            (centroid + 1.3 * (p - centroid), Some(n))
        }
        Skeleton::Plane { point, normal } => {
            let t = normal.any_orthonormal_vector();
            let t2 = normal.cross(t);
            let p = *point + rng.range(-reach, reach) * t + rng.range(-reach, reach) * t2;
            (p, Some(*normal))
        }
    }
}

/// Compare one primitive's tree with its field at `n` sample points.
pub fn primitive(index: usize, p: &Primitive, threshold: f64, n: usize) -> Result<Agreement> {
    let shape = JitShape::from(fields::primitive(p));
    let tape = shape.ez_point_tape();
    let mut eval = JitShape::new_point_eval();
    let exact = |q: DVec3| p.field(V3::from(q));
    let near = 1e-3 / p.s;
    let mut rng =
        Rng(0x9e37_79b9_7f4a_7c15 ^ (index as u64 + 1).wrapping_mul(0x1234_5678_9abc_def1));
    // Peak: on the skeleton itself.
    let mut peak = 0.0f64;
    for _ in 0..256 {
        let (b, _) = base(&p.skeleton, &mut rng, 1.0 / p.s);
        peak = peak.max(exact(b));
    }
    let far = p
        .support_distance(FLOOR * peak)
        .unwrap_or(10.0 / p.s)
        .max(2.0 * near);
    let mut points = Vec::with_capacity(n);
    for i in 0..n {
        let (b, plane) = base(&p.skeleton, &mut rng, far);
        let mut dir = rng.unit();
        if let (Some(nrm), 0) = (plane, i % 4) {
            dir = (dir - nrm * nrm.dot(dir)).normalize_or(nrm.any_orthonormal_vector());
        }
        let dist = near * (far / near).powf(rng.next());
        let q = b + dir * dist;
        points.push(match (&p.skeleton, i % 16) {
            // Near the axis: the form's ρ → 0 end.
            (Skeleton::Arc { center, normal, .. }, 1) => {
                *center + *normal * rng.range(-far, far) + rng.unit() * near * rng.next()
            }
            _ => q,
        });
    }
    let mut out = Agreement {
        index,
        kind: p.kind().name(),
        counted: 0,
        max_rel: 0.0,
        worst: DVec3::ZERO,
        max_abs_t: 0.0,
        looseness: [0.0; 2],
    };
    // fidget takes its inputs in f32: compare at the point it is given (the rounding of the
    // input is the same for any f32 renderer; the check is of the tree).
    let points: Vec<DVec3> = points.iter().map(|q| q.as_vec3().as_dvec3()).collect();
    // The renderer's voxels go through the bulk (SIMD) evaluator: both are checked.
    let bulk = {
        let tape = shape.ez_float_slice_tape();
        let mut eval = JitShape::new_float_slice_eval();
        let axis = |c: fn(&DVec3) -> f64| points.iter().map(|q| c(q) as f32).collect::<Vec<_>>();
        let (xs, ys, zs) = (axis(|q| q.x), axis(|q| q.y), axis(|q| q.z));
        eval.eval(&tape, &xs, &ys, &zs)
            .map_err(|e| anyhow::anyhow!("fidget bulk evaluation: {e}"))?
            .to_vec()
    };
    for (&q, &g_bulk) in points.iter().zip(&bulk) {
        let f = exact(q);
        let (g, _) = eval
            .eval(&tape, q.x as f32, q.y as f32, q.z as f32)
            .map_err(|e| anyhow::anyhow!("fidget point evaluation: {e}"))?;
        let err = (g as f64 - f).abs().max((g_bulk as f64 - f).abs());
        if !err.is_finite() {
            bail!(
                "field check: primitive {index} ({}): fidget gives {g} (bulk {g_bulk}) at {q}, \
                 convpipe {f}",
                out.kind
            );
        }
        out.max_abs_t = out.max_abs_t.max(err / threshold);
        if f > FLOOR * peak {
            out.counted += 1;
            if err / f > out.max_rel {
                out.max_rel = err / f;
                out.worst = q;
            }
        }
    }
    out.looseness = looseness(&shape, &points, p.s, &exact, &mut rng)?;
    Ok(out)
}

/// [`Agreement::looseness`]: boxes centred on the first sample points; each box's field
/// range is sampled at its 27 grid points and 37 random ones (a lower bound of the true
/// range, so the ratio is an upper bound of the looseness, tight to the sampling).
fn looseness(
    shape: &JitShape,
    points: &[DVec3],
    s: f64,
    exact: &dyn Fn(DVec3) -> f64,
    rng: &mut Rng,
) -> Result<[f64; 2]> {
    let tape = shape.ez_interval_tape();
    let mut eval = JitShape::new_interval_eval();
    let h = 0.5 * BOX_WIDTHS / s;
    let mut ratios = vec![];
    for &c in points.iter().take(BOXES) {
        let iv = |v: f64| Interval::new((v - h) as f32, (v + h) as f32);
        let (bound, _) = eval
            .eval(&tape, iv(c.x), iv(c.y), iv(c.z))
            .map_err(|e| anyhow::anyhow!("fidget interval evaluation: {e}"))?;
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        let mut sample = |q: DVec3| {
            let f = exact(q);
            lo = lo.min(f);
            hi = hi.max(f);
        };
        for i in 0..27 {
            let g = DVec3::new((i % 3) as f64, (i / 3 % 3) as f64, (i / 9) as f64) - 1.0;
            sample(c + g * h);
        }
        for _ in 0..37 {
            let g = DVec3::new(
                rng.range(-1.0, 1.0),
                rng.range(-1.0, 1.0),
                rng.range(-1.0, 1.0),
            );
            sample(c + g * h);
        }
        let width = (bound.upper() - bound.lower()) as f64;
        if hi > lo {
            // An infinite or NaN bound counts as infinitely loose.
            ratios.push(if width.is_finite() {
                width / (hi - lo)
            } else {
                f64::INFINITY
            });
        }
    }
    ratios.sort_by(f64::total_cmp);
    let at = |q: f64| {
        ratios
            .get(((ratios.len() as f64 - 1.0) * q).round() as usize)
            .copied()
            .unwrap_or(f64::NAN)
    };
    Ok([at(0.5), at(0.9)])
}

/// Up to `per_kind` primitives of each kind, evenly spread over the scene's list.
pub fn chosen(prims: &[Primitive], per_kind: usize) -> Vec<usize> {
    let mut out = vec![];
    for kind in convpipe::field::Kind::ALL {
        let of: Vec<usize> = (0..prims.len())
            .filter(|&i| prims[i].kind() == kind)
            .collect();
        let take = of.len().min(per_kind);
        out.extend((0..take).map(|j| of[j * of.len() / take]));
    }
    out.sort_unstable();
    out
}
