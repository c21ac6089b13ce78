//! Node formats (thesis 3.1, with chapter 7's two cures for its memory: the same
//! hierarchy on disk and in memory, and compressed attributes).
//!
//! A node is 12 bytes, in two arrays, the same in the file and at run time:
//!
//! * a [`Descriptor`] (8 bytes), what the traversals read: the index of the
//!   node's first child and its child mask. Children are stored together, in
//!   child-index order, so child `k` is `first_child + popcount(mask below k)`
//!   (ESVO's child descriptor, Laine & Karras 2010). No centre planes: every
//!   traversal derives them on its stack ([`crate::geom::child_planes`]). The
//!   descriptor also holds the node's normal as a 16-bit octahedral code, so
//!   that a leaf's shape test (issue 11: a slab along the node's own normal)
//!   finds normal and shape in one 8-byte record; a leaf has no children, and
//!   its `first_child` bytes are left for that shape data.
//! * [`Attributes`] (4 bytes), what only shading reads: the RGB8 colour.
//!
//! The builder averages colours and float normals ([`BuildNode`]) and quantises
//! once, at the end.

use crate::geom::{oct_decode, oct_encode, RootCube};
use crate::geom::{ParentSlab, Slab, FLAG_SLAB};
use bytemuck::{Pod, Zeroable};
use glam::Vec3;

/// What the traversals read of a node (8 bytes; the file stores it as is,
/// little-endian).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Pod, Zeroable)]
pub struct Descriptor {
    /// An inner node: the index of its first child; the others follow it. A
    /// leaf: its plane-leaf slab ([`crate::traverse::leaf::Slab`]) when
    /// `flags` says so, else zero.
    pub first_child: u32,
    /// Bit `k` set: child with thesis child index `k` exists.
    pub child_mask: u8,
    /// A leaf: [`crate::traverse::leaf::FLAG_SLAB`] when `first_child` holds
    /// a slab. Otherwise zero.
    pub flags: u8,
    /// The node's normal, octahedral ([`crate::geom::oct_encode`]).
    pub normal: u16,
}

impl Descriptor {
    /// A node without children in the tree (resident or not).
    #[inline(always)]
    pub fn is_leaf(&self) -> bool {
        self.child_mask == 0
    }

    /// Whether child `slot` exists.
    #[inline(always)]
    pub fn has_child(&self, slot: usize) -> bool {
        self.child_mask & (1 << slot) != 0
    }

    /// Index of child `slot` (which must exist): the first child plus the
    /// children stored before it.
    #[inline(always)]
    pub fn child(&self, slot: usize) -> u32 {
        self.first_child + RANK[self.child_mask as usize & ((1 << slot) - 1)] as u32
    }

    /// Number of children.
    #[inline(always)]
    pub fn child_count(&self) -> u32 {
        self.child_mask.count_ones()
    }

    pub fn normal_vec(&self) -> Vec3 {
        oct_decode(self.normal)
    }
}

/// Set bits of each byte: the baseline x86-64 target has no `popcnt`
/// instruction, and one load from a 256-byte table is cheaper than the bit
/// arithmetic `count_ones` becomes there.
static RANK: [u8; 256] = {
    let mut t = [0u8; 256];
    let mut i = 0;
    while i < 256 {
        t[i] = (i as u32).count_ones() as u8;
        i += 1;
    }
    t
};

/// What shading reads of a node (4 bytes).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Pod, Zeroable)]
pub struct Attributes {
    pub color: [u8; 3],
    /// A leaves' parent's [`ParentSlab`] `lo`; zero elsewhere.
    pub spare: u8,
}

/// Bytes one node takes, in the file and at run time.
pub const NODE_BYTES: u64 = (std::mem::size_of::<Descriptor>() + std::mem::size_of::<Attributes>()) as u64;

/// A node while the hierarchy is built: colour, float normal and child mask, so
/// that inner nodes average their children's normals before anything is
/// quantised; and a leaf's plane-leaf slab, [`BuildNode::NO_SLAB`] for none.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct BuildNode {
    pub color: [u8; 3],
    pub child_mask: u8,
    pub normal: [f32; 3],
    /// A leaf's slab bounds [lo, hi] ([`crate::traverse::leaf::Slab`]), or
    /// an inner node's [`ParentSlab`] as [lo, lo + thick]; lo > hi for none.
    pub slab: [i16; 2],
    /// `normal`'s stored code ([`oct_encode`], whose precise search is too
    /// dear to repeat: the parent slabs need every leaf's).
    pub code: u16,
    pub pad: u16,
}

