//! The thesis's single-ray octree traversal (section 2.1, appendix A.1.1–A.1.2).
//!
//! The ray is clipped to the root cube, giving the segment [a, b]; both ends go to
//! voxel space, where the root is [−1, 1]³ and each node splits at its centre
//! planes. An explicit stack holds (node, depth, tin, tout, planes), the segment
//! parameters where the ray enters and leaves the node and the node's centre
//! planes, derived from its parent's at push ([`crate::geom::child_planes`]): nodes store
//! only their children (thesis 3.1 notes the planes can be computed in the
//! traversal), and as dyadic rationals the derived planes are exactly the
//! cell's. For a node:
//!
//! * sign masks A and B of p_in and p_out against the three centre planes (bit set
//!   = below the plane; x = 4, y = 2, z = 1) are the child indices where the
//!   segment enters and leaves the node (figure 2.4);
//! * C = A XOR B marks the planes the segment crosses inside the node, and is the
//!   write mask over plane parameters initialised to FLT_MAX, so planes not
//!   crossed sort last and parallel segments need no special case;
//! * the sort bits P_first and P_last name the first and last plane crossed; the
//!   children visited are A, A ⊕ P_first, B ⊕ P_last, B (as many as crossings + 1),
//!   pushed back to front so they pop front to back.
//!
//! Where the pseudocode has typos, this follows the text: p_in interpolates with
//! t_in (A.1.1 line 16 has t_out), the segment is a + t(b − a), and the one-crossing
//! case pushes (t_first, t_out) for B.
//!
//! Three additions make it numerically robust, none of which changes a
//! well-conditioned ray's result: points are interpolated as a + t·(b − a), so a
//! segment lying in a plane stays exactly in it; direction components too small to
//! invert are flushed to zero (the segment moves less than 10⁻²⁰ of the root on that
//! axis); and crossing parameters are clamped into [t_in, t_out], so a child's
//! segment never leaves its parent's and rounding cannot open a gap between siblings.
//! A point on a splitting plane belongs to the child above it (the sign of +0 is
//! clear), so cells are half-open [lo, hi) and rays in a plane see the cells above it.

use super::leaf::{cell_span, half_of, parent_hit, LeafShape, ParentHit};
use super::{clip_root, Counters, Hit, RayPacket, SecondaryPacket, Traversal};
use crate::geom::{half_edge, offset_planes, RootCube};
use crate::octree::{Descriptor, NodeStore};
use glam::Vec3;

/// The single-ray traversal, applied to each lane of a packet in turn.
pub struct Scalar;

/// Deep enough for 21 levels: a node replaces itself by at most four children.
pub(crate) const STACK_SIZE: usize = 3 * crate::util::morton::MAX_LEVELS as usize + 4;

/// Direction components below this are flushed to zero before inversion.
pub(crate) const TINY: f32 = 1e-20;

/// Depth marking a stack entry that stands in for a child whose page is not
/// resident: it is popped as a hit on its parent, the deepest resident level.
pub(crate) const STAND_IN: u32 = u32::MAX;

/// The root cube in voxel space.
const VOXEL_ROOT: RootCube = RootCube { min: Vec3::NEG_ONE, size: 2.0 };

/// A ray's segment through the root cube, in voxel space.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Segment {
    /// Entry point a (voxel space).
    pub a: [f32; 3],
    /// b − a, tiny components flushed to zero.
    pub d: [f32; 3],
    /// 1 / d (±∞ where d is zero; never used there, as no plane is crossed).
    pub inv: [f32; 3],
    /// World-space ray parameter of a, and of b minus that of a.
    pub t0: f32,
    pub len: f32,
    /// The level-of-detail test's line (see [`Segment::with_lod`]): a node of
    /// half edge h (voxel space) entered at parameter t is small enough where
    /// h ≤ lod_bias + lod_slope · t. Both zero without level of detail.
    pub lod_bias: f32,
    pub lod_slope: f32,
}

impl Segment {
    /// Moves the ray to voxel space and clips it to the root there. Working
    /// relative to the root's corner rather than in world space keeps precision
    /// when world coordinates are large next to the octree (a world-space entry
    /// point would round to the coordinates' ulp).
    #[inline(always)]
    pub fn new(cube: &RootCube, origin: Vec3, dir: Vec3) -> Option<Segment> {
        Self::clipped::<false>(cube, origin, dir, f32::INFINITY)
    }

