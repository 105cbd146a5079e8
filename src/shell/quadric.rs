//! Quadrics in the paper's convention (eq. 7) and free forms (eq. 8).

use crate::arith::{Real, V3};
use glam::{DMat4, DVec3, DVec4};

/// Index of each coefficient in [`Quadric::a`], in the paper's order.
pub mod idx {
    /// Coefficient of `x²`.
    pub const A11: usize = 0;
    /// Coefficient of `y²`.
    pub const A22: usize = 1;
    /// Coefficient of `z²`.
    pub const A33: usize = 2;
    /// Coefficient of `xy`.
    pub const A12: usize = 3;
    /// Coefficient of `xz`.
    pub const A13: usize = 4;
    /// Coefficient of `yz`.
    pub const A23: usize = 5;
    /// Coefficient of `x`.
    pub const A14: usize = 6;
    /// Coefficient of `y`.
    pub const A24: usize = 7;
    /// Coefficient of `z`.
    pub const A34: usize = 8;
    /// The constant term.
    pub const A44: usize = 9;
}

/// `F = A11 x² + A22 y² + A33 z² + A12 xy + A13 xz + A23 yz + A14 x + A24 y + A34 z + A44`,
/// inside where `F >= 0`. Cross and linear terms carry no factor 2 (the paper's eq. 7).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Quadric<R = f64> {
    /// `[A11, A22, A33, A12, A13, A23, A14, A24, A34, A44]`.
    pub a: [R; 10],
}

impl<R: Real> Quadric<R> {
    /// The quadric's value at `p`.
    #[inline]
    pub fn eval(&self, p: V3<R>) -> R {
        let a = &self.a;
        let (x, y, z) = (p.x, p.y, p.z);
        a[0] * x * x
            + a[1] * y * y
            + a[2] * z * z
            + a[3] * x * y
            + a[4] * x * z
            + a[5] * y * z
            + a[6] * x
            + a[7] * y
            + a[8] * z
            + a[9]
    }
}

impl Quadric<f64> {
    /// From the paper's ten coefficients.
    pub fn new(a: [f64; 10]) -> Self {
        Self { a }
    }

    /// `1 - Σ_k ((p - c)·axis_k / r_k)²`: positive inside, 1 at the centre. `axes` must be
    /// orthonormal.
    pub fn ellipsoid(center: DVec3, axes: [DVec3; 3], radii: [f64; 3]) -> Self {
        // Q(p) = 1 - (p-c)^T S (p-c), S = Σ a_k a_k^T / r_k²
        let mut s = [[0.0f64; 3]; 3];
        for k in 0..3 {
            let a = axes[k].to_array();
            let inv = 1.0 / (radii[k] * radii[k]);
            for i in 0..3 {
                for j in 0..3 {
                    s[i][j] += a[i] * a[j] * inv;
                }
            }
        }
        let c = center.to_array();
        let sc = [
            s[0][0] * c[0] + s[0][1] * c[1] + s[0][2] * c[2],
            s[1][0] * c[0] + s[1][1] * c[1] + s[1][2] * c[2],
            s[2][0] * c[0] + s[2][1] * c[1] + s[2][2] * c[2],
        ];
        let csc = c[0] * sc[0] + c[1] * sc[1] + c[2] * sc[2];
        Self::new([
            -s[0][0],
            -s[1][1],
            -s[2][2],
            -2.0 * s[0][1],
            -2.0 * s[0][2],
            -2.0 * s[1][2],
            2.0 * sc[0],
            2.0 * sc[1],
            2.0 * sc[2],
            1.0 - csc,
        ])
    }

    /// The symmetric 4×4 matrix `M` with `F = [p 1] M [p 1]^T` (`A12 = 2 M12`, `A14 = 2 M14`, …).
    pub fn to_matrix(&self) -> DMat4 {
        let a = &self.a;
        DMat4::from_cols(
            DVec4::new(a[0], a[3] / 2.0, a[4] / 2.0, a[6] / 2.0),
            DVec4::new(a[3] / 2.0, a[1], a[5] / 2.0, a[7] / 2.0),
            DVec4::new(a[4] / 2.0, a[5] / 2.0, a[2], a[8] / 2.0),
            DVec4::new(a[6] / 2.0, a[7] / 2.0, a[8] / 2.0, a[9]),
        )
    }

