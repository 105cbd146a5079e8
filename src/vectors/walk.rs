//! The traversal of [`crate::traversal`] walked once more, depth first in the units' child
//! order, calling the same unit functions in the hardware formats and keeping each unit's
//! inputs and outputs as transactions. Only tiles that overlap a pixel rectangle are
//! entered, and the walk stops once every wanted unit has its fill.
//!
//! It repeats the traversal's steps (pad and skip, extent culls, the mask-gated
//! transforms, block floating point) rather than calling it, because the traversal
//! keeps unit inputs only transiently; the depth searches (with or without depth
//! coherence) and the level of the coherence tiles are the traversal's own functions. `tests/rtl_vectors.rs`
//! checks that both agree pixel for pixel.

use crate::arith::fixed::Fx;
use crate::arith::{Real, V3};
use crate::pipeline::UnitId;
use crate::pipeline::{CHILDREN, Datapaths, child_position, coherence_level, tile_rect};
use crate::pipeline::{EnvelopeTest, Options};
use crate::scene::Scene;
use crate::traversal::{LiveShells, Searched, Setup, shell_depth, tile_depth};
use crate::units::binary_depth::{DepthStack, DepthWork};
use crate::units::field_bound::Bound;
use crate::units::root_solver::{RayR, RootSolver, RootWork, Scratch, Span};
use crate::units::{Coefs, coefficient_transformer as ct, envelope_tester as et, perturbation_max};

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

impl BduTx {
    /// The transaction of one search at pixel `(px, py)` (a tile's top-left pixel for a
    /// `tile` search; `within` a pixel's search inside its tile's interval).
    fn new(
        (px, py): (u32, u32),
        (tile, within): (bool, bool),
        opts: &Options,
        search: &Searched<'_, Fx>,
    ) -> Self {
        Self {
            px,
            py,
            tile,
            within,
            test: opts.envelope,
            levels: opts.depth_levels,
            nodes: search.coefs.to_vec(),
            parents: search.shell.tree.parent.clone(),
            mask: search.mask,
            leaves: search.leaves,
            result: search.result,
        }
    }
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

/// The live shells of a tile, as in the traversal: `(shell, mask, offset)` and the node
/// coefficients.
struct Tile {
    live: Vec<(u32, u64, u32)>,
    coefs: Vec<Coefs<Fx>>,
}

impl Tile {
    fn live_shells(&self) -> LiveShells<'_, Fx> {
        LiveShells {
            live: &self.live,
            coefs: &self.coefs,
        }
    }
}

/// What the walk records and where.
pub struct Walk<'a> {
    pub scene: &'a Scene,
    pub setup: &'a Setup,
    pub opts: &'a Options,
    pub dp: Datapaths<Fx>,
    /// Pixel rectangle `[x0, y0, x1, y1]`, inclusive.
    pub rect: [u32; 4],
    /// Units to record.
    pub want: Vec<UnitId>,
    /// Most transactions per unit.
    pub limit: u64,
}

/// Mutable state of one walk.
struct State {
    tx: Transactions,
    bounds: Vec<Bound>,
    depth: DepthStack<Fx>,
    root: Scratch<Fx>,
    spans: Vec<Span<Fx>>,
    /// Depth coherence, as the traversal's walker: per shell, the current coherence
    /// tile's interval (`None`: culled there), valid once `tile_searched`.
    tile_depth: Vec<Option<(u64, u64)>>,
    tile_searched: bool,
}

