//! The octree hierarchy from leaf voxels (thesis 3.1): inner nodes hold the average
//! colour and normal of their children, averaged from the float normals; the
//! nodes are quantised once the hierarchy stands.

use super::{BuildNode, Descriptor, Octree};
use crate::geom::{
    child_cell, oct_decode_l1, ParentSlab, RootCube, PARENT_SLAB_MAX, PARENT_SLAB_STEPS, SLAB_STEPS,
};
use crate::mesh::Mesh;
use crate::voxelize::{self, Options, Voxel, VoxelizeError};
use glam::{DVec3, Vec3};

/// The average of child colours (rounded to nearest) and normals, the rule every
/// inner node follows. The normal is the normalised mean; where the children's
/// normals cancel (a thin sheet seen from both sides) the first child's normal is
/// kept, so that no node ever carries a zero normal.
pub fn average(children: &[BuildNode]) -> ([u8; 3], [f32; 3]) {
    let n = children.len() as u32;
    let mut c = [0u32; 3];
    let mut s = Vec3::ZERO;
    for ch in children {
        for (sum, &v) in c.iter_mut().zip(&ch.color) {
            *sum += v as u32;
        }
        s += Vec3::from(ch.normal);
    }
    let color = [((c[0] + n / 2) / n) as u8, ((c[1] + n / 2) / n) as u8, ((c[2] + n / 2) / n) as u8];
    let len = s.length();
    let normal = if len > 1e-6 * n as f32 { (s / len).to_array() } else { children[0].normal };
    (color, normal)
}

/// The level above `below` (sorted by path key): each parent groups the children
/// sharing `key >> 3`, with their average colour and normal and their child mask.
pub fn parent_level(below: &[(u64, BuildNode)]) -> Vec<(u64, BuildNode)> {
    let mut level = Vec::with_capacity(below.len() / 3 + 1);
    let mut i = 0;
    let mut group: Vec<BuildNode> = Vec::with_capacity(8);
    while i < below.len() {
        let parent = below[i].0 >> 3;
        group.clear();
        let mut mask = 0u8;
        while i < below.len() && below[i].0 >> 3 == parent {
            mask |= 1 << (below[i].0 & 7);
            group.push(below[i].1);
            i += 1;
        }
        let (color, normal) = average(&group);
        let mut node = BuildNode::new(color, mask, normal, BuildNode::NO_SLAB);
        // Only the leaves' parents: children are all leaves or none are.
        if group[0].child_mask == 0 {
            if let Some(p) = parent_slab(mask, &group, node.code) {
                node.slab = [p.lo as i16, p.lo as i16 + p.thick as i16];
            }
        }
        level.push((parent, node));
    }
    level
}

/// The slab along the parent's stored normal that holds every child leaf's
/// slab within its cube (a leaf without one, its whole cube), rounded
/// outwards to [`ParentSlab`]'s steps, if it is at most [`PARENT_SLAB_MAX`]
/// leaf edges thick. Each leaf's part of its slab is a convex polytope, so
/// its extent along the parent's normal is reached at a vertex: a cube corner
/// inside the slab or a crossing of a cube edge with one of its planes. In
/// units of the parent's half edge (one leaf edge), centred on the parent, so
/// the result holds at every depth. `children`: the leaves of `mask`, in slot
/// order; `normal` the parent's normal code.
pub fn parent_slab(mask: u8, children: &[BuildNode], normal: u16) -> Option<ParentSlab> {
    let slots = (0..8).filter(|&slot| mask & (1 << slot) != 0);
    parent_slab_of(slots.zip(children).map(|(slot, c)| (slot, c.code, c.slab)), normal)
}

