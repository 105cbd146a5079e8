//! Property tests of the envelope tests (docs/algorithm.md §3.3): over random quadrics and free
//! forms and random boxes at random levels, neither the paper's test nor the sign-aware
//! one ever culls a box that contains a point inside the shell, and the sign-aware test
//! culls every box the paper's does.

use convpipe::arith::V3;
use convpipe::pipeline::EnvelopeTest;
use convpipe::units::perturbation_max::{self, Tree};
use convpipe::units::{Coefs, coefficient_transformer as ct, envelope_tester as et};
use proptest::prelude::*;

/// A free form tree's value at `p` with `ζ = 1` (the case the bounds must cover).
fn value(coefs: &[Coefs<f64>], tree: &Tree, mask: u64, node: usize, p: V3<f64>) -> f64 {
    let q = convpipe::shell::Quadric::new(coefs[node]);
    let mut v = q.eval(p);
    for k in node + 1..tree.len() {
        if tree.parent[k] as usize == node && mask & (1 << k) != 0 {
            let u = value(coefs, tree, mask, k, p);
            if u > 0.0 {
                v += u * u;
            }
        }
    }
    v
}

/// Cull decision for the box the coefficients describe.
fn culled(coefs: &[Coefs<f64>], tree: &Tree, mask: u64, test: EnvelopeTest) -> (bool, u64) {
    let (r, m) = if tree.len() > 1 {
        perturbation_max::bound(coefs, tree, mask, test, 0.0)
    } else {
        (0.0, mask)
    };
    (et::outside(et::upper_bound(&coefs[0], test), r), m)
}

fn coefs_strategy() -> impl Strategy<Value = Coefs<f64>> {
    prop::array::uniform10(-2.0f64..2.0)
}

fn tree_strategy() -> impl Strategy<Value = (Vec<Coefs<f64>>, Tree)> {
    (1usize..5).prop_flat_map(|n| {
        (
            prop::collection::vec(coefs_strategy(), n),
            prop::collection::vec(0u8..8, n),
        )
            .prop_map(move |(c, ps)| {
                let parent = (0..n)
                    .map(|k| if k == 0 { 0 } else { ps[k] % k as u8 })
                    .collect();
                (c, Tree { parent })
            })
    })
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 400, ..ProptestConfig::default() })]

    #[test]
    fn never_culls_a_box_with_an_inside_point(
        (mut coefs, tree) in tree_strategy(),
        steps in prop::collection::vec((0u8..6, any::<bool>()), 0..12),
        points in prop::collection::vec(prop::array::uniform3(-1.0f64..=1.0), 64),
    ) {
        // Random box: a random path of quadtree and depth steps.
        let mut mask = tree.full_mask();
        for (kind, sign) in steps {
            let s: i8 = if sign { 1 } else { -1 };
            for c in coefs.iter_mut() {
                *c = match kind {
                    0 => ct::quad_child(c, s, s),
                    1 => ct::quad_child(c, s, -s),
                    2 => ct::quad_child(c, -s, s),
                    3 => ct::quad_child(c, -s, -s),
                    _ => ct::depth_child(c, s),
                };
            }
            // Dropped perturbations stay dropped: re-evaluate with the narrowed mask.
            mask = perturbation_max::bound(&coefs, &tree, mask, EnvelopeTest::Paper, 0.0).1 | 1;
        }
        for test in [EnvelopeTest::Paper, EnvelopeTest::Tight] {
            let (out, m) = culled(&coefs, &tree, mask, test);
            for p in &points {
                let p = V3::new(p[0], p[1], p[2]);
                let v = value(&coefs, &tree, tree.full_mask(), 0, p);
                if out {
                    prop_assert!(v < 0.0, "{test:?} culled a box with F({p:?}) = {v}");
                }
                // Dropped perturbations are negative over the whole box.
                for k in 1..tree.len() {
                    if mask & (1 << k) != 0 && m & (1 << k) == 0 {
                        let u = value(&coefs, &tree, tree.full_mask(), k, p);
                        prop_assert!(u <= 0.0 || tree.parent[k] != 0 && m & (1 << tree.parent[k]) == 0,
                            "perturbation {k} dropped but is {u} > 0 inside the box");
                    }
                }
            }
        }
    }

    #[test]
    fn tight_culls_whatever_the_paper_culls((coefs, tree) in tree_strategy()) {
        let mask = tree.full_mask();
        let (paper, _) = culled(&coefs, &tree, mask, EnvelopeTest::Paper);
        let (tight, _) = culled(&coefs, &tree, mask, EnvelopeTest::Tight);
        prop_assert!(!paper || tight);
    }
}

/// The properties above mean little if nothing is ever culled: on random ellipsoids with
/// perturbations over random boxes, both tests cull a good share, the tight one more.
#[test]
fn both_tests_cull_real_boxes() {
    let mut seed = 99u64;
    let mut rnd = || {
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (seed >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    };
    let (mut paper, mut tight, mut total) = (0, 0, 0);
    for _ in 0..2000 {
        let c = glam::DVec3::new(rnd(), rnd(), rnd()) * 1.5;
        let r = [0.2 + rnd().abs(), 0.2 + rnd().abs(), 0.2 + rnd().abs()];
        let base = convpipe::shell::Quadric::ellipsoid(
            c,
            [glam::DVec3::X, glam::DVec3::Y, glam::DVec3::Z],
            r,
        );
        let pert = convpipe::shell::Quadric::ellipsoid(
            c + glam::DVec3::X * r[0],
            [glam::DVec3::X, glam::DVec3::Y, glam::DVec3::Z],
            [0.3; 3],
        );
        let tree = Tree { parent: vec![0, 0] };
        let mut coefs = vec![base.a, pert.a];
        let levels = (rnd().abs() * 4.0) as usize;
        for _ in 0..levels {
            let (i, j) = (
                if rnd() > 0.0 { 1 } else { -1 },
                if rnd() > 0.0 { 1 } else { -1 },
            );
            for q in coefs.iter_mut() {
                *q = ct::quad_child(q, i, j);
            }
        }
        total += 1;
        paper += culled(&coefs, &tree, tree.full_mask(), EnvelopeTest::Paper).0 as u32;
        tight += culled(&coefs, &tree, tree.full_mask(), EnvelopeTest::Tight).0 as u32;
    }
    assert!(paper * 10 > total, "paper culled {paper} of {total}");
    assert!(tight > paper, "tight {tight} vs paper {paper}");
}
