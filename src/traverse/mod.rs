//! Ray traversals of the octree, behind one interface ([`Traversal`]).
//!
//! * [`scalar`]: the thesis's single-ray traversal (section 2.1, appendix A.1.1–A.1.2);
//! * [`esvo`]: the benchmark traversal of Laine and Karras (thesis 2.3.1, 5.3);
//! * [`packet`]: the thesis's 8-ray packet traversal (section 2.2, appendix A.1.3–A.1.5);
//! * [`packet_fast`]: the same rays and arithmetic with one child order shared by the packet;
//! * [`reference`](mod@reference): an independent f64 brute-force caster the fast ones are checked against.
//!
//! Every traversal casts a packet of up to eight rays sharing an origin (a 4×2
//! pixel block) and returns, per ray, the first node at the stop depth (or a leaf,
//! or the deepest resident node) and the distance at which the ray enters it —
//! or, with a [`leaf`] shape other than the cube, where it hits the leaf's shape.
//! Secondary rays ([`SecondaryPacket`]: shadow and ambient-occlusion rays) have
//! an origin per lane and end at a distance per lane; they differ from primary
//! rays only in the segment set-up, and share every traversal's loop. They see
//! leaves as cubes: they start two voxels off the surface, outside the leaves
//! whose shapes the primary ray hit.
//!
//! Level of detail per pixel (`--lod`: the thesis's level of detail, 4.2,
//! per ray, with the ray cone of Laine and Karras's ESVO, its
//! `ray_size_coef` and `ray_size_bias`): a primary ray also stops at the first
//! node whose edge is at most its pixel's footprint where it enters the node.
//! Every traversal decides it with the same float operations on the same
//! values (`scalar::Segment::with_lod`), so `packet` and `packet-fast` stay
//! bit-identical to `scalar`; `esvo` decides in its own frame. Each loop is
//! monomorphised with and without it (a `const LOD: bool`, chosen per packet
//! from [`RayPacket::lod`]), so renders without it run the same code as before.

pub mod esvo;
pub mod leaf;
pub mod packet;
pub mod packet_fast;
pub mod packet_fast16;

pub mod reference;
pub mod scalar;
mod shared_order;
mod simd;
#[cfg(test)]
pub(crate) mod testing;

use crate::geom::RootCube;
use crate::octree::NodeStore;
use glam::Vec3;
pub use leaf::{Cube, Leaf, LeafShape, LeafVisitor, Plane, Sphere};

/// The result of casting one ray.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Hit {
    /// Index of the node hit, [`Hit::MISS_NODE`] for a miss.
    pub node: u32,
    /// Distance along the normalised ray from its origin to where it enters the
    /// node (with a leaf shape: where it hits the shape); +∞ for a miss.
    pub t: f32,
}

impl Hit {
    pub const MISS_NODE: u32 = u32::MAX;
    pub const MISS: Hit = Hit { node: Self::MISS_NODE, t: f32::INFINITY };
    pub fn is_hit(&self) -> bool {
        self.node != Self::MISS_NODE
    }
}

/// Up to eight rays with a common origin; lane `k` is used when bit `k` of
/// `valid` is set. Directions are unit length.
#[derive(Clone, Copy, Debug)]
pub struct RayPacket {
    pub origin: Vec3,
    pub dirs: [Vec3; 8],
    pub valid: u8,
    /// Level of detail per pixel (ESVO's ray cone): the pixels' footprint
    /// per unit distance, 2·tan(fov/2)/height for a pinhole camera (times a
    /// factor). A ray also stops at the first node whose edge is at most
    /// `lod` × the distance where it enters the node, hit as a cube unless it
    /// is a leaf of the tree (then its shape). 0 (or anything not above 0)
    /// turns it off; it must not be +∞.
    pub lod: f32,
}

impl RayPacket {
    /// A packet without level of detail.
    pub fn new(origin: Vec3, dirs: [Vec3; 8], valid: u8) -> RayPacket {
        RayPacket { origin, dirs, valid, lod: 0.0 }
    }
}

