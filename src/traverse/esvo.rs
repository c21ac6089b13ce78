//! The benchmark traversal of the thesis (section 2.3.1, compared in section 5.3,
//! Table 5.1): the sparse voxel octree traversal of Laine and Karras, "Efficient
//! Sparse Voxel Octrees" (I3D 2010), written from the paper's description and run
//! on this crate's node data.
//!
//! * The root cube is mapped to [1, 2]³, where every cell corner is a float whose
//!   bit pattern is the cell's position: a cell at scale `s` (edge 2^(s−23)) has
//!   its low `s` mantissa bits zero.
//! * The ray is mirrored on every axis where it runs positive, so in the mirrored
//!   frame it runs negative on all three: the exit planes of a cell are always its
//!   low faces, the cell's corner `pos`. The octant mask records the mirrored axes.
//! * Direction components smaller than 2⁻²³ become ±2⁻²³ with their sign (−0
//!   becomes −2⁻²³), so no division is by zero and a ray lying in a plane is
//!   treated as if tilted infinitesimally to the side its zero's sign points to.
//! * A stack indexed by scale holds (parent, t_max) of every level descended
//!   through; PUSH descends into the child the ray is in, ADVANCE steps every axis
//!   whose exit plane is reached first (an edge or corner steps two or three axes
//!   at once), and POP, when a step leaves the parent, finds the level to return to
//!   as the highest bit in which the old and new positions' bit patterns differ.
//!
//! Child indices: in the mirrored frame `idx` has a bit set (x = 4, y = 2, z = 1,
//! the thesis's order) when the child is in the mirrored upper half. On a mirrored
//! axis the mirrored upper half is the original lower half, on the others it is
//! the original upper half; the thesis's index has its bit set for the original
//! lower half. So the thesis index is `idx ^ !octant` (bits of the axes not
//! mirrored flip), computed once per ray as `flip`.
//!
//! Two choices differ from the paper for accuracy on a CPU, neither changing the
//! algorithm: the ray starts at its entry point into the root (so the position in
//! the plane-crossing formula is in [1, 2] and the ±2⁻²³ tilt moves it less than a
//! leaf at 21 levels), and crossings are computed as (plane − p)·(−1/|d|), whose
//! subtraction is exact in [1, 2], instead of the fused plane·c − bias with its
//! cancellation.

use super::leaf::{cell_span, half_of, parent_hit, LeafShape, ParentHit, FLAG_SLAB};
use super::scalar::Segment;
use super::{clip_root, Counters, Hit, RayPacket, SecondaryPacket, Traversal};
use crate::geom::RootCube;
use crate::octree::{Descriptor, NodeStore};
use glam::Vec3;

/// The Laine–Karras traversal, applied to each lane of a packet in turn.
pub struct Esvo;

/// Scale of the root: the mantissa width, so positions in [1, 2] address cells
/// down to 2⁻²³.
const S_MAX: u32 = 23;

/// 2⁻²³: the smallest direction component the traversal uses.
const EPS: f32 = 1.0 / (1u32 << S_MAX) as f32;

/// A ray visits at most a few cells per level per node it passes; this only
/// guards against a float corner case looping forever.
const MAX_ITERATIONS: u32 = 1 << 16;

/// The root cube in the traversal's space.
const UNIT_ROOT: RootCube = RootCube { min: Vec3::ONE, size: 1.0 };

/// Traces one ray; the result follows [`super::scalar::trace_ray`]'s conventions
/// except where the ray passes exactly between cells (see the module doc).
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

/// [`trace_ray`] with leaves hit as shape `L`: the shape test is the other
/// traversals' ([`LeafShape::hit`]) on the ray's segment as
/// `Segment::new` (the scalar traversal's) gives it and the leaf's cell in that frame; a ray that
/// misses a leaf's shape advances past the leaf as past an empty cell.
#[inline]
pub fn trace_ray_shaped<L: LeafShape, S: NodeStore + ?Sized, C: Counters>(
    store: &S,
    origin: Vec3,
    dir: Vec3,
    stop_depth: u32,
    counters: &mut C,
) -> Hit {
    trace::<false, false, L, S, C>(store, origin, dir, f32::INFINITY, stop_depth, 0.0, counters)
}

/// [`trace_ray_shaped`] with level of detail (see
/// [`scalar::trace_ray_lod`](super::scalar::trace_ray_lod)), tested in this
/// frame: a child of edge 2^−depth (the root's is 1) entered at parameter
/// s stops the ray where 2^−depth ≤ lod·s0 + lod·s (the footprint
/// lod·(s0 + s)·size over the size), ESVO's own `tc_max·ray_size_coef +
/// ray_size_bias ≥ scale_exp2` at the cell's entry rather than its exit. The
/// other traversals decide on their voxel-space segment, so where the
/// footprint is within rounding of the node's edge the two may differ by a
/// level (a tie the cross-checks enumerate).
#[inline]
pub fn trace_ray_lod<L: LeafShape, S: NodeStore + ?Sized, C: Counters>(
    store: &S,
    origin: Vec3,
    dir: Vec3,
    stop_depth: u32,
    lod: f32,
    counters: &mut C,
) -> Hit {
    // Not above 0 (NaN included) is off.
    if lod.partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater) {
        return trace_ray_shaped::<L, S, C>(store, origin, dir, stop_depth, counters);
    }
    trace::<false, true, L, S, C>(store, origin, dir, f32::INFINITY, stop_depth, lod, counters)
}

