//! The command line as a daily tool: progress that a log can read (stderr a file), outputs
//! that cannot be made refused before any model runs, and reports that name the
//! configuration actually read.

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};

const BIN: &str = env!("CARGO_BIN_EXE_convpipe");

fn repo(p: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(p)
}

fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("convpipe-wf-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Run with stderr redirected to a file (not a pipe, not a terminal), as a batch job's
/// log is; returns the output (stderr empty) and the file's text.
fn run_logged(args: &[&str], log: &Path) -> (Output, String) {
    let file = std::fs::File::create(log).unwrap();
    let out = Command::new(BIN)
        .args(args)
        .stderr(Stdio::from(file))
        .output()
        .unwrap();
    (out, std::fs::read_to_string(log).unwrap())
}

fn run(args: &[&str]) -> Output {
    Command::new(BIN).args(args).output().unwrap()
}

/// The stage lines of `log` must be `job: [k/n] name` for each name in order, then a
/// `done` line, with no terminal control characters.
fn assert_stage_lines(log: &str, job: &str, names: &[&str]) {
    assert!(
        !log.contains('\x1b') && !log.contains('\r'),
        "terminal codes in a log: {log:?}"
    );
    let lines: Vec<&str> = log.lines().collect();
    assert_eq!(lines.len(), names.len() + 1, "{log}");
    for (k, (line, name)) in lines.iter().zip(names).enumerate() {
        let head = format!("{job}: [{}/{}] {name} (started at ", k + 1, names.len());
        assert!(line.starts_with(&head), "line {k}: {line:?}, want {head:?}");
    }
    assert!(
        lines[names.len()].starts_with(&format!("{job}: done in ")),
        "{log}"
    );
}

#[test]
fn progress_to_a_file_is_one_plain_line_per_stage() {
    let dir = temp_dir("progress");
    let fig8 = repo("scenes/fig8.toml");
    let fig8 = fig8.to_str().unwrap();
    let log = dir.join("log.txt");
    let sim = dir.join("sim");
    let (out, text) = run_logged(
        &[
            "simulate",
            fig8,
            "--width",
            "24",
            "--height",
            "24",
            "-o",
            sim.to_str().unwrap(),
        ],
        &log,
    );
    assert!(out.status.success(), "{text}");
    assert_stage_lines(
        &text,
        "simulate",
        &[
            "bit-accurate model",
            "timing model, golden model beside it",
            "FIFO depths",
        ],
    );
    assert!(String::from_utf8_lossy(&out.stdout).contains("cycles"));

    let vec_dir = dir.join("vec");
    let (out, text) = run_logged(
        &[
            "vectors",
            fig8,
            "--width",
            "16",
            "--height",
            "16",
            "--limit",
            "5",
            "-o",
            vec_dir.to_str().unwrap(),
        ],
        &log,
    );
    assert!(out.status.success(), "{text}");
    assert_stage_lines(&text, "vectors", &["recording and writing vectors"]);

    let suite = dir.join("suite");
    std::fs::create_dir_all(&suite).unwrap();
    std::fs::copy(repo("scenes/fig2.toml"), suite.join("a.toml")).unwrap();
    std::fs::copy(repo("scenes/fig8.toml"), suite.join("b.toml")).unwrap();
    let (out, text) = run_logged(
        &[
            "stability",
            "--scenes",
            suite.to_str().unwrap(),
            "--width",
            "12",
            "--height",
            "12",
            "--out",
            dir.join("suite.md").to_str().unwrap(),
        ],
        &log,
    );
    assert!(out.status.success(), "{text}");
    assert_stage_lines(&text, "stability", &["a.toml", "b.toml"]);

    let fig2 = repo("scenes/fig2.toml");
    let (out, text) = run_logged(
        &[
            "bench-methods",
            fig2.to_str().unwrap(),
            "--width",
            "12",
            "--height",
            "12",
            "--methods",
            "rays-bv,subdivision",
        ],
        &log,
    );
    assert!(out.status.success(), "{text}");
    assert_stage_lines(
        &text,
        "bench-methods",
        &[
            "building shells",
            "reference render",
            "rays-bv",
            "subdivision",
        ],
    );

    // `--progress none`: nothing on stderr.
    let (out, text) = run_logged(
        &[
            "simulate",
            fig8,
            "--width",
            "8",
            "--height",
            "8",
            "-o",
            sim.to_str().unwrap(),
            "--progress",
            "none",
        ],
        &log,
    );
    assert!(out.status.success());
    assert_eq!(text, "");
}

/// One command with an output that cannot be made: exit 2, one line naming the option
/// and the fix, and no model started (no stage line, no other output written).
fn assert_refused(args: &[&str], flag: &str, log: &Path, not_written: &[&Path]) {
    let (out, text) = run_logged(args, log);
    assert_eq!(out.status.code(), Some(2), "{args:?}: {text}");
    assert_eq!(text.lines().count(), 1, "{args:?}: {text}");
    assert!(
        text.starts_with(&format!(
            "convpipe: <command line>: {flag}: cannot create output"
        )),
        "{args:?}: {text}"
    );
    assert!(
        text.trim_end()
            .ends_with(&format!("; choose another {flag}")),
        "{args:?}: {text}"
    );
    assert!(!text.contains("os error"), "{args:?}: {text}");
    assert!(!text.contains("[1/"), "{args:?}: a model started: {text}");
    for p in not_written {
        assert!(!p.exists(), "{args:?} wrote {}", p.display());
    }
}

#[test]
fn an_output_that_cannot_be_made_is_refused_before_any_model_runs() {
    let dir = temp_dir("outputs");
    let log = dir.join("log.txt");
    let afile = dir.join("afile");
    std::fs::write(&afile, "x").unwrap();
    let a = afile.to_str().unwrap();
    let under = afile.join("x.json");
    let under = under.to_str().unwrap();
    let fig8 = repo("scenes/fig8.toml");
    let s = fig8.to_str().unwrap();
    let good = dir.join("good");
    let g = |n: &str| good.join(n).to_string_lossy().into_owned();
    // A full-size simulate takes many seconds; a refusal happens before it starts.
    assert_refused(
        &["simulate", s, "--out", a, "--progress", "plain"],
        "--out",
        &log,
        &[],
    );
    let text = std::fs::read_to_string(&log).unwrap();
    assert!(
        text.contains(&format!(
            "cannot create output directory '{a}': a file of that name exists; choose another --out"
        )),
        "{text}"
    );
    assert_refused(
        &[
            "simulate",
            s,
            "--out",
            &g("sim"),
            "--vcd",
            under,
            "--progress",
            "plain",
        ],
        "--vcd",
        &log,
        &[&good.join("sim")],
    );
    assert_refused(
        &[
            "vectors",
            s,
            "--out",
            &format!("{a}/v"),
            "--progress",
            "plain",
        ],
        "--out",
        &log,
        &[],
    );
    assert_refused(
        &["render", s, "-o", &g("r.png"), "--stats", under],
        "--stats",
        &log,
        &[&good.join("r.png")],
    );
    assert_refused(
        &[
            "render",
            s,
            "-o",
            &g("r.png"),
            "--depth",
            dir.to_str().unwrap(),
        ],
        "--depth",
        &log,
        &[&good.join("r.png")],
    );
    assert_refused(&["render", s, "-o", under], "-o", &log, &[]);
    assert_refused(
        &["compare", s, "--a", "golden", "--b", "hw", "--json", under],
        "--json",
        &log,
        &[],
    );
    assert_refused(&["check", s, "--json", under], "--json", &log, &[]);
    assert_refused(&["ranges", s, "--json", under], "--json", &log, &[]);
    assert_refused(
        &["propose", s, "--target-depth-lsb", "1", "-o", under],
        "-o",
        &log,
        &[],
    );
    assert_refused(
        &[
            "sweep",
            s,
            "--vary",
            "units.root_solver.lanes=4,8",
            "--csv",
            &g("t.csv"),
            "--plot",
            &format!("{a}/p.svg"),
        ],
        "--plot",
        &log,
        &[&good.join("t.csv")],
    );
    assert_refused(
        &[
            "sweep",
            s,
            "--vary",
            "units.root_solver.lanes=4,8",
            "--csv",
            under,
        ],
        "--csv",
        &log,
        &[],
    );
    assert_refused(&["stability", "--out", under], "--out", &log, &[]);
    assert_refused(
        &["bench-methods", s, "--json", under, "--progress", "plain"],
        "--json",
        &log,
        &[],
    );
    assert_refused(&["merge", a, "-o", under], "-o", &log, &[]);
    assert!(!good.exists(), "a refused run created {}", good.display());
    assert_eq!(std::fs::read_to_string(&afile).unwrap(), "x");
}

/// Outside the repository the default configuration is the compiled-in copy; reports
/// and messages say so rather than name a file that is not there.
#[test]
fn reports_name_the_configuration_actually_read() {
    let dir = temp_dir("builtin");
    let fig8 = repo("scenes/fig8.toml");
    let out = Command::new(BIN)
        .current_dir(&dir)
        .args(["simulate", fig8.to_str().unwrap()])
        .args(["--width", "8", "--height", "8", "-o", "sim"])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("sim/report.json")).unwrap())
            .unwrap();
    assert_eq!(report["config_file"], "<built-in hw_model/default.toml>");
    let stats = std::fs::read_to_string(dir.join("sim/stats.txt")).unwrap();
    assert!(stats.contains("# Configuration (<built-in hw_model/default.toml>)"));
    // From the repository, the file itself.
    let out = run(&[
        "simulate",
        fig8.to_str().unwrap(),
        "--hw",
        repo("hw_model/default.toml").to_str().unwrap(),
        "--width",
        "8",
        "--height",
        "8",
        "-o",
        dir.join("sim2").to_str().unwrap(),
    ]);
    assert!(out.status.success());
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("sim2/report.json")).unwrap())
            .unwrap();
    assert!(
        report["config_file"]
            .as_str()
            .unwrap()
            .ends_with("hw_model/default.toml")
    );
}

