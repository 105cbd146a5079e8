//! The vector recorder: a [`Probe`] of the one traversal that keeps each unit's inputs
//! and outputs as transactions, in walk order (depth first over the quadtree from the
//! root, children in the units' order), for the units wanted, for the tiles and pixels
//! of a region, the first `limit` of each unit.
//!
//! A depth-coherence tile searches depth when its first pixel is reached; the recorder
//! keeps that search until a pixel of the region inside the tile is reached (a tile
//! with none has no transaction), so a region's vectors are those of the tiles it
//! covers, with the tile's search before its pixels' searches.

use crate::arith::fixed::Fx;
use crate::pipeline::{EnvelopeTest, Options, UnitId};
use crate::traversal::{BoxShell, ChildAt, Probe, SearchKind, Searched};
use crate::units::Coefs;
use crate::units::perturbation_max::Tree;
use crate::units::root_solver::{RayR, Span};

/// One quadric through the coefficient transformer (eq. 9).
#[derive(Clone, Debug)]
pub struct CtTx {
    /// The parent tile: quadtree level and position at that level.
    pub level: u32,
    pub tx: u32,
    pub ty: u32,
    /// The child `(i, j)`, each ±1.
    pub i: i8,
    pub j: i8,
    pub input: Coefs<Fx>,
    pub output: Coefs<Fx>,
}

/// One shell's perturbation tree through the perturbation max unit (eq. 12).
#[derive(Clone, Debug)]
pub struct PmuTx {
    pub test: EnvelopeTest,
    pub nodes: Vec<Coefs<Fx>>,
    /// Parent of each node (`parents[0]` unused).
    pub parents: Vec<u8>,
    pub mask_in: u64,
    pub r: Fx,
    pub mask_out: u64,
}

/// One envelope test of a base quadric (eqs. 10–11).
#[derive(Clone, Debug)]
pub struct EtTx {
    pub test: EnvelopeTest,
    pub base: Coefs<Fx>,
    pub r: Fx,
    pub outside: bool,
    pub upper: Fx,
}

/// One shell's depth search in one pixel's column, or (depth coherence) over one
/// coherence tile's box.
#[derive(Clone, Debug)]
pub struct BduTx {
    /// The pixel; for a tile search, the tile's top-left pixel.
    pub px: u32,
    pub py: u32,
    /// The coherence tile's own search (an ordinary search over the tile's box).
    pub tile: bool,
    /// A pixel search inside its coherence tile's interval: `leaves` is that interval,
    /// the search starts at the deepest cell holding it, stepped there without tests.
    pub within: bool,
    pub test: EnvelopeTest,
    pub levels: u32,
    pub nodes: Vec<Coefs<Fx>>,
    pub parents: Vec<u8>,
    pub mask: u64,
    /// The leaf cells the search may return (the shell's depth range; with `within`, its
    /// part inside the tile's interval).
    pub leaves: (u64, u64),
    pub result: Option<(u64, u64)>,
}

/// One pixel's root solve.
#[derive(Clone, Debug)]
pub struct RsTx {
    pub px: u32,
    pub py: u32,
    pub origin: [Fx; 3],
    pub dir: [Fx; 3],
    /// `(primitive, ta, tb)` per span, in the order the solver got them.
    pub spans: Vec<(u32, Fx, Fx)>,
    pub hit: Option<Fx>,
}

/// Every unit's transactions, in walk order.
#[derive(Clone, Debug, Default)]
pub struct Transactions {
    pub ct: Vec<CtTx>,
    pub pmu: Vec<PmuTx>,
    pub et: Vec<EtTx>,
    pub bdu: Vec<BduTx>,
    pub rs: Vec<RsTx>,
}

/// What to record.
#[derive(Clone, Debug)]
pub struct Filter {
    /// Units to record.
    pub want: Vec<UnitId>,
    /// Pixel rectangle `[x0, y0, x1, y1]`, inclusive: tiles that overlap it, pixels in it.
    pub region: [u32; 4],
    /// Most transactions per unit.
    pub limit: u64,
    /// The envelope test and depth levels the transactions carry.
    pub test: EnvelopeTest,
    /// Binary-depth levels.
    pub levels: u32,
    /// Side in pixels of the depth-coherence tiles (`None`: off).
    pub coherence_side: Option<u32>,
}

impl Filter {
    /// The filter of `opts` for a quadtree of `levels` levels.
    pub fn new(
        want: Vec<UnitId>,
        region: [u32; 4],
        limit: u64,
        opts: &Options,
        levels: u32,
    ) -> Self {
        let coherence_side = crate::pipeline::coherence_level(levels, opts.depth_tile_levels)
            .map(|l| 1u32 << (levels - l));
        Self {
            want,
            region,
            limit,
            test: opts.envelope,
            levels: opts.depth_levels,
            coherence_side,
        }
    }

    fn wants(&self, u: UnitId) -> bool {
        self.want.contains(&u)
    }

    fn overlaps(&self, r: [u32; 4]) -> bool {
        let g = self.region;
        !(r[2] < g[0] || r[0] > g[2] || r[3] < g[1] || r[1] > g[3])
    }

    fn holds(&self, (x, y): (u32, u32)) -> bool {
        self.overlaps([x, y, x, y])
    }
}

