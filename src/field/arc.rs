//! Arc primitive: the Cauchy kernel integrated along a circular arc, arc-length measure
//! (docs/algorithm.md §1.2, the `G(ψ)` form, all angles up to 2π, with the factor `r`).
//!
//! In the arc's frame (`x` towards the first end, `y = n̂ × x`, `z` along the normal) the
//! docs/algorithm.md's `sin ψ`, `cos ψ` only ever appear multiplied by `c = 2 r s² ρ`, so every term is
//! written with `ρ cos ψ`, `ρ sin ψ` — the point's coordinates in the frames of the two ends —
//! and no `1/ρ` and no trigonometry enters the value (`φ0 = atan2(y, x)` is computed, on
//! values, only to choose a branch):
//!
//! - `b - c cos ψ` at an end is `1 + s²|p - end|²`, computed as such (no cancellation);
//! - off the axis (`c ≥ b/2`) with the kernel's peak on the arc, the two `atan2` terms are
//!   docs/algorithm.md's, and the odd-multiple-of-π correction follows from the fact that the
//!   unwrapped angle lies in `(0, 2π]`;
//! - off the axis with the peak off the arc, where docs/algorithm.md's form cancels, the integral is
//!   taken about the far side of the circle (`far_side`);
//! - near the axis (`c < b/2`, including `ρ = 0`) the sum of the two `atan2` terms is
//!   `θ + arg w1 + arg w2` with `w1 = z1/u`, `w2 = z2/v` docs/algorithm.md's complex arguments
//!   divided by the point's in-plane position `u = x + iy`, `v = e^{iθ} ū`: polynomials in
//!   `x, y`, so the value and its dual-number derivative stay exact on the axis itself.

use super::{Scale, series};
use crate::arith::{Lits, Real, V3};
use glam::DVec3;
use std::f64::consts::PI;

/// The far-side form is used when the point's direction is off the arc by more than this
/// angle (radians), or by more than [`PEAK_WIDTHS`] kernel widths where those are narrower;
/// nearer, the peak of the kernel is on the arc and the `G(ψ)` form is well conditioned.
const PEAK_MARGIN: f64 = 1e-6;
/// The far-side margin in the kernel's angular width `1/(s r)`: on a thin kernel
/// (`s·r > PEAK_WIDTHS / PEAK_MARGIN`) a fixed angle spans many widths, and the `G(ψ)` form
/// a few widths beyond an end is a difference of two ends' terms that cancel.
const PEAK_WIDTHS: f64 = 1.0;
/// Largest `c·r·max(1, 2s)` folded into the closed form's constants: the folded form's
/// intermediates stay below a few `c r` and their derivatives below a few `c r s`, so up
/// to here none overflows. Beyond it (a huge threshold on a thin or large arc) the unit
/// field is evaluated and multiplied by `c` last, its intermediates those of `F`.
const FOLD_MAX: f64 = f64::MAX / 4096.0;
/// In the `G(ψ)` form, `ρ cos ψ - cρ/b` at an end is rewritten without cancellation
/// when it and `(K/b) ρ sin ψ` are both below this fraction of `ρ cos ψ`: the direct
/// difference then lost more than 8 bits of the end's angle.
const END_LOSS: f64 = 1.0 / 256.0;

/// A circular arc's frame.
#[derive(Clone, Debug)]
pub struct Arc {
    /// Centre of the arc's circle, world space.
    pub center: DVec3,
    /// Unit vector from the centre to the first end.
    pub e1: DVec3,
    /// `normal × e1`: the direction the arc runs at its first end.
    pub e2: DVec3,
    /// Unit normal.
    pub normal: DVec3,
    /// Radius `r > 0`.
    pub r: f64,
    /// Angle `θ ∈ (0, 2π]`.
    pub angle: f64,
    /// `center`, `e1`, `e2`, `normal` for the datapaths (see [`Lits`]).
    frame: [Lits<3>; 4],
    /// `r`, `cos θ`, `sin θ`, `θ`, `sin(θ/2)`.
    k: Lits<5>,
    full: bool,
}

/// Slots of [`Arc`]'s scalar constants.
const RADIUS: usize = 0;
const COS: usize = 1;
const SIN: usize = 2;
const ANGLE: usize = 3;
const HALF_SIN: usize = 4;

impl Arc {
    /// Frame of the arc `center + r (cos φ e1 + sin φ (normal × e1))`, `φ ∈ [0, angle]`.
    /// `normal` and `e1` must be orthonormal; an angle within 1e-12 of 2π is a full circle.
    pub fn new(center: DVec3, normal: DVec3, e1: DVec3, r: f64, angle: f64) -> Self {
        let full = angle >= 2.0 * PI * (1.0 - 1e-12);
        let angle = if full { 2.0 * PI } else { angle };
        let (sin, cos) = if full { (0.0, 1.0) } else { angle.sin_cos() };
        let e2 = normal.cross(e1);
        Self {
            center,
            e1,
            e2,
            normal,
            r,
            angle,
            frame: [center, e1, e2, normal].map(Lits::vec),
            k: Lits::new([r, cos, sin, angle, (0.5 * angle).sin()]),
            full,
        }
    }

