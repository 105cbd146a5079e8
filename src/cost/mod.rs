//! The hardware cost model: area in NAND2-equivalent gates (GE) and the clock each unit's
//! pipelining allows, per unit, so sweeps weigh error against silicon and speed as well as
//! against cycles (docs/hardware.md §Error against run time, docs/exploration.md).
//!
//! Units with reference RTL (`hw_model/rtl`: the coefficient transformer, perturbation max
//! unit, envelope tester, binary-depth unit and the root solver's function units) are
//! priced by a model calibrated against Yosys ([`fit`]): per unit, area and logic depth
//! are sums of fitted terms in the instance's widths, rounding and overflow modes,
//! pipeline registers, tree and table sizes ([`crate::synth::Shape`]). The root solver
//! has no RTL: it is composed of its operators, adders and multipliers of the field format
//! (themselves calibrated, `fx_add` and `fx_mul`), plus its pipeline registers. FIFOs and
//! traversal contexts are storage bits. A unit's lanes multiply its area. The constants
//! live in `hw_model/cost.toml` (compiled in as [`DEFAULT_COST_TOML`]); only the units a
//! scene instantiates are priced. [`synthesized`] prices the same units from Yosys itself.

pub mod fit;
pub mod synthesized;

use crate::hw::HwConfig;
use crate::pipeline::{FunctionUnit, Instance, LinkId, UnitId};
use crate::synth::{Shape, Target};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::Path;

/// The bundled cost constants (the same text as `hw_model/cost.toml`).
pub const DEFAULT_COST_TOML: &str = include_str!("../../hw_model/cost.toml");

/// Gate delays a pipeline register adds to every stage (clock to output, setup).
pub const REGISTER_LEVELS: u32 = 3;

/// Area of the storage the RTL does not describe, in gates per bit.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Weights {
    /// One pipeline register bit of the root solver (a flip-flop with an enable).
    pub register_bit: f64,
    /// One bit of FIFO or context storage (a flip-flop with an enable and its share of
    /// the read multiplexer).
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

/// A unit without RTL (the root solver and its sub-units), per lane: its operators and
/// pipeline registers.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct UnitRecipe {
    /// The format of its operators and registers.
    pub datapath: DatapathName,
    /// Adders (and comparators, negators) of the datapath's format: `fx_add` each.
    pub adders: u32,
    /// Multipliers of the datapath's format: `fx_mul` each.
    pub multipliers: u32,
    /// Words per register stage (the top-level unit: per cycle of its latency).
    pub stage_words: u32,
}

/// A unit with RTL: its area (gates) and logic depth (gates on the longest path) as sums
/// of `coefficient × term`, a term being a product of [`Shape`] variables (`"w*sat"`).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Calibrated {
    /// Area terms, gates.
    pub area: BTreeMap<String, f64>,
    /// Logic-depth terms, gates on the longest path.
    pub depth: BTreeMap<String, f64>,
    /// How well the fit matched Yosys ([`fit::FitStats`]), as `convpipe synth --fit`
    /// recorded it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fit: Option<fit::FitStats>,
}

/// `Σ coefficient × term(shape)`.
pub fn evaluate(terms: &BTreeMap<String, f64>, shape: &Shape) -> f64 {
    terms.iter().map(|(t, c)| c * shape.term(t)).sum()
}

impl Calibrated {
    /// The predicted area of `shape`, gates.
    ///
    /// Never below 0: a fit's free constant can take the sum below 0 outside its design.
    pub fn area(&self, shape: &Shape) -> f64 {
        evaluate(&self.area, shape).max(0.0)
    }

    /// The predicted logic depth of `shape`, gates.
    pub fn depth(&self, shape: &Shape) -> f64 {
        evaluate(&self.depth, shape)
    }
}

/// Words per entry of a FIFO or context.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Storage {
    /// The format of the stored words.
    pub datapath: DatapathName,
    /// Words per entry.
    pub words: u32,
}

/// The whole cost model (`hw_model/cost.toml`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CostModel {
    /// Gates per storage bit.
    pub weights: Weights,
    /// Units with RTL, keyed by [`Target::name`] (`envelope_tester`, `root_solver.recip`,
    /// `fx_mul`).
    pub rtl: BTreeMap<String, Calibrated>,
    /// Units without RTL, keyed by the instance name (`root_solver`,
    /// `root_solver.field.arc`).
    pub unit: BTreeMap<String, UnitRecipe>,
    /// Keyed by the FIFO's name in `[fifos]`.
    pub fifo: BTreeMap<String, Storage>,
    /// The traversal contexts, per context.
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

    /// The calibration of `t`, if the model has one.
    pub fn calibrated(&self, t: Target) -> Option<&Calibrated> {
        self.rtl.get(t.name())
    }
}

