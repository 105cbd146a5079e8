//! Streaming: each part of the walk keeps its records (one text line per transaction:
//! its coverage bits, stimulus, response and stream words) in a small buffer that spills
//! to a file of its own in the set's temporary directory; the root takes the parts in
//! walk order and writes every target's files as they join, applying `--limit` (the
//! first N) or `--sample` (N spread over the frame by reservoir sampling, seeded). Memory
//! holds a few buffers per part in flight and the sample, never the frame.

use crate::Error;
use std::fs::File;
use std::io::{BufRead, BufReader, BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};

/// Bytes a part keeps in memory per target before it spills them to its file.
const SPILL_BYTES: usize = 1 << 16;

/// Which transactions of the frame a target's files get.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Take {
    /// All of them.
    All,
    /// The first `n` in walk order.
    First(u64),
    /// `n` spread over the frame: a uniform sample (reservoir sampling in walk order,
    /// seeded by `seed` and the target), written in walk order.
    Sample {
        /// Transactions kept.
        n: u64,
        /// The seed.
        seed: u64,
    },
}

/// One line of a record: the coverage bits and the packed words, separated by spaces.
pub fn record(cov: u64, stim: &str, resp: &str, stream: &[String]) -> String {
    let mut s = format!("{cov:x} {stim} {resp}");
    for x in stream {
        s.push(' ');
        s.push_str(x);
    }
    s.push('\n');
    s
}

/// One part's records of one target, in walk order.
#[derive(Debug, Default)]
pub struct PartBuf {
    text: String,
    /// The file it spilled to, if it did.
    file: Option<PathBuf>,
}

impl PartBuf {
    /// Appends a record (a line of [`record`]); spills to `path()` past 64 KiB (`SPILL_BYTES`).
    pub fn push(&mut self, line: &str, path: impl FnOnce() -> PathBuf) -> Result<(), Error> {
        self.text.push_str(line);
        if self.text.len() >= SPILL_BYTES {
            let p = self.file.get_or_insert_with(path).clone();
            let mut f = std::fs::OpenOptions::new()
                .create(true)
                .append(true)
                .open(&p)
                .map_err(|e| Error::io(&p, e))?;
            f.write_all(self.text.as_bytes())
                .map_err(|e| Error::io(&p, e))?;
            self.text.clear();
        }
        Ok(())
    }

    /// Every record, in order (the spilled ones first), to `f`; the spill file is removed.
    fn drain(self, mut f: impl FnMut(&str) -> Result<(), Error>) -> Result<(), Error> {
        if let Some(p) = &self.file {
            let file = File::open(p).map_err(|e| Error::io(p, e))?;
            for line in BufReader::new(file).lines() {
                f(&line.map_err(|e| Error::io(p, e))?)?;
            }
            std::fs::remove_file(p).map_err(|e| Error::io(p, e))?;
        }
        for line in self.text.lines() {
            f(line)?;
        }
        Ok(())
    }

    /// Every record, in order, appended to `lines` (a part joined into a part).
    pub fn drain_into(self, lines: &mut Vec<String>) -> Result<(), Error> {
        self.drain(|l| {
            lines.push(format!("{l}\n"));
            Ok(())
        })
    }

    /// Nothing recorded.
    pub fn is_empty(&self) -> bool {
        self.file.is_none() && self.text.is_empty()
    }
}

