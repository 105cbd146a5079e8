//! Probes of the walk (in the manner of gem5's probe points and Akita's hooks): what the
//! one traversal shows an observer as it runs — each unit's transaction with its operands
//! and results, each tile's and pixel's work, each pixel reached. A probe observes; it
//! never changes the walk. Every hook has an empty default, and [`NoProbe`] is the walk
//! the renders run: a probe is a type parameter, so an unobserved walk pays nothing.
//!
//! The frame's blocks run in parallel: the walk gives each block (and each stretch of
//! the top levels between two blocks) a probe of its own ([`Probe::fork`]) and joins them
//! back in walk order ([`Probe::join`]), so a probe sees the walk in its depth-first
//! order whatever the thread count.

use super::{BoxShell, Searched};
use crate::pipeline::{EnvelopeTest, PixelWork, RayWork, TileWork, WorkTree};
use crate::units::Coefs;
use crate::units::perturbation_max::Tree;
use crate::units::root_solver::{RayR, RootWork, Span};

/// Where a child tile's units run: the parent tile (quadtree `level`, position `tx`,
/// `ty`), the child `(i, j)` of eq. (9), and the child's pixel rectangle `[x0, y0, x1,
/// y1]` (inclusive).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ChildAt {
    /// The parent's quadtree level.
    pub level: u32,
    /// The parent's position at its level.
    pub tx: u32,
    /// The parent's row at its level (0 at the top).
    pub ty: u32,
    /// The child, each of `i`, `j` ±1.
    pub i: i8,
    /// See `i`.
    pub j: i8,
    /// The child's pixels.
    pub rect: [u32; 4],
}

/// Which depth search a binary-depth transaction is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SearchKind {
    /// A pixel's search of its column over the shell's depth range (the paper's scheme).
    Pixel,
    /// A depth-coherence tile's own search, over the tile's box (at its top-left pixel).
    Tile,
    /// A pixel's search inside its coherence tile's interval.
    Within,
}

/// An observer of the walk. `R` is the walk's arithmetic.
pub trait Probe<R>: Send + Sync + Sized {
    /// The probe takes the units' transactions (the `coefficient_transformer` …
    /// `root_solver` hooks): the walk then runs every unit operation by operation on `R`
    /// (none of the batched fast paths of a fixed-point walk, which run on raw words), so
    /// the values it shows are `R`'s. Results and counts are the same either way.
    const UNITS: bool = false;

    /// The walk keeps the frame (each pixel's depth, normal, colour and cost). A probe
    /// that only records (the vector recorder) says no: the walk then holds no image,
    /// shades nothing, and its memory does not grow with the frame; the frame it returns
    /// has no pixels.
    const FRAME: bool = true;

    /// A fresh probe for one part of the walk (a block of the frame, or a stretch of the
    /// top levels), of the same configuration.
    fn fork(&self) -> Self;

    /// Appends what `part` observed: parts join in walk order.
    fn join(&mut self, part: Self);

    /// One quadric through the coefficient transformer.
    fn coefficient_transformer(&mut self, _at: &ChildAt, _input: &Coefs<R>, _output: &Coefs<R>) {}

    /// One shell's node set through the perturbation max unit: the child's nodes (`nodes[k]`
    /// node `k` of `tree`), the live mask in, the bound `r` and the live mask out.
    #[allow(clippy::too_many_arguments)]
    fn perturbation_max(
        &mut self,
        _at: &ChildAt,
        _test: EnvelopeTest,
        _nodes: &[Coefs<R>],
        _tree: &Tree,
        _mask_in: u64,
        _r: R,
        _mask_out: u64,
    ) {
    }

    /// One envelope test of a base quadric with perturbation bound `r`.
    fn envelope_tester(
        &mut self,
        _at: &ChildAt,
        _test: EnvelopeTest,
        _base: &Coefs<R>,
        _r: R,
        _upper: R,
        _outside: bool,
    ) {
    }

    /// A pixel leaf `(x, y)` reached (before its searches).
    fn pixel_reached(&mut self, _x: u32, _y: u32) {}

