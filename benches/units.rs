//! Criterion benchmarks of the hot paths, golden (`f64`) and hardware (fixed point of
//! `hw_model/default.toml`): the coefficient transformer's quadtree and depth steps, the
//! envelope test, the perturbation max unit, and the field of each primitive kind (at a
//! point, and with `df/dt` along a ray as the root solver takes it), and each kind's field
//! bound for the safe skip (over a ball, and over a piece with `segment_bound`). The
//! hardware rows come twice where the model batches them (`arith::batch`): `fx`, operation
//! by operation on `Fx`, and `batch`, on one batch's words with its open and commit.
//!
//! Run with `cargo bench --bench units`; inputs are the shells and primitives of
//! `scenes/fig8.toml` (all five kinds). Not part of the test suite.

use convpipe::arith::batch::Batch;
use convpipe::arith::fixed::Fx;
use convpipe::arith::{Real, V3};
use convpipe::field::Kind;
use convpipe::hw::{self, HwConfig};
use convpipe::pipeline::EnvelopeTest;
use convpipe::scene::Scene;
use convpipe::traversal::Setup;
use convpipe::units::field_bound::Bound;
use convpipe::units::root_solver::{RayR, eval_at};
use convpipe::units::{
    Coefs, coefficient_transformer as ct, envelope_tester as et, perturbation_max,
};
use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;
use std::path::Path;

fn fig8() -> Scene {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/fig8.toml");
    Scene::load(&p).expect("scenes/fig8.toml loads")
}

/// The hardware datapaths of the default configuration.
fn fx() -> convpipe::pipeline::Datapaths<Fx> {
    hw::datapaths(
        &HwConfig::default_config(),
        Path::new("hw_model/default.toml"),
    )
    .expect("the default configuration's datapaths")
}

/// Every shell's node coefficients three quadtree levels below the root, towards the
/// centre of the screen, where the shells of fig8 are.
fn shell_nodes(scene: &Scene) -> (Setup, Vec<Vec<Coefs<f64>>>) {
    let shells = scene.shells();
    let setup = Setup::new(scene, &shells).expect("fig8 sets up");
    let nodes = setup
        .shells
        .iter()
        .map(|s| {
            s.coefs
                .iter()
                .map(|c| {
                    let mut c = *c;
                    for (i, j) in [(-1, -1), (1, 1), (-1, 1)] {
                        c = ct::quad_child(&c, i, j);
                    }
                    c
                })
                .collect()
        })
        .collect();
    (setup, nodes)
}

fn coefficient_steps(c: &mut Criterion) {
    let scene = fig8();
    let (_, nodes) = shell_nodes(&scene);
    let q: Coefs<f64> = nodes[1][0];
    let dp = fx();
    let qx: Coefs<Fx> = q.map(|x| dp.coef.lit(x));
    let mut g = c.benchmark_group("coefficient_transformer");
    g.bench_function("quad_child/f64", |b| {
        b.iter(|| ct::quad_child(black_box(&q), black_box(1), black_box(-1)))
    });
    g.bench_function("quad_child/fx", |b| {
        b.iter(|| ct::quad_child(black_box(&qx), black_box(1), black_box(-1)))
    });
    g.bench_function("depth_child/f64", |b| {
        b.iter(|| ct::depth_child(black_box(&q), black_box(-1)))
    });
    g.bench_function("depth_child/fx", |b| {
        b.iter(|| ct::depth_child(black_box(&qx), black_box(-1)))
    });
    g.finish();
}

fn envelope(c: &mut Criterion) {
    let scene = fig8();
    let (setup, nodes) = shell_nodes(&scene);
    let dp = fx();
    let mut g = c.benchmark_group("envelope_tester");
    let q = nodes[1][0];
    let qx = q.map(|x| dp.coef.lit(x));
    for test in [EnvelopeTest::Tight, EnvelopeTest::Paper] {
        let name = format!("{test:?}").to_lowercase();
        g.bench_function(format!("{name}/f64"), |b| {
            b.iter(|| et::outside(et::upper_bound(black_box(&q), test), black_box(0.0)))
        });
        let zero = dp.pert.zero_like();
        g.bench_function(format!("{name}/fx"), |b| {
            b.iter(|| et::outside(et::upper_bound(black_box(&qx), test), black_box(zero)))
        });
    }
    g.finish();
    // The perturbation max unit on the shell with the most perturbations.
    let (k, s) = setup
        .shells
        .iter()
        .enumerate()
        .max_by_key(|(_, s)| s.tree.len())
        .expect("fig8 has shells");
    if s.tree.len() > 1 {
        let mut g = c.benchmark_group("perturbation_max");
        let n = &nodes[k];
        let nx: Vec<Coefs<Fx>> = n.iter().map(|c| c.map(|x| dp.coef.lit(x))).collect();
        let mask = s.tree.full_mask();
        let name = format!("{}_nodes", s.tree.len());
        g.bench_function(format!("{name}/f64"), |b| {
            b.iter(|| {
                perturbation_max::bound(black_box(n), &s.tree, mask, EnvelopeTest::Tight, 0.0)
            })
        });
        g.bench_function(format!("{name}/fx"), |b| {
            b.iter(|| {
                perturbation_max::bound(black_box(&nx), &s.tree, mask, EnvelopeTest::Tight, dp.pert)
            })
        });
        g.finish();
    }
}

