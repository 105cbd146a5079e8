//! The framebuffer every renderer fills, and its writers (PNG, PFM, heat maps).

pub mod ascii;
pub mod heat;
pub mod pfm;
pub mod png;
pub mod srgb;

use glam::DVec3;

/// What one pixel's ray found.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pixel {
    /// Hit distance along the ray's unit direction; `+inf` on a miss.
    pub t: f64,
    /// Unit outward normal at the hit (zero on a miss).
    pub normal: DVec3,
    /// Shaded linear RGB (the background on a miss).
    pub rgb: [f32; 3],
    /// Work spent on this pixel.
    pub cost: PixelCost,
}

/// Per-pixel work counters, for cost heat maps.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct PixelCost {
    /// Quadtree tiles whose footprint contains this pixel and that were visited, each
    /// counted once per pixel it covers divided out (see the renderer's docs).
    pub tiles: u32,
    /// Envelope tests spent on this pixel (its share of tile tests plus its depth tests).
    pub tests: u32,
    /// Primitive field evaluations along this pixel's ray.
    pub field_evals: u32,
}

impl Pixel {
    /// A pixel whose ray missed.
    pub fn miss(background: [f64; 3]) -> Self {
        Self {
            t: f64::INFINITY,
            normal: DVec3::ZERO,
            rgb: background.map(|c| c as f32),
            cost: PixelCost::default(),
        }
    }

    /// Did the ray hit?
    pub fn hit(&self) -> bool {
        self.t.is_finite()
    }
}

/// A rendered image with depth, normals and cost, row 0 at the top.
#[derive(Clone, Debug, PartialEq)]
pub struct Frame {
    /// Image width, pixels.
    pub width: u32,
    /// Image height, pixels.
    pub height: u32,
    /// Row-major, `width * height`.
    pub pixels: Vec<Pixel>,
}

/// Can `frames` frames of `width × height` be allocated now? Reserves and releases the
/// memory fallibly, so that an image too big for memory is a clear error up front rather
/// than an abort (SIGABRT) on the renderer's infallible allocation.
pub fn preflight(width: u32, height: u32, frames: u64) -> Result<(), String> {
    let pixels = u64::from(width) * u64::from(height);
    let bytes = pixels
        .saturating_mul(frames)
        .saturating_mul(std::mem::size_of::<Pixel>() as u64);
    let fail = || {
        format!(
            "{width} x {height} needs {:.1} GB for {frames} frame(s) of {} bytes a pixel; cannot allocate that",
            bytes as f64 / 1e9,
            std::mem::size_of::<Pixel>()
        )
    };
    let n = usize::try_from(pixels.saturating_mul(frames)).map_err(|_| fail())?;
    let mut v: Vec<Pixel> = Vec::new();
    v.try_reserve_exact(n).map_err(|_| fail())?;
    Ok(())
}

impl Frame {
    /// A frame of misses.
    pub fn new(width: u32, height: u32, background: [f64; 3]) -> Self {
        Self {
            width,
            height,
            pixels: vec![Pixel::miss(background); width as usize * height as usize],
        }
    }

    /// Pixel `(i, j)`.
    #[inline]
    pub fn at(&self, i: u32, j: u32) -> &Pixel {
        &self.pixels[j as usize * self.width as usize + i as usize]
    }

    /// Mutable pixel `(i, j)`.
    #[inline]
    pub fn at_mut(&mut self, i: u32, j: u32) -> &mut Pixel {
        &mut self.pixels[j as usize * self.width as usize + i as usize]
    }
}

/// Work counters of one render, for `--stats`. Every model fills the common fields; the
/// model-specific ones go in `extra` (names are stable: reports and tests read them).
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize)]
pub struct RenderStats {
    /// `golden`, `reference`, `hw`, …
    pub model: String,
    /// Quadtree tiles visited (tiles reached, including those culled there).
    pub tiles_visited: u64,
    /// Envelope tests (one per live shell per tile or depth cell tested).
    pub envelope_tests: u64,
    /// Binary-depth steps (depth cells transformed).
    pub depth_steps: u64,
    /// Primitive field evaluations (one primitive at one point, value and derivative).
    pub field_evals: u64,
    /// Pixels whose ray hit the surface.
    pub pixels_hit: u64,
    /// Wall-clock time of the render, milliseconds.
    pub wall_ms: f64,
    /// Model-specific counters.
    pub extra: std::collections::BTreeMap<String, u64>,
    /// Hardware model: overflows, saturations and ranges per datapath.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub datapaths: Option<crate::arith::stats::DatapathStats>,
    /// Hardware model: the units and sub-units the scene instantiates.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub units: Option<Vec<String>>,
}

/// Shade a hit: Lambert plus ambient from the scene's light, colour blended by the
/// primitives' field contributions `(index, f_i)` at the hit point.
pub fn shade(scene: &crate::scene::Scene, normal: DVec3, weights: &[(usize, f64)]) -> [f32; 3] {
    let blend = |scale: &dyn Fn(f64) -> f64| {
        let mut rgb = [0.0f64; 3];
        let mut total = 0.0;
        for &(i, f) in weights {
            let f = scale(f.max(0.0));
            let c = scene.primitives[i].material.color;
            for k in 0..3 {
                rgb[k] += f * c[k];
            }
            total += f;
        }
        (rgb, total)
    };
    let (mut rgb, mut total) = blend(&|f| f);
    if !total.is_finite() {
        // A contribution so large the sum overflowed (an extreme scene's closed form can
        // reach `inf`): blend relative to the largest, an infinite one outweighing the rest.
        let m = weights.iter().fold(0.0f64, |m, &(_, f)| m.max(f));
        (rgb, total) = if m.is_finite() {
            blend(&|f| f / m)
        } else {
            blend(&|f| f64::from(u8::from(f == f64::INFINITY)))
        };
    }
    if total > 0.0 {
        rgb = rgb.map(|c| c / total);
    } else {
        rgb = [0.7; 3];
    }
    let l = &scene.light;
    let lambert = normal.dot(l.direction).max(0.0);
    let k = l.ambient + (1.0 - l.ambient) * lambert;
    rgb.map(|c| (c * k).clamp(0.0, 1.0) as f32)
}

#[cfg(test)]
mod shade_tests {
    use super::*;

    #[test]
    fn overflowing_contributions_still_shade_a_colour() {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/fig8.toml");
        let scene = crate::scene::Scene::load(&path).unwrap();
        let n = scene.light.direction;
        let alone = |i| shade(&scene, n, &[(i, 1.0)]);
        // An infinite contribution outweighs every finite one.
        assert_eq!(shade(&scene, n, &[(1, f64::INFINITY), (2, 5.0)]), alone(1));
        // Finite contributions whose sum overflows blend as their ratios say.
        let big = shade(&scene, n, &[(1, f64::MAX), (2, f64::MAX)]);
        let small = shade(&scene, n, &[(1, 1.0), (2, 1.0)]);
        assert_eq!(big, small);
        assert!(big.iter().all(|c| (0.0..=1.0).contains(c)));
    }
}