    /// One shell's depth search at pixel `(px, py)` (a tile search: at the tile's top-left
    /// pixel).
    fn binary_depth(
        &mut self,
        _at: (u32, u32),
        _kind: SearchKind,
        _shell: &BoxShell,
        _search: &Searched<'_, R>,
    ) {
    }

    /// One pixel's root solve with the spans it got (only pixels with spans), and what
    /// the solve did (its pieces, refinements, tangent roots, budget).
    fn root_solver(
        &mut self,
        _at: (u32, u32),
        _ray: &RayR<R>,
        _spans: &[Span<R>],
        _hit: Option<R>,
        _work: &RootWork,
    ) {
    }

    /// What the coefficient transformer, perturbation max unit and envelope tester did for
    /// the tile at `(tx, ty)` of `level` (producing its children).
    fn tile_work(&mut self, _level: u32, _tx: u32, _ty: u32, _work: &TileWork) {}

    /// What the root solver did along pixel `(x, y)`'s ray (only pixels with spans; just
    /// before that pixel's [`Probe::pixel_work`]).
    fn ray_work(&mut self, _x: u32, _y: u32, _work: &RayWork) {}

    /// What the binary-depth unit and root solver did for pixel `(x, y)`.
    fn pixel_work(&mut self, _x: u32, _y: u32, _work: &PixelWork) {}
}

/// The walk unobserved.
#[derive(Clone, Copy, Debug, Default)]
pub struct NoProbe;

impl<R> Probe<R> for NoProbe {
    fn fork(&self) -> Self {
        NoProbe
    }
    fn join(&mut self, _part: Self) {}
}

/// Records the [`WorkTree`] the timing model replays: each tile's and pixel's work, at its
/// place (a part keeps its records until it joins).
#[derive(Debug, Default)]
pub struct WorkRecorder {
    /// The tree (the root probe's); parts hold none.
    tree: Option<WorkTree>,
    tiles: Vec<(u32, u32, u32, TileWork)>,
    /// Each pixel's work and its ray's, if it had one.
    pixels: Vec<(u32, u32, PixelWork, Option<RayWork>)>,
    /// The ray work of the pixel whose [`Probe::pixel_work`] comes next.
    ray: Option<RayWork>,
}

impl WorkRecorder {
    /// A recorder of the work of a `width × height` frame under `levels` quadtree levels.
    pub fn new(levels: u32, width: u32, height: u32) -> Self {
        Self {
            tree: Some(WorkTree::new(levels, width, height)),
            tiles: Vec::new(),
            pixels: Vec::new(),
            ray: None,
        }
    }

    /// The recorded tree.
    pub fn into_tree(mut self) -> WorkTree {
        let mut tree = self.tree.take().unwrap_or_default();
        Self::place(&mut tree, self);
        tree
    }

    /// Puts `part`'s records in place.
    fn place(tree: &mut WorkTree, part: WorkRecorder) {
        for (l, tx, ty, work) in part.tiles {
            let i = tree.tile_index(l, tx, ty);
            tree.tiles[l as usize][i] = work;
        }
        for (x, y, mut work, ray) in part.pixels {
            let i = tree.pixel_index(x, y);
            if let Some(r) = ray {
                tree.rays.push(r);
                work.ray = tree.rays.len() as u32;
            }
            tree.pixels[i] = work;
        }
    }
}

impl<R> Probe<R> for WorkRecorder {
    fn fork(&self) -> Self {
        Self::default()
    }

    fn join(&mut self, part: Self) {
        match self.tree.as_mut() {
            Some(tree) => Self::place(tree, part),
            None => {
                self.tiles.extend(part.tiles);
                self.pixels.extend(part.pixels);
            }
        }
    }

    fn tile_work(&mut self, level: u32, tx: u32, ty: u32, work: &TileWork) {
        self.tiles.push((level, tx, ty, *work));
    }

    fn ray_work(&mut self, _x: u32, _y: u32, work: &RayWork) {
        self.ray = Some(*work);
    }

    fn pixel_work(&mut self, x: u32, y: u32, work: &PixelWork) {
        self.pixels.push((x, y, *work, self.ray.take()));
    }
}
