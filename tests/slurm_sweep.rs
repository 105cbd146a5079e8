//! A sweep as a job array on a real Slurm: `tools/slurm/local-cluster.sh` brings up a
//! one-node cluster on 127.0.0.1, `tools/slurm/sweep-array.sh` submits fig. 8 as three
//! array tasks with `--shard auto`, one task is cancelled with `scancel` while it runs and
//! another exits with an error; the script resubmits exactly those two and the merged
//! table equals the unsharded sweep's (every column but `wall_ms`, the host's time).
//!
//! Skipped, saying why, where Slurm cannot be installed or started (not root, no apt-get,
//! daemons refused); with `CONVPIPE_REQUIRE_SLURM=1` (CI) that is a failure instead.

use convpipe::explore::Table;
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

const BIN: &str = env!("CARGO_BIN_EXE_convpipe");
const TASKS: usize = 3;
const VARY: [&str; 8] = [
    "--vary",
    "formats.coefficient.frac=14..30:8",
    "--vary",
    "root_solver.subintervals=1,2",
    "--width",
    "32",
    "--height",
    "24",
];

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

fn cluster_cmd(what: &str) -> Output {
    Command::new(root().join("tools/slurm/local-cluster.sh"))
        .arg(what)
        .stdin(Stdio::null())
        .output()
        .expect("run tools/slurm/local-cluster.sh")
}

/// Holds an exclusive lock on a file while it lives: runs of this test from two checkouts
/// on one machine take turns, so that one never stops the cluster the other is using.
struct Turn {
    _lock: std::fs::File,
}

impl Turn {
    fn take() -> Turn {
        use std::os::fd::AsRawFd;
        let f = std::fs::File::create(std::env::temp_dir().join("convpipe-slurm-test.lock"))
            .expect("create the lock file");
        // SAFETY: flock on a file descriptor this File owns.
        let r = unsafe { libc::flock(f.as_raw_fd(), libc::LOCK_EX) };
        assert_eq!(r, 0, "flock: {}", std::io::Error::last_os_error());
        Turn { _lock: f }
    }
}

/// The cluster for the test's length: started if it was not running, stopped again then
/// (also when the test fails); a cluster that was already running is left running.
struct Cluster {
    slurm_conf: String,
    started: bool,
    cancel: Vec<String>,
    _turn: Turn,
}

impl Cluster {
    fn up() -> Result<Cluster, String> {
        let turn = Turn::take();
        let was_running = cluster_cmd("status").status.success();
        let out = cluster_cmd("start");
        let stderr = text(&out.stderr);
        if !out.status.success() {
            return Err(stderr.trim().to_string());
        }
        let slurm_conf = text(&out.stdout)
            .lines()
            .find_map(|l| l.strip_prefix("export SLURM_CONF="))
            .map(str::to_string)
            .ok_or_else(|| format!("start printed no SLURM_CONF line: {stderr}"))?;
        Ok(Cluster {
            slurm_conf,
            started: !was_running,
            cancel: Vec::new(),
            _turn: turn,
        })
    }

    fn cmd(&self, prog: &str) -> Command {
        let mut c = Command::new(prog);
        c.env("SLURM_CONF", &self.slurm_conf).stdin(Stdio::null());
        c
    }

    /// Stop the cluster if the test started it: afterwards nothing runs and its state
    /// directory is gone.
    fn down(mut self) {
        if std::mem::take(&mut self.started) {
            let out = cluster_cmd("stop");
            assert!(out.status.success(), "stop: {}", text(&out.stderr));
            assert!(!cluster_cmd("status").status.success(), "still running");
            let dir = self.slurm_conf.trim_end_matches("/slurm.conf");
            assert!(!Path::new(dir).exists(), "{dir} left behind");
        }
    }
}

/// On a failed assertion: cancel the hung task, stop a cluster the test started.
impl Drop for Cluster {
    fn drop(&mut self) {
        for job in &self.cancel {
            let _ = self.cmd("scancel").arg(job).status();
        }
        if self.started {
            let _ = cluster_cmd("stop");
        }
    }
}

/// The table without `wall_ms`, the one column that measures the host.
fn without_wall(t: &Table) -> Table {
    let c = t.column("wall_ms").expect("wall_ms column");
    let mut t = t.clone();
    t.header.remove(c);
    for r in &mut t.rows {
        r.remove(c);
    }
    t
}

/// A stand-in for the binary that injects the faults once: task 2's first sweep hangs (and
/// records its task as `ARRAYJOB_TASK`, the name scancel knows it by) until it is cancelled, task 3's first sweep exits 1; everything
/// else is the real binary.
fn faulty_binary(work: &Path) -> PathBuf {
    let w = work.display();
    let script = format!(
        r#"#!/bin/sh
case "$1:$SLURM_ARRAY_TASK_ID" in
sweep:2)
    if mkdir "{w}/hang.once" 2>/dev/null; then
        echo "${{SLURM_ARRAY_JOB_ID}}_$SLURM_ARRAY_TASK_ID" >"{w}/hang.tmp" && mv "{w}/hang.tmp" "{w}/hang.job"
        exec sleep 300
    fi ;;
sweep:3)
    if mkdir "{w}/fail.once" 2>/dev/null; then
        echo "injected failure" >&2
        exit 1
    fi ;;
