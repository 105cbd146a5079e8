//! `sweep`, `merge`, `ranges` and `propose` through the binary, on fig. 8 at a tiny size:
//! the table's shape and order do not depend on `--jobs`, the Pareto columns are right,
//! shards partition the points and merge back to the unsharded table, plots are written,
//! and a proposal meets its target when simulated.

use convpipe::explore::Table;
use convpipe::hw::HwConfig;
use convpipe::simulate::{SimulateOptions, simulate};
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

const BIN: &str = env!("CARGO_BIN_EXE_convpipe");
const SIZE: &str = "24";

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn scene() -> PathBuf {
    root().join("scenes/fig8.toml")
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("convpipe-sweep-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d.join(name)
}

fn run(args: &[&str], envs: &[(&str, &str)]) -> Output {
    let mut c = Command::new(BIN);
    c.args(args).current_dir(root());
    for k in [
        "SLURM_ARRAY_TASK_ID",
        "SLURM_ARRAY_TASK_COUNT",
        "LSB_JOBINDEX",
    ] {
        c.env_remove(k);
    }
    for (k, v) in envs {
        c.env(k, v);
    }
    c.output().unwrap()
}

fn ok(out: &Output) {
    assert!(
        out.status.success(),
        "exit {:?}\nstdout: {}\nstderr: {}",
        out.status.code(),
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
}

const VARY: [&str; 4] = [
    "--vary",
    "formats.coefficient.frac=14..30:8",
    "--vary",
    "root_solver.subintervals=1,2",
];

fn sweep(csv: &Path, extra: &[&str], envs: &[(&str, &str)]) -> Table {
    let s = scene();
    let mut args = vec![
        "sweep",
        s.to_str().unwrap(),
        "--csv",
        csv.to_str().unwrap(),
        "--width",
        SIZE,
        "--height",
        SIZE,
    ];
    args.extend(VARY);
    args.extend(extra);
    let out = run(&args, envs);
    ok(&out);
    Table::read(csv).unwrap()
}

/// The table without `wall_ms`, the one column that measures the host.
fn without_wall(t: &Table) -> Table {
    let c = t.column("wall_ms").unwrap();
    let mut t = t.clone();
    t.header.remove(c);
    for r in &mut t.rows {
        r.remove(c);
    }
    t
}

fn col<'a>(t: &'a Table, name: &str) -> Vec<&'a str> {
    let c = t.column(name).unwrap_or_else(|| panic!("no column {name}"));
    t.rows.iter().map(|r| r[c].as_str()).collect()
}

fn floats(t: &Table, name: &str) -> Vec<f64> {
    t.floats(name, Path::new("t")).unwrap()
}

