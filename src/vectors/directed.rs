//! Directed transactions (`--directed`): stimuli made up to hit the corner cases a frame
//! rarely reaches — words at their format's ends (saturation, wrap), odd words whose
//! shifts and products land below, above and exactly on half an LSB (each rounding
//! direction and ties), culls and survivals, dropped perturbations, empty searches, rays
//! pushed to the field format's extremes — each run through the same unit code on the
//! tapped arithmetic and recorded by the same recorder as the frame's, after the frame's
//! transactions. Every directed transaction is the model's own answer to its stimulus; a
//! case the model cannot produce under the configuration (a wrap in a saturating format)
//! stays at zero and is marked impossible in the manifest.

use super::record::{Recorder, Shared};
use super::sink::Out;
use super::subunits;
use super::tap::{self, FunitOp, Tap};
use super::target::Target;
use crate::Error;
use crate::arith::fixed::{Datapath, Fx};
use crate::arith::{Real, V3};
use crate::pipeline::{Datapaths, EnvelopeTest, FunctionUnit, Options, UnitId};
use crate::traversal::{BoxShell, ChildAt, Probe, SearchKind, Searched, Setup, shell_depth};
use crate::units::binary_depth::{DepthStack, DepthWork};
use crate::units::field_bound::Bound;
use crate::units::perturbation_max::{self, Tree};
use crate::units::root_solver::{RayR, RootSolver, RootWork, Scratch, Span};
use crate::units::{Coefs, coefficient_transformer as ct, envelope_tester as et};
use std::sync::Arc;

/// Words of `dp` that reach its corners: its ends, 0, ±1, ±2, ±3 LSBs and a few odd
/// words (whose halvings and quarterings land on, below and above half an LSB).
fn corner_words(dp: Datapath) -> Vec<Tap> {
    let f = dp.format();
    let raws: Vec<i128> = {
        let (lo, hi) = (f.min_raw(), f.max_raw());
        let mut v = vec![hi, lo, 0, 1, 2, 3, 5, 7, hi - 1, hi / 2 + 1, hi / 3];
        if f.signed {
            v.extend([-1, -2, -3, -5, lo + 1, lo / 2 - 1]);
        }
        v
    };
    raws.into_iter()
        .map(|r| Tap(Fx::from_bits(r as u64, dp)))
        .collect()
}

/// Coefficient sets of `dp` for the coefficient transformer and the envelope tester:
/// every coefficient at one corner word, alternating ends, and one set per corner word
/// in `a44` alone.
fn coef_sets(dp: Datapath) -> Vec<Coefs<Tap>> {
    let w = corner_words(dp);
    let mut v: Vec<Coefs<Tap>> = w.iter().map(|&x| [x; 10]).collect();
    let (hi, lo) = (w[0], w[1]);
    v.push(std::array::from_fn(|k| if k % 2 == 0 { hi } else { lo }));
    v.push(std::array::from_fn(|k| if k % 2 == 0 { lo } else { hi }));
    let zero = Tap(dp.zero());
    for &x in &w {
        let mut c = [zero; 10];
        c[9] = x;
        v.push(c);
    }
    v
}