impl Walk<'_> {
    /// Walk the quadtree from the root and return the recorded transactions.
    pub fn run(&self) -> Transactions {
        let mut root = Tile {
            live: Vec::new(),
            coefs: Vec::new(),
        };
        for (k, s) in self.setup.shells.iter().enumerate() {
            if s.extent.is_some_and(|e| e.empty) {
                continue;
            }
            root.live
                .push((k as u32, s.tree.full_mask(), root.coefs.len() as u32));
            for c in &s.coefs {
                root.coefs.push(c.map(|x| self.dp.coef.lit(x)));
            }
        }
        let mut st = State {
            tx: Transactions::default(),
            bounds: self.scene.primitives.iter().map(Bound::new).collect(),
            depth: DepthStack::new(),
            root: Scratch::new(),
            spans: Vec::new(),
            tile_depth: vec![None; self.setup.shells.len()],
            tile_searched: false,
        };
        self.visit(0, 0, 0, &root, None, &mut st);
        st.tx
    }

    fn count(&self, st: &State, u: UnitId) -> usize {
        match u {
            UnitId::CoefficientTransformer => st.tx.ct.len(),
            UnitId::PerturbationMax => st.tx.pmu.len(),
            UnitId::EnvelopeTester => st.tx.et.len(),
            UnitId::BinaryDepth => st.tx.bdu.len(),
            UnitId::RootSolver => st.tx.rs.len(),
        }
    }

    /// Record a transaction of `u`? (Wanted and below the limit.)
    fn take(&self, st: &State, u: UnitId) -> bool {
        self.want.contains(&u) && (self.count(st, u) as u64) < self.limit
    }

    /// Every wanted unit is full: nothing more to record.
    fn done(&self, st: &State) -> bool {
        self.want
            .iter()
            .all(|&u| self.count(st, u) as u64 >= self.limit)
    }

    /// Does any wanted unit work below the quadtree?
    fn wants_pixels(&self) -> bool {
        self.want
            .iter()
            .any(|u| matches!(u, UnitId::BinaryDepth | UnitId::RootSolver))
    }

    /// `coherent` is the current depth-coherence tile and its top-left pixel, once the
    /// walk is below its level.
    fn visit(
        &self,
        level: u32,
        tx: u32,
        ty: u32,
        tile: &Tile,
        coherent: Option<(&Tile, u32, u32)>,
        st: &mut State,
    ) {
        let levels = self.setup.levels;
        if level == levels {
            if self.wants_pixels() {
                self.pixel(tx, ty, tile, coherent, st);
            }
            return;
        }
        let coherent = if Some(level) == coherence_level(levels, self.opts.depth_tile_levels) {
            st.tile_searched = false;
            let side = 1u32 << (levels - level);
            Some((tile, tx * side, ty * side))
        } else {
            coherent
        };
        let (iw, ih) = (self.scene.image.width, self.scene.image.height);
        let cside = 1u32 << (levels - level - 1);
        let mut child = Tile {
            live: Vec::new(),
            coefs: Vec::new(),
        };
        for &(i, j) in &CHILDREN {
            if self.done(st) {
                return;
            }
            let (cx, cy) = child_position(tx, ty, (i, j));
            if cx * cside >= iw || cy * cside >= ih {
                continue;
            }
            let rect = tile_rect(cx, cy, cside);
            let r = self.rect;
            if rect[2] < r[0] || rect[0] > r[2] || rect[3] < r[1] || rect[1] > r[3] {
                continue;
            }
            self.child(tile, &mut child, (i, j), rect, (level, tx, ty), st);
            if !child.live.is_empty() {
                self.visit(level + 1, cx, cy, &child, coherent, st);
            }
        }
    }

    /// The coefficient transformer, perturbation max unit and envelope tester on child
    /// `(i, j)` of `parent`, as `Traversal::child` runs them.
    fn child(
        &self,
        parent: &Tile,
        child: &mut Tile,
        (i, j): (i8, i8),
        rect: [u32; 4],
        (level, tx, ty): (u32, u32, u32),
        st: &mut State,
    ) {
        let test = self.opts.envelope;
        child.live.clear();
        child.coefs.clear();
        for &(s, mask, off) in &parent.live {
            let shell = &self.setup.shells[s as usize];
            if let Some(e) = &shell.extent
                && (rect[2] < e.x[0] || rect[0] > e.x[1] || rect[3] < e.y[0] || rect[1] > e.y[1])
            {
                continue;
            }
            let n = shell.tree.len();
            let base = child.coefs.len();
            for q in 0..n {
                let src = &parent.coefs[off as usize + q];
                child.coefs.push(if mask & (1 << q) != 0 {
                    let out = ct::quad_child(src, i, j);
                    if self.take(st, UnitId::CoefficientTransformer) {
                        st.tx.ct.push(CtTx {
                            level,
                            tx,
                            ty,
                            i,
                            j,
                            input: *src,
                            output: out,
                        });
                    }
                    out
                } else {
                    *src
                });
            }
            // Block floating point sits between the transformer and the bounds; it is
            // no unit's transaction (the transformer's vectors are eq. (9) alone).
            if self.opts.renormalize {
                ct::renormalize(&mut child.coefs[base..base + n], &shell.tree, mask);
            }
            let nodes = &child.coefs[base..base + n];
            let (r, m) = if n > 1 {
                let (r, m) = perturbation_max::bound(nodes, &shell.tree, mask, test, self.dp.pert);
                if self.take(st, UnitId::PerturbationMax) {
                    st.tx.pmu.push(PmuTx {
                        test,
                        nodes: nodes.to_vec(),
                        parents: shell.tree.parent.clone(),
                        mask_in: mask,
                        r,
                        mask_out: m,
                    });
                }
                (r, m)
            } else {
                (self.dp.pert, mask)
            };
            let upper = et::upper_bound(&nodes[0], test);
            let outside = et::outside(upper, r);
            if self.take(st, UnitId::EnvelopeTester) {
                st.tx.et.push(EtTx {
                    test,
                    base: nodes[0],
                    r,
                    outside,
                    upper,
                });
            }
            if outside {
                child.coefs.truncate(base);
            } else {
                child.live.push((s, m, base as u32));
            }
        }
    }

    /// Depth coherence: the coherence tile's search of each of its live shells, over its
    /// box, as `Traversal::tile_depth` runs it (when its first pixel is reached).
    fn tile_depth(&self, (tile, x0, y0): (&Tile, u32, u32), st: &mut State) {
        let mut dw = DepthWork::default();
        let record = self.want.contains(&UnitId::BinaryDepth);
        let bdu = &mut st.tx.bdu;
        tile_depth(
            tile.live_shells(),
            self.setup,
            self.opts,
            self.dp.pert,
            (&mut st.depth, &mut dw),
            &mut st.tile_depth,
            |search| {
                if record && (bdu.len() as u64) < self.limit {
                    bdu.push(BduTx::new((x0, y0), (true, false), self.opts, search));
                }
            },
        );
        st.tile_searched = true;
    }

    /// A pixel's depth searches and root solve, as `Traversal::pixel` runs them.
    fn pixel(
        &self,
        px: u32,
        py: u32,
        tile: &Tile,
        coherent: Option<(&Tile, u32, u32)>,
        st: &mut State,
    ) {
        if let Some(c) = coherent
            && !st.tile_searched
        {
            self.tile_depth(c, st);
        }
        let ray = self.setup.ray(px, py);
        let depth_levels = self.opts.depth_levels;
        let fp = self.dp.field;
        let want_rs = self.want.contains(&UnitId::RootSolver);
        st.spans.clear();
        let mut dw = DepthWork::default();
        for (s, shell, mask, coefs) in tile.live_shells().iter(self.setup) {
            let within = coherent.is_some();
            let tile_interval = if within {
                // A shell its coherence tile culled is dropped: no search, no transaction.
                let Some(t) = st.tile_depth[s as usize] else {
                    continue;
                };
                Some(t)
            } else {
                None
            };
            let (leaves, result) = shell_depth(
                coefs,
                shell,
                mask,
                self.opts,
                tile_interval,
                self.dp.pert,
                &mut st.depth,
                &mut dw,
            );
            if self.take(st, UnitId::BinaryDepth) {
                let search = Searched {
                    shell,
                    coefs,
                    mask,
                    leaves,
                    result,
                };
                st.tx
                    .bdu
                    .push(BduTx::new((px, py), (false, within), self.opts, &search));
            }
            if !want_rs {
                continue;
            }
            let Some((ta, tb)) = result.and_then(|f| self.setup.depth_span(&ray, f, depth_levels))
            else {
                continue;
            };
            for &p in &shell.primitives {
                st.spans.push(Span {
                    prim: p,
                    ta: fp.lit(ta),
                    tb: fp.lit(tb),
                });
            }
        }
        if st.spans.is_empty() || !self.take(st, UnitId::RootSolver) {
            return;
        }
        let rr = RayR {
            origin: V3::lit(fp, ray.origin),
            dir: V3::lit(fp, ray.dir),
        };
        let solver = RootSolver {
            prims: &self.scene.primitives,
            bounds: &st.bounds,
            threshold: self.scene.threshold,
            opts: &self.opts.root,
        };
        let mut rw = RootWork::default();
        let hit = solver.solve(&rr, &st.spans, &mut st.root, &mut rw);
        st.tx.rs.push(RsTx {
            px,
            py,
            origin: [rr.origin.x, rr.origin.y, rr.origin.z],
            dir: [rr.dir.x, rr.dir.y, rr.dir.z],
            spans: st.spans.iter().map(|s| (s.prim, s.ta, s.tb)).collect(),
            hit,
        });
    }
}