/// [`Esvo::trace_shaped`] with level of detail, out of line (see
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

/// Traces one secondary ray as far as world distance `t_max`: a node entered
/// past it is a miss, and the walk ends once the ray's position passes it.
#[inline]
pub fn trace_ray_to<S: NodeStore + ?Sized, C: Counters>(
    store: &S,
    origin: Vec3,
    dir: Vec3,
    t_max: f32,
    stop_depth: u32,
    counters: &mut C,
) -> Hit {
    // Secondary rays see leaves as cubes, as in the other traversals.
    trace::<true, false, super::Cube, S, C>(store, origin, dir, t_max, stop_depth, 0.0, counters)
}

/// The walk, leaves hit as shape `L`; without `BOUNDED` the checks against
/// `t_end` compile away, and without `LOD` the level-of-detail test.
// Per-axis loops index several arrays (p, coef, pos, tc) by the same axis.
#[allow(clippy::needless_range_loop, clippy::too_many_arguments)]
#[inline(always)]
fn trace<const BOUNDED: bool, const LOD: bool, L: LeafShape, S: NodeStore + ?Sized, C: Counters>(
    store: &S,
    origin: Vec3,
    dir: Vec3,
    t_end: f32,
    stop_depth: u32,
    lod: f32,
    counters: &mut C,
) -> Hit {
    // A hit entered past the end of a bounded ray is no hit.
    let bound = |h: Hit| if BOUNDED && h.t > t_end { Hit::MISS } else { h };
    if store.is_empty() {
        return Hit::MISS;
    }
    let cube = store.root_cube();
    // Parameter s = t / size: the direction keeps unit length in [1, 2]³.
    let o = (origin - cube.min) * (1.0 / cube.size) + Vec3::ONE;
    let Some((s0, _)) = clip_root(&UNIT_ROOT, o, dir) else {
        return Hit::MISS;
    };
    let world = |s: f32| (s0 + s) * cube.size;
    counters.visit(0, 1);
    if stop_depth == 0 {
        return bound(Hit { node: 0, t: world(0.0) });
    }
    // The level-of-detail line in this frame: edge ≤ lod_bias + lod · s.
    let lod_bias = lod * s0;
    let root = store.node(0);
    if LOD && !root.is_leaf() && 1.0 <= lod_bias {
        return bound(Hit { node: 0, t: world(0.0) });
    }
    if root.is_leaf() {
        if L::IS_CUBE {
            return bound(Hit { node: 0, t: world(0.0) });
        }
        return match shape_hit::<L>(&cube, origin, dir, &root, 0, ([1.0; 3], 1.0, 0)) {
            Some(t) => bound(Hit { node: 0, t }),
            None => Hit::MISS,
        };
    }
    let entry = (o + dir * s0).to_array();
    let d = dir.to_array();
    let mut p = [0.0f32; 3];
    let mut coef = [0.0f32; 3];
    let mut octant = 0usize;
    for k in 0..3 {
        let dk = if d[k].abs() < EPS { EPS.copysign(d[k]) } else { d[k] };
        // Rounding can put the entry point a hair outside the root.
        let pk = entry[k].clamp(1.0, 2.0);
        if dk > 0.0 {
            octant |= 4 >> k;
            p[k] = 3.0 - pk;
        } else {
            p[k] = pk;
        }
        coef[k] = -1.0 / dk.abs();
    }
    let flip = 7 ^ octant;
    let t_at = |k: usize, plane: f32| (plane - p[k]) * coef[k];

    let mut t_min = 0.0f32;
    let mut t_max = t_at(0, 1.0).min(t_at(1, 1.0)).min(t_at(2, 1.0));
    let mut stack = [(0u32, 0.0f32); S_MAX as usize + 1];
    let mut parent = 0u32;
    let mut scale = S_MAX - 1;
    let mut scale_exp2 = 0.5f32;
    let mut pos = [1.0f32; 3];
    let mut idx = 0usize;
    for k in 0..3 {
        // Not yet across the centre plane at entry: still in the upper half.
        if t_at(k, 1.5) > t_min {
            idx |= 4 >> k;
            pos[k] = 1.5;
        }
    }
    for _ in 0..MAX_ITERATIONS {
        let tc = [t_at(0, pos[0]), t_at(1, pos[1]), t_at(2, pos[2])];
        let tc_max = tc[0].min(tc[1]).min(tc[2]);
        let pd = store.node(parent);
        let slot = idx ^ flip;
        if pd.has_child(slot) && t_min <= t_max {
            let tv_max = t_max.min(tc_max);
            if t_min <= tv_max {
                if !store.children_resident(pd.first_child) {
                    return bound(Hit { node: parent, t: world(t_min) });
                }
                let child = pd.child(slot);
                counters.visit(S_MAX - scale, 1);
                let at_stop = S_MAX - scale >= stop_depth || (LOD && scale_exp2 <= lod_bias + lod * t_min);
                if at_stop && L::IS_CUBE {
                    return bound(Hit { node: child, t: world(t_min) });
                }
                let cd = store.node(child);
                // At the stop depth only a leaf of the tree has a shape.
                if at_stop && !cd.is_leaf() {
                    return bound(Hit { node: child, t: world(t_min) });
                }
                if cd.is_leaf() {
                    if L::IS_CUBE {
                        return bound(Hit { node: child, t: world(t_min) });
                    }
                    let cell = (pos, scale_exp2, octant);
                    if let Some(t) = shape_hit::<L>(&cube, origin, dir, &cd, S_MAX - scale, cell) {
                        return bound(Hit { node: child, t });
                    }
                    // Missed: on past the leaf as past an empty cell.
                } else {
                    // A plane leaves' parent with a slab: its cell is hit
                    // there, passed over, or walked.
                    let shaped = if L::PARENTS && cd.flags & FLAG_SLAB != 0 {
                        let cell = (pos, scale_exp2, octant);
                        parent_shape_hit::<L, S>(store, &cube, origin, dir, &cd, child, S_MAX - scale, cell)
                    } else {
                        None
                    };
                    match shaped {
                        Some(ParentHit::Hit(node, t)) => return bound(Hit { node, t }),
                        Some(ParentHit::Miss) => {}
                        Some(ParentHit::Descend) | None => {
                            // PUSH
                            stack[scale as usize] = (parent, t_max);
                            parent = child;
                            scale -= 1;
                            scale_exp2 *= 0.5;
                            idx = 0;
                            for k in 0..3 {
                                if t_at(k, pos[k] + scale_exp2) > t_min {
                                    idx |= 4 >> k;
                                    pos[k] += scale_exp2;
                                }
                            }
                            t_max = tv_max;
                            continue;
                        }
                    }
                }
            }
        }
        // ADVANCE: every axis whose exit plane comes first steps together.
        let mut step = 0usize;
        for k in 0..3 {
            if tc[k] <= tc_max {
                step |= 4 >> k;
                pos[k] -= scale_exp2;
            }
        }
        t_min = tc_max;
        if BOUNDED && world(t_min) > t_end {
            return Hit::MISS;
        }
        idx ^= step;
        // Stepping down clears an index bit; a bit that got set wrapped into
        // the next parent.
        if idx & step != 0 {
            // POP
            let mut differing = 0u32;
            for k in 0..3 {
                if step & (4 >> k) != 0 {
                    differing |= pos[k].to_bits() ^ (pos[k] + scale_exp2).to_bits();
                }
            }
            scale = 31 - differing.leading_zeros();
            if scale >= S_MAX {
                return Hit::MISS;
            }
            scale_exp2 = f32::from_bits((scale + 127 - S_MAX) << 23);
            (parent, t_max) = stack[scale as usize];
            idx = 0;
            for k in 0..3 {
                let sh = pos[k].to_bits() >> scale;
                pos[k] = f32::from_bits(sh << scale);
                if sh & 1 != 0 {
                    idx |= 4 >> k;
                }
            }
        }
    }
    Hit::MISS
}

