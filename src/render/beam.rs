//! The beam pass: a conservative start distance for each block of primary
//! rays, so that their traversal skips the empty space in front of the model.
//!
//! Laine and Karras's beam optimisation ("Efficient Sparse Voxel Octrees",
//! 2010, their `Render.cu`; the thesis describes their traversal in 2.3.1)
//! casts a coarse ray per block corner and starts each pixel's ray at the
//! corners' smallest distance; corner rays can let geometry slip between them. This pass is conservative instead: it walks
//! the octree with the block's frustum and returns a distance that no point
//! of the model a ray of the block can hit is nearer than.
//!
//! **The bound.** The block's rays (pixel centres `x0..x1` × `y0..y1`) lie in
//! the pyramid at the eye spanned by the camera rays through the block's outer
//! pixel *edges* (half a pixel outside the outermost centres, a margin far
//! above the rays' float rounding). The walk descends from the root into the
//! existing children of every node whose box is not wholly outside one of the
//! pyramid's four side planes (a test that keeps some boxes the pyramid misses,
//! never drops one it meets), and stops at a *terminal* box: a leaf, a node at
//! the stop depth, a node whose children are not resident (the stand-in a ray
//! hits), a node small enough for the block (edge ≤ [`REFINE`] × its
//! distance × the block's angular width), or, with level of detail
//! (`--lod`), a node some ray of the block may stop at: edge ≤ the rays' cone
//! × the distance to the box's farthest point (a ray enters a box no farther
//! than that), widened by [`LOD_MARGIN`] for the rays' rounding. A ray's hit
//! lies in some leaf, stop-depth node, stand-in or node its level of detail
//! stops it at that the ray meets, and each of those is a terminal box or
//! inside one the pyramid meets; the bound is the least Euclidean distance from the
//! eye to such a box (boxes already no nearer than the best one are skipped).
//! A leaf shape (`--leaf plane|sphere`) lies inside its cube, so the bound
//! holds for it too. With no terminal box the block's rays all miss.
//!
//! **Why the hits keep their bits.** See [`crate::traverse::Traversal::trace_from`]:
//! a traversal started at segment parameter c instead of 0 returns the same
//! node and the same t bits when the point at c is outside every non-empty
//! node by more than the rounding of the ray's arithmetic, and before the hit.
//! The distance handed over is the bound pulled back by [`PULL_BACK`]
//! relative to the distance plus the root's size (floats carry about 1e-7 of
//! either), so every point a ray reaches before it is outside every terminal
//! box by far more than that rounding. Arithmetic here is in f64.

use super::Camera;
use crate::octree::NodeStore;
use crate::traverse::packet::Stack;
use glam::DVec3;
use wide::f64x4;

/// Relative pull-back of the bound, of (distance + root edge).
pub const PULL_BACK: f64 = 1e-4;

/// How much larger than the level of detail's own rule a box may be and
/// still end the walk: the rays decide in f32 on their voxel-space segments,
/// within a few ulps of this f64 rule.
pub const LOD_MARGIN: f64 = 1e-3;

/// A node is refined no further once its edge is at most this many times the
/// block's angular width at the node's distance. Finer walks cost more and
/// skip more: on the framed dragon (512×384, 16×8 blocks, callgrind, the
/// portable build) the frame's tracing took 388, 383 and 381 M instructions
/// at 0.5, 0.25 and 0.125, and 391 M at 0 (to the stop depth), against 423 M
/// without the beam (a first version of the walk); with this one, 0.0625
/// took 1.1 M more than 0.125.
pub const REFINE: f64 = 0.125;

/// The four inward side planes (normals through the eye) of the pyramid of a
/// block's rays, and its angular width (radians, the larger of the two).
#[derive(Clone, Copy, Debug)]
pub struct BlockFrustum {
    pub eye: DVec3,
    pub normals: [DVec3; 4],
    /// Per normal, the sum of its positive components.
    pub positive: [f64; 4],
    pub angle: f64,
    /// The normals' components and `positive`, one plane per lane, for
    /// [`BlockFrustum::may_touch`].
    lanes: [f64x4; 4],
}

