//! The vector recorder: a [`Probe`] of the one traversal, walked on the tapped arithmetic
//! ([`Tap`]), that turns each unit transaction into a record (its coverage bits and
//! packed words) in walk order (depth first over the quadtree from the root, children in
//! the units' order), for the targets wanted, the tiles and pixels of a region. Each part
//! of the walk keeps its records in a spilling buffer ([`PartBuf`]); the root writes them
//! into the targets' files as the parts join ([`sink`](mod@super::sink)).
//!
//! The root solver's transactions also give its sub-units' (`docs/test-vectors.md`,
//! "Sub-units"): every function-unit call of the solve, and, per span, the field evaluator
//! at the span's ends, the Bernstein conversion, a split and the root isolation of the
//! span's piece; and the gradient at the hit.
//!
//! A depth-coherence tile searches depth when its first pixel is reached; the recorder
//! keeps that search until a pixel of the region inside the tile is reached (a tile with
//! none has no transaction), so a region's vectors are those of the tiles it covers, with
//! the tile's search before its pixels' searches.

use super::coverage::Cases;
use super::pack::{Shape, Words, plus, tight, tree_values, word};
use super::sink::{self, Out, PartBuf, record};
use super::subunits::{self, FieldEval};
use super::tap::{self, FunitOp, Tap};
use super::target::Target;
use crate::Error;
use crate::arith::Real;
use crate::arith::fixed::{Datapath, Fx};
use crate::field::Primitive;
use crate::pipeline::{EnvelopeTest, FunctionUnit, Stage, TileWork, UnitId};
use crate::traversal::{BoxShell, ChildAt, Probe, SearchKind, Searched};
use crate::units::Coefs;
use crate::units::perturbation_max::Tree;
use crate::units::root_solver::{RayR, RootWork, Span};
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};

/// The datapaths of the walk.
#[derive(Clone, Copy, Debug)]
pub struct Dps {
    /// `formats.coefficient`.
    pub coef: Datapath,
    /// `formats.perturbation`.
    pub pert: Datapath,
    /// `formats.field`.
    pub field: Datapath,
    /// The field's function units' output datapaths (the field's own where a unit has
    /// no `out`), reciprocal, square root, CORDIC.
    pub outs: [Datapath; 3],
}

impl Dps {
    /// The root solver's datapaths, each once: the field and its units' outputs.
    pub fn root(&self) -> Vec<Datapath> {
        let mut v = vec![self.field];
        for d in self.outs {
            if !v.contains(&d) {
                v.push(d);
            }
        }
        v
    }
}

/// What every recorder of one walk shares.
pub struct Shared<'s> {
    /// The targets recorded, in manifest order.
    pub targets: Vec<Target>,
    /// Their coverage cases and words.
    pub cases: Vec<Cases>,
    /// See `cases`.
    pub words: Vec<Words>,
    /// Per target: the root has all it takes (`--limit` reached).
    pub full: Vec<AtomicBool>,
    /// Pixel rectangle `[x0, y0, x1, y1]`, inclusive: tiles that overlap it, pixels in it.
    pub region: [u32; 4],
    /// The envelope test the walk runs.
    pub test: EnvelopeTest,
    /// Binary-depth levels.
    pub depth_levels: u32,
    /// Side in pixels of the depth-coherence tiles (`None`: off).
    pub coherence_side: Option<u32>,
    /// The layouts' configuration.
    pub shape: Shape,
    /// The datapaths.
    pub dp: Dps,
    /// The scene's primitives, and each one's slot in its kind's table.
    pub prims: &'s [Primitive],
    /// See `prims`.
    pub slots: Vec<u32>,
    /// The scene's threshold `T`.
    pub threshold: f64,
    /// `root_solver.root_levels`.
    pub root_levels: u32,
    /// Where parts spill their records.
    pub spill: PathBuf,
    parts: AtomicU64,
}

