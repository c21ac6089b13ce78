//! A faster packet traversal than the thesis's (section 2.2, appendix A.1.3–A.1.5):
//! the same eight rays, stack of vector entries, masks R and S and per-ray
//! arithmetic, but no regrouping. It exists because profiling the literal
//! traversal showed where its time goes (README, "Traversals"): near the leaves its
//! groups shrink to one or two rays, and a child that two groups enter is pushed
//! and visited once per group.
//!
//! When every ray of a packet moves the same way along each axis (the rule for
//! primary rays of a 4×2 pixel block), one child order is front to back for all of
//! them: along its path a ray only moves from the child on its entry side of a
//! plane to the other, so ordering the children by their index with the
//! direction's sign bits flipped, descending, lists every ray's children in that
//! ray's own order. So each node visit pushes each child once, with the mask of
//! the rays that enter it and their segments, and no node is visited twice.
//!
//! A ray's segment in child c is the slab intersection of its halves of the three
//! centre planes. The halves come from the same sign masks P1…P6 and clamped plane
//! parameters as the scalar traversal's, so the segment ends are the scalar's
//! t_in, t_first…, t_out exactly, and a child is entered exactly when it is on
//! the scalar's list — except at a tie, where two planes are crossed at the same
//! parameter: the slabs then also admit the zero-length cell the scalar's sort
//! bits skip. Tied rays (rare: edges and corners) take the scalar's list instead.
//! Packets whose rays move both ways along an axis run the literal traversal.
//! The equivalence tests hold it to the scalar traversal bit for bit.
//!
//! Children no ray descends into (at the stop depth, or where every ray's
//! level of detail stops it) are not pushed: they are taken front to back in
//! their parent's visit, in the order the stack would pop them.

use super::leaf::LeafShape;
use super::packet::{
    trace_literal, trace_packet, trace_packet_from, trace_packet_secondary, Entry, LodLines, PacketLoop,
    Segments,
};
use super::shared_order::{flip_of, scalar_lists, trace_shared, SharedPacket};
use super::simd::{bits, f32x8, vmax, vmin};
use super::{trace_halves, Counters, Hit, RayPacket, SecondaryPacket, Traversal};
use crate::octree::{Descriptor, NodeStore};

/// The packet traversal with one shared child order.
pub struct PacketFast;

impl Traversal for PacketFast {
    const NAME: &'static str = "packet-fast";

    // Kept out of the tile loop it is called from: inlined there (as happened
    // once the frame loop was instantiated in the binary's crate) it took 2.6 %
    // more instructions per frame (callgrind, d10.svo, 512x384: 424.9 M against
    // 414.2 M, the count before and with this attribute).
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

    /// The same loops: the shared child order depends on the rays'
    /// directions alone, not on where each starts, so it holds for secondary
    /// rays with their own origins whenever they move one way along each axis
    /// (shadow rays toward a directional light share one direction).
    #[inline(never)]
    fn trace_secondary<S: NodeStore + ?Sized, C: Counters>(
        store: &S,
        rays: &SecondaryPacket,
        stop_depth: u32,
        counters: &mut C,
    ) -> [Hit; 8] {
        trace_packet_secondary::<Self, S, C>(store, rays, stop_depth, counters)
    }

    const SIXTEEN: bool = cfg!(target_feature = "avx2");

    fn trace16<L: LeafShape, S: NodeStore + ?Sized, C: Counters>(
        store: &S,
        top: &RayPacket,
        bottom: &RayPacket,
        near: f32,
        stop_depth: u32,
        counters: &mut C,
    ) -> [Hit; 16] {
        match super::packet_fast16::trace16::<L, S, C>(store, top, bottom, near, stop_depth, counters) {
            Some(hits) => hits,
            None => trace_halves::<Self, L, S, C>(store, top, bottom, near, stop_depth, counters),
        }
    }
}

impl PacketLoop for PacketFast {
    #[inline(always)]
    fn run<L: LeafShape, const LOD: bool, S: NodeStore + ?Sized, C: Counters>(
        store: &S,
        seg: &Segments,
        lod: &LodLines,
        stop_depth: u32,
        counters: &mut C,
    ) -> [Hit; 8] {
        trace_segments::<L, LOD, S, C>(store, seg, lod, stop_depth, counters)
    }
}

