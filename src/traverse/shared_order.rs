//! The child order one packet shares where its rays move the same way along
//! each axis (`packet-fast`, thesis 2.2 without regrouping): children by index
//! with the direction's sign bits flipped, and for rays that cross two planes
//! at one parameter the scalar traversal's own list (appendix A.1.2's sort
//! bits); and the loop that walks the tree in that order ([`trace_shared`]),
//! one for packets of eight rays and of sixteen ([`SharedPacket`]: each width
//! brings its vector work per visit, the loop is the same step for step).

use super::leaf::{half_of, LeafShape};
use super::packet::{Entry, Stack, ENTRIES_READ_AHEAD, SHARED_STACK};
use super::scalar::{push_back_to_front, sort_bits};
use super::simd::{f32x8, lanes};
use super::Counters;
use crate::octree::{Descriptor, NodeStore};

#[cfg(test)]
thread_local! {
    /// Tied rays seen by this thread, so a test can show it reached them.
    pub(crate) static TIED: std::cell::Cell<u64> = const { std::cell::Cell::new(0) };
}

/// The child-index bits to flip so that descending index order is front to
/// back for every ray (bit set = the rays move down that axis), from each
/// axis's lanes whose rays move down and up (of those that meet the root), or
/// `None` when the rays move both ways along some axis: then no one order
/// serves them. Zero components never cross a plane, so they do not
/// constrain the order.
#[inline(always)]
pub(crate) fn flip_of<M: LaneBits>(moves: [(M, M); 3]) -> Option<usize> {
    let mut flip = 0;
    for (axis, (down, up)) in moves.into_iter().enumerate() {
        if down != M::ZERO && up != M::ZERO {
            return None;
        }
        if down != M::ZERO {
            flip |= 4 >> axis;
        }
    }
    Some(flip)
}

/// Moves bit c of `mask` to bit c ⊕ `flip`, for a 3-bit `flip`: one load from a
/// 2 KB table rather than three conditional shuffles per node visit.
#[inline(always)]
pub(crate) fn flip_bits(mask: u8, flip: usize) -> u8 {
    static TABLE: [[u8; 256]; 8] = {
        let mut t = [[0u8; 256]; 8];
        let mut flip = 0;
        while flip < 8 {
            let mut mask = 0;
            while mask < 256 {
                let mut c = 0;
                while c < 8 {
                    if mask & (1 << c) != 0 {
                        t[flip][mask] |= 1 << (c ^ flip);
                    }
                    c += 1;
                }
                mask += 1;
            }
            flip += 1;
        }
        t
    };
    TABLE[flip & 7][mask as usize]
}

/// For the tied rays, the scalar's child list (A, A ⊕ P_first, B ⊕ P_last, B by
/// crossings), with its sort-bit tie rule; returns per child, by flipped index
/// (child c in byte c ⊕ `flip`), the mask of rays that may enter it (all
/// untied rays, and the tied rays that list it).
#[cold]
#[inline(never)]
pub(crate) fn scalar_lists(tied: u8, cross: [u8; 3], lin: [u8; 3], t: [f32x8; 3], flip: usize) -> [u8; 8] {
    let (c, l) = (cross, lin);
    let t = t.map(lanes);
    #[cfg(test)]
    TIED.with(|n| n.set(n.get() + tied.count_ones() as u64));
    let mut keep = [!tied; 8];
    let mut q = tied;
    while q != 0 {
        let k = q.trailing_zeros() as usize;
        q &= q - 1;
        let bit = |m: [u8; 3]| -> usize { (0..3).map(|a| (((m[a] >> k) & 1) as usize) << (2 - a)).sum() };
        let ma = bit(l);
        let mb = ma ^ bit(c);
        // Uncrossed planes sort last, as FLT_MAX.
        let t = |axis: usize| if (c[axis] >> k) & 1 != 0 { t[axis][k] } else { f32::MAX };
        let (tx, ty, tz) = (t(0), t(1), t(2));
        let (tmin, tmax) = (tx.min(ty).min(tz), tx.max(ty).max(tz));
        let (pfirst, plast) = sort_bits([tx, ty, tz], tmin, tmax);
        push_back_to_front(ma, mb, pfirst, plast, [(); 5], |child, (), ()| keep[child ^ flip] |= 1 << k);
    }
    keep
}

/// A lane bitfield of the shared-order loop: `u8` for eight rays, `u16`
/// for sixteen.
pub(crate) trait LaneBits:
    Copy + Eq + std::ops::BitAnd<Output = Self> + std::ops::BitXor<Output = Self> + std::ops::BitXorAssign
{
    const ZERO: Self;
    /// The lanes as [`Counters`] take them (bit k: lane k).
    fn bits(self) -> u16;
}

