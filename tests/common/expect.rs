//! Image-level expectations in the manner of fidget: a small render is compared with a
//! committed text file, and a failure prints both coverage maps and where they differ.
//!
//! A test crate includes it (`#[path = "common/expect.rs"] mod expect;`) and checks frames
//! with `check(dir, name, &frame, &Tolerance::default())`. With `CONVPIPE_BLESS=1` in the
//! environment `check` rewrites the file instead of comparing.
//!
//! The file (`NAME.txt`, text, reviewable in a diff):
//!
//! ```text
//! convpipe-expect 1
//! size W H
//! coverage
//! ..##..          (H rows of W characters, '#' hit, '.' miss)
//! pixels
//! i j t nx ny nz rrggbb   (one line per hit pixel: depth, normal, 8-bit sRGB colour)
//! ```

use convpipe::frame::{Frame, ascii, srgb};
use std::fmt::Write as _;
use std::path::Path;

/// The environment variable that turns [`check`] into a rewrite of the expectation.
pub const BLESS_ENV: &str = "CONVPIPE_BLESS";

const MAGIC: &str = "convpipe-expect 1";

/// How far a pixel may move before it counts as different.
#[derive(Clone, Debug, PartialEq)]
pub struct Tolerance {
    /// Absolute depth difference, scene units.
    pub depth_abs: f64,
    /// Angle between normals, degrees.
    pub normal_deg: f64,
    /// Largest 8-bit sRGB channel difference.
    pub rgb8: u8,
    /// Coverage mismatches allowed (silhouette pixels of models that are not exact).
    pub coverage: usize,
}

impl Default for Tolerance {
    /// Tight enough for the reference model across platforms' `libm`s.
    fn default() -> Self {
        Self {
            depth_abs: 1e-6,
            normal_deg: 1e-3,
            rgb8: 1,
            coverage: 0,
        }
    }
}

/// One hit pixel of an expectation.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Hit {
    t: f64,
    normal: [f64; 3],
    rgb: [u8; 3],
}

/// A parsed expectation file.
struct Expected {
    width: u32,
    height: u32,
    pixels: Vec<Option<Hit>>,
}

/// The expectation text of a frame.
pub fn to_text(frame: &Frame) -> String {
    let mut s = format!("{MAGIC}\nsize {} {}\ncoverage\n", frame.width, frame.height);
    s.push_str(&ascii::coverage(frame));
    s.push_str("pixels\n");
    for (k, p) in frame.pixels.iter().enumerate() {
        if !p.hit() {
            continue;
        }
        let (i, j) = (k % frame.width as usize, k / frame.width as usize);
        let [r, g, b] = srgb::pixel_rgb8(p.rgb);
        let n = p.normal;
        let _ = writeln!(
            s,
            "{i} {j} {:.12e} {:.9} {:.9} {:.9} {r:02x}{g:02x}{b:02x}",
            p.t, n.x, n.y, n.z
        );
    }
    s
}

fn parse(text: &str) -> Result<Expected, String> {
    let mut lines = text.lines();
    let mut next = |what: &str| lines.next().ok_or_else(|| format!("truncated: no {what}"));
    if next("header")?.trim() != MAGIC {
        return Err(format!(
            "not an expectation file (first line is not `{MAGIC}`)"
        ));
    }
    let size = next("size")?;
    let dims: Vec<u32> = size
        .strip_prefix("size ")
        .ok_or("second line is not `size W H`")?
        .split_whitespace()
        .map(|v| v.parse::<u32>().map_err(|e| format!("bad size: {e}")))
        .collect::<Result<_, _>>()?;
    let [width, height] = dims[..] else {
        return Err("second line is not `size W H`".into());
    };
    if next("coverage")?.trim() != "coverage" {
        return Err("third line is not `coverage`".into());
    }
    let mut cover = Vec::with_capacity(width as usize * height as usize);
    for j in 0..height {
        let row = next("coverage row")?;
        if row.chars().count() != width as usize {
            return Err(format!("coverage row {j} is not {width} characters"));
        }
        cover.extend(row.chars().map(|c| c == ascii::HIT));
    }
    if next("pixels")?.trim() != "pixels" {
        return Err("no `pixels` line after the coverage map".into());
    }
    let mut pixels = vec![None; cover.len()];
    for line in lines.filter(|l| !l.trim().is_empty()) {
        let f: Vec<&str> = line.split_whitespace().collect();
        let bad = || format!("bad pixel line `{line}`");
        if f.len() != 7 || f[6].len() != 6 {
            return Err(bad());
        }
        let i: u32 = f[0].parse().map_err(|_| bad())?;
        let j: u32 = f[1].parse().map_err(|_| bad())?;
        let num = |k: usize| f[k].parse::<f64>().map_err(|_| bad());
        let hex = |k: usize| u8::from_str_radix(&f[6][2 * k..2 * k + 2], 16).map_err(|_| bad());
        if i >= width || j >= height {
            return Err(bad());
        }
        pixels[(j * width + i) as usize] = Some(Hit {
            t: num(2)?,
            normal: [num(3)?, num(4)?, num(5)?],
            rgb: [hex(0)?, hex(1)?, hex(2)?],
        });
    }
    if let Some(k) = (0..cover.len()).find(|&k| cover[k] != pixels[k].is_some()) {
        return Err(format!(
            "pixel ({}, {}) disagrees between the coverage map and the pixel list",
            k as u32 % width,
            k as u32 / width
        ));
    }
    Ok(Expected {
        width,
        height,
        pixels,
    })
}

