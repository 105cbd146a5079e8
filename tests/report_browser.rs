//! The pages an architect reads (`report.html` of `simulate`, the page of `diff`), opened
//! in a real headless browser (Chromium from the distribution's packages): the page's
//! own script must report that it ran without an error and that every image decoded,
//! and a screenshot must show a drawn page. Without Chromium the test says so and
//! passes, unless `CONVPIPE_REQUIRE_BROWSER=1` (CI), where that is a failure.

use std::path::{Path, PathBuf};
use std::process::Command;

const BIN: &str = env!("CARGO_BIN_EXE_convpipe");

fn repo(p: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(p)
}

fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("convpipe-br-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// The distribution's Chromium, or `None` (a failure when the browser is required).
fn chromium() -> Option<PathBuf> {
    let found = ["chromium", "chromium-browser", "google-chrome"]
        .iter()
        .find_map(|n| {
            std::env::var_os("PATH").and_then(|p| {
                std::env::split_paths(&p)
                    .map(|d| d.join(n))
                    .find(|f| f.is_file())
            })
        });
    if found.is_none() {
        assert!(
            std::env::var("CONVPIPE_REQUIRE_BROWSER").as_deref() != Ok("1"),
            "CONVPIPE_REQUIRE_BROWSER=1 and no chromium on PATH (apt-get install chromium)"
        );
        eprintln!("report_browser: no chromium on PATH; the browser checks are skipped");
    }
    found
}

/// Run headless Chromium on `page` with `args` (a private profile in `dir`), killed
/// after two minutes; returns stdout.
fn browse(browser: &Path, dir: &Path, page: &Path, args: &[&str]) -> String {
    let profile = dir.join(format!("profile-{}", args.len()));
    let url = format!("file://{}", page.canonicalize().unwrap().display());
    let out = Command::new("timeout")
        .arg("120")
        .arg(browser)
        .args([
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--hide-scrollbars",
            "--no-first-run",
        ])
        .arg(format!("--user-data-dir={}", profile.display()))
        .args(args)
        .arg(&url)
        .output()
        .expect("run chromium");
    assert!(
        out.status.success(),
        "chromium on {url}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).into_owned()
}

/// The value of attribute `name` on the `#page-status` element of a dumped DOM.
fn status_attr(dom: &str, name: &str) -> Option<String> {
    let at = dom.find("id=\"page-status\"")?;
    let start = dom[..at].rfind('<')?;
    let end = start + dom[start..].find('>')?;
    let tag = &dom[start..end];
    let key = format!("{name}=\"");
    let v = tag.find(&key)? + key.len();
    Some(tag[v..v + tag[v..].find('"')?].to_string())
}

/// Open `page` in the browser: its script must have run, reported `ok`, and decoded
/// `images` images and at least `charts` charts; the screenshot (kept as `shot`) must be
/// a drawn page, not a blank one.
fn check_in_browser(browser: &Path, dir: &Path, page: &Path, images: usize, charts: usize) {
    let dom = browse(
        browser,
        dir,
        page,
        &["--virtual-time-budget=10000", "--dump-dom"],
    );
    let status = status_attr(&dom, "data-status");
    assert_eq!(
        status.as_deref(),
        Some("ok"),
        "page status of {}: {:?}",
        page.display(),
        dom.find("page-status")
            .map(|i| &dom[i..(i + 300).min(dom.len())])
    );
    let n = |k: &str| -> usize { status_attr(&dom, k).unwrap().parse().unwrap() };
    assert_eq!(n("data-images"), images, "images decoded");
    assert!(
        n("data-charts") >= charts,
        "charts drawn: {}",
        n("data-charts")
    );

    let shot = dir.join(format!(
        "{}.png",
        page.file_stem().unwrap().to_string_lossy()
    ));
    browse(
        browser,
        dir,
        page,
        &[
            "--window-size=1280,2000",
            &format!("--screenshot={}", shot.display()),
        ],
    );
    let img = image::open(&shot).expect("screenshot").to_rgb8();
    assert_eq!((img.width(), img.height()), (1280, 2000));
    let px = img.pixels().count() as f64;
    let white = img.pixels().filter(|p| p.0 == [255, 255, 255]).count() as f64;
    let dark = img.pixels().filter(|p| p.0.iter().all(|&c| c < 96)).count() as f64;
    // A drawn page on white: mostly background, some text and charts in ink.
    assert!(white / px > 0.3, "background share {}", white / px);
    assert!(dark / px > 0.005, "ink share {}", dark / px);
    let coloured = img
        .pixels()
        .filter(|p| {
            let (mx, mn) = (*p.0.iter().max().unwrap(), *p.0.iter().min().unwrap());
            mx - mn > 60
        })
        .count() as f64;
    assert!(coloured / px > 0.002, "colour share {}", coloured / px);
}

fn simulate(dir: &Path, name: &str, config: &str) -> PathBuf {
    let out = dir.join(name);
    let o = Command::new(BIN)
        .args(["simulate"])
        .arg(repo("scenes/fig8.toml"))
        .args(["--width", "64", "--height", "64", "--progress", "none"])
        .arg("--hw")
        .arg(repo(config))
        .arg("-o")
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    out
}

#[test]
fn report_page_runs_clean_in_a_browser() {
    let dir = temp_dir("report");
    let out = simulate(&dir, "sim", "hw_model/default.toml");
    let page = out.join("report.html");
    let html = std::fs::read_to_string(&page).unwrap();
    // Self-contained: nothing fetched.
    for far in ["src=\"http", "href=\"http", "src=\"//", "@import"] {
        assert!(!html.contains(far), "the page fetches {far}");
    }
    // The parts an architect reads, in the order the page gives them.
    let order = [
        "id=\"summary\"",
        "id=\"provenance\"",
        "id=\"images\"",
        "id=\"utilisation\"",
        "id=\"bounds\"",
        "id=\"fifos\"",
        "id=\"area\"",
        "id=\"error\"",
        "id=\"datapaths\"",
        "id=\"configuration\"",
    ];
    let at: Vec<usize> = order
        .iter()
        .map(|k| html.find(k).unwrap_or_else(|| panic!("no {k}")))
        .collect();
    assert!(at.windows(2).all(|w| w[0] < w[1]), "sections out of order");
    // FIFO charts in pipeline order, each on its own depth.
    let fifos = [
        "ctx_to_ct",
        "ct_to_et",
        "et_to_bdu",
        "bdu_to_rs",
        "rs_to_fb",
    ];
    let charts: Vec<usize> = fifos
        .iter()
        .map(|f| html.find(&format!("data-fifo=\"{f}\"")).expect(f))
        .collect();
    assert!(
        charts.windows(2).all(|w| w[0] < w[1]),
        "FIFO charts out of order"
    );
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).unwrap()).unwrap();
    // The bounds section names the largest bound report.json gives.
    let largest = json["bounds"]["largest_name"]
        .as_str()
        .expect("bounds.largest_name in report.json");
    assert!(
        html.contains(&format!("the largest bound is <b>{largest}</b>")),
        "the page's bounds do not name {largest}"
    );
    for f in fifos {
        let depth = json["fifos"][f]["depth"].as_u64().unwrap();
        let at = html.find(&format!("data-fifo=\"{f}\"")).unwrap();
        let chart = &html[at..at + html[at..].find("</svg>").unwrap()];
        assert!(
            chart.contains(&format!(">{depth} full<")),
            "{f}: no depth mark {depth}"
        );
    }
    // Provenance: the configuration's digest is that of the file read.
    let cfg = std::fs::read(repo("hw_model/default.toml")).unwrap();
    let sha = json["provenance"]["config_sha256"].as_str().unwrap();
    assert_eq!(sha.len(), 64);
    assert!(html.contains(sha));
    assert_eq!(sha, sha256_of(&cfg));
    assert!(html.contains("simulate"), "no command line");
    assert!(html.contains(env!("CARGO_PKG_VERSION")));
    // Formats in hardware notation; no Rust debug output.
    assert!(
        html.contains("trn/") || html.contains("rnd/"),
        "no format notation"
    );
    assert!(
        !html.contains("Format {"),
        "a Rust debug format in the page"
    );
    if json["error"]["psnr_db"].as_f64().unwrap() >= 200.0 {
        assert!(
            html.contains("identical"),
            "identical images not said as such"
        );
    }
    if let Some(browser) = chromium() {
        check_in_browser(&browser, &dir, &page, 3, 3 + fifos.len());
    }
}

