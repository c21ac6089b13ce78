//! The virtualized octree (thesis 3.2): the `.svo` file, the SubspaceLink disk
//! layout it writes, and the page store the renderer reads through a page
//! table, pages used as the file stores them.

pub mod error;
pub mod file;
pub mod layout;
pub mod link;
pub mod loader;
pub mod pages;
pub mod stream;

pub use error::SvoError;
pub use layout::{layout, Layout, LayoutError};
pub use link::{LinkError, SubspaceLink};
pub use loader::{Loader, Request, Step};
pub use pages::Snapshot;
pub use stream::Streamer;

use crate::octree::{Attributes, Descriptor, Octree};

/// `tree` renumbered into the SubspaceLink layout for pages of `page_size`
/// slots (padding slots included): what a full load of the file
/// `store::file::write(tree, _, page_size)` gives.
///
/// # Panics
/// If `page_size` is below [`layout::MIN_PAGE_SIZE`], as [`layout`](fn@layout) does.
pub fn relayout(tree: &Octree, page_size: u32) -> Octree {
    let l = layout(tree, page_size);
    let mut new_index = vec![link::NONE; tree.slots()];
    for (new, &old) in l.order.iter().enumerate() {
        if old != link::NONE {
            new_index[old as usize] = new as u32;
        }
    }
    let nodes = l
        .order
        .iter()
        .map(|&old| match old {
            link::NONE => Descriptor::default(),
            old => {
                let n = tree.nodes[old as usize];
                // A leaf's `first_child` is its shape data, kept.
                let first = if n.is_leaf() { n.first_child } else { new_index[n.first_child as usize] };
                Descriptor { first_child: first, ..n }
            }
        })
        .collect();
    let attrs = l
        .order
        .iter()
        .map(|&old| if old == link::NONE { Attributes::default() } else { tree.attrs[old as usize] })
        .collect();
    Octree {
        root: tree.root,
        levels: tree.levels,
        nodes,
        attrs,
        nodes_per_level: tree.nodes_per_level.clone(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geom::RootCube;
    use crate::render::{trace_frame, Camera, Frame, Targets};
    use crate::traverse::testing::{random_tree, Rng};
    use crate::traverse::Algo;
    use crate::util::morton;
    use glam::Vec3;

    fn sample(levels: u32, blocks: usize) -> Octree {
        let mut rng = Rng(11);
        random_tree(&mut rng, RootCube { min: Vec3::new(-1.0, 0.0, 0.5), size: 3.0 }, levels, blocks, 3)
    }

    /// The layout's claims, checked on every page size from the smallest: each
    /// node once, in one link; every sibling group in one page and in one run;
    /// links in one page each, with no more than a page's padding between
    /// them; every level in path-key order.
    #[test]
    fn layout_keeps_groups_and_queues_in_pages_and_levels_in_key_order() {
        for t in [
            sample(7, 40),
            sample(5, 200),
            random_tree(&mut Rng(3), RootCube { min: Vec3::ZERO, size: 1.0 }, 9, 8, 1),
        ] {
            for &ps in &[layout::MIN_PAGE_SIZE, 16, 17, 64, 500, 100_000] {
                let l = layout(&t, ps);
                let re = relayout(&t, ps);
                let mut seen = vec![false; t.slots()];
                for &o in l.order.iter().filter(|&&o| o != link::NONE) {
                    assert!(!std::mem::replace(&mut seen[o as usize], true), "each node once");
                }
                assert!(seen.iter().all(|&s| s));
                let padding = l.order.iter().filter(|&&o| o == link::NONE).count();
                let pages = l.order.len().div_ceil(ps as usize);
                assert!(padding <= 7 * pages, "{padding} padding slots in {pages} pages");
                link::check_links(&l.links, t.node_count(), l.order.len() as u64, ps, t.levels).unwrap();
                for (i, link) in l.links.iter().enumerate() {
                    let r = link.nodes();
                    assert_eq!(r.start / ps, (r.end - 1) / ps, "link {i} straddles pages at page size {ps}");
                    assert!(r.clone().all(|n| l.order[n as usize] != link::NONE), "links hold no padding");
                    for c in link.children.iter().filter(|&&c| c != link::NONE) {
                        assert_eq!(l.links[*c as usize].parent, i as u32);
                        assert!(*c as usize > i, "depth-first: children after parents");
                    }
                }
                // Siblings: one run of indices, in one page, after their parent.
                for (i, n) in re.nodes.iter().enumerate().filter(|(_, n)| !n.is_leaf()) {
                    let (f, k) = (n.first_child, n.child_count());
                    assert!(f as usize > i);
                    assert_eq!(f / ps, (f + k - 1) / ps, "node {i}'s children straddle pages at {ps}");
                    let old = l.order[i] as usize;
                    let o = t.nodes[old];
                    for slot in (0..8).filter(|&s| o.has_child(s)) {
                        assert_eq!(l.order[n.child(slot) as usize], o.child(slot), "child {slot} of {i}");
                    }
                }
                // Every level is written in path-key order.
                let cells = t.cells();
                let mut last = vec![None::<u64>; t.levels as usize + 1];
                for &o in l.order.iter().filter(|&&o| o != link::NONE) {
                    let (d, c) = cells[o as usize];
                    let key = morton::encode(c[0], c[1], c[2]) ^ (u64::MAX >> (64 - 3 * d.max(1)));
                    if let Some(prev) = last[d as usize] {
                        assert!(key > prev, "level {d} out of key order at page size {ps}");
                    }
                    last[d as usize] = Some(key);
                }
            }
        }
    }

    #[test]
    fn pages_smaller_than_a_node_and_its_children_are_refused() {
        let t = sample(4, 5);
        let dir = tempfile::tempdir().unwrap();
        let e = file::write(&t, &dir.path().join("t.svo"), 8).unwrap_err();
        let e = format!("{e}: {}", std::error::Error::source(&e).expect("the layout's error"));
        assert!(e.contains("cannot hold a node and its eight children"), "{e}");
    }

    /// A file the page store would refuse to read is never written.
    #[test]
    fn pages_larger_than_the_page_store_takes_are_refused() {
        let t = sample(4, 5);
        let dir = tempfile::tempdir().unwrap();
        let e = file::write(&t, &dir.path().join("t.svo"), layout::MAX_PAGE_SIZE * 2).unwrap_err();
        let e = format!("{e}: {}", std::error::Error::source(&e).expect("the layout's error"));
        assert!(e.contains("larger than the page store takes"), "{e}");
        assert!(!dir.path().join("t.svo").exists());
        file::write(&t, &dir.path().join("t.svo"), layout::MAX_PAGE_SIZE).unwrap();
    }

    #[test]
    #[cfg_attr(miri, ignore = "renders over rayon (Stacked Borrows fails crossbeam-epoch); slow")]
    fn full_load_equals_the_in_memory_octree_and_renders_the_same() {
        let t = sample(6, 30);
        let dir = tempfile::tempdir().unwrap();
        for &ps in &[16u32, 64, 4096] {
            let p = dir.path().join("t.svo");
            file::write(&t, &p, ps).unwrap();
            let loaded = file::read(&p).unwrap();
            let re = relayout(&t, ps);
            assert_eq!(loaded.nodes, re.nodes);
            assert_eq!(loaded.attrs, re.attrs);
            let store = Loader::open_full(&p).unwrap();
            let snap = store.snapshot();
            // Same pictures: identical after renumbering, and byte-identical to
            // the relaid-out in-memory octree and the page store.
            let order = layout(&t, ps).order;
            for cam in [
                Camera::framing(&t.root, 64, 48),
                Camera::new(t.root.center(), Vec3::ZERO, Vec3::Y, 70.0, 40, 30),
            ] {
                let (mut a, mut b, mut c, mut d) =
                    (Frame::default(), Frame::default(), Frame::default(), Frame::default());
                trace_frame(Algo::Scalar, &t, &cam, t.levels, Targets::default(), &mut a);
                trace_frame(Algo::Scalar, &loaded, &cam, t.levels, Targets::default(), &mut b);
                trace_frame(Algo::Scalar, &re, &cam, t.levels, Targets::default(), &mut c);
                trace_frame(Algo::Scalar, &*snap, &cam, t.levels, Targets::default(), &mut d);
                assert_eq!(b.index, c.index);
                assert_eq!(b.depth, c.depth);
                assert_eq!(b.index, d.index);
                let mapped: Vec<u32> =
                    b.index.iter().map(|&i| if i == u32::MAX { i } else { order[i as usize] }).collect();
                assert_eq!(mapped, a.index);
                assert_eq!(a.depth, b.depth);
                assert!(a.hit_pixels() > 0);
            }
        }
    }

    type Snap = std::sync::Arc<pages::Snapshot>;

    /// A sample tree, and a full and a partial snapshot of it from a file of
    /// 16-node pages (only the root's page resident in the partial one: most
    /// indices are in pages not loaded), with the folder holding the file.
    fn sample_stores() -> (Octree, Snap, Snap, tempfile::TempDir) {
        let t = sample(5, 10);
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("t.svo");
        file::write(&t, &p, 16).unwrap();
        let full = Loader::open_full(&p).unwrap().snapshot();
        let partial = Loader::open(&p, Some(3 * pages::page_bytes(16))).unwrap().snapshot();
        (t, full, partial, dir)
    }

    /// A prefetch hint is only a hint: for any index (resident, in a page not
    /// loaded, past the last node) it reads nothing and panics nowhere, and
    /// the nodes read after it are the same.
    #[test]
    fn prefetching_any_index_changes_nothing() {
        use crate::octree::NodeStore;
        let (t, full, partial, _dir) = sample_stores();
        let n = t.node_count() as u32;
        for i in (0..n + 40).chain([u32::MAX - 1, u32::MAX]) {
            full.prefetch(i);
            partial.prefetch(i);
            t.prefetch(i);
        }
        let before: Vec<_> = (0..n).map(|i| full.node(i)).collect();
        for i in 0..n {
            full.prefetch(i);
            assert_eq!(full.node(i), before[i as usize]);
        }
    }

    /// Siblings read through one page look-up are the nodes their indices
    /// name, in the flat octree and in full and partly loaded snapshots.
    #[test]
    fn siblings_read_at_one_lookup_are_the_nodes_by_index() {
        use crate::octree::NodeStore;
        let (t, full, partial, _dir) = sample_stores();
        let stores: [&dyn NodeStore; 3] = [&t, &*full, &*partial];
        let mut checked = 0;
        for store in stores {
            for i in 0..t.node_count() as u32 {
                let d = t.node(i);
                if d.is_leaf() || !store.children_resident(d.first_child) {
                    continue;
                }
                let at = store.siblings_at(d.first_child);
                for k in 0..d.child_count() {
                    assert_eq!(store.sibling(at, k), store.node(d.first_child + k), "node {i}, child {k}");
                    checked += 1;
                }
            }
        }
        assert!(checked > 3 * 8, "only {checked} siblings checked");
    }

    #[test]
    fn damaged_link_tables_are_errors_not_panics() {
        let t = sample(5, 10);
        let l = layout(&t, 16);
        let (n, slots) = (t.node_count(), l.order.len() as u64);
        assert!(link::check_links(&l.links, n, slots, 16, t.levels).is_ok());
        let check = |f: &dyn Fn(&mut Vec<SubspaceLink>)| {
            let mut bad = l.links.clone();
            f(&mut bad);
            link::check_links(&bad, n, slots, 16, t.levels)
        };
        assert!(check(&|b| b[1].start_node_parent = 99_999).is_err());
        assert!(check(&|b| b[2].node_count += 1).is_err());
        assert!(check(&|b| b[1].subspace_cell[0] = 1 << 30).is_err());
        // A link that lists itself, or a link past the table, as its child.
        assert!(matches!(check(&|b| b[1].children[0] = 1), Err(LinkError::Child { link: 1, child: 1 })));
        assert!(check(&|b| b[0].children[3] = 1_000_000).is_err());
        // A start depth no full load selects, and a link its parent does not
        // list: both would be left out of every load, silently.
        assert!(matches!(check(&|b| b[1].start_node_depth += 1 << 27), Err(LinkError::Depth(1))));
        assert!(matches!(check(&|b| b[1].start_node_depth = t.levels + 1), Err(LinkError::Depth(1))));
        let orphan = |b: &mut Vec<SubspaceLink>| {
            let p = b[1].parent as usize;
            b[p].children.iter_mut().filter(|c| **c == 1).for_each(|c| *c = link::NONE);
        };
        assert!(matches!(check(&orphan), Err(LinkError::Orphan(1))));
        // One link spanning every page.
        assert!(check(&|b| {
            b[0].node_count = slots as u32;
            b.truncate(1)
        })
        .is_err());
    }
}
