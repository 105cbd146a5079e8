//! Running Yosys on one [`Shape`] and reading back its cells and longest path, with a
//! cache on disk keyed by the RTL text, the parameters, the memory images, the script and
//! the Yosys version, so each distinct instance is synthesized once.
//!
//! The script is Yosys's generic flow, flattened, then its statistics and its longest
//! topological path without flip-flops (`ltp -noff`: the gates on the deepest path from
//! an input or register to an output or register):
//!
//! ```text
//! read_verilog -I. <sources>
//! chparam -set W 48 -set FRAC 40 … <top>
//! synth -flatten -top <top>
//! tee -q -o stat.json stat -json
//! tee -q -o ltp.txt ltp -noff
//! ```

use super::cells;
use super::rtl::SOURCES;
use super::target::Shape;
use crate::Error;
use serde::{Deserialize, Serialize};
use std::collections::{BTreeMap, HashMap};
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};

/// What Yosys made of one instance.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Netlist {
    /// Cells by generic type (`$_XOR_`, `$_SDFFE_PP0N_`, …).
    pub cells: BTreeMap<String, u64>,
    /// Gates on the longest combinational path (`ltp -noff`).
    pub logic_depth: u32,
    /// Host seconds Yosys took.
    pub seconds: f64,
}

impl Netlist {
    /// Area in NAND2 equivalents ([`cells::gate_equivalents`]); the error names a cell type
    /// without a weight.
    pub fn area(&self) -> Result<f64, String> {
        self.cells.iter().try_fold(0.0, |a, (ty, &n)| {
            cells::gate_equivalents(ty)
                .map(|g| a + g * n as f64)
                .ok_or_else(|| format!("cell type {ty} has no gate-equivalent weight"))
        })
    }

    /// Flip-flop (and latch) bits.
    pub fn registers(&self) -> u64 {
        self.cells
            .iter()
            .filter(|(ty, _)| cells::is_register(ty))
            .map(|(_, n)| n)
            .sum()
    }

    /// Every cell.
    pub fn cell_count(&self) -> u64 {
        self.cells.values().sum()
    }
}

/// A source's name in the scratch directory: flat, so the include file sits beside the
/// sources (`-I.`).
fn flat(path: &str) -> &str {
    path.rsplit('/').next().unwrap_or(path)
}

/// The Yosys script for `shape`, run in a directory holding its sources and memories.
pub fn script(shape: &Shape) -> String {
    let top = shape.target.top();
    let files: Vec<&str> = shape.target.sources().iter().map(|p| flat(p)).collect();
    let params: String = shape
        .params
        .iter()
        .map(|(k, v)| format!(" -set {k} {v}"))
        .collect();
    format!(
        "read_verilog -I. {}\nchparam{params} {top}\nsynth -flatten -top {top}\n\
         tee -q -o stat.json stat -json\ntee -q -o ltp.txt ltp -noff\n",
        files.join(" ")
    )
}

/// Yosys found and asked its version.
#[derive(Clone, Debug)]
pub struct Yosys {
    /// The executable.
    pub exe: PathBuf,
    /// The first line of `yosys -V`.
    pub version: String,
}

impl Yosys {
    /// `CONVPIPE_YOSYS` or `yosys` on `PATH`; the error says how to install it.
    pub fn find() -> Result<Yosys, Error> {
        let exe = std::env::var_os("CONVPIPE_YOSYS")
            .map(PathBuf::from)
            .unwrap_or_else(|| PathBuf::from("yosys"));
        let missing = || {
            Error::input(
                Path::new("<command line>"),
                "yosys",
                format!(
                    "`{}` not found or not runnable: install Yosys (Debian/Ubuntu: \
                     apt-get install yosys) or name it in CONVPIPE_YOSYS",
                    exe.display()
                ),
            )
        };
        let out = std::process::Command::new(&exe)
            .arg("-V")
            .output()
            .map_err(|_| missing())?;
        if !out.status.success() {
            return Err(missing());
        }
        let version = String::from_utf8_lossy(&out.stdout)
            .lines()
            .next()
            .unwrap_or("")
            .trim()
            .to_string();
        Ok(Yosys { exe, version })
    }

    /// Whether Yosys can run here (tests skip without it).
    pub fn available() -> bool {
        Self::find().is_ok()
    }
}

/// The default cache directory: `CONVPIPE_SYNTH_CACHE`, else `$XDG_CACHE_HOME/convpipe/synth`
/// or `~/.cache/convpipe/synth`.
pub fn default_cache_dir() -> PathBuf {
    if let Some(d) = std::env::var_os("CONVPIPE_SYNTH_CACHE") {
        return PathBuf::from(d);
    }
    let base = std::env::var_os("XDG_CACHE_HOME")
        .map(PathBuf::from)
        .or_else(|| std::env::var_os("HOME").map(|h| PathBuf::from(h).join(".cache")))
        .unwrap_or_else(std::env::temp_dir);
    base.join("convpipe").join("synth")
}

