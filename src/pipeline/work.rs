//! The work record the timing model replays: what each unit did for each tile and
//! pixel, recorded by the functional model so that timing never recomputes a result.

/// What the coefficient transformer, perturbation max unit and envelope tester did for
/// one tile (producing its four children): the timing model replays these.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct TileWork {
    /// Bit `k` set when child `k` (top-left, top-right, bottom-left, bottom-right)
    /// survived the envelope test.
    pub survivors: u8,
    /// Bit `k` set when child `k` lies in the image (padding children are skipped).
    pub computed: u8,
    /// Quadric transforms (one per live quadric per computed child).
    pub ct_ops: u32,
    /// Perturbation bounds (one per live shell with perturbations per computed child).
    pub pmu_ops: u32,
    /// Envelope tests (one per live shell per computed child).
    pub et_ops: u32,
    /// Shells live at this tile (its children's live lists are subsets).
    pub live: u32,
    /// Coefficient sets the tile carries: the live node sets of its live shells (what its
    /// stack entry and its item into the coefficient transformer hold).
    pub quadrics: u32,
}

/// What the binary-depth unit and root solver did for one pixel.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct PixelWork {
    /// The pixel was reached by the quadtree (some shell live at its leaf).
    pub reached: bool,
    /// Depth cells transformed: one dependent chain (each step waits for the last's
    /// envelope test), the pixel's searches one after the other.
    pub bdu_ops: u32,
    /// Primitive field evaluations.
    pub rs_ops: u32,
    /// Coefficient sets of the shells live at the pixel (the payload of its item into
    /// the binary-depth unit).
    pub quadrics: u32,
    /// Primitive depth intervals (spans) the binary-depth unit passed to the root solver
    /// (the payload of its item into the root solver).
    pub spans: u32,
    /// The root solver's work for this pixel: `rays[ray - 1]` of the [`WorkTree`] (0:
    /// no spans, no root solve). Set by the recorder.
    pub ray: u32,
}

/// What the root solver did along one pixel's ray, from the bit-accurate model's own
/// counts (`units::root_solver::RootWork`): the timing model charges each part of it
/// (docs/hardware.md §Timing model).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct RayWork {
    /// Field evaluations by primitive kind (`field::Kind::ALL` order).
    pub evals: [u32; 5],
    /// Rounds of independent evaluations by kind (each round waits for the last).
    pub rounds: [u32; 5],
    /// Pieces examined.
    pub pieces: u32,
    /// Hermite-to-Bernstein conversions.
    pub conversions: u32,
    /// De Casteljau halvings (root isolation and peak searches): a dependent chain.
    pub halvings: u32,
    /// Roots checked against the exact field.
    pub root_checks: u32,
    /// Function-unit calls by [`FunctionUnit`](super::FunctionUnit) (`atan2`, `recip`,
    /// `sqrt`, the order of `FunctionUnit::ALL`).
    pub fu: [u32; 3],
}

impl RayWork {
    /// All field evaluations.
    pub fn evals_total(&self) -> u32 {
        self.evals.iter().sum()
    }

    /// All rounds.
    pub fn rounds_total(&self) -> u32 {
        self.rounds.iter().sum()
    }
}

/// The traversal's work, tile by tile and pixel by pixel, recorded by the functional
/// model so the timing model can schedule it without recomputing it. Only tiles and
/// pixels that intersect the image are stored (the traversal never visits the padding of
/// the square quadtree), so its size follows the image, not the padded square.
///
/// Each level's records are stored in blocks of [`WORK_BLOCK`]² (see
/// [`WorkTree::tile_index`]), not row by row: the timing model reads them in quadtree
/// order, eight contexts at a time, and a row-major grid put every 2×2 quad on two rows
/// a whole image row apart (a cache miss per record at 512²: the replay's two costliest
/// instructions on fig5).
#[derive(Clone, Debug, Default)]
pub struct WorkTree {
    /// Quadtree levels to the pixel.
    pub levels: u32,
    /// Image width in pixels.
    pub width: u32,
    /// Image height in pixels.
    pub height: u32,
    /// Per level `l < levels`, the tiles that intersect the image, in blocks over the
    /// level's grid ([`WorkTree::grid`], [`WorkTree::tile_index`]).
    pub tiles: Vec<Vec<TileWork>>,
    /// `width · height` pixels, in blocks ([`WorkTree::pixel_index`]).
    pub pixels: Vec<PixelWork>,
    /// The root solver's work per ray with spans, in walk order ([`PixelWork::ray`]).
    pub rays: Vec<RayWork>,
    /// The scene's primitives' kinds, in scene order (their records' sizes and which
    /// of them the on-chip primitive buffer holds).
    pub primitives: Vec<crate::field::Kind>,
}