impl BuildNode {
    /// The `slab` of a node without one.
    pub const NO_SLAB: [i16; 2] = [1, 0];

    /// A leaf from its voxel.
    pub fn leaf(color: [u8; 3], normal: [f32; 3], slab: Option<Slab>) -> BuildNode {
        let slab = slab.map_or(Self::NO_SLAB, |s| [s.lo, s.hi]);
        BuildNode::new(color, 0, normal, slab)
    }

    /// A node with its normal's code.
    pub fn new(color: [u8; 3], child_mask: u8, normal: [f32; 3], slab: [i16; 2]) -> BuildNode {
        BuildNode { color, child_mask, normal, slab, code: oct_encode(Vec3::from(normal)), pad: 0 }
    }

    /// The stored node, children not yet placed (an inner node's `first_child`
    /// zero; a leaf's holds its slab).
    pub fn quantise(&self) -> (Descriptor, Attributes) {
        let normal = self.code;
        let [lo, hi] = self.slab;
        let leaf = self.child_mask == 0;
        let (first_child, flags) =
            if leaf && lo <= hi { (Slab { lo, hi }.bits(), FLAG_SLAB) } else { (0, 0) };
        // An inner node's slab is a parent slab ([`ParentSlab`]), in `flags`
        // and the spare attribute byte.
        let (flags, spare) = if !leaf && lo <= hi {
            ParentSlab { lo: lo as i8, thick: (hi - lo) as u8 }.bits()
        } else {
            (flags, 0)
        };
        (
            Descriptor { first_child, child_mask: self.child_mask, flags, normal },
            Attributes { color: self.color, spare },
        )
    }
}

/// Read access to an octree's nodes by global node index, as every traversal and
/// the shader see them: the flat in-memory [`super::Octree`] and the page store
/// both implement it, so traversals are written once.
pub trait NodeStore: Sync {
    fn node(&self, index: u32) -> Descriptor;
    /// Whether the children of a node whose first child is `first_child` are
    /// in memory. Siblings are stored together and never straddle a page, so
    /// this is one page-table look-up; a traversal stops at a node whose
    /// children are not there (the deepest level that is, thesis 3.2.3).
    fn children_resident(&self, first_child: u32) -> bool;
    /// A hint that the descriptor and attributes of `index`, a node whose
    /// page is resident, will be read soon ([`crate::util::prefetch`]); it
    /// changes nothing else.
    #[inline(always)]
    fn prefetch(&self, _index: u32) {}
    /// Where the siblings from `first_child`, whose page is resident, lie,
    /// for [`NodeStore::sibling`]: they never straddle a page, so a
    /// traversal that reads several of them looks the page up once.
    #[inline(always)]
    fn siblings_at(&self, first_child: u32) -> usize {
        first_child as usize
    }
    /// The descriptor `offset` nodes after the first of the siblings at `at`
    /// ([`NodeStore::siblings_at`]): [`NodeStore::node`] of that index.
    #[inline(always)]
    fn sibling(&self, at: usize, offset: u32) -> Descriptor {
        self.node((at + offset as usize) as u32)
    }
    fn attributes(&self, index: u32) -> Attributes;
    fn root_cube(&self) -> RootCube;
    fn levels(&self) -> u32;
    fn is_empty(&self) -> bool;
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn node_sizes_are_as_documented() {
        assert_eq!(std::mem::size_of::<Descriptor>(), 8);
        assert_eq!(std::mem::size_of::<Attributes>(), 4);
        assert_eq!(NODE_BYTES, 12);
        assert_eq!(std::mem::size_of::<BuildNode>(), 24);
    }

    #[test]
    fn children_are_found_by_rank_in_the_mask() {
        for mask in 0..=255u8 {
            let d = Descriptor { first_child: 100, child_mask: mask, flags: 0, normal: 0 };
            let mut next = 100;
            for slot in 0..8 {
                if d.has_child(slot) {
                    assert_eq!(d.child(slot), next);
                    next += 1;
                }
            }
            assert_eq!(next - 100, d.child_count());
            assert_eq!(d.is_leaf(), mask == 0);
        }
    }
}
