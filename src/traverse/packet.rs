//! The thesis's N-ray packet traversal (section 2.2, appendix A.1.3–A.1.5) for
//! N = 8 on `wide` vectors: eight rays sharing an origin walk the octree together.
//!
//! Every stack entry carries the node, its depth, the eight rays' segment
//! parameters t_in and t_out as vectors, and the bitfield R of the rays the entry
//! is valid for (and the node's centre planes, derived from its parent's at push
//! as in [`super::scalar`]); the packet keeps the bitfield S of rays still looking for a hit.
//! On a pop R ← R ∧ S; if the node is at the stop depth (or a leaf, or a stand-in
//! for a non-resident child) the rays of R record it and leave S
//! (VEC-UPDATE-RESULT, S ← S ⊕ R). Otherwise the sign masks P1…P6 of p_in and
//! p_out are bitfields, the plane parameters are written under the masks
//! Ix = P1 ⊕ P4, Iy = P2 ⊕ P5, Iz = P3 ⊕ P6 over FLT_MAX, and COMPARE-RAYS fills the
//! integer vectors P_first and P_last. The rays of R are then regrouped by
//! bit-scanning: the lowest ray i of R and every ray agreeing with it on P1…P6,
//! P_first and P_last form a group Q that takes the same children in the same
//! order, so PUSH-CHILD-NODES pushes one set of entries for Q with the per-ray t
//! vectors; R ← R ⊕ Q, until R is empty.
//!
//! Each ray's arithmetic is the scalar traversal's ([`super::scalar`]) operation for
//! operation, segment set-up included (VEC-RAY-AABB-INTERSECT, `Segments::new`),
//! and a ray's own entries sit on the shared stack in the order the scalar stack
//! would hold them, so every ray visits the scalar's nodes in the scalar's order and
//! returns bit-identical hits (checked by the equivalence tests). The faster
//! [`super::packet_fast`] shares the set-up, the stack and this loop (for packets
//! whose rays move both ways along an axis).

use super::leaf::{cell_span_lanes, half_of, parent_hit, LeafShape, ParentHit};
use super::scalar::{lod_coef, push_back_to_front, voxel_origin, STACK_SIZE, STAND_IN, TINY};
use super::simd::{as_i, bits, bits_i, f32x8, i32x8, lane, lane_i, lanes, mask_of, vmax, vmin, Floats};
use super::{Counters, Cube, Hit, RayPacket, SecondaryPacket, Traversal};
use crate::geom::{child_planes, RootCube};
use crate::octree::{Descriptor, NodeStore};
use glam::Vec3;
use std::mem::MaybeUninit;

/// The literal N-ray traversal.
pub struct Packet;

/// A packet stack entry (thesis: node, depth, t_in[n], t_out[n], R), with the
/// node's centre planes (in the padding the two vectors' alignment leaves):
/// eight rays' `f32x8` and `u8` by default, sixteen rays' `f32x16` and `u16`
/// in `packet_fast16`.
#[derive(Clone, Copy)]
pub(crate) struct Entry<V = f32x8, M = u8> {
    pub tin: V,
    pub tout: V,
    pub node: u32,
    pub depth: u32,
    pub planes: [f32; 3],
    pub r: M,
    /// The node's descriptor where the shared-order loop read it when it
    /// pushed the entry ([`Entry::child_read`]); zeros elsewhere. Only
    /// AVX-512 builds read ahead, so only they carry it: copying it with
    /// every entry cost the others 0.4–1.1 % of a frame's time.
    #[cfg(target_feature = "avx512f")]
    pub tn: Descriptor,
}

/// Whether this build's entries carry a read-ahead descriptor
/// ([`Entry::child_read`]): the one place the build decides it, so that a
/// loop can read ahead only where the entries hold what it read.
pub(crate) const ENTRIES_READ_AHEAD: bool = cfg!(target_feature = "avx512f");

impl<V: Floats, M: Copy> Entry<V, M> {
    /// The root's entry for the rays of `r`, each from its lane of `tin` (0,
    /// or where the beam pass starts it) to the root's far side.
    #[inline(always)]
    pub fn root(tin: V, r: M) -> Entry<V, M> {
        Entry::new(tin, V::ONE, 0, 0, [0.0; 3], r)
    }
}

impl<V: Copy, M: Copy> Entry<V, M> {
    /// An entry with no read-ahead descriptor (zeros, in the builds whose
    /// entries carry one: [`Entry::child_read`] fills it in): the one place
    /// that names the build's fields.
    #[inline(always)]
    fn new(tin: V, tout: V, node: u32, depth: u32, planes: [f32; 3], r: M) -> Entry<V, M> {
        Entry {
            tin,
            tout,
            node,
            depth,
            planes,
            r,
            #[cfg(target_feature = "avx512f")]
            tn: Descriptor::default(),
        }
    }

    /// The entry for child `slot` of the node `node` (`tn`) of this entry, or a
    /// stand-in for it (a hit on the node itself) when the children's page is
    /// not resident.
    #[inline(always)]
    pub fn child(&self, tn: &Descriptor, resident: bool, slot: usize, tin: V, tout: V, r: M) -> Entry<V, M> {
        if resident {
            let planes = child_planes(self.planes, self.depth, slot);
            Entry::new(tin, tout, tn.child(slot), self.depth + 1, planes, r)
        } else {
            Entry::new(tin, tout, self.node, STAND_IN, self.planes, r)
        }
    }

    /// [`Entry::child`] with the child's descriptor read now, from the
    /// siblings at `at` ([`NodeStore::siblings_at`], where `resident`), so
    /// that the visit that pops the entry has it without waiting for the
    /// load: the children of a node are read together, while the node's
    /// visit goes on, where each visit's own read stalled it (the node fetch
    /// was 9 % of the shared-order loop's samples on the framed dragon at
    /// 10 levels).
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    pub fn child_read<S: NodeStore + ?Sized>(
        &self,
        store: &S,
        tn: &Descriptor,
        resident: bool,
        at: usize,
        slot: usize,
        tin: V,
        tout: V,
        r: M,
    ) -> Entry<V, M> {
        #[allow(unused_mut)]
        let mut e = self.child(tn, resident, slot, tin, tout, r);
        #[cfg(target_feature = "avx512f")]
        if resident {
            e.tn = store.sibling(at, e.node - tn.first_child);
        }
        #[cfg(not(target_feature = "avx512f"))]
        let _ = (store, at);
        e
    }

    /// The descriptor [`Entry::child_read`] read (zeros where the build's
    /// entries carry none, [`ENTRIES_READ_AHEAD`]).
    #[inline(always)]
    pub fn read_ahead(&self) -> Descriptor {
        #[cfg(target_feature = "avx512f")]
        return self.tn;
        #[cfg(not(target_feature = "avx512f"))]
        Descriptor::default()
    }
}

