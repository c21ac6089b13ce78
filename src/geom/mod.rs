//! The octree's geometry conventions (thesis 2.1, figures 2.3 and 2.4), shared
//! by every stage: the root cube in world space and voxel space, the integer
//! cells of each depth and their centre planes, and the child-index bit
//! convention.
//!
//! * Voxel space maps the root cube to [−1, 1]³ (the thesis's matrix M); a node
//!   at depth d and integer cell c (each coordinate in 0..2^d) has its centre
//!   planes at −1 + (2c + 1)·2^−d, dyadic rationals that f32 holds exactly down
//!   to depth 23.
//! * A child's index has a bit set where the child lies *below* its parent's
//!   centre plane: x = 4, y = 2, z = 1. Child 7 is the lower corner, child 0
//!   the upper one.
//! * A child's centre planes are its parent's ± 2^−(d+1) ([`child_planes`]):
//!   nodes store no planes (thesis 3.1 notes they can be computed during the
//!   traversal), every traversal derives them on its stack, and as dyadic
//!   rationals they come out exactly the [`cell_planes`] of the child's cell.
//! * Normals are stored as 16-bit octahedral codes ([`oct_encode`],
//!   [`oct_decode`]; thesis 6.2.2, Cigolle et al. 2014).
//!
//! Like `util`, this module imports nothing else from the crate, so any stage
//! may use it.

use glam::Vec3;

/// The root node's cube in world space (thesis figure 2.3): the mesh's bounding
/// cube, edge `size`, lowest corner `min`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RootCube {
    pub min: Vec3,
    pub size: f32,
}

impl RootCube {
    pub fn max(&self) -> Vec3 {
        self.min + Vec3::splat(self.size)
    }
    pub fn center(&self) -> Vec3 {
        self.min + Vec3::splat(0.5 * self.size)
    }
    /// World → voxel space, the thesis's matrix M: (p − c)·2/E.
    #[inline(always)]
    pub fn to_voxel(&self, p: Vec3) -> Vec3 {
        (p - self.center()) * (2.0 / self.size)
    }
    /// Edge length of a node at `depth`, in world units.
    pub fn node_size(&self, depth: u32) -> f32 {
        self.size * (0.5f32).powi(depth as i32)
    }
}

/// `v` scaled to unit length whatever its magnitude: where its squared length
/// would underflow (a model at 1e-20) or overflow (at 1e20) f32, `v` is first
/// divided by its largest component. Like [`Vec3::normalize`] otherwise, so
/// ordinary vectors give the same bits; NaN for a zero or non-finite `v`.
pub fn unit(v: Vec3) -> Vec3 {
    if v.length_squared().is_normal() {
        return v.normalize();
    }
    (v / v.abs().max_element()).normalize()
}

/// [`unit()`], or zero for a zero (or non-finite) `v`.
pub fn unit_or_zero(v: Vec3) -> Vec3 {
    let u = unit(v);
    if u.is_finite() {
        u
    } else {
        Vec3::ZERO
    }
}

/// A point or direction written `X,Y,Z`: three finite numbers, commas between
/// (`--eye`, `--target`, `--up`, and a viewer script's `camera`).
pub fn parse_vec3(s: &str) -> Result<Vec3, String> {
    let parts: Vec<&str> = s.split(',').map(str::trim).collect();
    let v: Option<Vec<f32>> = parts.iter().map(|p| p.parse::<f32>().ok().filter(|c| c.is_finite())).collect();
    match v.as_deref() {
        Some(&[x, y, z]) => Ok(Vec3::new(x, y, z)),
        _ => Err(format!(
            "expected three finite numbers X,Y,Z with commas between, such as 0,1.5,-2; got '{s}'"
        )),
    }
}

/// The length of `v` without underflow or overflow on the way (see [`unit()`]).
pub fn length(v: Vec3) -> f32 {
    let m = v.abs().max_element();
    if m == 0.0 || !m.is_finite() {
        return m;
    }
    m * (v / m).length()
}

