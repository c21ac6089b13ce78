//! `packet-fast` on sixteen rays, a 4×4 pixel block: the shared-order loop
//! (`shared_order::trace_shared`, thesis 2.2, appendix A.1.3–A.1.5, without
//! regrouping) on `f32x16` vectors and `u16` lane bitfields, for the primary
//! rays of builds with AVX2 or AVX-512 ([`PacketFast::SIXTEEN`](super::Traversal::SIXTEEN)).
//! This module holds what is sixteen lanes wide: the segments, a visit's
//! plane tests and touch masks, and the lane loops' set-up.
//!
//! Why: the two 4×2 halves of a block share the nodes near the root (packets
//! stay whole down to depth 5; README, "Where a visit's work goes"), so one
//! visit does for both what two did. With AVX-512 an `f32x16` operation is
//! one instruction, as an `f32x8` one is; with AVX2 it is two, and the
//! shared visits still pay for the visits the halves do not share (0.88× the
//! time of eight-ray packets, against 0.73–0.76× with AVX-512, the framed
//! dragon at 10 levels); with SSE2 alone it is four, and they do not (1.08×): there
//! the frame loop keeps eight-ray packets (README, "Measured", stop 31).
//!
//! Every lane does the eight-ray loop's float operations on the same values
//! (the segments are one sixteen-lane `packet::clip`, the set-up
//! `Segments::new` runs on eight lanes), so each half
//! of the hits is bit for bit `packet-fast`'s, and so the scalar traversal's;
//! the tests hold it to that on hard packets. Packets whose rays move both
//! ways along an axis are traced as two eight-ray packets.

use super::leaf::{cell_span_lanes, half_of, parent_cell, LeafShape};
use super::packet::{clip, leaf_shape, start_of, Entry, Lanes};
use super::scalar::{lod_coef, voxel_origin};
use super::shared_order::{flip_of, scalar_lists, trace_shared, SharedPacket};
use super::simd::{f32x8, Floats};
use super::{Counters, Hit, RayPacket};
use crate::octree::{Descriptor, NodeStore};
use glam::Vec3;
use wide::{f32x16, u16x8};

type F = f32x16;

/// The lane bits of a comparison mask.
#[inline(always)]
fn bits16(m: F) -> u16 {
    m.to_bitmask() as u16
}

/// Lane `k` of a vector in memory.
#[inline(always)]
fn lane16(v: &F, k: usize) -> f32 {
    bytemuck::cast_ref::<F, [f32; 16]>(v)[k]
}

#[inline(always)]
fn split(v: F) -> [f32x8; 2] {
    let a = v.to_array();
    [f32x8::new(a[..8].try_into().unwrap()), f32x8::new(a[8..].try_into().unwrap())]
}

/// The sixteen rays' segments: [`Segments`](super::packet::Segments) of the
/// two halves, lane for lane.
struct Seg16 {
    a: [F; 3],
    d: [F; 3],
    inv: [F; 3],
    t0: [f32; 16],
    len: [f32; 16],
    hit_root: u16,
    start: F,
}

impl Seg16 {
    /// `Segments::new` and `Segments::start_at` of the two halves, in one
    /// clip of sixteen lanes ([`clip`]: each lane's operations and bits are
    /// the eight-lane clip's). With AVX-512 the frame takes 0.944–1.000× the
    /// time it took when the halves' eight-lane segments were joined (the
    /// framed dragon at 10 levels, one thread each, side by side, 10 rounds).
    #[inline(always)]
    fn new<S: NodeStore + ?Sized>(store: &S, top: &RayPacket, bottom: &RayPacket, near: f32) -> Seg16 {
        let cube = store.root_cube();
        let (o0, o1) =
            (voxel_origin(&cube, top.origin).to_array(), voxel_origin(&cube, bottom.origin).to_array());
        let o = |k: usize| F::from_fn(|l| if l < 8 { o0[k] } else { o1[k] });
        let valid = top.valid as u32 | (bottom.valid as u32) << 8;
        let c = clip::<F>(&cube, [o(0), o(1), o(2)], dirs16(&top.dirs, &bottom.dirs), None, valid);
        let (start, ended) = start_of(near, c.t0, c.len);
        Seg16 {
            a: c.a,
            d: c.d,
            inv: c.inv,
            t0: c.t0.to_array(),
            len: c.len.to_array(),
            hit_root: (c.hit_root & !ended) as u16,
            start,
        }
    }

