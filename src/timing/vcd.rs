//! Waveforms: per-unit valid/busy/stall and FIFO occupancies as a Value Change Dump
//! (IEEE 1364 §18), one time unit per clock cycle, readable in GTKWave.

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

    /// Write the dump.
    pub fn write(&self, w: &mut dyn Write, comment: &str) -> std::io::Result<()> {
        writeln!(w, "$date convpipe $end")?;
        writeln!(w, "$version convpipe {} $end", env!("CARGO_PKG_VERSION"))?;
        writeln!(w, "$comment {comment} $end")?;
        writeln!(w, "$timescale 1ns $end")?;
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
                writeln!(w, "#{cycle}")?;
                t = Some(cycle);
            }
            match self.probes[k as usize].1 {
                Probe::Bit => writeln!(w, "{}{}", v & 1, Self::code(k as usize))?,
                Probe::Count(_) => writeln!(w, "b{v:b} {}", Self::code(k as usize))?,
            }
        }
        writeln!(w, "#{}", self.window.end.max(t.map_or(0, |c| c + 1)))?;
        Ok(())
    }
}