/// Every entry holds at least one ray and a ray is in at most as many entries as
/// its own scalar stack holds, so eight scalar stacks bound the packet's.
pub(crate) const PACKET_STACK: usize = 8 * STACK_SIZE;

/// The stack of a loop that pushes each child of a node once, for all its
/// rays (`packet-fast`'s shared order, of eight rays or sixteen): a visit
/// pops one entry and pushes at most eight, all one level deeper, on top; an
/// entry below them is popped only once they are all gone. So the entries
/// form groups of strictly increasing depth from the bottom up, one per
/// depth from 1 to [`MAX_LEVELS`](crate::util::morton::MAX_LEVELS) (a file
/// has no more levels), each of at most seven entries but the top one
/// (whose first entry may not have been popped yet), of eight. However many
/// rays a packet has: 148 entries, where eight scalar stacks' bound,
/// [`PACKET_STACK`], is 536. The smaller frame pays: with sixteen rays a
/// frame took 0.85× the time (1072 entries of 192 bytes touched a new page
/// of the stack's 206 KB every 4 KB on each call, and evicted the level-1
/// cache doing it).
pub(crate) const SHARED_STACK: usize = 7 * crate::util::morton::MAX_LEVELS as usize + 1;

/// A fixed-capacity stack left uninitialised: zeroing ~50 KB per packet would
/// cost more than shallow packets take to trace.
pub(crate) struct Stack<T: Copy, const N: usize> {
    items: [MaybeUninit<T>; N],
    len: usize,
}

impl<T: Copy, const N: usize> Stack<T, N> {
    #[inline(always)]
    pub fn new() -> Self {
        Stack { items: [const { MaybeUninit::uninit() }; N], len: 0 }
    }
    #[inline(always)]
    pub fn push(&mut self, v: T) {
        // Indexing panics rather than overflow if the bound above were wrong.
        self.items[self.len] = MaybeUninit::new(v);
        self.len += 1;
    }
    #[inline(always)]
    pub fn pop(&mut self) -> Option<T> {
        if self.len == 0 {
            return None;
        }
        self.len -= 1;
        // SAFETY: every slot below `len` was written by `push` (which writes
        // slot `len`, then counts it), and `T: Copy`: the value read out needs
        // no drop and may stay behind.
        Some(unsafe { self.items[self.len].assume_init() })
    }
}

/// The eight rays' segments as vectors (lanes without a segment hold zeros and
/// are never in a valid mask), with the scalar segments kept for world distances.
pub(crate) struct Segments {
    pub a: [f32x8; 3],
    pub d: [f32x8; 3],
    pub inv: [f32x8; 3],
    pub t0: [f32; 8],
    pub len: [f32; 8],
    /// Lanes whose ray meets the root cube.
    pub hit_root: u8,
    /// The root's t_in per lane: 0, or where [`Segments::start_at`] starts it.
    pub start: f32x8,
}

/// A packet's rays moved to voxel space and clipped to the root there, as
/// vectors of any width ([`Floats`]): per lane the segment's start `a`, its
/// span `d` and that span's inverse, the world distance `t0` of its start and
/// its world length `len` (all zero in lanes that miss), and the lanes that
/// meet the root.
pub(crate) struct Clip<V> {
    pub a: [V; 3],
    pub d: [V; 3],
    pub inv: [V; 3],
    pub t0: V,
    pub len: V,
    pub hit_root: u32,
}

/// VEC-RAY-AABB-INTERSECT: [`Segment::new_bounded`](super::scalar::Segment::new_bounded)
/// (and, with no `t_max`, [`Segment::new`](super::scalar::Segment::new))
/// operation for operation, lane by lane, for rays from `o` (per lane, in
/// voxel space: [`voxel_origin`]) along `dir(lane, axis)` (world space), of
/// the lanes in `valid`. One
/// set-up for packets of eight rays and of sixteen: at either width each
/// lane gets the scalar's bits.
#[inline(always)]
pub(crate) fn clip<V: Floats>(
    cube: &RootCube,
    o: [V; 3],
    dir: impl Fn(usize, usize) -> f32,
    t_max: Option<V>,
    valid: u32,
) -> Clip<V> {
    let s = 2.0 / cube.size;
    let (zero, one, inf) = (V::ZERO, V::ONE, V::splat(f32::INFINITY));
    let (minus_one, scale) = (V::splat(-1.0), V::splat(s));
    let mut dv = [zero; 3];
    let (mut t0, mut t1) = (zero, inf);
    let mut miss = 0u32;
    for k in 0..3 {
        dv[k] = V::from_fn(|l| dir(l, k)) * scale;
        // clip_root against the voxel-space root [−1, 1]³.
        let parallel = dv[k].simd_eq(zero);
        let outside = o[k].simd_lt(minus_one) | o[k].simd_gt(one);
        miss |= (parallel & outside).bits();
        let inv = one / dv[k];
        let ta = (minus_one - o[k]) * inv;
        let tb = (one - o[k]) * inv;
        t0 = parallel.select(t0, t0.max(ta.min(tb)));
        t1 = parallel.select(t1, t1.min(ta.max(tb)));
    }
    let mut hit = t0.simd_le(t1) & t1.simd_lt(inf);
    if let Some(t_max) = t_max {
        t1 = t1.min(t_max);
        hit = hit & t0.simd_le(t1);
    }
    // As in Segment::new: no −0 ends, whichever zero a tie returned.
    let (t0, t1) = (t0 + zero, t1 + zero);
    let hit_root = hit.bits() & valid & !miss;
    let hit = V::mask_of(hit_root);
    let mut a = [zero; 3];
    let mut d = [zero; 3];
    let mut inv = [zero; 3];
    for k in 0..3 {
        let (ak, bk) = (o[k] + dv[k] * t0, o[k] + dv[k] * t1);
        let dk = bk - ak;
        let dk = dk.abs().simd_lt(V::splat(TINY)).select(zero, dk);
        a[k] = hit.select(ak, zero);
        d[k] = hit.select(dk, zero);
        inv[k] = hit.select(one / dk, zero);
    }
    let t0 = hit.select(t0, zero);
    let len = hit.select(t1 - t0, zero);
    Clip { a, d, inv, t0, len, hit_root }
}

/// Eight directions as the lanes of their x, y and z: a loop LLVM unrolls,
/// where [`clip`] reading `Vec3`s by axis and lane took 1 % more
/// instructions in the portable build.
#[inline(always)]
fn dirs8(dirs: &[Vec3; 8]) -> [[f32; 8]; 3] {
    let mut v = [[0f32; 8]; 3];
    for (l, d) in dirs.iter().enumerate() {
        (v[0][l], v[1][l], v[2][l]) = (d.x, d.y, d.z);
    }
    v
}