    /// A secondary ray's segment: [`Segment::new`]'s, ending at world
    /// distance `t_max` if that comes before the root's far side (`None` when
    /// it comes before the root's near side).
    #[inline(always)]
    pub fn new_bounded(cube: &RootCube, origin: Vec3, dir: Vec3, t_max: f32) -> Option<Segment> {
        Self::clipped::<true>(cube, origin, dir, t_max)
    }

    /// The two set-ups in one: without `BOUNDED` the clip to `t_max` compiles
    /// away, so primary rays keep their arithmetic and their cost. The ray
    /// parameter is the world distance in both spaces (voxel space scales the
    /// direction with the positions), so `t_max` clips it as it is.
    #[inline(always)]
    fn clipped<const BOUNDED: bool>(cube: &RootCube, origin: Vec3, dir: Vec3, t_max: f32) -> Option<Segment> {
        let o = voxel_origin(cube, origin);
        let dv = dir * (2.0 / cube.size);
        let (t0, mut t1) = clip_root(&VOXEL_ROOT, o, dv)?;
        if BOUNDED {
            t1 = t1.min(t_max);
            if t1 < t0 {
                return None;
            }
        }
        // Adding +0 turns a −0 into +0 and changes nothing else. Which zero a
        // min or max returns on a ±0 tie differs between targets (and between
        // scalar and vector instructions), so this keeps the packet traversals'
        // vector set-up bit-identical everywhere.
        let (t0, t1) = (t0 + 0.0, t1 + 0.0);
        let a = (o + dv * t0).to_array();
        let b = (o + dv * t1).to_array();
        let mut d = [0.0f32; 3];
        let mut inv = [0.0f32; 3];
        for k in 0..3 {
            let dk = b[k] - a[k];
            d[k] = if dk.abs() < TINY { 0.0 } else { dk };
            inv[k] = 1.0 / d[k];
        }
        Some(Segment { a, d, inv, t0, len: t1 - t0, lod_bias: 0.0, lod_slope: 0.0 })
    }

    /// The segment with its level-of-detail line for the pixel cone `lod`
    /// ([`RayPacket::lod`]): a node's world edge 2h·size/2 is at most the
    /// footprint lod·(t0 + t·len) where h ≤ k·t0 + k·len·t, k = lod / size.
    /// Every traversal computes k, the two products and the test with these
    /// operations on these values, so all make the same decision bit for bit.
    #[inline(always)]
    pub fn with_lod(mut self, cube: &RootCube, lod: f32) -> Segment {
        let k = lod_coef(cube, lod);
        self.lod_bias = k * self.t0;
        self.lod_slope = k * self.len;
        self
    }

    /// Whether a node at `depth` entered at parameter `tin` is no larger
    /// than the ray's pixel footprint there.
    #[inline(always)]
    pub fn lod_stops(&self, depth: u32, tin: f32) -> bool {
        half_of(depth) <= self.lod_bias + self.lod_slope * tin
    }

    /// World distance of segment parameter `t`.
    #[inline(always)]
    pub fn world_t(&self, t: f32) -> f32 {
        self.t0 + t * self.len
    }
}

/// A ray origin in voxel space, where the root is [−1, 1]³: the transform
/// every traversal's set-up starts from (the packets' `packet::clip` too),
/// so that all of them place a ray's start with the same operations.
#[inline(always)]
pub(crate) fn voxel_origin(cube: &RootCube, p: Vec3) -> Vec3 {
    (p - cube.min) * (2.0 / cube.size) - Vec3::ONE
}

/// The per-packet factor k = lod / size of the level-of-detail line, one
/// division shared by every traversal's set-up.
#[inline(always)]
pub(crate) fn lod_coef(cube: &RootCube, lod: f32) -> f32 {
    lod / cube.size
}