/// Centre planes of cell `c` at `depth`, in voxel space ([−1, 1]³ root).
pub fn cell_planes(depth: u32, c: [u32; 3]) -> [f32; 3] {
    let scale = (0.5f32).powi(depth as i32);
    c.map(|ck| -1.0 + (2 * ck + 1) as f32 * scale)
}

/// 2^−(depth+1), from its exponent bits (the same value as `0.5f32.powi(depth + 1)`
/// without the call), for `depth` ≤ 125.
#[inline(always)]
pub fn half_edge(depth: u32) -> f32 {
    f32::from_bits((126 - depth) << 23)
}

/// Centre planes of child `slot` of the node at `depth` whose planes are
/// `planes`: the parent's minus 2^−(depth+1) on the axes whose child-index bit is
/// set (the child lies below that plane), plus it on the others. Exact down to
/// depth 23, so it equals [`cell_planes`] of the child's cell bit for bit.
#[inline(always)]
pub fn child_planes(planes: [f32; 3], depth: u32, slot: usize) -> [f32; 3] {
    offset_planes(planes, half_edge(depth), slot)
}

/// [`child_planes`] with the parent's `q` = [`half_edge`]`(depth)` given, for a
/// traversal that pushes several children of one node: `p + (−q)` is `p − q`
/// exactly, so this is the same float arithmetic without a branch per axis.
/// The sign is the slot's bit moved into q's sign bit: written as `if`, the
/// compiler kept a branch per axis, which the slot order defeats (callgrind's
/// branch simulation, plane leaves on the framed 10-level dragon: 39 % of a
/// frame's mispredicted branches).
#[inline(always)]
pub fn offset_planes(planes: [f32; 3], q: f32, slot: usize) -> [f32; 3] {
    let s = |shift: u32| f32::from_bits(q.to_bits() ^ ((((slot >> shift) & 1) as u32) << 31));
    [planes[0] + s(2), planes[1] + s(1), planes[2] + s(0)]
}

// Plane leaves (issue 11, `traverse::leaf`): the slab a leaf stores in its
// descriptor's free bytes, here so that the voxelizer and the node format can
// write it without depending on the traversals.

/// `octree::Descriptor::flags` bit: the leaf's `first_child` bytes hold a [`Slab`].
pub const FLAG_SLAB: u8 = 1;

/// Slab bounds are in units of 1/[`SLAB_STEPS`] of the leaf's half edge
/// (with |n|₁ = 1, |n·(p − c)| ≤ one half edge, so ±16,384 of i16's ±32,767).
pub const SLAB_STEPS: f32 = 16384.0;

/// A plane leaf's slab: the points p of the cube with lo ≤ n·(p − c)/u ≤ hi,
/// n the leaf's stored normal ([`crate::geom::oct_decode_l1`]), c its centre,
/// u = half edge / [`SLAB_STEPS`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Slab {
    pub lo: i16,
    pub hi: i16,
}

impl Slab {
    /// The slab a leaf's `first_child` and `flags` hold, if any.
    #[inline(always)]
    pub fn from_bits(first_child: u32, flags: u8) -> Option<Slab> {
        (flags & FLAG_SLAB != 0)
            .then_some(Slab { lo: first_child as u16 as i16, hi: (first_child >> 16) as u16 as i16 })
    }
    /// `first_child` bits holding this slab.
    pub fn bits(self) -> u32 {
        self.lo as u16 as u32 | (self.hi as u16 as u32) << 16
    }
}

/// Parent slabs in units of 1/[`PARENT_SLAB_STEPS`] of the parent's half edge.
pub const PARENT_SLAB_STEPS: f32 = 127.0;