/// Up to eight secondary rays (shadow rays, ambient-occlusion rays), each
/// with its own origin and the distance at which it ends; lane `k` is used
/// when bit `k` of `valid` is set. Directions are unit length; each `t_max` is
/// 0 or more (+∞ for a ray that runs out of the root cube), never NaN.
#[derive(Clone, Copy, Debug)]
pub struct SecondaryPacket {
    pub origins: [Vec3; 8],
    pub dirs: [Vec3; 8],
    pub t_max: [f32; 8],
    pub valid: u8,
}

impl SecondaryPacket {
    /// No rays: every lane invalid, to be filled in.
    pub const EMPTY: SecondaryPacket =
        SecondaryPacket { origins: [Vec3::ZERO; 8], dirs: [Vec3::Z; 8], t_max: [0.0; 8], valid: 0 };
}

/// Per-ray work counters, for the traversal-cost view and lane statistics.
/// The no-op [`NoCounters`] compiles away, so uncounted renders pay nothing.
pub trait Counters {
    /// A node at `depth` (the root's is 0; a stand-in's `u32::MAX`)
    /// was popped and processed for the rays in `lanes` (bit k: lane k of a
    /// packet of eight rays, or of sixteen in [`Traversal::trace16`]).
    fn visit(&mut self, depth: u32, lanes: u16);
    /// Of those visits, one the shared-order loop made in place: a child hit
    /// where its parent's visit found every ray stopping at its children,
    /// without the push and pop a visit costs elsewhere (`packet-fast`'s
    /// `stop_children`). Counted besides [`Counters::visit`], not instead.
    fn in_place(&mut self, _depth: u32, _lanes: u16) {}
    /// A packet split into another sub-packet while regrouping.
    fn split(&mut self) {}
    /// Credits later visits' lane `k` to lane `k + shift` (0 or 8): a
    /// sixteen-ray packet cast as two eight-ray halves
    /// ([`Traversal::trace16`]'s default) counts its bottom half's visits in
    /// lanes 8–15 this way, with the counter type the eight-ray loop uses, so
    /// no traversal is compiled a second time for a counter of the halves.
    fn shift_lanes(&mut self, _shift: u32) {}
}

/// Counts nothing.
pub struct NoCounters;
impl Counters for NoCounters {
    #[inline(always)]
    fn visit(&mut self, _depth: u32, _lanes: u16) {}
}

/// Node visits per lane and packet-level totals.
#[derive(Clone, Debug, Default)]
pub struct LaneCounters {
    /// Visits per lane (sixteen for [`Traversal::trace16`]'s packets; the
    /// last eight stay 0 for eight-ray ones).
    pub per_lane: [u32; 16],
    /// [`Counters::shift_lanes`]'s shift, 0 outside a bottom half.
    lane_shift: u32,
    /// Node visits (a packet visit counts once however many lanes take part).
    pub visits: u64,
    /// Sum over visits of the number of active lanes.
    pub active_lanes: u64,
    pub splits: u64,
    /// Per depth (the last entry: stand-ins), visits and their active lanes:
    /// where in the tree a packet traversal's visits go and how many of its
    /// lanes each keeps busy there (README, "Where a visit's work goes").
    pub per_depth: [DepthCount; DEPTH_ROWS],
}

/// Rows of [`LaneCounters::per_depth`]: every depth an octree can have, and
/// one for stand-ins.
pub const DEPTH_ROWS: usize = crate::util::morton::MAX_LEVELS as usize + 2;

/// Visits at one depth and the active lanes they had.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct DepthCount {
    pub visits: u64,
    pub active_lanes: u64,
    /// Of the visits, those made in place ([`Counters::in_place`]).
    pub in_place: u64,
}

impl LaneCounters {
    /// Adds `other`'s counts to these (per-tile counters into a frame's).
    pub fn add(&mut self, other: &LaneCounters) {
        for (a, b) in self.per_lane.iter_mut().zip(&other.per_lane) {
            *a += b;
        }
        self.visits += other.visits;
        self.active_lanes += other.active_lanes;
        self.splits += other.splits;
        for (a, b) in self.per_depth.iter_mut().zip(&other.per_depth) {
            a.visits += b.visits;
            a.active_lanes += b.active_lanes;
            a.in_place += b.in_place;
        }
    }
}

