//! The functional order of the pipeline: the quadtree over the screen, whose leaves (the
//! pixels) are roots of binary trees in depth, feeding the units. Generic over the
//! arithmetic, so the golden and hardware models are this code instantiated twice.
//!
//! The frame is cut into blocks (the tiles of one quadtree level); each block is walked
//! depth first from the root on its own, so blocks run in parallel and every pixel's
//! result depends only on its own path: the same bits whatever the thread count.

pub mod probe;
pub mod setup;

pub use probe::{ChildAt, NoProbe, Probe, SearchKind, WorkRecorder};
pub use setup::{BoxShell, Setup};

use crate::arith::batch::{Batch, Word};
use crate::arith::stats;
use crate::arith::{Real, V3};
use crate::frame::{Frame, Pixel, PixelCost, RenderStats};
use crate::pipeline::{
    CHILDREN, Datapaths, FunctionUnit, Options, PixelWork, RayWork, TileWork, WorkTree,
    child_position, coherence_level, quadtree::BLOCK_LEVEL, tile_rect,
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
    /// Child tiles the quadtree walk computed (docs/algorithm.md §3.2; the root not counted).
    pub tiles_visited: u64,
    /// Of those, tiles left with no live shell (culled, not subdivided further).
    pub tiles_culled: u64,
    /// Envelope tests of the quadtree walk (docs/algorithm.md §3.3); the depth
    /// search's are in `depth`.
    pub envelope_tests: u64,
    /// Perturbation bounds of the quadtree walk (shells with perturbations); the depth
    /// search's are in `depth`.
    pub pmu_runs: u64,
    /// The binary-depth unit's work, tile and pixel searches together.
    pub depth: DepthWork,
    /// The root solver's work, all rays together.
    pub root: RootWork,
    /// Pixels whose ray found a root (the surface `f = T`).
    pub pixels_hit: u64,
    /// Pixels the walk reached with some shell still live (each gets depth searches and
    /// a root solve).
    pub pixels_reached: u64,
    /// Depth intervals handed to the root solver: one per primitive of each shell whose
    /// depth search found a cell.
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
        extra.insert("run_skips".into(), self.root.run_skips);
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
    const fn empty() -> Self {
        Tile {
            live: Vec::new(),
            coefs: Vec::new(),
        }
    }

    fn clear(&mut self) {
        self.live.clear();
        self.coefs.clear();
    }

    fn live_shells(&self) -> LiveShells<'_, R> {
        LiveShells {
            live: &self.live,
            coefs: &self.coefs,
        }
    }
}

/// The shells live at a tile, as the traversal keeps them: `(shell, live-perturbation
/// mask, offset of its node coefficients in coefs)`.
#[derive(Clone, Copy, Debug)]
pub struct LiveShells<'a, R> {
    /// Per live shell: `(shell index, live-perturbation mask, offset into coefs)`.
    pub live: &'a [(u32, u64, u32)],
    /// The live shells' node coefficients in the tile's frame, back to back.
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
    /// The scene.
    pub scene: &'s Scene,
    /// Its shells over the root box and the camera.
    pub setup: &'s Setup,
    /// The algorithm's parameters.
    pub opts: &'s Options,
    /// Prototype values of the datapaths (their formats).
    pub dp: Datapaths<R>,
    root: Tile<R>,
    bounds: Vec<crate::units::field_bound::Bound>,
    /// Every shell is one quadric and nothing renormalises: a child tile's units may run
    /// on one batch of the coefficient datapath ([`Traversal::child`]).
    batch_children: bool,
    /// Told how many of the frame's blocks are done as the walk goes.
    progress: crate::progress::Progress<'s>,
}

/// One part of the frame the walk writes: the whole frame for the top levels, or one
/// block.
struct Part {
    x0: u32,
    y0: u32,
    /// The part inside the image (a block's padding holds no pixels, so memory follows
    /// the image, not the padded quadtree).
    w: u32,
    h: u32,
    pixels: Vec<Pixel>,
    counters: Counters,
}

