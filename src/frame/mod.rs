//! The framebuffer every renderer fills, and its writers (PNG, PFM, heat maps).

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
    pub width: u32,
    pub height: u32,
    /// Row-major, `width * height`.
    pub pixels: Vec<Pixel>,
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
