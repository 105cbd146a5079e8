//! Hardware configurations (`hw_model/*.toml`): the algorithm's parameters, a fixed-point
//! format per datapath with its function units, and the timing of every unit and FIFO.
//! Unknown keys and impossible formats are errors naming the key.

use crate::arith::format::Format;
use crate::arith::funits::FunctionUnits;
use crate::pipeline::{EnvelopeTest, LinkId, Options, RootOptions, UnitId};
use crate::timing::config::{Discipline, MemoryConfig};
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

/// `[timing]`: the clock, the traversal contexts and their stacks, and what a unit does
/// while its output is blocked.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TimingTop {
    /// Clock frequency, MHz (for frames per second).
    pub clock_mhz: f64,
    /// Traversal contexts: tiles in flight in the CT → PMU → ET loop.
    pub contexts: u32,
    /// Entries of each context's on-chip depth-first stack (omitted: 32); a push that
    /// does not fit spills the stack's oldest entries to memory.
    #[serde(default = "default_stack_depth")]
    pub stack_depth: u32,
    /// `"stall"` (the default: a blocked output holds the whole unit) or `"elastic"`.
    #[serde(default)]
    pub discipline: Discipline,
    /// Delay of one generic gate on a unit's longest path, ps: with the logic depth from
    /// synthesis or the cost model it gives the highest clock each unit's pipelining
    /// allows (`cost::Clock`). Omitted: 20 ps.
    #[serde(default = "default_gate_delay_ps")]
    pub gate_delay_ps: f64,
}

fn default_stack_depth() -> u32 {
    32
}

fn default_gate_delay_ps() -> f64 {
    20.0
}

/// `[limits]`: the hardware's fixed capacities, which fix the test vectors' word layouts
/// (`docs/test-vectors.md`): the same configuration gives the same ports whatever the
/// scene. The models do not enforce them; `convpipe vectors` refuses a scene that needs
/// more, naming the limit and the value needed.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Limits {
    /// Most live shells of one quadtree tile (the traversal contexts' live lists).
    pub shells_per_tile: u32,
    /// Most spans one ray brings the root solver (its span buffer).
    pub spans_per_ray: u32,
    /// Most primitives of a scene (the root solver's primitive table).
    pub primitives: u32,
    /// Most perturbations of one shell's tree, nested ones included (the node slots of
    /// the perturbation max and binary-depth units: `perturbations_per_shell + 1` nodes).
    pub perturbations_per_shell: u32,
}

impl Default for Limits {
    fn default() -> Self {
        Self {
            shells_per_tile: 16384,
            spans_per_ray: 1024,
            primitives: 16384,
            perturbations_per_shell: 3,
        }
    }
}

impl Limits {
    /// The defaults (left out of [`HwConfig::to_toml`], so reports of configurations
    /// that do not set the table are unchanged).
    pub fn is_default(&self) -> bool {
        *self == Self::default()
    }