/// The shape test of a leaf at `depth` whose cell is, in the mirrored
/// [1, 2]³ frame, the cube of edge `s` at corner `pos` (`octant`: the
/// mirrored axes): the world distance of the hit, if any. The cell's centre
/// and half edge in voxel space are exact (dyadic) and the segment is
/// [`Segment::new`]'s, so the test is the other traversals'; the leaf's part
/// of the segment is the segment clipped to the cell.
#[inline(never)]
fn shape_hit<L: LeafShape>(
    cube: &RootCube,
    origin: Vec3,
    dir: Vec3,
    leaf: &Descriptor,
    depth: u32,
    cell: ([f32; 3], f32, usize),
) -> Option<f32> {
    let (seg, centre, half, tin, tout) = cell_segment(cube, origin, dir, depth, cell)?;
    L::hit(leaf, centre, half, seg.a, seg.d, tin, tout).map(|t| seg.world_t(t))
}

/// [`parent_hit`] at the inner node `node` (`tn`) at `depth` whose cell is
/// `cell` (as for [`shape_hit`]), with world distances; `None` if the node
/// has no shape of `L`'s.
#[allow(clippy::too_many_arguments)]
#[inline(never)]
fn parent_shape_hit<L: LeafShape, S: NodeStore + ?Sized>(
    store: &S,
    cube: &RootCube,
    origin: Vec3,
    dir: Vec3,
    tn: &Descriptor,
    node: u32,
    depth: u32,
    cell: ([f32; 3], f32, usize),
) -> Option<ParentHit> {
    let (seg, centre, half, tin, tout) = cell_segment(cube, origin, dir, depth, cell)?;
    let shape = L::parent(store, node, tn, centre, half)?;
    let resident = store.children_resident(tn.first_child);
    Some(match parent_hit::<L>(&shape, tn, node, resident, centre, seg.a, seg.d, (tin, tout)) {
        ParentHit::Hit(node, t) => ParentHit::Hit(node, seg.world_t(t)),
        other => other,
    })
}

/// The scalar traversal's segment, and the node at `depth` whose cell is
/// `cell` ([`shape_hit`]): its centre and half edge in voxel space and the
/// segment clipped to it.
#[inline(always)]
fn cell_segment(
    cube: &RootCube,
    origin: Vec3,
    dir: Vec3,
    depth: u32,
    (pos, s, octant): ([f32; 3], f32, usize),
) -> Option<(Segment, [f32; 3], f32, f32, f32)> {
    let seg = Segment::new(cube, origin, dir)?;
    let half = half_of(depth);
    // The mirrored frame's centre, unmirrored, to voxel space (2u − 3).
    let centre: [f32; 3] = std::array::from_fn(|k| {
        let m = pos[k] + 0.5 * s;
        let u = if octant & (4 >> k) != 0 { 3.0 - m } else { m };
        2.0 * u - 3.0
    });
    // ESVO found the cell where rounding may put the segment just outside
    // it: `cell_span` gives t_out no less than t_in.
    let (tin, tout) = cell_span(seg.a, seg.d, seg.inv, centre, half);
    Some((seg, centre, half, tin, tout))
}

