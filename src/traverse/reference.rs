//! An independent reference caster: f64 slab tests against every node cube at the
//! stop depth, the geometry computed from integer cell coordinates and the root
//! cube alone (not from the planes the traversals derive). Slow and obviously right;
//! the fast traversals are checked against it.

use crate::octree::NodeStore;
use glam::DVec3;

/// One candidate cell: node index and box. Cells are half-open, [lo, hi) on each
/// axis, except that cells on the root's high faces include them.
#[derive(Clone, Copy, Debug)]
struct Cell {
    node: u32,
    lo: DVec3,
    hi: DVec3,
    /// Per axis: `hi` is the root's high face, so the cell includes it.
    hi_closed: [bool; 3],
}

/// The cells a traversal stopping at `stop_depth` can return.
pub struct Reference {
    cells: Vec<Cell>,
    /// The root's size is a power of two and its corner a multiple of the leaf
    /// size, so f32 maps lattice planes to voxel space exactly and a ray lying
    /// in a plane has a decidable side.
    exact_planes: bool,
}

/// What the reference says about one ray.
#[derive(Clone, Debug)]
pub struct Verdict {
    /// Smallest entry distance over cells the ray passes through over a length
    /// greater than the tolerance ("solid" intersections); +∞ if none.
    pub first_solid: f64,
    /// Cells the ray touches (closed boxes, within the tolerance), with entry distance.
    pub touched: Vec<(u32, f64)>,
}

impl Verdict {
    /// Whether a traversal's answer is consistent with exact geometry up to `tol`:
    /// a miss only where no solid intersection exists; a hit only on a cell the ray
    /// touches, entered no later than the first solid intersection, at the distance
    /// the traversal reports.
    pub fn accepts(&self, node: u32, t: f32, tol: f64) -> bool {
        if node == super::Hit::MISS_NODE {
            return self.first_solid.is_infinite();
        }
        self.touched
            .iter()
            .any(|&(n, tn)| n == node && tn <= self.first_solid + tol && (t as f64 - tn).abs() <= tol)
    }
}

impl Reference {
    pub fn new<S: NodeStore + ?Sized>(store: &S, stop_depth: u32) -> Self {
        let mut cells = Vec::new();
        if store.is_empty() {
            return Reference { cells, exact_planes: true };
        }
        let cube = store.root_cube();
        let leaf = cube.size as f64 / (1u64 << store.levels()) as f64;
        let exact_planes = (cube.size as f64).log2().fract() == 0.0
            && cube.min.to_array().iter().all(|&m| (m as f64 / leaf).fract() == 0.0);
        let (min, size) = (cube.min.as_dvec3(), cube.size as f64);
        // (node, depth, cell, whether the cell stands in for a child that is
        // not resident, and so reports its parent `node`).
        let mut todo = vec![(0u32, 0u32, [0u64; 3], false)];
        while let Some((node, depth, c, stand_in)) = todo.pop() {
            let t = store.node(node);
            if stand_in || depth >= stop_depth || t.is_leaf() {
                let h = size / (1u64 << depth) as f64;
                let lo = min + DVec3::new(c[0] as f64, c[1] as f64, c[2] as f64) * h;
                let hi_closed = c.map(|ck| ck + 1 == 1u64 << depth);
                cells.push(Cell { node, lo, hi: lo + DVec3::splat(h), hi_closed });
                continue;
            }
            let resident = store.children_resident(t.first_child);
            for slot in (0..8).filter(|&s| t.has_child(s)) {
                // Thesis child index bit set = below the plane = lower half.
                let bit = |axis: usize| if slot & (4 >> axis) != 0 { 0 } else { 1 };
                let cell = [2 * c[0] + bit(0), 2 * c[1] + bit(1), 2 * c[2] + bit(2)];
                if resident {
                    todo.push((t.child(slot), depth + 1, cell, false));
                } else {
                    todo.push((node, depth + 1, cell, true));
                }
            }
        }
        Reference { cells, exact_planes }
    }

    pub fn cell_count(&self) -> usize {
        self.cells.len()
    }

    /// Intersects the ray with every cell.
    pub fn verdict(&self, origin: DVec3, dir: DVec3, tol: f64) -> Verdict {
        let mut first_solid = f64::INFINITY;
        let mut touched = Vec::new();
        for c in &self.cells {
            if let Some((tn, tf)) = slab(c.lo, c.hi, origin, dir, tol) {
                // A ray parallel to an axis lies in the cell's slab exactly when
                // lo ≤ o < hi, the convention that puts points of a splitting plane
                // in the cell above it. Within rounding distance of a face (but not
                // on it) the side is ambiguous in f32, so the cell is only touched.
                let in_slab = (0..3).all(|k| {
                    let (o, lo, hi) = (origin[k], c.lo[k], c.hi[k]);
                    if dir[k] != 0.0 || (self.exact_planes && o == lo) {
                        true
                    } else if self.exact_planes && o == hi {
                        c.hi_closed[k]
                    } else {
                        lo + tol < o && o < hi - tol
                    }
                });
                if tf - tn > tol && in_slab {
                    first_solid = first_solid.min(tn);
                }
                touched.push((c.node, tn));
            }
        }
        Verdict { first_solid, touched }
    }
}

/// Closed-box slab test grown by `tol`; returns the clipped range with t ≥ 0.
fn slab(lo: DVec3, hi: DVec3, o: DVec3, d: DVec3, tol: f64) -> Option<(f64, f64)> {
    let (mut t0, mut t1) = (0.0f64, f64::INFINITY);
    for k in 0..3 {
        if d[k] == 0.0 {
            if o[k] < lo[k] - tol || o[k] > hi[k] + tol {
                return None;
            }
        } else {
            let ta = (lo[k] - o[k]) / d[k];
            let tb = (hi[k] - o[k]) / d[k];
            t0 = t0.max(ta.min(tb));
            t1 = t1.min(ta.max(tb));
        }
    }
    (t0 <= t1 + tol).then_some((t0, t1))
}