    /// A point of the arc at parameter `φ` (radians from the first end).
    pub fn at(&self, phi: f64) -> DVec3 {
        self.center + self.r * (phi.cos() * self.e1 + phi.sin() * self.e2)
    }

    /// The constants of `c · F` beyond `s`: `2π c r` (the full circle's), `c r`; `2π r`,
    /// `r` where `c` is not folded (see [`FOLD_MAX`]).
    pub(crate) fn scale(&self, s: f64, c: f64) -> [f64; 2] {
        let c = if self.folds(s, c) { c } else { 1.0 };
        [2.0 * PI * c * self.r, c * self.r]
    }

    /// Is `c` folded into the constants (`c r max(1, 2s) <= FOLD_MAX`)? Decided per
    /// primitive and weight, never per point (kept in the scale: `Scale::folded`).
    pub(crate) fn folds(&self, s: f64, c: f64) -> bool {
        c * self.r * (2.0 * s).max(1.0) <= FOLD_MAX
    }

    /// Arc length `r θ`.
    pub fn length(&self) -> f64 {
        self.r * self.angle
    }

    /// `c` times the unit-density field at `p` for kernel width `s`. `c r` multiplies each
    /// term before its divisions by `b`: a stiff arc's `2 / (b² k3n)` is ~4e-7, a few
    /// thousand LSBs of a fixed-point field datapath, and the weight `c = w ~ 3e5` then
    /// turned that into 5e-4 of its field. A `c` too large to fold multiplies last.
    pub(crate) fn field<R: Real>(&self, p: V3<R>, s: R, sc: &Scale) -> R {
        if sc.folded {
            self.folded_field(p, s, sc)
        } else {
            s.lit(sc.c) * self.folded_field(p, s, sc)
        }
    }

    /// `c r` (or `r`, see [`Arc::scale`]) times the arc-length integral.
    fn folded_field<R: Real>(&self, p: V3<R>, s: R, sc: &Scale) -> R {
        let one = s.lit(1.0);
        let two = s.lit(2.0);
        let r = s.lit_of(&self.k, RADIUS);
        let [center, e1, e2, normal] = &self.frame;
        let d = p - V3::lit_of(s, center);
        let x = d.dot(V3::lit_of(s, e1));
        let y = d.dot(V3::lit_of(s, e2));
        let z = d.dot(V3::lit_of(s, normal));
        let s2 = s * s;
        let rho2 = x * x + y * y;
        let z2 = z * z;
        let b = one + s2 * (r * r + rho2 + z2);
        let k = two * r * s2; // c = k ρ
        // Everything of the order of b², b³ is carried divided by b (`…n` = ÷ b², ÷ b³):
        // b grows like (s·distance)², so b² and b³ overflow a fixed-point field datapath a
        // few kernel widths off a stiff arc, while the normalised forms stay in [0, 1].
        let q = k / b; // c / (b ρ)
        let c2n = q * q * rho2; // c² / b²
        let near_axis = c2n < s.lit(0.25);
        // K² = b² - c²: directly near the axis (c < b/2), else as (b - c)(b + c) with
        // b - c = 1 + s²((ρ - r)² + z²) exact (it is ≥ 1 and may be tiny next to b).
        let (k2n, rho, bmc) = if near_axis {
            (one - c2n, s.zero_like(), s.zero_like())
        } else {
            let rho = rho2.sqrt();
            let bmc = one + s2 * ((rho - r) * (rho - r) + z2);
            (bmc / b * (one + q * rho), rho, bmc)
        };
        let kkn = k2n.sqrt();
        let k3n = k2n * kkn;
        if self.full {
            return s.lit_of(&sc.k, 1) / b / (b * k3n);
        }
        let (cs, sn) = (s.lit_of(&self.k, COS), s.lit_of(&self.k, SIN));
        // ρ cos ψ2, ρ sin ψ2 with ψ2 = θ - φ0: the point seen from the last end's direction.
        let x2 = x * cs + y * sn;
        let y2 = x * sn - y * cs;
        // b - c cos ψ at the ends: 1 + s²|p - end|².
        let e_start = one + s2 * ((x - r) * (x - r) + y * y + z2);
        let e_end = one + s2 * ((x2 - r) * (x2 - r) + y2 * y2 + z2);
        // The atan2 arguments are carried divided by b (atan2 is scale-free): their squares
        // (b²) overflowed a fixed-point field datapath in the derivative's x² + y².
        let theta = if near_axis {
            let alpha = (one + kkn) / two;
            let gamma = q * q / (two * (one + kkn));
            let w1 = arg(
                alpha - q * x + gamma * (x * x - y * y),
                q * y - two * gamma * x * y,
            );
            let w2 = arg(
                alpha - q * x2 + gamma * (x2 * x2 - y2 * y2),
                q * y2 - two * gamma * x2 * y2,
            );
            s.lit_of(&self.k, ANGLE) + w1 + w2
        } else if self.peak_outside(x, y, s) {
            let ends = [[x, -y], [x2, y2]];
            let cr = s.lit_of(&sc.k, 2);
            return self.far_side(s, cr, b, [b + k * rho, bmc], rho, k3n, ends);
        } else {
            let qr2 = q * rho * rho;
            let a1 = end_arg(kkn * y, [x, y], rho, qr2, [bmc, b]);
            let a2 = end_arg(kkn * y2, [x2, y2], rho, qr2, [bmc, b]);
            let sum = a1 + a2;
            // The unwrapped angle lies in (0, 2π], so the odd-multiple-of-π correction is
            // +2π exactly when the principal sum is ≤ 0; a sum within 1e-6 of 0 means the
            // angle is near 0 or near 2π, which only θ itself can tell apart.
            let tiny = s.lit(1e-6);
            let wrap = if sum < -tiny {
                true
            } else if sum > tiny {
                false
            } else {
                self.angle > PI
            };
            if wrap { sum + s.lit(2.0 * PI) } else { sum }
        };
        let bk2 = b * k2n;
        let cr = s.lit_of(&sc.k, 2);
        (k * y2 / b) * cr / bk2 / e_end
            + (k * y / b) * cr / bk2 / e_start
            + theta * cr / b / (b * k3n)
    }
}

