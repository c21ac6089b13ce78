//! The virtualized disk layout (thesis 3.2.2): nodes enter a queue breadth-first
//! until the page is full; the nodes that overflow are sorted into up to eight
//! child queues by octant of the queue's subspace node; queues are processed
//! depth-first (pushed highest child index first), and a queue that empties before
//! its page is full lets the next queue continue the same page. Each queue writes
//! one [`SubspaceLink`]; the links come out in depth-first order.
//!
//! One rule is added so that a node's children are stored together and one
//! page-table look-up finds them all: **a sibling group (the children of one
//! node) never straddles a page.** Siblings enter a queue together, so a queue
//! moves a group at a time; a page is full when the next group does not fit,
//! and its last slots (at most 7) are padding. A group whose parent is deeper
//! than the queue's subspace node lies in one octant, so an overflow moves it
//! whole. The one group that spans octants, the children of the subspace node,
//! is always the queue's first group (its parent is written by the queue above,
//! or is the root), and a queue whose first group does not fit in what is left
//! of the page starts on a fresh page. So a page holds at least the root and its
//! children: [`MIN_PAGE_SIZE`].
//!
//! Breadth-first order within a queue and child-index order across queues agree,
//! so every level's nodes are written in path-key order. The layout therefore
//! reads each level of the hierarchy once, front to back ([`LevelSource`]), and
//! writes nodes as it goes: a large model is laid out from per-level streams on
//! disk without the hierarchy in memory (thesis 5.1's incremental writing).

use super::link::{SubspaceLink, NONE};
use crate::geom::{cell_planes, child_cell, octant_below};
use crate::octree::{Attributes, Descriptor, Octree};
use std::collections::VecDeque;

/// The smallest page: the root and its eight children, which share a page.
pub const MIN_PAGE_SIZE: u32 = 9;

/// The largest page, in nodes: a page is read, checked and paged in whole, so
/// 2^20 nodes (12 MiB) is already coarse for a streaming budget, and the page
/// pools reserve whole pages, so a file claiming 2^31 would ask for tens of GB.
pub const MAX_PAGE_SIZE: u32 = 1 << 20;

/// Why a hierarchy could not be laid out.
#[derive(Debug, thiserror::Error)]
pub enum LayoutError {
    #[error("a page of {0} nodes cannot hold a node and its eight children (at least {MIN_PAGE_SIZE})")]
    SmallPages(u32),
    #[error("a page of {0} nodes is larger than the page store takes (at most {MAX_PAGE_SIZE})")]
    LargePages(u32),
    #[error("level {0} holds fewer nodes than the level above names")]
    Exhausted(u32),
    #[error("level {depth} is not in path-key order (found {found:#x}, expected {expected:#x})")]
    KeyOrder { depth: u32, found: u64, expected: u64 },
    #[error("more than 2³² nodes")]
    TooManyNodes,
    #[error("the hierarchy holds {found} nodes, its level counts say {declared}")]
    Count { found: u64, declared: u64 },
    #[error("cannot read level {depth} of the hierarchy")]
    Read {
        depth: u32,
        #[source]
        source: std::io::Error,
    },
}

/// A node as the layout reads it: its descriptor (children not yet placed:
/// `first_child` is set by whoever stores the pages) and attributes.
pub type NodeData = (Descriptor, Attributes);

/// The hierarchy as per-level streams: `next(depth)` yields that level's nodes
/// in path-key order, one at a time, each exactly once.
pub trait LevelSource {
    /// The next node at `depth`, with the path key it was stored under if the
    /// source knows it (checked against the cell the layout expects).
    fn next(&mut self, depth: u32) -> Result<(NodeData, Option<u64>), LayoutError>;
}

/// One slot of the node array, as the layout fills it in file order.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Slot {
    /// A node, with its parent's index ([`NONE`] for the root) and whether it
    /// is its parent's first child (the one the parent's descriptor names).
    Node { parent: u32, first: bool, node: NodeData },
    /// An unused slot at the end of a page (a zero descriptor: a leaf nothing names).
    Padding,
}