/// Where rays clipped to the root ([`Clip`]) start at world distance `near`
/// ([`Segments::start_at`]): the root's t_in per lane, and the lanes whose
/// segments end by then; at most 0, from the root's entry, none ending.
#[inline(always)]
pub(crate) fn start_of<V: Floats>(near: f32, t0: V, len: V) -> (V, u32) {
    if near <= 0.0 {
        return (V::ZERO, 0);
    }
    let c = (V::splat(near) - t0) / len;
    (c.simd_gt(V::ZERO).select(c, V::ZERO), c.simd_ge(V::ONE).bits())
}

impl Segments {
    /// VEC-RAY-AABB-INTERSECT and the transform to voxel space, eight lanes at
    /// once: [`Segment::new`](super::scalar::Segment::new) operation for operation (the same products, sums,
    /// quotients and NaN-ignoring min/max), so each lane's segment is bit for bit
    /// the scalar traversal's ([`clip`]).
    #[inline(always)]
    pub fn new<S: NodeStore + ?Sized>(store: &S, rays: &RayPacket) -> Segments {
        let cube = store.root_cube();
        let o = voxel_origin(&cube, rays.origin).to_array().map(f32x8::splat);
        let d = dirs8(&rays.dirs);
        Segments::of(clip(&cube, o, |l, k| d[k][l], None, rays.valid as u32))
    }

    /// The set-up of secondary rays, each lane from its own origin and clipped
    /// at its `t_max`: [`Segment::new_bounded`](super::scalar::Segment::new_bounded)
    /// operation for operation, as [`Segments::new`] is `Segment::new`'s.
    #[inline(always)]
    pub fn new_secondary<S: NodeStore + ?Sized>(store: &S, rays: &SecondaryPacket) -> Segments {
        let cube = store.root_cube();
        let o = rays.origins.map(|p| voxel_origin(&cube, p).to_array());
        let o = [0, 1, 2].map(|k| f32x8::new(o.map(|p| p[k])));
        let t_max = Some(f32x8::new(rays.t_max));
        let d = dirs8(&rays.dirs);
        Segments::of(clip(&cube, o, |l, k| d[k][l], t_max, rays.valid as u32))
    }

    #[inline(always)]
    fn of(c: Clip<f32x8>) -> Segments {
        let (t0, len) = (lanes(c.t0), lanes(c.len));
        Segments { a: c.a, d: c.d, inv: c.inv, t0, len, hit_root: c.hit_root as u8, start: f32x8::ZERO }
    }

    /// Starts each ray's segment at world distance `near` (the contract of
    /// [`Traversal::trace_from`]): the root's t_in becomes (near − t0)/len
    /// where that is past 0, and a lane whose segment ends by then leaves the
    /// packet (it misses). Lanes with a zero-length segment (NaN) start at 0.
    #[inline(always)]
    pub fn start_at(&mut self, near: f32) {
        let (start, ended) = start_of(near, f32x8::new(self.t0), f32x8::new(self.len));
        self.hit_root &= !(ended as u8);
        self.start = start;
    }

    /// VEC-UPDATE-RESULT for the rays of `r`: the node and the world distance of
    /// t_in, as [`Segment::world_t`](super::scalar::Segment::world_t) computes it.
    #[inline(always)]
    pub fn record(&self, out: &mut [Hit; 8], node: u32, tin: f32x8, mut r: u8) {
        let t = lanes(tin);
        while r != 0 {
            let k = r.trailing_zeros() as usize;
            r &= r - 1;
            out[k] = Hit { node, t: self.t0[k] + t[k] * self.len[k] };
        }
    }

    /// The rays of `r` that hit a node the traversal takes as a leaf, the
    /// visit every packet loop makes of one: for cubes and stand-ins (`depth`
    /// = [`STAND_IN`]) the whole of `r` at its entry; else the rays that hit
    /// the shape `L` of the leaf `leaf` (the node `node` at `depth` with
    /// centre planes `centre`; unless `read`, as at the stop depth, read from
    /// `store`, and a cube unless a leaf of the tree) within [`tin`, `tout`],
    /// recorded at the shape's hit; the scalar traversal's test, lane by lane
    /// on the same bits. Returns the lanes recorded.
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    pub fn record_leaf<L: LeafShape, S: NodeStore + ?Sized>(
        &self,
        store: &S,
        read: bool,
        out: &mut [Hit; 8],
        node: u32,
        leaf: &Descriptor,
        depth: u32,
        centre: [f32; 3],
        tin: f32x8,
        tout: f32x8,
        r: u8,
    ) -> u8 {
        let Some(shape) = leaf_shape::<L, S>(store, read, node, leaf, depth, centre) else {
            self.record(out, node, tin, r);
            return r;
        };
        // Lane by lane from memory: most leaf visits test one or two lanes,
        // and storing all eight lanes of six vectors first cost more than the
        // test (callgrind, plane leaves on the 10-level dragon at 512×384:
        // 3.7 % of the traversal's instructions, 528.4 M before, 508.9 M after).
        let (ti, to) = (lanes(tin), lanes(tout));
        let lanes_of = Lanes { t0: &self.t0, len: &self.len, ti: &ti, to: &to };
        lanes_of.leaf::<L>(&shape, node, |k| self.ray(k), r as u32, out) as u8
    }

    /// Lane `k`'s segment origin and direction, read from memory.
    #[inline(always)]
    fn ray(&self, k: usize) -> ([f32; 3], [f32; 3]) {
        let (a, d) = (&self.a, &self.d);
        ([lane(&a[0], k), lane(&a[1], k), lane(&a[2], k)], [lane(&d[0], k), lane(&d[1], k), lane(&d[2], k)])
    }

    /// The rays of `r` at the inner node `node` (`tn`, centre planes
    /// `centre`) whose shape is `shape` ([`LeafShape::parent`]): those that
    /// hit it, recorded, and those that walk its children
    /// ([`ParentHit::Descend`]); [`parent_hit`] lane by lane, as
    /// [`Segments::record_leaf`] tests leaves.
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    pub fn record_parent<L: LeafShape>(
        &self,
        out: &mut [Hit; 8],
        shape: &L::Prepared,
        tn: &Descriptor,
        node: u32,
        resident: bool,
        centre: [f32; 3],
        half: f32,
        tin: f32x8,
        tout: f32x8,
        r: u8,
    ) -> (u8, u8) {
        // Where a ray starts inside the node (the beam pass's start
        // distances), its t_in from the node's faces instead.
        let started = r & bits(tin.simd_eq(self.start));
        let tin = if started != 0 {
            mask_of(started).select(cell_span_lanes(&self.a, &self.d, &self.inv, centre, half).0, tin)
        } else {
            tin
        };
        let (ti, to) = (lanes(tin), lanes(tout));
        let lanes_of = Lanes { t0: &self.t0, len: &self.len, ti: &ti, to: &to };
        let node_of = (tn, node, resident, centre);
        let (hit, descend) = lanes_of.parent::<L>(shape, node_of, |k| self.ray(k), r as u32, out);
        (hit as u8, descend as u8)
    }
}

