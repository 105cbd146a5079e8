//! Fuzzing the fixed-point formats: random formats for the three
//! datapaths of the hardware configuration (coefficient, perturbation, field) on random
//! small scenes.
//!
//! - Any format (8 to 64 bits, any `frac`, signed or not, every rounding and overflow
//!   mode): the hardware model renders without panic, and every datapath's statistics
//!   are consistent with the values it saw: a datapath whose smallest and largest results
//!   lie inside its format's range overflowed never, one that overflowed saw a result
//!   beyond it, a saturating one never wrapped.
//! - A ladder of formats widening every datapath's fraction: the hardware image comes
//!   closer to golden at every step (no more coverage mismatches, no larger depth error
//!   beyond the root solver's own resolution), and at the widest no pixel where golden
//!   has margin differs.

use convpipe::arith::fixed::{Format, Overflow, Round};
use convpipe::arith::stats::{Counts, DatapathStats};
use convpipe::camera::Camera;
use convpipe::frame::Frame;
use convpipe::hw::{self, HwConfig};
use convpipe::report::compare;
use convpipe::scene::Scene;
use convpipe::stability;
use proptest::prelude::*;
use std::path::Path;

/// The configuration source the errors would name.
const CFG: &str = "fuzz-hw.toml";

// ---------------------------------------------------------------------------------------
// Random small scenes.

fn v3(r: f64) -> impl Strategy<Value = [f64; 3]> {
    [-r..r, -r..r, -r..r]
}

fn toml_v3(v: [f64; 3]) -> String {
    format!("[{:?}, {:?}, {:?}]", v[0], v[1], v[2])
}

/// One primitive of any kind, of ordinary size near the origin.
fn primitive() -> impl Strategy<Value = String> {
    let kind = prop_oneof![
        3 => v3(1.2).prop_map(|c| format!("kind = \"point\"\ncenter = {}", toml_v3(c))),
        2 => (v3(1.2), v3(1.2)).prop_map(|(a, b)| {
            format!("kind = \"segment\"\na = {}\nb = {}", toml_v3(a), toml_v3(b))
        }),
        2 => (v3(1.0), 0.3..1.2f64, 20.0..360.0f64).prop_map(|(c, r, angle)| {
            format!(
                "kind = \"arc\"\ncenter = {}\nnormal = [0.0, 0.6, 0.8]\nstart = [{r:?}, 0.0, 0.0]\nangle_deg = {angle:?}",
                toml_v3(c)
            )
        }),
        2 => (v3(1.2), v3(1.2), v3(1.2)).prop_map(|(a, b, c)| {
            format!(
                "kind = \"triangle\"\nvertices = [{}, {}, {}]",
                toml_v3(a),
                toml_v3(b),
                toml_v3(c)
            )
        }),
        1 => (-2.5..-1.5f64).prop_map(|y| {
            format!("kind = \"plane\"\npoint = [0.0, {y:?}, 0.0]\nnormal = [0.0, 1.0, 0.2]")
        }),
    ];
    (kind, 0.15..0.7f64, 0.4..2.5f64).prop_map(|(k, r, b)| {
        format!("[[primitive]]\n{k}\nradius = {r:?}\nroundness = {b:?}\ncolor = [0.8, 0.6, 0.4]\n")
    })
}

/// A scene of 1 to 4 primitives in a fixed view, 12 × 10 pixels; half of them with an
/// explicit shell with a perturbation around the first (the perturbation datapath).
fn scene() -> impl Strategy<Value = Scene> {
    (prop::collection::vec(primitive(), 1..=4), any::<bool>()).prop_map(|(prims, shell)| {
        let shell = if shell {
            "[[shell]]\nprimitives = [0]\nbase = { kind = \"ellipsoid\", center = [0.0, 0.0, 0.0], radii = [2.6, 2.6, 2.6] }\nperturbations = [ { kind = \"ellipsoid\", center = [0.0, 0.5, 0.0], radii = [1.0, 1.0, 1.0] } ]\n"
        } else {
            ""
        };
        let text = format!(
            "name = \"fuzz\"\nthreshold = 0.5\n\n[camera]\neye = [0.0, 0.8, -6.0]\ntarget = [0.0, 0.0, 0.0]\nfov_y_deg = 40.0\nnear = 1.0\nfar = 20.0\n\n[image]\nwidth = 12\nheight = 10\n\n{}\n{shell}",
            prims.join("\n")
        );
        Scene::parse(&text, Path::new("fuzz.toml")).unwrap_or_else(|e| panic!("{e}\n{text}"))
    })
}