    /// Lane `k`'s segment origin and direction.
    #[inline(always)]
    fn ray(&self, k: usize) -> ([f32; 3], [f32; 3]) {
        let (a, d) = (&self.a, &self.d);
        (
            [lane16(&a[0], k), lane16(&a[1], k), lane16(&a[2], k)],
            [lane16(&d[0], k), lane16(&d[1], k), lane16(&d[2], k)],
        )
    }
}

/// Sixteen directions, the two halves' eight, as [`clip`] reads them (by
/// lane and axis). Written per instruction set, for the code LLVM makes of
/// each: with AVX-512 read from the halves' `Vec3`s as they are, 0.96× the
/// time of the arrays below (the framed dragon at 10 levels, runs
/// alternating); with AVX2 those reads stay a loop of sixteen lanes (3.4 M
/// more instructions in a 512×384 frame), and the arrays filled by a loop
/// of eight, unrolled, are the one.
#[cfg(target_feature = "avx512f")]
#[inline(always)]
fn dirs16<'a>(top: &'a [Vec3; 8], bottom: &'a [Vec3; 8]) -> impl Fn(usize, usize) -> f32 + 'a {
    let half = move |l: usize| if l < 8 { top } else { bottom };
    move |l, k| half(l)[l & 7][k]
}

#[cfg(not(target_feature = "avx512f"))]
#[inline(always)]
fn dirs16<'a>(top: &'a [Vec3; 8], bottom: &'a [Vec3; 8]) -> impl Fn(usize, usize) -> f32 + 'a {
    let mut v = [[0f32; 16]; 3];
    for (l, (t, b)) in top.iter().zip(bottom).enumerate() {
        (v[0][l], v[1][l], v[2][l]) = (t.x, t.y, t.z);
        (v[0][l + 8], v[1][l + 8], v[2][l + 8]) = (b.x, b.y, b.z);
    }
    move |l, k| v[k][l]
}

/// [`LodLines`](super::packet::LodLines) on sixteen lanes.
struct Lod16 {
    bias: F,
    slope: F,
}

impl Lod16 {
    const OFF: Lod16 = Lod16 { bias: F::ZERO, slope: F::ZERO };

    #[inline(always)]
    fn new<S: NodeStore + ?Sized>(store: &S, seg: &Seg16, lod: f32) -> Lod16 {
        let k = F::splat(lod_coef(&store.root_cube(), lod));
        Lod16 { bias: k * F::new(seg.t0), slope: k * F::new(seg.len) }
    }

    #[inline(always)]
    fn stops(&self, depth: u32, tin: F, r: u16) -> u16 {
        r & bits16(F::splat(half_of(depth)).simd_le(self.bias + self.slope * tin))
    }
}

/// A stack entry for sixteen rays.
type E16 = Entry<F, u16>;

/// [`Traversal::trace16`](super::Traversal::trace16) of `packet-fast`: `top` is
/// lanes 0–7 (pixel rows y and y + 1 of the block), `bottom` lanes 8–15 (rows
/// y + 2 and y + 3), both with the same level of detail; each ray starts at
/// `near` as in [`Traversal::trace_from`](super::Traversal::trace_from) (0:
/// from the root's entry, as `trace_shaped`). `None` where the rays move both
/// ways along an axis: no one child order, so the caller traces the halves.
#[inline(never)]
pub(crate) fn trace16<L: LeafShape, S: NodeStore + ?Sized, C: Counters>(
    store: &S,
    top: &RayPacket,
    bottom: &RayPacket,
    near: f32,
    stop_depth: u32,
    counters: &mut C,
) -> Option<[Hit; 16]> {
    let mut out = [Hit::MISS; 16];
    if store.is_empty() {
        return Some(out);
    }
    let seg = Seg16::new(store, top, bottom, near);
    if seg.hit_root == 0 {
        return Some(out);
    }
    let flip = shared_order16(&seg)?;
    if top.lod > 0.0 {
        let lod = Lod16::new(store, &seg, top.lod);
        trace_shared16::<L, true, S, C>(store, &seg, &lod, flip, stop_depth, counters, &mut out);
    } else {
        trace_shared16::<L, false, S, C>(store, &seg, &Lod16::OFF, flip, stop_depth, counters, &mut out);
    }
    Some(out)
}

