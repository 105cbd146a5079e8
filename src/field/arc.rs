//! Arc primitive: the Cauchy kernel integrated along a circular arc, arc-length measure
//! (ALGORITHM.md §1.2, the `G(ψ)` form, all angles up to 2π, with the factor `r`).
//!
//! In the arc's frame (`x` towards the first end, `y = n̂ × x`, `z` along the normal) the
//! spec's `sin ψ`, `cos ψ` only ever appear multiplied by `c = 2 r s² ρ`, so every term is
//! written with `ρ cos ψ`, `ρ sin ψ` — the point's coordinates in the frames of the two ends —
//! and no `1/ρ` and no trigonometry enters the value (`φ0 = atan2(y, x)` is computed, on
//! values, only to choose a branch):
//!
//! - `b - c cos ψ` at an end is `1 + s²|p - end|²`, computed as such (no cancellation);
//! - off the axis (`c ≥ b/2`) with the kernel's peak on the arc, the two `atan2` terms are
//!   the spec's, and the odd-multiple-of-π correction follows from the fact that the
//!   unwrapped angle lies in `(0, 2π]`;
//! - off the axis with the peak off the arc, where the spec's form cancels, the integral is
//!   taken about the far side of the circle (`far_side`);
//! - near the axis (`c < b/2`, including `ρ = 0`) the sum of the two `atan2` terms is
//!   `θ + arg w1 + arg w2` with `w1 = z1/u`, `w2 = z2/v` the spec's complex arguments
//!   divided by the point's in-plane position `u = x + iy`, `v = e^{iθ} ū`: polynomials in
//!   `x, y`, so the value and its dual-number derivative stay exact on the axis itself.

use super::series;
use crate::arith::{Real, V3};
use glam::DVec3;
use std::f64::consts::PI;

/// The far-side form is used when the point's direction is off the arc by more than this
/// angle (radians); nearer, the peak of the kernel is on the arc and the `G(ψ)` form is
/// well conditioned.
const PEAK_MARGIN: f64 = 1e-6;

/// A circular arc's frame.
#[derive(Clone, Debug)]
pub struct Arc {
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
    cos: f64,
    sin: f64,
    half_sin: f64,
    full: bool,
}

impl Arc {
    /// Frame of the arc `center + r (cos φ e1 + sin φ (normal × e1))`, `φ ∈ [0, angle]`.
    /// `normal` and `e1` must be orthonormal; an angle within 1e-12 of 2π is a full circle.
    pub fn new(center: DVec3, normal: DVec3, e1: DVec3, r: f64, angle: f64) -> Self {
        let full = angle >= 2.0 * PI * (1.0 - 1e-12);
        let angle = if full { 2.0 * PI } else { angle };
        let (sin, cos) = if full { (0.0, 1.0) } else { angle.sin_cos() };
        Self {
            center,
            e1,
            e2: normal.cross(e1),
            normal,
            r,
            angle,
            cos,
            sin,
            half_sin: (0.5 * angle).sin(),
            full,
        }
    }

    /// A point of the arc at parameter `φ` (radians from the first end).
    pub fn at(&self, phi: f64) -> DVec3 {
        self.center + self.r * (phi.cos() * self.e1 + phi.sin() * self.e2)
    }

    /// Arc length `r θ`.
    pub fn length(&self) -> f64 {
        self.r * self.angle
    }