/// Side of the blocks a [`WorkTree`] level is stored in (a power of two).
pub const WORK_BLOCK: u32 = 8;

/// Index of `(x, y)` in a `cols × rows` grid stored in bands of [`WORK_BLOCK`] rows, each
/// band in blocks of [`WORK_BLOCK`] columns, each block row-major: a bijection onto
/// `0 .. cols · rows` that keeps every block's records together.
#[inline]
fn block_index(x: u32, y: u32, cols: u32, rows: u32) -> usize {
    let (b, m) = (WORK_BLOCK, WORK_BLOCK - 1);
    let (y0, x0) = ((y & !m) as usize, (x & !m) as usize);
    let band = (rows - (y & !m)).min(b) as usize;
    let width = (cols - (x & !m)).min(b) as usize;
    y0 * cols as usize + x0 * band + (y & m) as usize * width + (x & m) as usize
}

impl WorkTree {
    /// Empty records for an image of `width × height` pixels under `levels` levels.
    pub fn new(levels: u32, width: u32, height: u32) -> Self {
        let mut t = Self {
            levels,
            width,
            height,
            tiles: Vec::new(),
            pixels: vec![PixelWork::default(); width as usize * height as usize],
            rays: Vec::new(),
            primitives: Vec::new(),
        };
        t.tiles = (0..levels)
            .map(|l| {
                let (cols, rows) = t.grid(l);
                vec![TileWork::default(); cols as usize * rows as usize]
            })
            .collect();
        t
    }

    /// Columns and rows of level `level`'s tiles that intersect the image.
    #[inline]
    pub fn grid(&self, level: u32) -> (u32, u32) {
        let shift = self.levels - level;
        let side = 1u64 << shift;
        (
            ((self.width as u64 + side - 1) >> shift) as u32,
            ((self.height as u64 + side - 1) >> shift) as u32,
        )
    }

    /// Index in `tiles[level]` of tile `(tx, ty)`, which must intersect the image: the
    /// level's grid in bands of [`WORK_BLOCK`] rows, each band in blocks of
    /// [`WORK_BLOCK`] columns, each block row-major (the last band and block of a row
    /// are narrower, so the indices are exactly `0 .. cols · rows`).
    #[inline]
    pub fn tile_index(&self, level: u32, tx: u32, ty: u32) -> usize {
        let (cols, rows) = self.grid(level);
        block_index(tx, ty, cols, rows)
    }

    /// The work of tile `(tx, ty)` at `level`.
    #[inline]
    pub fn tile(&self, level: u32, tx: u32, ty: u32) -> &TileWork {
        &self.tiles[level as usize][self.tile_index(level, tx, ty)]
    }

    /// Index in `pixels` of pixel `(x, y)`, in the blocks of [`WorkTree::tile_index`].
    #[inline]
    pub fn pixel_index(&self, x: u32, y: u32) -> usize {
        block_index(x, y, self.width, self.height)
    }

    /// The work of pixel `(x, y)`.
    #[inline]
    pub fn pixel(&self, x: u32, y: u32) -> &PixelWork {
        &self.pixels[self.pixel_index(x, y)]
    }

    /// The root solver's work for `pixel` (`None`: no root solve).
    #[inline]
    pub fn ray(&self, pixel: &PixelWork) -> Option<&RayWork> {
        pixel
            .ray
            .checked_sub(1)
            .and_then(|i| self.rays.get(i as usize))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn work_blocks_index_every_record_once() {
        for (cols, rows) in [
            (1, 1),
            (3, 100),
            (100, 3),
            (8, 8),
            (17, 9),
            (64, 64),
            (1000, 3),
        ] {
            let mut seen = vec![false; (cols * rows) as usize];
            for y in 0..rows {
                for x in 0..cols {
                    let i = block_index(x, y, cols, rows);
                    assert!(!seen[i], "{cols}×{rows}: ({x}, {y}) -> {i} twice");
                    seen[i] = true;
                    // A block's records are together: its first is within a block's reach.
                    let first =
                        block_index(x & !(WORK_BLOCK - 1), y & !(WORK_BLOCK - 1), cols, rows);
                    assert!(i - first < (WORK_BLOCK * WORK_BLOCK) as usize);
                }
            }
        }
    }
}