impl<'s> Shared<'s> {
    /// The shared state of a walk recording `targets` (with their cases and words).
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        targets: Vec<(Target, Cases, Words)>,
        region: [u32; 4],
        test: EnvelopeTest,
        depth_levels: u32,
        coherence_side: Option<u32>,
        shape: Shape,
        dp: Dps,
        prims: &'s [Primitive],
        threshold: f64,
        root_levels: u32,
        spill: PathBuf,
    ) -> Self {
        let mut slots = Vec::with_capacity(prims.len());
        let mut per_kind = std::collections::BTreeMap::new();
        for p in prims {
            let n = per_kind.entry(p.kind()).or_insert(0u32);
            slots.push(*n);
            *n += 1;
        }
        let n = targets.len();
        let (mut ts, mut cs, mut ws) = (Vec::new(), Vec::new(), Vec::new());
        for (t, c, w) in targets {
            ts.push(t);
            cs.push(c);
            ws.push(w);
        }
        Shared {
            targets: ts,
            cases: cs,
            words: ws,
            full: (0..n).map(|_| AtomicBool::new(false)).collect(),
            region,
            test,
            depth_levels,
            coherence_side,
            shape,
            dp,
            prims,
            slots,
            threshold,
            root_levels,
            spill,
            parts: AtomicU64::new(0),
        }
    }

    /// The index of `t` if it is recorded.
    pub fn index(&self, t: Target) -> Option<usize> {
        self.targets.iter().position(|&x| x == t)
    }

    fn overlaps(&self, r: [u32; 4]) -> bool {
        let g = self.region;
        !(r[2] < g[0] || r[0] > g[2] || r[3] < g[1] || r[1] > g[3])
    }

    fn holds(&self, (x, y): (u32, u32)) -> bool {
        self.overlaps([x, y, x, y])
    }

    /// The line of one transaction of target `i`.
    pub fn line(
        &self,
        i: usize,
        cov: u64,
        stim: &[u64],
        resp: &[u64],
        stream: &[Vec<u64>],
    ) -> String {
        let w = &self.words[i];
        let (mut s, mut r) = (String::new(), String::new());
        w.stim.hex(stim, &mut s);
        w.resp.hex(resp, &mut r);
        let items: Vec<String> = match &w.stream {
            Some((_, l)) => stream
                .iter()
                .map(|v| {
                    let mut x = String::new();
                    l.hex(v, &mut x);
                    x
                })
                .collect(),
            None => Vec::new(),
        };
        record(cov, &s, &r, &items)
    }
}

/// The recorder (see the module doc). The root recorder owns the targets' files and
/// takes parts as they join; a part keeps everything of its region.
pub struct Recorder<'s> {
    sh: Arc<Shared<'s>>,
    part: u64,
    bufs: Vec<PartBuf>,
    /// The root's files, one per target.
    pub outs: Option<Vec<Out>>,
    /// The pixel being walked, and whether it is in the region.
    pixel: Option<((u32, u32), bool)>,
    /// A coherence tile's searches not yet seen by a pixel of the region, and the tile's
    /// top-left pixel.
    pending: Vec<String>,
    pending_origin: Option<(u32, u32)>,
    /// The most live shells a tile had, and the most spans a ray had.
    pub max_live: u32,
    /// See `max_live`.
    pub max_spans: u32,
    /// The first error of a hook (hooks cannot return one).
    pub error: Option<Error>,
    /// Directed transactions: `--limit` does not apply.
    directed: bool,
}

impl<'s> Recorder<'s> {
    /// The root recorder, writing into `outs` (one per target of `sh`).
    pub fn new(sh: Arc<Shared<'s>>, outs: Vec<Out>) -> Self {
        let n = sh.targets.len();
        Self {
            sh,
            part: 0,
            bufs: (0..n).map(|_| PartBuf::default()).collect(),
            outs: Some(outs),
            pixel: None,
            pending: Vec::new(),
            pending_origin: None,
            max_live: 0,
            max_spans: 0,
            error: None,
            directed: false,
        }
    }

    /// The index of `t` if it is recorded and the frame still needs it.
    fn want(&self, t: Target) -> Option<usize> {
        self.sh
            .index(t)
            .filter(|&i| self.directed || !self.sh.full[i].load(Ordering::Relaxed))
    }

    fn push(&mut self, i: usize, line: String) {
        let (spill, part) = (&self.sh.spill, self.part);
        if let Err(e) = self.bufs[i].push(&line, || spill.join(format!("{part}.{i}"))) {
            self.error.get_or_insert(e);
        }
    }

    fn wants_any(&self, f: impl Fn(Target) -> bool) -> bool {
        self.sh
            .targets
            .iter()
            .enumerate()
            .any(|(i, &t)| f(t) && (self.directed || !self.sh.full[i].load(Ordering::Relaxed)))
    }