impl BlockFrustum {
    /// The pyramid of the rays through pixel centres `x0..x1` × `y0..y1`
    /// (exclusive ends), bounded by the block's outer pixel edges.
    pub fn of_block(camera: &Camera, x0: u32, y0: u32, x1: u32, y1: u32) -> BlockFrustum {
        let (w, h) = (camera.width as f64, camera.height as f64);
        let t = camera.tan_half_fov() as f64;
        let aspect = camera.width as f32 as f64 / camera.height as f32 as f64;
        let sx = |x: u32| (2.0 * (x as f64 / w) - 1.0) * t * aspect;
        let sy = |y: u32| (1.0 - 2.0 * (y as f64 / h)) * t;
        let f = camera.forward().as_dvec3();
        let (r, u) = (camera.right().as_dvec3(), camera.true_up().as_dvec3());
        let dir = |sx: f64, sy: f64| f + sx * r + sy * u;
        let (l, rt, top, bot) = (sx(x0), sx(x1), sy(y0), sy(y1));
        // Corners counter-clockwise seen from the eye: cross products of
        // neighbours point inward.
        let c = [dir(l, bot), dir(rt, bot), dir(rt, top), dir(l, top)];
        let centre = dir(0.5 * (l + rt), 0.5 * (top + bot));
        let normals = [0, 1, 2, 3].map(|i| {
            let n = c[i].cross(c[(i + 1) % 4]);
            // Orientation from the centre ray, whatever the handedness.
            if n.dot(centre) < 0.0 {
                -n
            } else {
                n
            }
        });
        let angle = (c[0].angle_between(c[2])).max(c[1].angle_between(c[3]));
        let positive = normals.map(|n| n.max(DVec3::ZERO).element_sum());
        let lanes = [
            f64x4::new(normals.map(|n| n.x)),
            f64x4::new(normals.map(|n| n.y)),
            f64x4::new(normals.map(|n| n.z)),
            f64x4::new(positive),
        ];
        BlockFrustum { eye: camera.eye.as_dvec3(), normals, positive, angle, lanes }
    }

    /// False only when the box `[lo, lo + size]³` lies wholly outside one side
    /// plane (so the pyramid does not meet it): its corner furthest along the
    /// plane's normal n is lo + size·(n_k > 0), so n·(that − eye) is
    /// n·(lo − eye) + size·Σ max(n_k, 0).
    ///
    /// The four planes are the four lanes of one vector expression, with
    /// the operations of `n.dot(rel) + size * positive` in their order.
    #[inline]
    pub fn may_touch(&self, lo: DVec3, size: f64) -> bool {
        let rel = lo - self.eye;
        let [nx, ny, nz, positive] = self.lanes;
        let s = f64x4::splat;
        let v = nx * s(rel.x) + ny * s(rel.y) + nz * s(rel.z) + s(size) * positive;
        v.simd_ge(f64x4::ZERO).all()
    }
}

/// Whether a ray of cone `lod_cone` from `eye` may stop at the box
/// `[lo, lo + size]³` by its level of detail: edge ≤ cone × the distance to
/// the box's farthest point, with [`LOD_MARGIN`].
#[inline]
fn lod_stops(lod_cone: f64, eye: DVec3, lo: DVec3, size: f64) -> bool {
    let far = (lo - eye).abs().max((lo + DVec3::splat(size) - eye).abs()).length();
    size <= lod_cone * (1.0 + LOD_MARGIN) * far
}

/// Euclidean distance from `p` to the box `[lo, lo + size]³` (0 inside).
#[inline]
pub fn box_distance(p: DVec3, lo: DVec3, size: f64) -> f64 {
    let hi = lo + DVec3::splat(size);
    let d = (lo - p).max(p - hi).max(DVec3::ZERO);
    d.length()
}

