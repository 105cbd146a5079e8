//! The hardware cost proxy: an area estimate per unit from its datapath widths, so sweeps
//! can weigh error against silicon as well as against cycles (docs/hardware.md
//! §Error against run time).
//!
//! Cost is counted in *adder-bit equivalents* (the area of one full adder): adders cost
//! their width, multipliers the product of their input widths, tables entries × word bits,
//! registers and FIFO storage bits × depth; a unit's lanes multiply it. The counts per unit
//! and the weights live in `hw_model/cost.toml` (compiled in as [`DEFAULT_COST_TOML`]);
//! only the units a scene instantiates are priced. It ranks configurations; it is not a
//! synthesis result.

use crate::arith::format::Format;
use crate::hw::HwConfig;
use crate::pipeline::{FunctionUnit, Instance, LinkId};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::Path;

/// The bundled cost constants (the same text as `hw_model/cost.toml`).
pub const DEFAULT_COST_TOML: &str = include_str!("../hw_model/cost.toml");

/// Area of one bit of each kind of cell, in adder-bit equivalents.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Weights {
    pub adder_bit: f64,
    pub multiplier_bit: f64,
    pub register_bit: f64,
    pub rom_bit: f64,
    pub fifo_bit: f64,
}

/// Which configured format a unit's words have.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum DatapathName {
    /// `formats.coefficient`.
    Coefficient,
    /// `formats.field`.
    Field,
}

/// One pipeline unit or sub-unit, per lane.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct UnitRecipe {
    pub datapath: DatapathName,
    /// Adders (and comparators, negators) of the datapath's width.
    pub adders: u32,
    /// Multipliers of the datapath's width squared.
    pub multipliers: u32,
    /// Words per register stage (top-level units: per cycle of latency).
    pub stage_words: u32,
}

/// One function unit of the root solver, per lane; iterations come from the configuration.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FunctionUnitRecipe {
    pub adders: u32,
    pub adders_per_iteration: u32,
    pub multipliers_per_iteration: u32,
    #[serde(default)]
    pub multipliers: u32,
    pub stage_words: u32,
}

/// Words per entry of a FIFO or context.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Storage {
    pub datapath: DatapathName,
    pub words: u32,
}

/// The whole cost model (`hw_model/cost.toml`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CostModel {
    pub weights: Weights,
    /// Keyed by the instantiated unit's name (`envelope_tester`, `root_solver.field.arc`).
    pub unit: BTreeMap<String, UnitRecipe>,
    /// `recip`, `sqrt`, `atan2`.
    pub function_unit: BTreeMap<String, FunctionUnitRecipe>,
    /// Keyed by the FIFO's name in `[fifos]`.
    pub fifo: BTreeMap<String, Storage>,
    pub contexts: Storage,
}

impl CostModel {
    /// Parse cost constants; `source` names the file in errors.
    pub fn parse(text: &str, source: &Path) -> Result<Self, crate::Error> {
        toml::from_str(text).map_err(|e| crate::scene::locate::toml_error(text, source, &e))
    }

    /// Read a cost file.
    pub fn load(path: &Path) -> Result<Self, crate::Error> {
        let text = std::fs::read_to_string(path).map_err(|e| crate::Error::io(path, e))?;
        Self::parse(&text, path)
    }

    /// The bundled constants.
    pub fn bundled() -> Self {
        Self::parse(DEFAULT_COST_TOML, Path::new("hw_model/cost.toml"))
            .expect("the bundled cost model is valid")
    }
}

impl Default for CostModel {
    fn default() -> Self {
        Self::bundled()
    }
}

/// One priced unit (or FIFO, or the contexts).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct UnitCost {
    pub name: String,
    /// Copies of its datapath.
    pub lanes: u32,
    /// Word width it was priced at.
    pub width: u32,
    /// Adders, multipliers, table and storage, per lane, in adder-bit equivalents.
    pub logic: f64,
    pub storage: f64,
    /// `lanes × (logic + storage)`.
    pub total: f64,
}

