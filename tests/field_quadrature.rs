//! Every closed form of docs/algorithm.md §1.2 and its dual-number gradient against numerical
//! quadrature of the Cauchy kernel (and of the kernel's gradient
//! `∇h(d) = -4 s² d / (1 + s²|d|²)³`) over the skeleton, at random points of every class the
//! docs/algorithm.md names: near, on the skeleton, on axes, in planes, far (100 × the primitive's size),
//! and degenerate primitives against the kind they reduce to.
//!
//! Quadrature: adaptive Gauss–Kronrod G7K15 written here, split at the point's projection
//! so the peaked integrand is never missed; the triangle by nested adaptive G7K15.
//!
//! The extremes (arc and segment, `s·size` up to 1e10, sizes from 1e-40 to 1e14,
//! coordinates to 1e15, the largest weights the loader admits) are held to the point's
//! own conditioning `κ = ε·s·(|p − frame origin| + size)`, against a quadrature that takes
//! the point's offsets in double-double.

use convpipe::field::{Kind, Material, Primitive, Skeleton};
use glam::DVec3;
use std::f64::consts::PI;

/// Required relative accuracy.
const TOL: f64 = 1e-9;
/// Relative accuracy asked of the quadrature, well below `TOL`.
const QUAD_REL: f64 = 1e-14;

// ---------------------------------------------------------------- random numbers

/// SplitMix64: a tiny seeded generator, so every run sees the same points.
struct Rng(u64);

impl Rng {
    fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// Uniform in `[0, 1)`.
    fn unit(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }
    fn range(&mut self, a: f64, b: f64) -> f64 {
        a + (b - a) * self.unit()
    }
    /// Log-uniform in `[a, b]`.
    fn log_range(&mut self, a: f64, b: f64) -> f64 {
        (a.ln() + (b.ln() - a.ln()) * self.unit()).exp()
    }
    fn direction(&mut self) -> DVec3 {
        loop {
            let v = DVec3::new(
                self.range(-1.0, 1.0),
                self.range(-1.0, 1.0),
                self.range(-1.0, 1.0),
            );
            let l2 = v.length_squared();
            if l2 > 1e-4 && l2 <= 1.0 {
                return v / l2.sqrt();
            }
        }
    }
    fn in_box(&mut self, c: DVec3, half: f64) -> DVec3 {
        c + DVec3::new(
            self.range(-half, half),
            self.range(-half, half),
            self.range(-half, half),
        )
    }
}

// ---------------------------------------------------------------- quadrature

/// G7K15 nodes (non-negative half) and weights, from QUADPACK (digits as published).
#[allow(clippy::excessive_precision)]
const XGK: [f64; 8] = [
    0.991455371120812639206854697526329,
    0.949107912342758524526189684047851,
    0.864864423359769072789712788640926,
    0.741531185599394439863864773280788,
    0.586087235467691130294144845693013,
    0.405845151377397166906606412076961,
    0.207784955007898467600689403773245,
    0.0,
];
#[allow(clippy::excessive_precision)]
const WGK: [f64; 8] = [
    0.022935322010529224963732008058970,
    0.063092092629978553290700663189204,
    0.104790010322250183839876322541518,
    0.140653259715525918745189590510238,
    0.169004726639267902826583426598550,
    0.190350578064785409913256402421014,
    0.204432940075298892414161999234649,
    0.209482141084727828012999174891714,
];
/// Gauss weights of the odd-indexed Kronrod nodes 1, 3, 5, 7.
#[allow(clippy::excessive_precision)]
const WG: [f64; 4] = [
    0.129484966168869693270611432679082,
    0.279705391489276667901467771423780,
    0.381830050505118944950369775488975,
    0.417959183673469387755102040816327,
];

/// Value and gradient (scaled by `1/s` so all four are comparable) of an integrand.
type V4 = [f64; 4];

fn add(a: V4, b: V4) -> V4 {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2], a[3] + b[3]]
}
fn scale(a: V4, k: f64) -> V4 {
    [a[0] * k, a[1] * k, a[2] * k, a[3] * k]
}
fn norm(a: V4) -> f64 {
    a.iter().fold(0.0f64, |m, x| m.max(x.abs()))
}

/// Kronrod estimate and |Kronrod − Gauss| on `[a, b]`.
fn gk15(f: &mut dyn FnMut(f64) -> V4, a: f64, b: f64) -> (V4, f64) {
    let c = 0.5 * (a + b);
    let h = 0.5 * (b - a);
    let mut k = [0.0; 4];
    let mut g = [0.0; 4];
    for i in 0..8 {
        let xs: &[f64] = if i == 7 { &[0.0] } else { &[-XGK[i], XGK[i]] };
        for &x in xs {
            let v = f(c + h * x);
            k = add(k, scale(v, WGK[i]));
            if i % 2 == 1 {
                g = add(g, scale(v, WG[i / 2]));
            }
        }
    }
    let k = scale(k, h);
    let g = scale(g, h);
    let err = norm(add(k, scale(g, -1.0)));
    (k, err)
}

/// Globally adaptive (QUADPACK QAG style): bisect the piece with the largest error estimate
/// until the estimates sum to at most `tol` or the piece budget is spent.
fn adapt(f: &mut dyn FnMut(f64) -> V4, pieces: &[(f64, f64)], tol: f64) -> V4 {
    let mut list: Vec<(f64, f64, V4, f64)> = pieces
        .iter()
        .map(|&(a, b)| {
            let (k, e) = gk15(f, a, b);
            (a, b, k, e)
        })
        .collect();
    for _ in 0..2000 {
        let total: f64 = list.iter().map(|x| x.3).sum();
        if total <= tol {
            break;
        }
        let (i, _) = list
            .iter()
            .enumerate()
            .max_by(|x, y| x.1.3.total_cmp(&y.1.3))
            .expect("non-empty");
        let (a, b, _, _) = list.swap_remove(i);
        let m = 0.5 * (a + b);
        if !(m > a && m < b) {
            list.push((a, b, gk15(f, a, b).0, 0.0));
            continue;
        }
        for (x, y) in [(a, m), (m, b)] {
            let (k, e) = gk15(f, x, y);
            list.push((x, y, k, e));
        }
    }
    list.iter().fold([0.0; 4], |acc, x| add(acc, x.2))
}

