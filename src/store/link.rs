//! The SubspaceLink (thesis 3.2.2): one per writer queue, the record that lets
//! the loader find, page in and link up a subspace of the octree.

use bytemuck::{Pod, Zeroable};

/// "No such link / node" in SubspaceLink fields.
pub const NONE: u32 = u32::MAX;

/// A SubspaceLink as stored on disk: the thesis's fields, plus the subspace's
/// integer cell (its planes are derived from it, exactly) so that membership tests
/// never compare floats.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Eq, Pod, Zeroable)]
pub struct SubspaceLink {
    /// Depth of the queue's subspace node.
    pub subspace_depth: u32,
    /// Centre planes of the subspace node, in voxel space (bit patterns of f32).
    pub subspace_planes: [u32; 3],
    /// Nodes written from this queue (at most one page's worth).
    pub node_count: u32,
    /// Index of the first node written.
    pub start_node: u32,
    /// Its parent's index ([`NONE`] for the root) and its child index in that parent.
    pub start_node_parent: u32,
    pub start_node_parent_child_index: u32,
    pub start_node_depth: u32,
    /// The link whose overflow created this one ([`NONE`] for the root's).
    pub parent: u32,
    /// The links created by this queue's overflow, by child index of the subspace node.
    pub children: [u32; 8],
    /// Integer cell of the subspace node at `subspace_depth`.
    pub subspace_cell: [u32; 3],
}

impl SubspaceLink {
    pub fn planes(&self) -> [f32; 3] {
        self.subspace_planes.map(f32::from_bits)
    }

    /// Whether the node at `depth`, cell `cell`, lies in this link's subspace.
    #[inline]
    pub fn contains(&self, depth: u32, cell: [u32; 3]) -> bool {
        depth >= self.subspace_depth && {
            let shift = depth - self.subspace_depth;
            (0..3).all(|k| cell[k] >> shift == self.subspace_cell[k])
        }
    }

    /// Node index range written from this queue.
    pub fn nodes(&self) -> std::ops::Range<u32> {
        self.start_node..self.start_node + self.node_count
    }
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

/// Cell of child `slot` of the node at cell `c` (thesis child index: bit set =
/// lower half).
#[inline]
pub fn child_cell(c: [u32; 3], slot: usize) -> [u32; 3] {
    [
        2 * c[0] + ((slot & 4) == 0) as u32,
        2 * c[1] + ((slot & 2) == 0) as u32,
        2 * c[2] + ((slot & 1) == 0) as u32,
    ]
}

/// Child index of the cell at `depth` (> `parent_depth`) within the ancestor at `parent_depth` + 1's parent.
#[inline]
pub fn octant_below(parent_depth: u32, depth: u32, cell: [u32; 3]) -> usize {
    let shift = depth - parent_depth - 1;
    let bit = |k: usize| ((cell[k] >> shift) & 1 == 0) as usize;
    (bit(0) << 2) | (bit(1) << 1) | bit(2)
}

#[cfg(test)]
mod tests {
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