fn fields(c: &mut Criterion) {
    let scene = fig8();
    let dp = fx();
    let mut g = c.benchmark_group("field");
    for kind in Kind::ALL {
        let Some(p) = scene.primitives.iter().find(|p| p.kind() == kind) else {
            continue;
        };
        // Just outside the primitive's own surface, where the root solver works.
        let (q, n) = p.reference_point();
        let q = q + n * 0.05;
        let name = kind.name();
        g.bench_function(format!("{name}/f64"), |b| {
            b.iter(|| p.field(black_box(V3::from(q))))
        });
        let qx = V3::lit(dp.field, q);
        g.bench_function(format!("{name}/fx"), |b| b.iter(|| p.field(black_box(qx))));
        // Value and df/dt along a ray through q, as the root solver evaluates.
        let eye = scene.camera.eye;
        let dir = (q - eye).normalize();
        let t = (q - eye).length();
        let ray = RayR {
            origin: V3::from(eye),
            dir: V3::from(dir),
        };
        g.bench_function(format!("{name}/dt_f64"), |b| {
            b.iter(|| eval_at(p, black_box(&ray), black_box(t)))
        });
        let rx = RayR {
            origin: V3::lit(dp.field, eye),
            dir: V3::lit(dp.field, dir),
        };
        let tx = dp.field.lit(t);
        g.bench_function(format!("{name}/dt_fx"), |b| {
            b.iter(|| eval_at(p, black_box(&rx), black_box(tx)))
        });
        g.bench_function(format!("{name}/dt_batch"), |b| {
            b.iter(|| {
                let bt = Batch::open(tx).expect("the default field format batches");
                let w = |x: Fx| bt.word_of(Some(x));
                let v = |x: V3<Fx>| V3::new(w(x.x), w(x.y), w(x.z));
                let ray = RayR {
                    origin: v(black_box(rx.origin)),
                    dir: v(rx.dir),
                };
                let (f, d) = eval_at(p, &ray, w(black_box(tx)));
                let out = (bt.fx(f), bt.fx(d));
                bt.commit().then_some(out)
            })
        });
    }
    g.finish();
}

fn bounds(c: &mut Criterion) {
    let scene = fig8();
    let dp = fx();
    let mut g = c.benchmark_group("field_bound");
    for kind in Kind::ALL {
        let Some(p) = scene.primitives.iter().find(|p| p.kind() == kind) else {
            continue;
        };
        let b = Bound::new(p);
        // A piece of length 0.5 along a ray from the eye passing near the primitive.
        let (q, n) = p.reference_point();
        let q = q + n * 0.05;
        let dir = (q - scene.camera.eye).normalize();
        let (xa, xb) = (V3::from(q - dir * 0.25), V3::from(q + dir * 0.25));
        let mid = V3::from(q);
        let name = kind.name();
        g.bench_function(format!("{name}/ball_f64"), |bn| {
            bn.iter(|| b.upper(black_box(mid), black_box(0.25)))
        });
        g.bench_function(format!("{name}/piece_f64"), |bn| {
            bn.iter(|| {
                b.upper_on(
                    black_box(xa),
                    black_box(xb),
                    black_box(mid),
                    black_box(0.25),
                )
            })
        });
        let fxv = |v: V3<f64>| V3::new(dp.field.lit(v.x), dp.field.lit(v.y), dp.field.lit(v.z));
        let (xa_x, xb_x, mid_x) = (fxv(xa), fxv(xb), fxv(mid));
        let half = dp.field.lit(0.25);
        g.bench_function(format!("{name}/piece_fx"), |bn| {
            bn.iter(|| b.upper_on(black_box(xa_x), xb_x, mid_x, half))
        });
        g.bench_function(format!("{name}/piece_batch"), |bn| {
            bn.iter(|| {
                let bt = Batch::open(half).expect("the default field format batches");
                let w = |x: Fx| bt.word_of(Some(x));
                let v = |x: V3<Fx>| V3::new(w(x.x), w(x.y), w(x.z));
                let u = b.upper_on(v(black_box(xa_x)), v(xb_x), v(mid_x), w(half));
                let out = bt.fx(u);
                bt.commit().then_some(out)
            })
        });
    }
    g.finish();
}

/// Short runs: these are nanosecond operations, a second each is plenty.
fn quick() -> Criterion {
    Criterion::default()
        .warm_up_time(std::time::Duration::from_millis(200))
        .measurement_time(std::time::Duration::from_millis(800))
        .sample_size(20)
}

criterion_group! {
    name = benches;
    config = quick();
    targets = coefficient_steps, envelope, fields, bounds
}
criterion_main!(benches);
