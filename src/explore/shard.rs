//! `--shard K/N`: the K-th of N disjoint parts of a sweep, so a large sweep runs as a job
//! array on a batch scheduler and `merge` joins the parts.
//!
//! Point `i` belongs to part `i mod N` (counted from 1: part `(i mod N) + 1`). Striding
//! rather than cutting into blocks spreads slow corners of the grid over all parts, and
//! makes a missing part show as regular gaps in the merged point numbers.

use crate::Error;
use std::path::Path;

/// One part of a sweep; `index` counts from 0.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Shard {
    /// Which part, from 0 (`K − 1` of `--shard K/N`): this part runs the points `i` with
    /// `i mod count == index`.
    pub index: usize,
    /// How many parts the sweep is split into (`N`), at least 1.
    pub count: usize,
}

fn err(msg: impl Into<String>) -> Error {
    Error::input(Path::new("<command line>"), "--shard", msg)
}

impl Shard {
    /// The whole sweep.
    pub const ALL: Shard = Shard { index: 0, count: 1 };

    /// `K/N` with `1 <= K <= N`.
    pub fn parse(s: &str) -> Result<Self, Error> {
        let (k, n) = s
            .split_once('/')
            .ok_or_else(|| err(format!("expected K/N or auto, got `{s}`")))?;
        let k: usize = k
            .trim()
            .parse()
            .map_err(|_| err(format!("K in `{s}` is not a count")))?;
        let n: usize = n
            .trim()
            .parse()
            .map_err(|_| err(format!("N in `{s}` is not a count")))?;
        if n == 0 || k == 0 || k > n {
            return Err(err(format!("need 1 <= K <= N, got `{s}`")));
        }
        Ok(Shard {
            index: k - 1,
            count: n,
        })
    }

    /// The part a batch scheduler's array task runs, from its environment (`get` reads a
    /// variable): Slurm's `SLURM_ARRAY_TASK_ID` and `SLURM_ARRAY_TASK_COUNT` (the task's
    /// place is `(ID − SLURM_ARRAY_TASK_MIN) / SLURM_ARRAY_TASK_STEP`, so `--array=0-9` and
    /// `--array=1-10` both work), or LSF's `LSB_JOBINDEX` and `LSB_JOBINDEX_END` (an array
    /// `name[1-N]`).
    pub fn from_env(get: impl Fn(&str) -> Option<String>) -> Result<Self, Error> {
        let num = |name: &str| -> Result<Option<usize>, Error> {
            match get(name) {
                None => Ok(None),
                Some(v) if v.trim().is_empty() => Ok(None),
                Some(v) => v
                    .trim()
                    .parse()
                    .map(Some)
                    .map_err(|_| err(format!("{name}=`{v}` is not a count"))),
            }
        };
        if let Some(id) = num("SLURM_ARRAY_TASK_ID")? {
            let count = num("SLURM_ARRAY_TASK_COUNT")?.ok_or_else(|| {
                err("SLURM_ARRAY_TASK_ID is set but SLURM_ARRAY_TASK_COUNT is not")
            })?;
            let min = num("SLURM_ARRAY_TASK_MIN")?.unwrap_or(0);
            let step = num("SLURM_ARRAY_TASK_STEP")?.unwrap_or(1).max(1);
            let index = id
                .checked_sub(min)
                .map(|d| d / step)
                .filter(|&i| i < count)
                .ok_or_else(|| {
                    err(format!(
                        "SLURM_ARRAY_TASK_ID={id} is not one of {count} tasks from {min} by {step}"
                    ))
                })?;
            return Ok(Shard { index, count });
        }
        if let Some(id) = num("LSB_JOBINDEX")? {
            let end = num("LSB_JOBINDEX_END")?
                .ok_or_else(|| err("LSB_JOBINDEX is set but LSB_JOBINDEX_END is not"))?;
            if id == 0 || id > end {
                return Err(err(format!(
                    "LSB_JOBINDEX={id} outside 1..={end} (submit the array as name[1-N])"
                )));
            }
            return Ok(Shard {
                index: id - 1,
                count: end,
            });
        }
        Err(err(
            "auto: neither SLURM_ARRAY_TASK_ID nor LSB_JOBINDEX is set (not in a job array)",
        ))
    }