/// The sort bits of thesis COMPARE-RAYS from the three plane parameters and
/// their minimum and maximum: P_first names the plane crossed first, P_last the
/// one crossed last (x = 4, y = 2, z = 1). The comparisons run in the thesis's
/// order and a later equality wins, which settles ties: for P_first z beats y
/// beats x, for P_last x beats y beats z. Uncrossed planes carry FLT_MAX and so
/// sort last. The packet traversals apply the same rule to vectors (`packet`) and
/// to tied lanes (`packet-fast`); `sort_bits_and_child_order_are_one_rule` holds
/// the vector form to this one.
#[inline(always)]
pub(crate) fn sort_bits([tx, ty, tz]: [f32; 3], tmin: f32, tmax: f32) -> (usize, usize) {
    let mut pfirst = 4usize;
    if tmin == ty {
        pfirst = 2;
    }
    if tmin == tz {
        pfirst = 1;
    }
    let mut plast = 1usize;
    if tmax == ty {
        plast = 2;
    }
    if tmax == tx {
        plast = 4;
    }
    (pfirst, plast)
}

/// PUSH-CHILD-NODES: the children a segment visits in a node, A, A ⊕ P_first,
/// B ⊕ P_last, B (as many as planes crossed, A ⊕ B, plus one), each with its
/// part of the segment from `ts` = [t_in, t_min, t_mid, t_max, t_out], handed to
/// `push` back to front so that a stack pops them front to back. Every traversal
/// of the thesis's (scalar, `packet`, `packet-fast`'s tied rays) takes its
/// children from here.
#[inline(always)]
pub(crate) fn push_back_to_front<T: Copy>(
    ma: usize,
    mb: usize,
    pfirst: usize,
    plast: usize,
    [tin, tmin, tmid, tmax, tout]: [T; 5],
    mut push: impl FnMut(usize, T, T),
) {
    match (ma ^ mb).count_ones() {
        3 => {
            push(mb, tmax, tout);
            push(mb ^ plast, tmid, tmax);
            push(ma ^ pfirst, tmin, tmid);
            push(ma, tin, tmin);
        }
        2 => {
            push(mb, tmid, tout);
            push(ma ^ pfirst, tmin, tmid);
            push(ma, tin, tmin);
        }
        1 => {
            push(mb, tmin, tout);
            push(ma, tin, tmin);
        }
        _ => push(ma, tin, tout),
    }
}

/// A stack entry, 16 bytes. The node's centre planes are not in it: every
/// entry at depth d is a child of the node at depth d − 1 visited last (a
/// node's children are all popped before anything below them on the stack),
/// so a pop derives them from that node's planes, kept per depth, and the
/// entry's slot. That is the same float arithmetic as deriving them at push,
/// done only for the children actually visited.
#[derive(Clone, Copy)]
struct Entry {
    node: u32,
    /// `depth << 3 | slot` (the node's child index in its parent), or
    /// [`STAND_IN`].
    depth_slot: u32,
    tin: f32,
    tout: f32,
}

/// Traces one ray (thesis TRACERAY); `stop_depth` is the depth at which the
/// traversal returns a node (a leaf or the deepest resident node returns earlier).
#[inline]
pub fn trace_ray<S: NodeStore + ?Sized, C: Counters>(
    store: &S,
    origin: Vec3,
    dir: Vec3,
    stop_depth: u32,
    counters: &mut C,
) -> Hit {
    trace_ray_shaped::<super::Cube, S, C>(store, origin, dir, stop_depth, counters)
}

/// [`trace_ray`] with leaves hit as shape `L`: a ray that misses a leaf's
/// shape goes on to the next leaf.
#[inline]
pub fn trace_ray_shaped<L: LeafShape, S: NodeStore + ?Sized, C: Counters>(
    store: &S,
    origin: Vec3,
    dir: Vec3,
    stop_depth: u32,
    counters: &mut C,
) -> Hit {
    if store.is_empty() {
        return Hit::MISS;
    }
    let Some(seg) = Segment::new(&store.root_cube(), origin, dir) else {
        return Hit::MISS;
    };
    trace_segment::<L, false, S, C>(store, &seg, 0.0, stop_depth, counters)
}

/// [`trace_ray_shaped`] with level of detail: the ray also stops at the first
/// node no larger than its pixel cone `lod` ([`RayPacket::lod`]) at the
/// distance where it enters it, hit as a cube unless it is a leaf of the
/// tree; `lod` = 0 turns that off.
#[inline]
pub fn trace_ray_lod<L: LeafShape, S: NodeStore + ?Sized, C: Counters>(
    store: &S,
    origin: Vec3,
    dir: Vec3,
    stop_depth: u32,
    lod: f32,
    counters: &mut C,
) -> Hit {
    trace_ray_from::<L, S, C>(store, origin, dir, 0.0, stop_depth, lod, counters)
}