/// A node still to write: its depth and cell, its parent's new index and its
/// child index there, and whether it is the parent's first child.
#[derive(Clone, Copy)]
struct Pending {
    depth: u32,
    cell: [u32; 3],
    parent: u32,
    slot: u8,
    first: bool,
}

struct Queue {
    nodes: VecDeque<Pending>,
    depth: u32,
    cell: [u32; 3],
    parent_link: u32,
    slot: usize,
}

/// Entries at the front of `nodes` that share the front one's parent: the next
/// sibling group (siblings are pushed together, so they are adjacent).
fn group_len(nodes: &VecDeque<Pending>) -> u32 {
    nodes.front().map_or(0, |f| nodes.iter().take(8).take_while(|n| n.parent == f.parent).count() as u32)
}

/// Lays the hierarchy of `src` out in pages of `page_size` nodes, calling `emit`
/// with each slot in file order; returns the links. The error is `emit`'s, or
/// the layout's own converted into it.
pub fn layout_stream<S: LevelSource, E: From<LayoutError>>(
    src: &mut S,
    page_size: u32,
    mut emit: impl FnMut(Slot) -> Result<(), E>,
) -> Result<Vec<SubspaceLink>, E> {
    if page_size < MIN_PAGE_SIZE {
        return Err(LayoutError::SmallPages(page_size).into());
    }
    let mut links: Vec<SubspaceLink> = Vec::new();
    let root = Pending { depth: 0, cell: [0; 3], parent: NONE, slot: 0, first: true };
    let mut stack =
        vec![Queue { nodes: VecDeque::from([root]), depth: 0, cell: [0; 3], parent_link: NONE, slot: 0 }];
    let mut next_index = 0u32;
    let mut fill = 0u32;
    // Ends the current page with padding.
    fn pad<E: From<LayoutError>>(
        emit: &mut impl FnMut(Slot) -> Result<(), E>,
        page_size: u32,
        fill: &mut u32,
        next_index: &mut u32,
    ) -> Result<(), E> {
        for _ in *fill..page_size {
            emit(Slot::Padding)?;
        }
        *next_index = next_index.checked_add(page_size - *fill).ok_or(LayoutError::TooManyNodes)?;
        *fill = 0;
        Ok(())
    }
    while let Some(mut q) = stack.pop() {
        // The queue's first group (the subspace node's children, which span
        // its octants) goes in the queue's own page.
        if fill + group_len(&q.nodes) > page_size {
            pad(&mut emit, page_size, &mut fill, &mut next_index)?;
        }
        let first = q.nodes[0];
        let li = links.len() as u32;
        links.push(SubspaceLink {
            subspace_depth: q.depth,
            subspace_planes: cell_planes(q.depth, q.cell).map(f32::to_bits),
            node_count: 0,
            start_node: next_index,
            start_node_parent: first.parent,
            start_node_parent_child_index: if first.parent == NONE { 0 } else { first.slot as u32 },
            start_node_depth: first.depth,
            parent: q.parent_link,
            children: [NONE; 8],
            subspace_cell: q.cell,
        });
        if q.parent_link != NONE {
            links[q.parent_link as usize].children[q.slot] = li;
        }
        let mut count = 0;
        loop {
            let g = group_len(&q.nodes);
            if g == 0 {
                break;
            }
            if fill + g > page_size {
                // Full: the group moves on whole, the rest of the page is padding.
                pad(&mut emit, page_size, &mut fill, &mut next_index)?;
                break;
            }
            for _ in 0..g {
                let n = q.nodes.pop_front().expect("counted in the group");
                let ((desc, attrs), key) = src.next(n.depth)?;
                if let Some(k) = key {
                    let want = crate::util::morton::path_key(n.cell[0], n.cell[1], n.cell[2], n.depth);
                    if k != want {
                        return Err(LayoutError::KeyOrder { depth: n.depth, found: k, expected: want }.into());
                    }
                }
                let idx = next_index;
                next_index = next_index.checked_add(1).ok_or(LayoutError::TooManyNodes)?;
                emit(Slot::Node { parent: n.parent, first: n.first, node: (desc, attrs) })?;
                let mut first = true;
                for slot in 0..8u8 {
                    if desc.child_mask & (1 << slot) != 0 {
                        let cell = child_cell(n.cell, slot as usize);
                        let depth = n.depth + 1;
                        q.nodes.push_back(Pending { depth, cell, parent: idx, slot, first });
                        first = false;
                    }
                }
            }
            count += g;
            fill += g;
            if fill == page_size {
                fill = 0;
                break;
            }
        }
        links[li as usize].node_count = count;
        if !q.nodes.is_empty() {
            // Overflow: split by octant of this queue's subspace node.
            let mut kids: [VecDeque<Pending>; 8] = Default::default();
            for node in q.nodes.drain(..) {
                kids[octant_below(q.depth, node.depth, node.cell)].push_back(node);
            }
            for slot in (0..8).rev() {
                if !kids[slot].is_empty() {
                    stack.push(Queue {
                        nodes: std::mem::take(&mut kids[slot]),
                        depth: q.depth + 1,
                        cell: child_cell(q.cell, slot),
                        parent_link: li,
                        slot,
                    });
                }
            }
        }
    }
    Ok(links)
}

