//! Pricing from Yosys: every unit with RTL synthesized at the configuration, the root
//! solver composed of its synthesized operators (`fx_add` and `fx_mul` of the field
//! format) and registers, FIFOs and contexts from the model; beside each, the calibrated
//! model's figure for the same instance. What `convpipe synth` reports and what `sweep
//! --cost synth` and `propose --cost synth` price with.

use super::{AreaSource, CostModel, CostReport, Priced, price};
use crate::Error;
use crate::hw::HwConfig;
use crate::pipeline::Instance;
use crate::synth::{Shape, Synthesized, Synthesizer, Target};
use serde::Serialize;
use std::collections::BTreeMap;
use std::path::Path;

/// Price `units` of `cfg` from Yosys (each distinct instance synthesized once by `synth`).
pub fn estimate(
    model: &CostModel,
    synth: &Synthesizer,
    cfg: &HwConfig,
    units: &[Instance],
    nodes: usize,
) -> Result<CostReport, Error> {
    price(model, cfg, units, nodes, &mut |shape: &Shape| {
        let r = synth.synthesize(shape)?;
        Ok(Some(priced(shape.target, &r)?))
    })
}

fn priced(t: Target, r: &Synthesized) -> Result<Priced, Error> {
    let area = r
        .netlist
        .area()
        .map_err(|m| Error::input(Path::new("yosys"), t.name(), m))?;
    Ok((area, r.netlist.logic_depth as f64, AreaSource::Synth))
}

/// One unit of a `convpipe synth` report.
#[derive(Clone, Debug, Serialize)]
pub struct UnitReport {
    /// The instance name (`envelope_tester`, `root_solver.recip`, `root_solver`, `fx_mul`).
    pub name: String,
    /// `synth` (its RTL), `composed` (of synthesized operators) or `model`.
    pub source: AreaSource,
    /// The RTL top and its parameters (absent for a composed unit).
    pub top: Option<String>,
    /// Its Verilog parameters, as `chparam` set them.
    pub params: BTreeMap<String, i64>,
    /// Cells by generic type.
    pub cells: BTreeMap<String, u64>,
    /// Cells in all.
    pub cell_count: u64,
    /// One lane, NAND2-equivalent gates.
    pub area: f64,
    /// The calibrated model's area for the same instance, gates.
    pub model_area: f64,
    /// `(model_area − area) / area`.
    pub model_error: f64,
    /// Copies of its datapath (`units.<unit>.lanes`).
    pub lanes: u32,
    /// `lanes × area`.
    pub total: f64,
    /// Flip-flop bits of one lane.
    pub registers: u64,
    /// Gates on the longest path (`ltp -noff`).
    pub logic_depth: Option<f64>,
    /// The model's logic depth.
    pub model_depth: Option<f64>,
    /// Pipeline stages its logic depth is spread over.
    pub stages: u32,
    /// The highest clock its pipelining allows at `timing.gate_delay_ps`.
    pub fmax_mhz: Option<f64>,
    /// Host seconds Yosys took (the original run's, for a cached result).
    pub seconds: f64,
    /// Read from the cache rather than synthesized now.
    pub cached: bool,
    /// What a composed unit is made of.
    pub note: Option<String>,
}

/// What `convpipe synth` prints and writes as JSON.
#[derive(Clone, Debug, Serialize)]
pub struct SynthReport {
    /// The configuration file reported.
    pub config_file: String,
    /// `yosys -V`.
    pub yosys: String,
    /// `timing.gate_delay_ps`.
    pub gate_delay_ps: f64,
    /// Every unit, then the root solver's operators.
    pub units: Vec<UnitReport>,
    /// Every unit above at its lanes, gates (operators not counted twice).
    pub total_area: f64,
    /// The cost model's figure for the same units, gates.
    pub model_total_area: f64,
    /// The achievable clock over the units reported.
    pub fmax_mhz: Option<f64>,
    /// The unit that sets the clock.
    pub limit: Option<String>,
}

