//! The octree's geometry conventions (thesis 2.1, figures 2.3 and 2.4), shared
//! by every stage: the root cube in world space and voxel space, the integer
//! cells of each depth and their centre planes, and the child-index bit
//! convention.
//!
//! * Voxel space maps the root cube to [−1, 1]³ (the thesis's matrix M); a node
//!   at depth d and integer cell c (each coordinate in 0..2^d) has its centre
//!   planes at −1 + (2c + 1)·2^−d, dyadic rationals that f32 holds exactly down
//!   to depth 23.
//! * A child's index has a bit set where the child lies *below* its parent's
//!   centre plane: x = 4, y = 2, z = 1. Child 7 is the lower corner, child 0
//!   the upper one.
//!
//! Like `util`, this module imports nothing else from the crate, so any stage
//! may use it.

use glam::Vec3;

/// The root node's cube in world space (thesis figure 2.3): the mesh's bounding
/// cube, edge `size`, lowest corner `min`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RootCube {
    pub min: Vec3,
    pub size: f32,
}

impl RootCube {
    pub fn max(&self) -> Vec3 {
        self.min + Vec3::splat(self.size)
    }
    pub fn center(&self) -> Vec3 {
        self.min + Vec3::splat(0.5 * self.size)
    }
    /// World → voxel space, the thesis's matrix M: (p − c)·2/E.
    #[inline(always)]
    pub fn to_voxel(&self, p: Vec3) -> Vec3 {
        (p - self.center()) * (2.0 / self.size)
    }
    /// Edge length of a node at `depth`, in world units.
    pub fn node_size(&self, depth: u32) -> f32 {
        self.size * (0.5f32).powi(depth as i32)
    }
}

/// `v` scaled to unit length whatever its magnitude: where its squared length
/// would underflow (a model at 1e-20) or overflow (at 1e20) f32, `v` is first
/// divided by its largest component. Like [`Vec3::normalize`] otherwise, so
/// ordinary vectors give the same bits; NaN for a zero or non-finite `v`.
pub fn unit(v: Vec3) -> Vec3 {
    if v.length_squared().is_normal() {
        return v.normalize();
    }
    (v / v.abs().max_element()).normalize()
}

/// [`unit`], or zero for a zero (or non-finite) `v`.
pub fn unit_or_zero(v: Vec3) -> Vec3 {
    let u = unit(v);
    if u.is_finite() {
        u
    } else {
        Vec3::ZERO
    }
}

/// The length of `v` without underflow or overflow on the way (see [`unit`]).
pub fn length(v: Vec3) -> f32 {
    let m = v.abs().max_element();
    if m == 0.0 || !m.is_finite() {
        return m;
    }
    m * (v / m).length()
}

/// Centre planes of cell `c` at `depth`, in voxel space ([−1, 1]³ root).
pub fn cell_planes(depth: u32, c: [u32; 3]) -> [f32; 3] {
    let scale = (0.5f32).powi(depth as i32);
    c.map(|ck| -1.0 + (2 * ck + 1) as f32 * scale)
}

/// Inverse of [`cell_planes`]: planes are dyadic, so this is exact.
pub fn planes_cell(depth: u32, planes: [f32; 3]) -> [u32; 3] {
    let n = (1u64 << depth) as f64;
    planes.map(|p| (((p as f64 + 1.0) * n - 1.0) * 0.5).round() as u32)
}

/// Cell of child `slot` of the node at cell `c` (child index bit set = lower half).
#[inline]
pub fn child_cell(c: [u32; 3], slot: usize) -> [u32; 3] {
    [
        2 * c[0] + ((slot & 4) == 0) as u32,
        2 * c[1] + ((slot & 2) == 0) as u32,
        2 * c[2] + ((slot & 1) == 0) as u32,
    ]
}

/// Child index, within the node at `parent_depth`, of the child whose subtree
/// holds the cell `cell` at `depth` (> `parent_depth`).
#[inline]
pub fn octant_below(parent_depth: u32, depth: u32, cell: [u32; 3]) -> usize {
    let shift = depth - parent_depth - 1;
    let bit = |k: usize| ((cell[k] >> shift) & 1 == 0) as usize;
    (bit(0) << 2) | (bit(1) << 1) | bit(2)
}

#[cfg(test)]
mod tests {
    #[test]
    fn unit_and_length_hold_at_any_scale() {
        use glam::Vec3;
        let v = Vec3::new(3.0, 4.0, 12.0);
        assert_eq!(super::unit(v), v.normalize(), "ordinary vectors: the same bits");
        for s in [1e-30f32, 1e-20, 1e-15, 1.0, 1e20, 1e30] {
            let u = super::unit(v * s);
            assert!((u - Vec3::new(3.0, 4.0, 12.0) / 13.0).length() < 1e-6, "{s}: {u}");
            let l = super::length(v * s);
            assert!((l / (13.0 * s) - 1.0).abs() < 1e-6, "{s}: {l}");
        }
        assert!(super::unit(Vec3::ZERO).is_nan());
        assert_eq!(super::unit_or_zero(Vec3::ZERO), Vec3::ZERO);
        assert_eq!(super::unit_or_zero(Vec3::new(1e-30, 0.0, 0.0) * 1e-10), Vec3::X);
    }

    use super::*;

    #[test]
    fn planes_and_cells_round_trip() {
        for d in [0u32, 1, 5, 12, 21] {
            for c in [[0u32, 0, 0], [(1 << d) - 1, 0, (1 << d) / 2]] {
                assert_eq!(planes_cell(d, cell_planes(d, c)), c);
            }
        }
        assert_eq!(cell_planes(1, [0, 1, 0]), [-0.5, 0.5, -0.5]);
        // Child 7 is the lower corner, as in TraversalNode::child.
        assert_eq!(child_cell([3, 3, 3], 7), [6, 6, 6]);
        assert_eq!(child_cell([3, 3, 3], 0), [7, 7, 7]);
        assert_eq!(octant_below(0, 3, [7, 0, 4]), 2);
    }
}
