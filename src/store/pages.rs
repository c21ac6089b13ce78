//! Virtual pages (thesis 3.2.1): node memory is a pool of fixed-size page slots,
//! and a page table maps a node's page to its slot:
//!
//! ```text
//! pageindex   = pagetable[nodeindex / pagesize]
//! nodepointer = base + pageindex·pagesize + nodeindex mod pagesize
//! ```
//!
//! Descriptors and attributes share the table and have their own base. A page
//! is read into a free slot as the file stores it and never written again while
//! it is resident: there is no traversal data to build or patch, so a published
//! [`Snapshot`] (table + pools) is immutable. A slot is reused only after every
//! snapshot whose table referenced it is gone.

use crate::geom::RootCube;
use crate::octree::{Attributes, Descriptor, NodeStore, NODE_BYTES};
use std::cell::UnsafeCell;
use std::sync::Arc;

/// A page table entry for a page that is not resident.
pub const NOT_LOADED: u32 = u32::MAX;

/// Bytes a resident page costs (descriptors and attributes).
pub fn page_bytes(page_size: u32) -> u64 {
    page_size as u64 * NODE_BYTES
}

/// Fixed-capacity node memory divided into page slots.
pub struct Pool<T> {
    cells: Box<[UnsafeCell<T>]>,
    page_size: usize,
}

// SAFETY: readers only read slots reachable from a published table; the single
// loader writes only slots no published table references (see module docs), so
// no slot is read and written at once.
unsafe impl<T: Send + Sync> Sync for Pool<T> {}
unsafe impl<T: Send> Send for Pool<T> {}

impl<T: Copy + bytemuck::Zeroable> Pool<T> {
    pub fn new(slots: usize, page_size: u32) -> Self {
        let n = slots * page_size as usize;
        // Zeroed memory is mapped lazily, so an unused budget costs no RSS.
        let b: Box<[T]> = bytemuck::zeroed_slice_box(n);
        // SAFETY: UnsafeCell<T> is repr(transparent) over T.
        let cells = unsafe { Box::from_raw(Box::into_raw(b) as *mut [UnsafeCell<T>]) };
        Pool { cells, page_size: page_size as usize }
    }

    #[inline(always)]
    pub(crate) fn get(&self, i: usize) -> &T {
        // SAFETY: see the Sync impl; `i` is in a slot of a published table.
        unsafe { &*self.cells[i].get() }
    }

    /// The first `len` elements of `slot`, to read a page into.
    ///
    /// # Safety
    /// The caller (the loader) guarantees the slot is unpublished (no table a
    /// reader may hold references it) and that no other reference into it exists.
    #[allow(clippy::mut_from_ref)]
    pub unsafe fn slot_mut_unpublished(&self, slot: usize, len: usize) -> &mut [T] {
        assert!(len <= self.page_size);
        let cells = &self.cells[slot * self.page_size..slot * self.page_size + len];
        // SAFETY: UnsafeCell<T> is repr(transparent) over T; exclusive by the
        // caller's guarantee.
        unsafe { std::slice::from_raw_parts_mut(UnsafeCell::raw_get(cells.as_ptr()), len) }
    }
}

/// Descriptor and attribute pools of one memory level.
pub struct Pools {
    pub nodes: Pool<Descriptor>,
    pub attrs: Pool<Attributes>,
    pub slots: usize,
}

/// What the renderer reads: an immutable page table over the pools.
pub struct Snapshot {
    pub table: Vec<u32>,
    pub pools: Arc<Pools>,
    pub shift: u32,
    pub root: RootCube,
    pub levels: u32,
    /// Node indices (nodes and padding slots).
    pub node_count: u64,
    pub page_size: u32,
    /// Pages with a slot in this table.
    pub pages_resident: usize,
    /// Publication counter.
    pub version: u64,
    /// The depth the loader is completing: renders stop there so that a
    /// finished load shows exactly the full load's picture at that depth.
    pub target_depth: u32,
}

impl Snapshot {
    #[inline(always)]
    fn address(&self, index: u32) -> usize {
        let slot = self.table[(index >> self.shift) as usize] as usize;
        (slot << self.shift) | (index & ((1 << self.shift) - 1)) as usize
    }

    /// Bytes of node data resident in this snapshot.
    pub fn resident_bytes(&self) -> u64 {
        self.pages_resident as u64 * page_bytes(self.page_size)
    }
}

impl NodeStore for Snapshot {
    #[inline(always)]
    fn node(&self, index: u32) -> Descriptor {
        *self.pools.nodes.get(self.address(index))
    }
    #[inline(always)]
    fn children_resident(&self, first_child: u32) -> bool {
        // Every page's descriptors were checked when it was read: a node's
        // children lie in one page of the table.
        self.table[(first_child >> self.shift) as usize] != NOT_LOADED
    }
    #[inline(always)]
    fn attributes(&self, index: u32) -> Attributes {
        *self.pools.attrs.get(self.address(index))
    }
    fn root_cube(&self) -> RootCube {
        self.root
    }
    fn levels(&self) -> u32 {
        self.levels
    }
    fn is_empty(&self) -> bool {
        self.node_count == 0 || self.table.first().is_none_or(|&s| s == NOT_LOADED)
    }
}
