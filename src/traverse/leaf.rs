//! Leaf shapes (issue 11): what a ray hits inside a leaf's cube.
//!
//! Every traversal finds, front to back, the leaves whose cubes a ray crosses;
//! a [`LeafShape`] then decides whether and where the ray hits the leaf within
//! its part of the cube, the segment parameters [t_in, t_out]. A ray that
//! crosses a leaf's cube but misses its shape there goes on to the next leaf.
//! The shape is a compile-time parameter of every traversal, like
//! [`super::Counters`]: [`Cube`]'s test is "hit at t_in", and the traversals
//! skip the call altogether for it ([`LeafShape::IS_CUBE`]), so cube leaves
//! cost what they cost before there were shapes.
//!
//! * [`Cube`]: the leaf's cube, hit where the ray enters it.
//! * [`Plane`]: the surface's own plane in the leaf, a slab along the leaf's
//!   stored normal (the idea of ESVO's contours, Laine & Karras 2010). The
//!   voxelizer stores, in the leaf's otherwise unused `first_child` bytes, the
//!   interval [lo, hi] of n·(p − c) over the leaf's triangles clipped to the
//!   closed cube (n the normal as stored, as the point of the octahedron
//!   |x| + |y| + |z| = 1 its code names, [`crate::geom::oct_decode_l1`], so
//!   the test needs no square root; c the cube's centre), rounded outwards
//!   ([`Slab`]). The slab so holds every point of the surface inside
//!   the cube, whatever its curvature and whether the leaf holds one side of a
//!   sheet or both: a closed surface stays closed (a ray leaving it crosses it
//!   at a point of some leaf's slab), and where the surface is flat the slab
//!   is the plane to 1/32768 of the leaf. A leaf without a slab (no triangle
//!   area inside it, a slab as thick as the cube, a file written before
//!   shapes, or a node at the stop depth) is a cube.
//!
//!   A parent of leaves whose leaves' slabs all lie within a slab at most
//!   [`crate::geom::PARENT_SLAB_MAX`] leaf edges thick along its own normal
//!   holds that slab too ([`crate::geom::ParentSlab`], from the voxelizer):
//!   where a ray would walk its leaves, the parent slab is tested instead
//!   ([`LeafShape::parent`], [`parent_hit`]). A ray that misses it misses
//!   every leaf's slab in the node and passes the node over; one that meets
//!   it in the cell of a leaf hits there, as that leaf; one that meets it in
//!   the cell of a missing child walks the leaves. The hit is no later than
//!   the leaves' slabs would give and no earlier than their cubes, so a
//!   closed surface stays closed. In a conservative shell a ray crosses about
//!   two leaves before it meets the slab holding the surface, each a visit
//!   and a descriptor read; a flat patch of eight leaves is met in one test.
//! * [`Sphere`]: the thesis's future-work idea (section 6.1.2) for a less
//!   blocky look: the ball of radius [`SPHERE_RADIUS`] × half the edge around
//!   the leaf's centre, within the cube. √2 (half the face diagonal) is the
//!   smallest radius whose balls cover the mid-plane of a layer of
//!   face-adjacent leaves entirely, so no ray crosses such a wall between
//!   them; 1 (half the edge) leaves a gap at every corner, √3 is the cube.
//!
//! The one function per shape, [`LeafShape::hit`], takes the ray's segment in
//! voxel space ([−1, 1]³ root) as the scalar traversal holds it, the leaf's
//! centre (exact dyadic planes) and half edge, and returns a segment parameter
//! in [t_in, t_out]. The packet traversals call it lane by lane with the same
//! bits, so they stay bit-identical to the scalar one; `esvo` computes the same
//! segment and the leaf's cell from its own frame.

use super::simd::Floats;
use crate::geom::{oct_decode_l1, ParentSlab, PARENT_SLAB_STEPS};
use crate::octree::{Descriptor, NodeStore};
use wide::f32x16;

/// The shapes `--leaf` can name.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Default)]
pub enum Leaf {
    #[default]
    Cube,
    Sphere,
    Plane,
}

impl Leaf {
    pub const ALL: &'static [Leaf] = &[Leaf::Cube, Leaf::Sphere, Leaf::Plane];
    pub fn name(self) -> &'static str {
        match self {
            Leaf::Cube => Cube::NAME,
            Leaf::Sphere => Sphere::NAME,
            Leaf::Plane => Plane::NAME,
        }
    }
    pub fn from_name(name: &str) -> Option<Leaf> {
        Self::ALL.iter().copied().find(|l| l.name() == name)
    }
    /// Calls `v` with the shape type this value names, so that frame loops
    /// are monomorphised once per shape (as [`super::Algo::dispatch`] does per
    /// traversal).
    pub fn dispatch<V: LeafVisitor>(self, v: V) -> V::Output {
        match self {
            Leaf::Cube => v.visit::<Cube>(),
            Leaf::Sphere => v.visit::<Sphere>(),
            Leaf::Plane => v.visit::<Plane>(),
        }
    }
}

/// A computation generic over the leaf shape, run by [`Leaf::dispatch`].
pub trait LeafVisitor {
    type Output;
    fn visit<L: LeafShape>(self) -> Self::Output;
}

/// A leaf shape (see the module doc).
pub trait LeafShape: Send + Sync + 'static {
    /// The `--leaf` name.
    const NAME: &'static str;
    /// The cube: traversals record t_in without calling [`LeafShape::hit`].
    const IS_CUBE: bool = false;
    /// Whether [`LeafShape::parent`] can give inner nodes a shape.
    const PARENTS: bool = false;
    /// What the test needs of one leaf, decoded once per leaf visit (a packet
    /// tests its rays against it lane by lane).
    type Prepared: Copy;
    /// The leaf `leaf` whose cube has centre `centre` and half edge `half`
    /// (voxel space), ready for [`LeafShape::test`].
    fn prepare(leaf: &Descriptor, centre: [f32; 3], half: f32) -> Self::Prepared;
    /// Where the segment a + t·d, t ∈ [`tin`, `tout`], first meets the
    /// prepared leaf's shape, as a parameter in [`tin`, `tout`]; `None` if it
    /// misses.
    fn test(leaf: &Self::Prepared, a: [f32; 3], d: [f32; 3], tin: f32, tout: f32) -> Option<f32>;
    /// The shape of the inner node `tn` (index `node`, centre `centre`, half
    /// edge `half`) where the traversal would descend into its children, if
    /// it has one of this kind: [`Plane`]'s parent slabs. Other shapes have
    /// none, and their traversals compile the call away.
    #[inline(always)]
    fn parent<S: NodeStore + ?Sized>(
        _store: &S,
        _node: u32,
        _tn: &Descriptor,
        _centre: [f32; 3],
        _half: f32,
    ) -> Option<Self::Prepared> {
        None
    }
    /// [`LeafShape::test`] on sixteen lanes at once, where the shape has a
    /// vector form ([`Plane`]'s): the lanes whose segment a + t·d, t ∈
    /// [`tin`, `tout`], meets the shape, as bits, and where (other lanes:
    /// any value), each lane with the scalar test's operations on its bits.
    /// `None` where the shape has none: the packet then tests lane by lane.
    #[inline(always)]
    fn test16(
        _leaf: &Self::Prepared,
        _a: &[f32x16; 3],
        _d: &[f32x16; 3],
        _tin: f32x16,
        _tout: f32x16,
    ) -> Option<(u32, f32x16)> {
        None
    }
    /// [`LeafShape::prepare`] and [`LeafShape::test`] at once.
    #[inline(always)]
    fn hit(
        leaf: &Descriptor,
        centre: [f32; 3],
        half: f32,
        a: [f32; 3],
        d: [f32; 3],
        tin: f32,
        tout: f32,
    ) -> Option<f32> {
        Self::test(&Self::prepare(leaf, centre, half), a, d, tin, tout)
    }
}

