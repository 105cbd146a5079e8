//! Shared by the robustness and stress tests: is a frame's every hit where the surface is?

use convpipe::arith::V3;
use convpipe::camera::Camera;
use convpipe::frame::Frame;
use convpipe::scene::Scene;
use convpipe::units::field_bound::Bound;

/// How far below `T` the closed forms' field at a hit may be: the shells cut off at most
/// `blend_loss · T` (0.008 by default) where a few primitives blend and `shell_cutoff · T`
/// each elsewhere, and the root lies within the solver's tolerance.
pub const HIT_FIELD_TOL: f64 = 0.05;

/// The hits of `frame` that the field says are not on the surface, one line each. At a
/// hit `p` the scene's field (every primitive's closed form, no shells) must be finite,
/// at most the sum of the primitives' rigorous bounds at `p` (plain geometry and the
/// kernel's monotone bound, independent of the closed forms: a closed form above it is
/// wrong) and at least `T (1 − HIT_FIELD_TOL)`, and within that of `T` unless the hit is
/// on the near plane (where the solid is clipped and the field may be anything above).
/// `rel`: the hit's depth tolerance as a fraction of `far − near`; the bound is taken over
/// a ball of that radius (a hardware model's depths are only that good).
pub fn spurious_hits(scene: &Scene, frame: &Frame, rel: f64) -> Vec<String> {
    let (w, h) = (scene.image.width, scene.image.height);
    let cam = Camera::new(&scene.camera, w, h);
    let bounds: Vec<Bound> = scene.primitives.iter().map(Bound::new).collect();
    let t = scene.threshold;
    let mut out = Vec::new();
    for (k, px) in frame.pixels.iter().enumerate() {
        if !px.hit() {
            continue;
        }
        let (i, j) = (k as u32 % w, k as u32 / w);
        let ray = cam.ray(i, j);
        let p = ray.origin + ray.dir * px.t;
        let rad = rel * (ray.t_far - ray.t_near);
        let f: f64 = scene.primitives.iter().map(|q| q.field(V3::from(p))).sum();
        let u: f64 = bounds.iter().map(|b| b.upper(V3::from(p), rad)).sum();
        let on_near = px.t <= ray.t_near + rad + 1e-12 * ray.t_near.abs();
        let why = if !f.is_finite() {
            Some("the field is not finite")
        } else if u < t * (1.0 - HIT_FIELD_TOL) {
            Some("the rigorous bound stays below T")
        } else if rel == 0.0 && f > u * (1.0 + 1e-9) {
            Some("the field exceeds its rigorous bound")
        } else if rel == 0.0 && f < t * (1.0 - HIT_FIELD_TOL) {
            Some("the field is below T")
        } else if rel == 0.0 && !on_near && f > t * (1.0 + HIT_FIELD_TOL) {
            Some("the field is above T off the near plane")
        } else {
            None
        };
        if let Some(why) = why {
            out.push(format!(
                "pixel ({i}, {j}) hit at t = {:e}: {why} (f = {f:e}, bound {u:e}, T = {t:e})",
                px.t
            ));
        }
    }
    out
}
