//! The bit-accurate model: against the golden model on the bundled scenes, the
//! units each scene instantiates, determinism across thread counts, and the coefficient
//! transformer exact against eq. (9) in rational arithmetic.

use convpipe::arith::Real;
use convpipe::arith::fixed::{Datapath, Format, Fx};
use convpipe::hw::HwConfig;
use convpipe::report::compare;
use convpipe::scene::Scene;
use std::path::Path;

fn scene(name: &str, size: u32) -> Scene {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("scenes")
        .join(name);
    Scene::load(&path).unwrap().with_size(size, size)
}

fn config(name: &str) -> HwConfig {
    HwConfig::load(
        &Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("hw_model")
            .join(name),
    )
    .unwrap()
}

#[test]
fn default_meets_its_bounds_on_every_bundled_scene() {
    let cfg = config("default.toml");
    for name in [
        "fig1.toml",
        "fig2.toml",
        "fig3.toml",
        "fig4.toml",
        "fig5.toml",
        "fig8.toml",
        "uniform.toml",
    ] {
        let s = scene(name, 48);
        let (g, _) = convpipe::golden::render(&s, &cfg.options()).unwrap();
        let hw = convpipe::hw::render(&s, &cfg, Path::new("default.toml"), false).unwrap();
        let range = s.camera.far - s.camera.near;
        let c = compare(&g, &hw.frame, range);
        assert!(
            c.coverage_mismatch_frac <= 5e-4,
            "{name}: {} pixels",
            c.coverage_mismatch
        );
        assert!(
            c.depth_p99_lsb16 <= 1.0,
            "{name}: p99 {} LSB16",
            c.depth_p99_lsb16
        );
        let coef = hw.datapaths.get("coefficient").map_or(0, |c| c.overflows());
        assert_eq!(coef, 0, "{name}: overflows on the coefficient path");
    }
}

#[test]
fn units_are_only_those_the_scene_needs() {
    let units = |name: &str| {
        let s = scene(name, 8);
        let units = convpipe::hw::instantiated_units(&s, &s.shells());
        units.iter().map(|u| u.name()).collect::<Vec<String>>()
    };
    let fig1 = units("fig1.toml");
    assert!(fig1.contains(&"root_solver.field.point".to_string()));
    assert!(
        !fig1
            .iter()
            .any(|u| u == "perturbation_max" || u.ends_with(".segment") || u.ends_with(".atan2"))
    );
    let fig2 = units("fig2.toml");
    assert!(fig2.contains(&"root_solver.field.segment".to_string()));
    assert!(
        !fig2
            .iter()
            .any(|u| u.ends_with(".point") || u.ends_with(".plane"))
    );
    let fig5 = units("fig5.toml");
    assert!(fig5.contains(&"perturbation_max".to_string()));
    let fig8 = units("fig8.toml");
    for k in ["point", "segment", "arc", "triangle", "plane"] {
        assert!(fig8.contains(&format!("root_solver.field.{k}")), "{k}");
    }
}

#[test]
fn hw_image_is_the_same_bits_whatever_the_thread_count() {
    let cfg = config("default.toml");
    let s = scene("fig8.toml", 40);
    let render = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| convpipe::hw::render(&s, &cfg, Path::new("d"), false).unwrap())
    };
    let a = render(1);
    let b = render(2);
    let c = render(2);
    for ((x, y), z) in a
        .frame
        .pixels
        .iter()
        .zip(&b.frame.pixels)
        .zip(&c.frame.pixels)
    {
        assert_eq!(x.t.to_bits(), y.t.to_bits());
        assert_eq!(y.t.to_bits(), z.t.to_bits());
        assert_eq!(x.rgb, y.rgb);
    }
    assert_eq!(a.datapaths, b.datapaths);
}

#[test]
fn simulate_is_the_same_bits_whatever_the_thread_count() {
    // simulate runs the golden model beside the bit-accurate and timing models: which core
    // ran which model (and which render's blocks) must not show in any of its outputs.
    let cfg = config("default.toml");
    let s = scene("fig5.toml", 48);
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        let opts = convpipe::simulate::SimulateOptions::default();
        let mut sim = pool
            .install(|| convpipe::simulate::simulate(&s, &cfg, Path::new("d"), &opts))
            .unwrap();
        // Host times aside.
        sim.golden_stats.wall_ms = 0.0;
        sim.hw.stats.wall_ms = 0.0;
        sim.timing.sim_cycles_per_s = 0.0;
        sim.timing.sim_cycles_per_cpu_s = 0.0;
        sim
    };
    let a = run(1);
    for threads in [2, 3] {
        let b = run(threads);
        let bits = |f: &convpipe::frame::Frame| {
            f.pixels
                .iter()
                .map(|p| (p.t.to_bits(), p.rgb))
                .collect::<Vec<_>>()
        };
        assert_eq!(bits(&a.golden), bits(&b.golden), "{threads} threads");
        assert_eq!(bits(&a.hw.frame), bits(&b.hw.frame), "{threads} threads");
        assert_eq!(a.golden_stats, b.golden_stats);
        assert_eq!(a.hw.stats, b.hw.stats);
        assert_eq!(a.hw.datapaths, b.hw.datapaths);
        assert_eq!(a.timing, b.timing);
        assert_eq!(a.history, b.history);
    }
}