/// What to synthesize for a report.
pub struct Request<'a> {
    /// The configuration.
    pub cfg: &'a HwConfig,
    /// Its file, for the report.
    pub cfg_source: &'a Path,
    /// The instances (as [`crate::hw::instantiated_units`] gives them).
    pub units: &'a [Instance],
    /// Operators reported on their own as well (`fx_add`, `fx_mul`).
    pub operators: &'a [Target],
    /// Nodes of the largest perturbation tree.
    pub nodes: usize,
    /// Yosys runs at once.
    pub jobs: usize,
}

/// Synthesize the request's units (and the operators of any composed unit;
/// `progress(done, total)` after each Yosys run) and report them beside the model.
pub fn report(
    model: &CostModel,
    synth: &Synthesizer,
    req: &Request,
    progress: impl Fn(usize, usize) + Sync,
) -> Result<SynthReport, Error> {
    let (cfg, units, nodes) = (req.cfg, req.units, req.nodes);
    // Every distinct target first, in parallel; pricing then reads them from memory.
    let mut targets: Vec<Target> = units.iter().filter_map(|&u| super::target_of(u)).collect();
    if units.iter().any(|u| super::target_of(*u).is_none()) {
        targets.extend([Target::Add, Target::Mul]);
    }
    targets.extend(req.operators);
    targets.sort();
    targets.dedup();
    let shapes: Vec<Shape> = targets.iter().map(|&t| Shape::of(t, cfg, nodes)).collect();
    let done = std::sync::atomic::AtomicUsize::new(0);
    let runs = crate::synth::parallel(
        req.jobs,
        shapes.len(),
        |i| synth.synthesize(&shapes[i]),
        || {
            let d = done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1;
            progress(d, shapes.len());
        },
    )?;
    let by_target: BTreeMap<Target, (&Shape, &Synthesized)> = targets
        .iter()
        .copied()
        .zip(shapes.iter().zip(&runs))
        .collect();
    let syn = estimate(model, synth, cfg, units, nodes)?;
    let est = super::estimate_with(model, cfg, units, nodes);
    let model_of = |name: &str| est.per_unit.iter().find(|u| u.name == name);
    let clock_of = |name: &str| {
        syn.clock
            .units
            .iter()
            .find(|c| c.name == name)
            .map(|c| c.fmax_mhz)
    };
    let mut out = Vec::new();
    for u in syn
        .per_unit
        .iter()
        .filter(|u| u.source != AreaSource::Model)
    {
        let m = model_of(&u.name);
        let model_area = m.map_or(0.0, |m| m.area);
        let mut r = UnitReport {
            name: u.name.clone(),
            source: u.source,
            top: None,
            params: BTreeMap::new(),
            cells: BTreeMap::new(),
            cell_count: 0,
            area: u.area,
            model_area,
            model_error: (model_area - u.area) / u.area.max(1e-9),
            lanes: u.lanes,
            total: u.total,
            registers: 0,
            logic_depth: u.logic_depth,
            model_depth: m.and_then(|m| m.logic_depth),
            stages: u.stages,
            fmax_mhz: clock_of(&u.name),
            seconds: 0.0,
            cached: true,
            note: None,
        };
        let inst = units.iter().find(|i| i.name() == u.name).copied();
        if let Some((shape, s)) = inst
            .and_then(super::target_of)
            .and_then(|t| by_target.get(&t))
        {
            r.top = Some(shape.target.top().to_string());
            r.params = shape.params.clone();
            r.cells = s.netlist.cells.clone();
            r.cell_count = s.netlist.cell_count();
            r.registers = s.netlist.registers();
            r.seconds = s.netlist.seconds;
            r.cached = s.cached;
        } else if let Some(rec) = model.unit.get(&u.name) {
            let bits = u.width as u64;
            let stages = if matches!(inst, Some(Instance::Unit(_))) {
                cfg.units.root_solver.latency.max(1) as u64
            } else {
                1
            };
            r.registers = rec.stage_words as u64 * bits * stages;
            r.note = Some(format!(
                "no RTL: composed of {} fx_add and {} fx_mul of the field format (synthesized) \
                 and {} register bits at {} gates each",
                rec.adders, rec.multipliers, r.registers, model.weights.register_bit
            ));
        }
        out.push(r);
    }
    // The operators the composed units are made of.
    for t in [Target::Add, Target::Mul] {
        if let Some((shape, s)) = by_target.get(&t) {
            let area = s
                .netlist
                .area()
                .map_err(|m| Error::input(Path::new("yosys"), t.name(), m))?;
            let c = model.calibrated(t);
            let model_area = c.map_or(0.0, |c| c.area(shape));
            out.push(UnitReport {
                name: t.name().to_string(),
                source: AreaSource::Synth,
                top: Some(t.top().to_string()),
                params: shape.params.clone(),
                cells: s.netlist.cells.clone(),
                cell_count: s.netlist.cell_count(),
                area,
                model_area,
                model_error: (model_area - area) / area.max(1e-9),
                lanes: 1,
                total: 0.0,
                registers: s.netlist.registers(),
                logic_depth: Some(s.netlist.logic_depth as f64),
                model_depth: c.map(|c| c.depth(shape)),
                stages: 1,
                fmax_mhz: None,
                seconds: s.netlist.seconds,
                cached: s.cached,
                note: Some("operator of the root solver (counted in the composed units)".into()),
            });
        }
    }
    let total_area = out.iter().map(|u| u.total).sum();
    let model_total_area = out
        .iter()
        .filter(|u| u.total > 0.0)
        .map(|u| u.lanes as f64 * u.model_area)
        .sum();
    Ok(SynthReport {
        config_file: req.cfg_source.display().to_string(),
        yosys: synth.yosys().version.clone(),
        gate_delay_ps: cfg.timing.gate_delay_ps,
        units: out,
        total_area,
        model_total_area,
        fmax_mhz: syn.clock.fmax_mhz,
        limit: syn.clock.limit.clone(),
    })
}

