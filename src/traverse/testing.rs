//! Test support shared by the unit tests of the traversals, the page store and
//! the renderer: seeded random octrees, the hard-case rays and packets, the
//! comparison of a traversal with the f64 [`reference`](super::reference) and with
//! the scalar traversal.

use super::reference::Reference;
use super::scalar::Scalar;
use super::{trace_one, Hit, LaneCounters, RayPacket, SecondaryPacket, Traversal};
use crate::geom::RootCube;
use crate::octree::{build_from_voxels, Attributes, Descriptor, NodeStore, Octree};
use crate::util::morton::path_key;
use crate::voxelize::Voxel;
use glam::Vec3;

/// SplitMix64: small, seeded, good enough for test data.
#[derive(Clone, Debug)]
pub struct Rng(pub u64);

impl Rng {
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// Uniform in [0, 1).
    pub fn f32(&mut self) -> f32 {
        (self.next_u64() >> 40) as f32 / (1u64 << 24) as f32
    }
    pub fn below(&mut self, n: u64) -> u64 {
        self.next_u64() % n.max(1)
    }
    /// A uniformly distributed unit vector.
    pub fn dir(&mut self) -> Vec3 {
        loop {
            let v = Vec3::new(self.f32(), self.f32(), self.f32()) * 2.0 - Vec3::ONE;
            let l = v.length_squared();
            if l > 1e-4 && l <= 1.0 {
                return v / l.sqrt();
            }
        }
    }
}

fn voxel(x: u32, y: u32, z: u32, levels: u32, i: u32) -> Voxel {
    Voxel {
        key: path_key(x, y, z, levels),
        color: [(i * 37) as u8, (i * 11) as u8, 200],
        normal: [0.0, 0.0, 1.0],
        slab: None,
    }
}

/// Builds a tree from voxel coordinates (deduplicated).
pub fn tree_from_coords(root: RootCube, levels: u32, coords: &[[u32; 3]]) -> Octree {
    let mut v: Vec<Voxel> =
        coords.iter().enumerate().map(|(i, c)| voxel(c[0], c[1], c[2], levels, i as u32)).collect();
    v.sort_by_key(|v| v.key);
    v.dedup_by_key(|v| v.key);
    build_from_voxels(root, levels, &v)
}

/// A random sparse tree: `blocks` solid cubes of `block`³ voxels at random places.
pub fn random_tree(rng: &mut Rng, root: RootCube, levels: u32, blocks: usize, block: u32) -> Octree {
    let n = 1u32 << levels;
    let block = block.min(n);
    let mut coords = Vec::new();
    for _ in 0..blocks {
        let o = [0; 3].map(|_| rng.below((n - block + 1) as u64) as u32);
        for dx in 0..block {
            for dy in 0..block {
                for dz in 0..block {
                    coords.push([o[0] + dx, o[1] + dy, o[2] + dz]);
                }
            }
        }
    }
    tree_from_coords(root, levels, &coords)
}

/// A closed shell: every voxel on the surface of the cube [lo, hi]³ (voxel coords).
pub fn shell_tree(root: RootCube, levels: u32, lo: u32, hi: u32) -> Octree {
    let mut coords = Vec::new();
    for x in lo..=hi {
        for y in lo..=hi {
            for z in lo..=hi {
                if [x, y, z].iter().any(|&c| c == lo || c == hi) {
                    coords.push([x, y, z]);
                }
            }
        }
    }
    tree_from_coords(root, levels, &coords)
}

/// World position of voxel-grid coordinate `c` (may be fractional).
pub fn grid_point(root: &RootCube, levels: u32, c: [f32; 3]) -> Vec3 {
    root.min + Vec3::from(c) * (root.size / (1u64 << levels) as f32)
}