/// [`flip_of`] the block's rays.
#[inline(always)]
fn shared_order16(seg: &Seg16) -> Option<usize> {
    let moves = |axis: usize| {
        let d = seg.d[axis];
        (bits16(d.simd_lt(F::ZERO)) & seg.hit_root, bits16(d.simd_gt(F::ZERO)) & seg.hit_root)
    };
    flip_of([moves(0), moves(1), moves(2)])
}

/// The shared-order loop on sixteen lanes.
#[inline(never)]
fn trace_shared16<L: LeafShape, const LOD: bool, S: NodeStore + ?Sized, C: Counters>(
    store: &S,
    seg: &Seg16,
    lod: &Lod16,
    flip: usize,
    stop_depth: u32,
    counters: &mut C,
    out: &mut [Hit; 16],
) {
    trace_shared::<Seg16, L, LOD, S, C>(store, seg, lod, flip, stop_depth, counters, out)
}

impl SharedPacket for Seg16 {
    type V = F;
    type M = u16;
    // The framed dragon at 10 levels, one thread each, side by side: with
    // AVX-512 0.94–1.01× the time (cubes), 0.95–0.96× (planes), with
    // level of detail at 8 and 12 levels 0.98–0.99× and 0.99–1.03×; with
    // AVX2 alone 0.95–1.06× and 3 % more instructions, so only with AVX-512.
    const READ_AHEAD: bool = cfg!(target_feature = "avx512f");
    type Lod = Lod16;
    type Halves = Halves16;
    type Out = [Hit; 16];

    #[inline(always)]
    fn hit_root(&self) -> u16 {
        self.hit_root
    }
    #[inline(always)]
    fn root(&self, r: u16) -> E16 {
        E16::root(self.start, r)
    }
    #[inline(always)]
    fn lod_stops(lod: &Lod16, depth: u32, tin: F, r: u16) -> u16 {
        lod.stops(depth, tin, r)
    }
    #[inline(always)]
    fn record(&self, out: &mut [Hit; 16], node: u32, tin: F, mut r: u16) {
        let t = tin.to_array();
        while r != 0 {
            let k = r.trailing_zeros() as usize;
            r &= r - 1;
            out[k] = Hit { node, t: self.t0[k] + t[k] * self.len[k] };
        }
    }

    #[inline(always)]
    fn record_leaf<L: LeafShape, S: NodeStore + ?Sized>(
        &self,
        store: &S,
        read: bool,
        out: &mut [Hit; 16],
        node: u32,
        leaf: &Descriptor,
        depth: u32,
        centre: [f32; 3],
        tin: F,
        tout: F,
        r: u16,
    ) -> u16 {
        let Some(shape) = leaf_shape::<L, S>(store, read, node, leaf, depth, centre) else {
            self.record(out, node, tin, r);
            return r;
        };
        // All lanes at once where the shape has a vector form and an f32x16
        // operation is one instruction. Plane leaves, runs alternating with
        // lane by lane, 2 threads: with AVX-512 0.943× the time (the 11k-
        // triangle dragon at 8 levels, 5.0 lanes a leaf visit) and 0.961×
        // (the full one at 10, 1.1 lanes); with AVX2 alone 0.966× and 1.012×
        // (1 % more instructions there), so only with AVX-512.
        if cfg!(target_feature = "avx512f") {
            if let Some((met, t)) = L::test16(&shape, &self.a, &self.d, tin, tout) {
                let hit = r & met as u16;
                self.record(out, node, t, hit);
                return hit;
            }
        }
        let (ti, to) = (tin.to_array(), tout.to_array());
        let lanes_of = Lanes { t0: &self.t0, len: &self.len, ti: &ti, to: &to };
        lanes_of.leaf::<L>(&shape, node, |k| self.ray(k), r as u32, out) as u16
    }