#[test]
fn table_shape_and_order_do_not_depend_on_jobs_and_shards_merge_to_it() {
    let one = sweep(&tmp("j1.csv"), &["--jobs", "1"], &[]);
    let svg = tmp("plot.svg");
    let two = sweep(
        &tmp("j2.csv"),
        &["--jobs", "2", "--plot", svg.to_str().unwrap()],
        &[],
    );

    // Shape: point, the keys, every metric, then the tail columns; one row per point of
    // the cross product, in point order, the last key fastest.
    assert_eq!(
        one.header[..3],
        [
            "point",
            "formats.coefficient.frac",
            "root_solver.subintervals"
        ]
    );
    for c in [
        "coverage_mismatch",
        "coverage_mismatch_frac",
        "depth_rmse",
        "depth_p99_abs",
        "depth_max_abs",
        "depth_p99_lsb16",
        "normal_mean_deg",
        "normal_max_deg",
        "psnr_db",
        "cycles",
        "fps",
        "fmax_mhz",
        "fps_at_fmax",
        "area",
        "area_source",
        "overflows",
        "wall_ms",
        "sweep_points",
        "pareto",
        "pareto_area",
    ] {
        assert!(one.column(c).is_some(), "column {c}");
    }
    assert_eq!(one.rows.len(), 3 * 2);
    assert_eq!(col(&one, "point"), ["0", "1", "2", "3", "4", "5"]);
    assert_eq!(
        col(&one, "formats.coefficient.frac"),
        ["14", "14", "22", "22", "30", "30"]
    );
    assert_eq!(
        col(&one, "root_solver.subintervals"),
        ["1", "2", "1", "2", "1", "2"]
    );
    assert!(one.rows.iter().all(|r| r.len() == one.header.len()));
    // Every number the same whatever --jobs.
    assert_eq!(without_wall(&one), without_wall(&two));

    // Error falls as the coefficient fractions grow (per sub-interval setting).
    let d = floats(&one, "depth_p99_abs");
    for s in 0..2 {
        assert!(d[s] > d[2 + s] && d[2 + s] >= d[4 + s], "{d:?}");
    }
    assert!(floats(&one, "cycles").iter().all(|&c| c > 0.0));
    assert!(floats(&one, "area").iter().all(|&c| c > 0.0));
    assert!(col(&one, "area_source").iter().all(|&s| s == "model"));
    assert!(col(&one, "sweep_points").iter().all(|&s| s == "6"));

    // The Pareto columns match the definition on the rows written.
    check_pareto(&one, "pareto", "cycles");
    check_pareto(&one, "pareto_area", "area");

    // Plots: an SVG with drawn points.
    let text = std::fs::read_to_string(&svg).unwrap();
    assert!(
        text.starts_with("<svg") && text.contains("<circle"),
        "{}",
        text.len()
    );

    // Shards: three parts, by K/N and by a Slurm array environment, partition the points
    // and merge to the unsharded table.
    let mut parts = Vec::new();
    let mut seen = Vec::new();
    for k in 1..=3 {
        let p = tmp(&format!("part{k}.csv"));
        let t = if k == 2 {
            let id = (k - 1).to_string();
            sweep(
                &p,
                &["--shard", "auto", "--jobs", "2"],
                &[
                    ("SLURM_ARRAY_TASK_ID", id.as_str()),
                    ("SLURM_ARRAY_TASK_COUNT", "3"),
                    ("SLURM_ARRAY_TASK_MIN", "0"),
                ],
            )
        } else {
            sweep(&p, &["--shard", &format!("{k}/3"), "--jobs", "1"], &[])
        };
        seen.extend(col(&t, "point").iter().map(|p| p.parse::<usize>().unwrap()));
        parts.push(p);
    }
    seen.sort();
    assert_eq!(seen, (0..6).collect::<Vec<_>>());
    let merged = tmp("merged.csv");
    let png = tmp("merged.png");
    let mut args = vec!["merge"];
    // Out of order on purpose.
    for p in parts.iter().rev() {
        args.push(p.to_str().unwrap());
    }
    args.extend([
        "-o",
        merged.to_str().unwrap(),
        "--plot",
        png.to_str().unwrap(),
    ]);
    ok(&run(&args, &[]));
    let m = Table::read(&merged).unwrap();
    assert_eq!(without_wall(&m), without_wall(&one));
    let bytes = std::fs::read(&png).unwrap();
    assert!(bytes.len() > 1000 && &bytes[1..4] == b"PNG");

    // A missing part is reported by its points, those after the last part present too.
    for (have, missing) in [([0, 2], "1, 4"), ([0, 1], "2, 5")] {
        let out = run(
            &[
                "merge",
                parts[have[0]].to_str().unwrap(),
                parts[have[1]].to_str().unwrap(),
                "-o",
                tmp("gap.csv").to_str().unwrap(),
            ],
            &[],
        );
        assert_eq!(out.status.code(), Some(1));
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(
            err.contains(&format!("2 point(s) missing ({missing})")),
            "{err}"
        );
    }
}