/// The hard cases of the foundation's tests, for a tree's root cube: axis-parallel
/// rays with +0 and −0 components, rays lying in splitting planes, rays through
/// node edges and corners, origins inside the tree, inside a voxel, on the root's
/// surface and at its centre, rays grazing the root box.
pub fn hard_rays(rng: &mut Rng, root: &RootCube, levels: u32, count: usize) -> Vec<(Vec3, Vec3)> {
    let n = (1u32 << levels) as f32;
    let mut out = Vec::with_capacity(count);
    let axes = [Vec3::X, Vec3::Y, Vec3::Z];
    while out.len() < count {
        let kind = rng.below(9);
        // A grid point on cell boundaries (edges, corners) or a random point.
        let lattice = |rng: &mut Rng| [0; 3].map(|_| rng.below(n as u64 + 1) as f32);
        let ray = match kind {
            // Axis-parallel, signed zeros in the other components, origin outside.
            0 => {
                let a = rng.below(3) as usize;
                let s = if rng.below(2) == 0 { 1.0 } else { -1.0 };
                let mut d = [if rng.below(2) == 0 { 0.0 } else { -0.0 }; 3];
                d[a] = s;
                let mut c = [0; 3].map(|_| rng.f32() * n);
                c[a] = if s > 0.0 { -1.0 } else { n + 1.0 };
                (grid_point(root, levels, c), Vec3::from(d))
            }
            // Lying in a splitting plane: origin on a lattice plane, direction in it.
            1 => {
                let a = rng.below(3) as usize;
                let mut c = [0; 3].map(|_| rng.f32() * n);
                c[a] = rng.below(n as u64 + 1) as f32;
                let mut d = rng.dir().to_array();
                d[a] = if rng.below(2) == 0 { 0.0 } else { -0.0 };
                (grid_point(root, levels, c), Vec3::from(d).normalize())
            }
            // Through node corners: from a lattice point along a lattice diagonal.
            2 => {
                let c = lattice(rng);
                let d = Vec3::new(
                    [1.0, -1.0][rng.below(2) as usize],
                    [1.0, -1.0][rng.below(2) as usize],
                    [1.0, -1.0, 0.0][rng.below(3) as usize],
                );
                (grid_point(root, levels, c), d.normalize())
            }
            // Through edges: origin on an edge line, direction in a coordinate plane.
            3 => {
                let mut c = lattice(rng);
                c[rng.below(3) as usize] = rng.f32() * n;
                (grid_point(root, levels, c), rng.dir())
            }
            // Origin inside the tree at a random point, or inside a voxel.
            4 => (grid_point(root, levels, [0; 3].map(|_| rng.f32() * n)), rng.dir()),
            // Origin exactly on the root box's surface.
            5 => {
                let mut c = [0; 3].map(|_| rng.f32() * n);
                c[rng.below(3) as usize] = if rng.below(2) == 0 { 0.0 } else { n };
                (grid_point(root, levels, c), rng.dir())
            }
            // Origin exactly at the root's centre, random or axis direction.
            6 => {
                let d = if rng.below(2) == 0 { rng.dir() } else { axes[rng.below(3) as usize] * -1.0 };
                (root.center(), d)
            }
            // Grazing the root box: along a face or an edge, from outside.
            7 => {
                let a = rng.below(3) as usize;
                let b = (a + 1 + rng.below(2) as usize) % 3;
                let mut c = [0; 3].map(|_| rng.f32() * n);
                c[a] = -2.0;
                c[b] = if rng.below(2) == 0 { 0.0 } else { n };
                (grid_point(root, levels, c), axes[a])
            }
            // Random ray from outside.
            _ => {
                let o = root.center() + rng.dir() * root.size * (1.0 + 2.0 * rng.f32());
                let target = grid_point(root, levels, [0; 3].map(|_| rng.f32() * n));
                (o, (target - o).normalize())
            }
        };
        // Quantised coordinates can make an aimed ray's target its origin.
        if ray.1.is_finite() && ray.1.length() > 0.5 {
            out.push(ray);
        }
    }
    out
}

/// Random rays: origins outside the root and inside it, aimed through it.
pub fn random_rays(rng: &mut Rng, root: &RootCube, count: usize) -> Vec<(Vec3, Vec3)> {
    let mut out = Vec::with_capacity(count);
    while out.len() < count {
        let ray = if rng.below(4) == 0 {
            (root.min + Vec3::new(rng.f32(), rng.f32(), rng.f32()) * root.size, rng.dir())
        } else {
            let o = root.center() + rng.dir() * root.size * (0.9 + 3.0 * rng.f32());
            let target = root.min + Vec3::new(rng.f32(), rng.f32(), rng.f32()) * root.size;
            (o, (target - o).normalize())
        };
        if ray.1.is_finite() && ray.1.length() > 0.5 {
            out.push(ray);
        }
    }
    out
}

