//! Shared by the tests that run the RTL benches (`tests/rtl_*.rs`): the repository's
//! paths, a scratch directory per test, the simulator `run_bench.py` would use, and the
//! bench runner itself.

use std::path::{Path, PathBuf};
use std::process::Command;

/// A path inside the repository.
pub fn repo(p: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(p)
}

/// An empty scratch directory named for this test crate, process and `name`.
pub fn temp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!(
        "convpipe-{}-{}-{name}",
        env!("CARGO_CRATE_NAME"),
        std::process::id()
    ));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// The simulator the benches run on (`run_bench.py --simulator`), or `None` when they
/// are skipped: on purpose (`CONVPIPE_SKIP_RTL=1`) or because cocotb or every simulator
/// is missing, which is said on stderr.
pub fn simulator() -> Option<String> {
    if std::env::var("CONVPIPE_SKIP_RTL").is_ok_and(|v| v == "1") {
        eprintln!("CONVPIPE_SKIP_RTL=1: RTL benches skipped");
        return None;
    }
    let o = Command::new("python3")
        .arg(repo("hw_model/rtl/run_bench.py"))
        .arg("--simulator")
        .output();
    match o {
        Ok(o) if o.status.success() => Some(String::from_utf8_lossy(&o.stdout).trim().into()),
        Ok(o) => {
            eprintln!(
                "RTL benches skipped: {} (install them as .ci/run does)",
                String::from_utf8_lossy(&o.stderr).trim()
            );
            None
        }
        Err(e) => {
            eprintln!("RTL benches skipped: python3: {e}");
            None
        }
    }
}

/// `run_bench.py DIR UNITS...` (every unit with RTL when `units` is empty), with `env`
/// added: its exit status and everything it printed.
pub fn run_bench(dir: &Path, units: &[&str], env: &[(&str, &str)]) -> (Option<i32>, String) {
    let mut c = Command::new("python3");
    c.arg(repo("hw_model/rtl/run_bench.py"))
        .arg(dir)
        .args(units);
    for (k, v) in env {
        c.env(k, v);
    }
    let o = c.output().unwrap();
    let text =
        String::from_utf8_lossy(&o.stdout).into_owned() + &String::from_utf8_lossy(&o.stderr);
    (o.status.code(), text)
}

/// A seeded stream of 64-bit words (splitmix64): the random operands of the building
/// blocks' and function units' benches.
#[allow(dead_code)] // the vector benches draw no random operands
pub fn stream(seed: u64) -> impl FnMut() -> u64 {
    let mut s = seed;
    move || {
        s = s.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = s;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }
}