/// The cube: hit where the ray enters it.
pub struct Cube;
impl LeafShape for Cube {
    const NAME: &'static str = "cube";
    const IS_CUBE: bool = true;
    type Prepared = ();
    #[inline(always)]
    fn prepare(_: &Descriptor, _: [f32; 3], _: f32) {}
    #[inline(always)]
    fn test(_: &(), _: [f32; 3], _: [f32; 3], tin: f32, _: f32) -> Option<f32> {
        Some(tin)
    }
}

/// Half the edge of a node at `depth` in voxel space, 2^−depth (exact).
#[inline(always)]
pub(crate) fn half_of(depth: u32) -> f32 {
    f32::from_bits((127 - depth) << 23)
}

pub use crate::geom::{Slab, FLAG_SLAB, SLAB_BYTES, SLAB_STEPS};

/// The slab a leaf descriptor holds, if any (an inner node's flag says it
/// has a parent slab instead, [`LeafShape::parent`]).
#[inline(always)]
pub fn slab_of(leaf: &Descriptor) -> Option<Slab> {
    if leaf.is_leaf() {
        Slab::from_bits(leaf.first_child, leaf.flags)
    } else {
        None
    }
}

/// How far (voxel space) the slab test widens a slab for the rounding of
/// the points it evaluates: a few ulps of coordinates in [−1, 1].
const SLAB_SLACK: f32 = 1.0 / (1u32 << 21) as f32;

/// The plane (slab) leaf.
pub struct Plane;

/// A plane leaf's slab, decoded: normal, centre, bounds (voxel space,
/// widened by a few ulps for rounding); `None` for a cube.
#[derive(Clone, Copy, Debug)]
pub struct PreparedSlab(Option<([f32; 3], [f32; 3], f32, f32)>);

impl LeafShape for Plane {
    const NAME: &'static str = "plane";
    const PARENTS: bool = true;
    type Prepared = PreparedSlab;
    #[inline(always)]
    fn prepare(leaf: &Descriptor, c: [f32; 3], half: f32) -> PreparedSlab {
        PreparedSlab(slab_of(leaf).map(|slab| {
            let n = oct_decode_l1(leaf.normal).to_array();
            let unit = half * (1.0 / SLAB_STEPS);
            (n, c, slab.lo as f32 * unit - SLAB_SLACK, slab.hi as f32 * unit + SLAB_SLACK)
        }))
    }
    #[inline(always)]
    fn parent<S: NodeStore + ?Sized>(
        store: &S,
        node: u32,
        tn: &Descriptor,
        c: [f32; 3],
        half: f32,
    ) -> Option<PreparedSlab> {
        // The flag first: the spare byte is in the attributes, another read.
        if tn.flags & FLAG_SLAB == 0 {
            return None;
        }
        let p = ParentSlab::from_bits(tn.flags, store.attributes(node).spare)?;
        let n = oct_decode_l1(tn.normal).to_array();
        let unit = half * (1.0 / PARENT_SLAB_STEPS);
        let (lo, hi) = (p.lo as f32, (p.lo as i16 + p.thick as i16) as f32);
        Some(PreparedSlab(Some((n, c, lo * unit - SLAB_SLACK, hi * unit + SLAB_SLACK))))
    }
    #[inline(always)]
    fn test16(
        leaf: &PreparedSlab,
        a: &[f32x16; 3],
        d: &[f32x16; 3],
        tin: f32x16,
        tout: f32x16,
    ) -> Option<(u32, f32x16)> {
        Some(slab_lanes(leaf, a, d, tin, tout))
    }
    #[inline]
    fn test(leaf: &PreparedSlab, a: [f32; 3], d: [f32; 3], tin: f32, tout: f32) -> Option<f32> {
        let Some((n, c, lo, hi)) = leaf.0 else {
            return Some(tin);
        };
        // n·(p − c) at both ends: linear in t, so whether the segment meets
        // the slab is decided from the two values, without dividing (a slab
        // thinner than a float step is still met by every segment crossing it).
        let along = |t: f32| {
            let p = [a[0] + t * d[0] - c[0], a[1] + t * d[1] - c[1], a[2] + t * d[2] - c[2]];
            n[0] * p[0] + n[1] * p[1] + n[2] * p[2]
        };
        let (s_in, s_out) = (along(tin), along(tout));
        if s_in >= lo && s_in <= hi {
            return Some(tin);
        }
        let bound = if s_in > hi { hi } else { lo };
        if (s_in > hi && s_out > hi) || (s_in < lo && s_out < lo) {
            return None;
        }
        // s_in and s_out lie on both sides of `bound` (or s_out on it), so the
        // quotient is in [0, 1] up to rounding. The bound on t is a compare,
        // not `f32::min`, whose NaN rule (nothing here is NaN: s_out differs
        // from s_in) cost a compare and a blend in every test.
        let f = ((bound - s_in) / (s_out - s_in)).clamp(0.0, 1.0);
        let t = tin + (tout - tin) * f;
        Some(if t > tout { tout } else { t })
    }
}

