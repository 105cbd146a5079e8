//! Hardware configurations (`hw_model/*.toml`): the algorithm's parameters, a fixed-point
//! format per datapath with its function units, and the timing of every unit and FIFO.
//! Unknown keys and impossible formats are errors naming the key.

use crate::arith::format::Format;
use crate::arith::funits::FunctionUnits;
use crate::pipeline::{EnvelopeTest, LinkId, Options, RootOptions, UnitId};
use crate::timing::{FifoDepths, TimingConfig, UnitsTiming};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// `[algorithm]`: choices shared by the golden and hardware models.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AlgorithmConfig {
    /// `"tight"` (sign-aware) or `"paper"` (eq. 10–11 as printed).
    #[serde(default)]
    pub envelope: EnvelopeTest,
    /// Block floating point: after each step, a shell whose coefficients all fell below a
    /// quarter of full scale is shifted up (base by 2 bits, perturbations by 1), which
    /// changes no sign and keeps the fraction bits in use (docs/algorithm.md §5).
    #[serde(default)]
    pub renormalize: bool,
}

/// `[depth]`: the binary-depth unit.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DepthConfig {
    /// Halvings of the depth range per pixel, 1..=30.
    pub levels: u32,
    /// Depth coherence: quadtree levels above the pixel of the tile that searches depth
    /// first (0: off, the paper's per-pixel search), see
    /// `pipeline::Options::depth_tile_levels`. Omitted: 2, which gave 1.4–1.6× the frame
    /// rate on fig5, fig8 and uniform with the same images.
    #[serde(default = "default_tile_levels")]
    pub tile_levels: u32,
}

fn default_tile_levels() -> u32 {
    2
}

/// `[formats]`: one fixed-point format per datapath.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Formats {
    /// Shell coefficients and their bounds: coefficient transformer, perturbation max unit,
    /// envelope tester, binary-depth unit.
    pub coefficient: Format,
    /// Perturbation bounds `R` (perturbation max unit): squares of coefficient bounds.
    pub perturbation: Format,
    /// The root solver: distances along the ray, field evaluation, polynomial pieces.
    pub field: Format,
}

/// `[timing]`: the clock and the traversal contexts.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TimingTop {
    /// The clock `fps` is computed at, MHz.
    pub clock_mhz: f64,
    /// Tiles in flight in the CT → PMU → ET loop.
    pub contexts: u32,
    /// Delay of one generic gate on a unit's longest path, ps: with the logic depth from
    /// synthesis or the cost model it gives the highest clock each unit's pipelining
    /// allows (`cost::Clock`). Omitted: 20 ps.
    #[serde(default = "default_gate_delay_ps")]
    pub gate_delay_ps: f64,
}

fn default_gate_delay_ps() -> f64 {
    20.0
}

/// A whole hardware configuration.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HwConfig {
    /// `[algorithm]`: the envelope test and renormalisation.
    pub algorithm: AlgorithmConfig,
    /// `[depth]`: the depth search.
    pub depth: DepthConfig,
    /// `[root_solver]`: the root solver's algorithm.
    pub root_solver: RootOptions,
    /// `[formats]`: the datapaths' fixed-point formats.
    pub formats: Formats,
    /// `[function_units]`: tables, iterations and output formats.
    #[serde(default)]
    pub function_units: FunctionUnits,
    /// `[timing]`: clock, contexts, gate delay.
    pub timing: TimingTop,
    /// `[units.<unit>]`: latency, interval, lanes.
    pub units: UnitsTiming,
    /// `[fifos]`: FIFO depths.
    pub fifos: FifoDepths,
}

/// The recommended configuration, compiled in (the same text as `hw_model/default.toml`).
pub const DEFAULT_TOML: &str = include_str!("../../hw_model/default.toml");

impl HwConfig {
    /// Read and validate a configuration file.
    pub fn load(path: &Path) -> Result<Self, crate::Error> {
        let text = std::fs::read_to_string(path).map_err(|e| crate::Error::io(path, e))?;
        Self::parse(&text, path)
    }

    /// Parse and validate configuration text; `source` names it in errors.
    pub fn parse(text: &str, source: &Path) -> Result<Self, crate::Error> {
        let cfg: HwConfig =
            toml::from_str(text).map_err(|e| crate::scene::locate::toml_error(text, source, &e))?;
        cfg.validate(source)?;
        Ok(cfg)
    }