/// `∫_a^b f` to relative accuracy `QUAD_REL` (of the largest component), split at `breaks`.
fn integrate(f: &mut dyn FnMut(f64) -> V4, a: f64, b: f64, breaks: &[f64]) -> V4 {
    let mut pts = vec![a];
    pts.extend(breaks.iter().copied().filter(|&x| x > a && x < b));
    pts.push(b);
    pts.sort_by(f64::total_cmp);
    let pieces: Vec<(f64, f64)> = pts
        .windows(2)
        .map(|w| (w[0], w[1]))
        .filter(|(x, y)| y > x)
        .collect();
    let rough = pieces
        .iter()
        .fold([0.0; 4], |acc, &(x, y)| add(acc, gk15(f, x, y).0));
    let mut scale_est = norm(rough);
    loop {
        let r = adapt(f, &pieces, QUAD_REL * scale_est);
        if norm(r) <= 2.0 * scale_est {
            return r;
        }
        scale_est = norm(r);
    }
}

/// Kernel value and gradient w.r.t. `p` (scaled by `1/s`) for offset `d = p - q`.
fn kernel(d: DVec3, s: f64) -> V4 {
    let e = 1.0 + s * s * d.length_squared();
    let h = 1.0 / (e * e);
    let g = d * (-4.0 * s / (e * e * e));
    [h, g.x, g.y, g.z]
}

// ---------------------------------------------------------------- reference integrals

/// `(F, ∇F)` by quadrature along `a → b`, length measure.
fn quad_segment(a: DVec3, b: DVec3, p: DVec3, s: f64) -> (f64, DVec3) {
    let l = a.distance(b);
    let u = (b - a) / l;
    let x = (p - a).dot(u);
    let mut f = |t: f64| kernel(p - (a + u * t), s);
    unpack(integrate(&mut f, 0.0, l, &[x]), s)
}

/// `(F, ∇F)` by quadrature along the arc `center + r(cos φ e1 + sin φ e2)`, `φ ∈ [0, θ]`.
fn quad_arc(
    center: DVec3,
    normal: DVec3,
    start: DVec3,
    theta: f64,
    p: DVec3,
    s: f64,
) -> (f64, DVec3) {
    let r = start.length();
    let e1 = start / r;
    let e2 = normal.cross(e1);
    let d = p - center;
    let phi0 = d.dot(e2).atan2(d.dot(e1)).rem_euclid(2.0 * PI);
    let mut f = |phi: f64| {
        scale(
            kernel(p - (center + r * (phi.cos() * e1 + phi.sin() * e2)), s),
            r,
        )
    };
    unpack(integrate(&mut f, 0.0, theta, &[phi0, phi0 - 2.0 * PI]), s)
}

/// `(F, ∇F)` by nested quadrature over the triangle, area measure, in the triangle's own
/// frame built from the vertex order given (independent of the closed form's frame).
fn quad_triangle(v: [DVec3; 3], p: DVec3, s: f64) -> (f64, DVec3) {
    let e1 = (v[1] - v[0]).normalize();
    let n = (v[1] - v[0]).cross(v[2] - v[0]).normalize();
    let e2 = n.cross(e1);
    let len = v[0].distance(v[1]);
    let (x2, y2) = ((v[2] - v[0]).dot(e1), (v[2] - v[0]).dot(e2));
    let d = p - v[0];
    let (px, py, pt) = (d.dot(e1), d.dot(e2), d.dot(n));
    let mut outer = |y: f64| {
        let xl = x2 * y / y2;
        let xr = len + (x2 - len) * y / y2;
        let mut inner = |x: f64| kernel(DVec3::new(px - x, py - y, pt), s);
        integrate(&mut inner, xl, xr, &[px])
    };
    let r = integrate(&mut outer, 0.0, y2, &[py]);
    let (f, g) = unpack(r, s);
    (f, e1 * g.x + e2 * g.y + n * g.z)
}

/// `(F, ∇F)` of a plane by quadrature over rings out to a large radius plus the exact tail.
fn quad_plane(point: DVec3, normal: DVec3, p: DVec3, s: f64) -> (f64, DVec3) {
    let delta = (p - point).dot(normal);
    let a = 1.0 + s * s * delta * delta;
    let rmax = 1e3 * a.sqrt() / s;
    // Ring of radius ρ: h and the normal component of ∇h (the in-plane ones cancel).
    let mut f = |rho: f64| {
        let e = a + s * s * rho * rho;
        let ring = 2.0 * PI * rho;
        [
            ring / (e * e),
            ring * (-4.0 * s * delta) / (e * e * e),
            0.0,
            0.0,
        ]
    };
    let r = integrate(&mut f, 0.0, rmax, &[a.sqrt() / s]);
    let e = a + s * s * rmax * rmax;
    // ∫_ρm^∞ 2πρ/e² dρ = π/(s² e);  ∫ 2πρ (-4 s² δ)/e³ = -2π δ / e².
    let f_tail = PI / (s * s * e);
    let g_tail = -2.0 * PI * delta / (e * e);
    (r[0] + f_tail, normal * (r[1] * s + g_tail))
}

fn unpack(r: V4, s: f64) -> (f64, DVec3) {
    (r[0], DVec3::new(r[1], r[2], r[3]) * s)
}

// ---------------------------------------------------------------- comparison

/// Largest relative errors seen, value and gradient.
#[derive(Default, Debug)]
struct Worst {
    value: f64,
    grad: f64,
    n: usize,
    /// Where the largest value error was seen, for the report.
    at: String,
}