/// The cost of one configuration on one scene.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct CostReport {
    /// Adder-bit equivalents over every priced item.
    pub total: f64,
    /// In the order the units were given, then FIFOs, then contexts.
    pub per_unit: Vec<UnitCost>,
    /// Instantiated units the cost model has no recipe for (priced 0).
    pub unpriced: Vec<String>,
}

/// [`estimate_with`] the bundled constants.
pub fn estimate(cfg: &HwConfig, units: &[Instance]) -> CostReport {
    estimate_with(&CostModel::bundled(), cfg, units)
}

fn width_of(cfg: &HwConfig, d: DatapathName) -> Format {
    match d {
        DatapathName::Coefficient => cfg.formats.coefficient,
        DatapathName::Field => cfg.formats.field,
    }
}

/// Price the instantiated `units` (as [`crate::hw::instantiated_units`] gives them) of
/// `cfg`.
pub fn estimate_with(model: &CostModel, cfg: &HwConfig, units: &[Instance]) -> CostReport {
    let w = &model.weights;
    let mut per_unit = Vec::new();
    let mut unpriced = Vec::new();
    for &inst in units {
        let name = inst.name();
        let t = cfg.units.get(inst.unit());
        if let Some(r) = model.unit.get(name.as_str()) {
            let bits = width_of(cfg, r.datapath).bits as f64;
            let logic = r.adders as f64 * bits * w.adder_bit
                + r.multipliers as f64 * bits * bits * w.multiplier_bit;
            let stages = if matches!(inst, Instance::Unit(_)) {
                t.latency.max(1) as f64
            } else {
                1.0
            };
            let storage = r.stage_words as f64 * bits * stages * w.register_bit;
            per_unit.push(priced(&name, t.lanes, bits, logic, storage));
        } else if let Instance::Function(f) = inst
            && let Some(r) = model.function_unit.get(f.name())
        {
            let (logic, storage, bits) = function_unit(w, cfg, f, r);
            per_unit.push(priced(&name, t.lanes, bits, logic, storage));
        } else {
            unpriced.push(name);
        }
    }
    let has_pmu = crate::hw::has_pmu(units);
    for link in LinkId::ALL {
        if !link.exists(has_pmu) {
            continue;
        }
        let name = link.name();
        let Some(s) = model.fifo.get(name) else {
            unpriced.push(format!("fifo.{name}"));
            continue;
        };
        let bits = width_of(cfg, s.datapath).bits as f64;
        let storage = cfg.fifos.get(link) as f64 * s.words as f64 * bits * w.fifo_bit;
        per_unit.push(priced(&format!("fifo.{name}"), 1, bits, 0.0, storage));
    }
    let c = &model.contexts;
    let bits = width_of(cfg, c.datapath).bits as f64;
    let storage = cfg.timing.contexts as f64 * c.words as f64 * bits * w.fifo_bit;
    per_unit.push(priced("contexts", 1, bits, 0.0, storage));
    CostReport {
        total: per_unit.iter().map(|u| u.total).sum(),
        per_unit,
        unpriced,
    }
}

fn priced(name: &str, lanes: u32, bits: f64, logic: f64, storage: f64) -> UnitCost {
    UnitCost {
        name: name.to_string(),
        lanes,
        width: bits as u32,
        logic,
        storage,
        total: lanes as f64 * (logic + storage),
    }
}

