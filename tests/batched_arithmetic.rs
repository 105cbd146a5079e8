//! The hardware model's batched arithmetic (`arith::batch`: a unit's operations on raw
//! words of one datapath, counted once per call) against the same model run operation by
//! operation on `Fx`: the same image bits, depth bits, work counters and datapath
//! statistics on every bundled and stress scene, with the default formats and with the
//! narrow ones (whose overflows make batches fall back).

use convpipe::arith::batch;
use convpipe::hw::{HwConfig, HwRender};
use convpipe::scene::Scene;
use std::path::Path;

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

fn render(scene: &Scene, cfg: &HwConfig, batched: bool) -> HwRender {
    batch::set_enabled(batched);
    let r = convpipe::hw::render(scene, cfg, Path::new("cfg"), false).unwrap();
    batch::set_enabled(true);
    r
}

#[test]
fn batched_and_unbatched_hardware_models_agree_bit_for_bit() {
    let mut scenes: Vec<_> = ["scenes", "scenes/stress"]
        .iter()
        .flat_map(|d| std::fs::read_dir(root().join(d)).unwrap())
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .collect();
    scenes.sort();
    assert!(scenes.len() > 20, "{} scenes", scenes.len());
    for cfg_name in ["default.toml", "narrow.toml"] {
        let cfg = HwConfig::load(&root().join("hw_model").join(cfg_name)).unwrap();
        for path in &scenes {
            let (w, h) = if path.ends_with("uniform_10k.toml") {
                (12, 8)
            } else {
                (30, 20)
            };
            let scene = Scene::load(path).unwrap().with_size(w, h);
            let (mut a, mut b) = (render(&scene, &cfg, true), render(&scene, &cfg, false));
            let name = format!("{cfg_name} {}", path.display());
            assert_eq!(a.frame.pixels.len(), b.frame.pixels.len(), "{name}");
            for (x, y) in a.frame.pixels.iter().zip(&b.frame.pixels) {
                assert_eq!(x.t.to_bits(), y.t.to_bits(), "{name}: depth");
                assert_eq!(x.rgb, y.rgb, "{name}: colour");
            }
            (a.stats.wall_ms, b.stats.wall_ms) = (0.0, 0.0);
            assert_eq!(a.stats, b.stats, "{name}: work counters");
            assert_eq!(a.datapaths, b.datapaths, "{name}: datapath statistics");
        }
    }
}