impl Worst {
    /// Compare the primitive's unit field and gradient at `p` with the reference; the
    /// gradient's error is relative to `|∇F| + F s`.
    fn check(&mut self, prim: &Primitive, p: DVec3, (f_ref, g_ref): (f64, DVec3), what: &str) {
        let f = prim.unit_field(convpipe::arith::V3::from(p));
        let (fw, gw) = prim.field_grad(p);
        let g = gw / prim.w;
        assert!(
            f.is_finite() && fw.is_finite() && g.is_finite(),
            "{what}: non-finite at {p}: {f} {g}"
        );
        // Both evaluations (plain and dual) must be right, not merely agree.
        let ev = ((f - f_ref).abs()).max((fw / prim.w - f_ref).abs()) / f_ref.abs();
        let eg = (g - g_ref).length() / (g_ref.length() + f_ref * prim.s);
        assert!(
            ev <= TOL && eg <= TOL,
            "{what}: at {p} F = {f:e} vs {f_ref:e} (rel {ev:e}); ∇F = {g} vs {g_ref} (rel {eg:e})"
        );
        if ev > self.value {
            self.at = format!("{what} at {p}, s = {}, F = {f_ref:e}", prim.s);
        }
        self.value = self.value.max(ev);
        self.grad = self.grad.max(eg);
        self.n += 1;
    }
    fn report(&self, kind: &str) {
        eprintln!(
            "{kind}: {} points, max rel error value {:.2e}, gradient {:.2e} (worst value: {})",
            self.n, self.value, self.grad, self.at
        );
    }
}

fn material(rng: &mut Rng, r_lo: f64, r_hi: f64) -> Material {
    Material {
        radius: rng.log_range(r_lo, r_hi),
        roundness: rng.log_range(0.3, 3.0),
        color: [0.5; 3],
    }
}

fn build(kind: Kind, sk: Skeleton, m: Material) -> Primitive {
    Primitive::new(kind, sk, m, 0.5).expect("valid primitive")
}

// ---------------------------------------------------------------- tests

#[test]
fn quadrature_is_exact_for_polynomials() {
    // G7K15 integrates degree 22 exactly, G7 degree 13: a check of the tables above.
    for deg in [0, 5, 13, 22] {
        let mut f = |x: f64| [x.powi(deg), 0.0, 0.0, 0.0];
        let (k, _) = gk15(&mut f, -0.5, 1.5);
        let exact = (1.5f64.powi(deg + 1) - (-0.5f64).powi(deg + 1)) / (deg + 1) as f64;
        assert!(
            (k[0] - exact).abs() <= 1e-14 * exact.abs().max(1.0),
            "deg {deg}: {} vs {exact}",
            k[0]
        );
    }
}

#[test]
fn point_matches_kernel() {
    let mut rng = Rng(1);
    let mut worst = Worst::default();
    for _ in 0..25 {
        let c = rng.in_box(DVec3::ZERO, 3.0);
        let prim = build(
            Kind::Point,
            Skeleton::Point { center: c },
            material(&mut rng, 0.05, 1.0),
        );
        let s = prim.s;
        for j in 0..10 {
            let p = match j {
                0 => c,
                1..=6 => c + rng.direction() * rng.log_range(1e-6, 10.0) / s,
                _ => c + rng.direction() * 100.0 / s,
            };
            let (f, g) = unpack(kernel(p - c, s), s);
            worst.check(&prim, p, (f, g), "point");
        }
    }
    worst.report("point");
}

#[test]
fn segment_matches_quadrature() {
    let mut rng = Rng(2);
    let mut worst = Worst::default();
    for i in 0..25 {
        let a = rng.in_box(DVec3::ZERO, 2.0);
        // Some segments along a coordinate axis, so "on the axis" is exact.
        let u = if i % 4 == 0 {
            DVec3::X
        } else {
            rng.direction()
        };
        let l = rng.log_range(0.1, 3.0);
        let b = a + u * l;
        let prim = build(
            Kind::Segment,
            Skeleton::Segment { a, b },
            material(&mut rng, 0.02, 1.0),
        );
        assert_eq!(prim.kind(), Kind::Segment);
        let s = prim.s;
        let perp = u.any_orthonormal_vector();
        let mid = 0.5 * (a + b);
        for j in 0..10 {
            let p = match j {
                0..=2 => rng.in_box(mid, 2.0 * l),
                3 => a + u * rng.range(0.0, l) + perp * rng.range(0.0, 0.3 / s),
                4 => a + u * rng.range(0.0, l),
                5 => a - u * rng.range(0.0, 3.0 * l),
                6 => b + u * rng.range(0.0, 3.0 * l) + perp * (1e-9 * l),
                7 => mid + u * (if rng.unit() < 0.5 { -100.0 } else { 100.0 }) * l,
                _ => mid + rng.direction() * 100.0 * l,
            };
            worst.check(&prim, p, quad_segment(a, b, p, s), "segment");
        }
        // The ends themselves, and end-on from far beyond them.
        for p in [a, b, a - u * (100.0 * l), b + u * (0.5 * l)] {
            worst.check(&prim, p, quad_segment(a, b, p, s), "segment end");
        }
    }
    worst.report("segment");
}