/// The layout of an in-memory octree.
pub struct Layout {
    /// `order[new] = old` node index, [`NONE`] for a padding slot.
    pub order: Vec<u32>,
    pub links: Vec<SubspaceLink>,
}

/// An in-memory octree read level by level: a breadth-first walk visiting
/// children by child index lists each level in path-key order, whatever order
/// the tree's nodes are stored in.
struct TreeLevels<'a> {
    tree: &'a Octree,
    levels: Vec<Vec<u32>>,
    next: Vec<usize>,
    /// Old index of each node the layout has read, in file order.
    order: Vec<u32>,
}

impl<'a> TreeLevels<'a> {
    fn new(tree: &'a Octree) -> Self {
        let mut levels = vec![if tree.nodes.is_empty() { vec![] } else { vec![0u32] }];
        loop {
            let below: Vec<u32> = levels
                .last()
                .unwrap()
                .iter()
                .flat_map(|&i| {
                    let n = tree.nodes[i as usize];
                    (0..8).filter(move |&s| n.has_child(s)).map(move |s| n.child(s))
                })
                .collect();
            if below.is_empty() {
                break;
            }
            levels.push(below);
        }
        let next = vec![0; levels.len()];
        TreeLevels { tree, levels, next, order: Vec::with_capacity(tree.slots()) }
    }
}

impl LevelSource for TreeLevels<'_> {
    fn next(&mut self, depth: u32) -> Result<(NodeData, Option<u64>), LayoutError> {
        let d = depth as usize;
        let i = *self.levels.get(d).and_then(|l| l.get(self.next[d])).ok_or(LayoutError::Exhausted(depth))?;
        self.next[d] += 1;
        // The layout asks for each node once, in file order.
        self.order.push(i);
        let mut desc = self.tree.nodes[i as usize];
        // A leaf's `first_child` is its shape data, kept.
        if !desc.is_leaf() {
            desc.first_child = 0;
        }
        Ok(((desc, self.tree.attrs[i as usize]), None))
    }
}

/// An in-memory octree as per-level streams.
pub fn tree_levels(tree: &Octree) -> impl LevelSource + '_ {
    TreeLevels::new(tree)
}

/// Lays `tree` out in pages of `page_size` nodes.
///
/// # Panics
/// If `page_size` is below [`MIN_PAGE_SIZE`]: an in-memory tree lays out
/// whatever its shape, so that is the only way this can fail.
pub fn layout(tree: &Octree, page_size: u32) -> Layout {
    if tree.nodes.is_empty() {
        return Layout { order: Vec::new(), links: Vec::new() };
    }
    let mut src = TreeLevels::new(tree);
    let mut slots = Vec::with_capacity(tree.slots());
    let links = layout_stream::<_, LayoutError>(&mut src, page_size, |s| {
        slots.push(matches!(s, Slot::Node { .. }));
        Ok(())
    })
    .unwrap_or_else(|e| panic!("laying out an in-memory octree: {e}"));
    let mut read = src.order.into_iter();
    let order =
        slots.into_iter().map(|node| if node { read.next().expect("one per node") } else { NONE }).collect();
    Layout { order, links }
}