/// The loops from a packet's segments: one child order for the whole packet
/// where its rays allow it, the literal traversal's regrouping otherwise;
/// with `LOD`, rays also stop where [`LodLines::stops`].
#[inline(always)]
fn trace_segments<L: LeafShape, const LOD: bool, S: NodeStore + ?Sized, C: Counters>(
    store: &S,
    seg: &Segments,
    lod: &LodLines,
    stop_depth: u32,
    counters: &mut C,
) -> [Hit; 8] {
    let mut out = [Hit::MISS; 8];
    if seg.hit_root == 0 {
        return out;
    }
    match shared_order(seg) {
        Some(flip) => {
            trace_shared::<Segments, L, LOD, S, C>(store, seg, lod, flip, stop_depth, counters, &mut out)
        }
        None => return trace_literal::<L, LOD, S, C>(store, seg, lod, stop_depth, counters),
    }
    out
}

/// [`flip_of`] the packet's rays.
#[inline(always)]
fn shared_order(seg: &Segments) -> Option<usize> {
    let moves = |axis: usize| {
        let d = seg.d[axis];
        (bits(d.simd_lt(f32x8::ZERO)) & seg.hit_root, bits(d.simd_gt(f32x8::ZERO)) & seg.hit_root)
    };
    flip_of([moves(0), moves(1), moves(2)])
}

impl SharedPacket for Segments {
    type V = f32x8;
    type M = u8;
    // Read at the pop: read at the push, the portable build's frame took
    // 1.03–1.04× the time (the framed dragon at 10 levels, side by side).
    const READ_AHEAD: bool = false;
    type Lod = LodLines;
    type Halves = ChildHalves;
    type Out = [Hit; 8];

    #[inline(always)]
    fn hit_root(&self) -> u8 {
        self.hit_root
    }
    #[inline(always)]
    fn root(&self, r: u8) -> Entry {
        Entry::root(self.start, r)
    }
    #[inline(always)]
    fn lod_stops(lod: &LodLines, depth: u32, tin: f32x8, r: u8) -> u8 {
        lod.stops(depth, tin, r)
    }
    #[inline(always)]
    fn record(&self, out: &mut [Hit; 8], node: u32, tin: f32x8, r: u8) {
        Segments::record(self, out, node, tin, r)
    }
    #[inline(always)]
    fn record_leaf<L: LeafShape, S: NodeStore + ?Sized>(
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
        Segments::record_leaf::<L, S>(self, store, read, out, node, leaf, depth, centre, tin, tout, r)
    }
    #[inline(always)]
    fn record_parent<L: LeafShape>(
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
        Segments::record_parent::<L>(self, out, shape, tn, node, resident, centre, half, tin, tout, r)
    }
    #[inline(always)]
    fn child_halves(&self, e: &Entry, r: u8, flip: usize) -> (ChildHalves, u8) {
        child_halves(self, e, r, flip)
    }
    #[inline(always)]
    fn child(halves: &ChildHalves, i: usize) -> (f32x8, f32x8, u8) {
        halves.child(i)
    }
}

