//! `--vary KEY=LO..HI[:STEP]` and `--vary KEY=a,b,c`: which configuration entries a sweep
//! changes, addressed by their TOML path, and the cross product of their values.
//!
//! Keys resolve against the configuration's full TOML form (every default written out,
//! [`HwConfig::to_toml`]), so any entry can be varied whether the file spells it or not;
//! each point's table is parsed back by [`HwConfig::parse`], so a value the configuration
//! rejects is an error naming its key.

use crate::Error;
use crate::hw::HwConfig;
use std::path::{Path, PathBuf};
use toml::{Table, Value};

/// Ranges longer than this are refused (a typo such as a missing `:STEP` on a float range).
pub const MAX_VALUES: usize = 100_000;

/// One varied key and the values it takes, in sweep order.
#[derive(Clone, Debug, PartialEq)]
pub struct Vary {
    /// TOML path, e.g. `formats.coefficient.frac`.
    pub key: String,
    /// The values the key takes, in sweep order: `LO..HI[:STEP]` expanded (at most
    /// [`MAX_VALUES`]), or the list as given.
    pub values: Vec<Value>,
}

fn cli_err(arg: &str, msg: impl Into<String>) -> Error {
    Error::input(Path::new("<command line>"), format!("--vary {arg}"), msg)
}

/// One list item as a TOML value: a number, a boolean, or else a bare string.
fn parse_value(s: &str) -> Value {
    let s = s.trim();
    toml::from_str::<Table>(&format!("v = {s}"))
        .ok()
        .and_then(|mut t| t.remove("v"))
        .unwrap_or_else(|| Value::String(s.trim_matches('"').to_string()))
}

enum Num {
    Int(i64),
    Float(f64),
}

fn parse_num(s: &str) -> Option<Num> {
    let s = s.trim();
    if let Ok(i) = s.parse::<i64>() {
        return Some(Num::Int(i));
    }
    s.parse::<f64>()
        .ok()
        .filter(|f| f.is_finite())
        .map(Num::Float)
}

impl Vary {
    /// Parse `KEY=LO..HI[:STEP]` (inclusive of `HI`; step 1 by default) or `KEY=a,b,c`.
    pub fn parse(arg: &str) -> Result<Self, Error> {
        let (key, spec) = arg
            .split_once('=')
            .ok_or_else(|| cli_err(arg, "expected KEY=LO..HI[:STEP] or KEY=a,b,c"))?;
        let key = key.trim().to_string();
        if key.is_empty() || key.split('.').any(|p| p.trim().is_empty()) {
            return Err(cli_err(arg, "empty key"));
        }
        let values = if let Some((lo, rest)) = spec.split_once("..") {
            let (hi, step) = match rest.split_once(':') {
                Some((h, s)) => (h, Some(s)),
                None => (rest, None),
            };
            Self::range(arg, lo, hi, step)?
        } else {
            let v: Vec<Value> = spec.split(',').map(parse_value).collect();
            if spec.trim().is_empty()
                || v.iter()
                    .any(|x| matches!(x, Value::String(s) if s.is_empty()))
            {
                return Err(cli_err(arg, "empty value in the list"));
            }
            v
        };
        Ok(Vary { key, values })
    }

    fn range(arg: &str, lo: &str, hi: &str, step: Option<&str>) -> Result<Vec<Value>, Error> {
        let bad = |what: &str| cli_err(arg, format!("{what}: expected a number"));
        let lo_n = parse_num(lo).ok_or_else(|| bad("LO"))?;
        let hi_n = parse_num(hi).ok_or_else(|| bad("HI"))?;
        let step_n = match step {
            Some(s) => parse_num(s).ok_or_else(|| bad("STEP"))?,
            None => Num::Int(1),
        };
        let too_many = || cli_err(arg, format!("more than {MAX_VALUES} values"));
        match (lo_n, hi_n, step_n) {
            (Num::Int(a), Num::Int(b), Num::Int(s)) => {
                if s <= 0 {
                    return Err(cli_err(arg, "STEP must be > 0"));
                }
                if a > b {
                    return Err(cli_err(arg, "LO must be <= HI"));
                }
                let n = ((b as i128 - a as i128) / s as i128 + 1) as usize;
                if n > MAX_VALUES {
                    return Err(too_many());
                }
                Ok((0..n).map(|i| Value::Integer(a + i as i64 * s)).collect())
            }
            (a, b, s) => {
                let f = |n: Num| match n {
                    Num::Int(i) => i as f64,
                    Num::Float(x) => x,
                };
                let (a, b, s) = (f(a), f(b), f(s));
                if s <= 0.0 {
                    return Err(cli_err(arg, "STEP must be > 0"));
                }
                if a > b {
                    return Err(cli_err(arg, "LO must be <= HI"));
                }
                // Inclusive of HI up to rounding of the step.
                let n = ((b - a) / s + 1e-9).floor() + 1.0;
                if n > MAX_VALUES as f64 {
                    return Err(too_many());
                }
                Ok((0..n as usize)
                    .map(|i| Value::Float(tidy(a + i as f64 * s)))
                    .collect())
            }
        }
    }
}