/// The thickest parent slab the voxelizer keeps, in leaf edges, along the
/// parent's normal. Thinner slabs are hit more exactly, thicker ones cover
/// more parents (the dragon at 10 levels: 0.3 gives 651,797 of its 670,942
/// parents of leaves one; README, "Leaf shapes").
pub const PARENT_SLAB_MAX: f64 = 0.3;

/// A plane leaf's parent's slab: where all of its children's slabs lie
/// within a thin slab along the parent's own stored normal, the points p of
/// the parent's cube with lo ≤ n·(p − c)/u ≤ lo + thick (u = half edge /
/// [`PARENT_SLAB_STEPS`]), so that a ray meets a flat patch of eight leaves
/// in one test. An inner node's descriptor has no free bytes but `flags`:
/// [`FLAG_SLAB`] says the node has one, the other seven bits hold `thick`,
/// and `lo` is the attributes' spare byte.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ParentSlab {
    pub lo: i8,
    pub thick: u8,
}

impl ParentSlab {
    /// The parent slab an inner node's `flags` and attribute `spare` hold.
    #[inline(always)]
    pub fn from_bits(flags: u8, spare: u8) -> Option<ParentSlab> {
        (flags & FLAG_SLAB != 0).then_some(ParentSlab { lo: spare as i8, thick: flags >> 1 })
    }
    /// The `flags` and `spare` bytes holding this slab (`thick` < 128).
    pub fn bits(self) -> (u8, u8) {
        debug_assert!(self.thick < 128);
        (FLAG_SLAB | self.thick << 1, self.lo as u8)
    }
}

/// Bytes of a leaf's descriptor a slab uses (its `first_child` and `flags`,
/// free in a leaf: a slab adds nothing to a node's 12 bytes).
pub const SLAB_BYTES: u64 = 5;

/// A unit normal as a 16-bit octahedral code: the octahedron's unfolding
/// (Cigolle et al. 2014) with each coordinate in signed 8-bit fixed point
/// (−127…127 for −1…1, so the axes are exact). Of the four codes around the
/// exact point, the one whose decoded normal is closest ("precise" encoding).
/// A zero or non-finite vector, which has no direction, becomes +z, so every
/// code decodes to a finite unit vector.
pub fn oct_encode(n: Vec3) -> u16 {
    let l1 = n.x.abs() + n.y.abs() + n.z.abs();
    if !(l1.is_finite() && l1 > 0.0) {
        return oct_encode(Vec3::Z);
    }
    let n = n / l1;
    let (mut u, mut v) = (n.x, n.y);
    if n.z < 0.0 {
        (u, v) = ((1.0 - n.y.abs()) * sign(n.x), (1.0 - n.x.abs()) * sign(n.y));
    }
    let (fu, fv) = (u.clamp(-1.0, 1.0) * 127.0, v.clamp(-1.0, 1.0) * 127.0);
    let byte = |q: f32| (q as i8) as u8 as u16;
    let mut best = (f32::NEG_INFINITY, 0u16);
    for qu in [fu.floor(), fu.ceil()] {
        for qv in [fv.floor(), fv.ceil()] {
            let code = (byte(qu) << 8) | byte(qv);
            let d = oct_decode(code).dot(n);
            if d > best.0 {
                best = (d, code);
            }
        }
    }
    best.1
}

/// The unit normal of an octahedral code (see [`oct_encode`]; −128, which the
/// encoder never writes, reads as −1).
#[inline]
pub fn oct_decode(code: u16) -> Vec3 {
    oct_decode_l1(code).normalize()
}

