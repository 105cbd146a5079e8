//! The functional order of the pipeline: the quadtree over the screen, whose leaves (the
//! pixels) are roots of binary trees in depth, feeding the units. Generic over the
//! arithmetic, so the golden and hardware models are this code instantiated twice.
//!
//! The frame is cut into blocks (the tiles of one quadtree level); each block is walked
//! depth first from the root on its own, so blocks run in parallel and every pixel's
//! result depends only on its own path: the same bits whatever the thread count.

pub mod setup;

pub use setup::{BoxShell, Setup};

use crate::arith::batch::Batch;
use crate::arith::stats;
use crate::arith::{Real, V3};
use crate::frame::{Frame, Pixel, PixelCost, RenderStats};
use crate::pipeline::{
    CHILDREN, Datapaths, EnvelopeTest, Options, PixelWork, TileWork, WorkTree, child_position,
    coherence_level, quadtree::BLOCK_LEVEL, tile_rect,
};
use crate::scene::Scene;
use crate::units::binary_depth::{self, DepthStack, DepthWork};
use crate::units::root_solver::{RayR, RootSolver, RootWork, Scratch, Span};
use crate::units::{Coefs, coefficient_transformer as ct, envelope_tester as et, perturbation_max};
use glam::DVec3;
use rayon::prelude::*;

/// Counters a walk accumulates; summed over blocks (order-free, so deterministic).
#[derive(Clone, Copy, Debug, Default)]
pub struct Counters {
    pub tiles_visited: u64,
    pub tiles_culled: u64,
    pub envelope_tests: u64,
    pub pmu_runs: u64,
    pub depth: DepthWork,
    pub root: RootWork,
    pub pixels_hit: u64,
    pub pixels_reached: u64,
    pub spans: u64,
    /// Shells culled for a tile by their screen extent alone.
    pub extent_culls: u64,
    /// Block-floating-point shifts (quadtree steps and depth steps).
    pub renormalizations: u64,
}

impl Counters {
    fn add(&mut self, o: &Counters) {
        self.tiles_visited += o.tiles_visited;
        self.tiles_culled += o.tiles_culled;
        self.envelope_tests += o.envelope_tests;
        self.pmu_runs += o.pmu_runs;
        self.depth.steps += o.depth.steps;
        self.depth.tests += o.depth.tests;
        self.depth.pmu_runs += o.depth.pmu_runs;
        self.root.add(&o.root);
        self.pixels_hit += o.pixels_hit;
        self.pixels_reached += o.pixels_reached;
        self.spans += o.spans;
        self.extent_culls += o.extent_culls;
        self.renormalizations += o.renormalizations;
        self.depth.renormalizations += o.depth.renormalizations;
        self.depth.range_culls += o.depth.range_culls;
    }

    /// The counters as render statistics.
    pub fn to_stats(&self, model: &str, wall_ms: f64) -> RenderStats {
        let mut extra = std::collections::BTreeMap::new();
        extra.insert("tiles_culled".into(), self.tiles_culled);
        extra.insert("pmu_runs".into(), self.pmu_runs + self.depth.pmu_runs);
        extra.insert("depth_tests".into(), self.depth.tests);
        extra.insert("pieces".into(), self.root.pieces);
        extra.insert("refinements".into(), self.root.refinements);
        extra.insert("bisections".into(), self.root.bisections);
        extra.insert("bound_skips".into(), self.root.bound_skips);
        extra.insert("pixels_reached".into(), self.pixels_reached);
        extra.insert("spans".into(), self.spans);
        extra.insert("extent_culls".into(), self.extent_culls);
        extra.insert(
            "renormalizations".into(),
            self.renormalizations + self.depth.renormalizations,
        );
        extra.insert("depth_range_culls".into(), self.depth.range_culls);
        for (k, v) in self.root.stability_counters() {
            extra.insert(k.into(), v);
        }
        RenderStats {
            model: model.into(),
            tiles_visited: self.tiles_visited,
            envelope_tests: self.envelope_tests + self.depth.tests,
            depth_steps: self.depth.steps,
            field_evals: self.root.field_evals,
            pixels_hit: self.pixels_hit,
            wall_ms,
            extra,
            datapaths: None,
            units: None,
        }
    }
}

