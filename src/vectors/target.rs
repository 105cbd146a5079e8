//! What a vector set can hold: the five pipeline units and the root solver's sub-units an
//! RTL team builds first — its function units, its field evaluator per primitive kind and
//! the stages of its polynomial datapath — by their contract names (`src/pipeline/unit.rs`).

use crate::field::Kind;
use crate::pipeline::{FunctionUnit, Instance, Stage, UnitId};
use std::fmt;

/// One unit or sub-unit with vectors of its own.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Target {
    /// A pipeline unit.
    Unit(UnitId),
    /// A function unit of the root solver's field datapath (`root_solver.recip`, …).
    Function(FunctionUnit),
    /// The root solver's field evaluator of one primitive kind (`root_solver.field.arc`).
    Field(Kind),
    /// A stage of the polynomial datapath (`root_solver.polynomial.split`).
    Stage(Stage),
}

impl Target {
    /// The dotted name, which also names the target's files.
    pub fn name(self) -> String {
        self.to_string()
    }

    /// The target of a name; `root_solver.cordic` is `root_solver.atan2`.
    pub fn from_name(s: &str) -> Option<Target> {
        if let Some(u) = UnitId::from_name(s) {
            return Some(Target::Unit(u));
        }
        let sub = s.strip_prefix("root_solver.")?;
        if let Some(st) = sub.strip_prefix("polynomial.") {
            return Stage::ALL
                .into_iter()
                .find(|x| x.name() == st)
                .map(Target::Stage);
        }
        if let Some(k) = sub.strip_prefix("field.") {
            return Kind::ALL
                .into_iter()
                .find(|x| x.name() == k)
                .map(Target::Field);
        }
        FunctionUnit::from_name(sub).map(Target::Function)
    }

    /// The targets of the units and sub-units `instantiated` (as `hw::instantiated_units`
    /// lists them), in the order a vector set lists them: pipeline units, then the root
    /// solver's function units, field evaluators and polynomial stages.
    pub fn of(instantiated: &[Instance]) -> Vec<Target> {
        let mut v: Vec<Target> = Vec::new();
        for i in instantiated {
            if let Instance::Unit(u) = i {
                v.push(Target::Unit(*u));
            }
        }
        for i in instantiated {
            if let Instance::Function(f) = i {
                v.push(Target::Function(*f));
            }
        }
        for i in instantiated {
            if let Instance::Field(k) = i {
                v.push(Target::Field(*k));
            }
        }
        if instantiated.contains(&Instance::Polynomial) {
            v.extend(Stage::ALL.map(Target::Stage));
        }
        v
    }

    /// Is it the root solver or inside it (its vectors come from the root solves)?
    pub fn in_root_solver(self) -> bool {
        !matches!(self, Target::Unit(u) if u != UnitId::RootSolver)
    }
}

impl fmt::Display for Target {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Target::Unit(u) => f.write_str(u.name()),
            Target::Function(u) => write!(f, "root_solver.{}", u.name()),
            Target::Field(k) => write!(f, "root_solver.field.{}", k.name()),
            Target::Stage(s) => write!(f, "root_solver.polynomial.{}", s.name()),
        }
    }
}

impl serde::Serialize for Target {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.collect_str(self)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip_and_cordic_is_the_arctangent() {
        let mut all: Vec<Target> = UnitId::ALL.map(Target::Unit).to_vec();
        all.extend(FunctionUnit::ALL.map(Target::Function));
        all.extend(Kind::ALL.map(Target::Field));
        all.extend(Stage::ALL.map(Target::Stage));
        for t in all {
            assert_eq!(Target::from_name(&t.name()), Some(t), "{t}");
        }
        assert_eq!(
            Target::from_name("root_solver.cordic"),
            Some(Target::Function(FunctionUnit::Atan2))
        );
        assert_eq!(Target::from_name("root_solver.polynomial"), None);
        assert_eq!(Target::from_name("root_solver.field.cube"), None);
    }
}
