//! The field: the Cauchy kernel convolved with each primitive kind (docs/algorithm.md §1).
//!
//! Each kind's closed form lives in its own file, written once, generic over
//! [`Real`]: `f64` for the golden model, fixed point for the hardware model, and dual
//! numbers of either for exact gradients and `df/dt` along a ray.

pub mod arc;
pub mod plane;
pub mod point;
pub mod segment;
mod series;
pub mod table;
pub mod triangle;
pub mod weight;

use crate::arith::{Dual, Lits, Real, V3};
use glam::DVec3;

/// The primitive kinds of the scene format.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Kind {
    /// A point `center`: `F = 1 / (1 + s² |p − c|²)²` (docs/algorithm.md §1.2).
    Point,
    /// A line segment `a → b`, length measure (docs/algorithm.md §1.2).
    Segment,
    /// A circular arc of angle `θ ∈ (0, 2π]`, arc-length measure (docs/algorithm.md §1.2).
    Arc,
    /// A triangle, area measure, split at the altitude onto its longest edge
    /// (docs/algorithm.md §1.2).
    Triangle,
    /// An infinite plane: `F = π / (s² (1 + s² δ²))` at distance `δ` (docs/algorithm.md §1.2).
    Plane,
}

impl Kind {
    /// All kinds, in the order reports list them.
    pub const ALL: [Kind; 5] = [
        Kind::Point,
        Kind::Segment,
        Kind::Arc,
        Kind::Triangle,
        Kind::Plane,
    ];

    /// The name used in scene files and reports.
    pub fn name(self) -> &'static str {
        match self {
            Kind::Point => "point",
            Kind::Segment => "segment",
            Kind::Arc => "arc",
            Kind::Triangle => "triangle",
            Kind::Plane => "plane",
        }
    }
}

/// A primitive's skeleton, world space, already reduced: a zero-length segment is a
/// point, a zero-angle (or zero-radius) arc a point, a collinear triangle its longest edge.
#[derive(Clone, Debug, PartialEq)]
pub enum Skeleton {
    /// A point; also what a degenerate segment, arc or triangle reduces to.
    Point {
        /// The point, world space.
        center: DVec3,
    },
    /// A segment of nonzero length; a collinear triangle reduces to its longest edge.
    Segment {
        /// The first end, world space.
        a: DVec3,
        /// The second end, world space; `b ≠ a`.
        b: DVec3,
    },
    /// `center + cos φ · start + sin φ · (normal × start)`, `φ ∈ [0, angle]`.
    Arc {
        /// Centre of the arc's circle, world space.
        center: DVec3,
        /// Unit normal.
        normal: DVec3,
        /// From the centre to the first end; its length is the arc's radius.
        start: DVec3,
        /// Radians, in `(0, 2π]`.
        angle: f64,
    },
    /// A triangle whose longest edge and altitude are not negligible.
    Triangle {
        /// The three vertices, world space, as given.
        vertices: [DVec3; 3],
    },
    /// An infinite plane.
    Plane {
        /// Any point on the plane, world space.
        point: DVec3,
        /// Unit normal.
        normal: DVec3,
    },
}

impl Skeleton {
    /// The kind this skeleton evaluates as.
    pub fn kind(&self) -> Kind {
        match self {
            Skeleton::Point { .. } => Kind::Point,
            Skeleton::Segment { .. } => Kind::Segment,
            Skeleton::Arc { .. } => Kind::Arc,
            Skeleton::Triangle { .. } => Kind::Triangle,
            Skeleton::Plane { .. } => Kind::Plane,
        }
    }
}

/// Own radius `R`, roundness `B` and colour: the paper's extended material.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Material {
    /// `R > 0`: distance from skeleton to the surface of the primitive alone.
    pub radius: f64,
    /// `B > 0`: softness of the blend relative to `R`.
    pub roundness: f64,
    /// Linear RGB in `[0, 1]`.
    pub color: [f64; 3],
}

/// Why a primitive cannot be made sense of. The scene loader adds the file and field path.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum PrimitiveError {
    /// One field of the primitive is invalid: which one, and why.
    #[error("{field}: {message}")]
    Invalid {
        /// The offending field, relative to the primitive (`radius`, `normal`, …).
        field: &'static str,
        /// What is wrong, in words a user acts on.
        message: String,
    },
}