#[test]
fn arc_matches_quadrature() {
    let mut rng = Rng(3);
    let mut worst = Worst::default();
    for i in 0..27 {
        let center = rng.in_box(DVec3::ZERO, 2.0);
        let normal = if i % 3 == 0 {
            DVec3::Z
        } else {
            rng.direction()
        };
        let r = rng.log_range(0.3, 2.0);
        let start = if i % 3 == 0 {
            let a = rng.range(0.0, 2.0 * PI);
            DVec3::new(a.cos(), a.sin(), 0.0) * r
        } else {
            normal.any_orthonormal_vector() * r
        };
        // Below, over and at 180°, and full circles.
        let theta = match i % 9 {
            0 | 1 => rng.range(0.05, PI),
            2 => PI,
            3..=5 => rng.range(PI, 2.0 * PI),
            6 => 2.0 * PI - 1e-3,
            _ => 2.0 * PI,
        };
        let sk = Skeleton::Arc {
            center,
            normal,
            start,
            angle: theta,
        };
        let prim = build(Kind::Arc, sk, material(&mut rng, 0.03, 0.6));
        assert_eq!(prim.kind(), Kind::Arc);
        let Skeleton::Arc { normal, start, .. } = prim.skeleton else {
            unreachable!()
        };
        let s = prim.s;
        let e1 = start / r;
        let e2 = normal.cross(e1);
        let at = |phi: f64| center + r * (phi.cos() * e1 + phi.sin() * e2);
        let size = 2.0 * r;
        for j in 0..10 {
            let p = match j {
                0..=2 => rng.in_box(center, 2.0 * r),
                3 => at(rng.range(0.0, theta)) + rng.direction() * rng.range(0.0, 0.3 / s),
                4 => center + normal * rng.range(-2.0 * r, 2.0 * r) * (j as f64 / 4.0),
                5 => center + normal * rng.range(-2.0 * r, 2.0 * r) + e1 * (1e-9 * r),
                // In the arc's plane, on its circle or off it, possibly beyond the ends.
                6 => center + (at(rng.range(0.0, 2.0 * PI)) - center) * rng.range(0.5, 1.5),
                7 => center + normal * 100.0 * size,
                _ => center + rng.direction() * 100.0 * size,
            };
            worst.check(
                &prim,
                p,
                quad_arc(center, normal, start, theta, p, s),
                "arc",
            );
        }
        // Exactly on the axis and at the centre, where ρ = 0.
        for z in [0.0, 0.7 * r] {
            let p = center + normal * z;
            worst.check(
                &prim,
                p,
                quad_arc(center, normal, start, theta, p, s),
                "arc axis",
            );
        }
        // The ends, and on the arc's circle just beyond them.
        for phi in [0.0, theta, theta + 0.3, -0.3] {
            let p = at(phi);
            worst.check(
                &prim,
                p,
                quad_arc(center, normal, start, theta, p, s),
                "arc end",
            );
        }
    }
    worst.report("arc");
}

#[test]
fn triangle_matches_quadrature() {
    let mut rng = Rng(4);
    let mut worst = Worst::default();
    for i in 0..25 {
        let c = rng.in_box(DVec3::ZERO, 2.0);
        let size = rng.log_range(0.3, 3.0);
        let mut v = [0; 3].map(|_| c + rng.direction() * size);
        match i % 5 {
            // In the plane z = c.z exactly, so in-plane points are exact.
            0 => {
                for p in &mut v {
                    p.z = c.z;
                }
            }
            // Right angle at the first vertex.
            1 => {
                let e = rng.direction();
                let f = e.any_orthonormal_vector();
                v = [c, c + e * size, c + f * size * 0.6];
            }
            // Thin: altitude 1e-3 of the longest edge.
            2 => {
                let e = rng.direction();
                let f = e.any_orthonormal_vector();
                v = [c, c + e * size, c + e * size * 0.3 + f * size * 1e-3];
            }
            // Obtuse.
            3 => {
                let e = rng.direction();
                let f = e.any_orthonormal_vector();
                v = [c, c + e * size, c + e * size * 1.3 + f * size * 0.2];
            }
            _ => {}
        }
        let prim = build(
            Kind::Triangle,
            Skeleton::Triangle { vertices: v },
            material(&mut rng, 0.03, 1.0),
        );
        assert_eq!(prim.kind(), Kind::Triangle);
        let s = prim.s;
        let n = (v[1] - v[0]).cross(v[2] - v[0]).normalize();
        let ext = v[0]
            .distance(v[1])
            .max(v[1].distance(v[2]))
            .max(v[2].distance(v[0]));
        let centroid = (v[0] + v[1] + v[2]) / 3.0;
        let flat = |p: DVec3| p - n * (p - v[0]).dot(n);
        for j in 0..10 {
            let p = match j {
                0 | 1 => rng.in_box(centroid, 1.5 * ext),
                2 | 3 => {
                    // Inside, in the plane.
                    let (x, y) = (rng.unit(), rng.unit());
                    let (x, y) = if x + y > 1.0 {
                        (1.0 - x, 1.0 - y)
                    } else {
                        (x, y)
                    };
                    v[0] + (v[1] - v[0]) * x + (v[2] - v[0]) * y
                }
                4 | 5 => flat(centroid + rng.direction() * rng.range(0.5, 2.0) * ext),
                6 => v[0] + (v[1] - v[0]) * rng.unit() + n * rng.range(-0.1, 0.1) / s,
                7 => flat(centroid + rng.direction() * 100.0 * ext),
                _ => centroid + rng.direction() * 100.0 * ext,
            };
            worst.check(&prim, p, quad_triangle(v, p, s), "triangle");
        }
        // Vertices, edge midpoints, and the edges' lines beyond the vertices (near and far).
        for k in 0..3 {
            let (p0, p1) = (v[k], v[(k + 1) % 3]);
            for x in [0.0, 0.5, -2.0, 101.0] {
                let p = p0 + (p1 - p0) * x;
                worst.check(&prim, p, quad_triangle(v, p, s), "triangle edge");
            }
        }
    }
    worst.report("triangle");
}

#[test]
fn plane_matches_quadrature() {
    let mut rng = Rng(5);
    let mut worst = Worst::default();
    for _ in 0..20 {
        let point = rng.in_box(DVec3::ZERO, 3.0);
        let normal = rng.direction() * rng.range(0.2, 5.0);
        let prim = build(
            Kind::Plane,
            Skeleton::Plane { point, normal },
            material(&mut rng, 0.05, 1.0),
        );
        let Skeleton::Plane { normal, .. } = prim.skeleton else {
            unreachable!()
        };
        assert!((normal.length() - 1.0).abs() < 1e-15);
        let s = prim.s;
        let t = normal.any_orthonormal_vector();
        for j in 0..10 {
            let delta = match j {
                0 => 0.0,
                1..=7 => rng.range(-5.0, 5.0) / s,
                _ => 100.0 / s,
            };
            let p = point + normal * delta + t * rng.range(-10.0, 10.0);
            worst.check(&prim, p, quad_plane(point, normal, p, s), "plane");
        }
    }
    worst.report("plane");
}

