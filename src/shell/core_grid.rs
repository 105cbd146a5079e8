//! A uniform grid over the primitives' cores, so that each support ball finds the cores it
//! meets among its neighbours instead of among every primitive ([`super::overlap`]).
//!
//! A one-axis sweep is `n²` once the scene is deep along the other axes (100 000 points
//! through a view pyramid: each x-window holds a sizeable fraction of all of them). Cells
//! of about one support radius make a query look at the cores within a few radii only.
//! Each core is filed once, in the cell of its centre, with its centre and radius beside
//! it (a query reads the cells it visits in order); a query widens its box by the largest
//! filed core radius. Cores wider than a cell are kept aside and checked by every query.

use glam::DVec3;

/// Cells per core at most in the whole grid.
const CELLS_PER_CORE: f64 = 4.0;

/// A core as filed: its index, centre and radius.
#[derive(Clone, Copy, Debug)]
pub struct Core {
    /// Its position in the `cores` slice given to [`CoreGrid::new`].
    pub index: u32,
    /// Centre of the core's ball, scene units.
    pub center: DVec3,
    /// Radius of the core's ball, scene units.
    pub radius: f64,
}

/// The cores filed by the cell of their centre.
pub struct CoreGrid {
    lo: DVec3,
    cell: f64,
    dims: [usize; 3],
    /// `cells + 1` offsets into `entries` (CSR).
    start: Vec<u32>,
    entries: Vec<Core>,
    /// The largest radius of a filed core.
    widest: f64,
    /// Cores wider than a cell, checked by every query.
    wide: Vec<Core>,
}

impl CoreGrid {
    /// A grid over `cores[k] = Some((centre, radius))` (`None`: not a core), with cells
    /// of about `cell` (raised so the grid has at most a few cells per core).
    pub fn new(cores: &[Option<(DVec3, f64)>], cell: f64) -> Self {
        let mut lo = DVec3::splat(f64::INFINITY);
        let mut hi = DVec3::splat(f64::NEG_INFINITY);
        let mut filed = 0usize;
        for &(c, _) in cores.iter().flatten() {
            lo = lo.min(c);
            hi = hi.max(c);
            filed += 1;
        }
        let ext = hi - lo;
        let limit = (filed as f64 * CELLS_PER_CORE).max(1.0);
        let ok = ext.is_finite() && cell.is_finite() && cell > 0.0;
        let mut h = if ok { cell } else { 1.0 };
        let cells_of = |h: f64| ext.to_array().map(|e| (e / h).floor() + 1.0);
        for _ in 0..64 {
            let d = cells_of(h);
            let total = d[0] * d[1] * d[2];
            if !ok || total <= limit {
                break;
            }
            h *= (total / limit).cbrt() * 1.01;
        }
        let dims = if ok {
            cells_of(h).map(|d| (d as usize).max(1))
        } else {
            [1, 1, 1]
        };
        let mut grid = Self {
            lo: if ok { lo } else { DVec3::ZERO },
            cell: h,
            dims,
            start: Vec::new(),
            entries: Vec::new(),
            widest: 0.0,
            wide: Vec::new(),
        };
        let ncells = dims[0] * dims[1] * dims[2];
        let mut count = vec![0u32; ncells + 1];
        let mut filed = Vec::with_capacity(filed);
        for (k, core) in cores.iter().enumerate() {
            let Some((center, radius)) = *core else {
                continue;
            };
            let core = Core {
                index: k as u32,
                center,
                radius,
            };
            // A NaN radius is wide too: every query checks it exactly.
            if radius.is_nan() || radius > h {
                grid.wide.push(core);
                continue;
            }
            grid.widest = grid.widest.max(radius);
            let cell = grid.cell_of(center);
            count[cell + 1] += 1;
            filed.push((cell, core));
        }
        for i in 0..ncells {
            count[i + 1] += count[i];
        }
        let mut fill = count.clone();
        let blank = Core {
            index: 0,
            center: DVec3::ZERO,
            radius: 0.0,
        };
        grid.entries = vec![blank; filed.len()];
        for &(cell, core) in &filed {
            grid.entries[fill[cell] as usize] = core;
            fill[cell] += 1;
        }
        grid.start = count;
        grid
    }

    /// The cell index along each axis (clamped to the grid) of `x`.
    fn index(&self, x: DVec3) -> [usize; 3] {
        let (x, o) = (x.to_array(), self.lo.to_array());
        [0, 1, 2].map(|i| {
            let t = ((x[i] - o[i]) / self.cell).floor();
            if t.is_nan() || t <= 0.0 {
                0
            } else {
                (t as usize).min(self.dims[i] - 1)
            }
        })
    }

    fn cell_of(&self, x: DVec3) -> usize {
        let [i, j, k] = self.index(x);
        (k * self.dims[1] + j) * self.dims[0] + i
    }

    /// Every core whose centre may lie within `r` plus its own radius of `c`, each once,
    /// in a fixed order (cells z, y, x outermost first, then the wide cores); `f` returns
    /// `false` to stop.
    pub fn near(&self, c: DVec3, r: f64, mut f: impl FnMut(&Core) -> bool) {
        // A little more than the ball, so rounding of the cell indices never loses a core
        // the exact distance test would take.
        let reach = r + self.widest;
        let pad = reach * 1e-9 + self.cell * 1e-9 + c.abs().max_element() * 1e-12;
        let (a, b) = (self.index(c - (reach + pad)), self.index(c + (reach + pad)));
        for z in a[2]..=b[2] {
            for y in a[1]..=b[1] {
                let row = (z * self.dims[1] + y) * self.dims[0];
                let (s, e) = (
                    self.start[row + a[0]] as usize,
                    self.start[row + b[0] + 1] as usize,
                );
                for core in &self.entries[s..e] {
                    if !f(core) {
                        return;
                    }
                }
            }
        }
        for core in &self.wide {
            if !f(core) {
                return;
            }
        }
    }
}