/// The least distance from the eye to a terminal box the block's pyramid
/// meets (module doc): no ray of the block hits anything nearer. +∞ when it
/// meets none (every ray of the block misses), 0 with the eye in such a box.
/// `lod_cone` is the rays' level of detail ([`crate::traverse::RayPacket::lod`]),
/// 0 for none.
pub fn block_bound<S: NodeStore + ?Sized>(
    store: &S,
    frustum: &BlockFrustum,
    stop_depth: u32,
    lod_cone: f64,
) -> f64 {
    if store.is_empty() {
        return f64::INFINITY;
    }
    let cube = store.root_cube();
    let root_lo = cube.min.as_dvec3();
    let root_size = cube.size as f64;
    let eye = frustum.eye;
    let k = REFINE * frustum.angle;
    let k2 = k * k;
    // Squared distances throughout: no square root per node.
    let mut best2 = f64::INFINITY;
    // Boxes the pyramid may meet, with their squared distances: (node,
    // depth, corner, distance²); a node replaces itself by at most 8 children.
    let mut stack: Stack<(u32, u32, DVec3, f64), { 8 * 24 }> = Stack::new();
    if frustum.may_touch(root_lo, root_size) {
        stack.push((0, 0, root_lo, dist2_of_box(eye, root_lo, root_size)));
    }
    while let Some((node, depth, lo, dist2)) = stack.pop() {
        // `best2` may have shrunk since the push.
        if dist2 >= best2 {
            continue;
        }
        let size = root_size * f64::from_bits(((1023 - depth as i64) as u64) << 52);
        // At the stop depth the node is not read: the traversal takes it as a leaf.
        let refined = size * size <= k2 * dist2 || (lod_cone > 0.0 && lod_stops(lod_cone, eye, lo, size));
        let tn = (depth < stop_depth && !refined).then(|| store.node(node));
        let tn = match tn {
            Some(tn) if !tn.is_leaf() && store.children_resident(tn.first_child) => tn,
            _ => {
                best2 = dist2;
                if best2 == 0.0 {
                    break;
                }
                continue;
            }
        };
        let half = 0.5 * size;
        let mid = lo + DVec3::splat(half);
        // The eye's side of each centre plane, as child-index bits (set =
        // below): child `code` is the nearest, and pushing the others first,
        // roughly far to near, lets the near ones tighten `best2` early.
        let code =
            ((eye.x < mid.x) as usize) << 2 | ((eye.y < mid.y) as usize) << 1 | (eye.z < mid.z) as usize;
        let children = Children::of(frustum, lo, half);
        let keep = tn.child_mask & children.touched & children.nearer_than(best2);
        for i in (0..8).rev() {
            let slot = i ^ code;
            if keep & (1 << slot) != 0 {
                stack.push((tn.child(slot), depth + 1, children.corner(slot), children.dist2(slot)));
            }
        }
    }
    best2.sqrt()
}

/// Squared Euclidean distance from `eye` to the box `[lo, lo + size]³`.
#[inline(always)]
fn dist2_of_box(eye: DVec3, lo: DVec3, size: f64) -> f64 {
    (lo - eye).max(eye - (lo + DVec3::splat(size))).max(DVec3::ZERO).length_squared()
}

/// A node's eight children (by slot) for the walk: their corners, squared
/// distances from the eye and whether the pyramid may meet them, four slots
/// per f64x4 with each lane's operations those of [`BlockFrustum::may_touch`]
/// and glam's `DVec3` arithmetic of one child in the same order, so the walk
/// is the one a child at a time made, at a third of the instructions.
struct Children {
    /// The children's squared distances from the eye, four slots per vector.
    dist2: [f64x4; 2],
    /// Bit per slot: the pyramid may meet the child.
    touched: u8,
    /// The node's corner and half edge, for [`Children::corner`].
    lo: DVec3,
    half: f64,
}

impl Children {
    #[inline(always)]
    fn of(frustum: &BlockFrustum, lo: DVec3, half: f64) -> Children {
        let s = f64x4::splat;
        let (h, zero) = (half, 0.0);
        // A set index bit is the lower half (geom's convention): slot bit 4
        // is x, 2 is y, 1 is z; slots 0–3 in the first vector.
        let x = [s(lo.x) + s(h), s(lo.x) + s(zero)];
        let y = [s(lo.y) + f64x4::new([h, h, zero, zero]); 2];
        let z = [s(lo.z) + f64x4::new([h, zero, h, zero]); 2];
        let eye = frustum.eye;
        let [nx, ny, nz, positive] = frustum.lanes.map(|v| v.to_array());
        let mut dist2 = [f64x4::ZERO; 2];
        let mut touched = 0u8;
        for v in 0..2 {
            let (rx, ry, rz) = (x[v] - s(eye.x), y[v] - s(eye.y), z[v] - s(eye.z));
            // glam's max, `if a > b { a } else { b }`, lane by lane.
            let max = |a: f64x4, b: f64x4| a.simd_gt(b).select(a, b);
            let gap = |r: f64x4, c: f64x4, e: f64| max(max(r, s(e) - (c + s(half))), f64x4::ZERO);
            let (gx, gy, gz) = (gap(rx, x[v], eye.x), gap(ry, y[v], eye.y), gap(rz, z[v], eye.z));
            let d2 = gx * gx + gy * gy + gz * gz;
            dist2[v] = d2;
            let mut all = f64x4::splat(f64::from_bits(u64::MAX));
            for i in 0..4 {
                let side = s(nx[i]) * rx + s(ny[i]) * ry + s(nz[i]) * rz + s(half) * s(positive[i]);
                all &= side.simd_ge(f64x4::ZERO);
            }
            touched |= (all.to_bitmask() as u8) << (4 * v);
        }
        Children { dist2, touched, lo, half }
    }