impl Traversal for Esvo {
    const NAME: &'static str = "esvo";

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
    use crate::traverse::reference::Reference;
    use crate::traverse::scalar::Scalar;
    use crate::traverse::testing::*;
    use crate::traverse::{trace_one, trace_one_lod, Cube};

    /// Why ESVO and the thesis's traversal may return different nodes for a ray:
    /// both answers are right and the geometry does not decide between them.
    #[derive(Clone, Copy, Debug, PartialEq, Eq)]
    enum Tie {
        /// The ray enters both cells at the same distance: through a shared
        /// face, edge or corner, or from an origin on a splitting plane. Scalar
        /// puts a point on a plane in the cell above it; ESVO puts it in the
        /// cell its mirrored ray runs into, and steps edges and corners in one
        /// go, so it enters the diagonal cell where Scalar first visits a side
        /// cell the ray only touches.
        SameEntry,
        /// The earlier of the two cells is only touched (the ray's path through
        /// it has zero length, e.g. it grazes an edge or a corner): Scalar
        /// returns such a cell, ESVO's simultaneous step skips it (or the other
        /// way round), and the reference accepts both.
        Graze,
        /// The ray lies in a lattice plane (a ±0 direction component, origin on
        /// the plane). Scalar sees the cells above the plane whatever the zero's
        /// sign; ESVO's ±2⁻²³ tilts the ray to the zero's side, so with −0 it
        /// sees the cells below. ESVO agrees with Scalar on the ray moved a
        /// thousandth of a leaf to that side.
        InPlane,
        /// Below ESVO's precision: the ray runs parallel to a lattice plane
        /// (a direction component under 2⁻²³, which ESVO raises to ±2⁻²³)
        /// within two ulps of ESVO's f32 [1, 2]³ frame of it (about 10⁻⁶ of a
        /// leaf at 3 levels), without lying in it. ESVO rounds the origin into
        /// that frame and its tilt then crosses the plane at a parameter that
        /// rounding moves by about one root size, so which side of the plane the
        /// ray ends on is decided by ESVO's quantisation, not by the geometry
        /// (the reference sides with Scalar). Found by the 10⁸-ray run: 3 rays in
        /// about 3·10⁷.
        BelowEsvoPrecision,
        /// With level of detail: the pixel's footprint where the ray enters
        /// a node is within rounding of the node's edge. ESVO computes the
        /// entry distance in its own frame, so it may stop a level above or
        /// below Scalar; Scalar with the cone 10⁻⁴ (plus the distance
        /// tolerance) wider or narrower stops where ESVO does.
        LodBoundary,
    }

    #[derive(Debug, Default)]
    struct Comparison {
        rays: usize,
        same: usize,
        ties: std::collections::BTreeMap<String, usize>,
        bad: Vec<String>,
        /// Largest distance difference on agreeing rays, relative to max(t, root size).
        max_rel: f64,
    }

    fn leaf_aligned(root: &RootCube, levels: u32, o: Vec3, k: usize) -> bool {
        let leaf = root.size as f64 / (1u64 << levels) as f64;
        let c = (o[k] as f64 - root.min[k] as f64) / leaf;
        c.fract() == 0.0
    }

    /// The ties of [`Tie`]; with level of detail (`lod` > 0, the rays'
    /// cone) the reference, which knows only the stop depth, is not asked:
    /// [`lod_tie`] judges the two hits from the cells themselves.
    #[allow(clippy::too_many_arguments)]
    fn classify(
        t: &Octree,
        stop: u32,
        lod: (f32, &[(u32, [u32; 3])]),
        reference: &Reference,
        o: Vec3,
        d: Vec3,
        e: Hit,
        s: Hit,
    ) -> Option<Tie> {
        let root = t.root;
        let tol = tolerance(&root, o, d);
        let (lod, cells) = lod;
        if lod > 0.0 {
            if let Some(tie) = lod_tie(t, stop, lod, cells, o, d, e, s, tol) {
                return Some(tie);
            }
        } else {
            let v = reference.verdict(o.as_dvec3(), d.as_dvec3(), tol);
            if v.accepts(e.node, e.t, tol) && v.accepts(s.node, s.t, tol) {
                if (e.t as f64 - s.t as f64).abs() <= tol {
                    return Some(Tie::SameEntry);
                }
                if (e.t.min(s.t) as f64) < v.first_solid - tol {
                    return Some(Tie::Graze);
                }
            }
        }
        let mut nudged = o;
        let mut in_plane = false;
        let leaf = root.size / (1u64 << t.levels) as f32;
        for k in 0..3 {
            if d[k] == 0.0 && leaf_aligned(&root, t.levels, o, k) {
                in_plane = true;
                nudged[k] += (1e-3 * leaf).copysign(d[k]);
            }
        }
        if in_plane && trace_one_lod::<Scalar, Cube, _>(t, nudged, d, stop, lod).node == e.node {
            return Some(Tie::InPlane);
        }
        let cells = (1u64 << t.levels) as f64;
        for k in 0..3 {
            // The origin in ESVO's frame, as trace_ray computes it; its ulp there
            // is 2⁻²³.
            let u = (o[k] - root.min[k]) * (1.0 / root.size) + 1.0;
            let c = (u as f64 - 1.0) * cells;
            let off = (c - c.round()).abs() / cells;
            if d[k].abs() < EPS && off <= 2.0 * EPS as f64 && !leaf_aligned(&root, t.levels, o, k) {
                return Some(Tie::BelowEsvoPrecision);
            }
        }
        None
    }