/// A splitmix64 step: the sample's random numbers, the same on every platform.
fn next(s: &mut u64) -> u64 {
    *s = s.wrapping_add(0x9e37_79b9_7f4a_7c15);
    let mut z = *s;
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// A 64-bit hash of a name (FNV-1a), to give each target its own sample.
pub fn name_hash(s: &str) -> u64 {
    s.bytes().fold(0xcbf2_9ce4_8422_2325, |h, b| {
        (h ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3)
    })
}

/// One target's files, written by the root as parts join.
pub struct Out {
    stim: BufWriter<File>,
    resp: BufWriter<File>,
    stream: Option<BufWriter<File>>,
    paths: [PathBuf; 3],
    take: Take,
    /// Transactions of the frame offered so far.
    pub seen: u64,
    /// Transactions written (frame and directed).
    pub count: u64,
    /// Stream items written.
    pub stream_count: u64,
    /// Of `count`, the directed ones (written after the frame's).
    pub directed: u64,
    rng: u64,
    sample: Vec<(u64, String)>,
    /// Per case: the frame's written transactions that hit it, and the directed ones.
    pub cov_frame: Vec<u64>,
    /// See `cov_frame`.
    pub cov_directed: Vec<u64>,
}

impl Out {
    /// The files `<name>.stim.hex`, `<name>.resp.hex` (and `<name>.<stream>.hex`) in
    /// `dir`, for a target of `cases` coverage cases.
    pub fn create(
        dir: &Path,
        name: &str,
        stream: Option<&str>,
        take: Take,
        cases: usize,
    ) -> Result<Out, Error> {
        let open = |p: &Path| {
            File::create(p)
                .map(|f| BufWriter::with_capacity(1 << 16, f))
                .map_err(|e| Error::io(p, e))
        };
        let ps = dir.join(format!("{name}.stim.hex"));
        let pr = dir.join(format!("{name}.resp.hex"));
        let pt = dir.join(format!("{name}.{}.hex", stream.unwrap_or("stream")));
        let rng = match take {
            Take::Sample { seed, .. } => seed ^ name_hash(name),
            _ => 0,
        };
        Ok(Out {
            stim: open(&ps)?,
            resp: open(&pr)?,
            stream: stream.map(|_| open(&pt)).transpose()?,
            paths: [ps, pr, pt],
            take,
            seen: 0,
            count: 0,
            stream_count: 0,
            directed: 0,
            rng,
            sample: Vec::new(),
            cov_frame: vec![0; cases],
            cov_directed: vec![0; cases],
        })
    }

    /// Does the frame still need transactions (`--limit` not reached)?
    pub fn wants_more(&self) -> bool {
        !matches!(self.take, Take::First(n) if self.count >= n)
    }

    /// One transaction of the frame, in walk order.
    pub fn offer(&mut self, line: &str) -> Result<(), Error> {
        let i = self.seen;
        self.seen += 1;
        match self.take {
            Take::All => self.write(line, false),
            Take::First(n) => {
                if self.count < n {
                    self.write(line, false)?;
                }
                Ok(())
            }
            Take::Sample { n, .. } => {
                if (self.sample.len() as u64) < n {
                    self.sample.push((i, line.to_string()));
                } else {
                    let j = next(&mut self.rng) % (i + 1);
                    if j < n {
                        self.sample[j as usize] = (i, line.to_string());
                    }
                }
                Ok(())
            }
        }
    }

    /// A directed transaction (after the frame's).
    pub fn directed(&mut self, line: &str) -> Result<(), Error> {
        self.write(line, true)
    }

    /// Writes the sample (in walk order), before any directed transaction.
    pub fn end_frame(&mut self) -> Result<(), Error> {
        let mut s = std::mem::take(&mut self.sample);
        s.sort_unstable_by_key(|(i, _)| *i);
        for (_, line) in &s {
            self.write(line, false)?;
        }
        Ok(())
    }

    fn write(&mut self, line: &str, directed: bool) -> Result<(), Error> {
        let mut parts = line.split(' ');
        let cov = parts
            .next()
            .and_then(|c| u64::from_str_radix(c, 16).ok())
            .unwrap_or(0);
        let (stim, resp) = (parts.next().unwrap_or(""), parts.next().unwrap_or(""));
        let [p0, p1, p2] = &self.paths;
        writeln!(self.stim, "{stim}").map_err(|e| Error::io(p0, e))?;
        writeln!(self.resp, "{resp}").map_err(|e| Error::io(p1, e))?;
        for item in parts {
            if let Some(s) = &mut self.stream {
                writeln!(s, "{item}").map_err(|e| Error::io(p2, e))?;
                self.stream_count += 1;
            }
        }
        self.count += 1;
        self.directed += u64::from(directed);
        let c = if directed {
            &mut self.cov_directed
        } else {
            &mut self.cov_frame
        };
        for (k, n) in c.iter_mut().enumerate() {
            *n += (cov >> k) & 1;
        }
        Ok(())
    }

    /// Flushes the files.
    pub fn finish(&mut self) -> Result<(), Error> {
        self.stim
            .flush()
            .map_err(|e| Error::io(&self.paths[0], e))?;
        self.resp
            .flush()
            .map_err(|e| Error::io(&self.paths[1], e))?;
        if let Some(s) = &mut self.stream {
            s.flush().map_err(|e| Error::io(&self.paths[2], e))?;
        }
        Ok(())
    }

    /// Were there more transactions in the frame than were written?
    pub fn limited(&self) -> bool {
        self.seen > self.count - self.directed
    }
}

/// Takes a part's records of one target into its files; marks the target `full` once
/// `--limit` is reached, so later parts stop recording it.
pub fn join(out: &mut Out, part: PartBuf, full: &AtomicBool) -> Result<(), Error> {
    part.drain(|line| {
        if out.wants_more() {
            out.offer(line)
        } else {
            out.seen += 1;
            Ok(())
        }
    })?;
    if !out.wants_more() {
        full.store(true, Ordering::Relaxed);
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_sample_is_reproducible_spread_and_in_walk_order() {
        let dir = std::env::temp_dir().join(format!("convpipe-sink-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let run = |seed: u64| {
            let take = Take::Sample { n: 50, seed };
            let mut out = Out::create(&dir, "t", None, take, 1).unwrap();
            for i in 0..10_000u64 {
                out.offer(&record(1, &format!("{i:04x}"), "0", &[]))
                    .unwrap();
            }
            out.end_frame().unwrap();
            out.finish().unwrap();
            assert_eq!((out.count, out.cov_frame[0]), (50, 50));
            std::fs::read_to_string(dir.join("t.stim.hex")).unwrap()
        };
        let a = run(7);
        assert_eq!(a, run(7), "the same seed, the same sample");
        assert_ne!(a, run(8));
        let idx: Vec<u64> = a
            .lines()
            .map(|l| u64::from_str_radix(l, 16).unwrap())
            .collect();
        assert!(idx.windows(2).all(|w| w[0] < w[1]), "walk order");
        // Spread: some from each quarter of the frame.
        for q in 0..4 {
            assert!(idx.iter().any(|&i| i / 2500 == q), "quarter {q}: {idx:?}");
        }
        let _ = std::fs::remove_dir_all(&dir);
    }
}
