//! Criterion benchmarks of whole frames: the golden model and the bit-accurate hardware
//! model (`hw_model/default.toml`) on `scenes/fig8.toml` and `scenes/uniform.toml` (1000
//! small points). Sizes are small so a run stays short; the
//! issue's targets (fig8 at 1024² golden) are the `golden/fig8/1024` row.
//!
//! The `timing/*` rows replay a recorded hardware-model frame in the timing model alone
//! (`Machine::run`), timed in the thread's CPU time (the machine is shared); the simulated
//! cycles per second are the frame's cycles (printed once) over that time.
//!
//! Run with `cargo bench --bench frame` (filter: `cargo bench --bench frame -- fig8/64`).
//! Not part of the test suite.

use convpipe::hw::{self, HwConfig};
use convpipe::scene::Scene;
use convpipe::timing::Machine;
use convpipe::{golden, pipeline};
use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;
use std::path::Path;
use std::time::Duration;

fn load(name: &str) -> Scene {
    let p = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("scenes")
        .join(name);
    Scene::load(&p).expect("a bundled scene loads")
}

fn frames(c: &mut Criterion) {
    let opts = pipeline::Options::default();
    let coherent = pipeline::Options {
        depth_tile_levels: 2,
        ..pipeline::Options::default()
    };
    let cfg = HwConfig::default_config();
    let cfg_path = Path::new("hw_model/default.toml");
    let mut g = c.benchmark_group("frame");
    g.sample_size(10)
        .warm_up_time(Duration::from_millis(300))
        .measurement_time(Duration::from_secs(2));
    // Sizes kept small enough for a few minutes on the shared 2-core machine: the
    // hardware model runs to 128² only (it is ~10× the golden model).
    for (name, file, sizes) in [
        ("fig8", "fig8.toml", &[64u32, 128, 256, 1024][..]),
        ("uniform", "uniform.toml", &[64][..]),
    ] {
        for &n in sizes {
            let scene = load(file).with_size(n, n);
            // Build (and memoise) the automatic shells outside the measurement.
            let _ = scene.shells();
            g.bench_function(format!("golden/{name}/{n}"), |b| {
                b.iter(|| golden::render(&scene, &opts).expect("renders"))
            });
            // Depth coherence (`depth.tile_levels = 2`): 4×4-pixel tiles search depth first.
            if n >= 128 {
                g.bench_function(format!("golden-tile2/{name}/{n}"), |b| {
                    b.iter(|| golden::render(&scene, &coherent).expect("renders"))
                });
            }
            if n <= 128 {
                g.bench_function(format!("hw/{name}/{n}"), |b| {
                    b.iter(|| hw::render(&scene, &cfg, cfg_path, false).expect("renders"))
                });
            }
        }
    }
    g.finish();
}

fn timing(c: &mut Criterion) {
    let cfg = HwConfig::default_config();
    let cfg_path = Path::new("hw_model/default.toml");
    let tcfg = cfg.timing();
    let mut g = c.benchmark_group("timing");
    g.sample_size(10).warm_up_time(Duration::from_millis(300));
    for (name, file, n) in [
        ("fig8", "fig8.toml", 128u32),
        ("fig5", "fig5.toml", 128),
        // The scene with the most events per simulated cycle (issue 9's worst case).
        ("fig5", "fig5.toml", 256),
        ("uniform", "uniform.toml", 128),
    ] {
        let scene = load(file).with_size(n, n);
        let r = hw::render(&scene, &cfg, cfg_path, true).expect("renders");
        let work = r.work.expect("recorded");
        let pmu = hw::has_pmu(&r.units);
        let (run, _) = Machine::new(&work, &tcfg, pmu).run().expect("no deadlock");
        eprintln!("timing/{name}/{n}: {} simulated cycles", run.cycles);
        // This thread's CPU time, not wall time: the machine is shared. `ticked` is the
        // same run without the fast-forward over quiescent cycles.
        for ticked in [false, true] {
            let id = format!("{name}/{n}{}", if ticked { "/ticked" } else { "" });
            g.bench_function(id, |b| {
                b.iter_custom(|iters| {
                    let t0 = thread_cpu();
                    for _ in 0..iters {
                        let m = Machine::new(&work, &tcfg, pmu);
                        let m = if ticked { m.cycle_by_cycle() } else { m };
                        black_box(m.run().expect("no deadlock"));
                    }
                    thread_cpu() - t0
                })
            });
        }
    }
    g.finish();
}

/// CPU time of the calling thread so far (zero where the platform does not tell it).
fn thread_cpu() -> Duration {
    convpipe::timing::thread_cpu().unwrap_or_default()
}

criterion_group!(benches, frames, timing);
criterion_main!(benches);