    /// Bit per slot: the child is nearer than `best2`.
    #[inline(always)]
    fn nearer_than(&self, best2: f64) -> u8 {
        // Lane by lane the `<` of each slot's f64 (false for NaN, as `<`).
        let best = f64x4::splat(best2);
        let [a, b] = self.dist2.map(|d| d.simd_lt(best).to_bitmask() as u8);
        a | b << 4
    }

    /// The child's squared distance from the eye: one load from the vectors.
    #[inline(always)]
    fn dist2(&self, slot: usize) -> f64 {
        bytemuck::cast_ref::<[f64x4; 2], [f64; 8]>(&self.dist2)[slot]
    }

    /// The child's corner: the lanes' sums of [`Children::of`] in scalar
    /// form (on each axis lo + half for the upper child, whose slot bit is
    /// clear, and lo + 0 for the lower), cheaper than reading the lane out
    /// of its vector.
    #[inline(always)]
    fn corner(&self, slot: usize) -> DVec3 {
        let (lo, h) = (self.lo, self.half);
        let off = |bit: usize| if slot & bit != 0 { 0.0 } else { h };
        DVec3::new(lo.x + off(4), lo.y + off(2), lo.z + off(1))
    }
}

/// The start distance handed to the traversal for a block: the bound pulled
/// back (module doc); 0 (no skip) where that leaves nothing, +∞ for a block
/// whose rays all miss.
pub fn start_distance(bound: f64, root_size: f32) -> f32 {
    if bound == f64::INFINITY {
        return f32::INFINITY;
    }
    let near = bound - PULL_BACK * (bound + root_size as f64);
    if near > 0.0 {
        // Rounded down, so the f32 is no further than the f64.
        let f = near as f32;
        if f as f64 > near {
            f32::from_bits(f.to_bits() - 1)
        } else {
            f
        }
    } else {
        0.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::octree::Octree;
    use crate::render::{trace_frame, Frame, Targets};
    use crate::traverse::testing::*;
    use crate::traverse::{scalar::Scalar, trace_one, Algo, Leaf};
    use glam::Vec3;

    /// The eight-slot vector form gives each child's corner, distance and
    /// side-plane test exactly as one child's DVec3 arithmetic does.
    #[test]
    fn children_in_vectors_are_the_one_child_arithmetic_bit_for_bit() {
        let mut rng = Rng(31);
        let mut f = |scale: f64| (rng.below(2001) as f64 - 1000.0) * scale;
        let mut seen = [0u32; 2];
        for _ in 0..2000 {
            let eye = Vec3::new(f(1e-3) as f32, f(1e-3) as f32, f(1e-3) as f32);
            let target = eye + Vec3::new(f(1e-3) as f32, f(1e-3) as f32, 1.0 + f(1e-3) as f32);
            let cam = Camera::new(eye, target, Vec3::Y, 40.0, 64, 48);
            let frustum = BlockFrustum::of_block(&cam, 16, 8, 32, 16);
            let half = 2f64.powi(-(f(0.01).abs() as i32));
            // Near the block's rays, so that both outcomes are common.
            let ahead = (target - eye).as_dvec3() * (0.5 + f(1e-3).abs());
            let lo = eye.as_dvec3() + ahead + DVec3::new(f(1e-4), f(1e-4), f(1e-4)) - DVec3::splat(half);
            let children = Children::of(&frustum, lo, half);
            for slot in 0..8 {
                let off = |bit: usize| if slot & bit != 0 { 0.0 } else { half };
                let clo = lo + DVec3::new(off(4), off(2), off(1));
                assert_eq!(
                    children.corner(slot).to_array().map(f64::to_bits),
                    clo.to_array().map(f64::to_bits)
                );
                assert_eq!(children.dist2(slot).to_bits(), dist2_of_box(frustum.eye, clo, half).to_bits());
                let scalar = (0..4)
                    .all(|i| frustum.normals[i].dot(clo - frustum.eye) + half * frustum.positive[i] >= 0.0);
                assert_eq!(children.touched >> slot & 1 != 0, scalar, "slot {slot}");
                seen[scalar as usize] += 1;
            }
            // The vector `nearer_than` is each slot's `<`, at a slot's own
            // distance (a tie), around it and at the extremes.
            for best2 in (0..8)
                .flat_map(|s| [1.0, 1.5, 0.5].map(|f| children.dist2(s) * f))
                .chain([0.0, f64::INFINITY])
            {
                let want = (0..8).fold(0u8, |m, slot| m | ((children.dist2(slot) < best2) as u8) << slot);
                assert_eq!(children.nearer_than(best2), want, "best² {best2}");
            }
        }
        assert!(seen[0] > 1000 && seen[1] > 1000, "both outcomes: {seen:?}");
    }

    /// Every box a ray can stop in: the stop-depth nodes and shallower leaves.
    fn terminal_boxes(t: &Octree, stop: u32) -> Vec<(DVec3, f64)> {
        let mut out = Vec::new();
        let mut todo = vec![(0u32, 0u32, t.root.min.as_dvec3())];
        while let Some((node, depth, lo)) = todo.pop() {
            let size = t.root.size as f64 / (1u64 << depth) as f64;
            let tn = t.nodes[node as usize];
            if depth >= stop || tn.is_leaf() {
                out.push((lo, size));
                continue;
            }
            for slot in 0..8 {
                if tn.has_child(slot) {
                    let off = |bit: usize| if slot & bit != 0 { 0.0 } else { 0.5 * size };
                    todo.push((tn.child(slot), depth + 1, lo + DVec3::new(off(4), off(2), off(1))));
                }
            }
        }
        out
    }

    fn random_camera(rng: &mut Rng, root: &crate::geom::RootCube, inside: bool, w: u32, h: u32) -> Camera {
        let point = |rng: &mut Rng| root.min + Vec3::new(rng.f32(), rng.f32(), rng.f32()) * root.size;
        let eye =
            if inside { point(rng) } else { root.center() + rng.dir() * root.size * (0.8 + 3.0 * rng.f32()) };
        Camera::new(eye, point(rng), Vec3::Y, 10.0 + 120.0 * rng.f32(), w, h)
    }

    /// The bound's claim, checked directly: no point of a stop-depth node or
    /// leaf inside the block's pyramid is nearer the eye, and no pixel ray of
    /// the block hits nearer than the start distance (scalar traversal).
    #[test]
    fn no_point_of_the_model_a_block_sees_is_nearer_than_its_bound() {
        let mut rng = Rng(41);
        let (mut useful, mut empty) = (0, 0);
        for i in 0..80 {
            let root = random_root(&mut rng);
            let levels = 2 + rng.below(5) as u32;
            let (blocks, block) = (3 + rng.below(10) as usize, 1 + rng.below(2) as u32);
            let t = random_tree(&mut rng, root, levels, blocks, block);
            let stop = if rng.below(3) == 0 { rng.below(levels as u64 + 1) as u32 } else { levels };
            let cam = random_camera(&mut rng, &root, i % 4 == 0, 64, 48);
            if !cam.is_valid() {
                continue;
            }
            let boxes = terminal_boxes(&t, stop);
            for _ in 0..16 {
                let (x0, y0) = (rng.below(64) as u32, rng.below(48) as u32);
                let (x1, y1) = (x0 + 1 + rng.below(16) as u32, y0 + 1 + rng.below(8) as u32);
                let (x1, y1) = (x1.min(64), y1.min(48));
                let f = BlockFrustum::of_block(&cam, x0, y0, x1, y1);
                let bound = block_bound(&t, &f, stop, 0.0);
                if bound.is_finite() && bound > 0.0 {
                    useful += 1;
                }
                if bound.is_infinite() {
                    empty += 1;
                }
                let inside = |p: DVec3| f.normals.iter().all(|n| n.dot(p - f.eye) >= 0.0);
                for &(lo, size) in &boxes {
                    for _ in 0..24 {
                        let u = DVec3::new(rng.f32() as f64, rng.f32() as f64, rng.f32() as f64);
                        // Corners and faces too, where a box is nearest.
                        let u = u.map(|c| {
                            if c < 0.2 {
                                0.0
                            } else if c > 0.8 {
                                1.0
                            } else {
                                c
                            }
                        });
                        let p = lo + u * size;
                        if inside(p) {
                            let d = (p - f.eye).length();
                            assert!(d >= bound * (1.0 - 1e-12), "point at {d} nearer than the bound {bound}");
                        }
                    }
                }
                let near = start_distance(bound, root.size);
                for y in y0..y1 {
                    for x in x0..x1 {
                        let hit = trace_one::<Scalar, _>(&t, cam.eye, cam.ray_dir(x, y), stop);
                        assert!(
                            !hit.is_hit() || hit.t >= near,
                            "pixel ({x}, {y}) hits at {} before {near}",
                            hit.t
                        );
                    }
                }
            }
        }
        assert!(useful > 150 && empty > 50, "only {useful} useful and {empty} empty bounds");
    }

    /// Frames with the beam equal frames without it bit for bit, for every
    /// traversal and leaf shape, on trees with shallow leaves, stand-ins for
    /// non-resident children and random plane-leaf slabs, stop depths below
    /// the tree's, and eyes outside and inside the root cube.
    #[test]
    fn beam_frames_equal_plain_frames_on_random_partial_trees() {
        let mut rng = Rng(43);
        let mut skipped = 0usize;
        for i in 0..24 {
            let root = random_root(&mut rng);
            let levels = 2 + rng.below(6) as u32;
            let mut p = mangled_tree(&mut rng, root, levels);
            p.tree = with_random_slabs(&mut rng, p.tree);
            let stop = if i % 3 == 0 { rng.below(levels as u64 + 1) as u32 } else { levels };
            let cam = random_camera(&mut rng, &root, i % 4 == 0, 48, 32);
            if !cam.is_valid() {
                continue;
            }
            // Half the trees with level of detail, from a tenth of a pixel to 8.
            let lod = if i % 2 == 1 { 0.1 + 8.0 * rng.f32() } else { 0.0 };
            for &algo in Algo::ALL {
                for &leaf in Leaf::ALL {
                    let (mut on, mut off) = (Frame::default(), Frame::default());
                    let targets = Targets { leaf, cost: true, lod, ..Targets::default() };
                    trace_frame(algo, &p, &cam, stop, Targets { beam: true, ..targets }, &mut on);
                    trace_frame(algo, &p, &cam, stop, Targets { beam: false, ..targets }, &mut off);
                    assert_eq!(on.index, off.index, "tree {i}, {}, {}", algo.name(), leaf.name());
                    let bits = |f: &Frame| f.depth.iter().map(|d| d.to_bits()).collect::<Vec<_>>();
                    assert_eq!(bits(&on), bits(&off), "tree {i}, {}, {}", algo.name(), leaf.name());
                    skipped += off.lanes.active_lanes.saturating_sub(on.lanes.active_lanes) as usize;
                }
            }
        }
        assert!(skipped > 1000, "the beam skipped only {skipped} lane visits");
    }

    /// A page store streamed under a small budget (a third of the pages), its
    /// non-resident children stand-ins: beam frames equal plain ones.
    #[test]
    #[cfg_attr(miri, ignore = "a loader thread and rayon")]
    fn beam_frames_equal_plain_frames_on_a_streamed_store() {
        use crate::store::loader::{Loader, Request};
        use crate::store::stream::Streamer;
        use crate::store::{file, pages::page_bytes};
        let dir = tempfile::tempdir().unwrap();
        let root = crate::geom::RootCube { min: Vec3::splat(-1.0), size: 2.0 };
        let t = random_tree(&mut Rng(47), root, 8, 80, 4);
        let p = dir.path().join("s.svo");
        file::write(&t, &p, 32).unwrap();
        let streamer = Streamer::start(Loader::open(&p, Some(60 * page_bytes(32))).unwrap());
        let mut rng = Rng(48);
        let mut stand_ins = 0;
        for i in 0..6 {
            let cam = random_camera(&mut rng, &root, i % 3 == 0, 64, 48);
            streamer.request(Request { eye: cam.eye, frustum: Some(cam.frustum_planes()), depth: 8 });
            let t0 = std::time::Instant::now();
            std::thread::sleep(std::time::Duration::from_millis(2));
            while !(streamer.idle() && streamer.pending() == 0) {
                assert!(t0.elapsed().as_secs() < 30, "the loader finishes");
                std::thread::sleep(std::time::Duration::from_millis(1));
            }
            let snap = streamer.snapshot();
            for &algo in Algo::ALL {
                let (mut on, mut off) = (Frame::default(), Frame::default());
                trace_frame(algo, &*snap, &cam, 8, Targets { beam: true, ..Targets::default() }, &mut on);
                trace_frame(algo, &*snap, &cam, 8, Targets { beam: false, ..Targets::default() }, &mut off);
                assert_eq!(on.index, off.index, "view {i}, {}", algo.name());
                let bits = |f: &Frame| f.depth.iter().map(|d| d.to_bits()).collect::<Vec<_>>();
                assert_eq!(bits(&on), bits(&off), "view {i}, {}", algo.name());
                if algo == Algo::Scalar {
                    let full = Frame::default();
                    let mut full = full;
                    trace_frame(algo, &t, &cam, 8, Targets::default(), &mut full);
                    stand_ins += full.index.iter().zip(&off.index).filter(|(a, b)| a != b).count();
                }
            }
        }
        assert!(stand_ins > 0, "the budget left every child resident");
    }

    /// Blocks the beam finds nothing in are written as missed without their
    /// packets being cast: a view with the model in one corner equals the
    /// plain frame, and a view away from it misses everywhere, both traced
    /// over a frame that held hits, so every pixel is written.
    #[test]
    fn blocks_the_beam_finds_empty_are_written_as_misses() {
        let root = crate::geom::RootCube { min: Vec3::splat(-1.0), size: 2.0 };
        let t = random_tree(&mut Rng(53), root, 6, 80, 4);
        let framed = Camera::framing(&root, 96, 64);
        let corner = Camera::new(framed.eye, framed.target + Vec3::new(2.5, 1.5, 0.0), Vec3::Y, 40.0, 96, 64);
        let away = Camera::new(framed.eye, framed.eye * 2.0, Vec3::Y, 40.0, 96, 64);
        for &algo in Algo::ALL {
            let targets = Targets { cost: true, ..Targets::default() };
            let mut on = Frame::default();
            trace_frame(algo, &t, &framed, 6, targets, &mut on);
            assert!(on.hit_pixels() > 1000, "{}: {} hit pixels", algo.name(), on.hit_pixels());
            trace_frame(algo, &t, &corner, 6, targets, &mut on);
            let mut off = Frame::default();
            trace_frame(algo, &t, &corner, 6, Targets { beam: false, ..targets }, &mut off);
            let hits = off.hit_pixels();
            assert!(hits > 0 && hits < off.index.len() / 2, "{}: {hits} hit pixels", algo.name());
            assert_eq!(on.index, off.index, "{}", algo.name());
            let bits = |f: &Frame| f.depth.iter().map(|d| d.to_bits()).collect::<Vec<_>>();
            assert_eq!(bits(&on), bits(&off), "{}", algo.name());
            trace_frame(algo, &t, &away, 6, targets, &mut on);
            assert!(on.index.iter().all(|&i| i == crate::traverse::Hit::MISS_NODE), "{}", algo.name());
            assert!(on.depth.iter().all(|&d| d == f32::INFINITY), "{}", algo.name());
            assert!(on.cost.iter().all(|&c| c == 0), "{}", algo.name());
        }
    }

    #[test]
    fn start_distance_pulls_back_and_rounds_down() {
        assert_eq!(start_distance(f64::INFINITY, 1.0), f32::INFINITY);
        assert_eq!(start_distance(0.0, 1.0), 0.0);
        assert_eq!(start_distance(1e-5, 1.0), 0.0);
        for b in [0.1f64, 0.3, 1.0, 7.77, 1e6] {
            let s = start_distance(b, 2.0) as f64;
            assert!(s < b && s >= b - 2.0 * PULL_BACK * (b + 2.0), "{b} -> {s}");
        }
    }
}