impl Counters for LaneCounters {
    #[inline]
    fn visit(&mut self, depth: u32, lanes: u16) {
        self.visits += 1;
        self.active_lanes += lanes.count_ones() as u64;
        let shifted = lanes << self.lane_shift;
        for (k, c) in self.per_lane.iter_mut().enumerate() {
            *c += ((shifted >> k) & 1) as u32;
        }
        let row = &mut self.per_depth[(depth as usize).min(DEPTH_ROWS - 1)];
        row.visits += 1;
        row.active_lanes += lanes.count_ones() as u64;
    }
    fn in_place(&mut self, depth: u32, _lanes: u16) {
        self.per_depth[(depth as usize).min(DEPTH_ROWS - 1)].in_place += 1;
    }
    fn split(&mut self) {
        self.splits += 1;
    }
    fn shift_lanes(&mut self, shift: u32) {
        self.lane_shift = shift;
    }
}

/// A traversal algorithm.
pub trait Traversal: Sync {
    /// The `--algo` name.
    const NAME: &'static str;
    /// Casts the rays of `rays` into `store`, stopping at `stop_depth` and,
    /// with level of detail ([`RayPacket::lod`]), at the first node no larger
    /// than a ray's pixel where it enters it (whichever comes first), writing
    /// one [`Hit`] per lane (lanes not valid get [`Hit::MISS`]); leaves are
    /// hit as shape `L` (inner nodes at the stop depth or the level of detail
    /// and stand-ins for non-resident children as cubes).
    fn trace_shaped<L: LeafShape, S: NodeStore + ?Sized, C: Counters>(
        store: &S,
        rays: &RayPacket,
        stop_depth: u32,
        counters: &mut C,
    ) -> [Hit; 8];

    /// [`Traversal::trace_shaped`] for primary rays none of which hits
    /// anything nearer than the world distance `near` (+∞: they all miss),
    /// as the beam pass (`render::beam`) bounds it, with the margin it keeps.
    /// The scalar and packet traversals start each ray at the segment
    /// parameter c = (near − t0)/len instead of 0 (a lane with c ≥ 1 ends
    /// before `near`: a miss) and return the same hits, bit for bit.
    ///
    /// Why: a hit is t0 + t·len, t the recorded node's t_in (or its shape's
    /// hit within [t_in, t_out]), and a, d, inv, t0, len do not change, so
    /// it is enough that the nodes recorded and their [t_in, t_out] do not.
    /// A node's ends are the root's [c, 1] or plane crossings (plane − a)·inv
    /// clamped into its parent's. By induction a node whose own t_in is ≥ c
    /// keeps both ends: a crossing at or past c is the same clamped quotient,
    /// and the side of a plane the ray is on at c is the side it is on at the
    /// node's t_in (a + t·d rounds monotonically in t). A node whose own t_in
    /// is < c is entered at c or not at all, and the point at c is outside
    /// every leaf, stop-depth node and stand-in by more than that rounding,
    /// so no such node is recorded (what is entered at c is an inner node or
    /// nothing, and a zero-length cell at c from the sort bits' tie rule or
    /// `packet-fast`'s tie path holds no leaf). The first node the plain
    /// traversal records has t_in at `near` or later, so it keeps its ends
    /// and is reached in the same order. The default (`esvo`'s) ignores
    /// `near` but for +∞, also correct.
    #[inline(always)]
    fn trace_from<L: LeafShape, S: NodeStore + ?Sized, C: Counters>(
        store: &S,
        rays: &RayPacket,
        near: f32,
        stop_depth: u32,
        counters: &mut C,
    ) -> [Hit; 8] {
        if near == f32::INFINITY {
            return [Hit::MISS; 8];
        }
        Self::trace_shaped::<L, S, C>(store, rays, stop_depth, counters)
    }