impl Arc {
    /// Its constants by name, for the root solver's memory image ([`super::table`]); the
    /// form choices read `r`, `θ` and `full` from them too.
    pub(crate) fn visit(&mut self, v: &mut super::table::Visitor<'_>) {
        use super::table::{flag, lits, vec3};
        let [c, e1, e2, n] = &mut self.frame;
        vec3(v, "center", c);
        vec3(v, "e1", e1);
        vec3(v, "e2", e2);
        vec3(v, "normal", n);
        lits(v, ["r", "cos", "sin", "angle", "half_sin"], &mut self.k);
        flag(v, "full", &mut self.full);
        let d = |l: &Lits<3>| {
            let [x, y, z] = l.values();
            DVec3::new(x, y, z)
        };
        let [c, e1, e2, n] = &self.frame;
        (self.center, self.e1, self.e2, self.normal) = (d(c), d(e1), d(e2), d(n));
        (self.r, self.angle) = (self.k.get(RADIUS), self.k.get(ANGLE));
    }

    /// Is the point's own direction (where the kernel peaks on the circle, `ψ ≡ 0`) off
    /// the arc by more than the margin (`PEAK_MARGIN`, or `PEAK_WIDTHS` kernel widths)?
    /// Decided on values; both forms are exact, this only picks the better conditioned one.
    fn peak_outside<R: Real>(&self, x: R, y: R, s: R) -> bool {
        let margin = PEAK_MARGIN.min(PEAK_WIDTHS / (s.to_f64() * self.r));
        let phi0 = y.to_f64().atan2(x.to_f64()).rem_euclid(2.0 * PI);
        phi0 > self.angle + margin && phi0 < 2.0 * PI - margin
    }