// ---------------------------------------------------------------------------------------
// Random formats.

/// A format of 8 to 64 bits: mostly with 0 to 40 integer bits (`bits - frac`), sometimes
/// any `frac` at all; signed or not; any rounding and overflow mode.
fn format() -> impl Strategy<Value = Format> {
    let frac = prop_oneof![3 => (-8i32..=40).prop_map(Some), 1 => Just(None)];
    (
        8u8..=64,
        frac,
        any::<i8>(),
        any::<bool>(),
        0usize..3,
        any::<bool>(),
    )
        .prop_map(|(bits, int_bits, any_frac, signed, round, sat)| Format {
            bits,
            frac: int_bits.map_or(any_frac, |i| (bits as i32 - i) as i8),
            signed,
            round: [Round::Trn, Round::Rnd, Round::RndConv][round],
            overflow: if sat { Overflow::Sat } else { Overflow::Wrap },
        })
}

fn with_formats(coefficient: Format, perturbation: Format, field: Format) -> HwConfig {
    let mut cfg = HwConfig::default_config();
    cfg.formats.coefficient = coefficient;
    cfg.formats.perturbation = perturbation;
    cfg.formats.field = field;
    cfg
}

/// What is wrong with one datapath's counters, given the values it recorded. `min` and
/// `max` are results before overflow handling, so they lie outside the format's range
/// exactly when something overflowed; as floats they round, which for words of more than
/// 53 bits can bring a result just beyond the range onto its end.
fn inconsistent(name: &str, c: &Counts) -> Option<String> {
    let f = c.format;
    let (lo, hi) = (f.min_value(), f.max_value());
    let inside = c.min >= lo && c.max <= hi;
    let beyond = c.min < lo || c.max > hi || (f.bits > 53 && (c.min <= lo || c.max >= hi));
    let why = if c.ops == 0 {
        "no results"
    } else if c.min > c.max || c.min.is_nan() || c.max.is_nan() {
        "min above max, or not a number"
    } else if c.wraps + c.saturations + c.invalid > c.ops {
        "more overflows and invalid inputs than results"
    } else if c.overflows() > 0 && !beyond {
        "overflowed although every result lay inside the format"
    } else if c.overflows() == 0 && !inside {
        "a result beyond the format did not count as an overflow"
    } else if f.overflow == Overflow::Sat && c.wraps > 0 {
        "a saturating datapath wrapped"
    } else {
        return None;
    };
    Some(format!("{name} ({f}): {why}: {c:?}"))
}

/// Every datapath's counters are consistent, and each of the configuration's datapaths
/// that formed results carries its format.
fn check_stats(stats: &DatapathStats, cfg: &HwConfig) -> Result<(), TestCaseError> {
    for (name, c) in &stats.datapaths {
        if let Some(why) = inconsistent(name, c) {
            return Err(TestCaseError::fail(why));
        }
    }
    let f = &cfg.formats;
    for (name, format) in [
        ("coefficient", f.coefficient),
        ("perturbation", f.perturbation),
        ("field", f.field),
    ] {
        if let Some(c) = stats.get(name) {
            prop_assert_eq!(c.format, format, "{}", name);
        }
    }
    prop_assert!(stats.get("coefficient").is_some(), "{:?}", stats);
    Ok(())
}

/// `n` cases, or `PROPTEST_CASES` of them for a longer campaign.
fn cases(n: u32) -> ProptestConfig {
    let d = ProptestConfig::default();
    let cases = if std::env::var_os("PROPTEST_CASES").is_some() {
        d.cases
    } else {
        n
    };
    ProptestConfig {
        cases,
        max_shrink_iters: 64,
        ..d
    }
}

proptest! {
    #![proptest_config(cases(64))]

    /// Any formats on any small scene: the hardware model renders, and its statistics
    /// agree with the values its datapaths held.
    #[test]
    fn any_formats_render_and_count_consistently(
        scene in scene(),
        coef in format(),
        pert in format(),
        field in format(),
    ) {
        let cfg = with_formats(coef, pert, field);
        let r = hw::render(&scene, &cfg, Path::new(CFG), false)
            .map_err(|e| TestCaseError::fail(e.to_string()))?;
        prop_assert_eq!(r.frame.pixels.len(), 120);
        check_stats(&r.datapaths, &cfg)?;
    }
}