/// The shape the rays of a packet test at a node it takes as a leaf (the head
/// of [`Segments::record_leaf`], and of its sixteen-lane twin): `None` for
/// cubes, stand-ins and nodes stopped above the tree's leaves, which every
/// ray of the visit hits where it enters. Unless `read`, the node's
/// descriptor `leaf` is read from `store`.
#[inline(always)]
pub(crate) fn leaf_shape<L: LeafShape, S: NodeStore + ?Sized>(
    store: &S,
    read: bool,
    node: u32,
    leaf: &Descriptor,
    depth: u32,
    centre: [f32; 3],
) -> Option<L::Prepared> {
    if L::IS_CUBE || depth == STAND_IN {
        return None;
    }
    // At the stop depth only a leaf of the tree has a shape.
    let leaf = &if read { *leaf } else { store.node(node) };
    if !leaf.is_leaf() {
        return None;
    }
    Some(L::prepare(leaf, centre, half_of(depth)))
}

/// The per-lane scalars of a packet of `N` rays at one node: the world
/// distance of each lane's segment (t0 + t·len) and its part of the node,
/// [`ti`, `to`]. Its lane loops, for leaf shapes and parent slabs, serve the
/// packets of eight rays and of sixteen.
pub(crate) struct Lanes<'a, const N: usize> {
    pub t0: &'a [f32; N],
    pub len: &'a [f32; N],
    pub ti: &'a [f32; N],
    pub to: &'a [f32; N],
}

impl<const N: usize> Lanes<'_, N> {
    /// The rays of `r` (lane k's segment `ray(k)`) that hit the leaf shape
    /// `shape`, recorded as node `node` at their hits: the scalar
    /// traversal's test, lane by lane.
    #[inline(always)]
    pub fn leaf<L: LeafShape>(
        &self,
        shape: &L::Prepared,
        node: u32,
        ray: impl Fn(usize) -> ([f32; 3], [f32; 3]),
        mut r: u32,
        out: &mut [Hit; N],
    ) -> u32 {
        let mut hit = 0;
        while r != 0 {
            let k = r.trailing_zeros() as usize;
            r &= r - 1;
            let (a, d) = ray(k);
            if let Some(t) = L::test(shape, a, d, self.ti[k], self.to[k]) {
                out[k] = Hit { node, t: self.t0[k] + t * self.len[k] };
                hit |= 1 << k;
            }
        }
        hit
    }

    /// The rays of `r` at the inner node `node` (`tn`, children `resident`
    /// or not, centre planes `centre`) with the parent slab `shape`: those
    /// that hit it, recorded, and those that walk its children; [`parent_hit`]
    /// lane by lane. (One loop for leaves and parents, the hit test taken as
    /// a closure, cost plane leaves 10 % more instructions: 218.2 M against
    /// 198.9 M in `trace_from`, the callgrind frame of the README.)
    #[inline(always)]
    pub fn parent<L: LeafShape>(
        &self,
        shape: &L::Prepared,
        (tn, node, resident, centre): (&Descriptor, u32, bool, [f32; 3]),
        ray: impl Fn(usize) -> ([f32; 3], [f32; 3]),
        mut r: u32,
        out: &mut [Hit; N],
    ) -> (u32, u32) {
        let (mut hit, mut descend) = (0, 0);
        while r != 0 {
            let k = r.trailing_zeros() as usize;
            r &= r - 1;
            let (a, d) = ray(k);
            let outcome = parent_hit::<L>(shape, tn, node, resident, centre, a, d, (self.ti[k], self.to[k]));
            let (h, w) = self.parent_outcome(out, k, outcome);
            (hit, descend) = (hit | h, descend | w);
        }
        (hit, descend)
    }

    /// Lane `k`'s outcome at a parent slab, recorded where it is a hit: the
    /// lane's bit for the rays hit and for those that walk the children.
    #[inline(always)]
    pub fn parent_outcome(&self, out: &mut [Hit; N], k: usize, outcome: ParentHit) -> (u32, u32) {
        match outcome {
            ParentHit::Miss => (0, 0),
            ParentHit::Hit(node, t) => {
                out[k] = Hit { node, t: self.t0[k] + t * self.len[k] };
                (1 << k, 0)
            }
            ParentHit::Descend => (0, 1 << k),
        }
    }
}

/// The eight rays' level-of-detail lines ([`Segment::with_lod`](super::scalar::Segment::with_lod)),
/// apart from [`Segments`] so that the loops without level of detail keep
/// their data as before (with the lines in `Segments` they took 1 % more
/// instructions).
pub(crate) struct LodLines {
    pub bias: f32x8,
    pub slope: f32x8,
}

impl LodLines {
    /// For the loops without level of detail, which never read it.
    pub const OFF: LodLines = LodLines { bias: f32x8::ZERO, slope: f32x8::ZERO };

    /// The lines of `seg`'s rays for the pixel cone `lod`:
    /// [`Segment::with_lod`](super::scalar::Segment::with_lod)'s products,
    /// lane by lane.
    #[inline(always)]
    pub fn new<S: NodeStore + ?Sized>(store: &S, seg: &Segments, lod: f32) -> LodLines {
        let k = f32x8::splat(lod_coef(&store.root_cube(), lod));
        LodLines { bias: k * f32x8::new(seg.t0), slope: k * f32x8::new(seg.len) }
    }

    /// The lanes of `r` for which a node at `depth` entered at `tin` is no
    /// larger than the pixel ([`Segment::lod_stops`](super::scalar::Segment::lod_stops) on each lane).
    #[inline(always)]
    pub fn stops(&self, depth: u32, tin: f32x8, r: u8) -> u8 {
        r & bits(f32x8::splat(half_of(depth)).simd_le(self.bias + self.slope * tin))
    }
}