    /// Unit-density field at `p` for kernel width `s`.
    pub fn field<R: Real>(&self, p: V3<R>, s: R) -> R {
        let one = s.lit(1.0);
        let two = s.lit(2.0);
        let r = s.lit(self.r);
        let d = p - V3::lit(s, self.center);
        let x = d.dot(V3::lit(s, self.e1));
        let y = d.dot(V3::lit(s, self.e2));
        let z = d.dot(V3::lit(s, self.normal));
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
        let kk = b * kkn;
        let k3n = k2n * kkn;
        if self.full {
            return s.lit(2.0 * PI) * r / b / (b * k3n);
        }
        let (cs, sn) = (s.lit(self.cos), s.lit(self.sin));
        // ρ cos ψ2, ρ sin ψ2 with ψ2 = θ - φ0: the point seen from the last end's direction.
        let x2 = x * cs + y * sn;
        let y2 = x * sn - y * cs;
        // b - c cos ψ at the ends: 1 + s²|p - end|².
        let e_start = one + s2 * ((x - r) * (x - r) + y * y + z2);
        let e_end = one + s2 * ((x2 - r) * (x2 - r) + y2 * y2 + z2);
        let theta = if near_axis {
            let alpha = (b + kk) / two;
            let gamma = k * q / (two * (one + kkn));
            let w1 = arg(
                alpha - k * x + gamma * (x * x - y * y),
                k * y - two * gamma * x * y,
            );
            let w2 = arg(
                alpha - k * x2 + gamma * (x2 * x2 - y2 * y2),
                k * y2 - two * gamma * x2 * y2,
            );
            s.lit(self.angle) + w1 + w2
        } else if self.peak_outside(x, y) {
            let ends = [[x, -y], [x2, y2]];
            return r * self.far_side(s, b, [b + k * rho, bmc], rho, k3n, ends);
        } else {
            let kr2 = k * rho * rho;
            let a1 = (kk * y).atan2(b * x - kr2);
            let a2 = (kk * y2).atan2(b * x2 - kr2);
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
        r * (k * y2 / b / bk2 / e_end + k * y / b / bk2 / e_start + theta / b / (b * k3n))
    }
}

impl Arc {
    /// Is the point's own direction (where the kernel peaks on the circle, `ψ ≡ 0`) off
    /// the arc by more than `PEAK_MARGIN`? Decided on values; both forms are exact, this
    /// only picks the better conditioned one.
    fn peak_outside<R: Real>(&self, x: R, y: R) -> bool {
        let phi0 = y.to_f64().atan2(x.to_f64()).rem_euclid(2.0 * PI);
        phi0 > self.angle + PEAK_MARGIN && phi0 < 2.0 * PI - PEAK_MARGIN
    }

    /// `∫ dψ / (b - c cos ψ)²` over the arc when the arc lies on the far side of the peak.
    ///
    /// There the spec's `G(ψ2) - G(ψ1)` is a difference of two values of the order of the
    /// whole circle's integral (a loss of up to `(s r)²·…` ulps for thin arcs). With
    /// `χ = ψ - π`, `τ = tan(χ/2)`, `α = b + c`, `β = b - c`, `ε = τ √(β/α)`:
    /// `∫ = (2/K³) [2b J(ε) + β ε/(1 + ε²)]` between the ends, both parts increasing, with
    /// `J` from [`series`] and `ε2 - ε1 = √(β/α) sin(θ/2) √((1 + τ1²)(1 + τ2²))` exact.
    /// `ends` are `(ρ cos ψ, ρ sin ψ)` at `ψ1 = -φ0` and `ψ2 = θ - φ0`; `β` is computed
    /// by the caller as `1 + s²((ρ - r)² + z²)`, exact also where it is tiny next to `b`.
    fn far_side<R: Real>(
        &self,
        s: R,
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
        let tau = |[xx, yy]: [R; 2]| {
            if xx < zero {
                -yy / (rho - xx)
            } else {
                -(rho + xx) / yy
            }
        };
        let (t1, t2) = (tau(e1), tau(e2));
        let (eps1, eps2) = (t1 * ratio, t2 * ratio);
        let de = ratio * s.lit(self.half_sin) * ((one + t1 * t1) * (one + t2 * t2)).sqrt();
        let dj = if eps1 < zero && eps2 > zero {
            series::j(eps2) + series::j(-eps1)
        } else if eps1 >= zero {
            series::j_diff(eps2, eps1, de)
        } else {
            series::j_diff(-eps1, -eps2, de)
        };
        let dr = de * (one - eps1 * eps2) / ((one + eps1 * eps1) * (one + eps2 * eps2));
        // 2/K³ (2 b J + β R) with K³ = b³ k3n, divided early (see `field`).
        two / b / (b * k3n) * (two * dj + beta / b * dr)
    }
}

/// `arg(re + i·im)`.
#[inline]
fn arg<R: Real>(re: R, im: R) -> R {
    im.atan2(re)
}