/// Degenerate primitives evaluate as the kind they reduce to, at random points.
#[test]
fn degenerate_primitives_match_their_reduction() {
    let mut rng = Rng(6);
    let mut worst = Worst::default();
    for i in 0..25 {
        let c = rng.in_box(DVec3::ZERO, 2.0);
        let m = material(&mut rng, 0.05, 1.0);
        let n = rng.direction();
        let e = n.any_orthonormal_vector();
        let cases: Vec<(Kind, Skeleton, Kind)> = vec![
            (Kind::Segment, Skeleton::Segment { a: c, b: c }, Kind::Point),
            (
                Kind::Arc,
                Skeleton::Arc {
                    center: c,
                    normal: n,
                    start: e * 0.7,
                    angle: 0.0,
                },
                Kind::Point,
            ),
            (
                Kind::Arc,
                Skeleton::Arc {
                    center: c,
                    normal: n,
                    start: DVec3::ZERO,
                    angle: 1.0,
                },
                Kind::Point,
            ),
            (
                Kind::Triangle,
                Skeleton::Triangle {
                    vertices: [c, c + e * 1.5, c + e * (0.4 + i as f64 * 0.1)],
                },
                Kind::Segment,
            ),
            (
                Kind::Triangle,
                Skeleton::Triangle { vertices: [c; 3] },
                Kind::Point,
            ),
        ];
        for (declared, sk, reduced) in cases {
            let prim = build(declared, sk, m);
            assert_eq!(
                prim.kind(),
                reduced,
                "{declared:?} should reduce to {reduced:?}"
            );
            assert_eq!(prim.declared, declared);
            let s = prim.s;
            for _ in 0..2 {
                let p = if rng.unit() < 0.2 {
                    c + rng.direction() * 100.0
                } else {
                    rng.in_box(c, 2.0)
                };
                let reference = match prim.skeleton {
                    Skeleton::Point { center } => unpack(kernel(p - center, s), s),
                    Skeleton::Segment { a, b } => quad_segment(a, b, p, s),
                    _ => unreachable!(),
                };
                worst.check(&prim, p, reference, "degenerate");
            }
        }
    }
    worst.report("degenerate");
}

/// Kernels much thinner and much wider than the primitive (`s·size` from about 0.1 to
/// 10⁴), points spread from on the skeleton out to far away: the regimes where a closed
/// form's terms could cancel (segment beyond its ends near the axis, arc beyond its ends
/// near its circle, triangle outside its edges in its plane).
#[test]
fn extreme_kernel_widths_match_quadrature() {
    let mut rng = Rng(45);
    let mut ws = Worst::default();
    for _ in 0..25 {
        let a = rng.in_box(DVec3::ZERO, 2.0);
        let u = rng.direction();
        let l = rng.log_range(0.1, 3.0);
        let b = a + u * l;
        let m = Material {
            radius: rng.log_range(1e-4, 10.0) * l,
            roundness: rng.log_range(0.2, 5.0),
            color: [0.5; 3],
        };
        let prim = build(Kind::Segment, Skeleton::Segment { a, b }, m);
        let s = prim.s;
        let perp = u.any_orthonormal_vector();
        for _ in 0..8 {
            let p = a + u * rng.range(-3.0, 4.0) * l + perp * rng.log_range(1e-6, 100.0) / s;
            ws.check(&prim, p, quad_segment(a, b, p, s), "segment");
        }
    }
    ws.report("extreme segment");
    let mut wa = Worst::default();
    for i in 0..25 {
        let center = rng.in_box(DVec3::ZERO, 2.0);
        let normal = rng.direction();
        let r = rng.log_range(0.3, 2.0);
        let start = normal.any_orthonormal_vector() * r;
        let theta = if i % 4 == 0 {
            2.0 * PI
        } else {
            rng.range(1e-3, 2.0 * PI)
        };
        let m = Material {
            radius: rng.log_range(1e-3, 3.0) * r,
            roundness: rng.log_range(0.2, 5.0),
            color: [0.5; 3],
        };
        let sk = Skeleton::Arc {
            center,
            normal,
            start,
            angle: theta,
        };
        let prim = build(Kind::Arc, sk, m);
        let Skeleton::Arc { normal, start, .. } = prim.skeleton else {
            unreachable!()
        };
        let s = prim.s;
        let e1 = start / r;
        let e2 = normal.cross(e1);
        for _ in 0..8 {
            let phi = rng.range(-1.0, 2.0 * PI + 1.0);
            let rho = r * (1.0 + rng.range(-1.0, 1.0) * rng.log_range(1e-4, 1.0));
            let z = rng.range(-1.0, 1.0) * rng.log_range(1e-6, 10.0) * r;
            let p = center + rho * (phi.cos() * e1 + phi.sin() * e2) + normal * z;
            wa.check(
                &prim,
                p,
                quad_arc(center, normal, start, theta, p, s),
                "arc",
            );
        }
    }
    wa.report("extreme arc");
    let mut wt = Worst::default();
    for _ in 0..25 {
        let c = rng.in_box(DVec3::ZERO, 2.0);
        let size = rng.log_range(0.3, 3.0);
        let v = [0; 3].map(|_| c + rng.direction() * size);
        let m = Material {
            radius: rng.log_range(1e-3, 3.0) * size,
            roundness: rng.log_range(0.2, 5.0),
            color: [0.5; 3],
        };
        let prim = build(Kind::Triangle, Skeleton::Triangle { vertices: v }, m);
        let s = prim.s;
        let n = (v[1] - v[0]).cross(v[2] - v[0]).normalize();
        let centroid = (v[0] + v[1] + v[2]) / 3.0;
        for _ in 0..8 {
            let q = centroid + rng.direction() * rng.range(0.0, 12.0) * size;
            let q = q - n * (q - v[0]).dot(n);
            let p = q + n * rng.range(-1.0, 1.0) * rng.log_range(1e-8, 10.0) * size;
            wt.check(&prim, p, quad_triangle(v, p, s), "triangle");
        }
    }
    wt.report("extreme triangle");
}