/// The direction of an octahedral code before [`oct_decode`] normalises it:
/// the point of the octahedron |x| + |y| + |z| = 1. Plane leaves measure
/// their slabs along it, so that their test needs no square root.
#[inline(always)]
pub fn oct_decode_l1(code: u16) -> Vec3 {
    // Written as a compare rather than `f32::max`, whose NaN rule (never met
    // here) cost a compare and a blend per coordinate in every plane leaf's
    // test; the same value for every code (`oct_decode_l1_clamps_as_max_does`).
    let from = |q: u16| {
        let x = (q as u8 as i8) as f32 * (1.0 / 127.0);
        if x < -1.0 {
            -1.0
        } else {
            x
        }
    };
    let (u, v) = (from(code >> 8), from(code & 0xff));
    let z = 1.0 - u.abs() - v.abs();
    let (x, y) = if z < 0.0 { ((1.0 - v.abs()) * sign(u), (1.0 - u.abs()) * sign(v)) } else { (u, v) };
    Vec3::new(x, y, z)
}

/// ±1 with +1 for zero, as the octahedral fold needs.
#[inline(always)]
fn sign(x: f32) -> f32 {
    if x < 0.0 {
        -1.0
    } else {
        1.0
    }
}

/// Inverse of [`cell_planes`]: planes are dyadic, so this is exact.
pub fn planes_cell(depth: u32, planes: [f32; 3]) -> [u32; 3] {
    let n = (1u64 << depth) as f64;
    planes.map(|p| (((p as f64 + 1.0) * n - 1.0) * 0.5).round() as u32)
}

/// Cell of child `slot` of the node at cell `c` (child index bit set = lower half).
#[inline]
pub fn child_cell(c: [u32; 3], slot: usize) -> [u32; 3] {
    [
        2 * c[0] + ((slot & 4) == 0) as u32,
        2 * c[1] + ((slot & 2) == 0) as u32,
        2 * c[2] + ((slot & 1) == 0) as u32,
    ]
}

/// Child index, within the node at `parent_depth`, of the child whose subtree
/// holds the cell `cell` at `depth` (> `parent_depth`).
#[inline]
pub fn octant_below(parent_depth: u32, depth: u32, cell: [u32; 3]) -> usize {
    let shift = depth - parent_depth - 1;
    let bit = |k: usize| ((cell[k] >> shift) & 1 == 0) as usize;
    (bit(0) << 2) | (bit(1) << 1) | bit(2)
}

#[cfg(test)]
mod tests {
    #[test]
    fn unit_and_length_hold_at_any_scale() {
        use glam::Vec3;
        let v = Vec3::new(3.0, 4.0, 12.0);
        assert_eq!(super::unit(v), v.normalize(), "ordinary vectors: the same bits");
        for s in [1e-30f32, 1e-20, 1e-15, 1.0, 1e20, 1e30] {
            let u = super::unit(v * s);
            assert!((u - Vec3::new(3.0, 4.0, 12.0) / 13.0).length() < 1e-6, "{s}: {u}");
            let l = super::length(v * s);
            assert!((l / (13.0 * s) - 1.0).abs() < 1e-6, "{s}: {l}");
        }
        assert!(super::unit(Vec3::ZERO).is_nan());
        assert_eq!(super::unit_or_zero(Vec3::ZERO), Vec3::ZERO);
        assert_eq!(super::unit_or_zero(Vec3::new(1e-30, 0.0, 0.0) * 1e-10), Vec3::X);
    }

    use super::*;

    #[test]
    fn oct_decode_l1_clamps_as_max_does() {
        // The octahedral point as first written, with `f32::max`: the slabs
        // in every file were measured along it.
        let with_max = |code: u16| {
            let from = |q: u16| ((q as u8 as i8) as f32 * (1.0 / 127.0)).max(-1.0);
            let (u, v) = (from(code >> 8), from(code & 0xff));
            let z = 1.0 - u.abs() - v.abs();
            let (x, y) =
                if z < 0.0 { ((1.0 - v.abs()) * sign(u), (1.0 - u.abs()) * sign(v)) } else { (u, v) };
            [x, y, z].map(f32::to_bits)
        };
        for code in 0..=u16::MAX {
            assert_eq!(oct_decode_l1(code).to_array().map(f32::to_bits), with_max(code), "code {code:#06x}");
        }
    }

