//! `stats.txt` in gem5's manner: `name value # description`, one figure per line, then the
//! full configuration used.

use super::Simulation;
use std::fmt::Write as _;

pub(super) fn render(s: &Simulation) -> String {
    let mut o = String::new();
    let t = &s.timing;
    let mut line = |name: &str, value: String, desc: &str| {
        let _ = writeln!(o, "{name:<48} {value:>20} # {desc}");
    };
    line(
        "---------- Begin Simulation Statistics ----------",
        String::new(),
        "",
    );
    line(
        "sim.cycles",
        t.cycles.to_string(),
        "Cycles to render the frame",
    );
    line(
        "sim.clock_mhz",
        format!("{}", t.clock_mhz),
        "Clock frequency (MHz)",
    );
    line(
        "sim.fps",
        format!("{:.3}", t.fps),
        "Frames per second at the clock",
    );
    line(
        "sim.pixels",
        (s.golden.width as u64 * s.golden.height as u64).to_string(),
        "Pixels in the frame",
    );
    line(
        "sim.pixels_per_cycle",
        format!("{:.6}", t.pixels_per_cycle),
        "Pixels per cycle",
    );
    line(
        "sim.bottleneck",
        t.bottleneck.clone(),
        "Unit busy the most cycles",
    );
    line(
        "sim.efficiency",
        format!("{:.6}", t.efficiency),
        "Bottleneck work bound / cycles",
    );
    line("sim.contexts", t.contexts.to_string(), "Traversal contexts");
    line(
        "host.wall_ms",
        format!("{:.1}", s.wall_ms),
        "Host time of the whole simulation (ms)",
    );
    line(
        "host.timing_ms",
        format!("{:.1}", s.timing_ms),
        "Host time of the timing model (ms)",
    );
    line(
        "host.sim_cycles_per_s",
        format!("{:.0}", t.sim_cycles_per_s),
        "Simulated cycles per host second",
    );
    line(
        "host.timing_cpu_ms",
        format!("{:.1}", s.timing_cpu_ms),
        "CPU time of the timing model's thread (ms; 0: unknown)",
    );
    line(
        "host.sim_cycles_per_cpu_s",
        format!("{:.0}", t.sim_cycles_per_cpu_s),
        "Simulated cycles per CPU second of the timing model's thread",
    );
    for (name, u) in &t.units {
        let p = format!("unit.{name}");
        line(&format!("{p}.items"), u.items.to_string(), "Items accepted");
        line(&format!("{p}.ops"), u.ops.to_string(), "Operations issued");
        line(&format!("{p}.busy"), u.busy.to_string(), "Cycles issuing");
        line(
            &format!("{p}.stalled"),
            u.stalled.to_string(),
            "Cycles blocked by a full output FIFO",
        );
        line(
            &format!("{p}.starved"),
            u.starved.to_string(),
            "Cycles without input",
        );
        line(
            &format!("{p}.utilization"),
            format!("{:.6}", u.utilization),
            "busy / cycles",
        );
        line(
            &format!("{p}.lanes"),
            u.lanes.to_string(),
            "Lanes (configured)",
        );
        line(
            &format!("{p}.latency"),
            u.latency.to_string(),
            "Latency (configured)",
        );
        line(
            &format!("{p}.interval"),
            u.interval.to_string(),
            "Initiation interval (configured)",
        );
    }
    for (name, f) in &t.fifos {
        let p = format!("fifo.{name}");
        line(
            &format!("{p}.depth"),
            f.depth.to_string(),
            "Depth (configured)",
        );
        line(
            &format!("{p}.max_occupancy"),
            f.max_occupancy.to_string(),
            "Largest occupancy",
        );
        line(
            &format!("{p}.mean_occupancy"),
            format!("{:.4}", f.mean_occupancy),
            "Mean occupancy",
        );
        line(
            &format!("{p}.full_cycles"),
            f.full_cycles.to_string(),
            "Cycles full",
        );
    }
    let e = &s.error;
    line(
        "error.coverage_mismatch",
        e.coverage_mismatch.to_string(),
        "Pixels hit by only one of golden and hw",
    );
    line(
        "error.coverage_mismatch_frac",
        format!("{:.6e}", e.coverage_mismatch_frac),
        "Fraction of pixels",
    );
    line(
        "error.depth_rmse",
        format!("{:.6e}", e.depth_rmse),
        "RMS depth error (scene units)",
    );
    line(
        "error.depth_p99_abs",
        format!("{:.6e}", e.depth_p99_abs),
        "99th percentile depth error (scene units)",
    );
    line(
        "error.depth_p99_lsb16",
        format!("{:.4}", e.depth_p99_lsb16),
        "99th percentile depth error (16-bit LSBs)",
    );
    line(
        "error.depth_max_abs",
        format!("{:.6e}", e.depth_max_abs),
        "Largest depth error (scene units)",
    );
    line(
        "error.normal_mean_deg",
        format!("{:.6}", e.normal_mean_deg),
        "Mean normal angle error (degrees)",
    );
    line(
        "error.normal_max_deg",
        format!("{:.6}", e.normal_max_deg),
        "Largest normal angle error (degrees)",
    );
    line(
        "error.psnr_db",
        format!("{:.3}", e.psnr_db),
        "PSNR of the shaded image (dB)",
    );
    if let Some(b) = &s.error_budget {
        line(
            "host.budget_ms",
            format!("{:.1}", s.budget_ms),
            "Host time of the error budget's models (ms)",
        );
        for e in b.rows() {
            let p = format!("budget.{}", e.name());
            let m = &e.metrics;
            let models = if e.source == "interaction" {
                "Pixels whose hit change is not the parts' sum".to_string()
            } else {
                format!("Pixels hit by only one of {} and {}", e.from, e.to)
            };
            line(
                &format!("{p}.coverage_mismatch"),
                m.coverage_mismatch.to_string(),
                &models,
            );
            line(
                &format!("{p}.depth_p99_abs"),
                format!("{:.6e}", m.depth_p99_abs),
                "99th percentile depth error (scene units)",
            );
            line(
                &format!("{p}.depth_p99_lsb16"),
                format!("{:.4}", m.depth_p99_lsb16),
                "99th percentile depth error (16-bit LSBs)",
            );
            line(
                &format!("{p}.depth_max_abs"),
                format!("{:.6e}", m.depth_max_abs),
                "Largest depth error (scene units)",
            );
            line(
                &format!("{p}.depth_max_lsb16"),
                format!("{:.4}", m.depth_max_lsb16),
                "Largest depth error (16-bit LSBs)",
            );
            line(
                &format!("{p}.normal_mean_deg"),
                format!("{:.6}", m.normal_mean_deg),
                "Mean normal angle error (degrees)",
            );
            line(
                &format!("{p}.normal_max_deg"),
                format!("{:.6}", m.normal_max_deg),
                "Largest normal angle error (degrees)",
            );
        }
    }
    for (name, c) in &s.hw.datapaths.datapaths {
        let p = format!("datapath.{name}");
        line(&format!("{p}.ops"), c.ops.to_string(), "Results formed");
        line(
            &format!("{p}.wraps"),
            c.wraps.to_string(),
            "Results wrapped",
        );
        line(
            &format!("{p}.saturations"),
            c.saturations.to_string(),
            "Results saturated",
        );
        line(
            &format!("{p}.min"),
            format!("{:.6e}", c.min),
            "Smallest value held",
        );
        line(
            &format!("{p}.max"),
            format!("{:.6e}", c.max),
            "Largest value held",
        );
    }
    for (k, v) in [
        ("work.tiles_visited", s.hw.stats.tiles_visited),
        ("work.envelope_tests", s.hw.stats.envelope_tests),
        ("work.depth_steps", s.hw.stats.depth_steps),
        ("work.field_evals", s.hw.stats.field_evals),
        ("work.pixels_hit", s.hw.stats.pixels_hit),
    ] {
        line(k, v.to_string(), "Functional work counted by the hw model");
    }
    line(
        "---------- End Simulation Statistics   ----------",
        String::new(),
        "",
    );
    let _ = writeln!(o, "\n# Configuration ({})", s.config_source.display());
    for l in s.config.to_toml().lines() {
        let _ = writeln!(o, "# {l}");
    }
    let _ = writeln!(
        o,
        "# Instantiated units: {}",
        crate::pipeline::unit::list(&s.hw.units)
    );
    o
}
