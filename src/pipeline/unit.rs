//! The pipeline's units, their sub-units and the links between them, by their contract
//! names (docs/hardware.md §Units). Code speaks of them by these types; a name as a
//! string appears only where one is printed or parsed.

use crate::field::Kind;
use std::fmt;

/// One of the five pipeline units, in pipeline order.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum UnitId {
    /// Eq. (9): a tile's quadrics over its four children.
    CoefficientTransformer,
    /// Eq. (12): the bound of a shell's perturbations over a box.
    PerturbationMax,
    /// Eqs. (10)–(11): which shells a box is outside of.
    EnvelopeTester,
    /// The depth search below a pixel: each live shell's depth interval.
    BinaryDepth,
    /// Along a pixel's ray: piecewise polynomials and their first root.
    RootSolver,
}

impl UnitId {
    /// All units, in pipeline order.
    pub const ALL: [UnitId; 5] = [
        UnitId::CoefficientTransformer,
        UnitId::PerturbationMax,
        UnitId::EnvelopeTester,
        UnitId::BinaryDepth,
        UnitId::RootSolver,
    ];

    /// The contract name, which also names configuration keys and files.
    pub const fn name(self) -> &'static str {
        match self {
            UnitId::CoefficientTransformer => "coefficient_transformer",
            UnitId::PerturbationMax => "perturbation_max",
            UnitId::EnvelopeTester => "envelope_tester",
            UnitId::BinaryDepth => "binary_depth",
            UnitId::RootSolver => "root_solver",
        }
    }

    /// The unit of a contract name.
    pub fn from_name(s: &str) -> Option<UnitId> {
        UnitId::ALL.into_iter().find(|u| u.name() == s)
    }

    /// Its place in pipeline order (an index into [`UnitId::ALL`]).
    pub const fn index(self) -> usize {
        self as usize
    }

    /// The link it takes its items from: an empty one starves it. In a pipeline without
    /// the perturbation max unit (`has_pmu` false) the envelope tester reads the
    /// coefficient transformer's link.
    pub const fn input_link(self, has_pmu: bool) -> LinkId {
        match self {
            UnitId::CoefficientTransformer => LinkId::CtxToCt,
            UnitId::PerturbationMax => LinkId::CtToPmu,
            UnitId::EnvelopeTester if has_pmu => LinkId::PmuToEt,
            UnitId::EnvelopeTester => LinkId::CtToPmu,
            UnitId::BinaryDepth => LinkId::EtToBdu,
            UnitId::RootSolver => LinkId::BduToRs,
        }
    }

    /// The link it delivers into: a full one stalls it (the envelope tester's surviving
    /// tiles go back to the contexts' stacks, which never fill).
    pub const fn output_link(self) -> LinkId {
        match self {
            UnitId::CoefficientTransformer => LinkId::CtToPmu,
            UnitId::PerturbationMax => LinkId::PmuToEt,
            UnitId::EnvelopeTester => LinkId::EtToBdu,
            UnitId::BinaryDepth => LinkId::BduToRs,
            UnitId::RootSolver => LinkId::RsToFb,
        }
    }
}

impl fmt::Display for UnitId {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl serde::Serialize for UnitId {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(self.name())
    }
}

/// A function unit of the field datapath (docs/fixed-point.md), in the order reports
/// list them (by name).
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum FunctionUnit {
    /// `atan2(y, x)` by CORDIC.
    Atan2,
    /// `1/x` (and division `a · recip(b)`).
    Recip,
    /// `sqrt(x)` and `1/sqrt(x)`.
    Sqrt,
}

impl FunctionUnit {
    /// All function units.
    pub const ALL: [FunctionUnit; 3] =
        [FunctionUnit::Atan2, FunctionUnit::Recip, FunctionUnit::Sqrt];