/// The rays' halves of the centre planes of the node of `e` for the rays of
/// `r` (its live ones), and the children (by flipped index) whose three
/// sides some ray's segment touches: a visit's vector work and lane
/// bitfields, before the node's own children are known.
#[inline(always)]
fn child_halves(seg: &Segments, e: &Entry, r: u8, flip: usize) -> (ChildHalves, u8) {
    let Entry { tin, tout, planes, .. } = *e;
    let [ax, ay, az] = seg.a;
    let [dx, dy, dz] = seg.d;
    let [ix, iy, iz] = seg.inv;
    // Per axis, all lanes set where the rays move down.
    let down = [4, 2, 1].map(|bit| if flip & bit != 0 { 0xffu8 } else { 0 });
    let [px, py, pz] = planes.map(f32x8::splat);
    // The scalar's sign masks and clamped plane parameters, lane by lane.
    let (lin_x, lin_y, lin_z) =
        ((ax + tin * dx).simd_lt(px), (ay + tin * dy).simd_lt(py), (az + tin * dz).simd_lt(pz));
    let (lout_x, lout_y, lout_z) =
        ((ax + tout * dx).simd_lt(px), (ay + tout * dy).simd_lt(py), (az + tout * dz).simd_lt(pz));
    let [bin_x, bin_y, bin_z] = [lin_x, lin_y, lin_z].map(bits);
    let [bout_x, bout_y, bout_z] = [lout_x, lout_y, lout_z].map(bits);
    let (cx, cy, cz) = (bin_x ^ bout_x, bin_y ^ bout_y, bin_z ^ bout_z);
    // Where a plane is not crossed the parameter is never used, so it needs no
    // write mask (it may even be NaN, for a zero direction component).
    let cross = |plane: f32x8, a: f32x8, inv: f32x8| vmin(vmax((plane - a) * inv, tin), tout);
    let (tx, ty, tz) = (cross(px, ax, ix), cross(py, ay, iy), cross(pz, az, iz));
    // Which side of each plane a ray's segment touches, as lane bitfields,
    // indexed by the bit of the flipped child index i = c ⊕ flip: 1 is the
    // side the rays enter from (below when moving up, above when moving
    // down), 0 the one they leave by. Flipped indices are the order
    // children are taken in, so a child's halves are read with i's bits
    // and no branch on the direction: as arrays chosen per axis by `flip`
    // they were built in one branch per axis and copied into place
    // (callgrind counted 12 spill stores and 12 copies a visit). With the
    // point-side bits flipped where the rays move down, a set bit says the
    // ray is on the entry side at that end, so no choice per axis is left.
    let sides = |bin: u8, bout: u8, f: u8| {
        let (fin, fout) = (bin ^ f, bout ^ f);
        [!(fin & fout), fin | fout]
    };
    let sx = sides(bin_x, bout_x, down[0]);
    let sy = sides(bin_y, bout_y, down[1]);
    let sz = sides(bin_z, bout_z, down[2]);
    // A ray's interval on each side it touches. All rays move one way, so
    // each plane has an entry side: a ray there stays from t_in until it
    // crosses at t (or to t_out), and the exit side runs from t (or t_in,
    // for a ray that starts there and so cannot cross) to t_out. Lanes a
    // side bitfield excludes hold junk.
    let (vx, vy, vz) = (lin_x ^ lout_x, lin_y ^ lout_y, lin_z ^ lout_z);
    let halves = |crossed: f32x8, t: f32x8| ([crossed.select(t, tin), tin], [tout, crossed.select(t, tout)]);
    let (lo_x, hi_x) = halves(vx, tx);
    let (lo_y, hi_y) = halves(vy, ty);
    let (lo_z, hi_z) = halves(vz, tz);
    // Only a ray crossing two planes can tie. The three compares cost
    // less than a branch on whether any ray crosses two, which near the
    // root is taken about as often as not.
    let tied = r & bits((tx.simd_eq(ty) & vx & vy) | (ty.simd_eq(tz) & vy & vz) | (tx.simd_eq(tz) & vx & vz));
    // The rays whose segments touch each child's three sides: a superset of
    // those entering it, in scalar bit arithmetic, so that the vector test
    // runs only for the (existing) children some ray may enter. Tied rays
    // may enter only the children on the scalar's list.
    let (mut touch, mut touched) = touch_masks(r, sx, sy, sz);
    if tied != 0 {
        let keep = scalar_lists(tied, [cx, cy, cz], [bin_x, bin_y, bin_z], [tx, ty, tz], flip);
        touch &= u64::from_le_bytes(keep);
        touched = nonzero_bytes(touch);
    }
    (ChildHalves { lo: [lo_x, lo_y, lo_z], hi: [hi_x, hi_y, hi_z], touch }, touched)
}

/// The rays' halves of a node's three centre planes (index 1 the side they
/// enter from, 0 the side they leave by), and per child, by flipped index,
/// the rays that touch its sides.
pub(crate) struct ChildHalves {
    lo: [[f32x8; 2]; 3],
    hi: [[f32x8; 2]; 3],
    touch: u64,
}

