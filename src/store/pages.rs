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
// loader writes only slots no table a reader may hold references (see module
// docs), so no slot is read and written at once, and both orders are
// synchronized: a slot is written before the table naming it is published
// (arc-swap's swap, release; readers load with acquire), and rewritten only
// after every snapshot naming it is released (`Loader::reclaim`: `Arc::get_mut`
// acquires each reader's release of its reference). Sync needs `T: Sync` for the
// shared reads and `T: Send` for the loader's writes from another thread.
unsafe impl<T: Send + Sync> Sync for Pool<T> {}
// SAFETY: the pool owns its Ts, so moving it moves them (what the auto trait
// would give its Box<[UnsafeCell<T>]>).
unsafe impl<T: Send> Send for Pool<T> {}

impl<T: Copy + bytemuck::Zeroable> Pool<T> {
    pub fn new(slots: usize, page_size: u32) -> Self {
        let n = slots * page_size as usize;
        // Zeroed memory is mapped lazily, so an unused budget costs no RSS.
        let b: Box<[T]> = bytemuck::zeroed_slice_box(n);
        // SAFETY: UnsafeCell<T> is repr(transparent) over T, so [UnsafeCell<T>]
        // of the same length has the layout of the [T] the box allocated, and
        // the cast keeps the length; the allocation changes owner, not type.
        let cells = unsafe { Box::from_raw(Box::into_raw(b) as *mut [UnsafeCell<T>]) };
        Pool { cells, page_size: page_size as usize }
    }

    /// Element `i`, for [`Snapshot`]: its callers read only the slots their
    /// table names, which the loader does not write while the table is held.
    #[inline(always)]
    pub(crate) fn get(&self, i: usize) -> &T {
        // SAFETY: see the Sync impl: `i` is in a slot of a table the caller
        // holds, so no `&mut` into it exists (the loader's borrows of a slot end
        // before the table naming it is published) or is made while the
        // returned reference, tied to that table's borrow, lives.
        unsafe { &*self.cells[i].get() }
    }

    /// A prefetch hint for element `i` (nothing past the pool): it makes no
    /// reference, so it is sound whatever the loader is doing to the slot.
    #[inline(always)]
    pub(crate) fn prefetch(&self, i: usize) {
        if let Some(cell) = self.cells.get(i) {
            crate::util::prefetch::prefetch(cell.get());
        }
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
        // SAFETY: UnsafeCell<T> is repr(transparent) over T, so the cells are
        // `len` contiguous Ts (in bounds: the indexing above checked); writing
        // through a shared borrow of them is what UnsafeCell allows; and the
        // `&mut` is exclusive by the caller's guarantee.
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
        self.address_in(self.table[(index >> self.shift) as usize], index)
    }