    fn logs_funits(&self) -> bool {
        self.wants_any(|t| matches!(t, Target::Function(_)))
    }

    /// A binary-depth record.
    fn bdu_line(
        &self,
        i: usize,
        (px, py): (u32, u32),
        kind: SearchKind,
        shell: &BoxShell,
        s: &Searched<'_, Tap>,
        ev: &[u8],
    ) -> String {
        let sh = &*self.sh;
        let c = &sh.cases[i];
        let f = sh.shape.coef;
        let mut v = vec![u64::from(px), u64::from(py)];
        if sh.shape.coherent {
            v.extend([
                u64::from(kind == SearchKind::Tile),
                u64::from(kind == SearchKind::Within),
            ]);
        }
        let test = sh.test;
        v.extend([
            tight(test),
            u64::from(sh.depth_levels),
            s.leaves.0,
            s.leaves.1,
        ]);
        let coefs: Vec<[Fx; 10]> = s.coefs.iter().map(|q| q.map(Tap::fx)).collect();
        tree_values(
            &mut v,
            (&coefs, &shell.tree.parent, s.mask),
            sh.shape.nodes,
            f,
        );
        let resp = match s.result {
            Some((a, b)) => vec![1, a, b],
            None => vec![0, 0, 0],
        };
        let levels = u64::from(sh.depth_levels);
        let start = if kind == SearchKind::Within && s.leaves.0 <= s.leaves.1 {
            levels - u64::from(64 - (s.leaves.0 ^ s.leaves.1).leading_zeros()).min(levels)
        } else {
            0
        };
        let w = &s.work;
        let culled = match s.result {
            Some(_) => w.tests > 2 * (levels - start),
            None => w.tests > 0,
        };
        let cov = c.events(&ev[..2])
            | c.when("tight", test == EnvelopeTest::Tight)
            | c.when("paper", test == EnvelopeTest::Paper)
            | c.when("found", s.result.is_some())
            | c.when("not_found", s.result.is_none())
            | c.when("single_leaf", matches!(s.result, Some((a, b)) if a == b))
            | c.when("range_cull", w.range_culls > 0)
            | c.when("envelope_cull", culled)
            | c.when("tile_search", kind == SearchKind::Tile)
            | c.when("within_search", kind == SearchKind::Within)
            | c.when("renormalized", w.renormalizations > 0)
            | c.when("empty_range", s.leaves.0 > s.leaves.1);
        sh.line(i, cov, &v, &resp, &[])
    }

    /// The records of one root solve: the solver's (with the gradient at the hit), its
    /// function units' calls, and per span the field evaluator at the span's ends and the
    /// polynomial stages on the span's piece.
    fn root_solve(
        &mut self,
        at: (u32, u32),
        ray: &RayR<Tap>,
        spans: &[Span<Tap>],
        hit: Option<Tap>,
        work: &RootWork,
    ) {
        let sh = Arc::clone(&self.sh);
        let rs = self.want(Target::Unit(UnitId::RootSolver));
        let prims = sh.prims;
        let zero = ray.origin.x.zero_like();
        // The gradient is the solver's output: its evaluations are its function units'.
        let mut grads: Vec<(usize, FieldEval<Tap>)> = Vec::new();
        let grad = match (rs, hit) {
            (Some(_), Some(t)) => {
                subunits::hit_gradient(prims, ray, spans, t, |k, _, e| grads.push((k, *e)))
            }
            _ => [zero; 3],
        };
        let root = sh.dp.root();
        let ev = tap::take_events(&root);
        let ops = tap::take_funits();
        if let Some(i) = rs {
            let c = &sh.cases[i];
            let f = sh.shape.field;
            let mut stim = vec![u64::from(at.0), u64::from(at.1), spans.len() as u64];
            for v in [ray.origin, ray.dir] {
                stim.extend([v.x, v.y, v.z].map(|x| word(x.fx(), f)));
            }
            let items: Vec<Vec<u64>> = spans
                .iter()
                .map(|s| vec![u64::from(s.prim), word(s.ta.fx(), f), word(s.tb.fx(), f)])
                .collect();
            let resp = match hit {
                Some(t) => {
                    let mut r = vec![1, word(t.fx(), f)];
                    r.extend(grad.map(|g| word(g.fx(), f)));
                    r
                }
                None => vec![0; 5],
            };
            let cov = c.events(&ev)
                | c.when("hit", hit.is_some())
                | c.when("miss", hit.is_none())
                | c.when("one_span", spans.len() == 1)
                | c.when("several_spans", spans.len() > 1)
                | c.when("refinement", work.refinements > 0)
                | c.when("bound_skip", work.bound_skips > 0)
                | c.when("tangent_root", work.tangent_roots > 0)
                | c.when("root_check_failed", work.root_checks_failed > 0)
                | c.when("budget_exhausted", work.refine_budget_hits > 0)
                | c.when("field_clamp", work.field_clamps > 0);
            let line = sh.line(i, cov, &stim, &resp, &items);
            self.push(i, line);
        }
        for op in ops {
            self.funit(op);
        }
        let fields = self.wants_any(|t| matches!(t, Target::Field(_) | Target::Stage(_)));
        if !fields {
            return;
        }
        // The samples are the recorder's own evaluations: not the frame's function-unit
        // calls.
        tap::log_funits(false);
        for (k, e) in &grads {
            self.field_eval(spans[*k].prim, e);
        }
        let tt = zero.lit(sh.threshold);
        tap::take_events(&root);
        for s in spans {
            let p = &prims[s.prim as usize];
            let ea = subunits::along(p, ray, s.ta);
            self.field_eval(s.prim, &ea);
            let eb = subunits::along(p, ray, s.tb);
            self.field_eval(s.prim, &eb);
            self.stages(s.ta, s.tb, (ea.f, ea.df), (eb.f, eb.df), tt);
        }
        tap::log_funits(self.logs_funits());
    }