    /// Nodes of a shell's tree the units' words hold: the base and its perturbations.
    pub fn nodes(&self) -> usize {
        self.perturbations_per_shell as usize + 1
    }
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
    /// Hardware capacities; the defaults when the table is absent.
    #[serde(default, skip_serializing_if = "Limits::is_default")]
    pub limits: Limits,
    /// `[memory]`: the channel behind the chip and the on-chip buffers (omitted: the
    /// defaults of [`MemoryConfig`]).
    #[serde(default)]
    pub memory: MemoryConfig,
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
        let mut cfg: HwConfig =
            toml::from_str(text).map_err(|e| crate::scene::locate::toml_error(text, source, &e))?;
        cfg.units.resolve_defaults();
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
        if !(1..=4096).contains(&self.timing.stack_depth) {
            return err(
                "timing.stack_depth",
                format!("must be in 1..=4096, got {}", self.timing.stack_depth),
            );
        }
        for u in UnitId::ALL {
            let (name, t) = (u.name(), self.units.get(u));
            if !(1..=4096).contains(&t.in_flight) {
                return err(
                    &format!("units.{name}.in_flight"),
                    format!("must be in 1..=4096, got {}", t.in_flight),
                );
            }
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
        let lim = &self.limits;
        let most_nodes = crate::units::perturbation_max::MAX_NODES as u32 - 1;
        for (key, v, hi) in [
            ("limits.shells_per_tile", lim.shells_per_tile, 1 << 20),
            ("limits.spans_per_ray", lim.spans_per_ray, 1 << 20),
            ("limits.primitives", lim.primitives, 1 << 24),
            (
                "limits.perturbations_per_shell",
                lim.perturbations_per_shell,
                most_nodes,
            ),
        ] {
            let lo = u32::from(key != "limits.perturbations_per_shell");
            if !(lo..=hi).contains(&v) {
                return err(key, format!("must be in {lo}..={hi}, got {v}"));
            }
        }
        let rs = &self.units.root_solver;
        let mut steps = vec![("polynomial".to_string(), rs.polynomial)];
        for k in crate::field::Kind::ALL {
            steps.push((format!("field.{}", k.name()), rs.field.get(k)));
        }
        for (name, t) in steps {
            if !(1..=1024).contains(&t.interval) {
                return err(
                    &format!("units.root_solver.{name}.interval"),
                    format!("must be in 1..=1024, got {}", t.interval),
                );
            }
            if t.latency > 100_000 {
                return err(
                    &format!("units.root_solver.{name}.latency"),
                    format!("must be at most 100000, got {}", t.latency),
                );
            }
        }
        for f in crate::pipeline::FunctionUnit::ALL {
            let (name, t) = (f.name(), rs.function_unit(f));
            for (key, v, lo, hi) in [
                ("lanes", t.lanes, 1, 1024),
                ("interval", t.interval, 1, 1024),
                ("latency", t.latency, 0, 100_000),
            ] {
                if !(lo..=hi).contains(&v) {
                    return err(
                        &format!("units.root_solver.{name}.{key}"),
                        format!("must be in {lo}..={hi}, got {v}"),
                    );
                }
            }
        }
        // The CORDIC unit's latency follows from its register stages and output register.
        let cordic = self.function_units.atan2;
        if rs.atan2.latency < cordic.stages() + 1 {
            return err(
                "units.root_solver.atan2.latency",
                format!(
                    "{} is below the unit's {} register stages ({} iterations, {} per stage) \
                     and its output register",
                    rs.atan2.latency,
                    cordic.stages(),
                    cordic.iterations,
                    cordic.stage_iterations
                ),
            );
        }
        if !(1..=65_536).contains(&self.fifos.width) {
            return err(
                "fifos.width",
                format!("must be in 1..=65536 bits, got {}", self.fifos.width),
            );
        }
        let m = &self.memory;
        if !(m.bytes_per_cycle.is_finite()
            && (1.0 / 1024.0..=65_536.0).contains(&m.bytes_per_cycle))
        {
            return err(
                "memory.bytes_per_cycle",
                format!(
                    "must be a number in 1/1024..=65536, got {}",
                    m.bytes_per_cycle
                ),
            );
        }
        if m.latency > 1_000_000 {
            return err(
                "memory.latency",
                format!("must be at most 1000000, got {}", m.latency),
            );
        }
        if !(1..=1024).contains(&m.pixel_bytes) {
            return err(
                "memory.pixel_bytes",
                format!("must be in 1..=1024, got {}", m.pixel_bytes),
            );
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
            stack_depth: self.timing.stack_depth,
            discipline: self.timing.discipline,
            units: self.units,
            fifos: self.fifos,
            memory: self.memory,
            coef_bits: self.formats.coefficient.bits as u32,
            pert_bits: self.formats.perturbation.bits as u32,
            field_bits: self.formats.field.bits as u32,
        }
    }

    /// The configuration as TOML text (for reports and vector manifests).
    pub fn to_toml(&self) -> String {
        toml::to_string(self).unwrap_or_default()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_cordic_units_latency_covers_its_register_stages() {
        let mut c = HwConfig::default_config();
        let p = Path::new("t.toml");
        // The default: 40 rotations, 8 per stage: 6 register stages and the output's.
        assert_eq!(c.function_units.atan2.stages(), 6);
        assert_eq!(c.units.root_solver.atan2.latency, 7);
        c.units.root_solver.atan2.latency = 6;
        let e = c.validate(p).unwrap_err().to_string();
        assert!(e.contains("units.root_solver.atan2.latency"), "{e}");
        // A combinational datapath needs only the output register.
        c.function_units.atan2.stage_iterations = 0;
        c.units.root_solver.atan2.latency = 1;
        assert!(c.validate(p).is_ok());
    }
}
