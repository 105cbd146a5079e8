//! A primitive as the root solver's memory holds it: every constant its closed form and
//! the solver's clamp read, by name, in a fixed order per kind — each one value converted
//! once into the field datapath (`Lits`), so the memory image has one word per name — and
//! the primitive rebuilt from those values alone ([`Primitive::from_constants`]), which
//! is how a replay proves the memory image sufficient (docs/units.md, "Field evaluator").
//!
//! One visitor walks the constants both ways: export reads each value, import writes it,
//! so the two lists cannot drift apart.

use super::{Eval, Kind, Material, Primitive, Skeleton};
use crate::arith::Lits;
use glam::DVec3;

/// Sees each constant by name; may change it.
pub type Visitor<'a> = dyn FnMut(&str, &mut f64) + 'a;

/// The constants of `l`, named `names`.
pub(crate) fn lits<const N: usize>(v: &mut Visitor<'_>, names: [&str; N], l: &mut Lits<N>) {
    let mut xs = l.values();
    for (n, x) in names.iter().zip(xs.iter_mut()) {
        v(n, x);
    }
    if xs
        .iter()
        .zip(l.values())
        .any(|(a, b)| a.to_bits() != b.to_bits())
    {
        *l = Lits::new(xs);
    }
}

/// A vector's constants, named `name.x`, `name.y`, `name.z`.
pub(crate) fn vec3(v: &mut Visitor<'_>, name: &str, l: &mut Lits<3>) {
    let n = [0, 1, 2].map(|i| format!("{name}.{}", ["x", "y", "z"][i]));
    lits(v, [n[0].as_str(), n[1].as_str(), n[2].as_str()], l);
}

/// A flag as a constant 0 or 1 (a value of at least 0.5 sets it).
pub(crate) fn flag(v: &mut Visitor<'_>, name: &str, b: &mut bool) {
    let mut x = f64::from(u8::from(*b));
    v(name, &mut x);
    *b = x >= 0.5;
}

/// The names of a kind's weighted constants `k1`, `k2` (`Eval::scale`); `None` where the
/// kind reads no `k2`.
fn scale_names(kind: Kind) -> (&'static str, Option<&'static str>) {
    match kind {
        Kind::Point => ("w_rsqrt", None),
        Kind::Segment => ("w", None),
        Kind::Arc => ("k_circle", Some("k_r")),
        Kind::Triangle => ("w_2s4", None),
        Kind::Plane => ("w_pi_s2", None),
    }
}

impl Primitive {
    /// Walks every constant of the closed form and of the solver's clamp, in the table's
    /// order: `s`, the weight `c`, the weighted constants, `2 s`, (an arc's `folded`), then
    /// the kind's frame ([`Primitive::constants`] names them).
    fn visit(&mut self, v: &mut Visitor<'_>) {
        let kind = self.kind();
        let (k1, k2) = scale_names(kind);
        let sc = &mut self.weighted;
        let mut ks = sc.k.values();
        v("s", &mut ks[0]);
        v("c", &mut sc.c);
        v(k1, &mut ks[1]);
        if let Some(k2) = k2 {
            v(k2, &mut ks[2]);
        }
        if ks
            .iter()
            .zip(sc.k.values())
            .any(|(a, b)| a.to_bits() != b.to_bits())
        {
            sc.k = Lits::new(ks);
        }
        lits(v, ["two_s"], &mut sc.clamp);
        if kind == Kind::Arc {
            flag(v, "folded", &mut sc.folded);
        }
        (self.s, self.w) = (sc.k.get(0), sc.c);
        match &mut self.eval {
            Eval::Point(e) => e.visit(v),
            Eval::Segment(e) => e.visit(v),
            Eval::Arc(e) => e.visit(v),
            Eval::Triangle(e) => e.visit(v),
            Eval::Plane(e) => e.visit(v),
        }
    }

    /// Every constant the closed form and the root solver's clamp read, by name, in the
    /// table's order (a triangle's far-field rule apart: [`Primitive::rule_constants`]).
    /// Flags are 0 or 1.
    pub fn constants(&self) -> Vec<(String, f64)> {
        let mut out = Vec::new();
        self.clone()
            .visit(&mut |n: &str, x: &mut f64| out.push((n.to_string(), *x)));
        out
    }

    /// The names of [`Primitive::constants`] for a kind (the same for every primitive of
    /// it).
    pub fn constant_names(kind: Kind) -> Vec<String> {
        template(kind)
            .constants()
            .into_iter()
            .map(|(n, _)| n)
            .collect()
    }

    /// A triangle's far-field rule, point by point: `x`, `y`, `z` and the weight times
    /// `c` (`cw`); empty for the other kinds.
    pub fn rule_constants(&self) -> Vec<[f64; 4]> {
        let Eval::Triangle(t) = &self.eval else {
            return Vec::new();
        };
        let mut t = t.clone();
        (0..t.rule_len())
            .map(|k| {
                let mut p = [0.0; 4];
                let mut i = 0;
                t.visit_rule(k, &mut |_: &str, x: &mut f64| {
                    p[i] = *x;
                    i += 1;
                });
                p[3] = self.weighted.rule[k].get(0);
                p
            })
            .collect()
    }