    /// [`Traversal::trace_shaped`] with cube leaves.
    #[inline(always)]
    fn trace<S: NodeStore + ?Sized, C: Counters>(
        store: &S,
        rays: &RayPacket,
        stop_depth: u32,
        counters: &mut C,
    ) -> [Hit; 8] {
        Self::trace_shaped::<Cube, S, C>(store, rays, stop_depth, counters)
    }

    /// Casts secondary rays: like [`Traversal::trace`], but each lane from its
    /// own origin, and only as far as its `t_max` (the segment through the
    /// root cube is clipped there, so nothing past it is visited). A lane's
    /// hit is the first node it enters at or before `t_max`; the traversals
    /// visit nodes front to back and a lane leaves the packet at its first
    /// hit, so this is also the any-hit query ([`Traversal::occluded`]) and
    /// it stops there. Primary rays do not come through here: the primary
    /// path's set-up is unchanged and pays nothing for it. Secondary rays
    /// keep the stop-depth rule alone (no level of detail: a shadow ray's
    /// cone would be the light's, not a pixel's).
    fn trace_secondary<S: NodeStore + ?Sized, C: Counters>(
        store: &S,
        rays: &SecondaryPacket,
        stop_depth: u32,
        counters: &mut C,
    ) -> [Hit; 8];

    /// The any-hit query: bit `k` set where ray `k` hits something at or
    /// before its `t_max` (a shadow ray that finds its light blocked).
    #[inline]
    fn occluded<S: NodeStore + ?Sized, C: Counters>(
        store: &S,
        rays: &SecondaryPacket,
        stop_depth: u32,
        counters: &mut C,
    ) -> u8 {
        let hits = Self::trace_secondary(store, rays, stop_depth, counters);
        hits.iter().enumerate().fold(0u8, |m, (k, h)| m | ((h.is_hit() as u8) << k))
    }

    /// Whether [`Traversal::trace16`] is a kernel of its own, which the frame
    /// loop then casts primary rays with in 4×4 blocks: `packet-fast` in
    /// builds with AVX2 or AVX-512, where the visits two 4×2 halves share
    /// pay for sixteen lanes ([`packet_fast16`]).
    const SIXTEEN: bool = false;

    /// Sixteen primary rays, a 4×4 pixel block as its two 4×2 halves `top`
    /// (lanes 0–7) and `bottom` (8–15), sharing one origin and level of
    /// detail, each starting at `near` as [`Traversal::trace_from`] does
    /// (at most 0: from the root's entry, as [`Traversal::trace_shaped`]).
    /// The hits are, half for half, those of [`Traversal::trace_from`]; so
    /// are each lane's visits (the bottom half's in lanes 8–15).
    #[inline]
    fn trace16<L: LeafShape, S: NodeStore + ?Sized, C: Counters>(
        store: &S,
        top: &RayPacket,
        bottom: &RayPacket,
        near: f32,
        stop_depth: u32,
        counters: &mut C,
    ) -> [Hit; 16] {
        trace_halves::<Self, L, S, C>(store, top, bottom, near, stop_depth, counters)
    }
}

/// [`Traversal::trace16`] as two eight-ray packets.
pub(crate) fn trace_halves<T: Traversal + ?Sized, L: LeafShape, S: NodeStore + ?Sized, C: Counters>(
    store: &S,
    top: &RayPacket,
    bottom: &RayPacket,
    near: f32,
    stop_depth: u32,
    counters: &mut C,
) -> [Hit; 16] {
    let mut out = [Hit::MISS; 16];
    out[..8].copy_from_slice(&T::trace_from::<L, S, _>(store, top, near, stop_depth, counters));
    counters.shift_lanes(8);
    out[8..].copy_from_slice(&T::trace_from::<L, S, _>(store, bottom, near, stop_depth, counters));
    counters.shift_lanes(0);
    out
}

/// The traversals `--algo` can name.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Algo {
    Scalar,
    Esvo,
    Packet,
    PacketFast,
}