    #[inline(always)]
    fn record_parent<L: LeafShape>(
        &self,
        out: &mut [Hit; 16],
        shape: &L::Prepared,
        tn: &Descriptor,
        node: u32,
        resident: bool,
        centre: [f32; 3],
        half: f32,
        tin: F,
        tout: F,
        r: u16,
    ) -> (u16, u16) {
        // Where a ray starts inside the node, its t_in from the node's faces,
        // as the eight-ray loop takes it (`cell_span_lanes`, here on sixteen
        // lanes).
        let started = r & bits16(tin.simd_eq(self.start));
        let tin = if started != 0 {
            F::mask_of(started as u32)
                .select(cell_span_lanes(&self.a, &self.d, &self.inv, centre, half).0, tin)
        } else {
            tin
        };
        let (ti, to) = (tin.to_array(), tout.to_array());
        let lanes_of = Lanes { t0: &self.t0, len: &self.len, ti: &ti, to: &to };
        // All lanes at once, as at the leaves (`record_leaf`): the plane leaf
        // dragon of 11k triangles at 8 levels, runs alternating, 2 threads,
        // 0.87–0.92× the time of the lane loop, the full one at 10 1.00×.
        if cfg!(target_feature = "avx512f") {
            if let Some((met, t)) = L::test16(shape, &self.a, &self.d, tin, tout) {
                // The child cell of each hit point, as `parent_hit` finds it.
                let below =
                    [0, 1, 2].map(|i| bits16((self.a[i] + t * self.d[i]).simd_lt(F::splat(centre[i]))));
                let t = t.to_array();
                let (mut hit, mut descend) = (0, 0);
                let mut m = r as u32 & met;
                while m != 0 {
                    let k = m.trailing_zeros() as usize;
                    m &= m - 1;
                    let bit = |b: u16| ((b >> k) & 1) as usize;
                    let slot = bit(below[0]) << 2 | bit(below[1]) << 1 | bit(below[2]);
                    let (h, w) = lanes_of.parent_outcome(out, k, parent_cell(tn, node, resident, slot, t[k]));
                    (hit, descend) = (hit | h, descend | w);
                }
                return (hit as u16, descend as u16);
            }
        }
        let node_of = (tn, node, resident, centre);
        let (hit, descend) = lanes_of.parent::<L>(shape, node_of, |k| self.ray(k), r as u32, out);
        (hit as u16, descend as u16)
    }
    #[inline(always)]
    fn child_halves(&self, e: &E16, r: u16, flip: usize) -> (Halves16, u8) {
        child_halves16(self, e, r, flip)
    }
    #[inline(always)]
    fn child(halves: &Halves16, i: usize) -> (F, F, u16) {
        halves.child(i)
    }
}

/// `packet_fast::ChildHalves` on sixteen lanes.
struct Halves16 {
    lo: [[F; 2]; 3],
    hi: [[F; 2]; 3],
    touch: [u16; 8],
}

impl Halves16 {
    #[inline(always)]
    fn child(&self, i: usize) -> (F, F, u16) {
        let (bx, by, bz) = (i >> 2, (i >> 1) & 1, i & 1);
        let (lo, hi) = (&self.lo, &self.hi);
        let tin = lo[0][bx].fast_max(lo[1][by].fast_max(lo[2][bz]));
        let tout = hi[0][bx].fast_min(hi[1][by].fast_min(hi[2][bz]));
        (tin, tout, self.touch[i] & bits16(tin.simd_le(tout)))
    }
}