/// Distance tolerance for comparing f32 traversal with the f64 reference: a few
/// ulps of the scene's coordinates, divided by the smallest non-zero direction
/// component, since a plane crossing's parameter is that ill-conditioned when the
/// ray runs nearly parallel to the plane (inherent in f32, not a traversal flaw).
pub fn tolerance(root: &RootCube, origin: Vec3, dir: Vec3) -> f64 {
    let scale = root.size as f64 + (origin - root.center()).length() as f64;
    let min_component = dir.abs().to_array().into_iter().filter(|&c| c > 0.0).fold(1.0f32, f32::min) as f64;
    1e-6 * scale / min_component
}

/// A disagreement between a traversal and the reference, for failure messages.
#[derive(Clone, Debug)]
#[allow(dead_code)] // read through Debug when a test fails
pub struct Mismatch {
    pub origin: Vec3,
    pub dir: Vec3,
    pub hit: Hit,
    pub first_solid: f64,
}

/// Casts every ray with `T` and returns the rays the reference rejects.
pub fn check_against_reference<T: Traversal, S: NodeStore + ?Sized>(
    store: &S,
    stop_depth: u32,
    rays: &[(Vec3, Vec3)],
) -> Vec<Mismatch> {
    use rayon::prelude::*;
    let reference = Reference::new(store, stop_depth);
    let root = store.root_cube();
    rays.par_iter()
        .filter_map(|&(o, d)| {
            let hit = trace_one::<T, S>(store, o, d, stop_depth);
            let tol = tolerance(&root, o, d);
            let v = reference.verdict(o.as_dvec3(), d.as_dvec3(), tol);
            (!v.accepts(hit.node, hit.t, tol)).then_some(Mismatch {
                origin: o,
                dir: d,
                hit,
                first_solid: v.first_solid,
            })
        })
        .collect()
}

/// Asserts that traversal `T` agrees with the reference on every ray.
#[track_caller]
pub fn assert_matches_reference<T: Traversal, S: NodeStore + ?Sized>(
    store: &S,
    stop_depth: u32,
    rays: &[(Vec3, Vec3)],
    what: &str,
) {
    let bad = check_against_reference::<T, S>(store, stop_depth, rays);
    assert!(
        bad.is_empty(),
        "{what}: {} of {} rays disagree with the reference, e.g. {:?}",
        bad.len(),
        rays.len(),
        &bad[..bad.len().min(3)]
    );
}

/// `T` and the scalar traversal agree lane for lane, bit for bit, and every
/// lane visits as many nodes, at each depth, as its scalar ray (its own pops, nothing skipped).
pub fn assert_same<T: Traversal>(t: &(impl NodeStore + ?Sized), rays: &RayPacket, stop: u32) {
    let mut cs = LaneCounters::default();
    let mut cp = LaneCounters::default();
    let want = Scalar::trace(t, rays, stop, &mut cs);
    let got = T::trace(t, rays, stop, &mut cp);
    assert_lanes_same(T::NAME, rays, stop, (&want, &cs), (&got, &cp));
}

/// The scalar traversal's hits and per-lane visits `want` against those of
/// traversal `name`, `got`, lane for lane and bit for bit: each lane pops
/// exactly the scalar's nodes.
fn assert_lanes_same(
    name: &str,
    rays: &dyn std::fmt::Debug,
    stop: u32,
    (want, cs): (&[Hit; 8], &LaneCounters),
    (got, cp): (&[Hit; 8], &LaneCounters),
) {
    for k in 0..8 {
        assert!(
            want[k].node == got[k].node && want[k].t.to_bits() == got[k].t.to_bits(),
            "{name}: lane {k} of {rays:?} at stop {stop}: scalar {:?}, {name} {:?}",
            want[k],
            got[k]
        );
    }
    assert_eq!(cs.per_lane, cp.per_lane, "{name}: per-lane visits differ for {rays:?}");
    // And at the same depths: a ray's visits are counted where they happen.
    let by_depth = |c: &LaneCounters| c.per_depth.map(|d| d.active_lanes);
    assert_eq!(by_depth(cs), by_depth(cp), "{name}: visits by depth differ for {rays:?}");
}