impl Algo {
    pub const ALL: &'static [Algo] = &[Algo::Scalar, Algo::Packet, Algo::PacketFast, Algo::Esvo];
    pub fn name(self) -> &'static str {
        match self {
            Algo::Scalar => scalar::Scalar::NAME,
            Algo::Esvo => esvo::Esvo::NAME,
            Algo::Packet => packet::Packet::NAME,
            Algo::PacketFast => packet_fast::PacketFast::NAME,
        }
    }
    pub fn from_name(name: &str) -> Option<Algo> {
        Self::ALL.iter().copied().find(|a| a.name() == name)
    }
    /// The fastest traversal, the default: `packet-fast` led every
    /// side-by-side run on the dragon, bunny and hairball, in the baseline (SSE2)
    /// and the AVX2 builds (see the README).
    pub fn fastest() -> Algo {
        Algo::PacketFast
    }

    /// How many primary rays one cast of this traversal takes in this build:
    /// 16 for `packet-fast` where its 4×4 blocks run ([`Traversal::SIXTEEN`]),
    /// counted or not, 8 for the packet traversals, 1 for the per-ray ones.
    pub fn packet_rays(self) -> u32 {
        match self {
            Algo::PacketFast if packet_fast::PacketFast::SIXTEEN => 16,
            Algo::PacketFast | Algo::Packet => 8,
            Algo::Scalar | Algo::Esvo => 1,
        }
    }

    /// Calls `v` with the traversal type this value names, so that callers
    /// monomorphise their frame loops once per algorithm instead of matching.
    pub fn dispatch<V: AlgoVisitor>(self, v: V) -> V::Output {
        match self {
            Algo::Scalar => v.visit::<scalar::Scalar>(),
            Algo::Esvo => v.visit::<esvo::Esvo>(),
            Algo::Packet => v.visit::<packet::Packet>(),
            Algo::PacketFast => v.visit::<packet_fast::PacketFast>(),
        }
    }
}

/// A computation generic over the traversal, run by [`Algo::dispatch`].
pub trait AlgoVisitor {
    type Output;
    fn visit<T: Traversal>(self) -> Self::Output;
}

/// Clips a ray against the root cube (closed box), returning the parameter range
/// [t0, t1] with t0 ≥ 0 (an origin inside the cube starts the segment at the
/// origin). Zero direction components (of either sign) are handled without
/// dividing: the ray is then inside the slab or misses.
#[inline(always)]
pub fn clip_root(cube: &RootCube, origin: Vec3, dir: Vec3) -> Option<(f32, f32)> {
    let lo = cube.min.to_array();
    let hi = cube.max().to_array();
    let o = origin.to_array();
    let d = dir.to_array();
    let mut t0 = 0.0f32;
    let mut t1 = f32::INFINITY;
    for k in 0..3 {
        if d[k] == 0.0 {
            if o[k] < lo[k] || o[k] > hi[k] {
                return None;
            }
        } else {
            let inv = 1.0 / d[k];
            let ta = (lo[k] - o[k]) * inv;
            let tb = (hi[k] - o[k]) * inv;
            t0 = t0.max(ta.min(tb));
            t1 = t1.min(ta.max(tb));
        }
    }
    if t0 <= t1 && t1.is_finite() {
        Some((t0, t1))
    } else {
        None
    }
}