/// One synthesis result and where it came from.
#[derive(Clone, Debug)]
pub struct Synthesized {
    /// Cells and logic depth.
    pub netlist: Netlist,
    /// The cache key (hex digest).
    pub key: String,
    /// Read from the cache rather than synthesized now.
    pub cached: bool,
}

/// Synthesizes shapes, each distinct one once: in memory within a run, on disk across
/// runs. Shared between threads; two threads asking for the same shape wait for one run.
pub struct Synthesizer {
    yosys: Yosys,
    cache: PathBuf,
    runs: Mutex<HashMap<String, Arc<Mutex<Option<Netlist>>>>>,
}

impl Synthesizer {
    /// A synthesizer with its results under `cache` (created on first use).
    pub fn new(yosys: Yosys, cache: PathBuf) -> Self {
        Synthesizer {
            yosys,
            cache,
            runs: Mutex::new(HashMap::new()),
        }
    }

    /// The Yosys it runs.
    pub fn yosys(&self) -> &Yosys {
        &self.yosys
    }

    /// The cache key of `shape`: the digest of everything that decides the netlist.
    pub fn key(&self, shape: &Shape) -> String {
        let mut text = format!(
            "convpipe synth 1\n{}\n{}",
            self.yosys.version,
            script(shape)
        );
        for path in shape
            .target
            .sources()
            .iter()
            .chain(["lib/fx_ops.vh"].iter())
        {
            let src = SOURCES.iter().find(|s| s.path == *path);
            text += &format!("\n== {path}\n{}", src.map_or("", |s| s.text));
        }
        for (name, m) in &shape.memories {
            text += &format!("\n== {name}\n{m}");
        }
        crate::vectors::sha256::hex_digest(text.as_bytes())
    }

    fn cache_file(&self, shape: &Shape, key: &str) -> PathBuf {
        self.cache
            .join(format!("{}-{}.json", shape.target.top(), &key[..24]))
    }

    /// Whether `shape`'s netlist is in the cache (of this run or on disk).
    pub fn is_cached(&self, shape: &Shape) -> bool {
        let key = self.key(shape);
        let in_run = self
            .runs
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .get(&key)
            .is_some_and(|s| s.try_lock().is_ok_and(|n| n.is_some()));
        in_run || self.cache_file(shape, &key).is_file()
    }

    /// The netlist of `shape`: from this run, the cache, or Yosys.
    pub fn synthesize(&self, shape: &Shape) -> Result<Synthesized, Error> {
        let key = self.key(shape);
        let slot = {
            let mut runs = self.runs.lock().unwrap_or_else(|e| e.into_inner());
            runs.entry(key.clone()).or_default().clone()
        };
        let mut slot = slot.lock().unwrap_or_else(|e| e.into_inner());
        if let Some(n) = slot.as_ref() {
            return Ok(Synthesized {
                netlist: n.clone(),
                key,
                cached: true,
            });
        }
        let file = self.cache_file(shape, &key);
        if let Some(n) = std::fs::read(&file)
            .ok()
            .and_then(|b| serde_json::from_slice::<Netlist>(&b).ok())
        {
            *slot = Some(n.clone());
            return Ok(Synthesized {
                netlist: n,
                key,
                cached: true,
            });
        }
        let n = self.run(shape, &key)?;
        let json = serde_json::to_vec_pretty(&n).unwrap_or_default();
        crate::io::write_bytes(&file, &json)?;
        *slot = Some(n.clone());
        Ok(Synthesized {
            netlist: n,
            key,
            cached: false,
        })
    }

