//! The functional order of the pipeline: the quadtree over the screen, whose leaves (the
//! pixels) are roots of binary trees in depth, feeding the units. Generic over the
//! arithmetic, so the golden and hardware models are this code instantiated twice.
//!
//! The frame is cut into blocks (the tiles of one quadtree level); each block is walked
//! depth first from the root on its own, so blocks run in parallel and every pixel's
//! result depends only on its own path: the same bits whatever the thread count.

pub mod setup;

pub use setup::{BoxShell, Setup};

use crate::arith::{Real, V3};
use crate::frame::{Frame, Pixel, PixelCost, RenderStats};
use crate::golden::{EnvelopeTest, Options};
use crate::scene::Scene;
use crate::units::binary_depth::{self, DepthWork};
use crate::units::root_solver::{RayR, RootSolver, RootWork, Scratch, Span};
use crate::units::{Coefs, coefficient_transformer as ct, envelope_tester as et, perturbation_max};
use glam::DVec3;
use rayon::prelude::*;

/// Prototype values that carry each datapath's format (for `f64`, all zeros).
#[derive(Clone, Copy, Debug)]
pub struct Datapaths<R> {
    /// Shell coefficients (coefficient transformer, envelope tester, binary-depth unit).
    pub coef: R,
    /// Distances along the ray and field values (root solver).
    pub field: R,
}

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
        self.root.field_evals += o.root.field_evals;
        self.root.pieces += o.root.pieces;
        self.root.refinements += o.root.refinements;
        self.root.bisections += o.root.bisections;
        self.pixels_hit += o.pixels_hit;
        self.pixels_reached += o.pixels_reached;
        self.spans += o.spans;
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
        extra.insert("pixels_reached".into(), self.pixels_reached);
        extra.insert("spans".into(), self.spans);
        RenderStats {
            model: model.into(),
            tiles_visited: self.tiles_visited,
            envelope_tests: self.envelope_tests + self.depth.tests,
            depth_steps: self.depth.steps,
            field_evals: self.root.field_evals,
            pixels_hit: self.pixels_hit,
            wall_ms,
            extra,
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

/// The pipeline over one scene in one arithmetic.
pub struct Traversal<'s, R> {
    pub scene: &'s Scene,
    pub setup: &'s Setup,
    pub opts: &'s Options,
    pub dp: Datapaths<R>,
    root: Tile<R>,
}