/// Adds the directed transactions of every target of `sh` to `outs` (after the frame's).
pub fn add(
    sh: &Arc<Shared<'_>>,
    outs: &mut [Out],
    setup: &Setup,
    opts: &Options,
    dp: &Datapaths<Tap>,
) -> Result<(), Error> {
    let mut rec = Recorder::directed(Arc::clone(sh));
    tap::reset();
    let [x0, y0, ..] = sh.region;
    let at = ChildAt {
        level: 0,
        tx: 0,
        ty: 0,
        i: -1,
        j: 1,
        rect: sh.region,
    };
    let test = opts.envelope;
    let (coef, pert, field) = (
        dp.coef.0.datapath(),
        dp.pert.0.datapath(),
        dp.field.0.datapath(),
    );
    let sets = coef_sets(coef);
    let has = |t: Target| sh.index(t).is_some();
    if has(Target::Unit(UnitId::CoefficientTransformer)) {
        for c in &sets {
            for (i, j) in crate::pipeline::CHILDREN {
                tap::reset();
                let out = ct::quad_child(c, i, j);
                rec.coefficient_transformer(&ChildAt { i, j, ..at }, c, &out);
            }
        }
    }
    if has(Target::Unit(UnitId::EnvelopeTester)) {
        for c in &sets {
            for r in corner_words(pert) {
                tap::reset();
                let upper = et::upper_bound(c, test);
                let outside = et::outside(upper, r);
                rec.envelope_tester(&at, test, c, r, upper, outside);
            }
        }
    }
    if has(Target::Unit(UnitId::PerturbationMax)) && sh.shape.nodes >= 2 {
        for tree in trees(sh.shape.nodes) {
            let n = tree.len();
            for (k, c) in sets.iter().enumerate() {
                // Node k's set on every node, the next set on the base: negative, positive
                // and extreme bounds, each under a full and a thinned mask.
                let mut nodes = vec![*c; n];
                nodes[0] = sets[(k + 1) % sets.len()];
                if n > 2 {
                    nodes[n - 1] = sets[(k + 3) % sets.len()];
                }
                for mask in [tree.full_mask(), tree.full_mask() & !2] {
                    tap::reset();
                    let (r, m) = perturbation_max::bound(&nodes, &tree, mask, test, dp.pert);
                    rec.perturbation_max(&at, test, &nodes, &tree, mask, r, m);
                }
            }
        }
    }
    if has(Target::Unit(UnitId::BinaryDepth)) {
        let mut scratch = DepthStack::new();
        let single = Tree { parent: vec![0] };
        let mut shapes = vec![single];
        if sh.shape.nodes >= 2 {
            shapes.push(Tree { parent: vec![0, 0] });
        }
        let lv = sh.depth_levels;
        let top = (1u64 << lv) - 1;
        for tree in shapes {
            let shell = BoxShell {
                shell: 0,
                tree: tree.clone(),
                coefs: Vec::new(),
                primitives: Vec::new(),
                extent: None,
            };
            for c in &sets {
                let nodes = vec![*c; tree.len()];
                let kinds: &[(SearchKind, Option<(u64, u64)>)] = if sh.shape.coherent {
                    &[
                        (SearchKind::Pixel, None),
                        (SearchKind::Within, Some((top / 3, top / 3 + 5))),
                        (SearchKind::Within, Some((top / 2, top / 2))),
                    ]
                } else {
                    &[(SearchKind::Pixel, None)]
                };
                for &(kind, within) in kinds {
                    tap::reset();
                    let mut work = DepthWork::default();
                    let mask = tree.full_mask();
                    let (leaves, result) = shell_depth(
                        &nodes,
                        &shell,
                        mask,
                        opts,
                        within,
                        dp.pert,
                        &mut scratch,
                        &mut work,
                    );
                    let s = Searched {
                        coefs: &nodes,
                        mask,
                        leaves,
                        result,
                        work,
                    };
                    rec.pixel_reached(x0, y0);
                    rec.binary_depth((x0, y0), kind, &shell, &s);
                }
            }
        }
    }
    if sh.targets.iter().any(|t| matches!(t, Target::Function(_))) {
        tap::log_funits(false);
        let w = corner_words(field);
        for &x in &w {
            rec.funit(FunitOp::Recip(x.0));
            rec.funit(FunitOp::Sqrt(x.0));
        }
        for &y in &w {
            for &x in w.iter().step_by(2) {
                rec.funit(FunitOp::Atan2(y.0, x.0));
            }
        }
    }
    let zero = dp.field;
    let w = corner_words(field);
    let kinds: Vec<_> = sh
        .targets
        .iter()
        .filter_map(|t| match t {
            Target::Field(k) => Some(*k),
            _ => None,
        })
        .collect();
    for k in kinds {
        let Some(prim) = sh.prims.iter().position(|p| p.kind() == k) else {
            continue;
        };
        let p = &sh.prims[prim];
        let (q, n) = p.reference_point();
        let mut points: Vec<[Tap; 3]> = vec![
            [q.x, q.y, q.z].map(|x| zero.lit(x)),
            [0.0; 3].map(|x| zero.lit(x)),
        ];
        for &x in w.iter().take(4) {
            points.push([x; 3]);
        }
        for x in points {
            for d in [n, glam::DVec3::X] {
                let d = [d.x, d.y, d.z].map(|v| zero.lit(v));
                tap::reset();
                let c = |i: usize| crate::arith::Dual { v: x[i], d: [d[i]] };
                let e = subunits::eval(p, V3::new(c(0), c(1), c(2)));
                rec.field_eval(prim as u32, &e);
            }
        }
    }
    if sh.targets.iter().any(|t| matches!(t, Target::Stage(_))) {
        let one = zero.lit(1.0);
        let tt = zero.lit(sh.threshold);
        let ends = [
            (zero.zero_like(), one),
            (zero.zero_like(), w[0]),
            (w[1], w[0]),
        ];
        for &(a, b) in &ends {
            for &x in &w {
                tap::reset();
                rec.stages(a, b, (x, x), (-x, x), tt);
            }
        }
        let lsb = w[3];
        let patterns = [
            [-lsb, lsb, -lsb, lsb],
            [-w[5], -w[4], -w[4], -w[3]],
            [w[0]; 4],
            [w[1]; 4],
            [-w[0], w[0], w[0], w[0]],
            [-lsb, -lsb, -lsb, zero.zero_like()],
        ];
        for c in patterns {
            for &(a, b) in &ends {
                tap::reset();
                rec.split(c);
                rec.isolate(c, a, b);
            }
        }
    }
    if has(Target::Unit(UnitId::RootSolver)) || sh.targets.iter().any(|t| t.in_root_solver()) {
        directed_rays(&mut rec, sh, dp, opts, setup)?;
    }
    let records = rec.take_records()?;
    if let Some(e) = rec.error.take() {
        return Err(e);
    }
    for (out, lines) in outs.iter_mut().zip(records) {
        for l in lines {
            out.directed(l.trim_end())?;
        }
    }
    Ok(())
}