/// [`assert_same`] for secondary rays: per-lane origins and ends.
pub fn assert_same_secondary<T: Traversal>(t: &(impl NodeStore + ?Sized), rays: &SecondaryPacket, stop: u32) {
    let mut cs = LaneCounters::default();
    let mut cp = LaneCounters::default();
    let want = Scalar::trace_secondary(t, rays, stop, &mut cs);
    let got = T::trace_secondary(t, rays, stop, &mut cp);
    assert_lanes_same(T::NAME, rays, stop, (&want, &cs), (&got, &cp));
    let occluded = T::occluded(t, rays, stop, &mut crate::traverse::NoCounters);
    let want_mask = (0..8).fold(0u8, |m, k| m | ((want[k].is_hit() as u8) << k));
    assert_eq!(occluded, want_mask, "{}: any-hit mask of {rays:?}", T::NAME);
}

/// Secondary rays from the hard cases: each lane the origin of a hard packet
/// of its own (outside, inside voxels, on lattice points and splitting planes,
/// on the root's surface), its direction one of that packet's, and its end
/// +∞, 0, a random distance or exactly the distance to a lattice point.
pub fn hard_secondary(rng: &mut Rng, root: &RootCube, levels: u32) -> SecondaryPacket {
    let mut rays = SecondaryPacket::EMPTY;
    let n = (1u32 << levels) as f32;
    for k in 0..8 {
        let p = hard_packet(rng, root, levels);
        rays.origins[k] = p.origin;
        rays.dirs[k] = p.dirs[rng.below(8) as usize];
        rays.t_max[k] = match rng.below(5) {
            0 | 1 => f32::INFINITY,
            2 => 0.0,
            3 => rng.f32() * root.size * 2.0,
            _ => {
                let c = [0; 3].map(|_| rng.below(n as u64 + 1) as f32);
                (grid_point(root, levels, c) - p.origin).length()
            }
        };
    }
    rays.valid = if rng.below(4) == 0 { rng.below(256) as u8 } else { 0xFF };
    rays
}

/// Shadow rays towards a directional light: one direction for every lane
/// (so the packet shares one child order), origins as [`hard_secondary`]'s.
pub fn shared_direction(mut rays: SecondaryPacket, rng: &mut Rng) -> SecondaryPacket {
    let d = rays.dirs[rng.below(8) as usize];
    rays.dirs = [d; 8];
    rays
}

/// An octree some of whose child groups are not resident, as a partly loaded
/// page store shows them: `absent[i]` marks the group whose first child is node `i`.
pub struct Partial {
    pub tree: Octree,
    pub absent: Vec<bool>,
}

impl Partial {
    pub fn new(tree: Octree) -> Partial {
        let absent = vec![false; tree.slots()];
        Partial { tree, absent }
    }
    /// Marks node `i`'s children (if it has any) not resident.
    pub fn unload_children(&mut self, i: usize) {
        let n = self.tree.nodes[i];
        if !n.is_leaf() {
            self.absent[n.first_child as usize] = true;
        }
    }
}

impl NodeStore for Partial {
    fn node(&self, index: u32) -> Descriptor {
        self.tree.node(index)
    }
    fn children_resident(&self, first_child: u32) -> bool {
        !self.absent[first_child as usize]
    }
    fn attributes(&self, index: u32) -> Attributes {
        self.tree.attributes(index)
    }
    fn root_cube(&self) -> RootCube {
        self.tree.root
    }
    fn levels(&self) -> u32 {
        self.tree.levels
    }
    fn is_empty(&self) -> bool {
        self.tree.is_empty()
    }
}

/// A random tree made harder: some inner nodes turned into shallow leaves and
/// some child groups not resident, as a partly loaded page store shows them.
pub fn mangled_tree(rng: &mut Rng, root: RootCube, levels: u32) -> Partial {
    let blocks = 4 + rng.below(12) as usize;
    let block = 1 + rng.below(3) as u32;
    let mut t = random_tree(rng, root, levels, blocks, block);
    let n = t.slots();
    for _ in 0..rng.below(4) {
        let i = rng.below(n as u64) as usize;
        if i > 0 {
            t.nodes[i].child_mask = 0;
        }
    }
    let mut p = Partial::new(t);
    for _ in 0..rng.below(4) {
        p.unload_children(rng.below(n as u64) as usize);
    }
    p
}

