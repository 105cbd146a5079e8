//! Measuring a shell against the region it must contain, by seeded sampling (what
//! `convpipe check` reports).
//!
//! - Automatic shell of primitive `i`: the region is `{ f_i >= ε k_i }`, `ε = shell_cutoff · T`
//!   and `k_i` its cut factor ([`crate::shell::overlap`]); a sample outside the shell with
//!   `f_i >= ε k_i` is a violation.
//! - Explicit shell: the region is the surface's inside `{ Σ_j f_j >= T }` over its
//!   primitives; a sample outside with that sum `>= T` is a violation, and the largest sum
//!   found outside is what the shell cuts off.
//!
//! Half the samples are uniform in a box around the shell and the region (for the volume
//! ratio); the other half lie just outside the shell's outer boundary, found along rays
//! from a point of the skeleton, where a violation would first show. Shells or regions
//! without a bound (a plane's slab) are measured within the box around the camera's view
//! volume.

use crate::camera::Camera;
use crate::field::{Primitive, Skeleton};
use crate::scene::{Projection, Scene};
use crate::shell::bounds::{Extent, free_form_extent};
use crate::shell::rng::SplitMix64;
use crate::shell::{Shell, ShellOrigin, support};
use glam::DVec3;

/// What sampling found for one shell.
#[derive(Clone, Debug, PartialEq)]
pub struct ShellCheck {
    /// Points sampled.
    pub samples: u64,
    /// Sampled points outside the shell where the field reaches the shell's level
    /// (`ε` for automatic shells, `T` for explicit ones).
    pub violations: u64,
    /// Largest field found outside the shell, as a fraction of `T` (the primitive's own
    /// field for automatic shells, the sum over its primitives for explicit ones).
    pub max_field_outside: f64,
    /// Shell volume over the region's volume (within the sampling box), Monte Carlo;
    /// `None` when no sample fell in the region.
    pub tightness: Option<f64>,
    /// `"auto:<kind>"` (the kind the skeleton evaluates as) or `"explicit"`.
    pub kind: String,
}

/// Sample `shell` of `scene` with `samples` points from `seed` (see the module doc).
pub fn check_shell(scene: &Scene, shell: &Shell, samples: u64, seed: u64) -> ShellCheck {
    let t = scene.threshold;
    let prims: Vec<&Primitive> = shell
        .primitives
        .iter()
        .filter_map(|&i| scene.primitives.get(i))
        .collect();
    // An automatic shell is held to its own cut (`ε k_i`, below ε where shells blend).
    let (kind, level) = match shell.origin {
        ShellOrigin::Auto => {
            let k = prims.first().map_or("none", |p| p.kind().name());
            (format!("auto:{k}"), shell.level)
        }
        ShellOrigin::Explicit(_) => ("explicit".to_string(), t),
    };
    let mut out = ShellCheck {
        samples: 0,
        violations: 0,
        max_field_outside: 0.0,
        tightness: None,
        kind,
    };
    let field = |x: DVec3| prims.iter().map(|p| p.field_grad(x).0).sum::<f64>();
    let Some((lo, hi)) = sampling_box(scene, shell, &prims, level) else {
        return out;
    };
    let ext = hi - lo;
    let mut rng = SplitMix64::new(seed);
    let record = |out: &mut ShellCheck, x: DVec3, inside: bool| -> f64 {
        out.samples += 1;
        let f = field(x);
        if !inside {
            out.max_field_outside = out.max_field_outside.max(f / t);
            if f >= level {
                out.violations += 1;
            }
        }
        f
    };

    // Uniform samples: violations and the volume ratio.
    let uniform = samples / 2;
    let (mut in_shell, mut in_region) = (0u64, 0u64);
    for _ in 0..uniform {
        let x = lo + ext * DVec3::new(rng.unit(), rng.unit(), rng.unit());
        let inside = shell.form.contains(x);
        let f = record(&mut out, x, inside);
        in_shell += inside as u64;
        in_region += (f >= level) as u64;
    }
    if in_region > 0 {
        out.tightness = Some(in_shell as f64 / in_region as f64);
    }

    // Just outside the outer boundary, along rays from an anchor towards the box's surface.
    let anchor = anchor_point(shell, &prims, lo, hi);
    for _ in uniform..samples {
        let u = rng.direction();
        let t_max = exit_distance(anchor, u, lo, hi);
        let x = match outer_crossing(shell, anchor, u, t_max) {
            Some(tb) => {
                // From 1e-8 to 1e-1 of the anchor's distance beyond the crossing.
                let rel = 10f64.powf(-1.0 - 7.0 * rng.unit());
                anchor + u * (tb + rel * tb.max(1e-12 * ext.length()))
            }
            None => anchor + u * (t_max * rng.unit()),
        };
        let inside = shell.form.contains(x);
        record(&mut out, x, inside);
    }
    out
}