/// The traversal loop, from the packet's segments (the faster variant falls back
/// to it for packets whose rays move both ways along an axis); with `LOD`,
/// rays also stop where [`LodLines::stops`].
#[inline(always)]
pub(crate) fn trace_literal<L: LeafShape, const LOD: bool, S: NodeStore + ?Sized, C: Counters>(
    store: &S,
    seg: &Segments,
    lod: &LodLines,
    stop_depth: u32,
    counters: &mut C,
) -> [Hit; 8] {
    let mut out = [Hit::MISS; 8];
    let mut s = seg.hit_root;
    if s == 0 {
        return out;
    }
    let mut stack: Stack<Entry, PACKET_STACK> = Stack::new();
    stack.push(Entry::root(seg.start, s));
    let [ax, ay, az] = seg.a;
    let [dx, dy, dz] = seg.d;
    let [ix, iy, iz] = seg.inv;
    let fmax = f32x8::splat(f32::MAX);
    while let Some(e) = stack.pop() {
        let Entry { tin, tout, node, depth, planes, r, .. } = e;
        let mut r = r & s;
        if r == 0 {
            continue;
        }
        counters.visit(depth, r as u16);
        // At the stop depth (a stand-in's is past every one), or where every
        // ray finds the node no larger than its pixel, the node is not read:
        // it counts as a leaf.
        let small = if LOD && depth < stop_depth { lod.stops(depth, tin, r) } else { 0 };
        let read = depth < stop_depth && !(LOD && small == r);
        let tn = if read { store.node(node) } else { Descriptor::default() };
        if tn.is_leaf() {
            let done = seg.record_leaf::<L, S>(store, read, &mut out, node, &tn, depth, planes, tin, tout, r);
            s ^= done;
            if s == 0 {
                break;
            }
            continue;
        }
        if LOD && small != 0 {
            // An inner node is a cube to the rays it is small enough for.
            seg.record(&mut out, node, tin, small);
            s ^= small;
            r ^= small;
            if s == 0 {
                break;
            }
        }
        let resident = store.children_resident(tn.first_child);
        if let Some(shape) =
            if L::PARENTS { L::parent(store, node, &tn, planes, half_of(depth)) } else { None }
        {
            let (hit, descend) = seg.record_parent::<L>(
                &mut out,
                &shape,
                &tn,
                node,
                resident,
                planes,
                half_of(depth),
                tin,
                tout,
                r,
            );
            s ^= hit;
            if s == 0 {
                break;
            }
            r = descend;
            if r == 0 {
                continue;
            }
        }
        let [px, py, pz] = planes.map(f32x8::splat);
        let (pin_x, pin_y, pin_z) = (ax + tin * dx, ay + tin * dy, az + tin * dz);
        let (pout_x, pout_y, pout_z) = (ax + tout * dx, ay + tout * dy, az + tout * dz);
        // VEC-SIGN-MASK: bit set = below the plane.
        let (lin_x, lin_y, lin_z) = (pin_x.simd_lt(px), pin_y.simd_lt(py), pin_z.simd_lt(pz));
        let (lout_x, lout_y, lout_z) = (pout_x.simd_lt(px), pout_y.simd_lt(py), pout_z.simd_lt(pz));
        let p = [bits(lin_x), bits(lin_y), bits(lin_z), bits(lout_x), bits(lout_y), bits(lout_z)];
        // VEC-LINE-PLANE-INTERSECT under the write masks I = P_in ⊕ P_out.
        let cross = |m: f32x8, plane: f32x8, a: f32x8, inv: f32x8| {
            m.select(vmin(vmax((plane - a) * inv, tin), tout), fmax)
        };
        let tx = cross(lin_x ^ lout_x, px, ax, ix);
        let ty = cross(lin_y ^ lout_y, py, ay, iy);
        let tz = cross(lin_z ^ lout_z, pz, az, iz);
        // COMPARE-RAYS, lane by lane the scalar's sort_bits: later writes win.
        let tmin = vmin(vmin(tx, ty), tz);
        let tmax = vmax(vmax(tx, ty), tz);
        let tmid = vmax(vmin(tx, ty), vmin(vmax(tx, ty), tz));
        let ts = [tin, tmin, tmid, tmax, tout];
        let bit = |m: u8, i: u32, shift: u32| (((m >> i) & 1) as usize) << shift;
        let mut first = true;
        let (pfirst, plast) = sort_bits_x8([tx, ty, tz], tmin, tmax);
        // Bitscan regrouping: lane i and every lane with its P1…P6, P_first, P_last.
        while r != 0 {
            let i = r.trailing_zeros();
            let mut q = r;
            for &pk in &p {
                q &= if pk >> i & 1 != 0 { pk } else { !pk };
            }
            let (pf, pl) = (lane_i(pfirst, i), lane_i(plast, i));
            q &= bits_i(pfirst.simd_eq(i32x8::splat(pf))) & bits_i(plast.simd_eq(i32x8::splat(pl)));
            r ^= q;
            if !std::mem::replace(&mut first, false) {
                counters.split();
            }
            let ma = bit(p[0], i, 2) | bit(p[1], i, 1) | bit(p[2], i, 0);
            let mb = bit(p[3], i, 2) | bit(p[4], i, 1) | bit(p[5], i, 0);
            push_children(&mut stack, &e, &tn, resident, ma, mb, pf as usize, pl as usize, &ts, q);
        }
    }
    out
}

/// [`sort_bits`](super::scalar::sort_bits) on eight lanes at once (the thesis's
/// COMPARE-RAYS filling the integer vectors P_first and P_last): the same
/// comparisons in the same order, a later equality overwriting an earlier one.
#[inline(always)]
pub(crate) fn sort_bits_x8([tx, ty, tz]: [f32x8; 3], tmin: f32x8, tmax: f32x8) -> (i32x8, i32x8) {
    let mut pfirst = i32x8::splat(4);
    pfirst = as_i(tmin.simd_eq(ty)).select(i32x8::splat(2), pfirst);
    pfirst = as_i(tmin.simd_eq(tz)).select(i32x8::splat(1), pfirst);
    let mut plast = i32x8::splat(1);
    plast = as_i(tmax.simd_eq(ty)).select(i32x8::splat(2), plast);
    plast = as_i(tmax.simd_eq(tx)).select(i32x8::splat(4), plast);
    (pfirst, plast)
}

impl Traversal for Packet {
    const NAME: &'static str = "packet";

    // Out of the tile loop, as `packet-fast`'s (see there): inlined, the
    // frame cost 1.2 % more instructions (492.1 M against 486.2 M).
    #[inline(never)]
    fn trace_shaped<L: LeafShape, S: NodeStore + ?Sized, C: Counters>(
        store: &S,
        rays: &RayPacket,
        stop_depth: u32,
        counters: &mut C,
    ) -> [Hit; 8] {
        trace_packet::<Self, L, S, C>(store, rays, stop_depth, counters)
    }

    #[inline(never)]
    fn trace_from<L: LeafShape, S: NodeStore + ?Sized, C: Counters>(
        store: &S,
        rays: &RayPacket,
        near: f32,
        stop_depth: u32,
        counters: &mut C,
    ) -> [Hit; 8] {
        trace_packet_from::<Self, L, S, C>(store, rays, near, stop_depth, counters)
    }