/// Type errors in the files say what a user writes (`a number`), never Rust's names.
#[test]
fn type_errors_name_no_rust_type() {
    let dir = temp_dir("types");
    let fig8 = std::fs::read_to_string(repo("scenes/fig8.toml")).unwrap();
    let cfg = std::fs::read_to_string(repo("hw_model/default.toml")).unwrap();
    let scene_cases = [
        ("threshold = 0.5", "threshold = \"x\"", "expected a number"),
        ("width = 512", "width = 1.5", "expected a whole number"),
    ];
    let cfg_cases = [
        (
            "bits = 48, frac = 40",
            "bits = 48, frac = 400",
            "expected a whole number from -128 to 127",
        ),
        (
            "lanes = 8",
            "lanes = true",
            "expected a whole number from 0",
        ),
    ];
    let rust = ["f64", "i64", "i8", "u32", "u8", "struct", "sequence"];
    for (from, to, want) in scene_cases {
        let p = dir.join("s.toml");
        std::fs::write(&p, fig8.replacen(from, to, 1)).unwrap();
        let out = run(&["check", p.to_str().unwrap()]);
        let e = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{e}");
        assert!(e.contains(want), "{e}");
        for r in rust {
            assert!(!e.contains(&format!(" {r}")), "{e}");
        }
    }
    for (from, to, want) in cfg_cases {
        assert_eq!(cfg.matches(from).count(), 1, "{from}");
        let p = dir.join("h.toml");
        std::fs::write(&p, cfg.replacen(from, to, 1)).unwrap();
        let out = run(&[
            "simulate",
            repo("scenes/fig8.toml").to_str().unwrap(),
            "--hw",
            p.to_str().unwrap(),
            "-o",
            dir.join("o").to_str().unwrap(),
        ]);
        let e = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{e}");
        assert!(e.contains(want), "{e}");
        for r in rust {
            assert!(!e.contains(&format!(" {r}")), "{e}");
        }
    }
}

