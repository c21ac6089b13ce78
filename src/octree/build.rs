//! The octree hierarchy from leaf voxels (thesis 3.1): inner nodes hold the average
//! colour and normal of their children, averaged from the float normals; the
//! nodes are quantised once the hierarchy stands.

use super::{BuildNode, Descriptor, Octree};
use crate::geom::{child_cell, RootCube};
use crate::mesh::Mesh;
use crate::voxelize::{self, Options, Voxel, VoxelizeError};
use glam::Vec3;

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
        level.push((parent, BuildNode { color, child_mask: mask, normal }));
    }
    level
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
    per_level.push(
        voxels
            .iter()
            .map(|v| (v.key, BuildNode { color: v.color, child_mask: 0, normal: v.normal }))
            .collect(),
    );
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
        let leaves = voxelize::voxelize_leaves(mesh, opts)?;
        Ok(build_from_voxels(voxelize::root_cube(mesh), opts.levels, &leaves))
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
        Voxel { key: path_key(x, y, z, levels), color, normal }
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
}