/// The box sampled: around the shell and around a bound of the region; the view volume's
/// box stands in for whichever is unbounded. 10 % margin on every side.
fn sampling_box(
    scene: &Scene,
    shell: &Shell,
    prims: &[&Primitive],
    level: f64,
) -> Option<(DVec3, DVec3)> {
    // If Σ f_j >= level then some f_j >= level / n: the region lies in the union of those
    // supports.
    let per = level / prims.len().max(1) as f64;
    let region = prims.iter().fold(Extent::Empty, |acc, p| {
        acc.union(match support::support_radius(p, per) {
            None => Extent::Empty,
            Some(d) => skeleton_extent(&p.skeleton, d),
        })
    });
    let ext = free_form_extent(&shell.form).union(region);
    let (lo, hi) = match ext {
        Extent::Bounded(lo, hi) => (lo, hi),
        Extent::Empty => return None,
        Extent::Unbounded => view_box(scene),
    };
    let m = (hi - lo) * 0.1;
    let (lo, hi) = (lo - m, hi + m);
    let ok = (hi - lo).is_finite() && (hi - lo).min_element() > 0.0;
    ok.then_some((lo, hi))
}

/// The box of `skeleton ⊕ B(d)`.
fn skeleton_extent(skeleton: &Skeleton, d: f64) -> Extent {
    let pts: Vec<DVec3> = match skeleton {
        Skeleton::Point { center } => vec![*center],
        Skeleton::Segment { a, b } => vec![*a, *b],
        Skeleton::Triangle { vertices } => vertices.to_vec(),
        // The arc lies in the disc of its circle.
        Skeleton::Arc {
            center,
            normal,
            start,
            ..
        } => {
            let r = start.length();
            let e1 = *start / r;
            let e2 = normal.cross(e1);
            vec![
                *center + e1 * r + e2 * r,
                *center + e1 * r - e2 * r,
                *center - e1 * r + e2 * r,
                *center - e1 * r - e2 * r,
            ]
        }
        Skeleton::Plane { .. } => return Extent::Unbounded,
    };
    let lo = pts.iter().copied().reduce(DVec3::min).unwrap_or_default() - DVec3::splat(d);
    let hi = pts.iter().copied().reduce(DVec3::max).unwrap_or_default() + DVec3::splat(d);
    Extent::Bounded(lo, hi)
}

/// The axis-aligned box of the camera's view volume between `near` and `far`.
pub fn view_box(scene: &Scene) -> (DVec3, DVec3) {
    let cam = Camera::new(&scene.camera, scene.image.width, scene.image.height);
    let mut lo = DVec3::splat(f64::INFINITY);
    let mut hi = DVec3::splat(f64::NEG_INFINITY);
    for z in [cam.near, cam.far] {
        for (sx, sy) in [(-1.0, -1.0), (-1.0, 1.0), (1.0, -1.0), (1.0, 1.0)] {
            let k = match cam.projection {
                Projection::Perspective => z,
                Projection::Orthographic => 1.0,
            };
            let p = cam.eye
                + cam.forward * z
                + cam.right * (sx * cam.tx * k)
                + cam.up * (sy * cam.ty * k);
            lo = lo.min(p);
            hi = hi.max(p);
        }
    }
    (lo, hi)
}

/// A point the rays start from: inside an automatic shell (a point of its skeleton), or
/// the middle of an explicit shell's box.
fn anchor_point(shell: &Shell, prims: &[&Primitive], lo: DVec3, hi: DVec3) -> DVec3 {
    let mid = 0.5 * (lo + hi);
    if matches!(shell.origin, ShellOrigin::Explicit(_)) && shell.form.contains(mid) {
        return mid;
    }
    let Some(p) = prims.first() else {
        return mid;
    };
    match &p.skeleton {
        Skeleton::Point { center } => *center,
        Skeleton::Segment { a, b } => 0.5 * (*a + *b),
        Skeleton::Triangle {
            vertices: [a, b, c],
        } => (*a + *b + *c) / 3.0,
        Skeleton::Arc {
            center,
            normal,
            start,
            angle,
        } => {
            let r = start.length();
            let e1 = *start / r;
            let e2 = normal.cross(e1);
            *center + (e1 * (0.5 * angle).cos() + e2 * (0.5 * angle).sin()) * r
        }
        Skeleton::Plane { point, normal } => mid - *normal * normal.dot(mid - *point),
    }
}

/// Distance along `u` from `o` (inside the box) to the box's surface.
fn exit_distance(o: DVec3, u: DVec3, lo: DVec3, hi: DVec3) -> f64 {
    let mut t = f64::INFINITY;
    for k in 0..3 {
        if u[k] > 0.0 {
            t = t.min((hi[k] - o[k]) / u[k]);
        } else if u[k] < 0.0 {
            t = t.min((lo[k] - o[k]) / u[k]);
        }
    }
    t.max(0.0)
}

/// The outermost crossing of the shell's boundary along `o + t u`, `t ∈ [0, t_max]`: march
/// inwards from `t_max` to the first inside point, then bisect.
fn outer_crossing(shell: &Shell, o: DVec3, u: DVec3, t_max: f64) -> Option<f64> {
    const STEPS: usize = 256;
    let inside = |t: f64| shell.form.contains(o + u * t);
    let mut out_t = t_max;
    for k in (0..STEPS).rev() {
        let t = t_max * k as f64 / STEPS as f64;
        if inside(t) {
            let mut a = t;
            for _ in 0..80 {
                let m = 0.5 * (a + out_t);
                if inside(m) {
                    a = m;
                } else {
                    out_t = m;
                }
            }
            return Some(out_t);
        }
        out_t = t;
    }
    None
}