    /// With level of detail, the ties between two hits: [`Tie::LodBoundary`];
    /// [`Tie::SameEntry`] where both enter their nodes at one distance;
    /// [`Tie::Graze`] where the ray's path through a cell hit has no length
    /// (within `tol`): with level of detail a grazed inner node that holds
    /// anything is a hit, so a graze decides hit or miss more often.
    #[allow(clippy::too_many_arguments)]
    fn lod_tie(
        t: &Octree,
        stop: u32,
        lod: f32,
        cells: &[(u32, [u32; 3])],
        o: Vec3,
        d: Vec3,
        e: Hit,
        s: Hit,
        tol: f64,
    ) -> Option<Tie> {
        let near = e.t.min(s.t) as f64;
        let eps = (1e-4 + tol / near.max(t.root.size as f64)) as f32;
        let scalar = |f: f32| trace_one_lod::<Scalar, Cube, _>(t, o, d, stop, lod * f).node;
        if scalar(1.0 + eps) == e.node || scalar(1.0 - eps) == e.node {
            return Some(Tie::LodBoundary);
        }
        if e.is_hit() && s.is_hit() && (e.t as f64 - s.t as f64).abs() <= tol {
            return Some(Tie::SameEntry);
        }
        let path = |h: Hit| {
            let (depth, c) = cells[h.node as usize];
            let edge = t.root.size as f64 / (1u64 << depth) as f64;
            // The ray from its origin on.
            let (mut t0, mut t1) = (0.0f64, f64::INFINITY);
            for k in 0..3 {
                let lo = t.root.min[k] as f64 + c[k] as f64 * edge;
                let (ok, dk) = (o[k] as f64, d[k] as f64);
                if dk == 0.0 {
                    if ok < lo || ok > lo + edge {
                        return 0.0;
                    }
                } else {
                    let (ta, tb) = ((lo - ok) / dk, (lo + edge - ok) / dk);
                    t0 = t0.max(ta.min(tb));
                    t1 = t1.min(ta.max(tb));
                }
            }
            (t1 - t0).max(0.0)
        };
        // A cell the ray only touches (a miss on the other side: ESVO's
        // simultaneous step skips a cell Scalar touches, or the other way).
        if [e, s].iter().any(|&h| h.is_hit() && path(h) <= tol) {
            return Some(Tie::Graze);
        }
        None
    }

    fn compare(t: &Octree, stop: u32, rays: &[(Vec3, Vec3)], out: &mut Comparison) {
        compare_lod(t, stop, 0.0, rays, out)
    }

    /// [`compare`] with level of detail: the cone `lod` on every ray.
    fn compare_lod(t: &Octree, stop: u32, lod: f32, rays: &[(Vec3, Vec3)], out: &mut Comparison) {
        let reference = Reference::new(t, stop);
        let cells = if lod > 0.0 { t.cells() } else { Vec::new() };
        for &(o, d) in rays {
            out.rays += 1;
            let e = trace_one_lod::<Esvo, Cube, _>(t, o, d, stop, lod);
            let s = trace_one_lod::<Scalar, Cube, _>(t, o, d, stop, lod);
            if e.node == s.node {
                out.same += 1;
                if s.is_hit() {
                    let scale = (s.t as f64).max(t.root.size as f64);
                    let diff = (e.t as f64 - s.t as f64).abs();
                    // Crossings of nearly parallel planes are ill-conditioned in
                    // f32 (testing::tolerance); elsewhere 1e-5 relative.
                    if diff > 1e-5 * scale && diff > tolerance(&t.root, o, d) {
                        out.bad.push(format!("{o} {d}: same node, t {} vs {}", e.t, s.t));
                    }
                    out.max_rel = out.max_rel.max(diff / scale);
                }
                continue;
            }
            match classify(t, stop, (lod, &cells), &reference, o, d, e, s) {
                Some(tie) => *out.ties.entry(format!("{tie:?}")).or_default() += 1,
                None => out.bad.push(format!("{o} {d}: esvo {e:?}, scalar {s:?}")),
            }
        }
    }

    fn assert_clean(c: &Comparison, what: &str) {
        assert!(
            c.bad.is_empty(),
            "{what}: {} of {} rays disagree beyond ties, e.g. {:?}",
            c.bad.len(),
            c.rays,
            &c.bad[..c.bad.len().min(4)]
        );
        eprintln!(
            "{what}: {} rays, {} same node, ties {:?}, max relative distance difference {:.2e}",
            c.rays, c.same, c.ties, c.max_rel
        );
    }