impl SynthReport {
    /// The table for the terminal.
    pub fn table(&self) -> String {
        let mut s = format!(
            "{:<26} {:<8} {:>5} {:>11} {:>11} {:>7} {:>8} {:>6} {:>6} {:>8} {:>8}\n",
            "unit",
            "source",
            "lanes",
            "area/lane",
            "model",
            "model%",
            "regs",
            "depth",
            "stages",
            "fmax",
            "yosys s"
        );
        for u in &self.units {
            s += &format!(
                "{:<26} {:<8} {:>5} {:>11.0} {:>11.0} {:>+6.1}% {:>8} {:>6} {:>6} {:>8} {:>8}\n",
                u.name,
                u.source.name(),
                u.lanes,
                u.area,
                u.model_area,
                100.0 * u.model_error,
                u.registers,
                u.logic_depth.map_or("-".into(), |d| format!("{d:.0}")),
                u.stages,
                u.fmax_mhz.map_or("-".into(), |f| format!("{f:.0}")),
                if u.top.is_some() {
                    format!("{:.1}{}", u.seconds, if u.cached { "*" } else { "" })
                } else {
                    "-".into()
                },
            );
        }
        s += &format!(
            "total (lanes included): {:.0} gates synthesized/composed, {:.0} by the model; \
             achievable clock {} at {} ps a gate{}\n",
            self.total_area,
            self.model_total_area,
            self.fmax_mhz
                .map_or("unknown".into(), |f| format!("{f:.0} MHz")),
            self.gate_delay_ps,
            self.limit
                .as_ref()
                .map_or(String::new(), |l| format!(" (limited by {l})")),
        );
        s += "area in NAND2-equivalent gates; * = from the cache (seconds of the original run)\n";
        for u in &self.units {
            if let Some(n) = &u.note
                && u.source == AreaSource::Composed
            {
                s += &format!("{}: {n}\n", u.name);
            }
        }
        s
    }
}