// ---------------------------------------------------------------- single precision

/// `f32` as a [`convpipe::arith::Real`], to measure how the forms behave in single precision.
#[derive(Clone, Copy, Debug, PartialEq, PartialOrd)]
struct F32(f32);

macro_rules! f32_op {
    ($tr:ident, $f:ident, $op:tt, $tra:ident, $fa:ident) => {
        impl std::ops::$tr for F32 {
            type Output = F32;
            fn $f(self, o: F32) -> F32 {
                F32(self.0 $op o.0)
            }
        }
        impl std::ops::$tra for F32 {
            fn $fa(&mut self, o: F32) {
                self.0 = self.0 $op o.0;
            }
        }
    };
}
f32_op!(Add, add, +, AddAssign, add_assign);
f32_op!(Sub, sub, -, SubAssign, sub_assign);
f32_op!(Mul, mul, *, MulAssign, mul_assign);

impl std::ops::Div for F32 {
    type Output = F32;
    fn div(self, o: F32) -> F32 {
        F32(self.0 / o.0)
    }
}
impl std::ops::Neg for F32 {
    type Output = F32;
    fn neg(self) -> F32 {
        F32(-self.0)
    }
}

impl convpipe::arith::Real for F32 {
    fn lit(self, x: f64) -> Self {
        F32(x as f32)
    }
    fn cast(self, _like: Self) -> Self {
        self
    }
    fn to_f64(self) -> f64 {
        self.0 as f64
    }
    fn shr(self, n: u32) -> Self {
        F32(self.0 * 2f32.powi(-(n as i32)))
    }
    fn shl(self, n: u32) -> Self {
        F32(self.0 * 2f32.powi(n as i32))
    }
    fn abs(self) -> Self {
        F32(self.0.abs())
    }
    fn sqrt(self) -> Self {
        F32(if self.0 > 0.0 { self.0.sqrt() } else { 0.0 })
    }
    fn recip(self) -> Self {
        F32(1.0 / self.0)
    }
    fn atan2(self, x: Self) -> Self {
        F32(self.0.atan2(x.0))
    }
}

/// docs/algorithm.md's two segment forms on the axis (`ρ = 0`, `P = 1`), `x` from the start.
fn segment_forms_on_axis<R: convpipe::arith::Real>(x: R, l: R, s: R) -> (R, R) {
    let one = s.lit(1.0);
    let two = s.lit(2.0);
    let lx = l - x;
    let ea = one + s * s * x * x;
    let eb = one + s * s * lx * lx;
    let first = x / (two * ea) + lx / (two * eb) + ((s * x).atan() + (s * lx).atan()) / (two * s);
    let m = s * s * x * lx;
    let second = l * (one + m) / (two * ea * eb) + (s * l).atan2(one - m) / (two * s);
    (first, second)
}

/// Single precision 30 lengths out along a segment's axis: docs/algorithm.md's first form loses
/// most of its digits, its atan2 form some, ours (the far-axis series) none to speak of.
#[test]
fn segment_forms_in_single_precision() {
    let (a, b) = (DVec3::ZERO, DVec3::X * 2.0);
    let prim = build(
        Kind::Segment,
        Skeleton::Segment { a, b },
        Material {
            radius: 0.4,
            roundness: 1.0,
            color: [0.5; 3],
        },
    );
    let s = prim.s;
    let (mut e_first, mut e_second, mut e_ours) = (0.0f64, 0.0f64, 0.0f64);
    for k in 0..20 {
        let x = 2.0 * (30.0 + k as f64 * 0.25);
        let p = DVec3::X * x;
        let (f_ref, _) = quad_segment(a, b, p, s);
        let (first, second) = segment_forms_on_axis(F32(x as f32), F32(2.0), F32(s as f32));
        let ours = prim.unit_field(convpipe::arith::V3::new(F32(x as f32), F32(0.0), F32(0.0)));
        e_first = e_first.max((first.0 as f64 - f_ref).abs() / f_ref);
        e_second = e_second.max((second.0 as f64 - f_ref).abs() / f_ref);
        e_ours = e_ours.max((ours.0 as f64 - f_ref).abs() / f_ref);
    }
    eprintln!(
        "f32, 30 lengths out on the axis (s l = {}): first form {e_first:.2e}, atan2 form {e_second:.2e}, ours {e_ours:.2e}",
        s * 2.0
    );
    assert!(e_ours < 1e-5, "ours {e_ours}");
    assert!(
        e_first > 100.0 * e_ours,
        "the first form should be visibly worse: {e_first}"
    );
}

// ---------------------------------------------------------------- the extremes

/// `a + b` as a double-double `(sum, error)`, exact (Knuth's two-sum).
fn two_sum(a: f64, b: f64) -> (f64, f64) {
    let s = a + b;
    let bb = s - a;
    (s, (a - (s - bb)) + (b - bb))
}

/// `a · b` as `(product, error)`, exact (by the fused multiply-add).
fn two_prod(a: f64, b: f64) -> (f64, f64) {
    let p = a * b;
    (p, a.mul_add(b, -p))
}

/// `Σ ± x_i²` of double-double numbers `(hi, lo)`, to about 2⁻¹⁰⁰ relative of the largest
/// term: what the arc's reference needs for `ρ² - r²` next to the circle.
fn dd_sum_squares(terms: &[((f64, f64), f64)]) -> f64 {
    let (mut hi, mut lo) = (0.0f64, 0.0f64);
    for &((h, l), sign) in terms {
        let (p, e) = two_prod(h, h);
        let (s1, e1) = two_sum(hi, sign * p);
        hi = s1;
        lo += e1 + sign * (e + 2.0 * h * l + l * l);
    }
    hi + lo
}

/// The exact difference `p - c` of two floats as a double-double.
fn dd_diff(p: f64, c: f64) -> (f64, f64) {
    two_sum(p, -c)
}