/// A packet from one origin mixing the hard cases in its lanes: rays missing
/// the root, axis-parallel rays with ±0 components, rays in a splitting plane
/// through the origin, diagonals through lattice points, random rays.
pub fn hard_packet(rng: &mut Rng, root: &RootCube, levels: u32) -> RayPacket {
    let n = (1u32 << levels) as f32;
    let lattice = |rng: &mut Rng| [0; 3].map(|_| rng.below(n as u64 + 1) as f32);
    // Origin: outside, inside a voxel, on a lattice point (in three splitting
    // planes), at the centre, on the root's surface.
    let (origin, plane) = match rng.below(6) {
        0 => (root.center() + rng.dir() * root.size * (1.0 + 2.0 * rng.f32()), None),
        1 => (grid_point(root, levels, [0; 3].map(|_| rng.below(n as u64) as f32 + 0.5)), None),
        2 => (grid_point(root, levels, lattice(rng)), Some(rng.below(3) as usize)),
        3 => (root.center(), Some(rng.below(3) as usize)),
        4 => {
            let mut c = [0; 3].map(|_| rng.f32() * n);
            let a = rng.below(3) as usize;
            c[a] = if rng.below(2) == 0 { 0.0 } else { n };
            (grid_point(root, levels, c), Some(a))
        }
        _ => {
            let a = rng.below(3) as usize;
            let mut c = [0; 3].map(|_| rng.f32() * n);
            c[a] = rng.below(n as u64 + 1) as f32;
            (grid_point(root, levels, c), Some(a))
        }
    };
    let zero = |rng: &mut Rng| if rng.below(2) == 0 { 0.0f32 } else { -0.0 };
    let base = (root.center() - origin).normalize_or(Vec3::X);
    let mut dirs = [Vec3::X; 8];
    for d in dirs.iter_mut() {
        *d = match rng.below(7) {
            0 => -base, // away: misses from outside
            1 => {
                let mut v = [zero(rng), zero(rng), zero(rng)];
                v[rng.below(3) as usize] = if rng.below(2) == 0 { 1.0 } else { -1.0 };
                Vec3::from(v)
            }
            2 => match plane {
                Some(a) => {
                    let mut v = rng.dir().to_array();
                    v[a] = zero(rng);
                    Vec3::from(v).normalize()
                }
                None => rng.dir(),
            },
            3 => Vec3::new(
                [1.0, -1.0][rng.below(2) as usize],
                [1.0, -1.0][rng.below(2) as usize],
                [1.0, -1.0, 0.0][rng.below(3) as usize],
            )
            .normalize(),
            4 => (base + (rng.dir() * 0.05)).normalize(),
            5 => {
                let target = grid_point(root, levels, lattice(rng));
                (target - origin).normalize_or(Vec3::Y)
            }
            _ => rng.dir(),
        };
    }
    let valid = match rng.below(4) {
        0 => 0xFF,
        _ => rng.below(256) as u8,
    };
    RayPacket::new(origin, dirs, valid)
}

/// The packet with every lane turned to move the way the first lane does
/// along each axis (zero components stay as they are, sign included), so
/// that `packet-fast` traces it on its shared-order path, not the literal
/// fallback. Mirroring keeps each hard case hard: axis-parallel rays stay
/// axis-parallel, rays in a plane stay in it, lattice diagonals stay on
/// lattice diagonals.
pub fn coherent(mut rays: RayPacket) -> RayPacket {
    for axis in 0..3 {
        let lead = rays.dirs.iter().map(|d| d[axis]).find(|&c| c != 0.0).unwrap_or(1.0);
        for d in rays.dirs.iter_mut() {
            if d[axis] != 0.0 {
                d[axis] = d[axis].abs().copysign(lead);
            }
        }
    }
    rays
}