/// The live shells of one tile: for each, its index, live-perturbation mask and the
/// offset of its node coefficients.
#[derive(Clone, Debug)]
struct Tile<R> {
    live: Vec<(u32, u64, u32)>,
    coefs: Vec<Coefs<R>>,
}

impl<R> Tile<R> {
    fn live_shells(&self) -> LiveShells<'_, R> {
        LiveShells {
            live: &self.live,
            coefs: &self.coefs,
        }
    }
}

/// The shells live at a tile, as the traversal keeps them: `(shell, live-perturbation
/// mask, offset of its node coefficients in coefs)`. Shared with the test-vector walk, so
/// both go over a tile's shells alike.
#[derive(Clone, Copy, Debug)]
pub struct LiveShells<'a, R> {
    pub live: &'a [(u32, u64, u32)],
    pub coefs: &'a [Coefs<R>],
}

impl<'a, R> LiveShells<'a, R> {
    /// Each live shell: its index, its box shell, its mask and its node coefficients.
    pub fn iter(
        self,
        setup: &'a Setup,
    ) -> impl Iterator<Item = (u32, &'a BoxShell, u64, &'a [Coefs<R>])> + 'a {
        self.live.iter().map(move |&(s, mask, off)| {
            let shell = &setup.shells[s as usize];
            let off = off as usize;
            (s, shell, mask, &self.coefs[off..off + shell.tree.len()])
        })
    }
}

/// The pipeline over one scene in one arithmetic.
pub struct Traversal<'s, R> {
    pub scene: &'s Scene,
    pub setup: &'s Setup,
    pub opts: &'s Options,
    pub dp: Datapaths<R>,
    root: Tile<R>,
    bounds: Vec<crate::units::field_bound::Bound>,
    /// Every shell is one quadric and nothing renormalises: a child tile's units may run
    /// on one batch ([`Traversal::child_batched`]).
    batch_children: bool,
}

/// One block's output.
struct Block {
    x0: u32,
    y0: u32,
    /// The block's part inside the image (its padding holds no pixels, so memory follows
    /// the image, not the padded quadtree).
    w: u32,
    h: u32,
    pixels: Vec<Pixel>,
    counters: Counters,
    /// Work records of the block's tiles, `(level, tx, ty, work)`, when recording.
    tiles: Option<Vec<(u32, u32, u32, TileWork)>>,
    /// Work records of the block's pixels, row-major within the block, when recording.
    pixel_work: Option<Vec<PixelWork>>,
}

impl<'s, R: Real + Send + Sync> Traversal<'s, R> {
    /// Prepare the root tile: every shell live, with its coefficients in the coefficient
    /// datapath's format.
    pub fn new(scene: &'s Scene, setup: &'s Setup, opts: &'s Options, dp: Datapaths<R>) -> Self {
        let mut root = Tile {
            live: Vec::new(),
            coefs: Vec::new(),
        };
        for (k, s) in setup.shells.iter().enumerate() {
            if s.extent.is_some_and(|e| e.empty) {
                continue;
            }
            root.live
                .push((k as u32, s.tree.full_mask(), root.coefs.len() as u32));
            for c in &s.coefs {
                root.coefs.push(c.map(|x| dp.coef.lit(x)));
            }
        }
        Self {
            scene,
            setup,
            opts,
            dp,
            root,
            bounds: scene
                .primitives
                .iter()
                .map(crate::units::field_bound::Bound::new)
                .collect(),
            batch_children: !opts.renormalize && setup.shells.iter().all(|s| s.tree.len() == 1),
        }
    }

    /// Render the frame.
    pub fn render(&self) -> (Frame, Counters) {
        let (f, c, _) = self.render_recorded(false);
        (f, c)
    }