    /// A function-unit call of the frame.
    pub fn funit(&mut self, op: FunitOp) {
        let sh = Arc::clone(&self.sh);
        let (unit, x) = match op {
            FunitOp::Recip(x) => (FunctionUnit::Recip, x),
            FunitOp::Sqrt(x) => (FunctionUnit::Sqrt, x),
            FunitOp::Atan2(y, _) => (FunctionUnit::Atan2, y),
        };
        let Some(i) = self.want(Target::Function(unit)) else {
            return;
        };
        // Only the field datapath's units have vectors (no other datapath calls one).
        if x.datapath() != sh.dp.field {
            return;
        }
        let c = &sh.cases[i];
        let root = sh.dp.root();
        tap::take_events(&root);
        let (stim, resp, cov) = match op {
            FunitOp::Recip(x) => {
                let r = Tap(x).recip();
                let cov = c.when("zero", x.raw() == 0)
                    | c.when("negative", x.raw() < 0)
                    | c.when("positive", x.raw() > 0);
                (vec![x.to_bits()], vec![r.bits()], cov)
            }
            FunitOp::Sqrt(x) => {
                let (r, q) = (Tap(x).sqrt(), x.rsqrt());
                let cov = c.when("not_positive", x.raw() <= 0) | c.when("positive", x.raw() > 0);
                (vec![x.to_bits()], vec![r.bits(), q.to_bits()], cov)
            }
            FunitOp::Atan2(y, x) => {
                let r = Tap(y).atan2(Tap(x));
                let (ys, xs) = (y.raw(), x.raw());
                let cov = c.when("origin", ys == 0 && xs == 0)
                    | c.when("quadrant1", xs >= 0 && ys >= 0 && (xs, ys) != (0, 0))
                    | c.when("quadrant2", xs < 0 && ys >= 0)
                    | c.when("quadrant3", xs < 0 && ys < 0)
                    | c.when("quadrant4", xs >= 0 && ys < 0);
                (vec![y.to_bits(), x.to_bits()], vec![r.bits()], cov)
            }
        };
        let ev = tap::take_events(&c.dps());
        let line = sh.line(i, cov | c.events(&ev), &stim, &resp, &[]);
        self.push(i, line);
    }