/// A pixel cone ([`RayPacket::lod`]) for rays starting within a few root
/// sizes of a root of edge `size`: the footprint at such distances ranges
/// from about the root's edge to below a leaf's at `levels`, so the rays stop
/// at every depth, some at the root, some only at the leaves.
pub fn random_lod(rng: &mut Rng, levels: u32) -> f32 {
    (2.0f32).powf(-(rng.f32() * (levels as f32 + 4.0)))
}

pub fn random_root(rng: &mut Rng) -> RootCube {
    RootCube { min: Vec3::new(rng.f32() * 4.0 - 2.0, rng.f32(), -rng.f32()), size: 0.5 + 3.0 * rng.f32() }
}

/// Gives every leaf of `t` a random normal and plane-leaf slab of the hard
/// kinds (as the voxelizer would store them): a plane through the centre, a
/// slab thinner than a float step, thick slabs, planes through a cube corner
/// or along a face, an axis-aligned plane, none (a cube).
pub fn with_random_slabs(rng: &mut Rng, mut t: Octree) -> Octree {
    use super::leaf::{Slab, FLAG_SLAB, SLAB_STEPS};
    use crate::geom::{oct_decode_l1, oct_encode};
    let axes = [Vec3::X, Vec3::Y, Vec3::Z, Vec3::NEG_X, Vec3::NEG_Y, Vec3::NEG_Z];
    for d in t.nodes.iter_mut().filter(|d| d.is_leaf()) {
        let n = match rng.below(4) {
            0 => axes[rng.below(6) as usize],
            1 => Vec3::new(
                [1.0, -1.0][rng.below(2) as usize],
                [1.0, -1.0][rng.below(2) as usize],
                [1.0, -1.0, 0.0][rng.below(3) as usize],
            )
            .normalize(),
            _ => rng.dir(),
        };
        d.normal = oct_encode(n);
        let m = oct_decode_l1(d.normal);
        // How far the cube reaches along the stored normal, in slab steps.
        let reach = (m.abs().element_sum() * SLAB_STEPS) as i32;
        let s = |v: i32| v.clamp(i16::MIN as i32, i16::MAX as i32) as i16;
        let c = rng.below(2 * reach as u64 + 1) as i32 - reach;
        let slab = match rng.below(8) {
            0 => None,
            1 => Some(Slab { lo: 0, hi: 0 }),
            2 => Some(Slab { lo: s(c), hi: s(c) }),
            3 => Some(Slab { lo: s(c), hi: s(c + 1) }),
            4 => Some(Slab { lo: s(c - 3000), hi: s(c + 3000) }),
            // Through a corner of the cube, touching it there.
            5 => Some(Slab { lo: s(reach), hi: s(reach) }),
            6 => Some(Slab { lo: s(-reach), hi: s(-reach + 1) }),
            _ => Some(Slab { lo: s(c.min(0)), hi: s(c.max(0)) }),
        };
        (d.first_child, d.flags) = match slab {
            Some(sl) => (sl.bits(), FLAG_SLAB),
            None => (0, 0),
        };
    }
    t
}

/// `t` with parent slabs ([`crate::geom::ParentSlab`]) on the parents of
/// leaves: with `consistent`, the voxelizer's, computed from the leaves'
/// slabs (where they are thin enough); otherwise random ones on half of the
/// parents, of the hard kinds (through the centre, thinner than a step, at
/// the cube's faces, as thick as the cube), whatever the leaves hold.
pub fn with_parent_slabs(rng: &mut Rng, mut t: Octree, consistent: bool) -> Octree {
    use crate::geom::ParentSlab;
    use crate::octree::parent_slab_of;
    for i in 0..t.nodes.len() {
        let d = t.nodes[i];
        let kids: Vec<(usize, u32)> = (0..8).filter(|&s| d.has_child(s)).map(|s| (s, d.child(s))).collect();
        if d.is_leaf() || kids.iter().any(|&(_, c)| !t.nodes[c as usize].is_leaf()) {
            continue;
        }
        let p = if consistent {
            let leaves = kids.iter().map(|&(slot, c)| {
                let leaf = &t.nodes[c as usize];
                let slab = super::leaf::slab_of(leaf).map_or([1, 0], |s| [s.lo, s.hi]);
                (slot, leaf.normal, slab)
            });
            parent_slab_of(leaves, d.normal)
        } else if rng.below(2) == 0 {
            let lo = rng.below(255) as i32 - 127;
            let thick = match rng.below(4) {
                0 => 0,
                1 => 1,
                2 => rng.below(40) as i32,
                _ => 127 - lo.max(0),
            };
            Some(ParentSlab { lo: lo as i8, thick: thick.clamp(0, 127 - lo.max(0)) as u8 })
        } else {
            None
        };
        let (flags, spare) = p.map_or((0, 0), ParentSlab::bits);
        t.nodes[i].flags = flags;
        t.attrs[i].spare = spare;
    }
    t
}

