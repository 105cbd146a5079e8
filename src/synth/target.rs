//! What gets synthesized: each RTL top with the parameters a configuration gives it, and
//! the variables the calibrated cost model reads for the same instance.
//!
//! One function, [`Shape::of`], turns a configuration into both, so the model and Yosys
//! always describe the same hardware: formats as `W`/`FRAC`/`SIGNED`/`ROUND`/`OVERFLOW`
//! (and the second format's prefixed copies), the pipeline registers of the handshake
//! shell (`LATENCY`, `INTERVAL`), tree sizes, depth levels and function-unit tables.

use crate::arith::datapath::Datapath;
use crate::arith::format::{Format, Overflow, Round};
use crate::hw::HwConfig;
use std::collections::BTreeMap;

/// An RTL top that `convpipe synth` runs through Yosys: a pipeline unit, a function unit
/// of the root solver, or a datapath operator the root solver is composed of.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Target {
    /// `units/coefficient_transformer.v`: one child of one quadric per beat.
    CoefficientTransformer,
    /// `units/perturbation_max.v`: a sequential walk over one shell's tree.
    PerturbationMax,
    /// `units/envelope_tester.v`.
    EnvelopeTester,
    /// `units/binary_depth.v`: a sequential depth search with a stack.
    BinaryDepth,
    /// `funits/recip_unit.v`.
    Recip,
    /// `funits/sqrt_unit.v`.
    Sqrt,
    /// `funits/atan2_unit.v`.
    Atan2,
    /// `lib/fx_add.v` at the field format: the root solver's adder.
    Add,
    /// `lib/fx_mul.v` at the field format: the root solver's multiplier.
    Mul,
}

impl Target {
    /// Every target, pipeline units first.
    pub const ALL: [Target; 9] = [
        Target::CoefficientTransformer,
        Target::PerturbationMax,
        Target::EnvelopeTester,
        Target::BinaryDepth,
        Target::Recip,
        Target::Sqrt,
        Target::Atan2,
        Target::Add,
        Target::Mul,
    ];

    /// The name in reports, `--units` and `hw_model/cost.toml`: the instance name of the
    /// unit it implements (`root_solver.recip` for a function unit) or `fx_add`/`fx_mul`.
    pub const fn name(self) -> &'static str {
        match self {
            Target::CoefficientTransformer => "coefficient_transformer",
            Target::PerturbationMax => "perturbation_max",
            Target::EnvelopeTester => "envelope_tester",
            Target::BinaryDepth => "binary_depth",
            Target::Recip => "root_solver.recip",
            Target::Sqrt => "root_solver.sqrt",
            Target::Atan2 => "root_solver.atan2",
            Target::Add => "fx_add",
            Target::Mul => "fx_mul",
        }
    }

    /// The target named `s`.
    pub fn from_name(s: &str) -> Option<Target> {
        Target::ALL.into_iter().find(|t| t.name() == s)
    }

    /// The Verilog module at the top.
    pub const fn top(self) -> &'static str {
        match self {
            Target::CoefficientTransformer => "coefficient_transformer",
            Target::PerturbationMax => "perturbation_max",
            Target::EnvelopeTester => "envelope_tester",
            Target::BinaryDepth => "binary_depth",
            Target::Recip => "recip_unit",
            Target::Sqrt => "sqrt_unit",
            Target::Atan2 => "atan2_unit",
            Target::Add => "fx_add",
            Target::Mul => "fx_mul",
        }
    }

    /// The files (under `hw_model/rtl/`) the top is built from, besides `lib/fx_ops.vh`.
    pub fn sources(self) -> &'static [&'static str] {
        const LIB: [&str; 5] = [
            "lib/fx_requant.v",
            "lib/fx_cast.v",
            "lib/fx_mul.v",
            "lib/fx_add.v",
            "lib/pipe_shell.v",
        ];
        match self {
            Target::CoefficientTransformer => &[
                LIB[0],
                LIB[1],
                LIB[2],
                LIB[3],
                LIB[4],
                "units/coefficient_transformer_dp.v",
                "units/coefficient_transformer.v",
            ],
            Target::EnvelopeTester => &[
                LIB[0],
                LIB[1],
                LIB[2],
                LIB[3],
                LIB[4],
                "units/envelope_bound.v",
                "units/envelope_tester_dp.v",
                "units/envelope_tester.v",
            ],
            Target::PerturbationMax => &[
                LIB[0],
                LIB[1],
                LIB[2],
                LIB[3],
                LIB[4],
                "units/envelope_bound.v",
                "units/perturbation_max.v",
            ],
            Target::BinaryDepth => &[
                LIB[0],
                LIB[1],
                LIB[2],
                LIB[3],
                LIB[4],
                "units/envelope_bound.v",
                "units/envelope_tester_dp.v",
                "units/perturbation_max.v",
                "units/depth_step.v",
                "units/renormalize.v",
                "units/binary_depth.v",
            ],
            Target::Recip => &[
                LIB[0],
                LIB[4],
                "funits/fx_requant_var.v",
                "funits/recip_unit.v",
            ],
            Target::Sqrt => &[
                LIB[0],
                LIB[4],
                "funits/fx_requant_var.v",
                "funits/sqrt_unit.v",
            ],
            Target::Atan2 => &[
                LIB[0],
                LIB[4],
                "funits/fx_requant_var.v",
                "funits/atan2_unit.v",
            ],
            Target::Add => &["lib/fx_requant.v", "lib/fx_add.v"],
            Target::Mul => &["lib/fx_requant.v", "lib/fx_mul.v"],
        }
    }

    /// Whether the top is a sequential FSM whose register-to-register path is one step of
    /// its walk (the configuration's latency is the timing model's, not the RTL's).
    pub const fn sequential(self) -> bool {
        matches!(self, Target::PerturbationMax | Target::BinaryDepth)
    }
}