    /// One field evaluation of primitive `prim`.
    pub fn field_eval(&mut self, prim: u32, e: &FieldEval<Tap>) {
        let sh = Arc::clone(&self.sh);
        let kind = sh.prims[prim as usize].kind();
        let ev = tap::take_events(&sh.dp.root());
        let Some(i) = self.want(Target::Field(kind)) else {
            return;
        };
        let c = &sh.cases[i];
        let f = sh.shape.field;
        let mut stim = vec![u64::from(sh.slots[prim as usize])];
        stim.extend(e.x.map(|x| word(x.fx(), f)));
        stim.extend(e.d.map(|x| word(x.fx(), f)));
        let resp = [word(e.f.fx(), f), word(e.df.fx(), f)];
        let cov = c.events(&ev[..c.datapaths.len()])
            | c.when("zero_field", e.f.fx().raw() == 0)
            | c.when("positive_field", e.f.fx().raw() > 0)
            | c.when("negative_field", e.f.fx().raw() < 0);
        let line = sh.line(i, cov, &stim, &resp, &[]);
        self.push(i, line);
    }

    /// The polynomial stages on the piece `[a, b]` with end values `pa`, `pb`: the
    /// Bernstein conversion, then a split and the isolation of its control points.
    pub fn stages(&mut self, a: Tap, b: Tap, pa: (Tap, Tap), pb: (Tap, Tap), tt: Tap) {
        let c = self.bernstein(a, b, pa, pb, tt);
        self.split(c);
        self.isolate(c, a, b);
    }

    /// The Bernstein conversion's record; its control points.
    pub fn bernstein(
        &mut self,
        a: Tap,
        b: Tap,
        pa: (Tap, Tap),
        pb: (Tap, Tap),
        tt: Tap,
    ) -> [Tap; 4] {
        let sh = Arc::clone(&self.sh);
        let root = sh.dp.root();
        let w = |x: Tap| word(x.fx(), sh.shape.field);
        tap::take_events(&root);
        let c = subunits::bernstein(a, b, pa, pb, tt);
        let ev = tap::take_events(&root);
        if let Some(i) = self.want(Target::Stage(Stage::Bernstein)) {
            let cs = &sh.cases[i];
            let zero = a.zero_like();
            let above = c[0] >= zero;
            let below = !above && c[1] < zero && c[2] < zero && c[3] < zero;
            let cov = cs.events(&ev[..cs.datapaths.len()])
                | cs.when("starts_above", above)
                | cs.when("all_below", below)
                | cs.when("crossing", !above && !below);
            let stim = [a, b, pa.0, pa.1, pb.0, pb.1, tt].map(w);
            let line = sh.line(i, cov, &stim, &c.map(w), &[]);
            self.push(i, line);
        }
        c
    }

    /// A de Casteljau split's record.
    pub fn split(&mut self, c: [Tap; 4]) {
        let sh = Arc::clone(&self.sh);
        let Some(i) = self.want(Target::Stage(Stage::Split)) else {
            return;
        };
        let root = sh.dp.root();
        let w = |x: Tap| word(x.fx(), sh.shape.field);
        tap::take_events(&root);
        let (l, r) = subunits::split(c);
        let ev = tap::take_events(&root);
        let cs = &sh.cases[i];
        let resp = [l[1], l[2], l[3], r[1], r[2]].map(w);
        let line = sh.line(
            i,
            cs.events(&ev[..cs.datapaths.len()]),
            &c.map(w),
            &resp,
            &[],
        );
        self.push(i, line);
    }

    /// The root isolation's record.
    pub fn isolate(&mut self, c: [Tap; 4], a: Tap, b: Tap) {
        let sh = Arc::clone(&self.sh);
        let Some(i) = self.want(Target::Stage(Stage::Isolate)) else {
            return;
        };
        let root = sh.dp.root();
        let w = |x: Tap| word(x.fx(), sh.shape.field);
        tap::take_events(&root);
        let mut halvings = 0u64;
        let levels = sh.root_levels;
        let r = subunits::isolate(c, a, b, levels, &mut halvings, &mut |_| true);
        let ev = tap::take_events(&root);
        let cs = &sh.cases[i];
        let cov = cs.events(&ev[..cs.datapaths.len()])
            | cs.when("found", r.is_some())
            | cs.when("none", r.is_none())
            | cs.when("at_start", r.is_some_and(|r| r == a))
            | cs.when("budget_spent", halvings >= 16 * u64::from(levels.max(1)));
        let stim = [c[0], c[1], c[2], c[3], a, b].map(w);
        let resp = match r {
            Some(r) => [1, w(r), halvings],
            None => [0, 0, halvings],
        };
        let line = sh.line(i, cov, &stim, &resp, &[]);
        self.push(i, line);
    }