/// [`Plane::test`] on every lane at once, operation for operation (its
/// comments say why each is there): the lanes that meet the slab, as bits,
/// and their parameters. The scalar test branches on where the segment's
/// ends lie, which a packet's lanes decide differently; here every lane
/// takes every step and the masks choose.
#[inline(always)]
fn slab_lanes<V: Floats>(leaf: &PreparedSlab, a: &[V; 3], d: &[V; 3], tin: V, tout: V) -> (u32, V) {
    let Some((n, c, lo, hi)) = leaf.0 else {
        return (u32::MAX, tin);
    };
    let s = V::splat;
    let along = |t: V| {
        let p = [a[0] + t * d[0] - s(c[0]), a[1] + t * d[1] - s(c[1]), a[2] + t * d[2] - s(c[2])];
        s(n[0]) * p[0] + s(n[1]) * p[1] + s(n[2]) * p[2]
    };
    let (s_in, s_out) = (along(tin), along(tout));
    let (lo, hi) = (s(lo), s(hi));
    let inside = s_in.simd_ge(lo) & s_in.simd_le(hi);
    let above = s_in.simd_gt(hi);
    let miss =
        (above.bits() & s_out.simd_gt(hi).bits()) | (s_in.simd_lt(lo).bits() & s_out.simd_lt(lo).bits());
    let bound = above.select(hi, lo);
    // f32::clamp(0, 1) as its two compares.
    let f = (bound - s_in) / (s_out - s_in);
    let f = f.simd_lt(V::ZERO).select(V::ZERO, f);
    let f = f.simd_gt(V::ONE).select(V::ONE, f);
    let t = tin + (tout - tin) * f;
    let t = t.simd_gt(tout).select(tout, t);
    (inside.bits() | !miss, inside.select(tin, t))
}

/// What a ray does at an inner node that has a shape ([`LeafShape::parent`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ParentHit {
    /// It misses the shape: nothing in the node's cube is hit, so its
    /// children are passed over.
    Miss,
    /// It hits the shape at this segment parameter, in the cell of the
    /// child `node` (the node itself where its children are not resident),
    /// whose colour and normal shade it.
    Hit(u32, f32),
    /// It meets the shape in the cell of a child the node does not have: it
    /// walks the node's children instead, as without the shape, so that a
    /// parent slab never shows where no leaf is.
    Descend,
}

/// The ray's segment a + t·d at the inner node `tn` (centre planes
/// `centre`, children resident or not) whose shape is `shape`, over the
/// node's part of the segment `span`. Every traversal decides with this,
/// from the same segment bits. The span is the traversal's [t_in, t_out] of
/// the node, but where a ray starts inside the node (the beam pass's start
/// distances: its t_in is then its start) t_in comes from the node's faces
/// ([`cell_span`]), so that where a ray starts never changes where it meets
/// a parent slab; `esvo`, which keeps no such span, clips it from the faces.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
pub fn parent_hit<L: LeafShape>(
    shape: &L::Prepared,
    tn: &Descriptor,
    node: u32,
    resident: bool,
    centre: [f32; 3],
    a: [f32; 3],
    d: [f32; 3],
    (tin, tout): (f32, f32),
) -> ParentHit {
    let Some(t) = L::test(shape, a, d, tin, tout) else {
        return ParentHit::Miss;
    };
    // The child cell of the hit point: a set index bit is the lower half.
    let p = [a[0] + t * d[0], a[1] + t * d[1], a[2] + t * d[2]];
    let slot =
        ((p[0] < centre[0]) as usize) << 2 | ((p[1] < centre[1]) as usize) << 1 | (p[2] < centre[2]) as usize;
    parent_cell(tn, node, resident, slot, t)
}

/// [`parent_hit`] for a ray that meets the parent slab at `t` in the cell of
/// child `slot`: a hit there, or a walk of the children where the node has
/// no such child.
#[inline(always)]
pub(crate) fn parent_cell(tn: &Descriptor, node: u32, resident: bool, slot: usize, t: f32) -> ParentHit {
    if !tn.has_child(slot) {
        ParentHit::Descend
    } else if resident {
        ParentHit::Hit(tn.child(slot), t)
    } else {
        ParentHit::Hit(node, t)
    }
}

/// The segment a + t·d, t ∈ [0, 1], clipped to the cube of centre `centre`
/// and half edge `half`: the slab intersection over the axes the segment
/// moves along, t_out no less than t_in where rounding puts the segment
/// just outside. In compares rather than `f32::min`/`max`, so that
/// `cell_span_lanes`, its vector form, is the same lane by lane, zeros' signs
/// included.
#[inline(always)]
pub fn cell_span(a: [f32; 3], d: [f32; 3], inv: [f32; 3], centre: [f32; 3], half: f32) -> (f32, f32) {
    let (mut tin, mut tout) = (0.0f32, 1.0f32);
    for k in 0..3 {
        if d[k] != 0.0 {
            let ta = (centre[k] - half - a[k]) * inv[k];
            let tb = (centre[k] + half - a[k]) * inv[k];
            let (near, far) = if tb < ta { (tb, ta) } else { (ta, tb) };
            if near > tin {
                tin = near;
            }
            if far < tout {
                tout = far;
            }
        }
    }
    if tin > tout {
        tout = tin;
    }
    (tin, tout)
}

/// [`cell_span`] on every lane, at any width: compares and blends, which
/// give each lane the scalar's bits.
#[inline(always)]
pub(crate) fn cell_span_lanes<V: Floats>(
    a: &[V; 3],
    d: &[V; 3],
    inv: &[V; 3],
    centre: [f32; 3],
    half: f32,
) -> (V, V) {
    let (mut tin, mut tout) = (V::ZERO, V::ONE);
    let h = V::splat(half);
    for k in 0..3 {
        let c = V::splat(centre[k]);
        let ta = (c - h - a[k]) * inv[k];
        let tb = (c + h - a[k]) * inv[k];
        let swap = tb.simd_lt(ta);
        let (near, far) = (swap.select(tb, ta), swap.select(ta, tb));
        let moving = d[k].simd_ne(V::ZERO);
        tin = (moving & near.simd_gt(tin)).select(near, tin);
        tout = (moving & far.simd_lt(tout)).select(far, tout);
    }
    (tin, tin.simd_gt(tout).select(tin, tout))
}

/// The sphere's radius in half edges (see the module doc): √2.
pub const SPHERE_RADIUS: f32 = std::f32::consts::SQRT_2;