/// The RTL's tree size for trees of at most `nodes` nodes (`hw_model/rtl/bench/tree.py`):
/// 1 for lone quadrics, else 4 or the next power of two, so scenes share builds.
pub fn tree_slots(nodes: usize) -> usize {
    if nodes <= 1 {
        1
    } else {
        nodes.next_power_of_two().max(4)
    }
}

/// Bits of the parent indices and of the levels input, as the vectors pack them
/// (`src/vectors/pack.rs`).
const PARENT_BITS: i64 = crate::vectors::pack::PARENT_BITS as i64;
const LEVEL_BITS: i64 = crate::vectors::pack::LEVEL_BITS as i64;

/// One instance to synthesize: the RTL parameters, the memory images it reads, and the
/// cost model's variables for it.
#[derive(Clone, Debug, PartialEq)]
pub struct Shape {
    /// The RTL top.
    pub target: Target,
    /// Verilog parameter → value, as `chparam` sets them.
    pub params: BTreeMap<String, i64>,
    /// Memory images the RTL reads with `$readmemh`: file name → text.
    pub memories: BTreeMap<String, String>,
    /// Model variables: `w` (word bits), `sat`, `rnd`, `conv` (its overflow and rounding),
    /// `p`, `psat`, `prnd`, `pconv` (the second format: perturbation, compare operand or
    /// output), `int` and `pint` (the formats' integer bits), `sh` (the shift between the
    /// coefficient and perturbation formats), `lat` (pipeline registers), `nodes`, `levels`, `pmu`, `renorm`, `iters`,
    /// `table` (ROM words), `cw` (the envelope compare's width), `nr1` and `nrf` (the
    /// first Newton–Raphson step, on a table word, and the full-width ones after it),
    /// and for the CORDIC unit
    /// `stages` (register stages), `siters` (rotations between two of them) and `comb`
    /// (1: a combinational datapath); see [`Shape::var`].
    pub vars: BTreeMap<&'static str, f64>,
    /// Pipeline stages the datapath's depth is spread over (retiming the shell's
    /// registers); 1 for a sequential FSM and a combinational operator.
    pub stages: u32,
}

fn round_code(r: Round) -> i64 {
    match r {
        Round::Trn => 0,
        Round::Rnd => 1,
        Round::RndConv => 2,
    }
}

/// `W`, `FRAC`, `SIGNED`, `ROUND`, `OVERFLOW` of `f`, each name prefixed.
fn format_params(p: &mut BTreeMap<String, i64>, prefix: &str, f: Format, round: bool) {
    p.insert(format!("{prefix}W"), f.bits as i64);
    p.insert(format!("{prefix}FRAC"), f.frac as i64);
    p.insert(format!("{prefix}SIGNED"), f.signed as i64);
    if round {
        p.insert(format!("{prefix}ROUND"), round_code(f.round));
        p.insert(
            format!("{prefix}OVERFLOW"),
            (f.overflow == Overflow::Sat) as i64,
        );
    }
}

fn format_vars(v: &mut BTreeMap<&'static str, f64>, second: bool, f: Format) {
    let (w, sat, rnd, conv) = if second {
        ("p", "psat", "prnd", "pconv")
    } else {
        ("w", "sat", "rnd", "conv")
    };
    v.insert(w, f.bits as f64);
    // Integer bits (bits - frac): how many high bits a saturating requantiser checks.
    v.insert(
        if second { "pint" } else { "int" },
        f.bits as f64 - f.frac as f64,
    );
    v.insert(sat, (f.overflow == Overflow::Sat) as u8 as f64);
    v.insert(rnd, (f.round == Round::Rnd) as u8 as f64);
    v.insert(conv, (f.round == Round::RndConv) as u8 as f64);
}