#[test]
fn coefficient_transformer_is_exact_where_the_format_is_wide_enough() {
    // Coefficients with 4 spare fraction bits: every shift of eq. (9) is exact, so the
    // fixed-point result equals the rational one, computed here in scaled integers.
    let f = Format::signed(40, 20).with_overflow(convpipe::arith::format::Overflow::Sat);
    let dp = Datapath::with_format("ct-exact", f).unwrap();
    let mut seed = 1u64;
    let mut next = || {
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((seed >> 33) as i64 % (1 << 16)) - (1 << 15)
    };
    for _ in 0..500 {
        // Integers k·2^-16: raw = k·16 at frac 20.
        let k: [i64; 10] = std::array::from_fn(|_| next());
        let a: [Fx; 10] = k.map(|v| Fx::from_raw((v * 16) as i128, dp));
        for (i, j) in [(-1i64, -1i64), (-1, 1), (1, -1), (1, 1)] {
            let c = convpipe::units::coefficient_transformer::quad_child(&a, i as i8, j as i8);
            // Exact eq. (9) at scale 2^20: x/2^n is exact on multiples of 16 for n <= 4.
            let r: Vec<i128> = k.iter().map(|&v| (v * 16) as i128).collect();
            let (a11, a22, a33, a12, a13, a23, a14, a24, a34, a44) =
                (r[0], r[1], r[2], r[3], r[4], r[5], r[6], r[7], r[8], r[9]);
            let (i, j) = (i as i128, j as i128);
            let c14 = a14 / 2 + i * a11 / 2 + j * a12 / 4;
            let c24 = a24 / 2 + i * a12 / 4 + j * a22 / 2;
            let want = [
                a11 / 4,
                a22 / 4,
                a33,
                a12 / 4,
                a13 / 2,
                a23 / 2,
                c14,
                c24,
                a34 + i * a13 / 2 + j * a23 / 2,
                a44 + i * a14 / 4 + j * a24 / 4 + i * c14 / 2 + j * c24 / 2,
            ];
            for q in 0..10 {
                assert_eq!(c[q].raw(), want[q], "coefficient {q}");
            }
            let _ = c[0].to_f64();
        }
    }
}

#[test]
fn narrow_is_clearly_worse_and_wide_no_worse_than_default() {
    let s = scene("fig8.toml", 48);
    let range = s.camera.far - s.camera.near;
    let p99 = |name: &str| {
        let cfg = config(name);
        let (g, _) = convpipe::golden::render(&s, &cfg.options()).unwrap();
        let hw = convpipe::hw::render(&s, &cfg, Path::new(name), false).unwrap();
        compare(&g, &hw.frame, range).depth_p99_lsb16
    };
    let (narrow, default, wide) = (p99("narrow.toml"), p99("default.toml"), p99("wide.toml"));
    // Clearly above the 1 LSB16 the default meets (3.8 since every closed form keeps its
    // digits in the field datapath, 6.7 with only the segment and arc dividing early, > 10
    // while their products saturated it).
    assert!(narrow > 2.0, "narrow p99 {narrow} LSB16");
    assert!(
        default <= 1.0 && wide <= default + 1e-9,
        "default {default}, wide {wide}"
    );
}

#[test]
fn renormalisation_changes_no_golden_bit_and_helps_a_narrow_coefficient_path() {
    let s = scene("fig2.toml", 48);
    let range = s.camera.far - s.camera.near;
    let mut plain = config("default.toml");
    plain.formats.coefficient =
        Format::signed(20, 18).with_overflow(convpipe::arith::format::Overflow::Sat);
    let mut renorm = plain.clone();
    renorm.algorithm.renormalize = true;
    let (g0, _) = convpipe::golden::render(&s, &plain.options()).unwrap();
    let (g1, st) = convpipe::golden::render(&s, &renorm.options()).unwrap();
    assert!(st.extra["renormalizations"] > 0);
    for (a, b) in g0.pixels.iter().zip(&g1.pixels) {
        assert_eq!(a.t.to_bits(), b.t.to_bits());
    }
    let err = |cfg: &HwConfig| {
        let hw = convpipe::hw::render(&s, cfg, Path::new("t"), false).unwrap();
        compare(&g0, &hw.frame, range).depth_rmse
    };
    let (e_plain, e_renorm) = (err(&plain), err(&renorm));
    assert!(
        e_renorm <= e_plain,
        "renormalised {e_renorm} vs plain {e_plain}"
    );
}