    /// Render the frame, and when `record`, the work tree the timing model replays. The
    /// levels above the block level are walked once; the blocks below run in parallel and
    /// are assembled in a fixed order.
    pub fn render_recorded(&self, record: bool) -> (Frame, Counters, Option<WorkTree>) {
        let levels = self.setup.levels;
        let block_level = levels.min(BLOCK_LEVEL);
        let (w, h) = (self.scene.image.width, self.scene.image.height);
        let mut total = Counters::default();
        let mut tree = record.then(|| WorkTree::new(levels, w, h));
        let mut frame = Frame::new(w, h, self.scene.image.background);
        // Top levels, once: the live tiles at the block level.
        let mut frontier = vec![(0u32, 0u32, self.root.clone())];
        for l in 0..block_level {
            let cside = 1u32 << (levels - l - 1);
            let mut next = Vec::new();
            for (tx, ty, tile) in &frontier {
                let mut work = TileWork::default();
                for (k, &(i, j)) in CHILDREN.iter().enumerate() {
                    let (cx, cy) = child_position(*tx, *ty, (i, j));
                    if cx * cside >= w || cy * cside >= h {
                        continue;
                    }
                    let mut child = Tile {
                        live: Vec::new(),
                        coefs: Vec::new(),
                    };
                    let rect = tile_rect(cx, cy, cside);
                    self.child(tile, &mut child, (i, j), rect, &mut total, &mut work, k);
                    if child.live.is_empty() {
                        mark_culled(&mut frame, cx * cside, cy * cside, cside, l + 1);
                    } else {
                        next.push((cx, cy, child));
                    }
                }
                if let Some(t) = tree.as_mut() {
                    let i = t.tile_index(l, *tx, *ty);
                    t.tiles[l as usize][i] = work;
                }
            }
            frontier = next;
        }
        // Each block's datapath counters travel with its result to this thread, so the
        // render counts its own work only, whichever worker ran the block. Blocks run a
        // batch at a time and each batch is copied into the frame in block order before
        // the next starts, so at most one batch of block buffers lives beside the frame
        // (memory follows the image once, not twice) and the result is the same whatever
        // the thread count.
        let batch = 16 * rayon::current_num_threads().max(1);
        for blocks in frontier.chunks(batch) {
            let results: Vec<(Block, stats::Tally)> = blocks
                .par_iter()
                .map(|(bx, by, tile)| {
                    let outer = stats::take_tally();
                    let b = self.block(block_level, *bx, *by, tile, record);
                    let mine = stats::take_tally();
                    stats::absorb(&outer);
                    (b, mine)
                })
                .collect();
            for (b, tally) in results {
                stats::absorb(&tally);
                total.add(&b.counters);
                for dy in 0..b.h {
                    let row = (dy * b.w) as usize;
                    let at = (b.y0 + dy) as usize * w as usize + b.x0 as usize;
                    frame.pixels[at..at + b.w as usize]
                        .copy_from_slice(&b.pixels[row..row + b.w as usize]);
                }
                if let Some(t) = tree.as_mut() {
                    for (l, tx, ty, work) in b.tiles.unwrap_or_default() {
                        let i = t.tile_index(l, tx, ty);
                        t.tiles[l as usize][i] = work;
                    }
                    if let Some(pw) = b.pixel_work {
                        for (dy, row) in pw.chunks(b.w as usize).enumerate() {
                            for (dx, &p) in row.iter().enumerate() {
                                let i = t.pixel_index(b.x0 + dx as u32, b.y0 + dy as u32);
                                t.pixels[i] = p;
                            }
                        }
                    }
                }
            }
        }
        (frame, total, tree)
    }

    /// Everything below block `(bx, by)` at `level`, whose live shells are `tile`.
    fn block(&self, level: u32, bx: u32, by: u32, tile: &Tile<R>, record: bool) -> Block {
        let levels = self.setup.levels;
        let side = 1u32 << (levels - level);
        let (x0, y0) = (bx * side, by * side);
        let w = side.min(self.scene.image.width - x0);
        let h = side.min(self.scene.image.height - y0);
        let mut out = Block {
            x0,
            y0,
            w,
            h,
            pixels: vec![Pixel::miss(self.scene.image.background); (w * h) as usize],
            counters: Counters::default(),
            tiles: record.then(Vec::new),
            pixel_work: record.then(|| vec![PixelWork::default(); (w * h) as usize]),
        };
        let mut tiles: Vec<Tile<R>> = (0..=levels)
            .map(|_| Tile {
                live: Vec::new(),
                coefs: Vec::new(),
            })
            .collect();
        tiles[level as usize] = tile.clone();
        let mut scratch = Walker {
            depth: DepthStack::new(),
            spans: Vec::new(),
            weights: Vec::new(),
            root: Scratch::new(),
            tile_depth: vec![None; self.setup.shells.len()],
            tile_searched: false,
        };
        self.visit(level, bx, by, &mut tiles, &mut out, &mut scratch);
        out
    }