/// `x` to 13 significant digits: `0.1 + 2 · 0.1` is 0.3, not 0.30000000000000004.
fn tidy(x: f64) -> f64 {
    format!("{x:.12e}").parse().unwrap_or(x)
}

/// The text a value is written as in CSV cells and point labels.
pub fn value_text(v: &Value) -> String {
    match v {
        Value::String(s) => s.clone(),
        other => other.to_string(),
    }
}

/// The leaf at `key` in `table`; the error names the key and what its parent holds.
fn leaf_mut<'t>(table: &'t mut Table, key: &str, source: &Path) -> Result<&'t mut Value, Error> {
    let parts: Vec<&str> = key.split('.').map(str::trim).collect();
    let mut t = table;
    for (i, p) in parts.iter().enumerate() {
        let here = parts[..i].join(".");
        let keys = t.keys().cloned().collect::<Vec<_>>().join(", ");
        let missing = || {
            let at = if here.is_empty() {
                "the top level".to_string()
            } else {
                format!("`{here}`")
            };
            Error::input(
                source,
                key,
                format!("no such key in the configuration ({at} has {keys})"),
            )
        };
        let v = t.get_mut(*p).ok_or_else(missing)?;
        if i + 1 == parts.len() {
            return match v {
                Value::Table(_) => Err(Error::input(
                    source,
                    key,
                    "is a table; vary one of its entries",
                )),
                v => Ok(v),
            };
        }
        t = match v {
            Value::Table(t) => t,
            _ => {
                return Err(Error::input(
                    source,
                    key,
                    format!("`{}` is not a table", parts[..=i].join(".")),
                ));
            }
        };
    }
    unreachable!("a key has at least one part")
}

/// The configuration's full TOML table, the base every point edits.
pub fn base_table(cfg: &HwConfig) -> Table {
    cfg.to_toml().parse::<Table>().unwrap_or_default()
}

/// Set `key` to `value` in `table`; an integer given for a float entry becomes a float.
pub fn set(table: &mut Table, key: &str, value: &Value, source: &Path) -> Result<(), Error> {
    let slot = leaf_mut(table, key, source)?;
    *slot = match (&*slot, value) {
        (Value::Float(_), Value::Integer(i)) => Value::Float(*i as f64),
        _ => value.clone(),
    };
    Ok(())
}

/// Check that every key exists, before any point runs.
pub fn check_keys(base: &Table, varies: &[Vary], source: &Path) -> Result<(), Error> {
    for v in varies {
        let mut t = base.clone();
        leaf_mut(&mut t, &v.key, source)?;
        if varies.iter().filter(|w| w.key == v.key).count() > 1 {
            return Err(Error::input(
                Path::new("<command line>"),
                format!("--vary {}", v.key),
                "key given twice",
            ));
        }
    }
    Ok(())
}

/// Drop the `(line L, column C)` of a parse error: it points into the generated text of
/// the point, not into the user's file.
fn without_position(e: Error) -> Error {
    match e {
        Error::Input {
            file,
            field,
            message,
        } => {
            let message = match message.rfind(" (line ") {
                Some(i) if message.ends_with(')') && message[i..].contains(", column ") => {
                    message[..i].to_string()
                }
                _ => message,
            };
            Error::Input {
                file,
                field,
                message,
            }
        }
        other => other,
    }
}

/// The cross product of several `--vary`: the last key changes fastest.
#[derive(Clone, Debug, PartialEq)]
pub struct Grid {
    /// The varied keys in command-line order; the last changes fastest.
    pub varies: Vec<Vary>,
}

impl Grid {
    /// Points in the whole sweep (1 with no key: the configuration itself).
    pub fn len(&self) -> usize {
        self.varies
            .iter()
            .map(|v| v.values.len())
            .try_fold(1usize, |a, n| a.checked_mul(n))
            .unwrap_or(usize::MAX)
    }

    /// Never: a grid has at least the one point of no key.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The values of point `i` (`0 <= i < len`), one per key.
    pub fn point(&self, mut i: usize) -> Vec<&Value> {
        let mut out = vec![None; self.varies.len()];
        for (k, v) in self.varies.iter().enumerate().rev() {
            let n = v.values.len();
            out[k] = Some(&v.values[i % n]);
            i /= n;
        }
        out.into_iter().map(|v| v.expect("every key set")).collect()
    }