/// `(F, ∇F)` by quadrature along an arc whose frame is the coordinate axes (normal `ẑ`,
/// first end along `x̂` from `center`), at the exact point `p`: in the angle `ψ` from the
/// point's own direction, `|p - q(ψ)|² = (ρ - r)² + z² + 4 ρ r sin²(ψ/2)` with `ρ - r` from
/// `ρ² - r²` in double-double, so nothing cancels next to the circle however thin the
/// kernel (`s·r` to 1e8 and beyond).
fn quad_arc_axes(center: DVec3, r: f64, theta: f64, p: DVec3, s: f64) -> (f64, DVec3) {
    let (x, y, z) = (
        dd_diff(p.x, center.x),
        dd_diff(p.y, center.y),
        dd_diff(p.z, center.z),
    );
    let (xf, yf, zf) = (x.0 + x.1, y.0 + y.1, z.0 + z.1);
    let rho = xf.hypot(yf);
    let d2 = dd_sum_squares(&[(x, 1.0), (y, 1.0), ((r, 0.0), -1.0)]);
    let dr = d2 / (rho + r);
    let phi0 = yf.atan2(xf).rem_euclid(2.0 * PI);
    let (sn0, cs0) = phi0.sin_cos();
    let mut f = |psi: f64| {
        let sh = (0.5 * psi).sin();
        let rad = dr + 2.0 * r * sh * sh;
        let tan = -r * psi.sin();
        let e = 1.0 + s * s * (dr * dr + zf * zf + 4.0 * rho * r * sh * sh);
        let g = -4.0 * s / (e * e * e);
        let (gx, gy) = (rad * cs0 - tan * sn0, rad * sn0 + tan * cs0);
        [r / (e * e), r * g * gx, r * g * gy, r * g * zf]
    };
    let (lo, hi) = (-phi0, theta - phi0);
    let w = 1.0 / (s * r);
    let mut breaks = vec![0.0, -2.0 * PI, 2.0 * PI];
    for k in [1.0, 10.0, 1e2, 1e3, 1e4, 1e5, 1e6] {
        for c in [0.0, -2.0 * PI, 2.0 * PI] {
            breaks.extend([c - k * w, c + k * w]);
        }
    }
    unpack(integrate(&mut f, lo, hi, &breaks), s)
}

/// `(F, ∇F)` by quadrature along a segment from `a` along `x̂` of length `l`, at the exact
/// point `p` (its offset from `a` in double-double).
fn quad_segment_x(a: DVec3, l: f64, p: DVec3, s: f64) -> (f64, DVec3) {
    let x = dd_diff(p.x, a.x);
    let (dy, dz) = (dd_diff(p.y, a.y), dd_diff(p.z, a.z));
    let (dy, dz) = (dy.0 + dy.1, dz.0 + dz.1);
    let rho2 = dy * dy + dz * dz;
    let mut f = |t: f64| {
        let dx = (x.0 - t) + x.1;
        let e = 1.0 + s * s * (rho2 + dx * dx);
        let g = -4.0 * s / (e * e * e);
        [1.0 / (e * e), g * dx, g * dy, g * dz]
    };
    let xf = x.0 + x.1;
    let w = (1.0 + s * s * rho2).sqrt() / s;
    let mut breaks = vec![xf];
    for k in [1.0, 10.0, 1e2, 1e3, 1e4, 1e5, 1e6, 1e7] {
        breaks.extend([xf - k * w, xf + k * w]);
    }
    unpack(integrate(&mut f, 0.0, l, &breaks), s)
}

/// Relative errors of value and gradient at `p` (see [`Worst::check`]), both the unit field
/// and the weighted one (`w · F`, as the renderers evaluate it), as `(value, gradient)`;
/// `None` where anything is not finite.
fn errors(prim: &Primitive, p: DVec3, (f_ref, g_ref): (f64, DVec3)) -> Option<(f64, f64)> {
    let f = prim.unit_field(convpipe::arith::V3::from(p));
    let (fw, gw) = prim.field_grad(p);
    if !(f.is_finite() && fw.is_finite() && gw.is_finite()) {
        return None;
    }
    let g = gw / prim.w;
    let ev = ((f - f_ref).abs()).max((fw / prim.w - f_ref).abs()) / f_ref.abs();
    let eg = (g - g_ref).length() / (g_ref.length() + f_ref * prim.s);
    Some((ev, eg))
}

/// The unit field's relative error and the gradient's (see [`Worst::check`]) may be this
/// many times `κ = ε·s·(|p − frame origin| + size)`, the change of `F` when the point's
/// coordinates in the closed form's frame move by one rounding — what any closed form
/// computed from those coordinates loses — plus 64 ε.
const KAPPA_TIMES: f64 = 4.0;

/// Largest error seen, in units of the bound `64 ε + KAPPA_TIMES κ`, and where.
#[derive(Default)]
struct WorstKappa {
    value: f64,
    grad: f64,
    n: usize,
    at: String,
}

impl WorstKappa {
    /// Check the unit field and the weighted one at `p` against the reference.
    fn check(
        &mut self,
        prim: &Primitive,
        p: DVec3,
        reference: (f64, DVec3),
        kappa: f64,
        what: &str,
    ) {
        let Some((ev, eg)) = errors(prim, p, reference) else {
            panic!("{what}: not finite at {p} (w = {:e})", prim.w);
        };
        let bound = 64.0 * f64::EPSILON + KAPPA_TIMES * kappa;
        assert!(
            ev <= bound && eg <= bound,
            "{what}: at {p}, s = {:e}, w = {:e}: value {ev:e}, gradient {eg:e}, κ = {kappa:e}",
            prim.s,
            prim.w
        );
        let (v, g) = (ev / bound, eg / bound);
        if v > self.value {
            self.at = format!("{what} at {p}, s = {:e}, w = {:e}", prim.s, prim.w);
        }
        self.value = self.value.max(v);
        self.grad = self.grad.max(g);
        self.n += 1;
    }
    fn report(&self, kind: &str) {
        eprintln!(
            "{kind}: {} points, largest error / bound: value {:.2}, gradient {:.2} (worst value: {})",
            self.n, self.value, self.grad, self.at
        );
    }
}