    /// The name under the root solver (`root_solver.<name>`) and in `[function_units]`.
    pub const fn name(self) -> &'static str {
        match self {
            FunctionUnit::Recip => "recip",
            FunctionUnit::Sqrt => "sqrt",
            FunctionUnit::Atan2 => "atan2",
        }
    }

    /// The function units a primitive kind's closed form uses.
    pub fn used_by(kind: Kind) -> &'static [FunctionUnit] {
        match kind {
            Kind::Point | Kind::Plane => &[FunctionUnit::Recip],
            Kind::Segment | Kind::Arc | Kind::Triangle => {
                &[FunctionUnit::Recip, FunctionUnit::Sqrt, FunctionUnit::Atan2]
            }
        }
    }
}

/// A stage of the root solver's polynomial datapath ([`Instance::Polynomial`]) that an
/// RTL team builds and tests on its own: named `root_solver.polynomial.<stage>`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Stage {
    /// A piece's end values (`p`, `dp/dt` at both ends) into Bernstein control points of
    /// `p - T`.
    Bernstein,
    /// One de Casteljau halving of a cubic's control points.
    Split,
    /// The first root of a cubic on its piece: the root checks and halvings.
    Isolate,
}

impl Stage {
    /// All stages, in datapath order.
    pub const ALL: [Stage; 3] = [Stage::Bernstein, Stage::Split, Stage::Isolate];

    /// The name under `root_solver.polynomial.`.
    pub const fn name(self) -> &'static str {
        match self {
            Stage::Bernstein => "bernstein",
            Stage::Split => "split",
            Stage::Isolate => "isolate",
        }
    }
}

impl FunctionUnit {
    /// The function unit of a name under `root_solver.`; `cordic` is the arctangent unit's
    /// other name (CORDIC is how it computes).
    pub fn from_name(s: &str) -> Option<FunctionUnit> {
        if s == "cordic" {
            return Some(FunctionUnit::Atan2);
        }
        FunctionUnit::ALL.into_iter().find(|f| f.name() == s)
    }
}

/// As its name, so that reports and traces key on what they print.
impl serde::Serialize for FunctionUnit {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(self.name())
    }
}

/// A unit or a sub-unit a scene instantiates: the five units, and inside the root solver
/// the field evaluator of each primitive kind, the polynomial datapath and the function
/// units. Named `unit` or `unit.sub` (`root_solver.field.segment`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Instance {
    /// A pipeline unit.
    Unit(UnitId),
    /// The root solver's field evaluator of one primitive kind.
    Field(Kind),
    /// The root solver's polynomial datapath (pieces, Bernstein form, halvings).
    Polynomial,
    /// A function unit of the root solver's field datapath.
    Function(FunctionUnit),
}

impl Instance {
    /// The pipeline unit it is or lives in.
    pub fn unit(self) -> UnitId {
        match self {
            Instance::Unit(u) => u,
            _ => UnitId::RootSolver,
        }
    }

    /// The dotted name (`perturbation_max`, `root_solver.field.arc`, `root_solver.recip`).
    pub fn name(self) -> String {
        self.to_string()
    }

    /// The instance of a dotted name.
    pub fn from_name(s: &str) -> Option<Instance> {
        if let Some(u) = UnitId::from_name(s) {
            return Some(Instance::Unit(u));
        }
        let sub = s.strip_prefix("root_solver.")?;
        if sub == "polynomial" {
            return Some(Instance::Polynomial);
        }
        if let Some(k) = sub.strip_prefix("field.") {
            return Kind::ALL
                .into_iter()
                .find(|x| x.name() == k)
                .map(Instance::Field);
        }
        FunctionUnit::ALL
            .into_iter()
            .find(|f| f.name() == sub)
            .map(Instance::Function)
    }
}

impl fmt::Display for Instance {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Instance::Unit(u) => f.write_str(u.name()),
            Instance::Field(k) => write!(f, "root_solver.field.{}", k.name()),
            Instance::Polynomial => f.write_str("root_solver.polynomial"),
            Instance::Function(u) => write!(f, "root_solver.{}", u.name()),
        }
    }
}

impl serde::Serialize for Instance {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.collect_str(self)
    }
}

/// `units` as a comma-separated list of their names, for reports.
pub fn list(units: &[Instance]) -> String {
    let names: Vec<String> = units.iter().map(|u| u.name()).collect();
    names.join(", ")
}