/// One block's output.
struct Block {
    x0: u32,
    y0: u32,
    side: u32,
    pixels: Vec<Pixel>,
    counters: Counters,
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
        }
    }

    /// Render the frame: blocks in parallel, assembled in a fixed order.
    pub fn render(&self) -> (Frame, Counters) {
        let levels = self.setup.levels;
        let block_level = levels.min(4);
        let n = 1u32 << block_level;
        let (w, h) = (self.scene.image.width, self.scene.image.height);
        let bside = 1u32 << (levels - block_level);
        let blocks: Vec<(u32, u32)> = (0..n)
            .flat_map(|by| (0..n).map(move |bx| (bx, by)))
            .filter(|&(bx, by)| bx * bside < w && by * bside < h)
            .collect();
        let results: Vec<Block> = blocks
            .par_iter()
            .map(|&(bx, by)| self.block(block_level, bx, by))
            .collect();
        let mut frame = Frame::new(w, h, self.scene.image.background);
        let mut total = Counters::default();
        for b in &results {
            total.add(&b.counters);
            for dy in 0..b.side {
                for dx in 0..b.side {
                    let (x, y) = (b.x0 + dx, b.y0 + dy);
                    if x < w && y < h {
                        *frame.at_mut(x, y) = b.pixels[(dy * b.side + dx) as usize];
                    }
                }
            }
        }
        (frame, total)
    }

    /// Walk from the root to block `(bx, by)` at `level`, then everything below it.
    fn block(&self, level: u32, bx: u32, by: u32) -> Block {
        let levels = self.setup.levels;
        let side = 1u32 << (levels - level);
        let mut out = Block {
            x0: bx * side,
            y0: by * side,
            side,
            pixels: vec![Pixel::miss(self.scene.image.background); (side * side) as usize],
            counters: Counters::default(),
        };
        let mut tiles: Vec<Tile<R>> = (0..=levels)
            .map(|_| Tile {
                live: Vec::new(),
                coefs: Vec::new(),
            }).collect();
        tiles[0] = self.root.clone();
        let mut scratch = Walker {
            depth: Vec::new(),
            spans: Vec::new(),
            root: Scratch::new(),
        };
        // Descend the path from the root to the block.
        for l in 0..level {
            let shift = level - l - 1;
            let (cx, cy) = (bx >> shift, by >> shift);
            let i: i8 = if cx & 1 == 1 { 1 } else { -1 };
            let j: i8 = if cy & 1 == 1 { -1 } else { 1 };
            let (head, tail) = tiles.split_at_mut(l as usize + 1);
            self.child(&head[l as usize], &mut tail[0], i, j, &mut out.counters);
            if tail[0].live.is_empty() {
                let (x0, y0) = (out.x0, out.y0);
                self.mark_culled(&mut out, x0, y0, side, l + 1);
                return out;
            }
        }
        self.visit(level, bx, by, &mut tiles, &mut out, &mut scratch);
        out
    }

    /// Record the level at which a region was culled, for the cost map.
    fn mark_culled(&self, out: &mut Block, x0: u32, y0: u32, side: u32, level: u32) {
        for y in y0..y0 + side {
            for x in x0..x0 + side {
                let (dx, dy) = (x - out.x0, y - out.y0);
                if dx < out.side && dy < out.side {
                    out.pixels[(dy * out.side + dx) as usize].cost.tiles = level;
                }
            }
        }
    }

    /// The coefficient transformer, perturbation max unit and envelope tester on one
    /// child `(i, j)` of `parent`.
    fn child(&self, parent: &Tile<R>, child: &mut Tile<R>, i: i8, j: i8, c: &mut Counters) {
        let test = self.opts.envelope;
        child.live.clear();
        child.coefs.clear();
        c.tiles_visited += 1;
        for &(s, mask, off) in &parent.live {
            let shell = &self.setup.shells[s as usize];
            let n = shell.tree.len();
            let base = child.coefs.len();
            for q in 0..n {
                let src = &parent.coefs[off as usize + q];
                child.coefs.push(if mask & (1 << q) != 0 {
                    ct::quad_child(src, i, j)
                } else {
                    *src
                });
            }
            let nodes = &child.coefs[base..base + n];
            let (r, m) = if n > 1 {
                c.pmu_runs += 1;
                perturbation_max::bound(nodes, &shell.tree, mask, test)
            } else {
                (self.dp.coef.zero_like(), mask)
            };
            c.envelope_tests += 1;
            if et::outside(et::upper_bound(&nodes[0], test), r) {
                child.coefs.truncate(base);
            } else {
                child.live.push((s, m, base as u32));
            }
        }
        if child.live.is_empty() {
            c.tiles_culled += 1;
        }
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
            self.pixel(tx, ty, &tiles[level as usize], out, w);
            return;
        }
        let (iw, ih) = (self.scene.image.width, self.scene.image.height);
        let cside = 1u32 << (levels - level - 1);
        for (i, j) in [(-1i8, 1i8), (1, 1), (-1, -1), (1, -1)] {
            let cx = 2 * tx + if i > 0 { 1 } else { 0 };
            let cy = 2 * ty + if j > 0 { 0 } else { 1 };
            // Pad and skip: tiles wholly outside the image are never looked at.
            if cx * cside >= iw || cy * cside >= ih {
                continue;
            }
            let (head, tail) = tiles.split_at_mut(level as usize + 1);
            self.child(&head[level as usize], &mut tail[0], i, j, &mut out.counters);
            if tail[0].live.is_empty() {
                self.mark_culled(out, cx * cside, cy * cside, cside, level + 1);
                continue;
            }
            self.visit(level + 1, cx, cy, tiles, out, w);
        }
    }

    /// A pixel's binary-depth searches and root solve.
    fn pixel(&self, i: u32, j: u32, tile: &Tile<R>, out: &mut Block, w: &mut Walker<R>) {
        let c = &mut out.counters;
        c.pixels_reached += 1;
        let ray = self.setup.ray(i, j);
        let depth_levels = self.opts.depth_levels;
        let cells = (1u64 << depth_levels) as f64;
        let fp = self.dp.field;
        w.spans.clear();
        let before = c.depth;
        for &(s, mask, off) in &tile.live {
            let shell = &self.setup.shells[s as usize];
            let n = shell.tree.len();
            let coefs = &tile.coefs[off as usize..off as usize + n];
            let Some((first, last)) = binary_depth::interval(
                coefs,
                &shell.tree,
                mask,
                depth_levels,
                self.opts.envelope,
                &mut w.depth,
                &mut c.depth,
            ) else {
                continue;
            };
            let z0 = -1.0 + 2.0 * first as f64 / cells;
            let z1 = -1.0 + 2.0 * (last + 1) as f64 / cells;
            let ta = self.setup.t_at_ndc(&ray, z0).max(ray.t_near);
            let tb = self.setup.t_at_ndc(&ray, z1).min(ray.t_far);
            if !(tb > ta) {
                continue;
            }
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
            threshold: self.scene.threshold,
            opts: &self.opts.root,
        };
        let evals_before = c.root.field_evals;
        let hit = solver.solve(&rr, &w.spans, &mut w.root, &mut c.root);
        let dx = i - out.x0;
        let dy = j - out.y0;
        let px = &mut out.pixels[(dy * out.side + dx) as usize];
        px.cost = PixelCost {
            tiles: self.setup.levels + 1,
            tests: (c.depth.tests - before.tests) as u32,
            field_evals: (c.root.field_evals - evals_before) as u32,
        };
        let Some(t) = hit else {
            return;
        };
        c.pixels_hit += 1;
        let t = t.to_f64();
        let p = ray.at(t);
        let mut grad = DVec3::ZERO;
        let mut weights = Vec::with_capacity(w.spans.len());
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
        px.rgb = crate::frame::shade(self.scene, normal, &weights);
    }
}

/// Per-worker buffers.
struct Walker<R> {
    depth: Vec<Coefs<R>>,
    spans: Vec<Span<R>>,
    root: Scratch<R>,
}

/// Which envelope test; re-exported for callers that build options.
pub type Test = EnvelopeTest;