/// Trees of 2, 3 and `nodes` nodes (flat and nested), at most `nodes`.
fn trees(nodes: usize) -> Vec<Tree> {
    let mut v = vec![Tree { parent: vec![0, 0] }];
    if nodes >= 3 {
        v.push(Tree {
            parent: vec![0, 0, 1],
        });
        v.push(Tree {
            parent: vec![0, 0, 0],
        });
    }
    if nodes > 3 {
        v.push(Tree {
            parent: (0..nodes as u8).map(|k| k.saturating_sub(1)).collect(),
        });
    }
    v
}

/// Rays pushed to the field format's extremes, with spans of the scene's first
/// primitives over the whole format, and a ray through each primitive kind's reference
/// point: the solver's, its function units', field evaluators' and stages' records.
fn directed_rays(
    rec: &mut Recorder<'_>,
    sh: &Arc<Shared<'_>>,
    dp: &Datapaths<Tap>,
    opts: &Options,
    setup: &Setup,
) -> Result<(), Error> {
    let _ = setup;
    let prims = sh.prims;
    if prims.is_empty() {
        return Ok(());
    }
    let bounds: Vec<Bound> = prims.iter().map(Bound::new).collect();
    let solver = RootSolver {
        prims,
        bounds: &bounds,
        threshold: sh.threshold,
        opts: &opts.root,
    };
    let z = dp.field;
    let w = corner_words(z.0.datapath());
    let (hi, lo) = (w[0], w[1]);
    let n = prims.len().min(4).min(sh.shape.spans as usize);
    let mut rays: Vec<(RayR<Tap>, Vec<Span<Tap>>)> = Vec::new();
    let unit = |v: glam::DVec3| V3::new(z.lit(v.x), z.lit(v.y), z.lit(v.z));
    let full: Vec<Span<Tap>> = (0..n as u32)
        .map(|prim| Span {
            prim,
            ta: z.zero_like(),
            tb: hi,
        })
        .collect();
    rays.push((
        RayR {
            origin: V3::new(hi, hi, hi),
            dir: unit(glam::DVec3::X),
        },
        full.clone(),
    ));
    rays.push((
        RayR {
            origin: V3::new(lo, z.zero_like(), hi),
            dir: unit(glam::DVec3::new(1.0, 1.0, 1.0).normalize()),
        },
        full,
    ));
    // Through each kind's first primitive, from 4 radii out along its reference
    // direction: a hit (and the gradient there), and one a radius past it: a miss.
    let mut seen = Vec::new();
    for (k, p) in prims.iter().enumerate() {
        if seen.contains(&p.kind()) || n == 0 {
            continue;
        }
        seen.push(p.kind());
        let (q, dir) = p.reference_point();
        let r = p.material.radius;
        for off in [0.0, 3.0 * r] {
            let side = if dir.cross(glam::DVec3::X).length() > 0.1 {
                dir.cross(glam::DVec3::X).normalize()
            } else {
                dir.cross(glam::DVec3::Y).normalize()
            };
            let o = q + dir * 4.0 * r + side * off;
            let ray = RayR {
                origin: unit(o),
                dir: unit(-dir),
            };
            let span = Span {
                prim: k as u32,
                ta: z.lit(0.0),
                tb: z.lit(8.0 * r),
            };
            rays.push((ray, vec![span]));
        }
    }
    let (x0, y0) = (sh.region[0], sh.region[1]);
    for (ray, spans) in rays {
        rec.pixel_reached(x0, y0);
        tap::log_funits(true);
        let mut work = RootWork::default();
        let hit = solver.solve(&ray, &spans, &mut Scratch::new(), &mut work);
        rec.root_solver((x0, y0), &ray, &spans, hit, &work);
    }
    tap::log_funits(false);
    let _ = (EnvelopeTest::Tight, FunctionUnit::Recip);
    Ok(())
}