    #[inline(never)]
    fn trace_secondary<S: NodeStore + ?Sized, C: Counters>(
        store: &S,
        rays: &SecondaryPacket,
        stop_depth: u32,
        counters: &mut C,
    ) -> [Hit; 8] {
        trace_packet_secondary::<Self, S, C>(store, rays, stop_depth, counters)
    }
}

impl PacketLoop for Packet {
    #[inline(always)]
    fn run<L: LeafShape, const LOD: bool, S: NodeStore + ?Sized, C: Counters>(
        store: &S,
        seg: &Segments,
        lod: &LodLines,
        stop_depth: u32,
        counters: &mut C,
    ) -> [Hit; 8] {
        trace_literal::<L, LOD, S, C>(store, seg, lod, stop_depth, counters)
    }
}

/// The loop a packet traversal runs on a packet's segments (the literal
/// traversal's regrouping, or `packet-fast`'s shared child order): the two
/// share their set-ups, below, through it.
pub(crate) trait PacketLoop {
    /// The rays of `seg` down to `stop_depth`, and with `LOD` where `lod`
    /// stops them.
    fn run<L: LeafShape, const LOD: bool, S: NodeStore + ?Sized, C: Counters>(
        store: &S,
        seg: &Segments,
        lod: &LodLines,
        stop_depth: u32,
        counters: &mut C,
    ) -> [Hit; 8];
}

/// [`Traversal::trace_shaped`] of the packet traversal `P`.
#[inline(always)]
pub(crate) fn trace_packet<P: PacketLoop, L: LeafShape, S: NodeStore + ?Sized, C: Counters>(
    store: &S,
    rays: &RayPacket,
    stop_depth: u32,
    counters: &mut C,
) -> [Hit; 8] {
    if store.is_empty() {
        return [Hit::MISS; 8];
    }
    if rays.lod > 0.0 {
        return trace_lod_rays::<P, L, S, C>(store, rays, stop_depth, counters);
    }
    P::run::<L, false, S, C>(store, &Segments::new(store, rays), &LodLines::OFF, stop_depth, counters)
}

/// [`Traversal::trace_from`] of the packet traversal `P`.
#[inline(always)]
pub(crate) fn trace_packet_from<P: PacketLoop, L: LeafShape, S: NodeStore + ?Sized, C: Counters>(
    store: &S,
    rays: &RayPacket,
    near: f32,
    stop_depth: u32,
    counters: &mut C,
) -> [Hit; 8] {
    if store.is_empty() {
        return [Hit::MISS; 8];
    }
    let mut seg = Segments::new(store, rays);
    seg.start_at(near);
    if rays.lod > 0.0 {
        return trace_lod::<P, L, S, C>(store, &seg, rays.lod, stop_depth, counters);
    }
    P::run::<L, false, S, C>(store, &seg, &LodLines::OFF, stop_depth, counters)
}

/// [`Traversal::trace_secondary`] of the packet traversal `P`.
#[inline(always)]
pub(crate) fn trace_packet_secondary<P: PacketLoop, S: NodeStore + ?Sized, C: Counters>(
    store: &S,
    rays: &SecondaryPacket,
    stop_depth: u32,
    counters: &mut C,
) -> [Hit; 8] {
    if store.is_empty() {
        return [Hit::MISS; 8];
    }
    // Secondary rays see leaves as cubes (see the module doc of `traverse`).
    let seg = Segments::new_secondary(store, rays);
    P::run::<Cube, false, S, C>(store, &seg, &LodLines::OFF, stop_depth, counters)
}

/// A packet traversal with level of detail: its own copy of the loop, out of
/// line, so that the copy without it compiles as it did before (with both
/// inlined in one function, `packet-fast`'s renders without level of detail
/// took 1.5 % more instructions).
#[inline(never)]
fn trace_lod<P: PacketLoop, L: LeafShape, S: NodeStore + ?Sized, C: Counters>(
    store: &S,
    seg: &Segments,
    lod: f32,
    stop_depth: u32,
    counters: &mut C,
) -> [Hit; 8] {
    P::run::<L, true, S, C>(store, seg, &LodLines::new(store, seg, lod), stop_depth, counters)
}

/// [`trace_lod`] from the rays, out of line too: renders without level of
/// detail then run the code they ran before it.
#[inline(never)]
fn trace_lod_rays<P: PacketLoop, L: LeafShape, S: NodeStore + ?Sized, C: Counters>(
    store: &S,
    rays: &RayPacket,
    stop_depth: u32,
    counters: &mut C,
) -> [Hit; 8] {
    trace_lod::<P, L, S, C>(store, &Segments::new(store, rays), rays.lod, stop_depth, counters)
}