/// A primitive ready to evaluate: reduced skeleton, material, kernel width `s` and weight `w`
/// (§1.1), and the constants its closed form needs, precomputed once.
#[derive(Clone, Debug)]
pub struct Primitive {
    /// The kind written in the scene file (reports name it; `skeleton.kind()` may differ).
    pub declared: Kind,
    /// The reduced skeleton.
    pub skeleton: Skeleton,
    /// R, B and colour.
    pub material: Material,
    /// Kernel width `s = 1 / (B R)`.
    pub s: f64,
    /// Weight `w` with `w · F(q) = T` at the reference point.
    pub w: f64,
    /// Precomputed frame of the closed form.
    eval: Eval,
    /// `s` and the closed form's constants that depend on `w`.
    weighted: Scale,
}

/// `c` and the constants of `c · F` that depend on `s` and `c` (`[s, …]`, per kind: see
/// each kind's `scale`), converted once per datapath ([`Lits`]). Every constant the
/// closed form and the root solver's clamp read is a single converted value here or in the
/// kind's frame, so the root solver's memory image holds each as one word ([`table`]).
#[derive(Clone, Debug)]
pub(crate) struct Scale {
    pub c: f64,
    pub k: Lits<3>,
    /// `2 s`: the root solver's clamp of `df/dt` to `2 s f`.
    pub clamp: Lits<1>,
    /// An arc's weight is folded into its constants (`Arc::folds`, decided once here).
    pub folded: bool,
    /// A triangle's far-field rule weights times `c`, one per rule point.
    pub rule: Vec<Lits<1>>,
}

/// Per-kind constants of the closed form, in the frame it is evaluated in.
// Not boxed: a boxed triangle or arc cost 1 % more instructions in the hw model (fig8,
// the evaluation inlined differently), and a scene of 1000 points holds 1.2 MB this way.
#[allow(clippy::large_enum_variant)]
#[derive(Clone, Debug)]
pub(crate) enum Eval {
    Point(point::Point),
    Segment(segment::Segment),
    Arc(arc::Arc),
    Triangle(triangle::Triangle),
    Plane(plane::Plane),
}

impl Eval {
    /// `c` and the constants of `c · F` for kernel width `s`.
    fn scale(&self, s: f64, c: f64) -> Scale {
        let [k1, k2] = match self {
            Eval::Point(_) => point::Point::scale(c),
            Eval::Segment(_) => [c, 0.0],
            Eval::Arc(e) => e.scale(s, c),
            Eval::Triangle(_) => triangle::Triangle::scale(s, c),
            Eval::Plane(_) => plane::Plane::scale(s, c),
        };
        Scale {
            c,
            k: Lits::new([s, k1, k2]),
            clamp: Lits::new([2.0 * s]),
            folded: matches!(self, Eval::Arc(e) if e.folds(s, c)),
            rule: match self {
                Eval::Triangle(e) => e.rule_weights(c),
                _ => Vec::new(),
            },
        }
    }
}

impl Primitive {
    /// Validate, reduce degenerate skeletons, and set `s` and `w` for threshold `T`.
    pub fn new(
        declared: Kind,
        skeleton: Skeleton,
        material: Material,
        threshold: f64,
    ) -> Result<Self, PrimitiveError> {
        weight::build(declared, skeleton, material, threshold)
    }

    /// Assemble from parts (used by [`weight::build`]).
    pub(crate) fn from_parts(
        declared: Kind,
        skeleton: Skeleton,
        material: Material,
        s: f64,
        w: f64,
        eval: Eval,
    ) -> Self {
        let weighted = eval.scale(s, w);
        Self {
            declared,
            skeleton,
            material,
            s,
            w,
            eval,
            weighted,
        }
    }

    /// The kind the closed form evaluates as.
    pub fn kind(&self) -> Kind {
        self.skeleton.kind()
    }

    /// `2 s` as the root solver converts it: the clamp `|df/dt| <= 2 s f`.
    pub fn clamp_slope(&self) -> &Lits<1> {
        &self.weighted.clamp
    }

