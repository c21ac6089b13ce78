//! The sparse voxel octree (thesis 3.1): compact nodes (an 8-byte descriptor
//! the traversals read, 4 bytes of attributes the shader reads) in flat arrays
//! addressed by node index, children stored together, and the builder from leaf
//! voxels (or a mesh).

mod build;
mod node;

pub use build::{
    average, build_from_voxels, parent_level, parent_slab, parent_slab_of, ChunkedBuild, LevelSink,
};
pub use node::{Attributes, BuildNode, Descriptor, NodeStore, NODE_BYTES};

use crate::geom::RootCube;

/// An octree held whole in memory. Built from voxels, its nodes are in
/// breadth-first order (root = 0); read from a file, in the file's order (the
/// SubspaceLink layout, with its padding slots). Either way a node's children
/// are consecutive and ordered by child index.
#[derive(Clone, Debug)]
pub struct Octree {
    pub root: RootCube,
    /// Depth of the leaves; the voxel grid is `2^levels` cells on a side.
    pub levels: u32,
    /// Descriptors by node index (padding slots are zero: leaves nothing names).
    pub nodes: Vec<Descriptor>,
    /// Attributes by node index.
    pub attrs: Vec<Attributes>,
    /// Node count at each depth `0..=levels`.
    pub nodes_per_level: Vec<u64>,
}

impl Octree {
    /// Nodes in the tree (padding slots not counted).
    pub fn node_count(&self) -> u64 {
        self.nodes_per_level.iter().sum()
    }

    /// Node indices in use: the node count plus any padding slots.
    pub fn slots(&self) -> usize {
        self.nodes.len()
    }

    /// Bytes the octree occupies while rendering: every slot's descriptor and
    /// attributes, nothing else.
    pub fn runtime_bytes(&self) -> u64 {
        self.slots() as u64 * NODE_BYTES
    }

    /// Inner nodes holding a parent slab ([`crate::geom::ParentSlab`]).
    pub fn parent_slab_count(&self) -> u64 {
        (self.nodes.iter().zip(&self.attrs))
            .filter(|(d, a)| !d.is_leaf() && crate::geom::ParentSlab::from_bits(d.flags, a.spare).is_some())
            .count() as u64
    }
}

impl NodeStore for Octree {
    #[inline(always)]
    fn node(&self, index: u32) -> Descriptor {
        self.nodes[index as usize]
    }
    #[inline(always)]
    fn children_resident(&self, _first_child: u32) -> bool {
        true
    }
    #[inline(always)]
    fn prefetch(&self, index: u32) {
        if let (Some(n), Some(a)) = (self.nodes.get(index as usize), self.attrs.get(index as usize)) {
            crate::util::prefetch::prefetch(n as *const _);
            crate::util::prefetch::prefetch(a as *const _);
        }
    }
    #[inline(always)]
    fn attributes(&self, index: u32) -> Attributes {
        self.attrs[index as usize]
    }
    fn root_cube(&self) -> RootCube {
        self.root
    }
    fn levels(&self) -> u32 {
        self.levels
    }
    fn is_empty(&self) -> bool {
        self.nodes.is_empty()
    }
}