    /// `key=value` pairs of point `i`, for messages.
    pub fn label(&self, i: usize) -> String {
        self.varies
            .iter()
            .zip(self.point(i))
            .map(|(v, x)| format!("{}={}", v.key, value_text(x)))
            .collect::<Vec<_>>()
            .join(" ")
    }

    /// The configuration of point `i`: `base` with the point's values, parsed and
    /// validated; errors name the file as `CONFIG [key=value ...]` and the key.
    pub fn config(&self, base: &Table, i: usize, source: &Path) -> Result<HwConfig, Error> {
        let mut t = base.clone();
        let label = self.label(i);
        let src = if label.is_empty() {
            source.to_path_buf()
        } else {
            PathBuf::from(format!("{} [{label}]", source.display()))
        };
        for (v, x) in self.varies.iter().zip(self.point(i)) {
            set(&mut t, &v.key, x, &src)?;
        }
        let text = toml::to_string(&t).map_err(|e| Error::input(&src, "", e.to_string()))?;
        HwConfig::parse(&text, &src).map_err(without_position)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ints(v: &Vary) -> Vec<i64> {
        v.values.iter().map(|x| x.as_integer().unwrap()).collect()
    }

    #[test]
    fn ranges_are_inclusive_and_lists_keep_their_order() {
        let v = Vary::parse("formats.coefficient.frac=24..40:8").unwrap();
        assert_eq!(v.key, "formats.coefficient.frac");
        assert_eq!(ints(&v), [24, 32, 40]);
        assert_eq!(ints(&Vary::parse("a=3..5").unwrap()), [3, 4, 5]);
        assert_eq!(ints(&Vary::parse("a=3..6:2").unwrap()), [3, 5]);
        let f = Vary::parse("a=0.1..0.3:0.1").unwrap();
        assert_eq!(
            f.values,
            [Value::Float(0.1), Value::Float(0.2), Value::Float(0.3)]
        );
        let l = Vary::parse("a=4,1,2").unwrap();
        assert_eq!(ints(&l), [4, 1, 2]);
        let s = Vary::parse("algorithm.envelope=tight,paper").unwrap();
        assert_eq!(
            s.values,
            [Value::String("tight".into()), Value::String("paper".into())]
        );
        for bad in [
            "a",
            "a=",
            "=1",
            "a=5..3",
            "a=1..3:0",
            "a=1..x",
            "a=1,,2",
            "a=0..1e9:1e-9",
        ] {
            assert!(Vary::parse(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn the_last_key_changes_fastest() {
        let g = Grid {
            varies: vec![
                Vary::parse("a=1,2").unwrap(),
                Vary::parse("b=10,20,30").unwrap(),
            ],
        };
        assert_eq!(g.len(), 6);
        let pts: Vec<String> = (0..6).map(|i| g.label(i)).collect();
        assert_eq!(pts[0], "a=1 b=10");
        assert_eq!(pts[1], "a=1 b=20");
        assert_eq!(pts[3], "a=2 b=10");
        assert_eq!(pts[5], "a=2 b=30");
        assert_eq!(Grid { varies: vec![] }.len(), 1);
    }

    #[test]
    fn points_edit_the_configuration_and_bad_keys_or_values_name_the_key() {
        let cfg = HwConfig::default_config();
        let base = base_table(&cfg);
        let src = Path::new("hw.toml");
        let g = Grid {
            varies: vec![
                Vary::parse("formats.coefficient.frac=30").unwrap(),
                Vary::parse("root_solver.refine_tol=1").unwrap(),
                Vary::parse("function_units.recip.table_bits=6").unwrap(),
            ],
        };
        check_keys(&base, &g.varies, src).unwrap();
        let c = g.config(&base, 0, src).unwrap();
        assert_eq!(c.formats.coefficient.frac, 30);
        assert_eq!(c.root_solver.refine_tol, 1.0);
        assert_eq!(c.function_units.recip.table_bits, 6);
        assert_eq!(c.formats.field, cfg.formats.field);

        let e = check_keys(
            &base,
            &[Vary::parse("formats.coefficent.frac=3").unwrap()],
            src,
        )
        .unwrap_err()
        .to_string();
        assert!(
            e.contains("formats.coefficent.frac") && e.contains("coefficient"),
            "{e}"
        );
        let e = check_keys(&base, &[Vary::parse("formats=3").unwrap()], src).unwrap_err();
        assert!(e.to_string().contains("is a table"), "{e}");

        let g = Grid {
            varies: vec![Vary::parse("depth.levels=0").unwrap()],
        };
        let e = g.config(&base, 0, src).unwrap_err().to_string();
        assert!(
            e.contains("depth.levels") && e.contains("[depth.levels=0]"),
            "{e}"
        );
    }
}