/// Runs a single-ray traversal on each valid lane of a packet in turn,
/// crediting each ray's node visits to its own lane (per-pixel costs).
#[inline]
pub(crate) fn each_lane<C: Counters>(
    rays: &RayPacket,
    counters: &mut C,
    mut trace: impl FnMut(Vec3, Vec3, &mut LaneOf<'_, C>) -> Hit,
) -> [Hit; 8] {
    let mut out = [Hit::MISS; 8];
    for (k, hit) in out.iter_mut().enumerate() {
        if rays.valid & (1 << k) != 0 {
            let mut lane = LaneOf { inner: &mut *counters, lane: 1 << k };
            *hit = trace(rays.origin, rays.dirs[k], &mut lane);
        }
    }
    out
}

/// [`each_lane`] for secondary rays: each lane's origin and end.
#[inline]
pub(crate) fn each_secondary_lane<C: Counters>(
    rays: &SecondaryPacket,
    counters: &mut C,
    mut trace: impl FnMut(Vec3, Vec3, f32, &mut LaneOf<'_, C>) -> Hit,
) -> [Hit; 8] {
    let mut out = [Hit::MISS; 8];
    for (k, hit) in out.iter_mut().enumerate() {
        if rays.valid & (1 << k) != 0 {
            let mut lane = LaneOf { inner: &mut *counters, lane: 1 << k };
            *hit = trace(rays.origins[k], rays.dirs[k], rays.t_max[k], &mut lane);
        }
    }
    out
}

/// Credits a single ray's visits to its lane of the packet.
pub(crate) struct LaneOf<'a, C: Counters> {
    inner: &'a mut C,
    lane: u16,
}

impl<C: Counters> Counters for LaneOf<'_, C> {
    #[inline(always)]
    fn visit(&mut self, depth: u32, _lanes: u16) {
        self.inner.visit(depth, self.lane);
    }
    #[inline(always)]
    fn in_place(&mut self, depth: u32, _lanes: u16) {
        self.inner.in_place(depth, self.lane);
    }
}

/// Casts single rays one at a time with traversal `T` (tests and tools).
pub fn trace_one<T: Traversal, S: NodeStore + ?Sized>(
    store: &S,
    origin: Vec3,
    dir: Vec3,
    stop_depth: u32,
) -> Hit {
    trace_one_shaped::<T, Cube, S>(store, origin, dir, stop_depth)
}

/// [`trace_one`] with leaf shape `L`.
pub fn trace_one_shaped<T: Traversal, L: LeafShape, S: NodeStore + ?Sized>(
    store: &S,
    origin: Vec3,
    dir: Vec3,
    stop_depth: u32,
) -> Hit {
    trace_one_lod::<T, L, S>(store, origin, dir, stop_depth, 0.0)
}

/// [`trace_one_shaped`] with the level of detail `lod` ([`RayPacket::lod`]).
pub fn trace_one_lod<T: Traversal, L: LeafShape, S: NodeStore + ?Sized>(
    store: &S,
    origin: Vec3,
    dir: Vec3,
    stop_depth: u32,
    lod: f32,
) -> Hit {
    let rays = RayPacket { origin, dirs: [dir; 8], valid: 1, lod };
    T::trace_shaped::<L, S, _>(store, &rays, stop_depth, &mut NoCounters)[0]
}

/// Casts one secondary ray, from `origin` along `dir` as far as `t_max`, with
/// traversal `T` (tests and tools).
pub fn trace_one_secondary<T: Traversal, S: NodeStore + ?Sized>(
    store: &S,
    origin: Vec3,
    dir: Vec3,
    t_max: f32,
    stop_depth: u32,
) -> Hit {
    let rays = SecondaryPacket { origins: [origin; 8], dirs: [dir; 8], t_max: [t_max; 8], valid: 1 };
    T::trace_secondary(store, &rays, stop_depth, &mut NoCounters)[0]
}

#[cfg(test)]
mod lod_tests {
    use super::testing::tree_from_coords;
    use super::*;