// ---------------------------------------------------------------------------------------
// Widening formats.

/// Rungs of the ladder: every datapath keeps the default configuration's integer bits
/// (coefficient 8, perturbation 24, field 32) and gains fraction bits, up to 64-bit
/// words (the default is between the third and the fourth rung).
const LADDER: [[(u8, i8); 3]; 5] = [
    [(20, 12), (32, 8), (44, 12)],
    [(28, 20), (38, 14), (50, 18)],
    [(40, 32), (44, 20), (56, 24)],
    [(52, 44), (52, 28), (60, 28)],
    [(64, 56), (64, 40), (64, 32)],
];

fn rung(k: usize) -> HwConfig {
    let [c, p, f] = LADDER[k].map(|(bits, frac)| Format {
        overflow: Overflow::Sat,
        ..Format::signed(bits, frac)
    });
    with_formats(c, p, f)
}

/// Pixels where golden has margin: it and its four neighbours are all hit or all missed,
/// so no silhouette passes through it.
fn margin(golden: &Frame) -> Vec<bool> {
    let (w, h) = (golden.width as i64, golden.height as i64);
    let hit = |i: i64, j: i64| {
        let (i, j) = (i.clamp(0, w - 1), j.clamp(0, h - 1));
        golden.pixels[(j * w + i) as usize].hit()
    };
    (0..h)
        .flat_map(|j| (0..w).map(move |i| (i, j)))
        .map(|(i, j)| {
            let c = hit(i, j);
            [(1, 0), (-1, 0), (0, 1), (0, -1)]
                .iter()
                .all(|(di, dj)| hit(i + di, j + dj) == c)
        })
        .collect()
}

/// The 90th percentile (nearest rank) of the distances, across golden's surface, between
/// golden's hit and `hw`'s, over the pixels both hit: the depth error times `|n · d|`,
/// golden's unit normal against the ray's unit direction.
fn surface_error_p90(scene: &Scene, golden: &Frame, hw: &Frame) -> f64 {
    let camera = Camera::new(&scene.camera, golden.width, golden.height);
    let w = golden.width as usize;
    let mut e: Vec<f64> = golden
        .pixels
        .iter()
        .zip(&hw.pixels)
        .enumerate()
        .filter(|(_, (g, h))| g.hit() && h.hit())
        .map(|(k, (g, h))| {
            let ray = camera.ray((k % w) as u32, (k / w) as u32);
            (g.t - h.t).abs() * g.normal.dot(ray.dir).abs()
        })
        .collect();
    if e.is_empty() {
        return 0.0;
    }
    e.sort_by(f64::total_cmp);
    e[(e.len() * 9).div_ceil(10) - 1]
}

proptest! {
    #![proptest_config(cases(24))]

    /// Up the ladder the hardware image converges to golden: coverage mismatches where
    /// golden has margin never grow (on a silhouette the ray's field peaks at the
    /// threshold, and whether it clears it is the last bit's call at any width); the
    /// distance of the hits from golden's surface (its 90th percentile over the pixels
    /// both hit) never grows beyond the larger of the last rung's and the root solver's
    /// own resolution (the suite's golden-vs-reference bar, 16 LSB16); and at the widest
    /// rung no pixel where golden has margin differs and the depth p99 is within the
    /// suite's hardware bar (1 LSB16).
    ///
    /// Why a distance across the surface, and a percentile: the solver's tolerances are
    /// in field units, so where the hardware takes a different decision (which piece it
    /// refines, where it checks a root) the root moves by the tolerance over the field's
    /// slope along the ray, at whatever width. That is 1/cos more along a grazing ray
    /// than across the surface (about 9× for a plane seen at 6°), and more again where
    /// the field is flat (where two blobs' blend necks); such pixels are few, and the
    /// percentile leaves them to the widest rung's checks.
    #[test]
    fn hardware_converges_to_golden_as_formats_widen(scene in scene()) {
        let cfg = rung(0);
        let (golden, _) = convpipe::golden::render(&scene, &cfg.options()).unwrap();
        let range = scene.camera.far - scene.camera.near;
        let floor = range / 65535.0 * stability::DEPTH_P99_LSB16_TOL;
        let margin = margin(&golden);
        let mut last: Option<(usize, f64)> = None;
        let mut trail = Vec::new();
        for k in 0..LADDER.len() {
            let cfg = rung(k);
            let r = hw::render(&scene, &cfg, Path::new(CFG), false).unwrap();
            check_stats(&r.datapaths, &cfg)?;
            let c = compare(&golden, &r.frame, range);
            let off = golden
                .pixels
                .iter()
                .zip(&r.frame.pixels)
                .zip(&margin)
                .filter(|((g, h), m)| **m && g.hit() != h.hit())
                .count();
            let across = surface_error_p90(&scene, &golden, &r.frame);
            trail.push((k, off, across));
            if let Some((off_before, across_before)) = last {
                prop_assert!(off <= off_before, "{:?}", trail);
                prop_assert!(across <= across_before.max(floor), "{:?}", trail);
            }
            last = Some((off, across));
            if k == LADDER.len() - 1 {
                prop_assert_eq!(off, 0, "{:?}", trail);
                prop_assert!(c.depth_p99_lsb16 <= stability::HW_DEPTH_P99_LSB16_TOL, "{:?}", c);
            }
        }
    }
}