    #[test]
    fn planes_and_cells_round_trip() {
        for d in [0u32, 1, 5, 12, 21] {
            for c in [[0u32, 0, 0], [(1 << d) - 1, 0, (1 << d) / 2]] {
                assert_eq!(planes_cell(d, cell_planes(d, c)), c);
            }
        }
        assert_eq!(cell_planes(1, [0, 1, 0]), [-0.5, 0.5, -0.5]);
        // Child 7 is the lower corner.
        assert_eq!(child_cell([3, 3, 3], 7), [6, 6, 6]);
        assert_eq!(child_cell([3, 3, 3], 0), [7, 7, 7]);
        assert_eq!(octant_below(0, 3, [7, 0, 4]), 2);
    }

    /// Derived planes are the cell's planes bit for bit at every depth a tree
    /// can have: what lets nodes store no planes.
    #[test]
    fn child_planes_are_the_childs_cell_planes_exactly() {
        let mut seed = 7u64;
        let mut next = || {
            seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (seed >> 33) as u32
        };
        for d in 0..21u32 {
            assert_eq!(half_edge(d), 0.5f32.powi(d as i32 + 1));
            for _ in 0..2000 {
                let c = [next(), next(), next()].map(|v| if d == 0 { 0 } else { v % (1 << d) });
                let p = cell_planes(d, c);
                for slot in 0..8 {
                    let got = child_planes(p, d, slot).map(f32::to_bits);
                    assert_eq!(
                        got,
                        cell_planes(d + 1, child_cell(c, slot)).map(f32::to_bits),
                        "{d} {c:?} {slot}"
                    );
                }
            }
        }
        assert_eq!(child_planes([0.0; 3], 0, 7), [-0.5, -0.5, -0.5]);
        assert_eq!(child_planes([0.0; 3], 0, 0), [0.5, 0.5, 0.5]);
        assert_eq!(child_planes(child_planes([0.0; 3], 0, 4), 1, 1), [-0.25, 0.75, 0.25]);
    }

    #[test]
    fn octahedral_codes_decode_to_unit_normals_close_to_the_input() {
        let mut worst = 0.0f32;
        let mut sum = 0.0f64;
        let n = 200_000;
        let mut seed = 3u64;
        let mut f = || {
            seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (seed >> 40) as f32 / (1u64 << 24) as f32 * 2.0 - 1.0
        };
        for i in 0..n {
            let v = match i % 50 {
                0 => [Vec3::X, Vec3::Y, Vec3::Z, Vec3::NEG_X, Vec3::NEG_Y, Vec3::NEG_Z][(i / 50) % 6],
                _ => Vec3::new(f(), f(), f()),
            };
            if v.length() < 1e-3 {
                continue;
            }
            let v = v.normalize();
            let d = oct_decode(oct_encode(v));
            assert!((d.length() - 1.0).abs() < 1e-6);
            let angle = d.dot(v).clamp(-1.0, 1.0).acos().to_degrees();
            worst = worst.max(angle);
            sum += angle as f64;
        }
        // The 8+8-bit code: Cigolle et al. give about 0.3° mean, under 1° max.
        assert!(worst < 1.0, "worst {worst}°");
        assert!(sum / (n as f64) < 0.4, "mean {}°", sum / n as f64);
        // Axes are exact, and codes without a direction become +z.
        for a in [Vec3::X, Vec3::NEG_Y, Vec3::Z, Vec3::NEG_Z] {
            assert!(oct_decode(oct_encode(a)).dot(a) > 0.99999, "{a}");
        }
        assert_eq!(oct_decode(oct_encode(Vec3::ZERO)), oct_decode(oct_encode(Vec3::Z)));
        assert_eq!(oct_encode(Vec3::NAN), oct_encode(Vec3::Z));
        for code in 0..=u16::MAX {
            assert!(oct_decode(code).is_finite());
        }
    }
}