    /// `K/N` or `auto` (the process environment).
    pub fn from_arg(s: &str) -> Result<Self, Error> {
        if s.trim() == "auto" {
            Self::from_env(|k| std::env::var(k).ok())
        } else {
            Self::parse(s)
        }
    }

    /// Whether point `i` is in this part.
    pub fn contains(&self, i: usize) -> bool {
        i % self.count == self.index
    }

    /// This part's points of a sweep of `n`, in order.
    pub fn points(&self, n: usize) -> impl Iterator<Item = usize> + use<> {
        (self.index..n).step_by(self.count)
    }
}

impl std::fmt::Display for Shard {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}/{}", self.index + 1, self.count)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::HashMap;

    #[test]
    fn parts_partition_the_points() {
        for n in [1, 2, 3, 7] {
            for points in [0, 1, 5, 20] {
                let mut seen = vec![0; points];
                for k in 1..=n {
                    let s = Shard::parse(&format!("{k}/{n}")).unwrap();
                    for i in s.points(points) {
                        assert!(s.contains(i));
                        seen[i] += 1;
                    }
                }
                assert!(seen.iter().all(|&c| c == 1), "{n} {points}");
            }
        }
        for bad in ["0/3", "4/3", "1/0", "3", "a/b", ""] {
            assert!(Shard::parse(bad).is_err(), "{bad}");
        }
    }

    fn env(pairs: &[(&str, &str)]) -> impl Fn(&str) -> Option<String> {
        let m: HashMap<String, String> = pairs
            .iter()
            .map(|(k, v)| (k.to_string(), v.to_string()))
            .collect();
        move |k| m.get(k).cloned()
    }

    #[test]
    fn schedulers_environments() {
        let s = Shard::from_env(env(&[
            ("SLURM_ARRAY_TASK_ID", "0"),
            ("SLURM_ARRAY_TASK_COUNT", "4"),
            ("SLURM_ARRAY_TASK_MIN", "0"),
        ]))
        .unwrap();
        assert_eq!(s, Shard { index: 0, count: 4 });
        let s = Shard::from_env(env(&[
            ("SLURM_ARRAY_TASK_ID", "4"),
            ("SLURM_ARRAY_TASK_COUNT", "4"),
            ("SLURM_ARRAY_TASK_MIN", "1"),
        ]))
        .unwrap();
        assert_eq!(s, Shard { index: 3, count: 4 });
        let s = Shard::from_env(env(&[
            ("SLURM_ARRAY_TASK_ID", "6"),
            ("SLURM_ARRAY_TASK_COUNT", "4"),
            ("SLURM_ARRAY_TASK_MIN", "0"),
            ("SLURM_ARRAY_TASK_STEP", "2"),
        ]))
        .unwrap();
        assert_eq!(s, Shard { index: 3, count: 4 });
        let s = Shard::from_env(env(&[("LSB_JOBINDEX", "2"), ("LSB_JOBINDEX_END", "5")])).unwrap();
        assert_eq!(s, Shard { index: 1, count: 5 });
        assert!(Shard::from_env(env(&[])).is_err());
        assert!(Shard::from_env(env(&[("SLURM_ARRAY_TASK_ID", "3")])).is_err());
        assert!(
            Shard::from_env(env(&[
                ("SLURM_ARRAY_TASK_ID", "9"),
                ("SLURM_ARRAY_TASK_COUNT", "4")
            ]))
            .is_err()
        );
        assert!(Shard::from_env(env(&[("LSB_JOBINDEX", "0"), ("LSB_JOBINDEX_END", "5")])).is_err());
    }
}