/// [`parent_slab`] from the stored leaves (slot, normal code, slab [lo, hi],
/// lo > hi for none) and the parent's normal code.
pub fn parent_slab_of(
    leaves: impl Iterator<Item = (usize, u16, [i16; 2])>,
    normal: u16,
) -> Option<ParentSlab> {
    let np = oct_decode_l1(normal).as_dvec3();
    let max = PARENT_SLAB_MAX * np.length();
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for (slot, code, [a, b]) in leaves {
        // A set child-index bit is the lower half of that axis.
        let side = |bit: usize| if slot & bit != 0 { -0.5 } else { 0.5 };
        let centre = DVec3::new(side(4), side(2), side(1));
        let corner = |k: usize| {
            let s = |bit: usize| if k & bit != 0 { 0.5 } else { -0.5 };
            centre + DVec3::new(s(4), s(2), s(1))
        };
        // Each corner's place along the parent's normal and the leaf's.
        let v: [f64; 8] = std::array::from_fn(|k| np.dot(corner(k)));
        if a > b {
            v.iter().for_each(|&v| (lo, hi) = (lo.min(v), hi.max(v)));
        } else {
            let nc = oct_decode_l1(code).as_dvec3();
            let unit = 0.5 / SLAB_STEPS as f64;
            let (a, b) = (a as f64 * unit, b as f64 * unit);
            let s: [f64; 8] = std::array::from_fn(|k| nc.dot(corner(k) - centre));
            for k in 0..8 {
                if (a..=b).contains(&s[k]) {
                    (lo, hi) = (lo.min(v[k]), hi.max(v[k]));
                }
                for bit in [4usize, 2, 1] {
                    let j = k | bit;
                    if k & bit != 0 {
                        continue;
                    }
                    for bound in [a, b] {
                        if (s[k] - bound) * (s[j] - bound) < 0.0 {
                            let x = v[k] + (v[j] - v[k]) * ((bound - s[k]) / (s[j] - s[k]));
                            (lo, hi) = (lo.min(x), hi.max(x));
                        }
                    }
                }
            }
        }
        if hi - lo > max {
            return None;
        }
    }
    if lo > hi {
        return None;
    }
    let steps = PARENT_SLAB_STEPS as f64;
    let (lo, hi) = ((lo * steps).floor().max(-127.0), (hi * steps).ceil().min(127.0));
    Some(ParentSlab { lo: lo as i8, thick: (hi - lo) as u8 })
}

/// Where [`ChunkedBuild`] puts each finished node. At every depth the nodes
/// arrive in path-key order, each with its float normal (for averages still
/// to come) and child mask.
pub trait LevelSink {
    type Error;
    fn node(&mut self, depth: u32, key: u64, node: &BuildNode) -> Result<(), Self::Error>;
}

/// The hierarchy of [`build_from_voxels`], built from the voxelizer's chunks
/// (each a cube of cells, at any depth, visited in path-key order) without
/// holding more than one chunk's subtree: a chunk's levels below its cell are
/// finished at once; its root, and the nodes above, wait in one sibling group
/// per depth (at most eight nodes) until a node of another parent arrives.
#[derive(Debug)]
pub struct ChunkedBuild {
    levels: u32,
    pending: Vec<Vec<(u64, BuildNode)>>,
}

impl ChunkedBuild {
    pub fn new(levels: u32) -> ChunkedBuild {
        ChunkedBuild { levels, pending: vec![Vec::with_capacity(8); levels as usize + 1] }
    }

    /// Adds the chunk at `depth` whose leaves are `voxels` (sorted by key,
    /// unique, all in the chunk's cell, at least one), after every chunk
    /// before it in path-key order.
    pub fn add_chunk<S: LevelSink>(
        &mut self,
        depth: u32,
        voxels: &[Voxel],
        sink: &mut S,
    ) -> Result<(), S::Error> {
        // Every node waiting below `depth` lies in an earlier cell at
        // `depth`, so its group is complete; finishing it first keeps each
        // depth in key order.
        for d in (depth + 1..=self.levels).rev() {
            self.close(d, sink)?;
        }
        let mut level: Vec<(u64, BuildNode)> =
            voxels.iter().map(|v| (v.key, BuildNode::leaf(v.color, v.normal, v.slab))).collect();
        for d in (depth + 1..=self.levels).rev() {
            for (key, node) in &level {
                sink.node(d, *key, node)?;
            }
            level = parent_level(&level);
        }
        debug_assert_eq!(level.len(), 1, "a chunk has one root");
        let (key, node) = level[0];
        self.push(depth, key, node, sink)
    }

    /// Whether no chunk has been added (before [`ChunkedBuild::finish`]: a
    /// chunk's root waits until then, so some depth holds a node).
    pub fn is_empty(&self) -> bool {
        self.pending.iter().all(Vec::is_empty)
    }

    /// Finishes the nodes still waiting, the root last.
    pub fn finish<S: LevelSink>(mut self, sink: &mut S) -> Result<(), S::Error> {
        for d in (0..=self.levels).rev() {
            self.close(d, sink)?;
        }
        Ok(())
    }