/// [`trace_ray_lod`] for a ray that hits nothing nearer than the world
/// distance `near` ([`Traversal::trace_from`]): the segment starts at
/// (near − t0)/len, as the packet traversals start theirs.
#[inline]
pub fn trace_ray_from<L: LeafShape, S: NodeStore + ?Sized, C: Counters>(
    store: &S,
    origin: Vec3,
    dir: Vec3,
    near: f32,
    stop_depth: u32,
    lod: f32,
    counters: &mut C,
) -> Hit {
    if store.is_empty() {
        return Hit::MISS;
    }
    let cube = store.root_cube();
    let Some(seg) = Segment::new(&cube, origin, dir) else {
        return Hit::MISS;
    };
    let c = if near > 0.0 { (near - seg.t0) / seg.len } else { 0.0 };
    if c >= 1.0 {
        return Hit::MISS;
    }
    // NaN (a zero-length segment at `near`) starts at 0.
    let start = if c > 0.0 { c } else { 0.0 };
    // Not above 0 (NaN included) is off. A copy of the loop of its own: without
    // level of detail the test compiles away.
    if lod.partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater) {
        return trace_segment::<L, false, S, C>(store, &seg, start, stop_depth, counters);
    }
    trace_segment::<L, true, S, C>(store, &seg.with_lod(&cube, lod), start, stop_depth, counters)
}

/// [`Scalar::trace_shaped`] with level of detail, out of line (see
/// `packet::trace_lod`).
#[inline(never)]
fn trace_lanes_lod<L: LeafShape, S: NodeStore + ?Sized, C: Counters>(
    store: &S,
    rays: &RayPacket,
    stop_depth: u32,
    counters: &mut C,
) -> [Hit; 8] {
    let lod = rays.lod;
    super::each_lane(rays, counters, |o, d, c| trace_ray_lod::<L, S, _>(store, o, d, stop_depth, lod, c))
}

/// Traces one secondary ray, from `origin` along `dir` as far as `t_max`
/// (see [`Traversal::trace_secondary`]).
#[inline]
pub fn trace_ray_to<S: NodeStore + ?Sized, C: Counters>(
    store: &S,
    origin: Vec3,
    dir: Vec3,
    t_max: f32,
    stop_depth: u32,
    counters: &mut C,
) -> Hit {
    if store.is_empty() {
        return Hit::MISS;
    }
    let Some(seg) = Segment::new_bounded(&store.root_cube(), origin, dir, t_max) else {
        return Hit::MISS;
    };
    // Secondary rays see leaves as cubes (a shadow or AO ray starts two
    // voxels off the surface, outside the leaves whose shapes it leaves).
    trace_segment::<super::Cube, false, S, C>(store, &seg, 0.0, stop_depth, counters)
}