    /// The inverse of [`Quadric::to_matrix`] (symmetrises `m` first).
    pub fn from_matrix(m: DMat4) -> Self {
        let g = |r: usize, c: usize| 0.5 * (m.col(c)[r] + m.col(r)[c]);
        Self::new([
            g(0, 0),
            g(1, 1),
            g(2, 2),
            2.0 * g(0, 1),
            2.0 * g(0, 2),
            2.0 * g(1, 2),
            2.0 * g(0, 3),
            2.0 * g(1, 3),
            2.0 * g(2, 3),
            g(3, 3),
        ])
    }

    /// The quadric in new homogeneous coordinates `q = T p` (projective `T`):
    /// `M' = T^-T M T^-1`, so that `F'(q) = F(p) / w²` where `w` is `q`'s homogeneous weight.
    pub fn transformed(&self, t_inv: DMat4) -> Self {
        Self::from_matrix(t_inv.transpose() * self.to_matrix() * t_inv)
    }

    /// Multiply every coefficient by `k > 0` (same inside).
    pub fn scaled(&self, k: f64) -> Self {
        Self::new(self.a.map(|x| x * k))
    }

    /// World-space value at a float point.
    pub fn value(&self, p: DVec3) -> f64 {
        self.eval(V3::from(p))
    }
}

/// A free form (eq. 8): `F' = F + Σ_k R_k`, `R_k = Q_k²` where `Q_k > 0`, else 0. Each
/// `Q_k` is itself a free form, so perturbations nest. Perturbations only grow the inside.
#[derive(Clone, Debug, PartialEq)]
pub struct FreeForm<R = f64> {
    /// The base quadric.
    pub base: Quadric<R>,
    /// The perturbations `Q_k`.
    pub perturbations: Vec<FreeForm<R>>,
}

impl<R: Real> FreeForm<R> {
    /// The free form's value at `p`.
    pub fn eval(&self, p: V3<R>) -> R {
        let mut f = self.base.eval(p);
        for q in &self.perturbations {
            let v = q.eval(p);
            if v > v.zero_like() {
                f += v * v;
            }
        }
        f
    }
}

impl FreeForm<f64> {
    /// A free form with no perturbations.
    pub fn plain(base: Quadric) -> Self {
        Self {
            base,
            perturbations: Vec::new(),
        }
    }

    /// World-space value at a float point.
    pub fn value(&self, p: DVec3) -> f64 {
        self.eval(V3::from(p))
    }

    /// Is `p` inside (`F' >= 0`)?
    pub fn contains(&self, p: DVec3) -> bool {
        self.value(p) >= 0.0
    }

    /// Apply [`Quadric::transformed`] to every quadric of the tree.
    pub fn transformed(&self, t_inv: DMat4) -> Self {
        Self {
            base: self.base.transformed(t_inv),
            perturbations: self
                .perturbations
                .iter()
                .map(|q| q.transformed(t_inv))
                .collect(),
        }
    }

    /// Total number of perturbations in the tree.
    pub fn perturbation_count(&self) -> usize {
        self.perturbations
            .iter()
            .map(|q| 1 + q.perturbation_count())
            .sum()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ellipsoid_matrix_round_trip() {
        let q = Quadric::ellipsoid(
            DVec3::new(1.0, -2.0, 0.5),
            [DVec3::X, DVec3::Y, DVec3::Z],
            [2.0, 1.0, 0.5],
        );
        assert!((q.value(DVec3::new(1.0, -2.0, 0.5)) - 1.0).abs() < 1e-12);
        assert!(q.value(DVec3::new(3.0, -2.0, 0.5)).abs() < 1e-12);
        let r = Quadric::from_matrix(q.to_matrix());
        for k in 0..10 {
            assert!((q.a[k] - r.a[k]).abs() < 1e-12);
        }
    }
}