impl Part {
    /// The part of `w × h` pixels at `(x0, y0)`, all missed; without pixels at all
    /// when the walk keeps no frame ([`Probe::FRAME`]).
    fn new(x0: u32, y0: u32, w: u32, h: u32, background: [f64; 3], frame: bool) -> Self {
        let n = if frame { (w * h) as usize } else { 0 };
        Part {
            x0,
            y0,
            w,
            h,
            pixels: vec![Pixel::miss(background); n],
            counters: Counters::default(),
        }
    }

    /// Record the level at which a region was culled, for the cost map.
    fn mark_culled(&mut self, x0: u32, y0: u32, side: u32, level: u32) {
        if self.pixels.is_empty() {
            return;
        }
        for y in y0..(y0 + side).min(self.y0 + self.h) {
            for x in x0..(x0 + side).min(self.x0 + self.w) {
                let (dx, dy) = (x - self.x0, y - self.y0);
                self.pixels[(dy * self.w + dx) as usize].cost.tiles = level;
            }
        }
    }
}

/// Who observes a stretch of the walk: a block's probe, or the walk of the top levels,
/// whose probe changes at every block it leaves for later.
enum Observer<'a, R, P> {
    Block(&'a mut P),
    Top(&'a mut Frontier<R, P>),
}

impl<R, P> Observer<'_, R, P> {
    /// The probe of the stretch under way.
    fn probe(&mut self) -> &mut P {
        match self {
            Observer::Block(p) => p,
            Observer::Top(f) => &mut f.current,
        }
    }
}