    /// A solid cube of 16³ leaves of edge 1 (root [0, 16]³, 4 levels), and a
    /// ray along +z entering its face z = 0 at distance 10 through the
    /// interior of a leaf's face: every node it meets there it enters at 10,
    /// where its pixel's footprint is 10 × `lod`. The ray stops at the first
    /// of them, from the root down, whose edge (16, 8, 4, 2, 1) is at most
    /// that, in every traversal, with every leaf shape; inner nodes are cubes.
    #[test]
    fn a_ray_stops_at_the_first_node_no_larger_than_its_footprint() {
        let root = crate::geom::RootCube { min: Vec3::ZERO, size: 16.0 };
        let coords: Vec<[u32; 3]> = (0..16 * 16 * 16).map(|i| [i % 16, (i / 16) % 16, i / 256]).collect();
        let t = tree_from_coords(root, 4, &coords);
        let cells = t.cells();
        let (o, d) = (Vec3::new(4.5, 6.5, -10.0), Vec3::Z);
        // (footprint at the face, stop depth, the depth the ray must stop at)
        let cases =
            [(20.0, 4, 0), (12.0, 4, 1), (6.0, 4, 2), (3.0, 4, 3), (1.5, 4, 4), (0.5, 4, 4), (3.0, 2, 2)];
        struct Check<'a>(&'a crate::octree::Octree, Vec3, Vec3, f32, u32, u32, &'a [(u32, [u32; 3])]);
        impl AlgoVisitor for Check<'_> {
            type Output = ();
            fn visit<T: Traversal>(self) {
                let Check(t, o, d, lod, stop, want, cells) = self;
                for leaf in Leaf::ALL {
                    let h = leaf.dispatch(One::<T> { t, o, d, lod, stop, _t: std::marker::PhantomData });
                    let (depth, c) = cells[h.node as usize];
                    let cell = [4 >> (4 - depth), 6 >> (4 - depth), 0];
                    assert_eq!(
                        (depth, c),
                        (want, cell),
                        "{} ({} leaves), lod {lod}, stop {stop}",
                        T::NAME,
                        leaf.name()
                    );
                    if depth < 4 {
                        assert!(
                            (h.t - 10.0).abs() < 1e-5,
                            "{}: an inner node is hit as a cube: {h:?}",
                            T::NAME
                        );
                    }
                }
            }
        }
        struct One<'a, T> {
            t: &'a crate::octree::Octree,
            o: Vec3,
            d: Vec3,
            lod: f32,
            stop: u32,
            _t: std::marker::PhantomData<T>,
        }
        impl<T: Traversal> LeafVisitor for One<'_, T> {
            type Output = Hit;
            fn visit<L: LeafShape>(self) -> Hit {
                trace_one_lod::<T, L, _>(self.t, self.o, self.d, self.stop, self.lod)
            }
        }
        for (footprint, stop, want) in cases {
            let lod = footprint / 10.0;
            for &algo in Algo::ALL {
                algo.dispatch(Check(&t, o, d, lod, stop, want, &cells));
            }
        }
    }
}

#[cfg(test)]
mod counter_tests {
    use super::*;

    #[test]
    fn visits_are_counted_by_depth_and_stand_ins_apart_and_add_up() {
        let mut a = LaneCounters::default();
        a.visit(0, 0xff);
        a.visit(3, 0b101);
        a.visit(scalar::STAND_IN, 0b1);
        a.in_place(scalar::STAND_IN, 0b1);
        let mut b = LaneCounters::default();
        b.visit(3, 0b10);
        b.in_place(3, 0b10);
        b.visit(crate::util::morton::MAX_LEVELS, 0b11);
        a.add(&b);
        let rows = a.per_depth;
        let row = |visits, active_lanes, in_place| DepthCount { visits, active_lanes, in_place };
        assert_eq!(rows[0], row(1, 8, 0));
        assert_eq!(rows[3], row(2, 3, 1));
        assert_eq!(rows[MAX_DEPTH_ROW], row(1, 2, 0));
        assert_eq!(rows[DEPTH_ROWS - 1], row(1, 1, 1));
        assert_eq!((a.visits, a.active_lanes), (5, 14));
        assert_eq!(rows.iter().map(|r| r.visits).sum::<u64>(), a.visits);
        assert_eq!(a.per_lane, [4, 3, 2, 1, 1, 1, 1, 1, 0, 0, 0, 0, 0, 0, 0, 0]);
        // Sixteen-ray packets' lanes 8-15.
        a.visit(5, 0x8100);
        assert_eq!((a.per_lane[8], a.per_lane[15], a.per_depth[5].active_lanes), (1, 1, 2));
    }

    const MAX_DEPTH_ROW: usize = crate::util::morton::MAX_LEVELS as usize;
}