impl LaneBits for u8 {
    const ZERO: u8 = 0;
    #[inline(always)]
    fn bits(self) -> u16 {
        self as u16
    }
}

impl LaneBits for u16 {
    const ZERO: u16 = 0;
    #[inline(always)]
    fn bits(self) -> u16 {
        self
    }
}

/// A packet the shared-order loop ([`trace_shared`]) runs on: its rays'
/// segments as vectors `V` with lane bitfields `M`, and what a visit does
/// with them. The loop is one for eight rays ([`Segments`]) and sixteen
/// (`packet_fast16`); what differs with the width is each visit's vector
/// work, kept in the implementations.
pub(crate) trait SharedPacket {
    type V: Copy;
    type M: LaneBits;
    /// Whether the loop reads a node's descriptor when it pushes the node
    /// rather than when it pops it ([`Entry::child_read`]), where the
    /// build's entries carry it ([`ENTRIES_READ_AHEAD`]).
    const READ_AHEAD: bool;
    /// The level-of-detail lines ([`LodLines`] for eight rays).
    type Lod;
    /// A node's children's segments, from [`SharedPacket::child_halves`].
    type Halves;
    /// The hits, one per lane.
    type Out;

    /// The lanes whose rays meet the root cube.
    fn hit_root(&self) -> Self::M;
    /// The root's entry for the rays of `r`, at each ray's start.
    fn root(&self, r: Self::M) -> Entry<Self::V, Self::M>;
    /// [`LodLines::stops`].
    fn lod_stops(lod: &Self::Lod, depth: u32, tin: Self::V, r: Self::M) -> Self::M;
    /// [`Segments::record`].
    fn record(&self, out: &mut Self::Out, node: u32, tin: Self::V, r: Self::M);
    /// [`Segments::record_leaf`].
    #[allow(clippy::too_many_arguments)]
    fn record_leaf<L: LeafShape, S: NodeStore + ?Sized>(
        &self,
        store: &S,
        read: bool,
        out: &mut Self::Out,
        node: u32,
        leaf: &Descriptor,
        depth: u32,
        centre: [f32; 3],
        tin: Self::V,
        tout: Self::V,
        r: Self::M,
    ) -> Self::M;
    /// [`Segments::record_parent`].
    #[allow(clippy::too_many_arguments)]
    fn record_parent<L: LeafShape>(
        &self,
        out: &mut Self::Out,
        shape: &L::Prepared,
        tn: &Descriptor,
        node: u32,
        resident: bool,
        centre: [f32; 3],
        half: f32,
        tin: Self::V,
        tout: Self::V,
        r: Self::M,
    ) -> (Self::M, Self::M);
    /// The rays' halves of the node's centre planes for the rays of `r`,
    /// and the children (by flipped index) whose three sides some ray's
    /// segment touches ([`child_halves`]).
    fn child_halves(&self, e: &Entry<Self::V, Self::M>, r: Self::M, flip: usize) -> (Self::Halves, u8);
    /// The segments in the child of flipped index `i` and the rays that
    /// enter it ([`ChildHalves::child`]).
    fn child(halves: &Self::Halves, i: usize) -> (Self::V, Self::V, Self::M);
}

/// The shared-order loop, for packets of any width ([`SharedPacket`]).
#[inline(always)]
pub(crate) fn trace_shared<
    P: SharedPacket,
    L: LeafShape,
    const LOD: bool,
    S: NodeStore + ?Sized,
    C: Counters,