impl Shape {
    /// `target` as configuration `cfg` instantiates it, for shells of at most `nodes` tree
    /// nodes (the perturbation max and binary-depth units hold [`tree_slots`] of them).
    pub fn of(target: Target, cfg: &HwConfig, nodes: usize) -> Shape {
        let mut p = BTreeMap::new();
        let mut v = BTreeMap::new();
        let mut memories = BTreeMap::new();
        let coef = cfg.formats.coefficient;
        let pert = cfg.formats.perturbation;
        let field = cfg.formats.field;
        let shell = |p: &mut BTreeMap<String, i64>, v: &mut BTreeMap<_, _>, lat: u32, ii| {
            p.insert("LATENCY".into(), lat as i64);
            p.insert("INTERVAL".into(), ii as i64);
            v.insert("lat", lat as f64);
        };
        let slots = tree_slots(nodes);
        let stages;
        match target {
            Target::CoefficientTransformer => {
                format_params(&mut p, "", coef, true);
                format_vars(&mut v, false, coef);
                let t = cfg.units.coefficient_transformer;
                shell(&mut p, &mut v, t.latency, t.interval);
                stages = t.latency.max(1);
            }
            Target::EnvelopeTester => {
                format_params(&mut p, "", coef, true);
                format_params(&mut p, "R", pert, false);
                format_vars(&mut v, false, coef);
                format_vars(&mut v, true, pert);
                let sh = (coef.frac as i32 - pert.frac as i32).unsigned_abs();
                let cw = coef.bits.max(pert.bits) as u32 + sh + 2;
                v.insert("cw", cw as f64);
                let t = cfg.units.envelope_tester;
                shell(&mut p, &mut v, t.latency, t.interval);
                stages = t.latency.max(1);
            }
            Target::PerturbationMax | Target::BinaryDepth => {
                format_params(&mut p, "", coef, true);
                format_params(&mut p, "P", pert, true);
                format_vars(&mut v, false, coef);
                format_vars(&mut v, true, pert);
                // The perturbation max unit exists only for trees of two or more nodes.
                let slots = if target == Target::PerturbationMax {
                    slots.max(4)
                } else {
                    slots
                };
                p.insert("NMAX".into(), slots as i64);
                p.insert("NB".into(), (usize::BITS - slots.leading_zeros()) as i64);
                p.insert("PB".into(), PARENT_BITS);
                v.insert("nodes", slots as f64);
                v.insert("pmu", (slots > 1) as u8 as f64);
                // The shift of the cast from the coefficient into the perturbation format.
                v.insert("sh", (coef.frac as f64 - pert.frac as f64).abs());
                if target == Target::BinaryDepth {
                    p.insert("LEVELS".into(), cfg.depth.levels as i64);
                    p.insert("LB".into(), LEVEL_BITS);
                    p.insert("RENORM".into(), cfg.algorithm.renormalize as i64);
                    v.insert("levels", cfg.depth.levels as f64);
                    v.insert("renorm", cfg.algorithm.renormalize as u8 as f64);
                }
                stages = 1;
            }
            Target::Recip | Target::Sqrt | Target::Atan2 => {
                let fu = &cfg.function_units;
                let (out, iters) = match target {
                    Target::Recip => (fu.recip.out, fu.recip.iterations),
                    Target::Sqrt => (fu.sqrt.out, fu.sqrt.iterations),
                    _ => (fu.atan2.out, fu.atan2.iterations),
                };
                let out = out.unwrap_or(field);
                format_params(&mut p, "", field, true);
                format_params(&mut p, "O", out, true);
                format_vars(&mut v, false, field);
                format_vars(&mut v, true, out);
                p.insert("ITERATIONS".into(), iters as i64);
                v.insert("iters", iters as f64);
                // The first Newton-Raphson step multiplies by a table word (a few
                // significant bits: narrow products), every later one at the full 64 bits.
                v.insert("nr1", iters.min(1) as f64);
                v.insert("nrf", iters.saturating_sub(1) as f64);
                if target == Target::Atan2 {
                    // Register stages, and the rotations on the longest path between two.
                    let k = fu.atan2.stage_iterations;
                    p.insert("STAGE_ITERS".into(), k as i64);
                    v.insert("stages", fu.atan2.stages() as f64);
                    let seg = if k == 0 { iters } else { k.min(iters) };
                    v.insert("siters", seg as f64);
                    v.insert("comb", (k == 0) as u8 as f64);
                }
                let dp = Datapath::new("field", field, fu).expect("a validated configuration");
                let name = target.name();
                let vectors = match target {
                    Target::Recip => crate::vectors::funits::recip(name, dp, &[]),
                    Target::Sqrt => crate::vectors::funits::sqrt(name, dp, &[]),
                    _ => crate::vectors::funits::atan2(name, dp, &[]),
                };
                let mut rom_words = 0;
                for m in &vectors.memories {
                    // The RTL's default file names (`recip.table.mem.hex`, …), in the
                    // directory Yosys runs in.
                    let file = format!("{}.{}.mem.hex", &name["root_solver.".len()..], m.name);
                    p.insert(
                        format!("{}_WORDS", m.name.to_uppercase()),
                        m.rows.len() as i64,
                    );
                    memories.insert(file, m.hex());
                    if m.name == "table" {
                        let bits = match target {
                            Target::Recip => fu.recip.table_bits,
                            _ => fu.sqrt.table_bits,
                        };
                        p.insert("TABLE_BITS".into(), bits as i64);
                        rom_words = m.rows.len();
                    }
                }
                v.insert("table", rom_words as f64);
                shell(&mut p, &mut v, 1, 1);
                stages = 1;
            }
            Target::Add => {
                format_params(&mut p, "", field, true);
                p.remove("FRAC");
                p.remove("ROUND");
                format_vars(&mut v, false, field);
                stages = 1;
            }
            Target::Mul => {
                format_params(&mut p, "", field, true);
                format_vars(&mut v, false, field);
                stages = 1;
            }
        }
        v.insert("1", 1.0);
        Shape {
            target,
            params: p,
            memories,
            vars: v,
            stages,
        }
    }