impl ChildHalves {
    /// The segments of the child of flipped index `i` (the slab intersection
    /// of its three halves) and the rays that enter it: the slab test drops
    /// the children a ray's plane order skips.
    #[inline(always)]
    fn child(&self, i: usize) -> (f32x8, f32x8, u8) {
        let (bx, by, bz) = (i >> 2, (i >> 1) & 1, i & 1);
        let (lo, hi) = (&self.lo, &self.hi);
        let tin = vmax(lo[0][bx], vmax(lo[1][by], lo[2][bz]));
        let tout = vmin(hi[0][bx], vmin(hi[1][by], hi[2][bz]));
        (tin, tout, (self.touch >> (8 * i)) as u8 & bits(tin.simd_le(tout)))
    }
}

/// Per child i, in byte i: the rays of `r` whose segments touch i's side of all
/// three planes (`s*[b]` for i's bit b of that axis); and bit i set where byte
/// i is not zero. Eight bytes at once rather than a loop over the children:
/// with SSSE3, three byte shuffles of one vector holding the six sides;
/// without, each axis's two sides, packed where their bytes start, are copied
/// to all their bytes by one multiplication (no two copies overlap, so no
/// carries).
#[inline(always)]
fn touch_masks(r: u8, sx: [u8; 2], sy: [u8; 2], sz: [u8; 2]) -> (u64, u8) {
    #[cfg(target_feature = "ssse3")]
    {
        use super::simd::u8x16;
        // Byte i of each index vector picks i's side of one axis: x is bit 2,
        // y bit 1, z bit 0 of i.
        const X: u8x16 = u8x16::new([0, 0, 0, 0, 1, 1, 1, 1, 6, 6, 6, 6, 6, 6, 6, 6]);
        const Y: u8x16 = u8x16::new([2, 2, 3, 3, 2, 2, 3, 3, 6, 6, 6, 6, 6, 6, 6, 6]);
        const Z: u8x16 = u8x16::new([4, 5, 4, 5, 4, 5, 4, 5, 6, 6, 6, 6, 6, 6, 6, 6]);
        let v = u8x16::new([sx[0] & r, sx[1] & r, sy[0], sy[1], sz[0], sz[1], 0, 0, 0, 0, 0, 0, 0, 0, 0, 0]);
        let t = v.shuffle(X) & v.shuffle(Y) & v.shuffle(Z);
        let empty = t.simd_eq(u8x16::ZERO).to_bitmask() as u8;
        (bytemuck::cast::<u8x16, [u64; 2]>(t)[0], !empty)
    }
    #[cfg(not(target_feature = "ssse3"))]
    {
        let wide = |v: u8| v as u64;
        // Byte i holds the side its index bit names: x is bit 2, y bit 1, z bit 0.
        let x = (wide(sx[0] & r) | wide(sx[1] & r) << 32) * 0x0101_0101;
        let y = (wide(sy[0]) | wide(sy[1]) << 16) * 0x0000_0101_0000_0101;
        let z = (wide(sz[0]) | wide(sz[1]) << 8) * 0x0001_0001_0001_0001;
        let touch = x & y & z;
        (touch, nonzero_bytes(touch))
    }
}