/// The walk of the top levels down to the blocks: the tiles at the block level that
/// survive, in walk order, and the probes of the stretches of the walk before each.
struct Frontier<R, P> {
    level: u32,
    blocks: Vec<(u32, u32, Tile<R>)>,
    /// The probe of the stretch before block `k` is `before[k]`; `current` observes the
    /// stretch under way.
    before: Vec<P>,
    current: P,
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
            progress: crate::progress::Progress::NONE,
        }
    }

    /// The same traversal, reporting the blocks of the frame it has finished to
    /// `progress` (from the worker threads, as each block ends).
    pub fn with_progress(mut self, progress: crate::progress::Progress<'s>) -> Self {
        self.progress = progress;
        self
    }

    /// Render the frame.
    pub fn render(&self) -> (Frame, Counters) {
        self.walk(&mut NoProbe)
    }

    /// Render the frame and record the work tree the timing model replays.
    pub fn render_recorded(&self) -> (Frame, Counters, WorkTree) {
        let (w, h) = (self.scene.image.width, self.scene.image.height);
        let mut rec = WorkRecorder::new(self.setup.levels, w, h);
        let (frame, counters) = self.walk(&mut rec);
        let mut tree = rec.into_tree();
        tree.primitives = self.scene.primitives.iter().map(|p| p.kind()).collect();
        (frame, counters, tree)
    }

    /// The walk: depth first over the quadtree from the root, children in the units'
    /// order, each pixel leaf's depth searches and root solve; `probe` sees it all in
    /// that order. The levels above [`BLOCK_LEVEL`] are walked once; the blocks below run
    /// in parallel, a batch at a time, and are joined in walk order, so the frame, the
    /// counters and what the probe sees are the same whatever the thread count.
    pub fn walk<P: Probe<R>>(&self, probe: &mut P) -> (Frame, Counters) {
        let levels = self.setup.levels;
        let (w, h) = (self.scene.image.width, self.scene.image.height);
        let background = self.scene.image.background;
        let mut top = Part::new(0, 0, w, h, background, P::FRAME);
        let mut frontier = Frontier {
            level: levels.min(BLOCK_LEVEL),
            blocks: Vec::new(),
            before: Vec::new(),
            current: probe.fork(),
        };
        let mut tiles = self.tile_stack();
        tiles[0] = self.root.clone();
        let mut walker = self.walker();
        self.visit(
            (0, 0, 0),
            &mut tiles,
            &mut top,
            &mut walker,
            &mut Observer::Top(&mut frontier),
        );
        let Frontier {
            level,
            blocks,
            before,
            current: tail,
        } = frontier;
        let mut total = top.counters;
        let mut frame = Frame {
            width: w,
            height: h,
            pixels: top.pixels,
        };
        // Each block's datapath counters travel with its result to this thread, so the
        // render counts its own work only, whichever worker ran the block. Blocks run a
        // batch at a time and each batch is joined in block order before the next starts,
        // so at most one batch of block buffers lives beside the frame (memory follows
        // the image once, not twice).
        let batch = 16 * rayon::current_num_threads().max(1);
        let mut before = before.into_iter();
        let finished = crate::progress::Counter::new(self.progress, blocks.len() as u64);
        for chunk in blocks.chunks(batch) {
            let results: Vec<(Part, P, stats::Tally)> = chunk
                .par_iter()
                .map(|(bx, by, tile)| {
                    let outer = stats::take_tally();
                    let mut part_probe = probe.fork();
                    let part = self.block(level, (*bx, *by), tile, &mut part_probe);
                    let mine = stats::take_tally();
                    stats::absorb(&outer);
                    finished.tick();
                    (part, part_probe, mine)
                })
                .collect();
            for (part, part_probe, tally) in results {
                stats::absorb(&tally);
                total.add(&part.counters);
                // A walk that keeps no frame has no pixels to copy.
                for dy in 0..if P::FRAME { part.h } else { 0 } {
                    let row = (dy * part.w) as usize;
                    let at = (part.y0 + dy) as usize * w as usize + part.x0 as usize;
                    frame.pixels[at..at + part.w as usize]
                        .copy_from_slice(&part.pixels[row..row + part.w as usize]);
                }
                if let Some(stretch) = before.next() {
                    probe.join(stretch);
                }
                probe.join(part_probe);
            }
        }
        probe.join(tail);
        (frame, total)
    }

    /// The live shells of every level of a walk, empty.
    fn tile_stack(&self) -> Vec<Tile<R>> {
        (0..=self.setup.levels)
            .map(|_| Tile {
                live: Vec::new(),
                coefs: Vec::new(),
            })
            .collect()
    }

    /// A walker's buffers.
    fn walker(&self) -> Walker<R> {
        Walker {
            depth: DepthStack::new(),
            spans: Vec::new(),
            weights: Vec::new(),
            root: Scratch::new(),
            tile_depth: vec![None; self.setup.shells.len()],
            tile_searched: false,
            words: (Tile::empty(), Tile::empty()),
        }
    }

    /// Everything below block `(bx, by)` at `level`, whose live shells are `tile`.
    fn block<P: Probe<R>>(
        &self,
        level: u32,
        (bx, by): (u32, u32),
        tile: &Tile<R>,
        probe: &mut P,
    ) -> Part {
        let side = 1u32 << (self.setup.levels - level);
        let (x0, y0) = (bx * side, by * side);
        let w = side.min(self.scene.image.width - x0);
        let h = side.min(self.scene.image.height - y0);
        let mut part = Part::new(x0, y0, w, h, self.scene.image.background, P::FRAME);
        let mut tiles = self.tile_stack();
        tiles[level as usize] = tile.clone();
        let mut walker = self.walker();
        self.visit(
            (level, bx, by),
            &mut tiles,
            &mut part,
            &mut walker,
            &mut Observer::Block(probe),
        );
        part
    }

    /// Depth first over the quadtree below tile `(tx, ty)` at `level`, whose live shells
    /// are in `tiles[level]`; for the walk of the top levels, only down to the block
    /// level, where the surviving tiles are kept for the blocks.
    fn visit<P: Probe<R>>(
        &self,
        (level, tx, ty): (u32, u32, u32),
        tiles: &mut [Tile<R>],
        out: &mut Part,
        w: &mut Walker<R>,
        obs: &mut Observer<'_, R, P>,
    ) {
        if let Observer::Top(f) = obs
            && level == f.level
        {
            f.blocks.push((tx, ty, tiles[level as usize].clone()));
            let fresh = f.current.fork();
            f.before.push(std::mem::replace(&mut f.current, fresh));
            return;
        }
        let levels = self.setup.levels;
        if level == levels {
            self.pixel(tx, ty, tiles, out, w, obs.probe());
            return;
        }
        if Some(level) == self.coherence_level() {
            w.tile_searched = false;
        }
        let (iw, ih) = (self.scene.image.width, self.scene.image.height);
        let cside = 1u32 << (levels - level - 1);
        let mut work = TileWork {
            quadrics: self.quadrics(&tiles[level as usize]),
            ..TileWork::default()
        };
        for (k, &(i, j)) in CHILDREN.iter().enumerate() {
            let (cx, cy) = child_position(tx, ty, (i, j));
            // Pad and skip: tiles wholly outside the image are never looked at.
            if cx * cside >= iw || cy * cside >= ih {
                continue;
            }
            let at = ChildAt {
                level,
                tx,
                ty,
                i,
                j,
                rect: tile_rect(cx, cy, cside),
            };
            let (head, tail) = tiles.split_at_mut(level as usize + 1);
            let (parent, child) = (&head[level as usize], &mut tail[0]);
            let c = &mut out.counters;
            self.child(parent, child, &at, k, c, &mut work, w, obs.probe());
            if child.live.is_empty() {
                out.mark_culled(cx * cside, cy * cside, cside, level + 1);
                continue;
            }
            self.visit((level + 1, cx, cy), tiles, out, w, obs);
        }
        obs.probe().tile_work(level, tx, ty, &work);
    }

    /// The coefficient transformer, perturbation max unit and envelope tester on child
    /// number `k` of `parent` (at `at`), into `child`: on one batch of the coefficient
    /// datapath when every shell is one quadric and no probe needs the units' values,
    /// else one operation at a time; the same bits and counts either way.
    #[allow(clippy::too_many_arguments)]
    fn child<P: Probe<R>>(
        &self,
        parent: &Tile<R>,
        child: &mut Tile<R>,
        at: &ChildAt,
        k: usize,
        c: &mut Counters,
        work: &mut TileWork,
        w: &mut Walker<R>,
        probe: &mut P,
    ) {
        c.tiles_visited += 1;
        work.computed |= 1 << k;
        work.live = parent.live.len() as u32;
        child.clear();
        let batched = self.batch_children
            && !P::UNITS
            && self.child_batched(parent, child, at, c, work, &mut w.words);
        if !batched {
            self.child_units(parent, child, at, self.dp.pert, c, work, probe);
        }
        if child.live.is_empty() {
            c.tiles_culled += 1;
        } else {
            work.survivors |= 1 << k;
        }
    }

    /// [`Traversal::child_units`] on one [`Batch`] of the coefficient datapath: the
    /// parent's live shells as raw words, the units on them, the survivors back as `R`;
    /// `false`, with nothing counted, when `R` is not fixed point or the batch left its
    /// fast path (the caller then runs the units on `R`).
    fn child_batched(
        &self,
        parent: &Tile<R>,
        child: &mut Tile<R>,
        at: &ChildAt,
        c: &mut Counters,
        work: &mut TileWork,
        (from, into): &mut (Tile<Word>, Tile<Word>),
    ) -> bool {
        let Some(b) = parent.coefs.first().and_then(|q| Batch::of(q[0])) else {
            return false;
        };
        let (c0, w0) = (*c, *work);
        from.clear();
        from.live.extend_from_slice(&parent.live);
        from.coefs
            .extend(parent.coefs.iter().map(|q| q.map(|x| b.word(x))));
        into.clear();
        let pert = b.word_exact(self.dp.pert);
        self.child_units(from, into, at, pert, c, work, &mut NoProbe);
        let mut ok = true;
        child.live.extend_from_slice(&into.live);
        for q in &into.coefs {
            let mut v = [self.dp.pert; 10];
            for (d, &x) in v.iter_mut().zip(q) {
                match b.value(x) {
                    Some(x) => *d = x,
                    None => ok = false,
                }
            }
            child.coefs.push(v);
        }
        if ok && b.commit() {
            return true;
        }
        (*c, *work) = (c0, w0);
        child.clear();
        false
    }

    /// The coefficient transformer, perturbation max unit and envelope tester on every
    /// live shell of `parent`, one operation at a time in the arithmetic `A` (`pert` the
    /// perturbation datapath's zero), into an empty `child`.
    #[allow(clippy::too_many_arguments)]
    fn child_units<A: Real, Q: Probe<A>>(
        &self,
        parent: &Tile<A>,
        child: &mut Tile<A>,
        at: &ChildAt,
        pert: A,
        c: &mut Counters,
        work: &mut TileWork,
        probe: &mut Q,
    ) {
        let test = self.opts.envelope;
        for &(s, mask, off) in &parent.live {
            let shell = &self.setup.shells[s as usize];
            if extent_culls(shell, at.rect) {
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
                    let out = ct::quad_child(src, at.i, at.j);
                    if Q::UNITS {
                        probe.coefficient_transformer(at, src, &out);
                    }
                    out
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
                let (r, m) = perturbation_max::bound(nodes, &shell.tree, mask, test, pert);
                if Q::UNITS {
                    probe.perturbation_max(at, test, nodes, &shell.tree, mask, r, m);
                }
                (r, m)
            } else {
                (pert, mask)
            };
            c.envelope_tests += 1;
            work.et_ops += 1;
            let upper = et::upper_bound(&nodes[0], test);
            let outside = et::outside(upper, r);
            if Q::UNITS {
                probe.envelope_tester(at, test, &nodes[0], r, upper, outside);
            }
            if outside {
                child.coefs.truncate(base);
            } else {
                child.live.push((s, m, base as u32));
            }
        }
    }

    /// The coefficient sets `tile` carries on: the live node sets of its live shells.
    fn quadrics(&self, tile: &Tile<R>) -> u32 {
        tile.live.iter().map(|l| l.1.count_ones()).sum()
    }

    /// The quadtree level of the depth-coherence tiles, when on: `depth_tile_levels` above
    /// the pixel, but not above the block level (blocks are walked independently).
    fn coherence_level(&self) -> Option<u32> {
        coherence_level(self.setup.levels, self.opts.depth_tile_levels)
    }

    /// A pixel's binary-depth searches and root solve; its live shells are in
    /// `tiles[levels]`. With depth coherence, the first pixel reached of a coherence tile
    /// first searches depth for the whole tile (its box holds each of its pixels' boxes,
    /// so a cell culled there is outside the shell for all of them).
    fn pixel<P: Probe<R>>(
        &self,
        i: u32,
        j: u32,
        tiles: &[Tile<R>],
        out: &mut Part,
        w: &mut Walker<R>,
        probe: &mut P,
    ) {
        let c = &mut out.counters;
        c.pixels_reached += 1;
        probe.pixel_reached(i, j);
        let ray = self.setup.ray(i, j);
        let depth_levels = self.opts.depth_levels;
        let fp = self.dp.field;
        w.spans.clear();
        let before = c.depth;
        let coherence = self.coherence_level();
        if let Some(l) = coherence
            && !w.tile_searched
        {
            let side = 1u32 << (self.setup.levels - l);
            let origin = ((i / side) * side, (j / side) * side);
            let tile = tiles[l as usize].live_shells();
            for (s, shell, mask, coefs) in tile.iter(self.setup) {
                let mut work = DepthWork::default();
                let (leaves, result) = shell_depth(
                    coefs,
                    shell,
                    mask,
                    self.opts,
                    None,
                    self.dp.pert,
                    &mut w.depth,
                    &mut work,
                );
                c.depth.add(&work);
                w.tile_depth[s as usize] = result;
                let search = Searched {
                    coefs,
                    mask,
                    leaves,
                    result,
                    work,
                };
                probe.binary_depth(origin, SearchKind::Tile, shell, &search);
            }
            w.tile_searched = true;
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
            let mut work = DepthWork::default();
            let (leaves, found) = shell_depth(
                coefs,
                shell,
                mask,
                self.opts,
                within,
                self.dp.pert,
                &mut w.depth,
                &mut work,
            );
            c.depth.add(&work);
            let kind = if within.is_some() {
                SearchKind::Within
            } else {
                SearchKind::Pixel
            };
            let search = Searched {
                coefs,
                mask,
                leaves,
                result: found,
                work,
            };
            probe.binary_depth((i, j), kind, shell, &search);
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
        let root_before = c.root;
        let mut this_ray = RootWork::default();
        let hit = solver.solve(&rr, &w.spans, &mut w.root, &mut this_ray);
        c.root.add(&this_ray);
        if P::UNITS && !w.spans.is_empty() {
            probe.root_solver((i, j), &rr, &w.spans, hit, &this_ray);
        }
        let at = ((j - out.y0) * out.w + (i - out.x0)) as usize;
        if P::FRAME {
            out.pixels[at].cost = PixelCost {
                tiles: self.setup.levels + 1,
                tests: (c.depth.tests - before.tests) as u32,
                field_evals: this_ray.field_evals as u32,
            };
        }
        if !w.spans.is_empty() {
            probe.ray_work(i, j, &ray_work(&c.root, &root_before));
        }
        probe.pixel_work(
            i,
            j,
            &PixelWork {
                reached: true,
                bdu_ops: (c.depth.steps - before.steps) as u32,
                rs_ops: this_ray.field_evals as u32,
                quadrics: self.quadrics(tile),
                spans: w.spans.len() as u32,
                ray: 0,
            },
        );
        let Some(t) = hit else {
            return;
        };
        c.pixels_hit += 1;
        if !P::FRAME {
            return;
        }
        let px = &mut out.pixels[at];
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

/// The root solver's work on one ray: its counters `now` against those `before` it.
fn ray_work(now: &RootWork, before: &RootWork) -> RayWork {
    let d = |a: u64, b: u64| (a - b) as u32;
    let mut r = RayWork {
        pieces: d(now.pieces, before.pieces),
        conversions: d(now.conversions, before.conversions),
        halvings: d(
            now.bisections + now.peak_halvings,
            before.bisections + before.peak_halvings,
        ),
        root_checks: d(now.root_checks, before.root_checks),
        ..RayWork::default()
    };
    for k in 0..5 {
        r.evals[k] = d(now.evals_by_kind[k], before.evals_by_kind[k]);
        r.rounds[k] = d(now.rounds_by_kind[k], before.rounds_by_kind[k]);
    }
    for (fu, k) in [
        (FunctionUnit::Recip, stats::FU_RECIP),
        (FunctionUnit::Sqrt, stats::FU_SQRT),
        (FunctionUnit::Atan2, stats::FU_ATAN2),
    ] {
        r.fu[fu as usize] = d(now.fu_calls[k], before.fu_calls[k]);
    }
    r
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

/// One shell's depth search as [`shell_depth`] ran it, for a probe.
#[derive(Clone, Copy, Debug)]
pub struct Searched<'a, R> {
    /// The shell's node coefficients at the column's root.
    pub coefs: &'a [Coefs<R>],
    /// Its live nodes there.
    pub mask: u64,
    /// The leaf cells searched.
    pub leaves: (u64, u64),
    /// The depth interval found, as leaf cells.
    pub result: Option<(u64, u64)>,
    /// What the search did (its steps, tests, range culls, shifts).
    pub work: DepthWork,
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
    /// A batched child step's parent and child tiles, as raw words.
    words: (Tile<Word>, Tile<Word>),
}