    /// The primitive of `kind` whose constants are `values` (in [`Primitive::constants`]'
    /// order) and, for a triangle, whose far-field rule is `rule`: the field and the clamp
    /// it evaluates read nothing else. `None` when a length does not match. Its skeleton
    /// and material are placeholders of the kind (nothing the root solver reads).
    pub fn from_constants(kind: Kind, values: &[f64], rule: &[[f64; 4]]) -> Option<Primitive> {
        let mut p = template(kind);
        if values.len() != p.constants().len() {
            return None;
        }
        let mut it = values.iter();
        p.visit(&mut |_: &str, x: &mut f64| {
            if let Some(&v) = it.next() {
                *x = v;
            }
        });
        if let Eval::Triangle(t) = &mut p.eval {
            if rule.len() != t.rule_len() {
                return None;
            }
            for (k, r) in rule.iter().enumerate() {
                let mut i = 0;
                t.visit_rule(k, &mut |_: &str, x: &mut f64| {
                    *x = r[i];
                    i += 1;
                });
            }
            p.weighted.rule = rule.iter().map(|r| Lits::new([r[3]])).collect();
        } else if !rule.is_empty() {
            return None;
        }
        Some(p)
    }
}

/// A primitive of `kind` on a fixed skeleton: what [`Primitive::from_constants`] fills.
fn template(kind: Kind) -> Primitive {
    let skeleton = match kind {
        Kind::Point => Skeleton::Point {
            center: DVec3::ZERO,
        },
        Kind::Segment => Skeleton::Segment {
            a: DVec3::ZERO,
            b: DVec3::X,
        },
        Kind::Arc => Skeleton::Arc {
            center: DVec3::ZERO,
            normal: DVec3::Z,
            start: DVec3::X,
            angle: 1.0,
        },
        Kind::Triangle => Skeleton::Triangle {
            vertices: [DVec3::ZERO, DVec3::X, DVec3::Y],
        },
        Kind::Plane => Skeleton::Plane {
            point: DVec3::ZERO,
            normal: DVec3::Z,
        },
    };
    let m = Material {
        radius: 1.0,
        roundness: 1.0,
        color: [0.5; 3],
    };
    Primitive::new(kind, skeleton, m, 0.5).expect("the template skeletons are valid")
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::arith::V3;

    /// Each kind rebuilt from its constants alone gives its field (and `df/dt`) bit for
    /// bit, in `f64` and in fixed point; a wrong constant changes it.
    #[test]
    fn a_primitive_rebuilt_from_its_constants_evaluates_the_same() {
        use crate::arith::datapath::Datapath;
        use crate::arith::fixed::{Format, Fx};
        let m = Material {
            radius: 0.3,
            roundness: 0.7,
            color: [0.5; 3],
        };
        let sks = [
            Skeleton::Point {
                center: DVec3::new(0.1, 0.2, 0.3),
            },
            Skeleton::Segment {
                a: DVec3::new(-0.4, 0.1, 0.0),
                b: DVec3::new(0.5, 0.2, 0.3),
            },
            Skeleton::Arc {
                center: DVec3::new(0.0, 0.1, 0.2),
                normal: DVec3::Y,
                start: DVec3::X * 0.6,
                angle: 4.0,
            },
            Skeleton::Triangle {
                vertices: [
                    DVec3::new(-0.5, -0.4, 0.1),
                    DVec3::new(0.6, -0.3, 0.0),
                    DVec3::new(0.1, 0.7, 0.2),
                ],
            },
            Skeleton::Plane {
                point: DVec3::new(0.0, -1.0, 0.0),
                normal: DVec3::new(0.1, 1.0, 0.0).normalize(),
            },
        ];
        let dp = Datapath::with_format("table_test_field", Format::signed(64, 32)).unwrap();
        for sk in sks {
            let kind = sk.kind();
            let p = Primitive::new(kind, sk, m, 0.5).unwrap();
            let names: Vec<String> = p.constants().into_iter().map(|(n, _)| n).collect();
            assert_eq!(names, Primitive::constant_names(kind), "{kind:?}");
            let values: Vec<f64> = p.constants().into_iter().map(|(_, v)| v).collect();
            let q = Primitive::from_constants(kind, &values, &p.rule_constants()).unwrap();
            for k in 0..40 {
                let x = DVec3::new(k as f64 * 0.13 - 2.0, (k % 7) as f64 * 0.2 - 0.6, 0.35);
                assert_eq!(
                    p.field(V3::from(x)),
                    q.field(V3::from(x)),
                    "{kind:?} at {x}"
                );
                let fx = V3::lit(dp.zero(), x);
                let (a, b): (Fx, Fx) = (p.field(fx), q.field(fx));
                assert_eq!(a.raw(), b.raw(), "{kind:?} at {x}");
            }
            // The frame's first coordinate is read, as is `s`.
            for name in [".x", "s"] {
                let i = names.iter().position(|n| n.ends_with(name)).unwrap();
                let mut wrong = values.clone();
                wrong[i] += 0.25;
                let r = Primitive::from_constants(kind, &wrong, &p.rule_constants()).unwrap();
                let x = V3::from(DVec3::new(0.2, 0.1, 0.5));
                assert_ne!(p.field(x), r.field(x), "{kind:?}: {} is not read", names[i]);
            }
            assert!(Primitive::from_constants(kind, &values[1..], &[]).is_none());
        }
    }
}