/// The sphere leaf.
pub struct Sphere;
impl LeafShape for Sphere {
    const NAME: &'static str = "sphere";
    /// Centre and squared radius.
    type Prepared = ([f32; 3], f32);
    #[inline(always)]
    fn prepare(_: &Descriptor, c: [f32; 3], half: f32) -> ([f32; 3], f32) {
        let r = half * SPHERE_RADIUS;
        (c, r * r)
    }
    #[inline]
    fn test(&(c, r2): &([f32; 3], f32), a: [f32; 3], d: [f32; 3], tin: f32, tout: f32) -> Option<f32> {
        // From the entry point, so that the quadratic's constant term is small.
        let q = [a[0] + tin * d[0] - c[0], a[1] + tin * d[1] - c[1], a[2] + tin * d[2] - c[2]];
        let qq = q[0] * q[0] + q[1] * q[1] + q[2] * q[2] - r2;
        if qq <= 0.0 {
            return Some(tin);
        }
        let b = q[0] * d[0] + q[1] * d[1] + q[2] * d[2];
        if b >= 0.0 {
            return None;
        }
        let dd = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
        let disc = b * b - dd * qq;
        if disc < 0.0 {
            return None;
        }
        // The nearer root C / (−B + √disc), without cancellation.
        let u = qq / (disc.sqrt() - b);
        let t = tin + u;
        (t <= tout).then_some(t)
    }
    #[inline(always)]
    fn test16(
        &(c, r2): &([f32; 3], f32),
        a: &[f32x16; 3],
        d: &[f32x16; 3],
        tin: f32x16,
        tout: f32x16,
    ) -> Option<(u32, f32x16)> {
        // `test` operation for operation, every lane taking every step.
        let s = f32x16::splat;
        let q = [0, 1, 2].map(|k| a[k] + tin * d[k] - s(c[k]));
        let qq = q[0] * q[0] + q[1] * q[1] + q[2] * q[2] - s(r2);
        let inside = qq.simd_le(f32x16::ZERO);
        let b = q[0] * d[0] + q[1] * d[1] + q[2] * d[2];
        let dd = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
        let disc = b * b - dd * qq;
        let t = tin + qq / (disc.sqrt() - b);
        // Not `b >= 0`, not `disc < 0` (NaN fails both here, as there it
        // ends in `t <= tout` failing), and within the segment.
        let met = b.simd_lt(f32x16::ZERO) & disc.simd_ge(f32x16::ZERO) & t.simd_le(tout);
        Some((Floats::bits(inside | met), inside.select(tin, t)))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geom::{oct_decode, oct_encode};
    use crate::traverse::simd::f32x8;
    use glam::Vec3;

    fn leaf(normal: Vec3, slab: Option<Slab>) -> Descriptor {
        Descriptor {
            first_child: slab.map_or(0, Slab::bits),
            child_mask: 0,
            flags: if slab.is_some() { FLAG_SLAB } else { 0 },
            normal: oct_encode(normal),
        }
    }

    #[test]
    fn slabs_round_trip_through_the_descriptor() {
        for (lo, hi) in [(0i16, 0i16), (-28378, 28378), (-1, 5), (i16::MIN, i16::MAX), (100, 101)] {
            let d = leaf(Vec3::Z, Some(Slab { lo, hi }));
            assert_eq!(slab_of(&d), Some(Slab { lo, hi }));
        }
        assert_eq!(slab_of(&leaf(Vec3::Z, None)), None);
        assert_eq!(slab_of(&Descriptor::default()), None, "a zeroed leaf is a cube");
    }

    #[test]
    fn names_round_trip() {
        for &l in Leaf::ALL {
            assert_eq!(Leaf::from_name(l.name()), Some(l));
        }
        assert_eq!(Leaf::from_name("torus"), None);
    }

    /// The cube [−1, 1]³ (one leaf at depth 0), a segment along +x through it.
    #[test]
    fn a_plane_across_the_cube_is_hit_where_the_segment_crosses_it() {
        // The plane x = 0.25 (n = +x, offset 0.25 half edges).
        let s = (0.25 * SLAB_STEPS) as i16;
        let d = leaf(Vec3::X, Some(Slab { lo: s, hi: s }));
        let t = Plane::hit(&d, [0.0; 3], 1.0, [-1.0, 0.1, 0.2], [2.0, 0.0, 0.0], 0.0, 1.0).unwrap();
        assert!((t - 0.625).abs() < 1e-5, "{t}");
        // From the other side.
        let t = Plane::hit(&d, [0.0; 3], 1.0, [1.0, 0.1, 0.2], [-2.0, 0.0, 0.0], 0.0, 1.0).unwrap();
        assert!((t - 0.375).abs() < 1e-5, "{t}");
        // Parallel to it, off it: a miss; in it: a hit at entry.
        assert_eq!(Plane::hit(&d, [0.0; 3], 1.0, [-1.0, -1.0, 0.0], [0.0, 2.0, 0.0], 0.0, 1.0), None);
        assert_eq!(Plane::hit(&d, [0.0; 3], 1.0, [0.25, -1.0, 0.0], [0.0, 2.0, 0.0], 0.0, 1.0), Some(0.0));
        // Its part of the segment stops short of the plane: a miss.
        assert_eq!(Plane::hit(&d, [0.0; 3], 1.0, [-1.0, 0.1, 0.2], [2.0, 0.0, 0.0], 0.0, 0.6), None);
        // Without a slab the leaf is a cube.
        let cube = leaf(Vec3::X, None);
        assert_eq!(Plane::hit(&cube, [0.0; 3], 1.0, [-1.0, 0.1, 0.2], [2.0, 0.0, 0.0], 0.3, 1.0), Some(0.3));
    }

    #[test]
    fn the_sphere_is_hit_on_its_surface_and_missed_at_the_corners() {
        let d = Descriptor::default();
        // Along the x axis: the ball's surface at x = −√2 is outside the cube,
        // so the ray enters at the cube's face.
        assert_eq!(Sphere::hit(&d, [0.0; 3], 1.0, [-1.0, 0.0, 0.0], [2.0, 0.0, 0.0], 0.0, 1.0), Some(0.0));
        // Along an edge of the cube (y = z = 1): distance √2 from the centre,
        // touching the ball at the edge's middle.
        let t = Sphere::hit(&d, [0.0; 3], 1.0, [-1.0, 0.999, 0.999], [2.0, 0.0, 0.0], 0.0, 1.0).unwrap();
        assert!((t - 0.5).abs() < 0.05, "{t}");
        // Near a corner, off the diagonal: a miss.
        // Every line along an axis meets the ball inside the cube (its
        // mid-plane square is covered); only rays near a corner miss.
        assert_eq!(Sphere::hit(&d, [0.0; 3], 1.0, [-1.0, 0.9, 0.9], [0.0, 0.2, 0.2], 0.0, 0.5), None);
        assert!(Sphere::hit(&d, [0.0; 3], 1.0, [-0.9, 0.9, 1.0], [0.0, 0.0, -2.0], 0.0, 1.0).is_some());
        assert_eq!(Sphere::hit(&d, [0.0; 3], 1.0, [-0.5, 0.5, 1.0], [0.0, 0.0, -2.0], 0.0, 1.0), Some(0.0));
        // Entering the ball inside the cube: at distance √2 from the centre.
        let t = Sphere::hit(&d, [0.0; 3], 1.0, [-1.0, 0.0, 1.0], [2.0, 0.0, -2.0], 0.0, 1.0).unwrap();
        let p = Vec3::new(-1.0 + 2.0 * t, 0.0, 1.0 - 2.0 * t);
        assert!((p.length() - SPHERE_RADIUS).abs() < 1e-5, "{t} {p}");
    }

    use crate::geom::{unit, RootCube};
    use crate::traverse::esvo::Esvo;
    use crate::traverse::packet::Packet;
    use crate::traverse::packet_fast::PacketFast;
    use crate::traverse::scalar::Scalar;
    use crate::traverse::testing::*;
    use crate::traverse::{trace_one_shaped, RayPacket, Traversal};

    fn slab_tree(rng: &mut Rng, root: RootCube, levels: u32) -> crate::octree::Octree {
        let (blocks, block) = (4 + rng.below(10) as usize, 1 + rng.below(3) as u32);
        let t = random_tree(rng, root, levels, blocks, block);
        with_random_slabs(rng, t)
    }

    fn check_reference<T: Traversal, L: LeafShape>(
        t: &crate::octree::Octree,
        shape: RefShape,
        rays: &[(Vec3, Vec3)],
        what: &str,
    ) {
        let reference = ShapedReference::new(t);
        let mut hits = 0;
        for &(o, d) in rays {
            let h = trace_one_shaped::<T, L, _>(t, o, d, t.levels);
            hits += h.is_hit() as usize;
            assert!(
                reference.accepts(shape, o, d, h),
                "{what}, {} {} leaves: ray {o} {d} gave {h:?}; the f64 shapes are first met between {} and {}",
                T::NAME,
                L::NAME,
                reference.first(shape, o.as_dvec3(), d.as_dvec3(), 1e-6),
                reference.first(shape, o.as_dvec3(), d.as_dvec3(), -1e-6)
            );
        }
        assert!(hits > 0, "{what}: none of {} rays hit", rays.len());
    }

    /// Plane and sphere leaves against the f64 brute force over every leaf,
    /// on random rays and the hard cases (axis-parallel with signed zeros, in
    /// splitting planes, through lattice edges and corners, origins inside),
    /// on slabs of the hard kinds (through a corner, along a face, thinner
    /// than a float step): each traversal's hit lies where the exact shapes
    /// are first met, and a ray crossing a leaf's cube but missing its shape
    /// goes on to the next leaf.
    #[test]
    fn shaped_leaves_agree_with_an_f64_brute_force() {
        let mut rng = Rng(21);
        for i in 0..24 {
            let levels = 2 + (i % 4) as u32;
            let root = random_root(&mut rng);
            let t = slab_tree(&mut rng, root, levels);
            let mut rays = random_rays(&mut rng, &root, 1500);
            rays.extend(hard_rays(&mut rng, &root, levels, 1500));
            let what = format!("tree {i}, {levels} levels");
            check_reference::<Scalar, Plane>(&t, RefShape::Plane, &rays, &what);
            check_reference::<Scalar, Sphere>(&t, RefShape::Sphere, &rays, &what);
            check_reference::<Esvo, Plane>(&t, RefShape::Plane, &rays[..1000], &what);
            check_reference::<Esvo, Sphere>(&t, RefShape::Sphere, &rays[..1000], &what);
        }
    }

    /// Parent slabs as the voxelizer makes them (from the leaves' slabs, on
    /// random trees with slabs of the hard kinds), on random rays and the
    /// hard cases: every traversal's hit lies no earlier than the first leaf
    /// cube and no later than the first leaf slab the ray meets, and it
    /// misses only where no leaf slab is met.
    #[test]
    fn parent_slab_hits_lie_between_the_leaf_cubes_and_the_leaf_slabs() {
        let mut rng = Rng(25);
        let (mut parents, mut hits) = (0, 0);
        for i in 0..24 {
            let levels = 2 + (i % 4) as u32;
            let root = random_root(&mut rng);
            let t = slab_tree(&mut rng, root, levels);
            let t = with_parent_slabs(&mut rng, t, true);
            parents += t.parent_slab_count() as usize;
            let reference = ShapedReference::new(&t);
            let mut rays = random_rays(&mut rng, &root, 1000);
            rays.extend(hard_rays(&mut rng, &root, levels, 1000));
            for &(o, d) in &rays {
                for (name, h) in [
                    ("scalar", trace_one_shaped::<Scalar, Plane, _>(&t, o, d, t.levels)),
                    ("esvo", trace_one_shaped::<Esvo, Plane, _>(&t, o, d, t.levels)),
                ] {
                    hits += h.is_hit() as usize;
                    assert!(
                        reference.accepts_with_parents(o, d, h),
                        "tree {i}, {levels} levels, {name}: ray {o} {d} gave {h:?}; first leaf cube {}, first leaf slab {}",
                        reference.first(RefShape::Cube, o.as_dvec3(), d.as_dvec3(), 0.0),
                        reference.first(RefShape::Plane, o.as_dvec3(), d.as_dvec3(), 0.0),
                    );
                }
                let rays8 = RayPacket::new(o, [d; 8], 1);
                assert_same_shaped::<Packet, Plane>(&t, &rays8, t.levels);
                assert_same_shaped::<PacketFast, Plane>(&t, &rays8, t.levels);
            }
        }
        assert!(parents > 20 && hits > 1000, "{parents} parent slabs, {hits} hits");
    }

    /// A flat patch of eight leaves, each with the same plane, gets a
    /// parent slab that holds their slabs and is as thin as a step allows;
    /// bent patches and leaves without slabs get none.
    #[test]
    fn flat_groups_of_leaves_get_parent_slabs_and_bent_ones_none() {
        use crate::geom::{ParentSlab, PARENT_SLAB_STEPS};
        use crate::octree::parent_slab_of;
        let n = Vec3::new(0.3, -0.2, 1.0).normalize();
        let code = oct_encode(n);
        let m = crate::geom::oct_decode_l1(code);
        // The plane n·x = 0.1 (parent half edges) through the parent; each
        // leaf's slab is that plane relative to its own centre, in its steps.
        let leaves = |k: f32| {
            (0..8usize).map(move |slot| {
                let side = |bit: usize| if slot & bit != 0 { -0.5 } else { 0.5 };
                let c = Vec3::new(side(4), side(2), side(1));
                let bend = if slot == 0 { k } else { 0.0 };
                let s = ((0.1 - m.dot(c) + bend) / 0.5 * SLAB_STEPS).round() as i16;
                (slot, code, [s - 1, s + 1])
            })
        };
        let p = parent_slab_of(leaves(0.0), code).expect("a flat patch has a parent slab");
        let (lo, hi) = (p.lo as f32 / PARENT_SLAB_STEPS, (p.lo as f32 + p.thick as f32) / PARENT_SLAB_STEPS);
        assert!(lo <= 0.1 && hi >= 0.1 && hi - lo <= 3.0 / PARENT_SLAB_STEPS, "{p:?}");
        assert_eq!(ParentSlab::from_bits(p.bits().0, p.bits().1), Some(p));
        assert_eq!(parent_slab_of(leaves(0.5), code), None, "one leaf's plane half a leaf off");
        let cubes = (0..8usize).map(|slot| (slot, code, [1i16, 0]));
        assert_eq!(parent_slab_of(cubes, code), None, "leaves without slabs");
    }

    /// Packets with every shape: bit for bit the scalar traversal's, on
    /// trees with slabs of the hard kinds, partly resident trees and shallow
    /// leaves (mangled), with stop depths and level of detail, on both
    /// packet-fast paths.
    #[test]
    fn packets_with_shaped_leaves_match_scalar() {
        let mut rng = Rng(22);
        for i in 0..300 {
            let levels = 1 + (i % 7) as u32;
            let root = random_root(&mut rng);
            let p = shaped_tree(&mut rng, root, levels);
            for _ in 0..16 {
                let rays = hard_packet(&mut rng, &root, levels);
                let stop = if rng.below(4) == 0 { rng.below(levels as u64 + 1) as u32 } else { levels };
                // Level of detail on a third: inner nodes it stops at are cubes,
                // leaves it reaches keep their shapes.
                let lod = if rng.below(3) == 0 { random_lod(&mut rng, levels) } else { 0.0 };
                let rays = RayPacket { lod, ..rays };
                for rays in [rays, coherent(rays)] {
                    assert_same_shaped::<Packet, Plane>(&p, &rays, stop);
                    assert_same_shaped::<PacketFast, Plane>(&p, &rays, stop);
                    assert_same_shaped::<Packet, Sphere>(&p, &rays, stop);
                    assert_same_shaped::<PacketFast, Sphere>(&p, &rays, stop);
                    assert_same_shaped::<Packet, Cube>(&p, &rays, stop);
                    assert_same_shaped::<PacketFast, Cube>(&p, &rays, stop);
                }
            }
        }
    }

    /// Cube leaves are today's leaves: the shaped entry point with `Cube` is
    /// the unshaped one, bit for bit, in every traversal.
    #[test]
    fn cube_leaves_are_the_unshaped_traversal() {
        let mut rng = Rng(23);
        for _ in 0..50 {
            let root = random_root(&mut rng);
            let t = slab_tree(&mut rng, root, 4);
            for _ in 0..20 {
                let rays = hard_packet(&mut rng, &root, 4);
                for (a, b) in [
                    (
                        Scalar::trace(&t, &rays, 4, &mut NoC),
                        Scalar::trace_shaped::<Cube, _, _>(&t, &rays, 4, &mut NoC),
                    ),
                    (
                        Esvo::trace(&t, &rays, 4, &mut NoC),
                        Esvo::trace_shaped::<Cube, _, _>(&t, &rays, 4, &mut NoC),
                    ),
                    (Scalar::trace(&t, &rays, 4, &mut NoC), PacketFast::trace(&t, &rays, 4, &mut NoC)),
                ] {
                    for k in 0..8 {
                        assert!(a[k].node == b[k].node && a[k].t.to_bits() == b[k].t.to_bits());
                    }
                }
            }
        }
    }

    use crate::traverse::NoCounters as NoC;

    /// One leaf at the far corner of a deep tree, its plane tilted: rays
    /// grazing the plane, lying in it, and crossing it exactly on the
    /// cube's faces, edges and corners, at 21 levels and with roots far from
    /// the origin. Every traversal hits where the f64 plane is, or misses
    /// where the f64 brute force says the ray does not meet the slab.
    #[test]
    fn deep_and_far_plane_leaves_are_hit_on_their_plane() {
        let mut rng = Rng(24);
        for &(levels, min, size) in &[
            (21u32, -3.0f32, 6.0f32),
            (16, 0.0, 1.0),
            (10, 1.0e6, 1.0e3),
            (8, -3.0e7, 1.0e4),
            (12, 1e-20, 1e-18),
        ] {
            let root = RootCube { min: Vec3::splat(min), size };
            let n = 1u32 << levels;
            // A 3×3×1 sheet of leaves around one cell, their planes shared.
            let c0 = [n / 3, n / 2, n / 5];
            let mut coords = Vec::new();
            for dx in 0..3 {
                for dy in 0..3 {
                    coords.push([c0[0] + dx, c0[1] + dy, c0[2]]);
                }
            }
            let mut t = tree_from_coords(root, levels, &coords);
            let normal = Vec3::new(0.05, -0.02, 1.0).normalize();
            for (slab, what) in [
                (Slab { lo: 0, hi: 0 }, "a plane through the centres"),
                (Slab { lo: 1000, hi: 1000 }, "a plane off the centres"),
                (Slab { lo: -3, hi: -3 }, "a slab thinner than a float step"),
            ] {
                for d in t.nodes.iter_mut().filter(|d| d.is_leaf()) {
                    d.normal = oct_encode(normal);
                    d.first_child = slab.bits();
                    d.flags = FLAG_SLAB;
                }
                let leaf = size / n as f32;
                let m = oct_decode(oct_encode(normal));
                let centre =
                    grid_point(&root, levels, [c0[0] as f32 + 1.5, c0[1] as f32 + 1.5, c0[2] as f32 + 0.5]);
                let mut rays = Vec::new();
                for _ in 0..4000 {
                    let (o, d) = match rng.below(6) {
                        // From above and below, aimed at lattice points of the
                        // sheet (cube corners and edges) and at random points.
                        0 | 1 => {
                            let mut c = [c0[0] as f32, c0[1] as f32, c0[2] as f32 + 0.5];
                            c[0] += rng.below(4) as f32;
                            c[1] += if rng.below(2) == 0 { rng.below(4) as f32 } else { rng.f32() * 3.0 };
                            let target = grid_point(&root, levels, c);
                            let o = target + rng.dir() * leaf * (2.0 + 10.0 * rng.f32());
                            (o, unit(target - o))
                        }
                        // Grazing the plane: nearly in it.
                        2 => {
                            let along = m.cross(rng.dir()).normalize();
                            let tilt = m * [1e-3f32, 1e-5, 0.0, -1e-4][rng.below(4) as usize];
                            let o = centre - along * leaf * 2.0 + m * (rng.f32() - 0.5) * leaf * 0.01;
                            (o, (along + tilt).normalize())
                        }
                        // Along the sheet's cube faces and edges, axis-parallel.
                        3 => {
                            let c = [
                                c0[0] as f32 - 1.0,
                                (c0[1] + rng.below(4) as u32) as f32,
                                c0[2] as f32 + rng.f32(),
                            ];
                            (grid_point(&root, levels, c), Vec3::X)
                        }
                        // Straight down through the sheet's corners.
                        4 => {
                            let c = [
                                (c0[0] + rng.below(4) as u32) as f32,
                                (c0[1] + rng.below(4) as u32) as f32,
                                c0[2] as f32 + 3.0,
                            ];
                            (grid_point(&root, levels, c), Vec3::new(0.0, -0.0, -1.0))
                        }
                        _ => (centre + rng.dir() * leaf * 5.0, rng.dir()),
                    };
                    if d.is_finite() {
                        rays.push((o, d));
                    }
                }
                let what = format!("{levels} levels, root at {min} size {size}: {what}");
                let reference = ShapedReference::new(&t);
                let mut hits = 0;
                for &(o, d) in &rays {
                    for h in [
                        trace_one_shaped::<Scalar, Plane, _>(&t, o, d, levels),
                        trace_one_shaped::<Esvo, Plane, _>(&t, o, d, levels),
                    ] {
                        hits += h.is_hit() as usize;
                        assert!(reference.accepts(RefShape::Plane, o, d, h), "{what}: {o} {d} gave {h:?}");
                    }
                    let rays8 = RayPacket::new(o, [d; 8], 1);
                    assert_same_shaped::<Packet, Plane>(&t, &rays8, levels);
                    assert_same_shaped::<PacketFast, Plane>(&t, &rays8, levels);
                }
                assert!(hits > rays.len() / 8, "{what}: only {hits} hits");
                // The same sheet with the voxelizer's parent slabs on the
                // leaves' parents: hits between the leaf cubes and the slabs.
                let tp = with_parent_slabs(&mut rng, t.clone(), true);
                let parents = tp.parent_slab_count() as usize;
                assert!(parents > 0, "{what}: no parent slab");
                let mut hits = 0;
                for &(o, d) in &rays {
                    for h in [
                        trace_one_shaped::<Scalar, Plane, _>(&tp, o, d, levels),
                        trace_one_shaped::<Esvo, Plane, _>(&tp, o, d, levels),
                    ] {
                        hits += h.is_hit() as usize;
                        assert!(
                            reference.accepts_with_parents(o, d, h),
                            "{what}, parent slabs: {o} {d} gave {h:?}"
                        );
                    }
                    let rays8 = RayPacket::new(o, [d; 8], 1);
                    assert_same_shaped::<Packet, Plane>(&tp, &rays8, levels);
                    assert_same_shaped::<PacketFast, Plane>(&tp, &rays8, levels);
                }
                assert!(hits > rays.len() / 8, "{what}, parent slabs: only {hits} hits");
            }
        }
    }

    /// The sixteen-lane slab test is the scalar one, lane by lane and bit
    /// for bit: random segments and slabs, and the cases the scalar test
    /// branches on — an end exactly on a bound, both ends beyond one bound,
    /// segments of zero length, directions with zero components, the
    /// slab's own plane, and cube leaves.
    #[test]
    fn the_sixteen_lane_slab_test_is_the_scalar_one() {
        let mut rng = Rng(0x51ab_1616);
        let axes = [Vec3::X, Vec3::Y, Vec3::Z, Vec3::NEG_X, Vec3::new(1.0, -1.0, 0.0).normalize()];
        let (mut met, mut missed) = (0, 0);
        for trial in 0..4000 {
            let n = if rng.below(2) == 0 { axes[rng.below(5) as usize] } else { rng.dir() };
            let m = oct_decode_l1(oct_encode(n)).to_array();
            let c = [rng.f32() - 0.5, rng.f32() - 0.5, rng.f32() - 0.5];
            let mut lanes = [([0f32; 3], [0f32; 3], 0f32, 0f32); 16];
            for (k, lane) in lanes.iter_mut().enumerate() {
                let a = [rng.f32() * 2.0 - 1.0, rng.f32() * 2.0 - 1.0, rng.f32() * 2.0 - 1.0];
                let mut d = (rng.dir() * (rng.f32() * 2.0)).to_array();
                if k % 5 == 1 {
                    d[rng.below(3) as usize] = 0.0;
                }
                if k % 7 == 2 {
                    d = [0.0; 3];
                }
                let (t0, t1) = (rng.f32(), rng.f32());
                let (tin, tout) = if k % 6 == 3 { (t0, t0) } else { (t0.min(t1), t0.max(t1)) };
                *lane = (a, d, tin, tout);
            }
            let along = |(a, d, _, _): ([f32; 3], [f32; 3], f32, f32), t: f32| {
                let p = [a[0] + t * d[0] - c[0], a[1] + t * d[1] - c[1], a[2] + t * d[2] - c[2]];
                m[0] * p[0] + m[1] * p[1] + m[2] * p[2]
            };
            let (x, y) = (rng.f32() - 0.5, rng.f32() * 0.2);
            // Bounds exactly on some lanes' ends now and then (lane 2 has no
            // direction, lane 1 a zero component, lane 0 neither).
            let (lo, hi) = match trial % 6 {
                0 => (along(lanes[2], lanes[2].2), along(lanes[2], lanes[2].2) + y),
                1 => (along(lanes[1], lanes[1].3) - y, along(lanes[1], lanes[1].3)),
                2 => (along(lanes[0], lanes[0].2), along(lanes[0], lanes[0].2) + y),
                3 => (x, x),
                _ => (x, x + y),
            };
            let slab = if trial % 11 == 0 { PreparedSlab(None) } else { PreparedSlab(Some((m, c, lo, hi))) };
            let (m, x) = lanes_match_scalar::<Plane>(&slab, &lanes, trial);
            (met, missed) = (met + m, missed + x);
        }
        assert!(met > 10_000 && missed > 10_000, "{met} met, {missed} missed");
    }

    /// Segments a + t·d, t ∈ [tin, tout], one per lane.
    type Lanes16 = [([f32; 3], [f32; 3], f32, f32); 16];

    /// Asserts that `L::test16` is `L::test` on each lane, bit for bit;
    /// returns how many lanes met the shape and how many missed it.
    fn lanes_match_scalar<L: LeafShape>(
        shape: &L::Prepared,
        lanes: &Lanes16,
        trial: usize,
    ) -> (usize, usize) {
        let v = |f: &dyn Fn(usize) -> f32| f32x16::from(std::array::from_fn::<f32, 16, _>(f));
        let a = [0, 1, 2].map(|i| v(&|k| lanes[k].0[i]));
        let d = [0, 1, 2].map(|i| v(&|k| lanes[k].1[i]));
        let (tin, tout) = (v(&|k| lanes[k].2), v(&|k| lanes[k].3));
        let (bits, t) = L::test16(shape, &a, &d, tin, tout).expect("a vector form");
        let t = t.to_array();
        let mut met = 0;
        for (k, &(a, d, tin, tout)) in lanes.iter().enumerate() {
            let want = L::test(shape, a, d, tin, tout);
            assert_eq!(bits & (1 << k) != 0, want.is_some(), "trial {trial}, lane {k}");
            if let Some(w) = want {
                assert_eq!(t[k].to_bits(), w.to_bits(), "trial {trial}, lane {k}: {} against {w}", t[k]);
                met += 1;
            }
        }
        (met, 16 - met)
    }

    /// The sixteen-lane sphere test is the scalar one bit for bit: segments
    /// that start inside, cross, graze or miss the ball, end short of it, or
    /// have no length or no direction.
    #[test]
    fn the_sixteen_lane_sphere_test_is_the_scalar_one() {
        let mut rng = Rng(0x5fe1_2e16);
        let (mut met, mut missed) = (0, 0);
        for trial in 0..4000 {
            let half = [1.0, 0.25, 1.0 / 512.0][rng.below(3) as usize];
            let c = [0, 1, 2].map(|_| (rng.f32() - 0.5) * half);
            let shape = Sphere::prepare(&Descriptor::default(), c, half);
            let lanes: Lanes16 = std::array::from_fn(|k| {
                let a = [0, 1, 2].map(|i| c[i] + (rng.f32() * 4.0 - 2.0) * half);
                let mut d = (rng.dir() * (rng.f32() * 4.0 * half)).to_array();
                if k % 7 == 2 {
                    d = [0.0; 3];
                }
                let (t0, t1) = (rng.f32(), rng.f32());
                let (tin, tout) = if k % 6 == 3 { (t0, t0) } else { (t0.min(t1), t0.max(t1)) };
                (a, d, tin, tout)
            });
            let (m, x) = lanes_match_scalar::<Sphere>(&shape, &lanes, trial);
            (met, missed) = (met + m, missed + x);
        }
        assert!(met > 5_000 && missed > 5_000, "{met} met, {missed} missed");
    }

    /// A cell's span on eight and sixteen lanes is the scalar one bit for
    /// bit, for segments with zero direction components, segments that miss
    /// the cell, and the cell's faces at the segment's ends.
    #[test]
    fn cell_spans_on_lanes_are_the_scalar_ones() {
        let mut rng = Rng(0xce11_5a17);
        for trial in 0..4000 {
            let half = [1.0, 0.5, 0.125, 1.0 / 1024.0][rng.below(4) as usize];
            let centre = [0, 1, 2].map(|_| (rng.below(9) as f32 - 4.0) * half * 0.5);
            let lanes: [([f32; 3], [f32; 3], [f32; 3]); 16] = std::array::from_fn(|k| {
                let mut a = [0, 1, 2].map(|_| rng.f32() * 2.0 - 1.0);
                if k % 4 == 0 {
                    a[rng.below(3) as usize] = centre[0] - half;
                }
                let mut d = (rng.dir() * (0.1 + rng.f32() * 2.0)).to_array();
                if k % 3 == 1 {
                    d[rng.below(3) as usize] = 0.0;
                }
                let inv = d.map(|x| 1.0 / x);
                (a, d, inv)
            });
            let want = lanes.map(|(a, d, inv)| cell_span(a, d, inv, centre, half));
            let v = |i: usize, j: usize| {
                f32x16::from(std::array::from_fn::<f32, 16, _>(|k| {
                    [lanes[k].0, lanes[k].1, lanes[k].2][i][j]
                }))
            };
            let [a, d, inv] = [0, 1, 2].map(|i| [0, 1, 2].map(|j| v(i, j)));
            let (tin, tout) = cell_span_lanes(&a, &d, &inv, centre, half);
            let v8 = |i: usize, j: usize| {
                f32x8::from(std::array::from_fn::<f32, 8, _>(|k| [lanes[k].0, lanes[k].1, lanes[k].2][i][j]))
            };
            let [a8, d8, inv8] = [0, 1, 2].map(|i| [0, 1, 2].map(|j| v8(i, j)));
            let (tin8, tout8) = cell_span_lanes(&a8, &d8, &inv8, centre, half);
            for (k, &(wi, wo)) in want.iter().enumerate() {
                let got = (tin.to_array()[k], tout.to_array()[k]);
                assert_eq!(
                    (got.0.to_bits(), got.1.to_bits()),
                    (wi.to_bits(), wo.to_bits()),
                    "trial {trial}, lane {k}"
                );
                if k < 8 {
                    let got8 = (tin8.to_array()[k], tout8.to_array()[k]);
                    assert_eq!(
                        (got8.0.to_bits(), got8.1.to_bits()),
                        (wi.to_bits(), wo.to_bits()),
                        "trial {trial}, lane {k}"
                    );
                }
            }
        }
    }

    /// Rays lying exactly in a plane leaf's plane (an axis-aligned one, so
    /// that the ray is exactly in it in f32) hit it where they enter its
    /// cube; parallel rays beside it miss.
    #[test]
    fn rays_in_the_plane_hit_at_the_cube_and_rays_beside_it_miss() {
        let root = RootCube { min: Vec3::ZERO, size: 8.0 };
        let mut t = tree_from_coords(root, 3, &[[3, 3, 3], [4, 3, 3]]);
        for d in t.nodes.iter_mut().filter(|d| d.is_leaf()) {
            d.normal = oct_encode(Vec3::Z);
            d.first_child = Slab { lo: 0, hi: 0 }.bits();
            d.flags = FLAG_SLAB;
        }
        // The plane z = 3.5, from the side along +x.
        let inside = trace_one_shaped::<Scalar, Plane, _>(&t, Vec3::new(0.0, 3.5, 3.5), Vec3::X, 3);
        assert!(inside.is_hit() && inside.t == 3.0, "{inside:?}");
        for z in [3.25f32, 3.75, 3.0, 4.0] {
            for h in [
                trace_one_shaped::<Scalar, Plane, _>(&t, Vec3::new(0.0, 3.5, z), Vec3::X, 3),
                trace_one_shaped::<Esvo, Plane, _>(&t, Vec3::new(0.0, 3.5, z), Vec3::X, 3),
            ] {
                assert!(!h.is_hit(), "z = {z}: {h:?}");
            }
            // Cubes are hit there (inside the cubes' closed z range).
            let cube = trace_one_shaped::<Scalar, Cube, _>(&t, Vec3::new(0.0, 3.5, z), Vec3::X, 3);
            assert_eq!(cube.is_hit(), z < 4.0, "z = {z}");
        }
        // From above: on the plane, at z = 3.5.
        let down = trace_one_shaped::<Scalar, Plane, _>(&t, Vec3::new(3.5, 3.5, 9.0), Vec3::NEG_Z, 3);
        assert!(down.is_hit() && (down.t - 5.5).abs() < 1e-5, "{down:?}");
    }
}