/// PUSH-CHILD-NODES for the group `q`, which shares the entry and exit children
/// `ma`, `mb` and the sort bits; back to front, as the scalar pushes.
/// `ts` = [t_in, t_min, t_mid, t_max, t_out].
#[allow(clippy::too_many_arguments)]
#[inline(always)]
pub(crate) fn push_children(
    stack: &mut Stack<Entry, PACKET_STACK>,
    parent: &Entry,
    tn: &Descriptor,
    resident: bool,
    ma: usize,
    mb: usize,
    pfirst: usize,
    plast: usize,
    ts: &[f32x8; 5],
    q: u8,
) {
    push_back_to_front(ma, mb, pfirst, plast, *ts, |slot, tin, tout| {
        if tn.has_child(slot) {
            stack.push(parent.child(tn, resident, slot, tin, tout, q));
        }
    });
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geom::RootCube;
    use crate::traverse::packet_fast::PacketFast;
    use crate::traverse::scalar::Segment;
    use crate::traverse::testing::*;
    use crate::traverse::LaneCounters;
    use glam::Vec3;
    use proptest::prelude::{any, proptest, ProptestConfig};

    /// The uninitialised stack returns exactly what was pushed, last first, and
    /// nothing past it (run under Miri: `assume_init` reads only written slots).
    #[test]
    fn the_stack_pops_what_was_pushed_last_first_and_then_nothing() {
        let mut s: Stack<(u32, f32), 5> = Stack::new();
        assert_eq!(s.pop(), None);
        for round in 0..3u32 {
            for k in 0..5 {
                s.push((round * 10 + k, k as f32));
            }
            assert_eq!(s.pop(), Some((round * 10 + 4, 4.0)));
            s.push((99, -1.0));
            assert_eq!(s.pop(), Some((99, -1.0)));
            for k in (0..4).rev() {
                assert_eq!(s.pop(), Some((round * 10 + k, k as f32)));
            }
            assert_eq!(s.pop(), None);
        }
    }

    #[test]
    #[should_panic]
    fn the_stack_panics_rather_than_overflow() {
        let mut s: Stack<u8, 2> = Stack::new();
        (0..3).for_each(|v| s.push(v));
    }

    /// The packet traversals (their full-size stacks included) on a tiny tree,
    /// bit for bit the scalar one's: a size Miri runs.
    #[test]
    fn packets_on_a_tiny_tree_match_scalar() {
        let mut rng = Rng(17);
        let root = RootCube { min: Vec3::new(-1.0, 0.0, 0.5), size: 2.0 };
        let t = random_tree(&mut rng, root, 3, 4, 2);
        for _ in 0..4 {
            let rays = hard_packet(&mut rng, &root, 3);
            assert_same::<Packet>(&t, &rays, 3);
            assert_same::<PacketFast>(&t, &rays, 3);
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(256))]
        #[test]
        fn packet_matches_scalar_on_hard_packets(seed in any::<u64>(), levels in 1u32..8) {
            let mut rng = Rng(seed);
            let root = random_root(&mut rng);
            let t = mangled_tree(&mut rng, root, levels);
            for _ in 0..64 {
                let rays = hard_packet(&mut rng, &root, levels);
                let stop = if rng.below(3) == 0 { rng.below(levels as u64 + 1) as u32 } else { levels };
                assert_same::<Packet>(&t, &rays, stop);
                assert_same::<PacketFast>(&t, &rays, stop);
                // Level of detail on the same rays, every other packet.
                if rng.below(2) == 0 {
                    let rays = RayPacket { lod: random_lod(&mut rng, levels), ..rays };
                    assert_same::<Packet>(&t, &rays, stop);
                    assert_same::<PacketFast>(&t, &rays, stop);
                }
            }
        }

        #[test]
        fn packet_matches_scalar_on_random_packets(seed in any::<u64>(), levels in 2u32..9) {
            let mut rng = Rng(seed);
            let root = random_root(&mut rng);
            let (blocks, block) = (6 + rng.below(10) as usize, 1 + rng.below(3) as u32);
            let t = random_tree(&mut rng, root, levels, blocks, block);
            for _ in 0..64 {
                let origin = root.center() + rng.dir() * root.size * (0.2 + 3.0 * rng.f32());
                let target = root.min + Vec3::new(rng.f32(), rng.f32(), rng.f32()) * root.size;
                let base = (target - origin).normalize_or(Vec3::Z);
                let spread = [0.001f32, 0.02, 0.3, 2.0][rng.below(4) as usize];
                let dirs = [0; 8].map(|_| (base + rng.dir() * spread).normalize_or(Vec3::Z));
                let rays = RayPacket::new(origin, dirs, rng.below(256) as u8 | 1);
                assert_same::<Packet>(&t, &rays, levels);
                assert_same::<PacketFast>(&t, &rays, levels);
                if rng.below(2) == 0 {
                    let rays = RayPacket { lod: random_lod(&mut rng, levels), ..rays };
                    assert_same::<Packet>(&t, &rays, levels);
                    assert_same::<PacketFast>(&t, &rays, levels);
                }
            }
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(256))]
        /// Secondary rays, each lane its own origin and end, bit for bit the
        /// scalar's in both packet traversals, on the shared-order path too
        /// (one direction, as shadow rays towards a directional light).
        #[test]
        fn secondary_packets_match_scalar(seed in any::<u64>(), levels in 1u32..8) {
            let mut rng = Rng(seed);
            let root = random_root(&mut rng);
            let t = mangled_tree(&mut rng, root, levels);
            for _ in 0..64 {
                let rays = hard_secondary(&mut rng, &root, levels);
                let stop = if rng.below(3) == 0 { rng.below(levels as u64 + 1) as u32 } else { levels };
                assert_same_secondary::<Packet>(&t, &rays, stop);
                assert_same_secondary::<PacketFast>(&t, &rays, stop);
                let shared = shared_direction(rays, &mut rng);
                assert_same_secondary::<Packet>(&t, &shared, stop);
                assert_same_secondary::<PacketFast>(&t, &shared, stop);
            }
        }
    }

    /// Secondary segments are the scalar bounded segments bit for bit, and a
    /// ray's segment ends at its t_max.
    #[test]
    fn vector_secondary_segments_equal_the_scalar_segments() {
        let mut rng = Rng(31);
        let mut clipped = 0;
        for _ in 0..5000 {
            let root = random_root(&mut rng);
            let levels = 1 + rng.below(6) as u32;
            let rays = hard_secondary(&mut rng, &root, levels);
            let t = tree_from_coords(root, 2, &[[1, 2, 3]]);
            let v = Segments::new_secondary(&t, &rays);
            for k in 0..8 {
                let want = (rays.valid >> k & 1 != 0)
                    .then(|| Segment::new_bounded(&root, rays.origins[k], rays.dirs[k], rays.t_max[k]))
                    .flatten();
                assert_eq!(v.hit_root >> k & 1 != 0, want.is_some(), "lane {k} of {rays:?}");
                let Some(w) = want else { continue };
                let same = |a: f32, b: f32| a.to_bits() == b.to_bits();
                for axis in 0..3 {
                    assert!(same(lanes(v.a[axis])[k], w.a[axis]), "a, lane {k} of {rays:?}");
                    assert!(same(lanes(v.d[axis])[k], w.d[axis]), "d, lane {k} of {rays:?}");
                    assert!(same(lanes(v.inv[axis])[k], w.inv[axis]), "inv, lane {k} of {rays:?}");
                }
                assert!(same(v.t0[k], w.t0) && same(v.len[k], w.len), "t0/len, lane {k} of {rays:?}");
                let end = w.t0 + w.len;
                assert!(end <= rays.t_max[k] * (1.0 + 1e-6), "lane {k} ends at {end} past {}", rays.t_max[k]);
                if rays.t_max[k].is_finite() && rays.t_max[k] > w.t0 {
                    clipped += 1;
                }
            }
        }
        assert!(clipped > 1000, "only {clipped} lanes were clipped");
    }

    /// The vector segment set-up is the scalar one lane for lane, bit for bit,
    /// including directions with subnormal and tiny components (whose inverses
    /// overflow and whose slab parameters are NaN), signed zeros, and origins
    /// on the root's faces, edges and corners.
    #[test]
    fn vector_segments_equal_the_scalar_segments() {
        let mut rng = Rng(13);
        let odd = [0.0f32, -0.0, 1e-40, -1e-40, 1e-30, -1e-25, 1e-20, 3e-38, 1.0, -1.0, 0.5];
        let mut hits = 0;
        for i in 0..20_000 {
            let root = match i % 3 {
                0 => random_root(&mut rng),
                1 => RootCube { min: Vec3::splat(-1e6), size: 1e-3 },
                _ => RootCube { min: Vec3::ZERO, size: 1.0 },
            };
            let mut origin =
                root.min + Vec3::new(rng.f32(), rng.f32(), rng.f32()) * root.size * 3.0 - root.size;
            for axis in 0..3 {
                match rng.below(4) {
                    0 => origin[axis] = root.min[axis],
                    1 => origin[axis] = root.max()[axis],
                    _ => {}
                }
            }
            let dirs = [0; 8].map(|_| {
                let mut d = rng.dir();
                for axis in 0..3 {
                    if rng.below(3) == 0 {
                        d[axis] = odd[rng.below(odd.len() as u64) as usize];
                    }
                }
                d
            });
            let rays = RayPacket::new(origin, dirs, rng.below(256) as u8);
            let t = tree_from_coords(root, 2, &[[1, 2, 3]]);
            let v = Segments::new(&t, &rays);
            for (k, &dir) in dirs.iter().enumerate() {
                let want = (rays.valid >> k & 1 != 0).then(|| Segment::new(&root, origin, dir)).flatten();
                assert_eq!(v.hit_root >> k & 1 != 0, want.is_some(), "lane {k} of {rays:?}");
                let Some(w) = want else { continue };
                hits += 1;
                let same = |a: f32, b: f32| a.to_bits() == b.to_bits();
                for axis in 0..3 {
                    assert!(same(lanes(v.a[axis])[k], w.a[axis]), "a, lane {k} of {rays:?}");
                    assert!(same(lanes(v.d[axis])[k], w.d[axis]), "d, lane {k} of {rays:?}");
                    assert!(same(lanes(v.inv[axis])[k], w.inv[axis]), "inv, lane {k} of {rays:?}");
                }
                assert!(
                    same(v.t0[k], w.t0) && same(v.len[k], w.len),
                    "t0/len {} {} vs {} {}, lane {k} of {rays:?}",
                    v.t0[k],
                    v.len[k],
                    w.t0,
                    w.len
                );
            }
        }
        assert!(hits > 20_000, "only {hits} lanes met the root");
    }

    #[test]
    fn deep_trees_match_scalar() {
        let mut rng = Rng(11);
        for &levels in &[12u32, 16, 21] {
            let root = RootCube { min: Vec3::splat(-3.0), size: 6.0 };
            let t = random_tree(&mut rng, root, levels, 3, 1 << levels.saturating_sub(14));
            for _ in 0..3000 {
                let rays = hard_packet(&mut rng, &root, levels);
                assert_same::<Packet>(&t, &rays, levels);
                assert_same::<PacketFast>(&t, &rays, levels);
                // The same hard cases on packet-fast's shared-order path.
                assert_same::<PacketFast>(&t, &coherent(rays), levels);
            }
        }
    }

    #[test]
    fn packet_agrees_with_the_reference() {
        let mut rng = Rng(12);
        for i in 0..20 {
            let levels = 3 + (i % 5) as u32;
            let root = random_root(&mut rng);
            let t = random_tree(&mut rng, root, levels, 6 + i % 10, 1 + (i % 3) as u32);
            let mut rays = random_rays(&mut rng, &root, 10_000);
            rays.extend(hard_rays(&mut rng, &root, levels, 10_000));
            let bad = check_against_reference::<Packet, _>(&t, levels, &rays);
            assert!(bad.is_empty(), "tree {i}: {} disagree, e.g. {:?}", bad.len(), &bad[..bad.len().min(3)]);
            let bad = check_against_reference::<PacketFast, _>(&t, levels, &rays);
            assert!(
                bad.is_empty(),
                "fast, tree {i}: {} disagree, e.g. {:?}",
                bad.len(),
                &bad[..bad.len().min(3)]
            );
        }
    }

    /// The vector sort bits are the scalar ones lane by lane, ties included, and
    /// `push_back_to_front` lists the children the thesis's text names: the one
    /// rule that the scalar, `packet` and `packet-fast`'s tied rays share.
    #[test]
    fn sort_bits_and_child_order_are_one_rule() {
        let mut rng = Rng(14);
        let vals = [0.0f32, 0.25, 0.5, 0.75, 1.0, f32::MAX];
        for _ in 0..20_000 {
            let t: [[f32; 8]; 3] =
                [0; 3].map(|_| [0; 8].map(|_| vals[rng.below(vals.len() as u64) as usize]));
            let v = t.map(f32x8::new);
            let (tmin, tmax) = (vmin(vmin(v[0], v[1]), v[2]), vmax(vmax(v[0], v[1]), v[2]));
            let (pf, pl) = sort_bits_x8(v, tmin, tmax);
            let lanes = pf.to_array().into_iter().zip(pl.to_array());
            for (k, (pf, pl)) in lanes.enumerate() {
                let s = [t[0][k], t[1][k], t[2][k]];
                let (smin, smax) = (s[0].min(s[1]).min(s[2]), s[0].max(s[1]).max(s[2]));
                let want = super::super::scalar::sort_bits(s, smin, smax);
                assert_eq!((pf as usize, pl as usize), want, "{s:?}");
            }
        }
        let list = |ma, mb, pf, pl| {
            let mut out = Vec::new();
            push_back_to_front(ma, mb, pf, pl, [0, 1, 2, 3, 4], |c, a, b| out.push((c, a, b)));
            out.reverse();
            out
        };
        // Front to back: A, A ⊕ P_first, B ⊕ P_last, B with consecutive segments.
        assert_eq!(list(0, 7, 4, 1), vec![(0, 0, 1), (4, 1, 2), (6, 2, 3), (7, 3, 4)]);
        assert_eq!(list(2, 3, 1, 4), vec![(2, 0, 1), (3, 1, 4)]);
        assert_eq!(list(5, 6, 1, 4), vec![(5, 0, 1), (4, 1, 2), (6, 2, 4)]);
        assert_eq!(list(6, 6, 4, 1), vec![(6, 0, 4)]);
    }

    #[test]
    fn empty_tree_and_empty_packets_miss() {
        let root = RootCube { min: Vec3::ZERO, size: 1.0 };
        let empty = tree_from_coords(root, 3, &[]);
        let rays = RayPacket::new(Vec3::splat(-1.0), [Vec3::ONE.normalize(); 8], 0xFF);
        assert_eq!(Packet::trace(&empty, &rays, 3, &mut LaneCounters::default()), [Hit::MISS; 8]);
        let t = tree_from_coords(root, 3, &[[1, 2, 3]]);
        assert_same::<Packet>(&t, &RayPacket { valid: 0, ..rays }, 3);
    }
}