fn angle_deg(a: [f64; 3], b: glam::DVec3) -> f64 {
    let a = glam::DVec3::from_array(a);
    a.cross(b).length().atan2(a.dot(b)).to_degrees()
}

/// Compare `frame` with expectation `text`; `Err` holds the readable report.
pub fn compare_text(name: &str, text: &str, frame: &Frame, tol: &Tolerance) -> Result<(), String> {
    let exp = parse(text).map_err(|e| format!("expectation `{name}`: {e}"))?;
    if (exp.width, exp.height) != (frame.width, frame.height) {
        return Err(format!(
            "expectation `{name}` is {}×{}, the frame is {}×{}",
            exp.width, exp.height, frame.width, frame.height
        ));
    }
    let (mut cov, mut dep, mut nor, mut col) = (0usize, 0usize, 0usize, 0usize);
    let mut diff = Vec::with_capacity(frame.pixels.len());
    let mut details = Vec::new();
    for (k, (e, p)) in exp.pixels.iter().zip(&frame.pixels).enumerate() {
        let c = match (e, p.hit()) {
            (None, false) => ascii::MISS,
            (Some(_), false) => {
                cov += 1;
                '-'
            }
            (None, true) => {
                cov += 1;
                '+'
            }
            (Some(e), true) => {
                let rgb = srgb::pixel_rgb8(p.rgb);
                let dc = (0..3).map(|c| e.rgb[c].abs_diff(rgb[c])).max().unwrap_or(0);
                if (e.t - p.t).abs() > tol.depth_abs || e.t.is_nan() {
                    dep += 1;
                    'd'
                } else if angle_deg(e.normal, p.normal) > tol.normal_deg {
                    nor += 1;
                    'n'
                } else if dc > tol.rgb8 {
                    col += 1;
                    'c'
                } else {
                    ascii::HIT
                }
            }
        };
        if c != ascii::HIT && c != ascii::MISS && details.len() < 20 {
            let (i, j) = (k % frame.width as usize, k / frame.width as usize);
            let show_e = match e {
                Some(e) => format!(
                    "t={:.9e} n=({:.5}, {:.5}, {:.5}) rgb={:?}",
                    e.t, e.normal[0], e.normal[1], e.normal[2], e.rgb
                ),
                None => "miss".into(),
            };
            let show_p = if p.hit() {
                format!(
                    "t={:.9e} n=({:.5}, {:.5}, {:.5}) rgb={:?}",
                    p.t,
                    p.normal.x,
                    p.normal.y,
                    p.normal.z,
                    srgb::pixel_rgb8(p.rgb)
                )
            } else {
                "miss".into()
            };
            details.push(format!(
                "  ({i}, {j}) {c}: expected {show_e}\n  {:w$}   actual   {show_p}",
                "",
                w = format!("({i}, {j}) {c}").len()
            ));
        }
        diff.push(c);
    }
    if cov <= tol.coverage && dep + nor + col == 0 {
        return Ok(());
    }
    let w = frame.width as usize;
    let exp_map: Vec<char> = exp
        .pixels
        .iter()
        .map(|e| if e.is_some() { ascii::HIT } else { ascii::MISS })
        .collect();
    let act_map: Vec<char> = ascii::coverage(frame)
        .chars()
        .filter(|c| *c != '\n')
        .collect();
    let mut s = format!(
        "image expectation `{name}` does not match: {cov} coverage (allowed {}), {dep} depth \
         (> {:e}), {nor} normal (> {}°), {col} colour (> {}) mismatches\n",
        tol.coverage, tol.depth_abs, tol.normal_deg, tol.rgb8
    );
    let pad = w.max(8);
    let _ = writeln!(s, "{:pad$}  {:pad$}  diff", "expected", "actual");
    for j in 0..frame.height as usize {
        let row = |m: &[char]| m[j * w..(j + 1) * w].iter().collect::<String>();
        let _ = writeln!(
            s,
            "{:pad$}  {:pad$}  {}",
            row(&exp_map),
            row(&act_map),
            row(&diff)
        );
    }
    s.push_str(
        "legend: # same hit, . both miss, + hit only now, - hit only in the expectation, \
         d depth, n normal, c colour\n",
    );
    s.push_str("first differing pixels:\n");
    for d in &details {
        s.push_str(d);
        s.push('\n');
    }
    let _ = write!(s, "re-run with {BLESS_ENV}=1 to accept the new image");
    Err(s)
}

/// Whether the environment asks to rewrite expectations.
pub fn blessing() -> bool {
    std::env::var(BLESS_ENV).is_ok_and(|v| !v.is_empty() && v != "0")
}

/// Check `frame` against `dir/NAME.txt`, or rewrite that file when [`blessing`].
pub fn check(dir: &Path, name: &str, frame: &Frame, tol: &Tolerance) -> Result<(), String> {
    if name.is_empty()
        || !name
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || matches!(c, '_' | '-' | '.'))
    {
        return Err(format!("expectation name `{name}` must be [A-Za-z0-9_.-]+"));
    }
    let path = dir.join(format!("{name}.txt"));
    if blessing() {
        return convpipe::io::write_bytes(&path, to_text(frame).as_bytes())
            .map_err(|e| e.to_string());
    }
    match std::fs::read_to_string(&path) {
        Ok(text) => compare_text(name, &text, frame, tol),
        Err(e) => Err(format!(
            "{}: {e}; run with {BLESS_ENV}=1 to create it. The frame now:\n{}",
            path.display(),
            ascii::coverage(frame)
        )),
    }
}