    /// A recorder of directed transactions: every target wanted whatever `--limit` left.
    pub fn directed(sh: Arc<Shared<'s>>) -> Self {
        let mut r = Self::new(sh, Vec::new());
        r.outs = None;
        r.directed = true;
        r
    }

    /// Every record so far, per target, in order (for the directed transactions).
    pub fn take_records(&mut self) -> Result<Vec<Vec<String>>, Error> {
        let n = self.sh.targets.len();
        let bufs = std::mem::replace(&mut self.bufs, (0..n).map(|_| PartBuf::default()).collect());
        bufs.into_iter()
            .map(|b| {
                let mut v = Vec::new();
                b.drain_into(&mut v).map(|()| v)
            })
            .collect()
    }
}

impl Probe<Tap> for Recorder<'_> {
    const UNITS: bool = true;
    const FRAME: bool = false;

    fn fork(&self) -> Self {
        tap::reset();
        tap::log_funits(self.logs_funits());
        let n = self.sh.targets.len();
        Self {
            sh: Arc::clone(&self.sh),
            part: self.sh.parts.fetch_add(1, Ordering::Relaxed) + 1,
            bufs: (0..n).map(|_| PartBuf::default()).collect(),
            outs: None,
            pixel: None,
            pending: Vec::new(),
            pending_origin: None,
            max_live: 0,
            max_spans: 0,
            error: None,
            directed: self.directed,
        }
    }

    fn join(&mut self, part: Self) {
        self.max_live = self.max_live.max(part.max_live);
        self.max_spans = self.max_spans.max(part.max_spans);
        if let Some(e) = part.error {
            self.error.get_or_insert(e);
        }
        for (i, b) in part.bufs.into_iter().enumerate() {
            if b.is_empty() {
                continue;
            }
            let r = match &mut self.outs {
                Some(outs) => sink::join(&mut outs[i], b, &self.sh.full[i]),
                None => {
                    // A part joined into a part: its records follow this one's.
                    let mut lines = Vec::new();
                    let r = b.drain_into(&mut lines);
                    for l in lines {
                        self.push(i, l);
                    }
                    r
                }
            };
            if let Err(e) = r {
                self.error.get_or_insert(e);
            }
        }
    }

    fn coefficient_transformer(&mut self, at: &ChildAt, input: &Coefs<Tap>, output: &Coefs<Tap>) {
        let sh = Arc::clone(&self.sh);
        let ev = tap::take_events(&[sh.dp.coef]);
        let Some(i) = self.want(Target::Unit(UnitId::CoefficientTransformer)) else {
            return;
        };
        if !sh.overlaps(at.rect) {
            return;
        }
        let f = sh.shape.coef;
        let mut stim = child_at(at);
        stim.extend(input.iter().map(|x| word(x.fx(), f)));
        let resp: Vec<u64> = output.iter().map(|x| word(x.fx(), f)).collect();
        let line = sh.line(i, sh.cases[i].events(&ev), &stim, &resp, &[]);
        self.push(i, line);
    }

    fn perturbation_max(
        &mut self,
        at: &ChildAt,
        test: EnvelopeTest,
        nodes: &[Coefs<Tap>],
        tree: &Tree,
        mask_in: u64,
        r: Tap,
        mask_out: u64,
    ) {
        let sh = Arc::clone(&self.sh);
        let ev = tap::take_events(&[sh.dp.coef, sh.dp.pert]);
        let Some(i) = self.want(Target::Unit(UnitId::PerturbationMax)) else {
            return;
        };
        if !sh.overlaps(at.rect) {
            return;
        }
        let c = &sh.cases[i];
        let n = nodes.len();
        let live = if n >= 64 { u64::MAX } else { (1u64 << n) - 1 } & !1;
        let dropped = mask_in & !mask_out & live;
        let with_parent = (1..n).any(|k| {
            let p = tree.parent[k] as usize;
            dropped >> k & 1 == 1 && p != 0 && dropped >> p & 1 == 1
        });
        let cov = c.events(&ev)
            | c.when("tight", test == EnvelopeTest::Tight)
            | c.when("paper", test == EnvelopeTest::Paper)
            | c.when("node_dropped", dropped != 0)
            | c.when("node_kept", mask_out & live != 0)
            | c.when("dead_node_in", !mask_in & live != 0)
            | c.when("dropped_with_parent", with_parent);
        let mut stim = child_at(at);
        stim.push(tight(test));
        let coefs: Vec<[Fx; 10]> = nodes.iter().map(|q| q.map(Tap::fx)).collect();
        tree_values(
            &mut stim,
            (&coefs, &tree.parent, mask_in),
            sh.shape.nodes,
            sh.shape.coef,
        );
        let resp = [word(r.fx(), sh.shape.pert), mask_out];
        let line = sh.line(i, cov, &stim, &resp, &[]);
        self.push(i, line);
    }

    fn envelope_tester(
        &mut self,
        at: &ChildAt,
        test: EnvelopeTest,
        base: &Coefs<Tap>,
        r: Tap,
        upper: Tap,
        outside: bool,
    ) {
        let sh = Arc::clone(&self.sh);
        let ev = tap::take_events(&[sh.dp.coef, sh.dp.pert]);
        let Some(i) = self.want(Target::Unit(UnitId::EnvelopeTester)) else {
            return;
        };
        if !sh.overlaps(at.rect) {
            return;
        }
        let c = &sh.cases[i];
        let negative = upper < upper.zero_like();
        let cov = c.events(&ev[..1])
            | c.when("tight", test == EnvelopeTest::Tight)
            | c.when("paper", test == EnvelopeTest::Paper)
            | c.when("outside", outside)
            | c.when("inside", !outside)
            | c.when("upper_negative", negative)
            | c.when("kept_by_r", negative && !outside);
        let f = sh.shape.coef;
        let mut stim = child_at(at);
        stim.extend(base.iter().map(|x| word(x.fx(), f)));
        stim.extend([word(r.fx(), sh.shape.pert), tight(test)]);
        let resp = [u64::from(outside), word(upper.fx(), f)];
        let line = sh.line(i, cov, &stim, &resp, &[]);
        self.push(i, line);
    }

    fn pixel_reached(&mut self, x: u32, y: u32) {
        tap::reset();
        let inside = self.sh.holds((x, y));
        self.pixel = Some(((x, y), inside));
        if inside
            && let (Some(o), Some(side)) = (self.pending_origin, self.sh.coherence_side)
            && (x / side * side, y / side * side) == o
        {
            if let Some(i) = self.sh.index(Target::Unit(UnitId::BinaryDepth)) {
                for l in std::mem::take(&mut self.pending) {
                    self.push(i, l);
                }
            }
            self.pending_origin = None;
        }
    }

    fn binary_depth(
        &mut self,
        at: (u32, u32),
        kind: SearchKind,
        shell: &BoxShell,
        search: &Searched<'_, Tap>,
    ) {
        let ev = tap::take_events(&[self.sh.dp.coef, self.sh.dp.pert]);
        let Some(i) = self.want(Target::Unit(UnitId::BinaryDepth)) else {
            return;
        };
        match kind {
            SearchKind::Tile => {
                let line = self.bdu_line(i, at, kind, shell, search, &ev);
                if self.pixel.is_some_and(|(_, inside)| inside) {
                    self.push(i, line);
                } else {
                    if self.pending_origin != Some(at) {
                        self.pending.clear();
                        self.pending_origin = Some(at);
                    }
                    self.pending.push(line);
                }
            }
            SearchKind::Pixel | SearchKind::Within => {
                if self.sh.holds(at) {
                    let line = self.bdu_line(i, at, kind, shell, search, &ev);
                    self.push(i, line);
                }
            }
        }
    }

    fn root_solver(
        &mut self,
        at: (u32, u32),
        ray: &RayR<Tap>,
        spans: &[Span<Tap>],
        hit: Option<Tap>,
        work: &RootWork,
    ) {
        self.max_spans = self.max_spans.max(spans.len() as u32);
        if self.sh.holds(at) && self.wants_any(Target::in_root_solver) {
            self.root_solve(at, ray, spans, hit, work);
        }
        tap::reset();
    }

    fn tile_work(&mut self, _level: u32, _tx: u32, _ty: u32, work: &TileWork) {
        self.max_live = self.max_live.max(work.live);
    }
}

/// The values that place a tile unit's transaction: the parent tile (`level`, `tx`,
/// `ty`) and the child (`i`, `j`), so a pipeline test bench can give each tile its own.
fn child_at(at: &ChildAt) -> Vec<u64> {
    vec![
        u64::from(at.level),
        u64::from(at.tx),
        u64::from(at.ty),
        plus(at.i),
        plus(at.j),
    ]
}
