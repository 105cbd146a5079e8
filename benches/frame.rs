//! Criterion benchmarks of whole frames: the golden model and the bit-accurate hardware
//! model (`hw_model/default.toml`) on `scenes/fig8.toml`, and the golden model on
//! `scenes/uniform.toml` (1000 small points). Sizes are small so a run stays short; the
//! issue's targets (fig8 at 1024² golden) are the `golden/fig8/1024` row.
//!
//! Run with `cargo bench --bench frame` (filter: `cargo bench --bench frame -- fig8/64`).
//! Not part of the test suite.

use convpipe::hw::{self, HwConfig};
use convpipe::scene::Scene;
use convpipe::{golden, shell};
use criterion::{Criterion, criterion_group, criterion_main};
use std::path::Path;
use std::time::Duration;

fn load(name: &str) -> Scene {
    let p = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("scenes")
        .join(name);
    Scene::load(&p).expect("a bundled scene loads")
}

fn frames(c: &mut Criterion) {
    let opts = golden::Options::default();
    let cfg = HwConfig::default_config();
    let cfg_path = Path::new("hw_model/default.toml");
    let mut g = c.benchmark_group("frame");
    g.sample_size(10).warm_up_time(Duration::from_millis(500));
    for (name, file, sizes) in [
        ("fig8", "fig8.toml", &[64u32, 256, 1024][..]),
        ("uniform", "uniform.toml", &[64, 256][..]),
    ] {
        for &n in sizes {
            let scene = load(file).with_size(n, n);
            // Build (and memoise) the automatic shells outside the measurement.
            let _ = shell::scene_shells(&scene);
            g.bench_function(format!("golden/{name}/{n}"), |b| {
                b.iter(|| golden::render(&scene, &opts).expect("renders"))
            });
            if n <= 256 {
                g.bench_function(format!("hw/{name}/{n}"), |b| {
                    b.iter(|| hw::render(&scene, &cfg, cfg_path, false).expect("renders"))
                });
            }
        }
    }
    g.finish();
}

criterion_group!(benches, frames);
criterion_main!(benches);
