//! The virtualized disk layout (thesis 3.2.2): nodes enter a queue breadth-first
//! until the page is full; the nodes that overflow are sorted into up to eight
//! child queues by octant of the queue's subspace node; queues are processed
//! depth-first (pushed highest child index first), and a queue that empties before
//! its page is full lets the next queue continue the same page. Each queue writes
//! one [`SubspaceLink`]; the links come out in depth-first order.
//!
//! Breadth-first order within a queue and child-index order across queues agree,
//! so every level's nodes are written in path-key order (a test checks it): the
//! layout reads each level of the hierarchy once, front to back.

use super::link::{cell_planes, child_cell, octant_below, SubspaceLink, NONE};
use crate::octree::{NodeStore, Octree, NIL};
use std::collections::VecDeque;

/// The result: the new node order and the links.
pub struct Layout {
    /// `order[new] = old` node index.
    pub order: Vec<u32>,
    pub links: Vec<SubspaceLink>,
}

/// A queue of the writer: nodes still to write (old indices, with depth and cell).
struct Queue {
    nodes: VecDeque<(u32, u32, [u32; 3])>,
    depth: u32,
    cell: [u32; 3],
    parent_link: u32,
    slot: usize,
}

/// Lays `tree` out in pages of `page_size` nodes.
pub fn layout(tree: &Octree, page_size: u32) -> Layout {
    assert!(page_size > 0);
    let n = tree.node_count();
    let mut order = Vec::with_capacity(n);
    let mut links: Vec<SubspaceLink> = Vec::new();
    if n == 0 {
        return Layout { order, links };
    }
    // Old index → (new index, parent old index, slot in parent).
    let mut new_index = vec![NONE; n];
    let mut parent_of = vec![(NONE, 0u32); n];
    let mut stack = vec![Queue {
        nodes: VecDeque::from([(0, 0, [0; 3])]),
        depth: 0,
        cell: [0; 3],
        parent_link: NONE,
        slot: 0,
    }];
    let mut fill = 0u32;
    while let Some(mut q) = stack.pop() {
        let (first, first_depth, _) = q.nodes[0];
        let (pold, pslot) = parent_of[first as usize];
        let li = links.len() as u32;
        links.push(SubspaceLink {
            subspace_depth: q.depth,
            subspace_planes: cell_planes(q.depth, q.cell).map(f32::to_bits),
            node_count: 0,
            start_node: order.len() as u32,
            start_node_parent: if pold == NONE { NONE } else { new_index[pold as usize] },
            start_node_parent_child_index: if pold == NONE { 0 } else { pslot },
            start_node_depth: first_depth,
            parent: q.parent_link,
            children: [NONE; 8],
            subspace_cell: q.cell,
        });
        if q.parent_link != NONE {
            links[q.parent_link as usize].children[q.slot] = li;
        }
        let mut count = 0;
        while let Some((old, depth, cell)) = q.nodes.pop_front() {
            new_index[old as usize] = order.len() as u32;
            order.push(old);
            count += 1;
            let t = tree.traversal(old);
            for slot in 0..8 {
                let ch = t.children[slot];
                if ch != NIL {
                    parent_of[ch as usize] = (old, slot as u32);
                    q.nodes.push_back((ch, depth + 1, child_cell(cell, slot)));
                }
            }
            fill += 1;
            if fill == page_size {
                fill = 0;
                break;
            }
        }
        links[li as usize].node_count = count;
        if !q.nodes.is_empty() {
            // Overflow: split by octant of this queue's subspace node.
            let mut kids: [VecDeque<(u32, u32, [u32; 3])>; 8] = Default::default();
            for node in q.nodes.drain(..) {
                kids[octant_below(q.depth, node.1, node.2)].push_back(node);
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
    debug_assert_eq!(order.len(), n);
    Layout { order, links }
}