/// A [`mangled_tree`] with leaf slabs of the hard kinds
/// ([`with_random_slabs`]) and, on half the trees, parent slabs
/// ([`with_parent_slabs`]: the voxelizer's on half of those, random ones on
/// the rest): the trees the shaped-leaf equivalence tests run on.
pub fn shaped_tree(rng: &mut Rng, root: RootCube, levels: u32) -> Partial {
    let mut p = mangled_tree(rng, root, levels);
    p.tree = with_random_slabs(rng, p.tree);
    if rng.below(2) == 0 {
        let consistent = rng.below(2) == 0;
        p.tree = with_parent_slabs(rng, p.tree, consistent);
    }
    p
}

/// `T` and the scalar traversal agree lane for lane, bit for bit, with leaf
/// shape `L`, and every lane visits as many nodes as its scalar ray.
pub fn assert_same_shaped<T: Traversal, L: super::LeafShape>(
    t: &(impl NodeStore + ?Sized),
    rays: &RayPacket,
    stop: u32,
) {
    let mut cs = LaneCounters::default();
    let mut cp = LaneCounters::default();
    let want = Scalar::trace_shaped::<L, _, _>(t, rays, stop, &mut cs);
    let got = T::trace_shaped::<L, _, _>(t, rays, stop, &mut cp);
    for k in 0..8 {
        assert!(
            want[k].node == got[k].node && want[k].t.to_bits() == got[k].t.to_bits(),
            "{} ({} leaves): lane {k} of {rays:?} at stop {stop}: scalar {:?}, {:?}",
            T::NAME,
            L::NAME,
            want[k],
            got[k]
        );
    }
    assert_eq!(cs.per_lane, cp.per_lane, "{} ({}): per-lane visits differ for {rays:?}", T::NAME, L::NAME);
}

/// An f64 brute-force check of shaped leaves: over every leaf of the tree,
/// where a ray first meets the leaf's closed cube ∩ shape, with both grown
/// and shrunk by `g` (world units). A traversal's hit must lie between the
/// grown shapes' first meeting and the shrunk shapes' (within `tol` along
/// the ray), and a miss is right only if no shrunk shape is met.
pub struct ShapedReference {
    /// Per leaf: node index, cube min and edge (world), descriptor.
    leaves: Vec<(u32, glam::DVec3, f64, Descriptor)>,
    root: RootCube,
}

/// Which shape [`ShapedReference`] checks.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RefShape {
    Plane,
    Sphere,
    /// The leaves' cubes.
    Cube,
}

impl ShapedReference {
    pub fn new(t: &Octree) -> ShapedReference {
        let cells = t.cells();
        let root = t.root;
        let leaves = t
            .nodes
            .iter()
            .enumerate()
            .filter(|(i, d)| d.is_leaf() && (*i == 0 || cells[*i].0 > 0))
            .map(|(i, d)| {
                let (depth, c) = cells[i];
                let edge = root.size as f64 / (1u64 << depth) as f64;
                let min =
                    root.min.as_dvec3() + glam::DVec3::new(c[0] as f64, c[1] as f64, c[2] as f64) * edge;
                (i as u32, min, edge, *d)
            })
            .collect();
        ShapedReference { leaves, root }
    }