/// The traversal loop along a segment (primary or secondary), leaves hit as
/// shape `L`; with `LOD`, also stopping where [`Segment::lod_stops`].
#[inline(always)]
fn trace_segment<L: LeafShape, const LOD: bool, S: NodeStore + ?Sized, C: Counters>(
    store: &S,
    seg: &Segment,
    start: f32,
    stop_depth: u32,
    counters: &mut C,
) -> Hit {
    let mut stack = [Entry { node: 0, depth_slot: 0, tin: 0.0, tout: 0.0 }; STACK_SIZE];
    stack[0] = Entry { node: 0, depth_slot: 0, tin: start, tout: 1.0 };
    // The centre planes of the node visited last at each depth.
    let mut path = [[0.0f32; 3]; crate::util::morton::MAX_LEVELS as usize + 1];
    let mut sp = 1usize;
    while sp > 0 {
        sp -= 1;
        let Entry { node, depth_slot, tin, tout } = stack[sp];
        let depth = if depth_slot == STAND_IN { STAND_IN } else { depth_slot >> 3 };
        counters.visit(depth, 1);
        // At the stop depth (a stand-in's is past every one) or a node no
        // larger than the pixel the node is not read: it counts as a leaf.
        let descend = depth < stop_depth && !(LOD && seg.lod_stops(depth, tin));
        let tn = if descend { store.node(node) } else { Descriptor::default() };
        if tn.is_leaf() {
            if L::IS_CUBE || depth == STAND_IN {
                return Hit { node, t: seg.world_t(tin) };
            }
            // At the stop depth only a leaf of the tree has a shape.
            let tn = if descend { tn } else { store.node(node) };
            if !tn.is_leaf() {
                return Hit { node, t: seg.world_t(tin) };
            }
            // A leaf of the tree: its centre from its parent's planes.
            let centre = match depth {
                0 => [0.0; 3],
                _ => {
                    let up = depth as usize - 1;
                    offset_planes(path[up], half_edge(up as u32), (depth_slot & 7) as usize)
                }
            };
            match L::hit(&tn, centre, half_of(depth), seg.a, seg.d, tin, tout) {
                Some(t) => return Hit { node, t: seg.world_t(t) },
                None => continue,
            }
        }
        if depth > 0 {
            let up = depth as usize - 1;
            path[depth as usize] = offset_planes(path[up], half_edge(up as u32), (depth_slot & 7) as usize);
        }
        let pl = path[depth as usize];
        if let Some(shape) = if L::PARENTS { L::parent(store, node, &tn, pl, half_of(depth)) } else { None } {
            let resident = store.children_resident(tn.first_child);
            // Where the ray starts inside the node (the beam pass's start
            // distances), from the node's faces instead.
            let span = if tin == start {
                (cell_span(seg.a, seg.d, seg.inv, pl, half_of(depth)).0, tout)
            } else {
                (tin, tout)
            };
            match parent_hit::<L>(&shape, &tn, node, resident, pl, seg.a, seg.d, span) {
                ParentHit::Miss => continue,
                ParentHit::Hit(node, t) => return Hit { node, t: seg.world_t(t) },
                ParentHit::Descend => {}
            }
        }
        let (a, d, inv) = (seg.a, seg.d, seg.inv);
        // p_in, p_out and their sign masks against the centre planes.
        let pin = [a[0] + tin * d[0], a[1] + tin * d[1], a[2] + tin * d[2]];
        let pout = [a[0] + tout * d[0], a[1] + tout * d[1], a[2] + tout * d[2]];
        let ma = (((pin[0] < pl[0]) as usize) << 2)
            | (((pin[1] < pl[1]) as usize) << 1)
            | (pin[2] < pl[2]) as usize;
        let mb = (((pout[0] < pl[0]) as usize) << 2)
            | (((pout[1] < pl[1]) as usize) << 1)
            | (pout[2] < pl[2]) as usize;
        let mc = ma ^ mb;
        // Plane parameters, written only where C says the plane is crossed.
        let cross = |axis: usize, bit: usize| -> f32 {
            if mc & bit != 0 {
                ((pl[axis] - a[axis]) * inv[axis]).max(tin).min(tout)
            } else {
                f32::MAX
            }
        };
        let tx = cross(0, 4);
        let ty = cross(1, 2);
        let tz = cross(2, 1);
        let tmin = tx.min(ty).min(tz);
        let tmax = tx.max(ty).max(tz);
        let tmid = tx.min(ty).max(tx.max(ty).min(tz));
        let (pfirst, plast) = sort_bits([tx, ty, tz], tmin, tmax);
        let resident = store.children_resident(tn.first_child);
        let below = (depth + 1) << 3;
        push_back_to_front(ma, mb, pfirst, plast, [tin, tmin, tmid, tmax, tout], |slot, t_in, t_out| {
            if !tn.has_child(slot) {
                return;
            }
            stack[sp] = if resident {
                Entry { node: tn.child(slot), depth_slot: below | slot as u32, tin: t_in, tout: t_out }
            } else {
                Entry { node, depth_slot: STAND_IN, tin: t_in, tout: t_out }
            };
            sp += 1;
        });
    }
    Hit::MISS
}

impl Traversal for Scalar {
    const NAME: &'static str = "scalar";