esac
exec "{BIN}" "$@"
"#
    );
    let p = work.join("convpipe-faulty");
    std::fs::write(&p, script).unwrap();
    let _ = Command::new("chmod").arg("+x").arg(&p).status();
    p
}

fn wait_for(what: &str, limit: Duration, mut done: impl FnMut() -> bool) {
    let t0 = Instant::now();
    while !done() {
        assert!(t0.elapsed() < limit, "gave up waiting for {what}");
        std::thread::sleep(Duration::from_millis(200));
    }
}

#[test]
fn array_sweep_recovers_a_cancelled_and_a_failed_task_and_merges_to_the_unsharded_table() {
    let mut cluster = match Cluster::up() {
        Ok(c) => c,
        Err(why) => {
            assert!(
                std::env::var_os("CONVPIPE_REQUIRE_SLURM").is_none(),
                "CONVPIPE_REQUIRE_SLURM is set but the cluster did not start: {why}"
            );
            eprintln!("slurm_sweep: skipped: no Slurm here: {why}");
            return;
        }
    };
    let work = std::env::temp_dir().join(format!("convpipe-slurm-sweep-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&work);
    std::fs::create_dir_all(&work).unwrap();
    let out = work.join("out");
    let scene = root().join("scenes/fig8.toml");

    let mut driver = cluster
        .cmd(root().join("tools/slurm/sweep-array.sh").to_str().unwrap())
        .arg(faulty_binary(&work))
        .arg(&scene)
        .arg(TASKS.to_string())
        .arg("1")
        .arg(&out)
        .args(VARY)
        .current_dir(root())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("run tools/slurm/sweep-array.sh");

    // Task 2 runs (it hangs): cancel it as a user or the scheduler's time limit would.
    let hang = work.join("hang.job");
    wait_for("task 2 to run", Duration::from_secs(90), || hang.exists());
    let job = std::fs::read_to_string(&hang).unwrap().trim().to_string();
    cluster.cancel.push(job.clone());
    // scancel exits 0 even for an unknown job: its message is the failure.
    let s = cluster.cmd("scancel").arg(&job).output().unwrap();
    assert!(
        s.status.success() && s.stderr.is_empty(),
        "scancel {job}: {}",
        text(&s.stderr)
    );

    let t0 = Instant::now();
    let done = loop {
        if let Some(s) = driver.try_wait().unwrap() {
            break s;
        }
        if t0.elapsed() > Duration::from_secs(150) {
            let _ = driver.kill();
            let o = driver.wait_with_output().unwrap();
            panic!(
                "sweep-array.sh did not finish in 150 s:\n{}",
                text(&o.stderr)
            );
        }
        std::thread::sleep(Duration::from_millis(200));
    };
    let output = driver.wait_with_output().unwrap();
    let log = text(&output.stderr);
    assert!(done.success(), "sweep-array.sh failed:\n{log}");

    // Exactly the cancelled and the failed task were run again, naming their parts; the
    // first array's tasks took theirs from Slurm's variables.
    assert!(log.contains("task(s) 1-3 of 3"), "{log}");
    assert!(log.contains("resubmitting task(s) 2,3 (attempt 1"), "{log}");
    assert!(!log.contains("attempt 2"), "{log}");
    // The first merge saw the gaps the two failed parts left.
    assert!(log.contains("point(s) missing"), "{log}");
    let task_log = |k: usize, attempt: usize| {
        std::fs::read_to_string(out.join(format!("logs/task-{k}.{attempt}.out")))
            .unwrap_or_default()
    };
    assert!(
        task_log(1, 0).contains("--shard auto"),
        "{}",
        task_log(1, 0)
    );
    assert!(
        task_log(3, 0).contains("injected failure"),
        "{}",
        task_log(3, 0)
    );
    for k in [2, 3] {
        assert!(
            task_log(k, 1).contains(&format!("--shard {k}/{TASKS}")),
            "{}",
            task_log(k, 1)
        );
    }
    assert!(!out.join("logs/task-1.1.out").exists());

    // The merged table is the unsharded sweep's, row for row.
    let whole = work.join("whole.csv");
    let s = Command::new(BIN)
        .arg("sweep")
        .arg(&scene)
        .args(VARY)
        .arg("--csv")
        .arg(&whole)
        .current_dir(root())
        .env_remove("SLURM_ARRAY_TASK_ID")
        .env_remove("LSB_JOBINDEX")
        .output()
        .unwrap();
    assert!(s.status.success(), "{}", text(&s.stderr));
    let merged = Table::read(&out.join("sweep.csv")).unwrap();
    let whole = Table::read(&whole).unwrap();
    assert_eq!(merged.rows.len(), 6);
    assert_eq!(without_wall(&merged), without_wall(&whole));

    cluster.cancel.clear();
    cluster.down();
    let _ = std::fs::remove_dir_all(&work);
}