/// Bit c set where byte c of `v` is not zero.
#[inline(always)]
fn nonzero_bytes(v: u64) -> u8 {
    const LOW7: u64 = 0x7f7f_7f7f_7f7f_7f7f;
    let high = (((v & LOW7) + LOW7) | v) & !LOW7;
    // Gathers bit 7 of every byte into the top byte; no two products overlap.
    ((high >> 7).wrapping_mul(0x0102_0408_1020_4080) >> 56) as u8
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geom::RootCube;
    use crate::traverse::shared_order::TIED;
    use crate::traverse::testing::*;
    use glam::Vec3;
    use proptest::prelude::{any, proptest, ProptestConfig};

    fn takes_shared_path(t: &(impl crate::octree::NodeStore + ?Sized), rays: &RayPacket) -> bool {
        shared_order(&Segments::new(t, rays)).is_some()
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(256))]
        #[test]
        fn shared_order_matches_scalar_on_hard_coherent_packets(seed in any::<u64>(), levels in 1u32..8) {
            let mut rng = Rng(seed);
            let root = random_root(&mut rng);
            let t = mangled_tree(&mut rng, root, levels);
            for _ in 0..64 {
                let rays = coherent(hard_packet(&mut rng, &root, levels));
                assert!(takes_shared_path(&t, &rays), "{rays:?}");
                let stop = if rng.below(3) == 0 { rng.below(levels as u64 + 1) as u32 } else { levels };
                assert_same::<PacketFast>(&t, &rays, stop);
                if rng.below(2) == 0 {
                    let rays = RayPacket { lod: random_lod(&mut rng, levels), ..rays };
                    assert_same::<PacketFast>(&t, &rays, stop);
                }
            }
        }
    }

    #[test]
    fn tied_rays_take_the_scalar_list_and_still_match() {
        let before = TIED.with(|n| n.get());
        let mut rng = Rng(21);
        for levels in 1..8 {
            for _ in 0..50 {
                let root = random_root(&mut rng);
                let t = mangled_tree(&mut rng, root, levels);
                for _ in 0..50 {
                    let rays = coherent(hard_packet(&mut rng, &root, levels));
                    assert_same::<PacketFast>(&t, &rays, levels);
                }
            }
        }
        let tied = TIED.with(|n| n.get()) - before;
        assert!(tied > 100, "only {tied} tied rays: the tie path is not being exercised");
    }

    #[test]
    fn packets_moving_both_ways_fall_back_to_the_literal_traversal() {
        let root = RootCube { min: Vec3::ZERO, size: 1.0 };
        let t = tree_from_coords(root, 3, &[[1, 2, 3], [6, 6, 6], [0, 7, 2]]);
        let origin = Vec3::new(0.5, 0.5, -1.0);
        let mut dirs = [Vec3::Z; 8];
        dirs[3] = Vec3::new(0.1, 0.0, 1.0).normalize();
        dirs[5] = Vec3::new(-0.1, -0.0, 1.0).normalize();
        let rays = RayPacket::new(origin, dirs, 0xFF);
        assert!(!takes_shared_path(&t, &rays));
        assert_same::<PacketFast>(&t, &rays, 3);
        // Zero components constrain nothing: ±0 lanes share the order.
        dirs[5] = Vec3::new(-0.0, 0.0, 1.0);
        let rays = RayPacket::new(origin, dirs, 0xFF);
        assert!(takes_shared_path(&t, &rays));
        assert_same::<PacketFast>(&t, &rays, 3);
    }

    #[test]
    fn touch_masks_and_nonzero_bytes_agree_with_a_loop_over_children() {
        let mut rng = Rng(23);
        for _ in 0..20_000 {
            let mut b = || rng.below(256) as u8;
            let (r, sx, sy, sz) = (b(), [b(), b()], [b(), b()], [b(), b()]);
            let keep = [0; 8].map(|_| if rng.below(4) == 0 { rng.below(256) as u8 } else { 0xff });
            let (got, touched) = touch_masks(r, sx, sy, sz);
            let kept = got & u64::from_le_bytes(keep);
            let (mut want_touched, mut want_kept) = (0u8, 0u8);
            for c in 0..8 {
                let want = r & sx[c >> 2] & sy[(c >> 1) & 1] & sz[c & 1];
                assert_eq!((got >> (8 * c)) as u8, want);
                want_touched |= ((want != 0) as u8) << c;
                want_kept |= ((want & keep[c] != 0) as u8) << c;
            }
            assert_eq!(touched, want_touched);
            assert_eq!(nonzero_bytes(got), want_touched);
            assert_eq!(nonzero_bytes(kept), want_kept);
        }
        for v in [0u64, u64::MAX, 0x8000_0000_0000_0000, 0x0000_0000_0000_0001, 0x0100_0080_0000_ff00] {
            let want = (0..8).fold(0u8, |m, c| m | ((((v >> (8 * c)) & 0xff) != 0) as u8) << c);
            assert_eq!(nonzero_bytes(v), want, "{v:#x}");
        }
    }
}