    #[test]
    fn random_rays_agree_with_the_reference() {
        let mut rng = Rng(11);
        for i in 0..40 {
            let levels = 3 + (i % 6) as u32;
            let root = RootCube {
                min: Vec3::new(rng.f32() * 4.0 - 2.0, rng.f32(), -rng.f32()),
                size: 0.5 + 3.0 * rng.f32(),
            };
            let t = random_tree(&mut rng, root, levels, 6 + i % 10, 1 + (i % 3) as u32);
            let rays = random_rays(&mut rng, &root, 10_000);
            assert_matches_reference::<Esvo, _>(&t, levels, &rays, &format!("tree {i}"));
        }
    }

    #[test]
    fn random_rays_hit_the_same_nodes_as_scalar() {
        let mut rng = Rng(12);
        let mut c = Comparison::default();
        for i in 0..40 {
            let levels = 2 + (i % 8) as u32;
            let root = RootCube {
                min: Vec3::new(rng.f32() * 4.0 - 2.0, rng.f32(), -rng.f32()),
                size: 1.0 + 3.0 * rng.f32(),
            };
            let t = random_tree(&mut rng, root, levels, 6 + i % 10, 1 + (i % 3) as u32);
            let rays = random_rays(&mut rng, &root, 10_000);
            compare(&t, levels, &rays, &mut c);
        }
        assert_clean(&c, "random rays");
        assert!(c.same as f64 >= 0.9999 * c.rays as f64, "{c:?}");
    }

    /// The case the 10⁸-ray run found (its tree 5350): a ray with a −0 x
    /// component 6.5·10⁻⁷ of a leaf off the lattice plane x = 7 leaves. The exact
    /// ray misses; ESVO, rounding the origin into its frame and tilting the ray,
    /// hits a solid cell across the plane.
    #[test]
    fn a_ray_just_off_a_lattice_plane_is_below_esvos_precision() {
        let mut rng = Rng(0x5EED_0000 + 5350);
        let root = random_root(&mut rng);
        let t = &mangled_tree(&mut rng, root, 3).tree;
        let (o, d) = (Vec3::new(2.0988445, 0.27528012, 0.7047786), Vec3::new(-0.0, 0.7748006, -0.63220567));
        let (e, s) = (trace_one::<Esvo, _>(t, o, d, 3), trace_one::<Scalar, _>(t, o, d, 3));
        assert!(e.is_hit() && !s.is_hit(), "esvo {e:?}, scalar {s:?}");
        let tol = tolerance(&root, o, d);
        let v = Reference::new(t, 3).verdict(o.as_dvec3(), d.as_dvec3(), tol);
        assert!(v.accepts(s.node, s.t, tol) && !v.accepts(e.node, e.t, tol));
        assert_eq!(
            classify(t, 3, (0.0, &[]), &Reference::new(t, 3), o, d, e, s),
            Some(Tie::BelowEsvoPrecision)
        );
    }

    #[test]
    fn hard_rays_hit_the_same_nodes_as_scalar_but_for_ties() {
        let mut rng = Rng(13);
        let mut c = Comparison::default();
        for (i, &levels) in [2u32, 3, 4, 5, 6, 8].iter().enumerate() {
            let root = RootCube { min: Vec3::new(-1.0, 0.0, 2.0), size: 2.0 };
            let t = random_tree(&mut rng, root, levels, 12, 1 + i as u32 % 2);
            let rays = hard_rays(&mut rng, &root, levels, 20_000);
            compare(&t, levels, &rays, &mut c);
            // Stopping early.
            compare(&t, levels / 2, &rays[..5000], &mut c);
        }
        assert_clean(&c, "hard rays");
    }

    /// Level of detail at random cones: random rays stop at Scalar's node
    /// but for the enumerated ties (footprints within rounding of an edge,
    /// most of them), hard rays but for ties.
    #[test]
    fn rays_with_lod_hit_the_same_nodes_as_scalar_but_for_ties() {
        let mut rng = Rng(17);
        let (mut random, mut hard) = (Comparison::default(), Comparison::default());
        for (i, &levels) in [3u32, 5, 6, 8].iter().enumerate() {
            let root = random_root(&mut rng);
            let t = random_tree(&mut rng, root, levels, 12, 1 + i as u32 % 2);
            for _ in 0..4 {
                let lod = random_lod(&mut rng, levels);
                let stop = if rng.below(3) == 0 { 1 + rng.below(levels as u64) as u32 } else { levels };
                compare_lod(&t, stop, lod, &random_rays(&mut rng, &root, 2500), &mut random);
                compare_lod(&t, stop, lod, &hard_rays(&mut rng, &root, levels, 2500), &mut hard);
            }
        }
        assert_clean(&random, "random rays with lod");
        assert_clean(&hard, "hard rays with lod");
        assert!(random.same as f64 >= 0.999 * random.rays as f64, "{random:?}");
    }

    #[test]
    fn non_resident_children_stop_at_the_parent_as_in_scalar() {
        let mut rng = Rng(14);
        let root = RootCube { min: Vec3::ZERO, size: 2.0 };
        let tree = random_tree(&mut rng, root, 6, 30, 2);
        let cells = tree.cells();
        let mut t = Partial::new(tree);
        // Unload the children of the depth-3 nodes with an even index.
        for (i, &(depth, _)) in cells.iter().enumerate() {
            if depth == 3 && i % 2 == 0 {
                t.unload_children(i);
            }
        }
        let rays = random_rays(&mut rng, &root, 20_000);
        let mut stand_ins = 0;
        for &(o, d) in &rays {
            let (e, s) = (trace_one::<Esvo, _>(&t, o, d, 6), trace_one::<Scalar, _>(&t, o, d, 6));
            assert_eq!(e.node, s.node, "{o} {d}");
            assert!(!s.is_hit() || (e.t - s.t).abs() <= 1e-5 * s.t.max(1.0), "{o} {d}: {e:?} {s:?}");
            stand_ins += (s.is_hit() && cells[s.node as usize].0 == 3) as usize;
        }
        assert!(stand_ins > 100, "the test exercises non-resident children: {stand_ins}");
    }

