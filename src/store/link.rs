//! The SubspaceLink (thesis 3.2.2): one per writer queue, the record that lets
//! the loader find and page in a subspace of the octree. Nodes are stored as
//! they are used, so a link no longer drives building traversal data (3.2.3's
//! ParentNodeLinks): it names the page a subspace lives in, for selecting what
//! to load (frustum, depth, budget) and for page reference counts.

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

/// A SubspaceLink table inconsistent with itself or with the node array:
/// damage, as a checked file can only show it if its checksums were forged.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum LinkError {
    #[error("link {link} starts at node {start}, not within a page's padding after the previous link's end {expected}")]
    Gap { link: u32, start: u32, expected: u64 },
    #[error("link {0} covers nodes past the end of the node array")]
    PastEnd(u32),
    #[error("link {0}'s nodes straddle a page")]
    Straddles(u32),
    #[error("link 0 is not the root's")]
    NotRoot,
    #[error("link {0} names a parent that is not written before it")]
    ParentAfter(u32),
    #[error("link {link} names a child link {child} that is not its own")]
    Child { link: u32, child: u32 },
    #[error("link {0} has an impossible subspace")]
    Subspace(u32),
    #[error("link {0}'s start depth lies outside its subspace's depth and the tree's levels")]
    Depth(u32),
    #[error("link {0} is not among its parent's child links")]
    Orphan(u32),
    #[error("links cover {covered} nodes, the file holds {nodes}")]
    Coverage { covered: u64, nodes: u64 },
}

impl LinkError {
    /// The link at fault, where one is.
    pub fn link(&self) -> Option<u32> {
        use LinkError::*;
        match *self {
            PastEnd(l) | Straddles(l) | ParentAfter(l) | Subspace(l) | Depth(l) | Orphan(l) => Some(l),
            Gap { link, .. } | Child { link, .. } => Some(link),
            NotRoot => Some(0),
            Coverage { .. } => None,
        }
    }
}

/// Checks the link table's structure: node ranges in order, each inside one
/// page and the node array, separated by no more than a page's padding; the
/// root first; parents before children, every child link naming its parent
/// back and every parent listing its children, so the links form one tree that
/// a selection from the root reaches whole; start depths within the tree's
/// `levels`, so a full load selects every link; and together they cover every
/// node.
pub fn check_links(
    links: &[SubspaceLink],
    node_count: u64,
    slots: u64,
    page_size: u32,
    levels: u32,
) -> Result<(), LinkError> {
    let ps = page_size as u64;
    let mut next = 0u64;
    let mut covered = 0u64;
    for (i, l) in links.iter().enumerate() {
        let i = i as u32;
        let (start, end) = (l.start_node as u64, l.start_node as u64 + l.node_count as u64);
        // Padding fills at most the end of a page: a link starts where the
        // previous one ended or at the next page boundary.
        if start < next || (start != next && start != next.next_multiple_of(ps)) {
            return Err(LinkError::Gap { link: i, start: l.start_node, expected: next });
        }
        if l.node_count == 0 || end > slots {
            return Err(LinkError::PastEnd(i));
        }
        if start / ps != (end - 1) / ps {
            return Err(LinkError::Straddles(i));
        }
        next = end;
        covered += l.node_count as u64;
        if i == 0 {
            if l.parent != NONE || l.start_node_parent != NONE {
                return Err(LinkError::NotRoot);
            }
        } else if l.parent >= i || l.start_node_parent >= l.start_node || l.start_node_parent_child_index > 7
        {
            return Err(LinkError::ParentAfter(i));
        } else if !links[l.parent as usize].children.contains(&i) {
            return Err(LinkError::Orphan(i));
        }
        if l.start_node_depth < l.subspace_depth || l.start_node_depth > levels {
            return Err(LinkError::Depth(i));
        }
        for &c in l.children.iter().filter(|&&c| c != NONE) {
            if c <= i || c as usize >= links.len() || links[c as usize].parent != i {
                return Err(LinkError::Child { link: i, child: c });
            }
        }
        if l.subspace_depth > crate::util::morton::MAX_LEVELS
            || l.subspace_cell.iter().any(|&c| (c as u64) >> l.subspace_depth != 0)
        {
            return Err(LinkError::Subspace(i));
        }
    }
    if covered != node_count {
        return Err(LinkError::Coverage { covered, nodes: node_count });
    }
    Ok(())
}