impl Default for CostModel {
    fn default() -> Self {
        Self::bundled()
    }
}

/// Where a unit's area came from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum AreaSource {
    /// The calibrated model.
    Model,
    /// Yosys, on the unit's RTL.
    Synth,
    /// Composed of synthesized operators (a unit without RTL).
    Composed,
}

impl AreaSource {
    /// The name in reports and the CSV.
    pub fn name(self) -> &'static str {
        match self {
            AreaSource::Model => "model",
            AreaSource::Synth => "synth",
            AreaSource::Composed => "composed",
        }
    }
}

/// One priced unit (or FIFO, or the contexts).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct UnitCost {
    /// The instance (`envelope_tester`), `fifo.<link>` or `contexts`.
    pub name: String,
    /// Copies of its datapath.
    pub lanes: u32,
    /// Word width it was priced at.
    pub width: u32,
    /// Area of one lane, gates.
    pub area: f64,
    /// `lanes × area`.
    pub total: f64,
    /// Gates on its longest register-to-register path before pipelining; `None` for
    /// storage and for the root solver's sub-units (counted in the root solver's).
    pub logic_depth: Option<f64>,
    /// Pipeline stages that depth is spread over.
    pub stages: u32,
    /// Where its area came from.
    pub source: AreaSource,
}

/// The highest clock one unit's pipelining allows.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct UnitClock {
    /// The unit's instance name.
    pub name: String,
    /// Gates on its longest path before pipelining.
    pub logic_depth: f64,
    /// Pipeline stages that depth is spread over.
    pub stages: u32,
    /// `ceil(logic_depth / stages)`, plus [`REGISTER_LEVELS`].
    pub levels: u32,
    /// The highest clock, `1e6 / (levels × gate_delay_ps)` MHz.
    pub fmax_mhz: f64,
}

/// The achievable clock: the slowest unit's.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Clock {
    /// `timing.gate_delay_ps`.
    pub gate_delay_ps: f64,
    /// The lowest unit clock (`None` when no unit has a logic depth).
    pub fmax_mhz: Option<f64>,
    /// The unit that sets it.
    pub limit: Option<String>,
    /// Every unit with a logic depth.
    pub units: Vec<UnitClock>,
}

impl Clock {
    /// The clock of `units` at `gate_delay_ps` per gate.
    pub fn of(units: &[UnitCost], gate_delay_ps: f64) -> Clock {
        let clocks: Vec<UnitClock> = units
            .iter()
            .filter_map(|u| {
                let d = u.logic_depth?;
                let levels = (d.max(0.0) / u.stages.max(1) as f64).ceil() as u32 + REGISTER_LEVELS;
                Some(UnitClock {
                    name: u.name.clone(),
                    logic_depth: d,
                    stages: u.stages,
                    levels,
                    fmax_mhz: 1e6 / (levels as f64 * gate_delay_ps),
                })
            })
            .collect();
        let slowest = clocks
            .iter()
            .min_by(|a, b| a.fmax_mhz.total_cmp(&b.fmax_mhz));
        Clock {
            gate_delay_ps,
            fmax_mhz: slowest.map(|c| c.fmax_mhz),
            limit: slowest.map(|c| c.name.clone()),
            units: clocks,
        }
    }

    /// One line: the clock, and what sets it.
    pub fn summary(&self) -> String {
        match (
            &self.fmax_mhz,
            self.units
                .iter()
                .find(|u| Some(&u.name) == self.limit.as_ref()),
        ) {
            (Some(f), Some(u)) => format!(
                "{f:.0} MHz (limited by {}: {:.0} gate levels over {} stage(s), {} per stage with the register, at {} ps a gate)",
                u.name, u.logic_depth, u.stages, u.levels, self.gate_delay_ps
            ),
            _ => "unknown (no unit with a logic depth)".into(),
        }
    }
}

/// The cost of one configuration on one scene.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct CostReport {
    /// Gates over every priced item.
    pub total: f64,
    /// In the order the units were given, then FIFOs, then contexts.
    pub per_unit: Vec<UnitCost>,
    /// Instantiated units the cost model has no recipe for (priced 0).
    pub unpriced: Vec<String>,
    /// The clock the units' logic depths allow.
    pub clock: Clock,
    /// [`AreaSource::Synth`] when every unit with RTL was synthesized, else
    /// [`AreaSource::Model`].
    pub source: AreaSource,
}

/// What a pricing reads for a unit with RTL: its area, its logic depth and where they came
/// from.
pub type Priced = (f64, f64, AreaSource);