/// The consistency check has both sides to check: on the every-kind scene a field datapath
/// of 12 bits with 4 fraction bits overflows (wrapping or saturating as its mode says, with
/// results recorded beyond its range), and the default formats' coefficient and field
/// datapaths hold every result.
#[test]
fn narrow_formats_overflow_and_wide_ones_do_not() {
    let scene = Scene::parse(
        &format!(
            "threshold = 0.5\n[camera]\neye = [0.0, 0.8, -6.0]\ntarget = [0.0, 0.0, 0.0]\nfov_y_deg = 40.0\nnear = 1.0\nfar = 20.0\n[image]\nwidth = 12\nheight = 10\n{}",
            [
                "[[primitive]]\nkind = \"point\"\ncenter = [0.0, 0.4, 0.0]\nradius = 0.5",
                "[[primitive]]\nkind = \"segment\"\na = [-1.0, 0.0, 0.0]\nb = [1.0, 0.0, 0.0]\nradius = 0.3",
                "[[primitive]]\nkind = \"arc\"\ncenter = [0.0, 0.0, 1.0]\nnormal = [0.0, 0.0, 1.0]\nstart = [1.0, 0.0, 0.0]\nangle_deg = 270.0\nradius = 0.2",
                "[[primitive]]\nkind = \"triangle\"\nvertices = [[-1.0, -1.0, 0.5], [1.0, -1.0, 0.5], [0.0, 0.2, 0.8]]\nradius = 0.1",
                "[[primitive]]\nkind = \"plane\"\npoint = [0.0, -2.0, 0.0]\nnormal = [0.0, 1.0, 0.0]\nradius = 0.1",
            ]
            .join("\n")
        ),
        Path::new("kinds.toml"),
    )
    .unwrap();
    let d = HwConfig::default_config().formats;
    for overflow in [Overflow::Wrap, Overflow::Sat] {
        let narrow = Format {
            overflow,
            ..Format::signed(12, 4)
        };
        let cfg = with_formats(d.coefficient, d.perturbation, narrow);
        let r = hw::render(&scene, &cfg, Path::new(CFG), false).unwrap();
        check_stats(&r.datapaths, &cfg).unwrap();
        let f = r.datapaths.get("field").unwrap();
        let (wraps, sats) = (f.wraps, f.saturations);
        match overflow {
            Overflow::Wrap => assert!(wraps > 0, "{f:?}"),
            Overflow::Sat => assert!(sats > 0 && wraps == 0, "{f:?}"),
        }
        assert!(
            f.min < narrow.min_value() || f.max > narrow.max_value(),
            "{f:?}"
        );
    }
    let cfg = HwConfig::default_config();
    let r = hw::render(&scene, &cfg, Path::new(CFG), false).unwrap();
    check_stats(&r.datapaths, &cfg).unwrap();
    for name in ["coefficient", "field"] {
        let c = r.datapaths.get(name).unwrap();
        assert_eq!(c.overflows(), 0, "{name}: {c:?}");
        assert!(c.min >= c.format.min_value() && c.max <= c.format.max_value());
    }
}