    /// Model variable `name` (0 where the target has none).
    pub fn var(&self, name: &str) -> f64 {
        self.vars.get(name).copied().unwrap_or(0.0)
    }

    /// The value of a model term: a product of variables written `a*b*c` (`1` alone is
    /// the constant term).
    pub fn term(&self, term: &str) -> f64 {
        term.split('*').map(|v| self.var(v.trim())).product()
    }

    /// The word width it is priced at (`w`).
    pub fn width(&self) -> u32 {
        self.var("w") as u32
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parameters_follow_the_configuration() {
        let cfg = HwConfig::default_config();
        let ct = Shape::of(Target::CoefficientTransformer, &cfg, 1);
        assert_eq!(ct.params["W"], 48);
        assert_eq!(ct.params["FRAC"], 40);
        assert_eq!(ct.params["OVERFLOW"], 1);
        assert_eq!(ct.params["LATENCY"], 2);
        assert_eq!(ct.stages, 2);
        assert_eq!(ct.term("lat*w"), 96.0);
        assert_eq!(ct.term("1"), 1.0);
        let bdu = Shape::of(Target::BinaryDepth, &cfg, 3);
        assert_eq!(bdu.params["NMAX"], 4);
        assert_eq!(bdu.params["NB"], 3);
        assert_eq!(bdu.params["LEVELS"], 12);
        assert_eq!(bdu.stages, 1);
        assert_eq!(Shape::of(Target::BinaryDepth, &cfg, 1).params["NMAX"], 1);
        assert_eq!(
            Shape::of(Target::PerturbationMax, &cfg, 1).params["NMAX"],
            4
        );
        let recip = Shape::of(Target::Recip, &cfg, 1);
        assert_eq!(recip.params["TABLE_WORDS"], 256);
        assert_eq!(recip.params["ITERATIONS"], 2);
        assert!(recip.memories.contains_key("recip.table.mem.hex"));
        let atan2 = Shape::of(Target::Atan2, &cfg, 1);
        assert_eq!(atan2.params["ANGLES_WORDS"], 40);
        assert_eq!(atan2.params["CONSTS_WORDS"], 2);
        // 40 rotations, 8 per register stage: a stage after the pre-rotation and 5 more.
        assert_eq!(atan2.params["STAGE_ITERS"], 8);
        assert_eq!(atan2.var("stages"), 6.0);
        assert_eq!(atan2.var("siters"), 8.0);
        assert_eq!((recip.var("nr1"), recip.var("nrf")), (1.0, 1.0));
        assert_eq!(Shape::of(Target::Add, &cfg, 1).params.len(), 3);
        for t in Target::ALL {
            assert_eq!(Target::from_name(t.name()), Some(t));
            for s in t.sources() {
                assert!(
                    super::super::rtl::SOURCES.iter().any(|r| r.path == *s),
                    "{s}"
                );
            }
        }
        assert_eq!(tree_slots(5), 8);
        assert_eq!(tree_slots(2), 4);
    }
}