/// The target that implements `inst`, when it has RTL.
pub fn target_of(inst: Instance) -> Option<Target> {
    Some(match inst {
        Instance::Unit(UnitId::CoefficientTransformer) => Target::CoefficientTransformer,
        Instance::Unit(UnitId::PerturbationMax) => Target::PerturbationMax,
        Instance::Unit(UnitId::EnvelopeTester) => Target::EnvelopeTester,
        Instance::Unit(UnitId::BinaryDepth) => Target::BinaryDepth,
        Instance::Function(FunctionUnit::Recip) => Target::Recip,
        Instance::Function(FunctionUnit::Sqrt) => Target::Sqrt,
        Instance::Function(FunctionUnit::Atan2) => Target::Atan2,
        _ => return None,
    })
}

/// [`estimate_with`] the bundled constants.
pub fn estimate(cfg: &HwConfig, units: &[Instance], nodes: usize) -> CostReport {
    estimate_with(&CostModel::bundled(), cfg, units, nodes)
}

/// Price the instantiated `units` (as [`crate::hw::instantiated_units`] gives them) of
/// `cfg` by the model, for shells of at most `nodes` tree nodes.
pub fn estimate_with(
    model: &CostModel,
    cfg: &HwConfig,
    units: &[Instance],
    nodes: usize,
) -> CostReport {
    let r: Result<CostReport, std::convert::Infallible> =
        price(model, cfg, units, nodes, &mut |shape: &Shape| {
            Ok(model
                .calibrated(shape.target)
                .map(|c| (c.area(shape), c.depth(shape), AreaSource::Model)))
        });
    match r {
        Ok(r) => r,
        Err(e) => match e {},
    }
}

fn width_of(cfg: &HwConfig, d: DatapathName) -> u32 {
    match d {
        DatapathName::Coefficient => cfg.formats.coefficient.bits as u32,
        DatapathName::Field => cfg.formats.field.bits as u32,
    }
}

/// Price `units` with `rtl` giving each RTL target's area and depth (`None`: unpriced):
/// the model's, or Yosys's ([`synthesized`]). Composed units take their operators from it
/// too.
pub fn price<E>(
    model: &CostModel,
    cfg: &HwConfig,
    units: &[Instance],
    nodes: usize,
    rtl: &mut dyn FnMut(&Shape) -> Result<Option<Priced>, E>,
) -> Result<CostReport, E> {
    let w = &model.weights;
    let mut per_unit = Vec::new();
    let mut unpriced = Vec::new();
    let mut all_synth = true;
    let mut any_rtl = false;
    // The root solver's operators, priced once.
    let mut ops: Option<Option<(Priced, Priced)>> = None;
    for &inst in units {
        let name = inst.name();
        let lanes = cfg.units.get(inst.unit()).lanes;
        if let Some(t) = target_of(inst) {
            let shape = Shape::of(t, cfg, nodes);
            match rtl(&shape)? {
                Some((area, depth, source)) => {
                    any_rtl = true;
                    all_synth &= source == AreaSource::Synth;
                    per_unit.push(UnitCost {
                        name,
                        lanes,
                        width: shape.width(),
                        area,
                        total: lanes as f64 * area,
                        logic_depth: Some(depth),
                        stages: shape.stages,
                        source,
                    });
                }
                None => unpriced.push(name),
            }
            continue;
        }
        let Some(r) = model.unit.get(name.as_str()) else {
            unpriced.push(name);
            continue;
        };
        if ops.is_none() {
            let add = rtl(&Shape::of(Target::Add, cfg, nodes))?;
            let mul = rtl(&Shape::of(Target::Mul, cfg, nodes))?;
            ops = Some(add.zip(mul));
        }
        let Some(Some((add, mul))) = ops else {
            unpriced.push(name);
            continue;
        };
        any_rtl = true;
        let composed = add.2 == AreaSource::Synth && mul.2 == AreaSource::Synth;
        all_synth &= composed;
        let bits = width_of(cfg, r.datapath);
        let top = matches!(inst, Instance::Unit(_));
        let stages = if top {
            cfg.units.get(inst.unit()).latency.max(1)
        } else {
            1
        };
        let area = r.adders as f64 * add.0
            + r.multipliers as f64 * mul.0
            + r.stage_words as f64 * bits as f64 * stages as f64 * w.register_bit;
        per_unit.push(UnitCost {
            name,
            lanes,
            width: bits,
            area,
            total: lanes as f64 * area,
            // Every operator of the root solver gets a stage of its own at least: its
            // deepest operator sets its clock.
            logic_depth: top.then_some(add.1.max(mul.1)),
            stages: 1,
            source: if composed {
                AreaSource::Composed
            } else {
                AreaSource::Model
            },
        });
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
        let bits = width_of(cfg, s.datapath);
        let area = cfg.fifos.get(link) as f64 * s.words as f64 * bits as f64 * w.fifo_bit;
        per_unit.push(storage(&format!("fifo.{name}"), bits, area));
    }
    let c = &model.contexts;
    let bits = width_of(cfg, c.datapath);
    let area = cfg.timing.contexts as f64 * c.words as f64 * bits as f64 * w.fifo_bit;
    per_unit.push(storage("contexts", bits, area));
    let clock = Clock::of(&per_unit, cfg.timing.gate_delay_ps);
    Ok(CostReport {
        total: per_unit.iter().map(|u| u.total).sum(),
        per_unit,
        unpriced,
        clock,
        source: if any_rtl && all_synth {
            AreaSource::Synth
        } else {
            AreaSource::Model
        },
    })
}