/// The recorder (see the module doc). The root recorder applies the limit as parts join;
/// a part keeps everything of its region.
#[derive(Clone, Debug)]
pub struct Recorder {
    filter: std::sync::Arc<Filter>,
    /// What was recorded, in walk order.
    pub tx: Transactions,
    /// The pixel being walked, and whether it is in the region.
    pixel: Option<((u32, u32), bool)>,
    /// A coherence tile's searches not yet seen by a pixel of the region, and the tile's
    /// top-left pixel.
    pending: Vec<BduTx>,
    pending_origin: Option<(u32, u32)>,
}

impl Recorder {
    /// A root recorder.
    pub fn new(filter: Filter) -> Self {
        Self {
            filter: std::sync::Arc::new(filter),
            tx: Transactions::default(),
            pixel: None,
            pending: Vec::new(),
            pending_origin: None,
        }
    }

    fn bdu(
        &self,
        (px, py): (u32, u32),
        kind: SearchKind,
        shell: &BoxShell,
        s: &Searched<'_, Fx>,
    ) -> BduTx {
        BduTx {
            px,
            py,
            tile: kind == SearchKind::Tile,
            within: kind == SearchKind::Within,
            test: self.filter.test,
            levels: self.filter.levels,
            nodes: s.coefs.to_vec(),
            parents: shell.tree.parent.clone(),
            mask: s.mask,
            leaves: s.leaves,
            result: s.result,
        }
    }
}

/// Appends the first of `from` to `to` while `to` holds fewer than `limit`.
fn take_into<T>(to: &mut Vec<T>, from: Vec<T>, limit: u64) {
    let room = (limit as usize).saturating_sub(to.len());
    to.extend(from.into_iter().take(room));
}

impl Probe<Fx> for Recorder {
    const UNITS: bool = true;

    fn fork(&self) -> Self {
        Self {
            filter: self.filter.clone(),
            tx: Transactions::default(),
            pixel: None,
            pending: Vec::new(),
            pending_origin: None,
        }
    }

    fn join(&mut self, part: Self) {
        let l = self.filter.limit;
        take_into(&mut self.tx.ct, part.tx.ct, l);
        take_into(&mut self.tx.pmu, part.tx.pmu, l);
        take_into(&mut self.tx.et, part.tx.et, l);
        take_into(&mut self.tx.bdu, part.tx.bdu, l);
        take_into(&mut self.tx.rs, part.tx.rs, l);
    }

    fn coefficient_transformer(&mut self, at: &ChildAt, input: &Coefs<Fx>, output: &Coefs<Fx>) {
        if self.filter.wants(UnitId::CoefficientTransformer) && self.filter.overlaps(at.rect) {
            self.tx.ct.push(CtTx {
                level: at.level,
                tx: at.tx,
                ty: at.ty,
                i: at.i,
                j: at.j,
                input: *input,
                output: *output,
            });
        }
    }

    fn perturbation_max(
        &mut self,
        at: &ChildAt,
        test: EnvelopeTest,
        nodes: &[Coefs<Fx>],
        tree: &Tree,
        mask_in: u64,
        r: Fx,
        mask_out: u64,
    ) {
        if self.filter.wants(UnitId::PerturbationMax) && self.filter.overlaps(at.rect) {
            self.tx.pmu.push(PmuTx {
                test,
                nodes: nodes.to_vec(),
                parents: tree.parent.clone(),
                mask_in,
                r,
                mask_out,
            });
        }
    }

    fn envelope_tester(
        &mut self,
        at: &ChildAt,
        test: EnvelopeTest,
        base: &Coefs<Fx>,
        r: Fx,
        upper: Fx,
        outside: bool,
    ) {
        if self.filter.wants(UnitId::EnvelopeTester) && self.filter.overlaps(at.rect) {
            self.tx.et.push(EtTx {
                test,
                base: *base,
                r,
                outside,
                upper,
            });
        }
    }

    fn pixel_reached(&mut self, x: u32, y: u32) {
        let inside = self.filter.holds((x, y));
        self.pixel = Some(((x, y), inside));
        if inside
            && let (Some(o), Some(side)) = (self.pending_origin, self.filter.coherence_side)
            && (x / side * side, y / side * side) == o
        {
            self.tx.bdu.append(&mut self.pending);
            self.pending_origin = None;
        }
    }

    fn binary_depth(
        &mut self,
        at: (u32, u32),
        kind: SearchKind,
        shell: &BoxShell,
        search: &Searched<'_, Fx>,
    ) {
        if !self.filter.wants(UnitId::BinaryDepth) {
            return;
        }
        let t = self.bdu(at, kind, shell, search);
        match kind {
            SearchKind::Tile => {
                if self.pixel.is_some_and(|(_, inside)| inside) {
                    self.tx.bdu.push(t);
                } else {
                    if self.pending_origin != Some(at) {
                        self.pending.clear();
                        self.pending_origin = Some(at);
                    }
                    self.pending.push(t);
                }
            }
            SearchKind::Pixel | SearchKind::Within => {
                if self.filter.holds(at) {
                    self.tx.bdu.push(t);
                }
            }
        }
    }

    fn root_solver(
        &mut self,
        (px, py): (u32, u32),
        ray: &RayR<Fx>,
        spans: &[Span<Fx>],
        hit: Option<Fx>,
    ) {
        if self.filter.wants(UnitId::RootSolver) && self.filter.holds((px, py)) {
            self.tx.rs.push(RsTx {
                px,
                py,
                origin: [ray.origin.x, ray.origin.y, ray.origin.z],
                dir: [ray.dir.x, ray.dir.y, ray.dir.z],
                spans: spans.iter().map(|s| (s.prim, s.ta, s.tb)).collect(),
                hit,
            });
        }
    }
}