    /// The coefficient transformer, perturbation max unit and envelope tester on one
    /// child `(i, j)` (number `k`) of `parent`.
    #[allow(clippy::too_many_arguments)]
    fn child(
        &self,
        parent: &Tile<R>,
        child: &mut Tile<R>,
        (i, j): (i8, i8),
        rect: [u32; 4],
        c: &mut Counters,
        work: &mut TileWork,
        k: usize,
    ) {
        c.tiles_visited += 1;
        work.computed |= 1 << k;
        work.live = parent.live.len() as u32;
        child.live.clear();
        child.coefs.clear();
        let batched =
            self.batch_children && self.child_batched(parent, child, (i, j), rect, c, work);
        if !batched {
            // A batch that fell back may have kept some survivors: the units start over.
            child.live.clear();
            child.coefs.clear();
            self.child_units(parent, child, (i, j), rect, c, work);
        }
        if child.live.is_empty() {
            c.tiles_culled += 1;
        } else {
            work.survivors |= 1 << k;
        }
    }

    /// [`Traversal::child`]'s units one operation at a time: the coefficient transformer,
    /// perturbation max unit and envelope tester on every live shell of `parent`, into an
    /// empty `child`.
    fn child_units(
        &self,
        parent: &Tile<R>,
        child: &mut Tile<R>,
        (i, j): (i8, i8),
        rect: [u32; 4],
        c: &mut Counters,
        work: &mut TileWork,
    ) {
        let test = self.opts.envelope;
        for &(s, mask, off) in &parent.live {
            let shell = &self.setup.shells[s as usize];
            if extent_culls(shell, rect) {
                c.extent_culls += 1;
                work.et_ops += 1;
                continue;
            }
            let n = shell.tree.len();
            let base = child.coefs.len();
            for q in 0..n {
                let src = &parent.coefs[off as usize + q];
                child.coefs.push(if mask & (1 << q) != 0 {
                    work.ct_ops += 1;
                    ct::quad_child(src, i, j)
                } else {
                    *src
                });
            }
            if self.opts.renormalize
                && ct::renormalize(&mut child.coefs[base..base + n], &shell.tree, mask)
            {
                c.renormalizations += 1;
            }
            let nodes = &child.coefs[base..base + n];
            let (r, m) = if n > 1 {
                c.pmu_runs += 1;
                work.pmu_ops += 1;
                perturbation_max::bound(nodes, &shell.tree, mask, test, self.dp.pert)
            } else {
                (self.dp.pert, mask)
            };
            c.envelope_tests += 1;
            work.et_ops += 1;
            if et::outside(et::upper_bound(&nodes[0], test), r) {
                child.coefs.truncate(base);
            } else {
                child.live.push((s, m, base as u32));
            }
        }
    }