/// `packet_fast::child_halves` on sixteen lanes: the same operations (its
/// comments say why each is there).
#[inline(always)]
fn child_halves16(seg: &Seg16, e: &E16, r: u16, flip: usize) -> (Halves16, u8) {
    let E16 { tin, tout, planes, .. } = *e;
    let [ax, ay, az] = seg.a;
    let [dx, dy, dz] = seg.d;
    let [ix, iy, iz] = seg.inv;
    let down_of = |bit: usize| if flip & bit != 0 { 0xffffu16 } else { 0 };
    let down = [down_of(4), down_of(2), down_of(1)];
    let [px, py, pz] = [F::splat(planes[0]), F::splat(planes[1]), F::splat(planes[2])];
    let (lin_x, lin_y, lin_z) =
        ((ax + tin * dx).simd_lt(px), (ay + tin * dy).simd_lt(py), (az + tin * dz).simd_lt(pz));
    let (lout_x, lout_y, lout_z) =
        ((ax + tout * dx).simd_lt(px), (ay + tout * dy).simd_lt(py), (az + tout * dz).simd_lt(pz));
    let [bin_x, bin_y, bin_z] = [bits16(lin_x), bits16(lin_y), bits16(lin_z)];
    let [bout_x, bout_y, bout_z] = [bits16(lout_x), bits16(lout_y), bits16(lout_z)];
    let cross = |plane: F, a: F, inv: F| ((plane - a) * inv).fast_max(tin).fast_min(tout);
    let (tx, ty, tz) = (cross(px, ax, ix), cross(py, ay, iy), cross(pz, az, iz));
    let sides = |bin: u16, bout: u16, f: u16| {
        let (fin, fout) = (bin ^ f, bout ^ f);
        [!(fin & fout), fin | fout]
    };
    let sx = sides(bin_x, bout_x, down[0]);
    let sy = sides(bin_y, bout_y, down[1]);
    let sz = sides(bin_z, bout_z, down[2]);
    let (vx, vy, vz) = (lin_x ^ lout_x, lin_y ^ lout_y, lin_z ^ lout_z);
    let halves = |crossed: F, t: F| ([crossed.select(t, tin), tin], [tout, crossed.select(t, tout)]);
    let (lo_x, hi_x) = halves(vx, tx);
    let (lo_y, hi_y) = halves(vy, ty);
    let (lo_z, hi_z) = halves(vz, tz);
    let tied =
        r & bits16((tx.simd_eq(ty) & vx & vy) | (ty.simd_eq(tz) & vy & vz) | (tx.simd_eq(tz) & vx & vz));
    let (mut touch, mut touched) = touch_masks16(r, sx, sy, sz);
    if tied != 0 {
        let cross = [bin_x ^ bout_x, bin_y ^ bout_y, bin_z ^ bout_z];
        let kept = u16x8::new(touch)
            & u16x8::new(scalar_lists16(tied, cross, [bin_x, bin_y, bin_z], [tx, ty, tz], flip));
        touch = kept.to_array();
        touched = !(kept.simd_eq(u16x8::ZERO).to_bitmask() as u8);
    }
    (Halves16 { lo: [lo_x, lo_y, lo_z], hi: [hi_x, hi_y, hi_z], touch }, touched)
}

/// Per child i (by flipped index), the rays of `r` whose segments touch i's
/// side of all three planes, and bit i set where any does: three 16-bit
/// shuffles of one vector of the six sides, as `packet_fast::touch_masks`
/// takes three byte shuffles.
#[inline(always)]
fn touch_masks16(r: u16, sx: [u16; 2], sy: [u16; 2], sz: [u16; 2]) -> ([u16; 8], u8) {
    const X: u16x8 = u16x8::new([0, 0, 0, 0, 1, 1, 1, 1]);
    const Y: u16x8 = u16x8::new([2, 2, 3, 3, 2, 2, 3, 3]);
    const Z: u16x8 = u16x8::new([4, 5, 4, 5, 4, 5, 4, 5]);
    let v = u16x8::new([sx[0] & r, sx[1] & r, sy[0], sy[1], sz[0], sz[1], 0, 0]);
    let t = v.shuffle(X) & v.shuffle(Y) & v.shuffle(Z);
    let empty = t.simd_eq(u16x8::ZERO).to_bitmask() as u8;
    (t.to_array(), !empty)
}