/// A sweep killed part-way (rows in the order points finished, a last row cut short)
/// resumed with `--resume` gives the uninterrupted table: the rows it had are kept as they
/// were, the others computed.
#[test]
fn an_interrupted_sweep_resumes_to_the_uninterrupted_table() {
    let whole = sweep(&tmp("whole.csv"), &["--jobs", "2"], &[]);
    // What a killed run leaves: the header, two rows out of order, half a row.
    let partial = tmp("partial.csv");
    let mut text = whole.header.join(",") + "\n";
    for i in [3, 0] {
        text += &whole.rows[i].join(",");
        text += "\n";
    }
    text += &whole.rows[4].join(",")[..20];
    std::fs::write(&partial, text).unwrap();
    let resumed = sweep(&partial, &["--jobs", "1", "--resume"], &[]);
    assert_eq!(without_wall(&resumed), without_wall(&whole));
    // The rows it had were not computed again.
    for i in [0, 3] {
        assert_eq!(resumed.rows[i], whole.rows[i]);
    }
    // Resuming a complete table computes nothing and changes nothing.
    let again = sweep(&partial, &["--resume"], &[]);
    assert_eq!(again, resumed);

    // Killed for real while it runs: whatever it wrote resumes to the same table.
    let killed = tmp("killed.csv");
    let s = scene();
    let mut args = vec![
        "sweep".to_string(),
        s.to_str().unwrap().to_string(),
        "--csv".into(),
        killed.to_str().unwrap().into(),
        "--width".into(),
        SIZE.into(),
        "--height".into(),
        SIZE.into(),
        "--jobs".into(),
        "1".into(),
    ];
    args.extend(VARY.iter().map(|a| a.to_string()));
    let mut child = Command::new(BIN)
        .args(&args)
        .current_dir(root())
        .spawn()
        .unwrap();
    let t0 = std::time::Instant::now();
    loop {
        let rows = std::fs::read_to_string(&killed)
            .map(|t| t.lines().count())
            .unwrap_or(0);
        if rows >= 3 || child.try_wait().unwrap().is_some() {
            break;
        }
        assert!(t0.elapsed().as_secs() < 300, "the sweep wrote no rows");
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    let _ = child.kill();
    let _ = child.wait();
    let resumed = sweep(&killed, &["--jobs", "2", "--resume"], &[]);
    assert_eq!(without_wall(&resumed), without_wall(&whole));

    // A table of another sweep is not resumed.
    let other = tmp("other.csv");
    std::fs::write(&other, std::fs::read(&partial).unwrap()).unwrap();
    let s = scene();
    let out = run(
        &[
            "sweep",
            s.to_str().unwrap(),
            "--csv",
            other.to_str().unwrap(),
            "--width",
            SIZE,
            "--height",
            SIZE,
            "--vary",
            "formats.coefficient.frac=14..30:4",
            "--vary",
            "root_solver.subintervals=1,2",
            "--resume",
        ],
        &[],
    );
    assert_eq!(out.status.code(), Some(2));
    assert!(
        String::from_utf8_lossy(&out.stderr).contains("not this sweep"),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

/// `column` is true exactly where no other row is at least as good in error and in
/// `price` and strictly better in one (error: depth p99, then coverage mismatch), and the
/// row drew some of what golden drew (a row sharing no hit pixel is never on it).
fn check_pareto(t: &Table, column: &str, price: &str) {
    let both = floats(t, "pixels_both_hit");
    let miss = floats(t, "coverage_mismatch");
    let d: Vec<f64> = floats(t, "depth_p99_abs")
        .into_iter()
        .enumerate()
        .map(|(i, d)| {
            if both[i] == 0.0 && miss[i] > 0.0 {
                f64::INFINITY
            } else {
                d
            }
        })
        .collect();
    let c = floats(t, "coverage_mismatch_frac");
    let p = floats(t, price);
    let on = col(t, column);
    for i in 0..t.rows.len() {
        let dominated = (0..t.rows.len()).any(|j| {
            let e = (d[j], c[j]).partial_cmp(&(d[i], c[i])).unwrap();
            j != i && e.is_le() && p[j] <= p[i] && (e.is_lt() || p[j] < p[i])
        });
        let want = d[i].is_finite() && !dominated;
        assert_eq!(on[i] == "true", want, "row {i} of {column}");
    }
}

#[test]
fn merge_recomputes_pareto_on_a_constructed_table() {
    let header = convpipe::explore::table::header(&["k".to_string()]);
    let idx = |n: &str| header.iter().position(|h| h == n).unwrap();
    // (point, depth_p99_abs, coverage_mismatch_frac, cycles, area)
    let data = [
        (0, 3.0, 0.0, 100, 9.0),
        (1, 1.0, 0.0, 200, 5.0),
        (2, 1.0, 0.5, 150, 5.0),
        (3, 0.5, 0.0, 300, 20.0),
        (4, 2.0, 0.0, 300, 1.0),
    ];
    let mut parts = Vec::new();
    for (k, rows) in [&data[..2], &data[2..]].iter().enumerate() {
        let mut t = Table {
            header: header.clone(),
            rows: Vec::new(),
        };
        for &(p, d, c, cy, co) in rows.iter() {
            let mut r = vec!["0".to_string(); header.len()];
            r[0] = p.to_string();
            r[1] = "1".into();
            r[idx("pixels_both_hit")] = "10".into();
            r[idx("depth_p99_abs")] = d.to_string();
            r[idx("coverage_mismatch_frac")] = c.to_string();
            r[idx("cycles")] = cy.to_string();
            r[idx("area")] = co.to_string();
            r[idx("sweep_points")] = "5".into();
            r[idx("pareto")] = "stale".into();
            r[idx("pareto_area")] = "stale".into();
            t.rows.push(r);
        }
        let path = tmp(&format!("constructed{k}.csv"));
        t.write(&path).unwrap();
        parts.push(path);
    }
    let out = tmp("constructed.csv");
    ok(&run(
        &[
            "merge",
            parts[0].to_str().unwrap(),
            parts[1].to_str().unwrap(),
            "-o",
            out.to_str().unwrap(),
        ],
        &[],
    ));
    let t = Table::read(&out).unwrap();
    // Cycles: 0 cheapest; 2 beats 0 on depth; 1 has 2's depth but better coverage and more
    // cycles: neither dominates; 3 is the most exact; 4 is dearer than 1 and worse.
    assert_eq!(col(&t, "pareto"), ["true", "true", "true", "true", "false"]);
    // Area: 4 smallest; 1 beats 2 at equal area on coverage; 3 most exact; 0 dominated.
    assert_eq!(
        col(&t, "pareto_area"),
        ["false", "true", "false", "true", "true"]
    );
    check_pareto(&t, "pareto", "cycles");
    check_pareto(&t, "pareto_area", "area");
}

#[test]
fn bad_keys_and_values_are_input_errors_naming_the_key() {
    let s = scene();
    for (vary, needle) in [
        (
            "formats.coefficient.fraction=3",
            "formats.coefficient.fraction",
        ),
        ("depth.levels=0..2", "depth.levels"),
        ("timing.nope.x=1", "timing.nope.x"),
        ("formats.field.bits=99", "formats.field"),
    ] {
        let out = run(
            &[
                "sweep",
                s.to_str().unwrap(),
                "--vary",
                vary,
                "--csv",
                tmp("bad.csv").to_str().unwrap(),
            ],
            &[],
        );
        assert_eq!(out.status.code(), Some(2), "{vary}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(needle), "{vary}: {err}");
    }
    let out = run(
        &[
            "sweep",
            s.to_str().unwrap(),
            "--shard",
            "auto",
            "--csv",
            tmp("bad.csv").to_str().unwrap(),
        ],
        &[],
    );
    assert_eq!(out.status.code(), Some(2));
}

#[test]
fn ranges_and_a_proposal_that_meets_its_target_when_simulated() {
    let s = scene();
    let out = run(
        &[
            "ranges",
            s.to_str().unwrap(),
            "--width",
            "16",
            "--height",
            "16",
        ],
        &[],
    );
    ok(&out);
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        text.contains("coefficient") && text.contains("field"),
        "{text}"
    );

    let proposed = tmp("proposed.toml");
    let out = run(
        &[
            "propose",
            s.to_str().unwrap(),
            "--target-depth-lsb",
            "4",
            "--target-coverage",
            "0.01",
            "--width",
            "16",
            "--height",
            "16",
            "-o",
            proposed.to_str().unwrap(),
        ],
        &[],
    );
    ok(&out);
    let cfg = HwConfig::load(&proposed).unwrap();
    let default = HwConfig::default_config();
    // Fewer bits than the recommended widths, and still on target.
    assert!(cfg.formats.coefficient.bits < default.formats.coefficient.bits);
    assert!(cfg.formats.field.bits <= default.formats.field.bits);
    let scene = convpipe::scene::Scene::load(&s).unwrap().with_size(16, 16);
    let sim = simulate(&scene, &cfg, &proposed, &SimulateOptions::default()).unwrap();
    assert!(
        sim.error.depth_p99_lsb16 <= 4.0,
        "{}",
        sim.error.depth_p99_lsb16
    );
    assert!(sim.error.coverage_mismatch_frac <= 0.01);
    assert!(sim.cost.total > 0.0);
}

#[test]
fn plots_are_written_without_a_system_font() {
    // A fontconfig configuration with no font directory: labels cannot be laid out, and
    // the figure must still be written (without text).
    let conf = tmp("no-fonts.conf");
    std::fs::write(
        &conf,
        "<?xml version=\"1.0\"?>\n<fontconfig></fontconfig>\n",
    )
    .unwrap();
    let header = convpipe::explore::table::header(&["k".to_string()]);
    let mut t = Table {
        header: header.clone(),
        rows: Vec::new(),
    };
    for p in 0..3 {
        let mut r = vec!["0".to_string(); header.len()];
        r[0] = p.to_string();
        r[1] = (p * 2).to_string();
        r[header.iter().position(|h| h == "cycles").unwrap()] = (100 + p).to_string();
        r[header.iter().position(|h| h == "pixels_both_hit").unwrap()] = "5".into();
        r[header.iter().position(|h| h == "sweep_points").unwrap()] = "3".into();
        r[header.iter().position(|h| h == "depth_p99_abs").unwrap()] = format!("1e-{p}");
        t.rows.push(r);
    }
    let csv = tmp("nofont.csv");
    t.write(&csv).unwrap();
    for ext in ["svg", "png"] {
        let plot = tmp(&format!("nofont.{ext}"));
        let out = run(
            &[
                "merge",
                csv.to_str().unwrap(),
                "-o",
                tmp("nofont-merged.csv").to_str().unwrap(),
                "--plot",
                plot.to_str().unwrap(),
            ],
            &[("FONTCONFIG_FILE", conf.to_str().unwrap())],
        );
        ok(&out);
        assert!(std::fs::metadata(&plot).unwrap().len() > 500, "{ext}");
    }
}