    /// Unit-density integral `F(p; s)` of the kernel over the skeleton.
    #[inline]
    pub fn unit_field<R: Real>(&self, p: V3<R>) -> R {
        self.scaled_field(p, 1.0)
    }

    /// The primitive's field `f_i = w · F`. Point, arc, plane and triangle fold `w` into their
    /// closed forms' constants (see `point::Point::field`): their unit fields and
    /// derivatives underflow a fixed-point field datapath on stiff primitives.
    #[inline]
    pub fn field<R: Real>(&self, p: V3<R>) -> R {
        self.scaled_field(p, self.w)
    }

    /// `c · F`, with `c` folded into the closed form where the kind allows.
    #[inline]
    fn scaled_field<R: Real>(&self, p: V3<R>, c: f64) -> R {
        let other;
        let k = if c == self.w {
            &self.weighted
        } else {
            other = self.eval.scale(self.s, c);
            &other
        };
        let s = p.x.lit_of(&k.k, 0);
        match &self.eval {
            Eval::Point(e) => e.field(p, s, k),
            Eval::Segment(e) => {
                let f = e.field(p, s);
                if c == 1.0 { f } else { s.lit_of(&k.k, 1) * f }
            }
            Eval::Arc(e) => e.field(p, s, k),
            Eval::Triangle(e) => e.field(p, s, k),
            Eval::Plane(e) => e.field(p, s, k),
        }
    }

    /// `f_i` and its exact gradient at a float point.
    pub fn field_grad(&self, p: DVec3) -> (f64, DVec3) {
        let q = V3::new(
            Dual::<f64, 3>::var(p.x, 0),
            Dual::<f64, 3>::var(p.y, 1),
            Dual::<f64, 3>::var(p.z, 2),
        );
        let f = self.field(q);
        (f.v, DVec3::from_array(f.d))
    }

    /// `f_i` and `df_i/dt` at `o + t d` (float).
    pub fn field_dt(&self, o: DVec3, d: DVec3, t: f64) -> (f64, f64) {
        let t = Dual::<f64, 1>::var(t, 0);
        let q = V3::new(
            t * t.lit(d.x) + t.lit(o.x),
            t * t.lit(d.y) + t.lit(o.y),
            t * t.lit(d.z) + t.lit(o.z),
        );
        let f = self.field(q);
        (f.v, f.d[0])
    }

    /// The reference point `q` of §1.1 — at distance `R` from the reduced skeleton, where
    /// `f_i(q) = T` by construction — and the unit direction from the skeleton towards it
    /// (point: +z; segment: a perpendicular at the midpoint; arc: radially outward at the
    /// arc's midpoint; triangle: the normal at the centroid; plane: the normal). Tests and
    /// shells use it to find where the primitive's own surface lies.
    pub fn reference_point(&self) -> (DVec3, DVec3) {
        weight::reference(&self.skeleton, self.material.radius)
    }

    /// `f_i` on the skeleton, at the reference point's foot (the centre, midpoint,
    /// centroid): the primitive's peak field to a small factor, which the scene loader
    /// holds to the range the pipeline computes in.
    pub fn skeleton_field(&self) -> f64 {
        let (base, _) = weight::reference(&self.skeleton, 0.0);
        self.field(V3::from(base))
    }

    /// The reduced skeleton's measure — length of a segment or arc (`L` of the arc bound in
    /// §2), area of a triangle; 0 for a point, ∞ for a plane.
    pub fn measure(&self) -> f64 {
        weight::measure(&self.skeleton)
    }

    /// The reduced skeleton's diameter (largest distance between two of its points): the
    /// scale against which "far" is measured; 0 for a point, ∞ for a plane.
    pub fn extent(&self) -> f64 {
        weight::extent(&self.skeleton)
    }

    /// Distance `d` from the skeleton beyond which `f_i < eps` (docs/algorithm.md §2: sphere,
    /// capsule, offset triangle, tube, slab). `None` when `f_i < eps` everywhere.
    pub fn support_distance(&self, eps: f64) -> Option<f64> {
        weight::support_distance(self, eps)
    }
}