/// The primitive twice: at `T = 0.5` and at the largest threshold the scene loader admits
/// for it (its field and slope at most 1e300), where the arc's weight no longer folds
/// into its closed form's constants.
fn at_both_thresholds(kind: Kind, sk: Skeleton, m: Material) -> [Primitive; 2] {
    let small = build(kind, sk.clone(), m);
    let peak = small.skeleton_field();
    let t = 0.5 * 0.5 * 1e300 / (peak * (2.0 * small.s).max(1.0));
    let big = Primitive::new(kind, sk, m, t).expect("within the loader's limits");
    [small, big]
}

/// Arcs from wide to very thin kernels (`s·r` from 1 to 1e10, the span the scene loader
/// admits), radii from 1e-40 to 1e14, centres up to 5e14, stiff and plain, at both ends of
/// the thresholds: at points on, next to and around the arc, at and beyond its ends, on
/// its axis and far away. Before, at `s·r` = 1e8 a few widths beyond an end the field
/// came out negative, 3 widths inside an end 8e-3 wrong, and at `T` = 1e300 infinite.
#[test]
fn arc_at_the_extremes_matches_quadrature() {
    let mut worst = WorstKappa::default();
    for sr in [1.0, 1e2, 1e4, 1e6, 1e8, 1e10] {
        for (k, (r, c)) in [
            (1.0, 0.0),
            (1e-40, 0.0),
            (1e12, 0.0),
            (1e14, 5e14),
            (1.0, 1e6),
        ]
        .into_iter()
        .enumerate()
        {
            for (j, theta) in [0.3, PI, 5.5, 2.0 * PI].into_iter().enumerate() {
                let center = DVec3::new(c, -c, 0.5 * c);
                let b = if (j + k) % 3 == 0 { 0.05 } else { 1.0 };
                let m = Material {
                    radius: r / (sr * b),
                    roundness: b,
                    color: [0.5; 3],
                };
                let sk = Skeleton::Arc {
                    center,
                    normal: DVec3::Z,
                    start: DVec3::X * r,
                    angle: theta,
                };
                for prim in at_both_thresholds(Kind::Arc, sk, m) {
                    let Skeleton::Arc { start, angle, .. } = prim.skeleton else {
                        unreachable!()
                    };
                    let r = start.length();
                    let s = prim.s;
                    let w = 1.0 / s;
                    let at = |phi: f64, dr: f64, dz: f64| {
                        center + DVec3::new((r + dr) * phi.cos(), (r + dr) * phi.sin(), dz)
                    };
                    let mut pts = vec![
                        center,
                        center + DVec3::Z * r,
                        center + DVec3::Z * (3.0 * w),
                        center + DVec3::new(1e-9 * r, 0.0, 0.1 * r),
                        center + DVec3::new(100.0 * r, 50.0 * r, 30.0 * r),
                    ];
                    let da = 3.0 * w / r;
                    for phi in [
                        0.5 * angle,
                        0.0,
                        angle,
                        -da,
                        angle + da,
                        da,
                        angle - da,
                        -0.1,
                    ]
                    .into_iter()
                    .chain([angle + 0.5 * (2.0 * PI - angle)])
                    {
                        for (dr, dz) in [
                            (0.0, 0.0),
                            (w, 0.0),
                            (-0.3 * w, 2.0 * w),
                            (30.0 * w, 0.0),
                            (0.0, 1e3 * w),
                            (-0.5 * r, 0.0),
                        ] {
                            pts.push(at(phi, dr, dz));
                        }
                    }
                    for p in pts {
                        let kappa = f64::EPSILON * s * ((p - center).length() + r);
                        let reference = quad_arc_axes(center, r, angle, p, s);
                        worst.check(&prim, p, reference, kappa, "arc");
                    }
                }
            }
        }
    }
    worst.report("extreme arc");
}

/// Segments from wide to very thin kernels (`s·l` from 1 to 1e10), lengths from 1e-40 to
/// 1e14, starts up to 5e14 and 1e15, stiff and plain, at both ends of the thresholds: on,
/// next to and along the segment, at and beyond its ends, far out on its axis (the series)
/// and far away.
#[test]
fn segment_at_the_extremes_matches_quadrature() {
    let mut worst = WorstKappa::default();
    for sl in [1.0, 1e2, 1e4, 1e6, 1e8, 1e10] {
        for (k, (l, c)) in [
            (1.0, 0.0),
            (1e-40, 0.0),
            (1e12, 0.0),
            (1e14, 5e14),
            (1.0, 1e6),
            (2048.0, 1e15),
        ]
        .into_iter()
        .enumerate()
        {
            let a = DVec3::new(c, -c, 0.5 * c);
            let b = a + DVec3::X * l;
            let l = b.x - a.x;
            let round = if k % 2 == 0 { 0.05 } else { 1.0 };
            let m = Material {
                radius: l / (sl * round),
                roundness: round,
                color: [0.5; 3],
            };
            for prim in at_both_thresholds(Kind::Segment, Skeleton::Segment { a, b }, m) {
                assert_eq!(prim.kind(), Kind::Segment);
                let s = prim.s;
                let w = 1.0 / s;
                for x in [0.5 * l, 0.0, l, -3.0 * w, l + 3.0 * w, 3.0 * w, -10.0 * l]
                    .into_iter()
                    .chain([l + 1e3 * w, -1e6 * w])
                {
                    for (dy, dz) in [
                        (0.0, 0.0),
                        (w, 0.0),
                        (-0.3 * w, 2.0 * w),
                        (30.0 * w, 0.0),
                        (0.0, 1e3 * w),
                        (0.0, 10.0 * l),
                    ] {
                        let p = a + DVec3::new(x, dy, dz);
                        let kappa = f64::EPSILON * s * ((p - a).length() + l);
                        worst.check(&prim, p, quad_segment_x(a, l, p, s), kappa, "segment");
                    }
                }
            }
        }
    }
    worst.report("extreme segment");
}
