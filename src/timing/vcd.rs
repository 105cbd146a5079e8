//! Waveforms: per-unit valid/busy/stall and FIFO occupancies as a Value Change Dump
//! (IEEE 1364 §18), in the configured clock's time, readable in GTKWave.

use std::io::Write;

/// What kind of signal a probe is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Probe {
    /// A single wire.
    Bit,
    /// A counter of the given width in bits.
    Count(u8),
}

/// Collects value changes for cycles inside a window.
#[derive(Clone, Debug)]
pub struct VcdRecorder {
    /// Cycles recorded.
    pub window: std::ops::Range<u64>,
    probes: Vec<(String, Probe)>,
    last: Vec<Option<u64>>,
    changes: Vec<(u64, u32, u64)>,
}

impl VcdRecorder {
    /// A recorder for `window` with the named probes.
    pub fn new(window: std::ops::Range<u64>, probes: Vec<(String, Probe)>) -> Self {
        let n = probes.len();
        Self {
            window,
            probes,
            last: vec![None; n],
            changes: Vec::new(),
        }
    }

    /// The probes' names, in declaration order.
    pub fn names(&self) -> impl Iterator<Item = &str> {
        self.probes.iter().map(|(n, _)| n.as_str())
    }

    /// Values of every probe at `cycle`, in declaration order.
    pub fn sample(&mut self, cycle: u64, values: &[u64]) {
        for (k, &v) in values.iter().enumerate().take(self.probes.len()) {
            if self.last[k] != Some(v) {
                self.last[k] = Some(v);
                self.changes.push((cycle, k as u32, v));
            }
        }
    }

    /// The short identifier code of probe `k`.
    fn code(k: usize) -> String {
        let mut k = k;
        let mut s = String::new();
        loop {
            s.push((b'!' + (k % 94) as u8) as char);
            k /= 94;
            if k == 0 {
                break;
            }
        }
        s
    }

    /// Write the dump for a clock of `clock_mhz`: the `$timescale` is the clock's
    /// period where that is a legal timescale (1, 10 or 100 of s, ms, us, ns, ps, fs:
    /// `10ns` at 100 MHz, one time unit a cycle) and otherwise the largest legal one that
    /// divides it (`1ns` at 500 MHz, two time units a cycle); see [`timescale`].
    pub fn write(&self, w: &mut dyn Write, comment: &str, clock_mhz: f64) -> std::io::Result<()> {
        let ts = timescale(clock_mhz);
        writeln!(w, "$date convpipe $end")?;
        writeln!(w, "$version convpipe {} $end", env!("CARGO_PKG_VERSION"))?;
        writeln!(
            w,
            "$comment {comment}; clock {clock_mhz} MHz, one cycle = {} x {} $end",
            ts.per_cycle, ts.unit
        )?;
        writeln!(w, "$timescale {} $end", ts.unit)?;
        writeln!(w, "$scope module convpipe $end")?;
        let mut scope: Option<String> = None;
        for (k, (name, p)) in self.probes.iter().enumerate() {
            let (module, sig) = name.split_once('.').unwrap_or(("top", name));
            if scope.as_deref() != Some(module) {
                if scope.is_some() {
                    writeln!(w, "$upscope $end")?;
                }
                writeln!(w, "$scope module {module} $end")?;
                scope = Some(module.to_string());
            }
            let width = match p {
                Probe::Bit => 1,
                Probe::Count(b) => *b as u32,
            };
            writeln!(w, "$var wire {width} {} {sig} $end", Self::code(k))?;
        }
        if scope.is_some() {
            writeln!(w, "$upscope $end")?;
        }
        writeln!(w, "$upscope $end")?;
        writeln!(w, "$enddefinitions $end")?;
        let mut t = None;
        for &(cycle, k, v) in &self.changes {
            if t != Some(cycle) {
                writeln!(w, "#{}", cycle * ts.per_cycle)?;
                t = Some(cycle);
            }
            match self.probes[k as usize].1 {
                Probe::Bit => writeln!(w, "{}{}", v & 1, Self::code(k as usize))?,
                Probe::Count(_) => writeln!(w, "b{v:b} {}", Self::code(k as usize))?,
            }
        }
        let end = self.window.end.max(t.map_or(0, |c| c + 1));
        writeln!(w, "#{}", end.saturating_mul(ts.per_cycle))?;
        Ok(())
    }
}

/// A VCD's time unit for one clock: the `$timescale` text and how many of its units one
/// cycle lasts.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Timescale {
    /// `1ns`, `10ns`, `100ps`, …
    pub unit: &'static str,
    /// Time units per clock cycle (1 when the timescale is the period itself).
    pub per_cycle: u64,
}

/// The largest legal timescale that divides the period of a `clock_mhz` clock (the
/// period rounded to a femtosecond); `1ns` per cycle for a clock that is not a positive
/// finite frequency.
pub fn timescale(clock_mhz: f64) -> Timescale {
    const SCALES: [(&str, u64); 18] = [
        ("100s", 100_000_000_000_000_000),
        ("10s", 10_000_000_000_000_000),
        ("1s", 1_000_000_000_000_000),
        ("100ms", 100_000_000_000_000),
        ("10ms", 10_000_000_000_000),
        ("1ms", 1_000_000_000_000),
        ("100us", 100_000_000_000),
        ("10us", 10_000_000_000),
        ("1us", 1_000_000_000),
        ("100ns", 100_000_000),
        ("10ns", 10_000_000),
        ("1ns", 1_000_000),
        ("100ps", 100_000),
        ("10ps", 10_000),
        ("1ps", 1_000),
        ("100fs", 100),
        ("10fs", 10),
        ("1fs", 1),
    ];
    let fs = 1e9 / clock_mhz;
    if !(1.0..1e18).contains(&fs) {
        return Timescale {
            unit: "1ns",
            per_cycle: 1,
        };
    }
    let fs = fs.round() as u64;
    let (unit, q) = SCALES
        .into_iter()
        .find(|&(_, q)| fs.is_multiple_of(q))
        .unwrap_or(("1fs", 1));
    Timescale {
        unit,
        per_cycle: fs / q,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_timescale_is_the_period_or_divides_it() {
        let t = |mhz: f64| {
            let t = timescale(mhz);
            (t.unit, t.per_cycle)
        };
        assert_eq!(t(100.0), ("10ns", 1));
        assert_eq!(t(1000.0), ("1ns", 1));
        assert_eq!(t(500.0), ("1ns", 2));
        assert_eq!(t(250.0), ("1ns", 4));
        assert_eq!(t(400.0), ("100ps", 25));
        assert_eq!(t(333.0), ("1fs", 3_003_003));
        assert_eq!(t(0.0), ("1ns", 1));
    }
}