    fn trace_shaped<L: LeafShape, S: NodeStore + ?Sized, C: Counters>(
        store: &S,
        rays: &RayPacket,
        stop_depth: u32,
        counters: &mut C,
    ) -> [Hit; 8] {
        if rays.lod > 0.0 {
            return trace_lanes_lod::<L, S, C>(store, rays, stop_depth, counters);
        }
        super::each_lane(rays, counters, |o, d, c| trace_ray_shaped::<L, S, _>(store, o, d, stop_depth, c))
    }

    fn trace_from<L: LeafShape, S: NodeStore + ?Sized, C: Counters>(
        store: &S,
        rays: &RayPacket,
        near: f32,
        stop_depth: u32,
        counters: &mut C,
    ) -> [Hit; 8] {
        let lod = rays.lod;
        super::each_lane(rays, counters, |o, d, c| {
            trace_ray_from::<L, S, _>(store, o, d, near, stop_depth, lod, c)
        })
    }

    fn trace_secondary<S: NodeStore + ?Sized, C: Counters>(
        store: &S,
        rays: &SecondaryPacket,
        stop_depth: u32,
        counters: &mut C,
    ) -> [Hit; 8] {
        super::each_secondary_lane(rays, counters, |o, d, t, c| trace_ray_to(store, o, d, t, stop_depth, c))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::octree::Octree;
    use crate::traverse::testing::*;
    use crate::traverse::trace_one;

    fn hit(t: &Octree, o: Vec3, d: Vec3) -> Hit {
        trace_one::<Scalar, _>(t, o, d, t.levels)
    }

    fn assert_agrees(t: &Octree, stop: u32, rays: &[(Vec3, Vec3)], what: &str) {
        assert_matches_reference::<Scalar, _>(t, stop, rays, what);
    }

    fn node_at(t: &Octree, depth: u32, c: [u32; 3]) -> u32 {
        t.cells().iter().position(|&x| x == (depth, c)).expect("cell exists") as u32
    }

    #[test]
    fn a_million_random_rays_agree_with_the_reference() {
        let mut rng = Rng(1);
        let mut total = 0;
        for i in 0..100 {
            let levels = 3 + (i % 5) as u32;
            let root = RootCube {
                min: Vec3::new(rng.f32() * 4.0 - 2.0, rng.f32(), -rng.f32()),
                size: 0.5 + 3.0 * rng.f32(),
            };
            let t = random_tree(&mut rng, root, levels, 6 + i % 10, 1 + (i % 3) as u32);
            let rays = random_rays(&mut rng, &root, 10_000);
            total += rays.len();
            assert_agrees(&t, levels, &rays, &format!("tree {i}"));
        }
        assert_eq!(total, 1_000_000);
    }

    #[test]
    fn hard_cases_agree_with_the_reference() {
        let mut rng = Rng(2);
        for (i, &levels) in [2u32, 3, 4, 5, 6].iter().enumerate() {
            let root = RootCube { min: Vec3::new(-1.0, 0.0, 2.0), size: 2.0 };
            let t = random_tree(&mut rng, root, levels, 12, 1 + i as u32 % 2);
            let rays = hard_rays(&mut rng, &root, levels, 40_000);
            assert_agrees(&t, levels, &rays, &format!("{levels} levels"));
        }
    }

    #[test]
    fn deep_trees_of_16_to_21_levels_agree() {
        let mut rng = Rng(3);
        for &levels in &[16u32, 18, 21] {
            let root = RootCube { min: Vec3::new(-3.0, -3.0, -3.0), size: 6.0 };
            // Blocks large enough that their intersections exceed the f32 tolerance.
            let block = 1u32 << levels.saturating_sub(17);
            let t = random_tree(&mut rng, root, levels, 3, block.max(8));
            let mut rays = random_rays(&mut rng, &root, 20_000);
            rays.extend(hard_rays(&mut rng, &root, levels, 20_000));
            assert_agrees(&t, levels, &rays, &format!("{levels} levels"));
            // Stopping early on a deep tree returns that depth's nodes.
            assert_agrees(&t, 9, &rays[..5000], &format!("{levels} levels, stop 9"));
        }
    }

    #[test]
    fn very_large_and_very_small_coordinates_agree() {
        let mut rng = Rng(4);
        for &(min, size) in
            &[(1.0e6f32, 1.0e-1f32), (-3.0e7, 1.0e3), (0.0, 1.0e20), (1.0e-20, 1.0e-18), (-5.0e-30, 1.0e-28)]
        {
            let root = RootCube { min: Vec3::splat(min), size };
            let t = random_tree(&mut rng, root, 5, 10, 2);
            let mut rays = random_rays(&mut rng, &root, 20_000);
            rays.extend(hard_rays(&mut rng, &root, 5, 20_000));
            assert_agrees(&t, 5, &rays, &format!("root at {min}, size {size}"));
        }
    }

    #[test]
    fn stop_depth_returns_nodes_of_that_depth() {
        let mut rng = Rng(5);
        let root = RootCube { min: Vec3::ZERO, size: 1.0 };
        let t = random_tree(&mut rng, root, 6, 20, 1);
        let cells = t.cells();
        let rays = random_rays(&mut rng, &root, 20_000);
        for stop in 0..6 {
            assert_agrees(&t, stop, &rays, &format!("stop {stop}"));
            for &(o, d) in &rays[..2000] {
                let h = trace_one::<Scalar, _>(&t, o, d, stop);
                if h.is_hit() {
                    assert_eq!(cells[h.node as usize].0, stop);
                }
            }
        }
    }

    /// Root [0, 4]³, two levels: cells of edge 1.
    fn pair() -> (Octree, u32, u32) {
        let root = RootCube { min: Vec3::ZERO, size: 4.0 };
        let t = tree_from_coords(root, 2, &[[1, 1, 1], [2, 1, 1]]);
        let a = node_at(&t, 2, [1, 1, 1]);
        let b = node_at(&t, 2, [2, 1, 1]);
        (t, a, b)
    }

    #[test]
    fn a_ray_in_a_splitting_plane_sees_the_cell_above_it() {
        let (t, _, b) = pair();
        // x = 2 is the root's centre plane, A's high face and B's low face.
        for d in [Vec3::Y, Vec3::new(0.0, 1.0, -0.0), Vec3::new(-0.0, 1.0, 0.0)] {
            assert_eq!(hit(&t, Vec3::new(2.0, -1.0, 1.5), d), Hit { node: b, t: 2.0 });
        }
        // In two splitting planes at once (x = 2 and z = 2): cells above are empty.
        assert_eq!(hit(&t, Vec3::new(2.0, -1.0, 2.0), Vec3::Y), Hit::MISS);
    }

    #[test]
    fn axis_parallel_rays_with_signed_zeros_are_exact() {
        let (t, a, b) = pair();
        for d in [Vec3::new(-1.0, -0.0, 0.0), Vec3::new(-1.0, 0.0, -0.0), Vec3::NEG_X] {
            assert_eq!(hit(&t, Vec3::new(5.0, 1.5, 1.5), d), Hit { node: b, t: 2.0 });
        }
        for d in [Vec3::new(1.0, -0.0, -0.0), Vec3::X] {
            assert_eq!(hit(&t, Vec3::new(-1.0, 1.25, 1.75), d), Hit { node: a, t: 2.0 });
        }
        // Along the shared edge line y = 1 of both cells, from -x: A first.
        assert_eq!(hit(&t, Vec3::new(-1.0, 1.0, 1.5), Vec3::X), Hit { node: a, t: 2.0 });
    }

    #[test]
    fn origins_inside_voxels_and_at_the_centre_hit_at_zero() {
        let (t, a, b) = pair();
        let mut rng = Rng(6);
        for _ in 0..1000 {
            let d = rng.dir();
            assert_eq!(hit(&t, Vec3::new(1.3, 1.7, 1.1), d), Hit { node: a, t: 0.0 });
            assert_eq!(hit(&t, Vec3::new(2.0, 1.0, 1.0), d), Hit { node: b, t: 0.0 }, "on B's corner");
        }
        // At the root's exact centre the cell above every plane holds the origin.
        let root = RootCube { min: Vec3::ZERO, size: 4.0 };
        let c = tree_from_coords(root, 2, &[[2, 2, 2], [0, 0, 0]]);
        let above = node_at(&c, 2, [2, 2, 2]);
        for _ in 0..1000 {
            assert_eq!(hit(&c, Vec3::splat(2.0), rng.dir()), Hit { node: above, t: 0.0 });
        }
    }

    #[test]
    fn origin_on_the_root_surface_and_grazing_rays() {
        let root = RootCube { min: Vec3::ZERO, size: 4.0 };
        let t = tree_from_coords(root, 2, &[[0, 0, 0], [3, 3, 3]]);
        let low = node_at(&t, 2, [0, 0, 0]);
        let high = node_at(&t, 2, [3, 3, 3]);
        // Starting on the root's surface face inside a voxel's face.
        assert_eq!(hit(&t, Vec3::new(0.0, 0.5, 0.5), Vec3::X), Hit { node: low, t: 0.0 });
        assert_eq!(hit(&t, Vec3::new(4.0, 3.5, 3.5), Vec3::NEG_X), Hit { node: high, t: 0.0 });
        // Grazing the root's low face z = 0 along +x: inside the closed root box,
        // and the cells on that face are above the plane z = 0.
        assert_eq!(hit(&t, Vec3::new(-1.0, 0.5, 0.0), Vec3::X), Hit { node: low, t: 1.0 });
        // Grazing the max faces: the top cells hold their max faces too.
        assert_eq!(hit(&t, Vec3::new(-1.0, 3.5, 4.0), Vec3::X), Hit { node: high, t: 4.0 });
        assert_eq!(hit(&t, Vec3::new(-1.0, 4.0, 4.0), Vec3::X), Hit { node: high, t: 4.0 });
        // Just outside: a miss.
        assert_eq!(hit(&t, Vec3::new(-1.0, 0.5, -1e-6), Vec3::X), Hit::MISS);
    }

    #[test]
    fn a_closed_wall_is_never_leaked_through() {
        let mut rng = Rng(7);
        for &levels in &[3u32, 5, 8] {
            let n = 1u32 << levels;
            let root = RootCube { min: Vec3::new(-1.0, -1.0, -1.0), size: 2.0 };
            let (lo, hi) = (n / 8, n - 1 - n / 8);
            let t = shell_tree(root, levels, lo, hi);
            let mut rays = Vec::new();
            for _ in 0..30_000 {
                // Origins strictly inside the shell: random points and lattice points.
                let c = if rng.below(2) == 0 {
                    [0; 3].map(|_| (lo + 1) as f32 + rng.f32() * (hi - lo - 1) as f32)
                } else {
                    [0; 3].map(|_| (lo + 1 + rng.below((hi - lo - 1) as u64) as u32) as f32)
                };
                let o = grid_point(&root, levels, c);
                let d = match rng.below(4) {
                    0 => rng.dir(),
                    1 => [Vec3::X, Vec3::NEG_X, Vec3::Y, Vec3::NEG_Y, Vec3::Z, Vec3::NEG_Z]
                        [rng.below(6) as usize],
                    2 => Vec3::new(
                        [1.0, -1.0][rng.below(2) as usize],
                        [1.0, -1.0][rng.below(2) as usize],
                        [1.0, -1.0, 0.0][rng.below(3) as usize],
                    )
                    .normalize(),
                    // Aimed exactly at a lattice point of the wall (an edge or corner).
                    _ => {
                        let mut w = [0; 3].map(|_| (lo + rng.below((hi - lo + 2) as u64) as u32) as f32);
                        w[rng.below(3) as usize] =
                            if rng.below(2) == 0 { lo as f32 } else { (hi + 1) as f32 };
                        (grid_point(&root, levels, w) - o).normalize()
                    }
                };
                rays.push((o, d));
            }
            for &(o, d) in &rays {
                assert!(hit(&t, o, d).is_hit(), "{levels} levels: ray from {o} along {d} escaped the shell");
            }
            assert_agrees(&t, levels, &rays[..5000], &format!("shell, {levels} levels"));
        }
    }

    #[test]
    fn empty_tree_and_missing_rays() {
        let root = RootCube { min: Vec3::ZERO, size: 1.0 };
        let empty = tree_from_coords(root, 3, &[]);
        assert_eq!(hit(&empty, Vec3::splat(-1.0), Vec3::ONE.normalize()), Hit::MISS);
        let (t, _, _) = pair();
        assert_eq!(hit(&t, Vec3::new(-1.0, 1.5, 1.5), Vec3::NEG_X), Hit::MISS, "pointing away");
        assert_eq!(hit(&t, Vec3::new(-1.0, 1.5, 1.5), Vec3::ZERO), Hit::MISS, "no direction");
    }
}