    /// Run Yosys on `shape` in a scratch directory under the cache.
    fn run(&self, shape: &Shape, key: &str) -> Result<Netlist, Error> {
        let name = shape.target.name();
        let fail = |msg: String| Error::input(Path::new("yosys"), name, msg);
        let dir = self.cache.join("work").join(format!(
            "{}-{}-{}",
            shape.target.top(),
            &key[..12],
            std::process::id()
        ));
        let io = |p: &Path, e| Error::io(p, e);
        std::fs::create_dir_all(&dir).map_err(|e| io(&dir, e))?;
        let result = (|| {
            for path in shape
                .target
                .sources()
                .iter()
                .chain(["lib/fx_ops.vh"].iter())
            {
                let src = SOURCES
                    .iter()
                    .find(|s| s.path == *path)
                    .ok_or_else(|| fail(format!("{path} is not compiled in")))?;
                let to = dir.join(flat(path));
                std::fs::write(&to, src.text).map_err(|e| io(&to, e))?;
            }
            for (file, text) in &shape.memories {
                let to = dir.join(file);
                std::fs::write(&to, text).map_err(|e| io(&to, e))?;
            }
            let ys = dir.join("synth.ys");
            std::fs::write(&ys, script(shape)).map_err(|e| io(&ys, e))?;
            let start = std::time::Instant::now();
            let out = std::process::Command::new(&self.yosys.exe)
                .arg("-q")
                .arg("-l")
                .arg("yosys.log")
                .arg("-s")
                .arg("synth.ys")
                .current_dir(&dir)
                .output()
                .map_err(|e| fail(format!("cannot run {}: {e}", self.yosys.exe.display())))?;
            let seconds = start.elapsed().as_secs_f64();
            if !out.status.success() {
                let log = std::fs::read_to_string(dir.join("yosys.log")).unwrap_or_default();
                let all = format!("{log}\n{}", String::from_utf8_lossy(&out.stderr));
                let line = all
                    .lines()
                    .find(|l| l.contains("ERROR"))
                    .unwrap_or("failed without an ERROR line");
                return Err(fail(format!("synthesis failed: {}", line.trim())));
            }
            let stat = std::fs::read(dir.join("stat.json")).map_err(|e| io(&dir, e))?;
            let cells = parse_stat(&stat).map_err(|m| fail(format!("stat.json: {m}")))?;
            let ltp = std::fs::read_to_string(dir.join("ltp.txt")).unwrap_or_default();
            Ok(Netlist {
                cells,
                logic_depth: parse_ltp(&ltp),
                seconds,
            })
        })();
        let _ = std::fs::remove_dir_all(&dir);
        result
    }
}

/// Cells by type of the design in `stat -json`'s output.
fn parse_stat(bytes: &[u8]) -> Result<BTreeMap<String, u64>, String> {
    // `tee -o` may put log lines before the JSON.
    let text = String::from_utf8_lossy(bytes);
    let json = &text[text.find('{').ok_or("no JSON")?..];
    let v: serde_json::Value = serde_json::from_str(json).map_err(|e| e.to_string())?;
    let by_type = v
        .get("design")
        .and_then(|d| d.get("num_cells_by_type"))
        .or_else(|| {
            v.get("modules")
                .and_then(|m| m.as_object())
                .and_then(|m| m.values().next())
                .and_then(|m| m.get("num_cells_by_type"))
        })
        .and_then(|t| t.as_object())
        .ok_or("no num_cells_by_type")?;
    Ok(by_type
        .iter()
        .map(|(k, n)| (k.clone(), n.as_u64().unwrap_or(0)))
        .collect())
}

/// The length `ltp` prints (`Longest topological path in TOP (length=N):`); 0 without one.
fn parse_ltp(text: &str) -> u32 {
    text.lines()
        .find_map(|l| {
            let rest = l.split("(length=").nth(1)?;
            rest.split(')').next()?.trim().parse().ok()
        })
        .unwrap_or(0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_stat_and_ltp_output() {
        let stat = br#"
{
   "creator": "Yosys 0.23",
   "modules": { "\\t": { "num_cells": 3, "num_cells_by_type": { "$_XOR_": 2, "$_DFF_P_": 1 } } },
   "design": { "num_cells": 3, "num_cells_by_type": { "$_XOR_": 2, "$_DFF_P_": 1 } }
}"#;
        let cells = parse_stat(stat).unwrap();
        let n = Netlist {
            cells,
            logic_depth: parse_ltp("x\nLongest topological path in t (length=17):\n  0: a"),
            seconds: 0.0,
        };
        assert_eq!(n.logic_depth, 17);
        assert_eq!(n.registers(), 1);
        assert_eq!(n.cell_count(), 3);
        assert!((n.area().unwrap() - (2.0 * 2.0 + 4.522 / 0.798)).abs() < 1e-9);
        assert_eq!(parse_ltp("nothing"), 0);
        let bad = Netlist {
            cells: BTreeMap::from([("$weird".to_string(), 1)]),
            logic_depth: 0,
            seconds: 0.0,
        };
        assert!(bad.area().unwrap_err().contains("$weird"));
    }

    #[test]
    fn the_script_sets_every_parameter() {
        let cfg = crate::hw::HwConfig::default_config();
        let s = Shape::of(super::super::target::Target::EnvelopeTester, &cfg, 1);
        let text = script(&s);
        assert!(text.contains("-set RW 48"), "{text}");
        assert!(text.contains("synth -flatten -top envelope_tester"));
    }
}