    fn push<S: LevelSink>(
        &mut self,
        depth: u32,
        key: u64,
        node: BuildNode,
        sink: &mut S,
    ) -> Result<(), S::Error> {
        if self.pending[depth as usize].first().is_some_and(|f| f.0 >> 3 != key >> 3) {
            self.close(depth, sink)?;
        }
        self.pending[depth as usize].push((key, node));
        Ok(())
    }

    /// Hands the waiting group at `depth` to `sink` and its parent to the
    /// depth above.
    fn close<S: LevelSink>(&mut self, depth: u32, sink: &mut S) -> Result<(), S::Error> {
        let group = std::mem::take(&mut self.pending[depth as usize]);
        if group.is_empty() {
            return Ok(());
        }
        for (key, node) in &group {
            sink.node(depth, *key, node)?;
        }
        let parent = (depth > 0).then(|| parent_level(&group)[0]);
        self.pending[depth as usize] = group;
        self.pending[depth as usize].clear();
        match parent {
            Some((key, node)) => self.push(depth - 1, key, node, sink),
            None => Ok(()),
        }
    }
}

/// Nodes by depth, quantised as they arrive: the in-memory [`LevelSink`].
struct MemoryLevels {
    nodes: Vec<Vec<Descriptor>>,
    attrs: Vec<Vec<super::Attributes>>,
}

impl LevelSink for MemoryLevels {
    type Error = std::convert::Infallible;
    fn node(&mut self, depth: u32, _key: u64, node: &BuildNode) -> Result<(), Self::Error> {
        let (d, a) = node.quantise();
        self.nodes[depth as usize].push(d);
        self.attrs[depth as usize].push(a);
        Ok(())
    }
}

/// Builds the octree from leaf voxels sorted by key, keys unique. Nodes come out
/// breadth-first, each level sorted by path key, which puts every node's children
/// next to each other in child-index order.
///
/// # Panics
/// If the voxels are not sorted by key and unique (the voxelizer's output is).
pub fn build_from_voxels(root: RootCube, levels: u32, voxels: &[Voxel]) -> Octree {
    assert!(voxels.windows(2).all(|w| w[0].key < w[1].key), "voxels must be sorted by key and unique");
    if voxels.is_empty() {
        return Octree {
            root,
            levels,
            nodes: Vec::new(),
            attrs: Vec::new(),
            nodes_per_level: vec![0; levels as usize + 1],
        };
    }
    // Bottom-up: each level as (key, node); parents group children by key >> 3.
    let mut per_level: Vec<Vec<(u64, BuildNode)>> = Vec::with_capacity(levels as usize + 1);
    per_level.push(voxels.iter().map(|v| (v.key, BuildNode::leaf(v.color, v.normal, v.slab))).collect());
    for _ in 0..levels {
        let above = parent_level(per_level.last().unwrap());
        per_level.push(above);
    }
    per_level.reverse();
    let nodes_per_level: Vec<u64> = per_level.iter().map(|l| l.len() as u64).collect();
    let total: usize = per_level.iter().map(|l| l.len()).sum();
    let (mut nodes, mut attrs) = (Vec::with_capacity(total), Vec::with_capacity(total));
    for level in per_level {
        for (_, n) in level {
            let (d, a) = n.quantise();
            nodes.push(d);
            attrs.push(a);
        }
    }
    link_breadth_first(&mut nodes);
    Octree { root, levels, nodes, attrs, nodes_per_level }
}

/// Sets every inner node's first child in a breadth-first array, where each
/// level is in path-key order and so the children of consecutive nodes follow
/// one another.
fn link_breadth_first(nodes: &mut [Descriptor]) {
    let mut next = 1u32;
    for n in nodes.iter_mut() {
        if !n.is_leaf() {
            n.first_child = next;
            next += n.child_count();
        }
    }
}

impl Octree {
    /// Voxelizes `mesh` into an octree held in memory, in the root cube
    /// [`voxelize::root_cube`] gives it.
    pub fn from_mesh(mesh: &Mesh, opts: &Options) -> Result<Octree, VoxelizeError> {
        Self::from_mesh_within(mesh, opts, voxelize::CHUNK_RECORDS)
    }