/// A reader that stops early (`convpipe … | head -1`) closes stdout: every command then
/// finishes quietly, its files written and its exit code its own, with no panic. Here the
/// pipe is closed before the command writes anything, so every write to stdout fails
/// with EPIPE.
#[test]
fn a_closed_stdout_ends_no_command_in_a_panic() {
    let dir = temp_dir("epipe");
    let fig1 = repo("scenes/fig1.toml");
    let fig1 = fig1.to_str().unwrap();
    let png = dir.join("fig1.png");
    let vectors = dir.join("v");
    let small = ["--width", "16", "--height", "16"];
    let commands: Vec<(Vec<&str>, Option<&Path>)> = vec![
        (
            [&["render", fig1, "-o", png.to_str().unwrap()][..], &small].concat(),
            Some(&png),
        ),
        ([&["ranges", fig1][..], &small].concat(), None),
        (
            [
                &[
                    "vectors",
                    fig1,
                    "--units",
                    "envelope_tester",
                    "--progress",
                    "none",
                    "-o",
                    vectors.to_str().unwrap(),
                ][..],
                &small,
            ]
            .concat(),
            Some(&vectors),
        ),
    ];
    for (args, made) in commands {
        let mut child = Command::new(BIN)
            .args(&args)
            .current_dir(repo(""))
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        drop(child.stdout.take());
        let out = child.wait_with_output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(out.status.success(), "{args:?}: {:?}\n{err}", out.status);
        assert!(
            !err.contains("panicked") && !err.contains("Broken pipe"),
            "{args:?}:\n{err}"
        );
        if let Some(p) = made {
            assert!(p.exists(), "{args:?}: {} not written", p.display());
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
}