    /// Where node `index` lies in the pools if its page is in slot `slot`.
    #[inline(always)]
    fn address_in(&self, slot: u32, index: u32) -> usize {
        ((slot as usize) << self.shift) | (index & ((1 << self.shift) - 1)) as usize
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
    fn prefetch(&self, index: u32) {
        // A page not in this table gives an address past the pools (or in
        // another page's slot): a useless hint, never a read.
        let Some(&slot) = self.table.get((index >> self.shift) as usize) else {
            return;
        };
        let at = self.address_in(slot, index);
        self.pools.nodes.prefetch(at);
        self.pools.attrs.prefetch(at);
    }
    #[inline(always)]
    fn siblings_at(&self, first_child: u32) -> usize {
        self.address(first_child)
    }
    #[inline(always)]
    fn sibling(&self, at: usize, offset: u32) -> Descriptor {
        *self.pools.nodes.get(at + offset as usize)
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

#[cfg(test)]
mod tests {
    //! The pool's unsafe code at tiny sizes, for Miri too:
    //! `MIRIFLAGS=-Zmiri-disable-isolation cargo +nightly miri test --lib store::`.
    use super::*;
    use arc_swap::ArcSwap;

    fn fill(pool: &Pool<u64>, slot: usize, len: usize, tag: u64) {
        // SAFETY: the callers' slots are referenced by no published table.
        let s = unsafe { pool.slot_mut_unpublished(slot, len) };
        for (k, v) in s.iter_mut().enumerate() {
            *v = tag * 100 + k as u64;
        }
    }

    #[test]
    fn a_new_pool_reads_zeros_and_each_slot_reads_back_what_was_written_into_it() {
        let pool: Pool<u64> = Pool::new(3, 4);
        assert!((0..12).all(|i| *pool.get(i) == 0));
        // A short page (a file's last) fills the start of its slot only.
        for (slot, len) in [(0, 4), (2, 3), (1, 4)] {
            fill(&pool, slot, len, slot as u64 + 1);
        }
        let want = [100, 101, 102, 103, 200, 201, 202, 203, 300, 301, 302, 0];
        assert_eq!((0..12).map(|i| *pool.get(i)).collect::<Vec<_>>(), want);
        // A reference into one slot lives on while another slot is rewritten.
        let held = pool.get(5);
        fill(&pool, 0, 4, 9);
        assert_eq!(*held, 201);
        assert_eq!(*pool.get(3), 903);
    }

    #[test]
    #[should_panic]
    fn a_slot_is_no_longer_than_a_page() {
        let pool: Pool<u64> = Pool::new(2, 4);
        // SAFETY: nothing reads the pool.
        let _ = unsafe { pool.slot_mut_unpublished(0, 5) };
    }

    #[test]
    #[should_panic]
    fn there_is_no_slot_past_the_last() {
        let pool: Pool<u64> = Pool::new(2, 4);
        // SAFETY: nothing reads the pool.
        let _ = unsafe { pool.slot_mut_unpublished(2, 1) };
    }

    /// The protocol the loader follows, on a bare pool: a writer fills a free
    /// slot, publishes a table naming it, and reuses the slot of a table it
    /// replaced only once no reader holds that table; readers on other threads
    /// check every slot their table names while the writer rewrites others.
    #[test]
    fn readers_see_whole_published_slots_while_the_writer_refills_released_ones() {
        const SLOTS: usize = 4;
        const PAGE: usize = 3;
        // (slot, tag) pairs: slot `slot` holds `tag`'s values.
        let pool = Arc::new(Pool::<u64>::new(SLOTS, PAGE as u32));
        fill(&pool, 0, PAGE, 1);
        let published = Arc::new(ArcSwap::from_pointee(vec![(0usize, 1u64)]));
        let readers: Vec<_> = (0..2)
            .map(|r| {
                let (pool, published) = (pool.clone(), published.clone());
                std::thread::spawn(move || {
                    let mut seen = 0;
                    for _ in 0..20 {
                        // A counted reference, and arc-swap's uncounted guard.
                        let (full, guard) = if r == 0 {
                            (Some(published.load_full()), None)
                        } else {
                            (None, Some(published.load()))
                        };
                        let table: &[(usize, u64)] =
                            full.as_deref().or(guard.as_deref().map(|t| &**t)).unwrap();
                        for &(slot, tag) in table {
                            for k in 0..PAGE {
                                assert_eq!(*pool.get(slot * PAGE + k), tag * 100 + k as u64);
                            }
                        }
                        seen = seen.max(table[0].1);
                        std::thread::yield_now();
                    }
                    seen
                })
            })
            .collect();
        let mut free: Vec<usize> = (1..SLOTS).collect();
        // A replaced table (slot, tag pairs) and the slot it dropped, if any.
        type Retired = (Arc<Vec<(usize, u64)>>, Option<usize>);
        let mut retired: std::collections::VecDeque<Retired> = Default::default();
        let mut current = vec![(0usize, 1u64)];
        for tag in 2..30u64 {
            // Reclaim released tables' slots in order, as Loader::reclaim does:
            // every replaced table is retired, and a slot dropped from table k is
            // in tables before it too.
            while let Some((t, _)) = retired.front_mut() {
                if Arc::get_mut(t).is_none() {
                    break;
                }
                free.extend(retired.pop_front().unwrap().1);
            }
            let Some(slot) = free.pop() else {
                std::thread::yield_now();
                continue;
            };
            fill(&pool, slot, PAGE, tag);
            // The newest page first, the one before it second.
            let dropped = if current.len() == 2 { current.pop() } else { None };
            current.insert(0, (slot, tag));
            let old = published.swap(Arc::new(current.clone()));
            retired.push_back((old, dropped.map(|(slot, _)| slot)));
        }
        for r in readers {
            assert!(r.join().unwrap() >= 1);
        }
    }
}
