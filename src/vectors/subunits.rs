//! The root solver's sub-units as the vectors define them, and what the root solver's
//! response adds to the model's: the field gradient at the hit.
//!
//! - **Field evaluator** (`root_solver.field.<kind>`): one primitive's closed form at a
//!   point on one derivative seeded by a direction — `(x, d) ↦ (f(x), ∇f(x)·d)` on dual
//!   numbers (`src/arith/dual.rs`), exactly as the root solver evaluates along its ray
//!   (point `origin + dir · t`, seed `dir`: [`ray_point`]) and as the gradient at a hit is
//!   formed (seeds the three unit vectors).
//! - **Gradient at the hit** ([`hit_gradient`]): the sum, over the spans that hold the hit
//!   `t` (`ta ≤ t ≤ tb`, in span order), of their primitives' field gradient at the hit
//!   point in the field format. The model shades from the float gradient of the same
//!   primitives at the float hit point (`Traversal::pixel`); this is the fixed-point
//!   gradient an RTL shader input gets, bit for bit.
//! - **Polynomial stages**: [`bernstein`], [`split`] and [`isolate`] of the root solver,
//!   on a span's own piece `[ta, tb]` with the field and `df/dt` at its ends.

use crate::arith::{Dual, Real, V3};
use crate::field::Primitive;
use crate::units::root_solver::{RayR, Span};
pub use crate::units::root_solver::{bernstein, isolate, ray_point, split};

/// One field evaluation: the point, the seed direction, and the value and derivative.
#[derive(Clone, Copy, Debug)]
pub struct FieldEval<R> {
    /// The point, in the field format.
    pub x: [R; 3],
    /// The direction the derivative is taken along.
    pub d: [R; 3],
    /// `f(x)`.
    pub f: R,
    /// `∇f(x) · d`.
    pub df: R,
}

/// `p`'s field at `q` (a point with one derivative per coordinate).
pub fn eval<R: Real>(p: &Primitive, q: V3<Dual<R, 1>>) -> FieldEval<R> {
    let f = p.field(q);
    FieldEval {
        x: [q.x.v, q.y.v, q.z.v],
        d: [q.x.d[0], q.y.d[0], q.z.d[0]],
        f: f.v,
        df: f.d[0],
    }
}

/// `p`'s field and `df/dt` at `t` along `ray`, as the root solver forms them.
pub fn along<R: Real>(p: &Primitive, ray: &RayR<R>, t: R) -> FieldEval<R> {
    eval(p, ray_point(ray, t))
}

/// The field gradient at the hit `t` (see the module doc); `each` sees every evaluation
/// (span index, axis, the evaluation).
pub fn hit_gradient<R: Real>(
    prims: &[Primitive],
    ray: &RayR<R>,
    spans: &[Span<R>],
    t: R,
    mut each: impl FnMut(usize, usize, &FieldEval<R>),
) -> [R; 3] {
    let q = ray_point(ray, t);
    let x = [q.x.v, q.y.v, q.z.v];
    let zero = t.zero_like();
    let mut g = [zero; 3];
    for (k, s) in spans.iter().enumerate() {
        if !(s.ta <= t && t <= s.tb) {
            continue;
        }
        let p = &prims[s.prim as usize];
        for (axis, gk) in g.iter_mut().enumerate() {
            let c = |i: usize| {
                if i == axis {
                    Dual::var(x[i], 0)
                } else {
                    Dual::constant(x[i])
                }
            };
            let e = eval(p, V3::new(c(0), c(1), c(2)));
            *gk += e.df;
            each(k, axis, &e);
        }
    }
    g
}