    /// Root [0, 4]³, two levels: cells A = (1, 1, 1) and B = (2, 1, 1), edge 1.
    fn pair() -> (Octree, u32, u32) {
        let root = RootCube { min: Vec3::ZERO, size: 4.0 };
        let t = tree_from_coords(root, 2, &[[1, 1, 1], [2, 1, 1]]);
        let cell = |c| t.cells().iter().position(|&x| x == (2, c)).unwrap() as u32;
        let (a, b) = (cell([1, 1, 1]), cell([2, 1, 1]));
        (t, a, b)
    }

    #[test]
    fn a_ray_in_a_splitting_plane_goes_to_the_side_of_its_zeros_sign() {
        let (t, a, b) = pair();
        let o = Vec3::new(2.0, -1.0, 1.5);
        let hit = |d: Vec3| trace_one::<Esvo, _>(&t, o, d, 2);
        // x = 2 is A's high face and B's low face.
        assert_eq!(hit(Vec3::Y), Hit { node: b, t: 2.0 });
        assert_eq!(hit(Vec3::new(-0.0, 1.0, 0.0)), Hit { node: a, t: 2.0 });
        // Scalar sees B either way.
        assert_eq!(trace_one::<Scalar, _>(&t, o, Vec3::new(-0.0, 1.0, 0.0), 2).node, b);
    }

    #[test]
    fn axis_rays_origins_inside_and_misses() {
        let (t, a, b) = pair();
        assert_eq!(
            trace_one::<Esvo, _>(&t, Vec3::new(5.0, 1.5, 1.5), Vec3::NEG_X, 2),
            Hit { node: b, t: 2.0 }
        );
        assert_eq!(
            trace_one::<Esvo, _>(&t, Vec3::new(-1.0, 1.25, 1.75), Vec3::X, 2),
            Hit { node: a, t: 2.0 }
        );
        let mut rng = Rng(15);
        for _ in 0..1000 {
            let h = trace_one::<Esvo, _>(&t, Vec3::new(1.3, 1.7, 1.1), rng.dir(), 2);
            assert_eq!(h, Hit { node: a, t: 0.0 });
        }
        assert_eq!(trace_one::<Esvo, _>(&t, Vec3::new(-1.0, 1.5, 1.5), Vec3::NEG_X, 2), Hit::MISS);
        assert_eq!(trace_one::<Esvo, _>(&t, Vec3::new(-1.0, 1.5, 1.5), Vec3::ZERO, 2), Hit::MISS);
        // Stop depth 0 and 1 return the root and A's parent.
        assert_eq!(trace_one::<Esvo, _>(&t, Vec3::new(-1.0, 1.5, 1.5), Vec3::X, 0), Hit { node: 0, t: 1.0 });
        let h = trace_one::<Esvo, _>(&t, Vec3::new(-1.0, 1.5, 1.5), Vec3::X, 1);
        assert_eq!((t.cells()[h.node as usize].0, h.t), (1, 1.0));
        let empty = tree_from_coords(t.root, 3, &[]);
        assert_eq!(trace_one::<Esvo, _>(&empty, Vec3::splat(-1.0), Vec3::ONE.normalize(), 3), Hit::MISS);
    }

    #[test]
    fn deep_trees_agree_with_the_reference() {
        let mut rng = Rng(16);
        for &levels in &[12u32, 16, 21] {
            let root = RootCube { min: Vec3::new(-3.0, -3.0, -3.0), size: 6.0 };
            let block = 1u32 << levels.saturating_sub(17);
            let t = random_tree(&mut rng, root, levels, 3, block.max(8));
            let rays = random_rays(&mut rng, &root, 20_000);
            assert_matches_reference::<Esvo, _>(&t, levels, &rays, &format!("{levels} levels"));
        }
    }

    /// The whole bunny image at 9 levels, with and without level of detail:
    /// every pixel the same node as Scalar, or an enumerated tie.
    #[test]
    fn bunny_frames_match_scalar_but_for_ties() {
        use crate::render::{Camera, Targets};
        let mesh = crate::mesh::Mesh::bundled();
        let opts = crate::voxelize::Options {
            levels: 9,
            method: crate::voxelize::Method::Conservative,
            progress: None,
        };
        let t = Octree::from_mesh(&mesh, &opts).unwrap();
        let camera = Camera::framing(&t.root, 640, 480);
        let cells = t.cells();
        // Pixels here are about a leaf: a factor of 4 stops rays two levels up.
        for lod in [0.0, 4.0] {
            let targets = Targets { lod, ..Targets::default() };
            bunny_frame_matches_scalar_but_for_ties(&t, &camera, targets, &cells);
        }
    }