/// SHA-256 through `sha256sum`, an implementation independent of the crate's.
fn sha256_of(bytes: &[u8]) -> String {
    use std::io::Write;
    let mut child = Command::new("sha256sum")
        .stdin(std::process::Stdio::piped())
        .stdout(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    child.stdin.take().unwrap().write_all(bytes).unwrap();
    let out = child.wait_with_output().unwrap();
    String::from_utf8(out.stdout).unwrap()[..64].to_string()
}

/// The row of `text` (diff's terminal table) whose figure is `name`: its A, B and B − A.
fn diff_row(text: &str, name: &str) -> (String, String, String) {
    let line = text
        .lines()
        .find(|l| {
            l.trim_start().starts_with(name)
                && l[l.find(name).unwrap() + name.len()..].starts_with("  ")
        })
        .unwrap_or_else(|| panic!("no row {name} in\n{text}"));
    let rest = line.trim_start()[name.len()..]
        .replace(" %", "%")
        .replace(" pp", "pp");
    let rest: Vec<&str> = rest.split_whitespace().collect();
    (rest[0].into(), rest[1].into(), rest[2].into())
}

fn signed(d: i128) -> String {
    if d > 0 {
        format!("+{d}")
    } else {
        d.to_string()
    }
}

#[test]
fn diff_of_two_configurations_in_the_terminal_and_a_browser() {
    let dir = temp_dir("diff");
    let out = dir.join("sim");
    let o = Command::new(BIN)
        .args(["simulate"])
        .arg(repo("scenes/fig8.toml"))
        .args(["--width", "48", "--height", "48", "--progress", "none"])
        .arg("--hw")
        .arg(repo("hw_model/narrow.toml"))
        .arg("--baseline")
        .arg(repo("hw_model/default.toml"))
        .arg("-o")
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let (ja, jb) = (out.join("baseline/report.json"), out.join("report.json"));
    let page = dir.join("diff.html");
    let d = Command::new(BIN)
        .arg("diff")
        .args([&ja, &jb])
        .arg("--html")
        .arg(&page)
        .output()
        .unwrap();
    assert!(d.status.success(), "{}", String::from_utf8_lossy(&d.stderr));
    let text = String::from_utf8(d.stdout).unwrap();
    let read = |p: &Path| -> serde_json::Value {
        serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap()
    };
    let (a, b) = (read(&ja), read(&jb));
    let int = |v: &serde_json::Value| v.as_u64().unwrap() as i128;
    // Counts as plain integers, deltas signed B − A.
    let counts = [
        ("cycles per frame", int(&a["cycles"]), int(&b["cycles"])),
        (
            "total (adder-bit equivalents)",
            a["cost"]["total"].as_f64().unwrap().round() as i128,
            b["cost"]["total"].as_f64().unwrap().round() as i128,
        ),
        (
            "coverage mismatch (pixels)",
            int(&a["error"]["coverage_mismatch"]),
            int(&b["error"]["coverage_mismatch"]),
        ),
    ];
    for (name, va, vb) in counts {
        assert_eq!(
            diff_row(&text, name),
            (va.to_string(), vb.to_string(), signed(vb - va)),
            "{name}"
        );
    }
    assert_ne!(counts[1].1, counts[1].2, "narrow.toml changes the area");
    for (name, f) in b["fifos"].as_object().unwrap() {
        let (fa, fb) = (
            int(&a["fifos"][name]["max_occupancy"]),
            int(&f["max_occupancy"]),
        );
        assert_eq!(
            diff_row(&text, &format!("{name} largest occupancy")),
            (fa.to_string(), fb.to_string(), signed(fb - fa))
        );
    }
    for (name, u) in b["units"].as_object().unwrap() {
        let pa = 100.0 * a["units"][name]["busy"].as_f64().unwrap() / a["cycles"].as_f64().unwrap();
        let pb = 100.0 * u["busy"].as_f64().unwrap() / b["cycles"].as_f64().unwrap();
        let row = diff_row(&text, &format!("{name} busy"));
        assert_eq!(row.0, format!("{pa:.1}%"), "{name} busy in A");
        assert_eq!(row.1, format!("{pb:.1}%"), "{name} busy in B");
    }
    let bn = diff_row(&text, "bottleneck");
    assert_eq!(bn.0, a["bottleneck"].as_str().unwrap());
    // `simulate --baseline` wrote the same page `diff` does for the same two reports.
    let html = std::fs::read_to_string(&page).unwrap();
    assert_eq!(
        html,
        std::fs::read_to_string(out.join("diff.html")).unwrap()
    );
    assert!(html.contains(&signed(counts[0].2 - counts[0].1)));
    // Not a report: one line naming the file and the key, exit 2.
    let bad = dir.join("bad.json");
    std::fs::write(&bad, "{\"cycles\": 3}").unwrap();
    let e = Command::new(BIN)
        .arg("diff")
        .args([&bad, &jb])
        .output()
        .unwrap();
    assert_eq!(e.status.code(), Some(2));
    let msg = String::from_utf8(e.stderr).unwrap();
    assert_eq!(msg.lines().count(), 1, "{msg}");
    assert!(
        msg.starts_with("convpipe: ") && msg.contains("bad.json: "),
        "{msg}"
    );
    if let Some(browser) = chromium() {
        check_in_browser(&browser, &dir, &page, 0, 1);
    }
}
