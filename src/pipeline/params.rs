//! The algorithm's parameters: what the golden and hardware models both run by, and what
//! `hw_model/*.toml` sets under `[algorithm]`, `[depth]` and `[root_solver]`.

/// Which envelope test the envelope tester and binary-depth unit use (docs/algorithm.md
/// §3.3).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum EnvelopeTest {
    /// The paper's eq. (10)–(11): `|Aii|` in the bound.
    Paper,
    /// Sign-aware: a square term adds only `max(0, Aii)` to the upper bound.
    #[default]
    Tight,
}

/// Algorithm parameters shared by the golden and hardware models.
#[derive(Clone, Debug, PartialEq)]
pub struct Options {
    /// The envelope test of the envelope tester and the binary-depth unit.
    pub envelope: EnvelopeTest,
    /// Binary-depth levels per pixel.
    pub depth_levels: u32,
    /// Root solver parameters.
    pub root: RootOptions,
    /// Block floating point per shell after each step (see
    /// [`crate::units::coefficient_transformer::renormalize`]).
    pub renormalize: bool,
    /// Depth coherence: each quadtree tile this many levels above the pixel (2: 4×4
    /// pixels) searches the depth tree once for its whole box, and its pixels search only
    /// below that interval (0: every pixel searches alone, the paper's scheme).
    pub depth_tile_levels: u32,
}

impl Default for Options {
    fn default() -> Self {
        Self {
            envelope: EnvelopeTest::Tight,
            depth_levels: 12,
            root: RootOptions::default(),
            renormalize: false,
            depth_tile_levels: 2,
        }
    }
}

/// Root solver parameters (`[root_solver]`).
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RootOptions {
    /// Uniform sub-intervals per primitive interval (the paper: 2, split at `t_mid`).
    pub subintervals: u32,
    /// Check each piece against the exact field at its midpoint and split it when the
    /// cubic is off by more than `refine_tol · T`.
    pub adaptive: bool,
    /// Accepted midpoint error, as a fraction of the threshold `T`.
    pub refine_tol: f64,
    /// Most halvings of one piece by the adaptive check.
    pub max_refine: u32,
    /// Longest piece the adaptive check accepts, in kernel widths `1/s` of its stiffest
    /// active primitive: shorter than the field's features, so no peak hides between
    /// samples.
    pub max_piece_widths: f64,
    /// De Casteljau halvings that isolate a root (depth precision `piece / 2^levels`).
    pub root_levels: u32,
    /// Most splits (adaptive, root check, tangent) of one ray, all pieces together.
    pub ray_refine_budget: u32,
    /// Each primitive's field is clamped at `field_clamp · T` (exact for `>= 1`; 0: off).
    pub field_clamp: f64,
    /// Check the exact field at each root and split there when it is off (adaptive only).
    pub root_check: bool,
    /// Decide near-tangent pieces by the exact field at the cubic's peak (adaptive only).
    pub tangent_check: bool,
    /// The safe skip bounds each primitive on the piece itself (its least distance to a
    /// point, plane, triangle's or arc's plane) rather than on the ball around its
    /// midpoint only: long empty pieces are skipped without halving them.
    pub segment_bound: bool,
}

impl Default for RootOptions {
    fn default() -> Self {
        Self {
            subintervals: 2,
            adaptive: true,
            refine_tol: 1e-3,
            max_refine: 12,
            max_piece_widths: 2.0,
            root_levels: 24,
            ray_refine_budget: 4096,
            field_clamp: 2.0,
            root_check: true,
            tangent_check: true,
            segment_bound: true,
        }
    }
}