    /// [`Traversal::child`] for shells of one quadric each (no perturbation max unit) on
    /// one [`Batch`] of the coefficient datapath: the coefficient transformer and the
    /// envelope tester on raw words, their counts recorded once per child. `false`, with
    /// nothing counted, when `R` is not fixed point or the batch left its fast path: the
    /// caller then runs the units one by one.
    fn child_batched(
        &self,
        parent: &Tile<R>,
        child: &mut Tile<R>,
        (i, j): (i8, i8),
        rect: [u32; 4],
        c: &mut Counters,
        work: &mut TileWork,
    ) -> bool {
        let Some(b) = parent.coefs.first().and_then(|q| Batch::of(q[0])) else {
            return false;
        };
        let back = |w| b.value::<R>(w);
        let test = self.opts.envelope;
        let (mut culls, mut transforms, mut tests) = (0u64, 0u64, 0u64);
        for &(s, mask, off) in &parent.live {
            let shell = &self.setup.shells[s as usize];
            if extent_culls(shell, rect) {
                culls += 1;
                continue;
            }
            let src = parent.coefs[off as usize].map(|x| b.word(x));
            let node = if mask & 1 != 0 {
                transforms += 1;
                ct::quad_child(&src, i, j)
            } else {
                src
            };
            tests += 1;
            let upper = et::upper_bound(&node, test);
            let pert = self.dp.pert;
            if !et::outside_by(upper, |minus| back(minus).is_some_and(|m| pert < m)) {
                let mut q = [pert; 10];
                for (d, w) in q.iter_mut().zip(node) {
                    let Some(x) = back(w) else {
                        return false;
                    };
                    *d = x;
                }
                child.live.push((s, mask, child.coefs.len() as u32));
                child.coefs.push(q);
            }
        }
        if !b.commit() {
            return false;
        }
        c.extent_culls += culls;
        c.envelope_tests += tests;
        work.ct_ops += transforms as u32;
        work.et_ops += (culls + tests) as u32;
        true
    }

    /// Depth-first over the quadtree below tile `(tx, ty)` at `level`, whose live shells
    /// are in `tiles[level]`.
    fn visit(
        &self,
        level: u32,
        tx: u32,
        ty: u32,
        tiles: &mut [Tile<R>],
        out: &mut Block,
        w: &mut Walker<R>,
    ) {
        let levels = self.setup.levels;
        if level == levels {
            self.pixel(tx, ty, tiles, out, w);
            return;
        }
        if Some(level) == self.coherence_level() {
            w.tile_searched = false;
        }
        let (iw, ih) = (self.scene.image.width, self.scene.image.height);
        let cside = 1u32 << (levels - level - 1);
        let mut work = TileWork::default();
        for (k, &(i, j)) in CHILDREN.iter().enumerate() {
            let (cx, cy) = child_position(tx, ty, (i, j));
            // Pad and skip: tiles wholly outside the image are never looked at.
            if cx * cside >= iw || cy * cside >= ih {
                continue;
            }
            let (head, tail) = tiles.split_at_mut(level as usize + 1);
            let rect = tile_rect(cx, cy, cside);
            self.child(
                &head[level as usize],
                &mut tail[0],
                (i, j),
                rect,
                &mut out.counters,
                &mut work,
                k,
            );
            if tail[0].live.is_empty() {
                out.mark_culled(cx * cside, cy * cside, cside, level + 1);
                continue;
            }
            self.visit(level + 1, cx, cy, tiles, out, w);
        }
        if let Some(t) = out.tiles.as_mut() {
            t.push((level, tx, ty, work));
        }
    }

    /// The quadtree level of the depth-coherence tiles, when on: `depth_tile_levels` above
    /// the pixel, but not above the block level (blocks are walked independently).
    fn coherence_level(&self) -> Option<u32> {
        coherence_level(self.setup.levels, self.opts.depth_tile_levels)
    }

    /// Depth coherence: the depth search of every shell live at the coherence tile, over
    /// the tile's box (which holds each of its pixels' boxes, so a cell culled here is
    /// outside the shell for all of them).
    fn tile_depth(&self, tile: &Tile<R>, c: &mut Counters, w: &mut Walker<R>) {
        tile_depth(
            tile.live_shells(),
            self.setup,
            self.opts,
            self.dp.pert,
            (&mut w.depth, &mut c.depth),
            &mut w.tile_depth,
            |_| {},
        );
        w.tile_searched = true;
    }