fn storage(name: &str, bits: u32, area: f64) -> UnitCost {
    UnitCost {
        name: name.to_string(),
        lanes: 1,
        width: bits,
        area,
        total: area,
        logic_depth: None,
        stages: 1,
        source: AreaSource::Model,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn all_units() -> Vec<Instance> {
        let mut v: Vec<Instance> = UnitId::ALL.map(Instance::Unit).to_vec();
        v.extend(crate::field::Kind::ALL.map(Instance::Field));
        v.push(Instance::Polynomial);
        v.extend(FunctionUnit::ALL.map(Instance::Function));
        v
    }

    #[test]
    fn every_unit_the_hardware_can_instantiate_has_a_recipe() {
        let r = estimate(&HwConfig::default_config(), &all_units(), 4);
        assert!(r.unpriced.is_empty(), "{:?}", r.unpriced);
        assert!(r.per_unit.iter().all(|u| u.total > 0.0), "{:?}", r.per_unit);
        let sum: f64 = r.per_unit.iter().map(|u| u.total).sum();
        assert_eq!(r.total, sum);
        assert_eq!(r.source, AreaSource::Model);
        // Every unit with RTL and the root solver have a clock.
        for u in [
            "coefficient_transformer",
            "binary_depth",
            "root_solver",
            "root_solver.recip",
        ] {
            assert!(r.clock.units.iter().any(|c| c.name == u), "{u}");
        }
        let f = r.clock.fmax_mhz.unwrap();
        assert!(r.clock.units.iter().all(|c| c.fmax_mhz >= f));
    }

    #[test]
    fn only_instantiated_units_count() {
        let cfg = HwConfig::default_config();
        let all = estimate(&cfg, &all_units(), 4);
        let some: Vec<Instance> = all_units()
            .into_iter()
            .filter(|u| {
                *u != Instance::Unit(UnitId::PerturbationMax)
                    && *u != Instance::Field(crate::field::Kind::Triangle)
            })
            .collect();
        let fewer = estimate(&cfg, &some, 1);
        assert!(fewer.total < all.total);
        assert!(!fewer.per_unit.iter().any(|u| u.name == "perturbation_max"));
        assert!(!fewer.per_unit.iter().any(|u| u.name == "fifo.pmu_to_et"));
    }

    #[test]
    fn wider_words_more_lanes_and_saturation_cost_more() {
        let base = HwConfig::default_config();
        let units = all_units();
        let c0 = estimate(&base, &units, 1).total;
        let mut narrow = base.clone();
        narrow.formats.field.bits -= 8;
        assert!(estimate(&narrow, &units, 1).total < c0);
        let mut lanes = base.clone();
        lanes.units.envelope_tester.lanes *= 2;
        let et = |c: &HwConfig| {
            estimate(c, &units, 1)
                .per_unit
                .into_iter()
                .find(|u| u.name == "envelope_tester")
                .unwrap()
                .total
        };
        assert_eq!(et(&lanes), 2.0 * et(&base));
        let mut wrap = base.clone();
        wrap.formats.coefficient.overflow = crate::arith::format::Overflow::Wrap;
        assert!(et(&wrap) < et(&base));
    }

    #[test]
    fn deeper_pipelines_allow_faster_clocks() {
        let mut cfg = HwConfig::default_config();
        let units = vec![Instance::Unit(UnitId::CoefficientTransformer)];
        let fmax = |c: &HwConfig| estimate(c, &units, 1).clock.fmax_mhz.unwrap();
        cfg.units.coefficient_transformer.latency = 1;
        let one = fmax(&cfg);
        cfg.units.coefficient_transformer.latency = 4;
        assert!(fmax(&cfg) > one);
        cfg.timing.gate_delay_ps *= 2.0;
        let slow = fmax(&cfg);
        cfg.timing.gate_delay_ps /= 2.0;
        assert!((fmax(&cfg) - 2.0 * slow).abs() < 1e-9 * slow);
    }
}