>(
    store: &S,
    seg: &P,
    lod: &P::Lod,
    flip: usize,
    stop_depth: u32,
    counters: &mut C,
    out: &mut P::Out,
) {
    let zero = P::M::ZERO;
    // Without a descriptor in the entries a read-ahead would read zeros.
    let ahead = P::READ_AHEAD && ENTRIES_READ_AHEAD;
    let mut s = seg.hit_root();
    let mut stack: Stack<Entry<P::V, P::M>, SHARED_STACK> = Stack::new();
    stack.push(seg.root(s));
    while let Some(e) = stack.pop() {
        let Entry { tin, node, depth, r, .. } = e;
        let mut r = r & s;
        if r == zero {
            continue;
        }
        counters.visit(depth, r.bits());
        // As in the literal loop: at the stop depth, or where every ray finds
        // the node no larger than its pixel, it counts as a leaf unread.
        let small = if LOD && depth < stop_depth { P::lod_stops(lod, depth, tin, r) } else { zero };
        let read = depth < stop_depth && !(LOD && small == r);
        // Reading ahead, every entry but the root's was read at its push.
        let tn = match read {
            true if ahead && depth != 0 => e.read_ahead(),
            true => store.node(node),
            false => Descriptor::default(),
        };
        if tn.is_leaf() {
            let done = seg.record_leaf::<L, S>(store, read, out, node, &tn, depth, e.planes, tin, e.tout, r);
            s ^= done;
            if s == zero {
                return;
            }
            continue;
        }
        if LOD && small != zero {
            seg.record(out, node, tin, small);
            s ^= small;
            r ^= small;
            if s == zero {
                return;
            }
        }
        if let Some(shape) =
            if L::PARENTS { L::parent(store, node, &tn, e.planes, half_of(depth)) } else { None }
        {
            // Looked up here and again below rather than once above: hoisted,
            // it changed the cube loop's register allocation (1.4 % more
            // instructions for cubes, which never come here).
            let resident = store.children_resident(tn.first_child);
            let (hit, descend) = seg.record_parent::<L>(
                out,
                &shape,
                &tn,
                node,
                resident,
                e.planes,
                half_of(depth),
                tin,
                e.tout,
                r,
            );
            s ^= hit;
            if s == zero {
                return;
            }
            r = descend;
            if r == zero {
                continue;
            }
        }
        let (halves, touched) = seg.child_halves(&e, r, flip);
        let present = flip_bits(tn.child_mask, flip);
        let resident = store.children_resident(tn.first_child);
        let mut order = touched & present;
        // Where every ray stops at the node's children, by the stop depth or
        // by its level of detail (at the node's t_in already, so at each
        // child's, which is no nearer: the footprint grows along the ray),
        // each child is hit (as a cube, or tested for its shape) where the
        // stack would pop it, without the push and the pop. That is 4 % of
        // a frame's time with cubes and 2 % with planes (the framed dragon at
        // 10 levels).
        let stop = depth + 1 == stop_depth
            || (LOD && depth + 1 < stop_depth && P::lod_stops(lod, depth + 1, tin, r) == r);
        if stop {
            s = stop_children::<P, L, S, C>(
                store, seg, &e, &tn, resident, order, flip, &halves, s, counters, out,
            );
            if s == zero {
                return;
            }
            continue;
        }
        let at = if ahead && resident { store.siblings_at(tn.first_child) } else { 0 };
        // Back to front: ascending flipped index.
        while order != 0 {
            let i = order.trailing_zeros() as usize;
            order &= order - 1;
            let c = i ^ flip;
            let (lo, hi, m) = P::child(&halves, i);
            if m == zero {
                continue;
            }
            stack.push(if ahead {
                e.child_read(store, &tn, resident, at, c, lo, hi, m)
            } else {
                e.child(&tn, resident, c, lo, hi, m)
            });
        }
    }
}

/// A node's children at the stop depth, front to back (descending index with
/// the direction bits flipped), each for the rays that enter it and have no
/// hit yet: the visits the stack would make of them, in the order it would
/// pop them, without pushing them. Returns the rays still without a hit.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn stop_children<P: SharedPacket, L: LeafShape, S: NodeStore + ?Sized, C: Counters>(
    store: &S,
    seg: &P,
    e: &Entry<P::V, P::M>,
    tn: &Descriptor,
    resident: bool,
    mut order: u8,
    flip: usize,
    halves: &P::Halves,
    mut s: P::M,
    counters: &mut C,
    out: &mut P::Out,
) -> P::M {
    // Shapes read the children's descriptors: one page look-up for all of
    // them (framed dragon at 10 levels, plane leaves, one thread, side by
    // side: 0.98x the time of a look-up per child).
    let at = (!L::IS_CUBE && resident).then(|| store.siblings_at(tn.first_child));
    while order != 0 {
        let i = 7 - order.leading_zeros() as usize;
        order ^= 1 << i;
        let c = i ^ flip;
        let (tin, tout, m) = P::child(halves, i);
        let m = m & s;
        if m == P::M::ZERO {
            continue;
        }
        let child = e.child(tn, resident, c, tin, tout, m);
        counters.visit(child.depth, m.bits());
        counters.in_place(child.depth, m.bits());
        // A shape needs the child's descriptor; cubes never read it.
        let (read, leaf) = match at {
            Some(at) => (true, store.sibling(at, child.node - tn.first_child)),
            None => (false, Descriptor::default()),
        };
        let done = seg.record_leaf::<L, S>(
            store,
            read,
            out,
            child.node,
            &leaf,
            child.depth,
            child.planes,
            tin,
            tout,
            m,
        );
        s ^= done;
        if s == P::M::ZERO {
            break;
        }
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn flip_bits_moves_each_bit_to_its_mirrored_index() {
        for flip in 0..8 {
            for c in 0..8 {
                assert_eq!(flip_bits(1 << c, flip), 1 << (c ^ flip), "flip {flip}, bit {c}");
            }
            for mask in 0..=255u8 {
                let want = (0..8).filter(|c| mask & (1 << c) != 0).fold(0u8, |m, c| m | 1 << (c ^ flip));
                assert_eq!(flip_bits(mask, flip), want);
            }
        }
    }
}