/// `packet_fast::scalar_lists` for the tied rays of each half.
#[cold]
#[inline(never)]
fn scalar_lists16(tied: u16, cross: [u16; 3], lin: [u16; 3], t: [F; 3], flip: usize) -> [u16; 8] {
    let t = t.map(split);
    let keep = [0, 1].map(|h| {
        let byte = |v: u16| (v >> (8 * h)) as u8;
        let tied = byte(tied);
        if tied == 0 {
            return [0xff; 8];
        }
        scalar_lists(tied, cross.map(byte), lin.map(byte), [t[0][h], t[1][h], t[2][h]], flip)
    });
    [0, 1, 2, 3, 4, 5, 6, 7].map(|i| keep[0][i] as u16 | (keep[1][i] as u16) << 8)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::traverse::packet_fast::PacketFast;
    use crate::traverse::scalar::Scalar;
    use crate::traverse::testing::*;
    use crate::traverse::Traversal;
    use crate::traverse::{Cube, LaneCounters, Plane, Sphere};
    use glam::Vec3;
    use proptest::prelude::{any, proptest, ProptestConfig};

    thread_local! {
        /// Blocks traced, those on the sixteen-lane path, lanes that hit,
        /// visits made in place.
        static SEEN: std::cell::Cell<(u64, u64, u64, u64)> = const { std::cell::Cell::new((0, 0, 0, 0)) };
    }

    /// Holds that many blocks since `before` took the sixteen-lane loop (three
    /// in four are built coherent), not the two-halves path, and (over
    /// enough blocks) that their rays hit, some of them in place.
    fn assert_exercised(before: (u64, u64, u64, u64)) {
        let now = SEEN.with(|c| c.get());
        let (blocks, shared, hits) = (now.0 - before.0, now.1 - before.1, now.2 - before.2);
        let in_place = now.3 - before.3;
        assert!(
            shared * 3 > blocks && (hits * 2 > blocks || blocks < 100) && (in_place > 0 || blocks < 100),
            "{blocks} blocks, {shared} shared, {hits} hits, {in_place} visits in place"
        );
    }

    /// Sixteen lanes against the scalar traversal on each half, bit for bit,
    /// and each lane's visits, depth by depth, against the scalar ray's.
    fn assert_same16<L: LeafShape>(
        t: &(impl NodeStore + ?Sized),
        top: &RayPacket,
        bottom: &RayPacket,
        near: f32,
        stop: u32,
    ) {
        let mut counted = LaneCounters::default();
        let got = PacketFast::trace16::<L, _, _>(t, top, bottom, near, stop, &mut counted);
        let seg = Seg16::new(t, top, bottom, near);
        SEEN.with(|c| {
            let mut c = c.get();
            c.0 += 1;
            c.1 += shared_order16(&seg).is_some() as u64;
            c.2 += got.iter().filter(|h| h.is_hit()).count() as u64;
            c.3 += counted.per_depth.iter().map(|d| d.in_place).sum::<u64>();
            SEEN.set(c)
        });
        // In the sixteen-lane loop without level of detail a visit is made in
        // place exactly where its node is at the stop depth (its parent's
        // rays all stop at its children); the root has no parent.
        let shared = shared_order16(&seg).is_some();
        for (d, c) in counted.per_depth[..crate::traverse::DEPTH_ROWS - 1].iter().enumerate() {
            if shared && top.lod == 0.0 {
                let want = if d as u32 == stop && d > 0 { c.visits } else { 0 };
                assert_eq!(c.in_place, want, "visits in place at depth {d}, stop {stop}: {top:?} {bottom:?}");
            }
            assert!(c.in_place <= c.visits, "depth {d}: {c:?}");
        }
        let mut scalar_depths = [0u64; crate::traverse::DEPTH_ROWS];
        for (h, rays) in [top, bottom].into_iter().enumerate() {
            let mut cs = LaneCounters::default();
            let want = if near > 0.0 {
                Scalar::trace_from::<L, _, _>(t, rays, near, stop, &mut cs)
            } else {
                Scalar::trace_shaped::<L, _, _>(t, rays, stop, &mut cs)
            };
            assert_eq!(
                cs.per_lane[..8],
                counted.per_lane[8 * h..8 * h + 8],
                "{}: visits per lane of half {h} of {rays:?}, near {near}, stop {stop}",
                L::NAME
            );
            for (a, d) in scalar_depths.iter_mut().zip(&cs.per_depth) {
                *a += d.active_lanes;
            }
            for k in 0..8 {
                let g = got[8 * h + k];
                assert!(
                    want[k].node == g.node && want[k].t.to_bits() == g.t.to_bits(),
                    "{}: half {h} lane {k} of {rays:?}, near {near}, stop {stop}: scalar {:?}, 16 lanes {g:?}",
                    L::NAME,
                    want[k]
                );
            }
        }
        let depths = counted.per_depth.map(|d| d.active_lanes);
        assert_eq!(scalar_depths, depths, "{}: ray visits by depth of {top:?} and {bottom:?}", L::NAME);
    }

    /// Two hard packets (axis-parallel rays, rays in splitting planes,
    /// through lattice edges and corners, origins inside voxels) as one
    /// block: mostly coherent pairs from one origin (one child order for all
    /// sixteen), else mixed (the two-halves path); a level of detail on a
    /// third, the beam's start distances on half.
    fn hard_block(rng: &mut Rng, root: &crate::geom::RootCube, levels: u32) -> (RayPacket, RayPacket, f32) {
        let mut top = hard_packet(rng, root, levels);
        let mut bottom = hard_packet(rng, root, levels);
        if rng.below(4) != 0 && top.valid != 0 {
            // One coherent block: the bottom half from the top one's rays,
            // half of them as they are (the hard cases stay hard), half
            // nudged within their signs (zero components kept).
            top = coherent(top);
            bottom = top;
            let valid: Vec<usize> = (0..8).filter(|&k| top.valid & (1 << k) != 0).collect();
            for d in bottom.dirs.iter_mut() {
                *d = top.dirs[valid[rng.below(valid.len() as u64) as usize]];
                if rng.below(2) == 0 {
                    *d = Vec3::from_array(d.to_array().map(|c| c * (0.75 + 0.5 * rng.f32())));
                }
            }
            bottom.valid = 0xff;
        }
        top.lod = if rng.below(3) == 0 { random_lod(rng, levels) } else { 0.0 };
        bottom.lod = top.lod;
        let near = if rng.below(2) == 0 { 0.0 } else { rng.f32() * root.size * 2.0 };
        (top, bottom, near)
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(128))]
        /// On mangled, partly resident trees with cube leaves, at every stop depth.
        #[test]
        fn sixteen_lanes_match_scalar_on_hard_packets(seed in any::<u64>(), levels in 1u32..8) {
            let mut rng = Rng(seed);
            let root = random_root(&mut rng);
            let t = mangled_tree(&mut rng, root, levels);
            let before = SEEN.with(|c| c.get());
            for _ in 0..32 {
                let (top, bottom, near) = hard_block(&mut rng, &root, levels);
                let stop = if rng.below(3) == 0 { rng.below(levels as u64 + 1) as u32 } else { levels };
                assert_same16::<Cube>(&t, &top, &bottom, near, stop);
            }
            assert_exercised(before);
        }
    }

    /// Every leaf shape, with leaf slabs of the hard kinds and parent slabs
    /// (the voxelizer's and random ones) on half the trees.
    #[test]
    fn sixteen_lanes_match_scalar_with_leaf_shapes_and_parent_slabs() {
        let mut rng = Rng(31);
        let before = SEEN.with(|c| c.get());
        for i in 0..200 {
            let levels = 1 + (i % 7) as u32;
            let root = random_root(&mut rng);
            let p = shaped_tree(&mut rng, root, levels);
            for _ in 0..12 {
                let (top, bottom, near) = hard_block(&mut rng, &root, levels);
                let stop = if rng.below(4) == 0 { rng.below(levels as u64 + 1) as u32 } else { levels };
                assert_same16::<Cube>(&p, &top, &bottom, near, stop);
                assert_same16::<Sphere>(&p, &top, &bottom, near, stop);
                assert_same16::<Plane>(&p, &top, &bottom, near, stop);
            }
        }
        assert_exercised(before);
    }
}