    /// [`Octree::from_mesh`] with another chunk budget
    /// ([`voxelize::for_each_chunk_within`]), for tests of the cutting.
    #[doc(hidden)]
    pub fn from_mesh_within(mesh: &Mesh, opts: &Options, max_records: u64) -> Result<Octree, VoxelizeError> {
        // Chunk by chunk, so that memory is the tree's own 12 bytes a node and
        // one chunk's, not every leaf and level at once (issue 15, row 13).
        let l = opts.levels as usize + 1;
        let mut sink = MemoryLevels { nodes: vec![Vec::new(); l], attrs: vec![Vec::new(); l] };
        let mut build = ChunkedBuild::new(opts.levels);
        voxelize::for_each_chunk_within(mesh, opts, max_records, |depth, _, voxels| {
            build.add_chunk(depth, voxels, &mut sink)
        })
        .map_err(|e| match e {
            voxelize::ChunkError::Voxelize(v) => v,
            voxelize::ChunkError::Sink(never) => match never {},
        })?;
        let root = voxelize::root_cube(mesh);
        if build.is_empty() {
            return Ok(build_from_voxels(root, opts.levels, &[]));
        }
        let Ok(()) = build.finish(&mut sink);
        let nodes_per_level: Vec<u64> = sink.nodes.iter().map(|l| l.len() as u64).collect();
        let total = nodes_per_level.iter().sum::<u64>() as usize;
        let (mut nodes, mut attrs) = (Vec::with_capacity(total), Vec::with_capacity(total));
        for (n, a) in sink.nodes.into_iter().zip(sink.attrs) {
            nodes.extend_from_slice(&n);
            attrs.extend_from_slice(&a);
        }
        link_breadth_first(&mut nodes);
        Ok(Octree { root, levels: opts.levels, nodes, attrs, nodes_per_level })
    }