/// A FIFO link between two parts of the pipeline, in pipeline order.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum LinkId {
    /// Traversal contexts → coefficient transformer.
    CtxToCt,
    /// Coefficient transformer → perturbation max unit (→ envelope tester without one).
    CtToPmu,
    /// Perturbation max unit → envelope tester.
    PmuToEt,
    /// Envelope tester → binary-depth unit (pixel leaves).
    EtToBdu,
    /// Binary-depth unit → root solver.
    BduToRs,
    /// Root solver → framebuffer.
    RsToFb,
}

impl LinkId {
    /// All links, in pipeline order.
    pub const ALL: [LinkId; 6] = [
        LinkId::CtxToCt,
        LinkId::CtToPmu,
        LinkId::PmuToEt,
        LinkId::EtToBdu,
        LinkId::BduToRs,
        LinkId::RsToFb,
    ];

    /// The configuration key under `[fifos]`.
    pub const fn name(self) -> &'static str {
        match self {
            LinkId::CtxToCt => "ctx_to_ct",
            LinkId::CtToPmu => "ct_to_pmu",
            LinkId::PmuToEt => "pmu_to_et",
            LinkId::EtToBdu => "et_to_bdu",
            LinkId::BduToRs => "bdu_to_rs",
            LinkId::RsToFb => "rs_to_fb",
        }
    }

    /// The name reports give it: without a perturbation max unit, the link after the
    /// coefficient transformer feeds the envelope tester (`ct_to_et`).
    pub const fn name_in(self, has_pmu: bool) -> &'static str {
        match self {
            LinkId::CtToPmu if !has_pmu => "ct_to_et",
            l => l.name(),
        }
    }

    /// Does the link exist in a pipeline with (`has_pmu`) or without the perturbation
    /// max unit?
    pub const fn exists(self, has_pmu: bool) -> bool {
        has_pmu || !matches!(self, LinkId::PmuToEt)
    }

    /// Its place in pipeline order.
    pub const fn index(self) -> usize {
        self as usize
    }

    /// What drains it: the unit at its far end, or `None` for `rs_to_fb` (the
    /// framebuffer).
    pub const fn consumer(self, has_pmu: bool) -> Option<UnitId> {
        match self {
            LinkId::CtxToCt => Some(UnitId::CoefficientTransformer),
            LinkId::CtToPmu if has_pmu => Some(UnitId::PerturbationMax),
            LinkId::CtToPmu | LinkId::PmuToEt => Some(UnitId::EnvelopeTester),
            LinkId::EtToBdu => Some(UnitId::BinaryDepth),
            LinkId::BduToRs => Some(UnitId::RootSolver),
            LinkId::RsToFb => None,
        }
    }

    /// What fills it: the unit at its near end, or `None` for `ctx_to_ct` (the
    /// traversal contexts).
    pub const fn producer(self) -> Option<UnitId> {
        match self {
            LinkId::CtxToCt => None,
            LinkId::CtToPmu => Some(UnitId::CoefficientTransformer),
            LinkId::PmuToEt => Some(UnitId::PerturbationMax),
            LinkId::EtToBdu => Some(UnitId::EnvelopeTester),
            LinkId::BduToRs => Some(UnitId::BinaryDepth),
            LinkId::RsToFb => Some(UnitId::RootSolver),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip() {
        for u in UnitId::ALL {
            assert_eq!(UnitId::from_name(u.name()), Some(u));
            assert_eq!(Instance::from_name(u.name()), Some(Instance::Unit(u)));
        }
        let mut all: Vec<Instance> = UnitId::ALL.map(Instance::Unit).to_vec();
        all.extend(Kind::ALL.map(Instance::Field));
        all.push(Instance::Polynomial);
        all.extend(FunctionUnit::ALL.map(Instance::Function));
        for i in all {
            assert_eq!(Instance::from_name(&i.name()), Some(i), "{i}");
        }
        assert_eq!(Instance::from_name("root_solver.field.cube"), None);
        assert_eq!(
            Instance::from_name("root_solver"),
            Some(Instance::Unit(UnitId::RootSolver))
        );
    }
}