    /// The compiled-in default.
    pub fn default_config() -> Self {
        Self::parse(DEFAULT_TOML, Path::new("hw_model/default.toml"))
            .expect("the bundled default configuration is valid")
    }

    /// Range checks serde cannot express.
    pub fn validate(&self, source: &Path) -> Result<(), crate::Error> {
        let err = |field: &str, msg: String| Err(crate::Error::input(source, field, msg));
        if !(1..=30).contains(&self.depth.levels) {
            return err(
                "depth.levels",
                format!("must be in 1..=30, got {}", self.depth.levels),
            );
        }
        if self.depth.tile_levels > 8 {
            return err(
                "depth.tile_levels",
                format!("must be in 0..=8, got {}", self.depth.tile_levels),
            );
        }
        let r = &self.root_solver;
        if !(1..=64).contains(&r.subintervals) {
            return err(
                "root_solver.subintervals",
                format!("must be in 1..=64, got {}", r.subintervals),
            );
        }
        if !(r.refine_tol.is_finite() && r.refine_tol > 0.0) {
            return err(
                "root_solver.refine_tol",
                format!("must be a finite number > 0, got {}", r.refine_tol),
            );
        }
        if r.max_refine > 24 {
            return err(
                "root_solver.max_refine",
                format!("must be at most 24, got {}", r.max_refine),
            );
        }
        if !(1..=1 << 20).contains(&r.ray_refine_budget) {
            return err(
                "root_solver.ray_refine_budget",
                format!("must be in 1..=1048576, got {}", r.ray_refine_budget),
            );
        }
        if !(r.field_clamp == 0.0 || (r.field_clamp.is_finite() && r.field_clamp >= 1.0)) {
            return err(
                "root_solver.field_clamp",
                format!(
                    "must be 0 (off) or a finite number >= 1 (a multiple of T), got {}",
                    r.field_clamp
                ),
            );
        }
        if !(1..=40).contains(&r.root_levels) {
            return err(
                "root_solver.root_levels",
                format!("must be in 1..=40, got {}", r.root_levels),
            );
        }
        if !(self.timing.clock_mhz.is_finite() && self.timing.clock_mhz > 0.0) {
            return err(
                "timing.clock_mhz",
                format!("must be a finite number > 0, got {}", self.timing.clock_mhz),
            );
        }
        let g = self.timing.gate_delay_ps;
        if !(g.is_finite() && g > 0.0 && g <= 1e6) {
            return err(
                "timing.gate_delay_ps",
                format!("must be a finite number in (0, 1e6], got {g}"),
            );
        }
        if !(1..=1024).contains(&self.timing.contexts) {
            return err(
                "timing.contexts",
                format!("must be in 1..=1024, got {}", self.timing.contexts),
            );
        }
        for u in UnitId::ALL {
            let (name, t) = (u.name(), self.units.get(u));
            if !(1..=1024).contains(&t.lanes) {
                return err(
                    &format!("units.{name}.lanes"),
                    format!("must be in 1..=1024, got {}", t.lanes),
                );
            }
            if !(1..=1024).contains(&t.interval) {
                return err(
                    &format!("units.{name}.interval"),
                    format!("must be in 1..=1024, got {}", t.interval),
                );
            }
            if t.latency > 100_000 {
                return err(
                    &format!("units.{name}.latency"),
                    format!("must be at most 100000, got {}", t.latency),
                );
            }
        }
        for l in LinkId::ALL {
            let d = self.fifos.get(l);
            if !(1..=1_000_000).contains(&d) {
                return err(
                    &format!("fifos.{}", l.name()),
                    format!("must be in 1..=1000000, got {d}"),
                );
            }
        }
        Ok(())
    }

    /// The algorithm parameters, for the golden model and the hardware model alike.
    pub fn options(&self) -> Options {
        Options {
            envelope: self.algorithm.envelope,
            depth_levels: self.depth.levels,
            root: self.root_solver.clone(),
            renormalize: self.algorithm.renormalize,
            depth_tile_levels: self.depth.tile_levels,
        }
    }

    /// The timing model's parameters.
    pub fn timing(&self) -> TimingConfig {
        TimingConfig {
            clock_mhz: self.timing.clock_mhz,
            contexts: self.timing.contexts,
            units: self.units,
            fifos: self.fifos,
        }
    }

    /// The configuration as TOML text (for reports and vector manifests).
    pub fn to_toml(&self) -> String {
        toml::to_string(self).unwrap_or_default()
    }
}