/// A function unit's logic, storage and output width: the operand is in the field
/// datapath, the result in the unit's `out` format when one is set.
fn function_unit(
    w: &Weights,
    cfg: &HwConfig,
    which: FunctionUnit,
    r: &FunctionUnitRecipe,
) -> (f64, f64, f64) {
    let fu = &cfg.function_units;
    let input = cfg.formats.field.bits as f64;
    let (iterations, table_bits, out) = match which {
        FunctionUnit::Recip => {
            let tb = fu.recip.table_bits as u32;
            let rom = (1u64 << tb) as f64 * (tb + 5) as f64;
            (fu.recip.iterations as u32, rom, fu.recip.out)
        }
        FunctionUnit::Sqrt => {
            let tb = fu.sqrt.table_bits as u32;
            let rom = 0.75 * (1u64 << tb) as f64 * (tb + 5) as f64;
            (fu.sqrt.iterations as u32, rom, fu.sqrt.out)
        }
        FunctionUnit::Atan2 => {
            let it = fu.atan2.iterations as u32;
            let out_bits = fu.atan2.out.unwrap_or(cfg.formats.field).bits as f64;
            (it, it as f64 * out_bits, fu.atan2.out)
        }
    };
    let out = out.unwrap_or(cfg.formats.field).bits as f64;
    let adders = (r.adders + r.adders_per_iteration * iterations) as f64;
    let mults = (r.multipliers + r.multipliers_per_iteration * iterations) as f64;
    let logic = adders * out * w.adder_bit + mults * input * out * w.multiplier_bit;
    let storage = table_bits * w.rom_bit + r.stage_words as f64 * out * w.register_bit;
    (logic, storage, out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pipeline::UnitId;

    fn all_units() -> Vec<Instance> {
        let mut v: Vec<Instance> = UnitId::ALL.map(Instance::Unit).to_vec();
        v.extend(crate::field::Kind::ALL.map(Instance::Field));
        v.push(Instance::Polynomial);
        v.extend(FunctionUnit::ALL.map(Instance::Function));
        v
    }

    #[test]
    fn every_unit_the_hardware_can_instantiate_has_a_recipe() {
        let r = estimate(&HwConfig::default_config(), &all_units());
        assert!(r.unpriced.is_empty(), "{:?}", r.unpriced);
        assert!(r.per_unit.iter().all(|u| u.total > 0.0));
        let sum: f64 = r.per_unit.iter().map(|u| u.total).sum();
        assert_eq!(r.total, sum);
    }

    #[test]
    fn only_instantiated_units_count() {
        let cfg = HwConfig::default_config();
        let all = estimate(&cfg, &all_units());
        let some: Vec<Instance> = all_units()
            .into_iter()
            .filter(|u| {
                *u != Instance::Unit(UnitId::PerturbationMax)
                    && *u != Instance::Field(crate::field::Kind::Triangle)
            })
            .collect();
        let fewer = estimate(&cfg, &some);
        assert!(fewer.total < all.total);
        assert!(!fewer.per_unit.iter().any(|u| u.name == "perturbation_max"));
        assert!(!fewer.per_unit.iter().any(|u| u.name == "fifo.pmu_to_et"));
    }

    #[test]
    fn wider_words_and_more_lanes_cost_more_and_frac_alone_does_not() {
        let base = HwConfig::default_config();
        let units = all_units();
        let c0 = estimate(&base, &units).total;
        let mut wide = base.clone();
        wide.formats.field.bits += 4;
        assert!(estimate(&wide, &units).total > c0);
        let mut lanes = base.clone();
        lanes.units.envelope_tester.lanes *= 2;
        let et = |c: &HwConfig| {
            estimate(c, &units)
                .per_unit
                .into_iter()
                .find(|u| u.name == "envelope_tester")
                .unwrap()
                .total
        };
        assert_eq!(et(&lanes), 2.0 * et(&base));
        let mut frac = base.clone();
        frac.formats.coefficient.frac -= 3;
        assert_eq!(estimate(&frac, &units).total, c0);
    }

    #[test]
    fn multipliers_scale_with_the_product_of_widths() {
        let mut cfg = HwConfig::default_config();
        let units = vec![
            Instance::Unit(UnitId::RootSolver),
            Instance::Field(crate::field::Kind::Plane),
        ];
        let plane = |c: &HwConfig| {
            estimate(c, &units)
                .per_unit
                .into_iter()
                .find(|u| u.name == "root_solver.field.plane")
                .unwrap()
        };
        cfg.formats.field.bits = 16;
        let a = plane(&cfg);
        cfg.formats.field.bits = 32;
        let b = plane(&cfg);
        let m = CostModel::bundled();
        let r = &m.unit["root_solver.field.plane"];
        let logic = |bits: f64| {
            r.adders as f64 * bits * m.weights.adder_bit
                + r.multipliers as f64 * bits * bits * m.weights.multiplier_bit
        };
        assert_eq!(a.logic, logic(16.0));
        assert_eq!(b.logic, logic(32.0));
    }
}