    /// A pixel's binary-depth searches and root solve; its live shells are in
    /// `tiles[levels]`.
    fn pixel(&self, i: u32, j: u32, tiles: &[Tile<R>], out: &mut Block, w: &mut Walker<R>) {
        let c = &mut out.counters;
        c.pixels_reached += 1;
        let ray = self.setup.ray(i, j);
        let depth_levels = self.opts.depth_levels;
        let fp = self.dp.field;
        w.spans.clear();
        let before = c.depth;
        let coherence = self.coherence_level();
        if let Some(l) = coherence
            && !w.tile_searched
        {
            self.tile_depth(&tiles[l as usize], c, w);
        }
        let tile = &tiles[self.setup.levels as usize];
        for (s, shell, mask, coefs) in tile.live_shells().iter(self.setup) {
            let within = if coherence.is_some() {
                // A shell its coherence tile culled is dropped for the tile's pixels.
                let Some(t) = w.tile_depth[s as usize] else {
                    continue;
                };
                Some(t)
            } else {
                None
            };
            let (_, found) = shell_depth(
                coefs,
                shell,
                mask,
                self.opts,
                within,
                self.dp.pert,
                &mut w.depth,
                &mut c.depth,
            );
            let Some((ta, tb)) = found.and_then(|f| self.setup.depth_span(&ray, f, depth_levels))
            else {
                continue;
            };
            for &p in &shell.primitives {
                w.spans.push(Span {
                    prim: p,
                    ta: fp.lit(ta),
                    tb: fp.lit(tb),
                });
            }
        }
        c.spans += w.spans.len() as u64;
        let rr = RayR {
            origin: V3::lit(fp, ray.origin),
            dir: V3::lit(fp, ray.dir),
        };
        let solver = RootSolver {
            prims: &self.scene.primitives,
            bounds: &self.bounds,
            threshold: self.scene.threshold,
            opts: &self.opts.root,
        };
        let evals_before = c.root.field_evals;
        let hit = solver.solve(&rr, &w.spans, &mut w.root, &mut c.root);
        let dx = i - out.x0;
        let dy = j - out.y0;
        let px = &mut out.pixels[(dy * out.w + dx) as usize];
        px.cost = PixelCost {
            tiles: self.setup.levels + 1,
            tests: (c.depth.tests - before.tests) as u32,
            field_evals: (c.root.field_evals - evals_before) as u32,
        };
        if let Some(pw) = out.pixel_work.as_mut() {
            pw[(dy * out.w + dx) as usize] = PixelWork {
                reached: true,
                bdu_ops: (c.depth.steps - before.steps) as u32,
                rs_ops: (c.root.field_evals - evals_before) as u32,
            };
        }
        let Some(t) = hit else {
            return;
        };
        c.pixels_hit += 1;
        let t = t.to_f64();
        let p = ray.at(t);
        let mut grad = DVec3::ZERO;
        let weights = &mut w.weights;
        weights.clear();
        for s in &w.spans {
            if s.ta.to_f64() <= t && t <= s.tb.to_f64() {
                let (f, g) = self.scene.primitives[s.prim as usize].field_grad(p);
                grad += g;
                weights.push((s.prim as usize, f));
            }
        }
        let normal = (-grad).normalize_or_zero();
        px.t = t;
        px.normal = normal;
        px.rgb = crate::frame::shade(self.scene, normal, weights);
    }
}

/// Whether the tile with pixel rectangle `rect` lies outside the shell's screen extent
/// (the envelope tester's cheap cull, before any coefficient is formed).
fn extent_culls(shell: &BoxShell, rect: [u32; 4]) -> bool {
    shell.extent.as_ref().is_some_and(|e| {
        rect[2] < e.x[0] || rect[0] > e.x[1] || rect[3] < e.y[0] || rect[1] > e.y[1]
    })
}

/// A shell's depth range as leaf cells at `depth_levels` halvings (its extent, or every
/// cell); shared with the test-vector walk.
pub fn depth_leaves(shell: &BoxShell, depth_levels: u32) -> (u64, u64) {
    let cells = (1u64 << depth_levels) as f64;
    match &shell.extent {
        Some(e) => {
            let leaf = |z: f64| ((z + 1.0) * 0.5 * cells).floor().clamp(0.0, cells - 1.0) as u64;
            (leaf(e.z[0]), leaf(e.z[1]))
        }
        None => (0, (1u64 << depth_levels) - 1),
    }
}