    fn bunny_frame_matches_scalar_but_for_ties(
        t: &Octree,
        camera: &crate::render::Camera,
        targets: crate::render::Targets,
        cells: &[(u32, [u32; 3])],
    ) {
        use crate::render::{trace_frame, Frame};
        use crate::traverse::Algo;
        let (mut fe, mut fs) = (Frame::default(), Frame::default());
        trace_frame(Algo::Esvo, t, camera, t.levels, targets, &mut fe);
        trace_frame(Algo::Scalar, t, camera, t.levels, targets, &mut fs);
        let lod = (targets.lod_cone(camera), cells);
        let reference = Reference::new(t, t.levels);
        let (mut same, mut ties, mut bad) = (0usize, Vec::new(), Vec::new());
        for p in 0..fe.index.len() {
            let e = Hit { node: fe.index[p], t: fe.depth[p] };
            let s = Hit { node: fs.index[p], t: fs.depth[p] };
            if e.node == s.node {
                same += 1;
                continue;
            }
            let d = camera.ray_dir(p as u32 % camera.width, p as u32 / camera.width);
            match classify(t, t.levels, lod, &reference, camera.eye, d, e, s) {
                Some(tie) => ties.push(tie),
                None => bad.push((p, e, s)),
            }
        }
        let frac = same as f64 / fe.index.len() as f64;
        eprintln!(
            "bunny 640x480 at 9 levels, lod {}: {same} of {} pixels the same node ({:.4} %), ties {ties:?}",
            targets.lod,
            fe.index.len(),
            100.0 * frac
        );
        assert!(bad.is_empty(), "pixels disagreeing beyond ties: {bad:?}");
        assert!(frac >= 0.999, "{frac}");
        assert!(fs.hit_pixels() > 640 * 480 / 4);
    }

    /// Issue 15's 10⁸ rays: `packet` and `packet-fast` bit for bit against
    /// `scalar` (node, distance, per-lane visits; a quarter of the packets
    /// again with level of detail at a random cone), on partly resident trees, and
    /// `esvo` node for node but for its enumerated ties, over `SVOCAST_RAYS` rays
    /// (default 10⁷; `.ci/run` runs the default) of hard packets (rays missing the
    /// root, ±0 axis-parallel rays, rays in splitting planes, lattice diagonals,
    /// origins inside voxels, on the surface and at the centre), the same made
    /// coherent, and random packets, on random trees of 3 to 12 levels at random
    /// stop depths. Ignored by default for its length:
    /// `SVOCAST_RAYS=100000000 cargo test --release --lib rays_at_scale -- --ignored`.
    #[test]
    #[ignore]
    fn rays_at_scale_agree_with_scalar() {
        use crate::traverse::packet::Packet;
        use crate::traverse::packet_fast::PacketFast;
        use rayon::prelude::*;
        let rays: u64 = std::env::var("SVOCAST_RAYS").ok().and_then(|v| v.parse().ok()).unwrap_or(10_000_000);
        const PACKETS_PER_TREE: u64 = 2048;
        let trees = rays.div_ceil(8 * PACKETS_PER_TREE);
        let totals = (0..trees)
            .into_par_iter()
            .map(|i| {
                let mut rng = Rng(0x5EED_0000 + i);
                let root = random_root(&mut rng);
                let levels = 3 + (i % 10) as u32;
                let partial = mangled_tree(&mut rng, root, levels);
                let mut lanes = Vec::with_capacity(8 * PACKETS_PER_TREE as usize);
                for j in 0..PACKETS_PER_TREE {
                    let stop = 1 + rng.below(levels as u64) as u32;
                    let rays = match j % 3 {
                        0 => hard_packet(&mut rng, &root, levels),
                        1 => coherent(hard_packet(&mut rng, &root, levels)),
                        _ => {
                            let origin = root.center() + rng.dir() * root.size * (0.2 + 2.0 * rng.f32());
                            RayPacket::new(origin, [0; 8].map(|_| rng.dir()), 0xFF)
                        }
                    };
                    assert_same::<Packet>(&partial, &rays, stop);
                    assert_same::<PacketFast>(&partial, &rays, stop);
                    if j % 4 == 3 {
                        // Level of detail at a random cone on a quarter.
                        let rays = RayPacket { lod: random_lod(&mut rng, levels), ..rays };
                        assert_same::<Packet>(&partial, &rays, stop);
                        assert_same::<PacketFast>(&partial, &rays, stop);
                    }
                    if stop == levels {
                        lanes.extend(
                            (0..8)
                                .filter(|&k| rays.valid & (1 << k) != 0)
                                .map(|k| (rays.origin, rays.dirs[k])),
                        );
                    }
                }
                let mut c = Comparison::default();
                compare(&partial.tree, levels, &lanes, &mut c);
                assert!(
                    c.bad.is_empty(),
                    "tree {i}: {} esvo rays disagree beyond ties, e.g. {:?}",
                    c.bad.len(),
                    &c.bad[..c.bad.len().min(4)]
                );
                (8 * PACKETS_PER_TREE, c.rays as u64, c.same as u64, c.ties.values().sum::<usize>() as u64)
            })
            .reduce(|| (0, 0, 0, 0), |a, b| (a.0 + b.0, a.1 + b.1, a.2 + b.2, a.3 + b.3));
        eprintln!(
            "rays_at_scale: {} rays through packet and packet-fast bit for bit against scalar on {trees} trees; \
             esvo on {} of them at full depth: {} the same node, {} enumerated ties, none beyond",
            totals.0, totals.1, totals.2, totals.3
        );
        assert!(totals.0 >= rays);
    }
}