    /// `cr · ∫ dψ / (b - c cos ψ)²` over the arc when the arc lies on the far side of the peak.
    ///
    /// There docs/algorithm.md's `G(ψ2) - G(ψ1)` is a difference of two values of the order of the
    /// whole circle's integral (a loss of up to `(s r)²·…` ulps for thin arcs). With
    /// `χ = ψ - π`, `τ = tan(χ/2)`, `α = b + c`, `β = b - c`, `ε = τ √(β/α)`:
    /// `∫ = (2/K³) [2b J(ε) + β ε/(1 + ε²)]` between the ends, both parts increasing, with
    /// `J` from [`series`] and `ε2 - ε1 = √(β/α) sin(θ/2) √((1 + τ1²)(1 + τ2²))` exact.
    /// `ends` are `(ρ cos ψ, ρ sin ψ)` at `ψ1 = -φ0` and `ψ2 = θ - φ0`; `β` is computed
    /// by the caller as `1 + s²((ρ - r)² + z²)`, exact also where it is tiny next to `b`.
    #[allow(clippy::too_many_arguments)]
    fn far_side<R: Real>(
        &self,
        s: R,
        cr: R,
        b: R,
        [alpha, beta]: [R; 2],
        rho: R,
        k3n: R,
        [e1, e2]: [[R; 2]; 2],
    ) -> R {
        let one = s.lit(1.0);
        let two = s.lit(2.0);
        let zero = s.zero_like();
        let ratio = (beta / alpha).sqrt();
        // Each end as ε = τ √(β/α) (|ε| <= 1) or as 1/ε, chosen on values: τ → ∞ at an
        // end next to the peak, and τ², ε⁴ and their derivatives overflowed a fixed-point
        // field datapath there (a stiff arc, beyond its ends). τ itself is never formed.
        let ends = [e1, e2].map(|[xx, yy]| {
            let (xf, yf, rf) = (xx.to_f64(), yy.to_f64(), rho.to_f64());
            let eps_f = if xf < 0.0 {
                -yf / (rf - xf)
            } else {
                -(rf + xf) / yf
            } * ratio.to_f64();
            if eps_f.abs() <= 1.0 {
                End::Eps(if xx < zero {
                    -(yy * ratio) / (rho - xx)
                } else {
                    -((rho + xx) * ratio) / yy
                })
            } else {
                End::Inv(if xx < zero {
                    -(rho - xx) / (yy * ratio)
                } else {
                    -yy / ((rho + xx) * ratio)
                })
            }
        });
        let (dj, dr) = match ends {
            [End::Eps(eps1), End::Eps(eps2)] => {
                // ε2 - ε1 = ratio sin(θ/2) √((1 + τ1²)(1 + τ2²)), exact, in ε.
                let r2 = ratio * ratio;
                let de = s.lit_of(&self.k, HALF_SIN)
                    * ((r2 + eps1 * eps1) * (r2 + eps2 * eps2)).sqrt()
                    / ratio;
                let dj = if eps1 < zero && eps2 > zero {
                    series::j(eps2) + series::j(-eps1)
                } else if eps1 >= zero {
                    series::j_diff(eps2, eps1, de)
                } else {
                    series::j_diff(-eps1, -eps2, de)
                };
                let dr = de * (one - eps1 * eps2) / ((one + eps1 * eps1) * (one + eps2 * eps2));
                (dj, dr)
            }
            [end1, end2] => {
                // At least one end next to the peak: J(ε) = ±(π/4 − K(1/|ε|)) there, and
                // ε/(1 + ε²) = u/(1 + u²) with u = 1/ε; the two ends lie apart in χ, so the
                // plain differences lose nothing that matters.
                let (j1, g1) = end1.j_and_ratio(s);
                let (j2, g2) = end2.j_and_ratio(s);
                (j2 - j1, g2 - g1)
            }
        };
        // 2/K³ (2 b J + β R) with K³ = b³ k3n, divided early (see `field`).
        two * cr / b / (b * k3n) * (two * dj + beta / b * dr)
    }
}

/// One end of the far-side integral: `ε` (`|ε| <= 1`) or `1/ε`.
#[derive(Clone, Copy)]
enum End<R> {
    Eps(R),
    Inv(R),
}

impl<R: Real> End<R> {
    /// `J(ε)` and `ε / (1 + ε²)`.
    fn j_and_ratio(self, s: R) -> (R, R) {
        let one = s.lit(1.0);
        let zero = s.zero_like();
        match self {
            End::Eps(e) => {
                let j = if e >= zero {
                    series::j(e)
                } else {
                    -series::j(-e)
                };
                (j, e / (one + e * e))
            }
            End::Inv(u) => {
                let quarter = s.lit(PI / 4.0);
                let j = if u >= zero {
                    quarter - series::k(u)
                } else {
                    series::k(-u) - quarter
                };
                (j, u / (one + u * u))
            }
        }
    }
}

/// The angle of an end in the `G(ψ)` form, `arg((ρ cos ψ - cρ/b) + i·im)`, from the
/// point seen from the end's direction, `(x, y) = ρ (cos ψ, sin ψ)`, and `qr2 = cρ/b`.
/// Next to the circle on a thin kernel `c/b → 1` and, for an end near the peak (`ψ → 0`),
/// `ρ cos ψ - cρ/b` cancels; it is then `ρ (b - c)/b - y²/(ρ + x)`, both parts exact
/// (`ρ - x = y²/(ρ + x)`). Chosen on values, only where the direct difference lost more
/// than 8 bits ([`END_LOSS`]), so every other evaluation keeps its operations.
#[inline]
fn end_arg<R: Real>(im: R, [x, y]: [R; 2], rho: R, qr2: R, [bmc, b]: [R; 2]) -> R {
    let re = x - qr2;
    let small = x.to_f64() * END_LOSS;
    if re.to_f64().abs() < small && im.to_f64().abs() < small {
        im.atan2(rho * (bmc / b) - y * y / (rho + x))
    } else {
        im.atan2(re)
    }
}

/// `arg(re + i·im)`.
#[inline]
fn arg<R: Real>(re: R, im: R) -> R {
    im.atan2(re)
}