/// One shell's depth search as [`shell_depth`] ran it, for a caller that records it.
#[derive(Clone, Copy, Debug)]
pub struct Searched<'a, R> {
    pub shell: &'a BoxShell,
    pub coefs: &'a [Coefs<R>],
    pub mask: u64,
    /// The leaf cells searched.
    pub leaves: (u64, u64),
    pub result: Option<(u64, u64)>,
}

/// Depth coherence: a coherence tile's search of each shell live there, over the tile's
/// box, into `intervals[shell]` (`None`: culled for the whole tile); `record` sees each
/// search. Shared with the test-vector walk, which records them.
#[allow(clippy::too_many_arguments)]
pub fn tile_depth<R: Real>(
    tile: LiveShells<'_, R>,
    setup: &Setup,
    opts: &Options,
    pert: R,
    (scratch, work): (&mut DepthStack<R>, &mut DepthWork),
    intervals: &mut [Option<(u64, u64)>],
    mut record: impl FnMut(&Searched<'_, R>),
) {
    for (s, shell, mask, coefs) in tile.iter(setup) {
        let (leaves, result) = shell_depth(coefs, shell, mask, opts, None, pert, scratch, work);
        intervals[s as usize] = result;
        record(&Searched {
            shell,
            coefs,
            mask,
            leaves,
            result,
        });
    }
}

/// One shell's binary-depth search over a column (a pixel's, or a coherence tile's box):
/// over the shell's depth range, or with `within = Some(tile interval)` (depth coherence)
/// only inside the pixel's coherence tile's interval, from the deepest cell holding it.
/// Returns the leaf cells searched and the interval found. Shared with the test-vector
/// walk, so the vectors search as the traversal does.
#[allow(clippy::too_many_arguments)]
pub fn shell_depth<R: Real>(
    coefs: &[Coefs<R>],
    shell: &BoxShell,
    mask: u64,
    opts: &Options,
    within: Option<(u64, u64)>,
    pert: R,
    scratch: &mut DepthStack<R>,
    work: &mut DepthWork,
) -> ((u64, u64), Option<(u64, u64)>) {
    let levels = opts.depth_levels;
    let leaves = depth_leaves(shell, levels);
    let mut query = binary_depth::Query {
        tree: &shell.tree,
        mask,
        levels,
        leaves,
        test: opts.envelope,
        renormalize: opts.renormalize,
        pert,
    };
    match within {
        None => (leaves, query.interval(coefs, scratch, work)),
        Some((f, l)) => {
            query.leaves = (leaves.0.max(f), leaves.1.min(l));
            (query.leaves, query.interval_within(coefs, scratch, work))
        }
    }
}

/// Per-worker buffers.
struct Walker<R> {
    depth: DepthStack<R>,
    spans: Vec<Span<R>>,
    /// A hit's shading weights `(primitive, field)`, reused pixel to pixel.
    weights: Vec<(usize, f64)>,
    root: Scratch<R>,
    /// Depth coherence: per shell, the current coherence tile's depth interval (`None`:
    /// culled for the whole tile); valid for the shells live at that tile once
    /// `tile_searched`.
    tile_depth: Vec<Option<(u64, u64)>>,
    /// Whether the current coherence tile has searched depth yet (it does so for its
    /// first reached pixel, which carries that work in its record).
    tile_searched: bool,
}

/// Which envelope test; re-exported for callers that build options.
pub type Test = EnvelopeTest;

impl Block {
    /// Record the level at which a region was culled, for the cost map.
    fn mark_culled(&mut self, x0: u32, y0: u32, side: u32, level: u32) {
        for y in y0..(y0 + side).min(self.y0 + self.h) {
            for x in x0..(x0 + side).min(self.x0 + self.w) {
                let (dx, dy) = (x - self.x0, y - self.y0);
                self.pixels[(dy * self.w + dx) as usize].cost.tiles = level;
            }
        }
    }
}

/// Record the level at which a region of the frame was culled, for the cost map.
fn mark_culled(frame: &mut Frame, x0: u32, y0: u32, side: u32, level: u32) {
    for y in y0..(y0 + side).min(frame.height) {
        for x in x0..(x0 + side).min(frame.width) {
            frame.at_mut(x, y).cost.tiles = level;
        }
    }
}