    /// Every slot's (depth, integer cell at that depth), by walking the
    /// hierarchy from the root (padding slots, which no node names, stay at
    /// the root's); for tests and tools, not the hot path.
    pub fn cells(&self) -> Vec<(u32, [u32; 3])> {
        let mut out = vec![(0u32, [0u32; 3]); self.slots()];
        let mut todo = if self.nodes.is_empty() { vec![] } else { vec![0u32] };
        while let Some(i) = todo.pop() {
            let (d, c) = out[i as usize];
            let n = self.nodes[i as usize];
            for slot in (0..8).filter(|&s| n.has_child(s)) {
                let ch = n.child(slot);
                out[ch as usize] = (d + 1, child_cell(c, slot));
                todo.push(ch);
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geom::{oct_decode, oct_encode};
    use crate::util::morton::path_key;

    fn vox(x: u32, y: u32, z: u32, levels: u32, color: [u8; 3], normal: [f32; 3]) -> Voxel {
        Voxel { key: path_key(x, y, z, levels), color, normal, slab: None }
    }

    fn sorted(mut v: Vec<Voxel>) -> Vec<Voxel> {
        v.sort_by_key(|v| v.key);
        v
    }

    #[test]
    fn parent_averages_are_right() {
        let root = RootCube { min: Vec3::ZERO, size: 1.0 };
        // Two leaves in one parent (level 1 cell 0,0,0), one leaf elsewhere.
        let v = sorted(vec![
            vox(0, 0, 0, 2, [10, 20, 30], [1.0, 0.0, 0.0]),
            vox(1, 0, 0, 2, [20, 41, 250], [0.0, 1.0, 0.0]),
            vox(3, 3, 3, 2, [200, 0, 0], [0.0, 0.0, 1.0]),
        ]);
        let t = build_from_voxels(root, 2, &v);
        assert_eq!(t.nodes_per_level, vec![1, 2, 3]);
        let cells = t.cells();
        let find = |d: u32, c: [u32; 3]| cells.iter().position(|&x| x == (d, c)).unwrap();
        let p = find(1, [0, 0, 0]);
        assert_eq!(t.attrs[p].color, [15, 31, 140]); // (10+20)/2, (20+41)/2 rounded, (30+250)/2
        let s = std::f32::consts::FRAC_1_SQRT_2;
        // The stored normal is the average's code, the average taken in floats.
        assert_eq!(t.nodes[p].normal, oct_encode(Vec3::new(s, s, 0.0)));
        assert!((oct_decode(t.nodes[p].normal) - Vec3::new(s, s, 0.0)).length() < 0.02);
        assert_eq!(t.nodes[p].child_count(), 2);
        let lone = find(1, [1, 1, 1]);
        assert_eq!(t.attrs[lone].color, [200, 0, 0]);
        assert_eq!(oct_decode(t.nodes[lone].normal), Vec3::Z);
        // Root: average of its two children, not of the three leaves.
        assert_eq!(t.attrs[0].color, [108, 16, 70]); // (15+200)/2=107.5→108, (31+0)/2=15.5→16, 140/2
    }

    #[test]
    fn inner_normals_average_the_float_normals_not_the_codes() {
        let root = RootCube { min: Vec3::ZERO, size: 1.0 };
        let a = Vec3::new(0.3, 0.2, 0.9).normalize();
        let b = Vec3::new(-0.1, 0.7, 0.6).normalize();
        let v = sorted(vec![vox(0, 0, 0, 1, [0; 3], a.to_array()), vox(1, 0, 0, 1, [0; 3], b.to_array())]);
        let t = build_from_voxels(root, 1, &v);
        assert_eq!(t.nodes[0].normal, oct_encode((a + b).normalize()));
    }

    #[test]
    fn cancelling_normals_keep_first_childs() {
        let root = RootCube { min: Vec3::ZERO, size: 1.0 };
        let v = sorted(vec![
            vox(0, 0, 0, 1, [0, 0, 0], [0.0, 1.0, 0.0]),
            vox(0, 1, 0, 1, [0, 0, 0], [0.0, -1.0, 0.0]),
        ]);
        let t = build_from_voxels(root, 1, &v);
        assert!(oct_decode(t.nodes[0].normal).y.abs() > 0.99);
    }

    #[test]
    fn children_are_consecutive_and_leaves_at_max_depth() {
        let root = RootCube { min: Vec3::ZERO, size: 2.0 };
        let mut v = Vec::new();
        for i in 0..16 {
            v.push(vox(i, (i * 7) % 16, (i * 3) % 16, 4, [i as u8, 0, 0], [0.0, 0.0, 1.0]));
        }
        let t = build_from_voxels(root, 4, &sorted(v));
        let cells = t.cells();
        let mut named = vec![0u32; t.slots()];
        for (i, n) in t.nodes.iter().enumerate() {
            // Every child follows its parent, in one run of indices.
            if !n.is_leaf() {
                assert!(n.first_child as usize > i);
                for slot in (0..8).filter(|&s| n.has_child(s)) {
                    named[n.child(slot) as usize] += 1;
                    assert_eq!(cells[n.child(slot) as usize].0, cells[i].0 + 1);
                }
            }
            assert_eq!(n.is_leaf(), cells[i].0 == 4);
        }
        assert!(named[0] == 0 && named[1..].iter().all(|&k| k == 1), "each node has one parent");
        assert_eq!(*t.nodes_per_level.last().unwrap(), 16);
    }

    /// The chunk-by-chunk build (issue 15, row 13) gives the tree of the
    /// all-leaves build bit for bit, with first-depth chunks and with chunks
    /// cut as deep as a tiny budget makes them (any depth, mixed in one tree).
    #[test]
    fn the_chunked_build_equals_the_whole_one() {
        let mesh = Mesh::bundled();
        for (levels, method) in [
            (7, voxelize::Method::Conservative),
            (6, voxelize::Method::Subdivide),
            (1, voxelize::Method::Conservative),
        ] {
            let opts = Options { levels, method, progress: None };
            let leaves = voxelize::voxelize_leaves(&mesh, &opts).unwrap();
            let whole = build_from_voxels(voxelize::root_cube(&mesh), levels, &leaves);
            for budget in [u64::MAX, voxelize::CHUNK_RECORDS, 300, 1] {
                let t = Octree::from_mesh_within(&mesh, &opts, budget).unwrap();
                assert_eq!(t.nodes_per_level, whole.nodes_per_level, "{levels} levels, budget {budget}");
                assert!(
                    bytemuck::cast_slice::<_, u8>(&t.nodes) == bytemuck::cast_slice::<_, u8>(&whole.nodes)
                );
                assert!(
                    bytemuck::cast_slice::<_, u8>(&t.attrs) == bytemuck::cast_slice::<_, u8>(&whole.attrs)
                );
            }
        }
    }
}