    /// The first parameter t ≥ 0 at which the ray meets a leaf's cube ∩
    /// shape grown by `g` (negative: shrunk), over all leaves.
    pub fn first(&self, shape: RefShape, o: glam::DVec3, d: glam::DVec3, g: f64) -> f64 {
        use super::leaf::{slab_of, Slab, SLAB_STEPS, SPHERE_RADIUS};
        let slack = self.root.size as f64 / 2.0 / (1u64 << 21) as f64;
        let mut best = f64::INFINITY;
        for &(_, min, edge, desc) in &self.leaves {
            let (mut lo, mut hi) = (0.0f64, f64::INFINITY);
            for k in 0..3 {
                let (a, b) = (min[k] - g, min[k] + edge + g);
                if a > b {
                    lo = f64::INFINITY;
                } else if d[k] == 0.0 {
                    if o[k] < a || o[k] > b {
                        lo = f64::INFINITY;
                    }
                } else {
                    let (ta, tb) = ((a - o[k]) / d[k], (b - o[k]) / d[k]);
                    lo = lo.max(ta.min(tb));
                    hi = hi.min(ta.max(tb));
                }
            }
            let c = min + glam::DVec3::splat(edge / 2.0);
            let half = edge / 2.0;
            match shape {
                RefShape::Plane => {
                    if let Some(Slab { lo: sl, hi: sh }) = slab_of(&desc) {
                        let n = crate::geom::oct_decode_l1(desc.normal).as_dvec3();
                        let u = half / SLAB_STEPS as f64;
                        let (a, b) = (sl as f64 * u - slack - g, sh as f64 * u + slack + g);
                        let (s0, sd) = (n.dot(o - c), n.dot(d));
                        if a > b {
                            lo = f64::INFINITY;
                        } else if sd == 0.0 {
                            if s0 < a || s0 > b {
                                lo = f64::INFINITY;
                            }
                        } else {
                            let (ta, tb) = ((a - s0) / sd, (b - s0) / sd);
                            lo = lo.max(ta.min(tb));
                            hi = hi.min(ta.max(tb));
                        }
                    }
                }
                RefShape::Cube => {}
                RefShape::Sphere => {
                    let r = half * SPHERE_RADIUS as f64 + g;
                    let q = o - c;
                    let (bb, cc, aa) = (q.dot(d), q.dot(q) - r * r, d.dot(d));
                    let disc = bb * bb - aa * cc;
                    if disc < 0.0 || r <= 0.0 {
                        lo = f64::INFINITY;
                    } else {
                        let s = disc.sqrt();
                        lo = lo.max((-bb - s) / aa);
                        hi = hi.min((-bb + s) / aa);
                    }
                }
            }
            if lo <= hi {
                best = best.min(lo);
            }
        }
        best
    }

    /// Whether `hit` is a right answer for the ray (see the type's doc).
    pub fn accepts(&self, shape: RefShape, o: Vec3, d: Vec3, hit: Hit) -> bool {
        let (od, dd) = (o.as_dvec3(), d.as_dvec3());
        let scale = self.root.size as f64 + (o - self.root.center()).length() as f64;
        let g = 2e-6 * scale;
        let tol = tolerance(&self.root, o, d);
        let (early, late) = (self.first(shape, od, dd, g), self.first(shape, od, dd, -g));
        if !hit.is_hit() {
            return late.is_infinite();
        }
        let t = hit.t as f64;
        early.is_finite() && t >= early - tol && t <= late + tol
    }

    /// Whether `hit` is a right answer for plane leaves on a tree whose
    /// parents of leaves may have parent slabs that hold their leaves'
    /// slabs: no earlier than the first leaf cube, no later than the first
    /// leaf slab (a parent slab is met no later than the slabs it holds),
    /// and a miss only where no leaf slab is met.
    pub fn accepts_with_parents(&self, o: Vec3, d: Vec3, hit: Hit) -> bool {
        let (od, dd) = (o.as_dvec3(), d.as_dvec3());
        let scale = self.root.size as f64 + (o - self.root.center()).length() as f64;
        let g = 2e-6 * scale;
        let tol = tolerance(&self.root, o, d);
        let (cube, late) = (self.first(RefShape::Cube, od, dd, g), self.first(RefShape::Plane, od, dd, -g));
        if !hit.is_hit() {
            return late.is_infinite();
        }
        let t = hit.t as f64;
        cube.is_finite() && t >= cube - tol && (late.is_infinite() || t <= late + tol)
    }
}
