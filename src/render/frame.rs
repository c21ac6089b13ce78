//! The traced frame: per pixel the hit node's index and its depth, the thesis's
//! two render targets, filled tile by tile over rayon.

use super::beam::{block_bound, start_distance, BlockFrustum};
use super::Camera;
use crate::octree::NodeStore;
use crate::traverse::{
    Algo, AlgoVisitor, Counters, Hit, LaneCounters, Leaf, LeafShape, LeafVisitor, NoCounters, RayPacket,
    Traversal,
};
use rayon::prelude::*;

/// Which render targets a frame fills, and the leaf shape whose hits fill
/// them. The index buffer is always written (the shader reads it); the depth
/// buffer only when something consumes it, so a frame whose depth nobody reads
/// pays nothing for it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Targets {
    pub depth: bool,
    /// Per-pixel node-visit counts (the traversal-cost view, lane statistics).
    pub cost: bool,
    /// What a ray hits in a leaf (`--leaf`); the depth is that hit's.
    pub leaf: Leaf,
    /// Level of detail per pixel (`--lod`): a ray stops at the first node no
    /// larger than `lod` × its pixel's footprint where it enters the node
    /// (the camera's cone, [`Camera::pixel_footprint`]); 0 turns it off.
    pub lod: f32,
    /// Start each block's rays at the beam pass's conservative distance
    /// ([`super::beam`]); the same targets either way, bit for bit.
    pub beam: bool,
}

impl Default for Targets {
    fn default() -> Self {
        Targets { depth: true, cost: false, leaf: Leaf::Cube, lod: 0.0, beam: true }
    }
}

impl Targets {
    /// The primary rays' cone ([`RayPacket::lod`]) for `camera`: the factor
    /// times the pixel's footprint at unit distance.
    pub fn lod_cone(&self, camera: &Camera) -> f32 {
        if self.lod > 0.0 {
            self.lod * camera.pixel_footprint(1.0)
        } else {
            0.0
        }
    }
}

/// Render targets of one frame, rows top to bottom.
#[derive(Clone, Debug, Default)]
pub struct Frame {
    pub width: u32,
    pub height: u32,
    /// Node index per pixel; [`Hit::MISS_NODE`] for a miss.
    pub index: Vec<u32>,
    /// Distance from the eye to where the ray enters the node (or hits the
    /// leaf's shape, [`Targets::leaf`]); +∞ for a miss.
    /// Empty when the frame was traced without a depth target.
    pub depth: Vec<f32>,
    /// Node visits per pixel; empty unless requested.
    pub cost: Vec<u32>,
    /// Packet-level counters summed over the frame (with `cost`).
    pub lanes: LaneCounters,
}

impl Frame {
    pub fn hit_pixels(&self) -> usize {
        self.index.iter().filter(|&&i| i != Hit::MISS_NODE).count()
    }
}

/// Pixel rows per rayon work item: a band of 4×2 blocks, and the rows of a
/// beam block. 16 rows rather than 8 halve the beam walks for starts a
/// little farther from the surface: on the framed dragon at 10 levels,
/// 1024×768 (callgrind, x86-64-v3 build, one frame), the beam pass took
/// 31.4 M instructions against 59.5 M and the traversal 518.9 M against
/// 504.1 M, 1.8 % fewer in all; side by side (one thread each, 6 rounds)
/// 0.964× and 0.973× the time framed, 0.943× in the close-up, 0.979× with
/// plane leaves, 0.962× for the 12-level dragon with `--lod`. 4 rows took
/// 1.091× the time, 32 rows 1.006× that of 16.
const TILE_ROWS: u32 = 16;

/// Pixel columns of a beam block (its rows are the band's). On the framed
/// dragon (callgrind, 512×384, 8-row bands) 16 took fewer instructions than
/// 8 or 32: 388 M against 393 M for 8 (refinement 0.5), 381 M against 383 M
/// for 32 (refinement 0.125); with 16-row bands, 32 took 1.015× the time.
const BEAM_COLS: u32 = 16;

/// Traces every pixel of `camera` with the traversal `algo` names, filling the
/// render targets `targets` asks for (thesis 4.2): the runtime-chosen entry
/// point, so that callers need not be generic over the traversal.
pub fn trace_frame<S: NodeStore + ?Sized>(
    algo: Algo,
    store: &S,
    camera: &Camera,
    stop_depth: u32,
    targets: Targets,
    frame: &mut Frame,
) {
    algo.dispatch(TraceFrame { store, camera, stop_depth, targets, frame })
}

/// How long the timing commands (`render --frames`, `bench`, `accuracy`)
/// trace untimed frames before the timed ones, by default.
///
/// On the 2-core machine the figures come from, the first frames traced on
/// two threads take up to twice the steady time for about the first 0.3 s of
/// work (the dragon at 8 levels, framed: 44–54 ms, then 26–27), whether or
/// not the cores were busy in another process just before; on one thread
/// they do not. 0.2 s of warm-up frames did not always remove it, 0.5 s did
/// (4 runs of 4), and a 0.5 s pause after the warm-up brought a little of it
/// back. A viewer's frames, and the thesis's and Embree's figures, are
/// steady-state ones.
pub const WARM_UP_S: f64 = 0.5;

/// Calls `frame` (an untimed frame) until `seconds` have passed (never for
/// 0), so that frames timed next are steady-state ones ([`WARM_UP_S`]);
/// returns how many it traced.
pub fn warm_up(seconds: f64, mut frame: impl FnMut()) -> usize {
    let t = std::time::Instant::now();
    let mut n = 0;
    while t.elapsed().as_secs_f64() < seconds {
        frame();
        n += 1;
    }
    n
}

/// [`trace_frame`] `frames` times, returning each frame's wall-clock time in
/// milliseconds (the tracing only, not the shading).
pub fn time_frames<S: NodeStore + ?Sized>(
    algo: Algo,
    store: &S,
    camera: &Camera,
    stop_depth: u32,
    targets: Targets,
    frame: &mut Frame,
    frames: usize,
) -> Vec<f64> {
    (0..frames)
        .map(|_| {
            let t = std::time::Instant::now();
            trace_frame(algo, store, camera, stop_depth, targets, frame);
            t.elapsed().as_secs_f64() * 1e3
        })
        .collect()
}

/// One frame's tracing with the traversal [`Algo::dispatch`] picks, so the
/// tile loop is monomorphised once per traversal.
struct TraceFrame<'a, S: NodeStore + ?Sized> {
    store: &'a S,
    camera: &'a Camera,
    stop_depth: u32,
    targets: Targets,
    frame: &'a mut Frame,
}

impl<S: NodeStore + ?Sized> AlgoVisitor for TraceFrame<'_, S> {
    type Output = ();
    fn visit<T: Traversal>(self) {
        trace_frame_with::<T, S>(self.store, self.camera, self.stop_depth, self.targets, self.frame)
    }
}

/// The frame of traversal `T` with the leaf shape [`Leaf::dispatch`] picks.
struct TraceShaped<'a, T, S: NodeStore + ?Sized> {
    frame: TraceFrame<'a, S>,
    traversal: std::marker::PhantomData<T>,
}

impl<T: Traversal, S: NodeStore + ?Sized> LeafVisitor for TraceShaped<'_, T, S> {
    type Output = ();
    fn visit<L: LeafShape>(self) {
        let f = self.frame;
        trace_frame_shaped::<T, L, S>(f.store, f.camera, f.stop_depth, f.targets, f.frame)
    }
}

/// Traces every pixel of `camera` with traversal `T`, filling the index target
/// and the targets `targets` asks for, with the leaf shape it names.
pub fn trace_frame_with<T: Traversal, S: NodeStore + ?Sized>(
    store: &S,
    camera: &Camera,
    stop_depth: u32,
    targets: Targets,
    frame: &mut Frame,
) {
    let f = TraceFrame { store, camera, stop_depth, targets, frame };
    targets.leaf.dispatch(TraceShaped::<T, S> { frame: f, traversal: std::marker::PhantomData })
}

/// [`trace_frame_with`] with the leaf shape `L` (`targets.leaf` is not read).
pub fn trace_frame_shaped<T: Traversal, L: LeafShape, S: NodeStore + ?Sized>(
    store: &S,
    camera: &Camera,
    stop_depth: u32,
    targets: Targets,
    frame: &mut Frame,
) {
    let (w, h) = (camera.width, camera.height);
    let n = (w * h) as usize;
    frame.width = w;
    frame.height = h;
    frame.index.resize(n, 0);
    frame.depth.resize(if targets.depth { n } else { 0 }, 0.0);
    frame.cost.resize(if targets.cost { n } else { 0 }, 0);
    let tile = (w * TILE_ROWS) as usize;
    let lod = targets.lod_cone(camera);
    let depth_chunks: Box<dyn Iterator<Item = &mut [f32]> + Send> = if targets.depth {
        Box::new(frame.depth.chunks_mut(tile))
    } else {
        Box::new(std::iter::repeat_with(|| &mut [][..]))
    };
    let cost_chunks: Box<dyn Iterator<Item = &mut [u32]> + Send> = if targets.cost {
        Box::new(frame.cost.chunks_mut(tile))
    } else {
        Box::new(std::iter::repeat_with(|| &mut [][..]))
    };
    type TileTargets<'a> = (&'a mut [u32], (&'a mut [f32], &'a mut [u32]));
    let work: Vec<(usize, TileTargets)> =
        frame.index.chunks_mut(tile).zip(depth_chunks.zip(cost_chunks)).enumerate().collect();
    let lanes = work
        .into_par_iter()
        .map(|(ti, (index, (depth, cost)))| {
            let y0 = ti as u32 * TILE_ROWS;
            let stop = (stop_depth, lod);
            if targets.cost {
                let mut c = LaneCounters::default();
                trace_tile::<T, L, S, _>(store, camera, stop, targets.beam, y0, index, depth, cost, &mut c);
                c
            } else {
                let nc = &mut NoCounters;
                trace_tile::<T, L, S, _>(store, camera, stop, targets.beam, y0, index, depth, cost, nc);
                LaneCounters::default()
            }
        })
        .reduce(LaneCounters::default, |mut a, b| {
            a.add(&b);
            a
        });
    frame.lanes = lanes;
}

/// A counter that also records per-pixel visits for one packet (of eight
/// rays or sixteen), for the cost view. Frames without one cast with their
/// counters alone, so their visit loops test nothing for it.
struct PixelCounters<'a, C: Counters> {
    inner: &'a mut C,
    lanes: [u32; 16],
    /// [`Counters::shift_lanes`]'s, applied here and not passed on.
    shift: u32,
}
impl<C: Counters> Counters for PixelCounters<'_, C> {
    #[inline(always)]
    fn visit(&mut self, depth: u32, lanes: u16) {
        let lanes = lanes << self.shift;
        self.inner.visit(depth, lanes);
        for (k, c) in self.lanes.iter_mut().enumerate() {
            *c += ((lanes >> k) & 1) as u32;
        }
    }
    #[inline(always)]
    fn in_place(&mut self, depth: u32, lanes: u16) {
        self.inner.in_place(depth, lanes << self.shift);
    }
    #[inline(always)]
    fn split(&mut self) {
        self.inner.split();
    }
    #[inline(always)]
    fn shift_lanes(&mut self, shift: u32) {
        self.shift = shift;
    }
}

/// A frame's counters, and the counters each of its packets is cast with:
/// itself for a frame without the cost view ([`NoCounters`]), and
/// [`PixelCounters`] over it for one with it ([`LaneCounters`]). Each frame
/// counter type then has one packet counter type, so every traversal is
/// compiled twice per leaf shape and store (counted and not) rather than
/// four times: a per-pixel count never wraps [`NoCounters`], and
/// [`LaneCounters`] never counts without one.
trait FrameCounters: Counters {
    type Packet<'a>: Counters
    where
        Self: 'a;
    fn packet(&mut self) -> Self::Packet<'_>;
    /// Per lane, the visits `packet` counted (empty without the cost view).
    fn pixel_visits<'a>(packet: &'a Self::Packet<'_>) -> &'a [u32];
}

impl FrameCounters for NoCounters {
    type Packet<'a> = NoCounters;
    #[inline(always)]
    fn packet(&mut self) -> NoCounters {
        NoCounters
    }
    #[inline(always)]
    fn pixel_visits(_: &NoCounters) -> &[u32] {
        &[]
    }
}

impl FrameCounters for LaneCounters {
    type Packet<'a> = PixelCounters<'a, LaneCounters>;
    #[inline(always)]
    fn packet(&mut self) -> PixelCounters<'_, LaneCounters> {
        PixelCounters { inner: self, lanes: [0; 16], shift: 0 }
    }
    #[inline(always)]
    fn pixel_visits<'a>(packet: &'a PixelCounters<'_, LaneCounters>) -> &'a [u32] {
        &packet.lanes
    }
}

#[allow(clippy::too_many_arguments)]
fn trace_tile<T: Traversal, L: LeafShape, S: NodeStore + ?Sized, C: FrameCounters>(
    store: &S,
    camera: &Camera,
    (stop_depth, lod): (u32, f32),
    beam: bool,
    y0: u32,
    index: &mut [u32],
    depth: &mut [f32],
    cost: &mut [u32],
    counters: &mut C,
) {
    let w = camera.width;
    let rows = (index.len() as u32) / w;
    let root_size = store.root_cube().size;
    for block_x in (0..w).step_by(BEAM_COLS as usize) {
        let block_x1 = (block_x + BEAM_COLS).min(w);
        let near = if beam {
            let frustum = BlockFrustum::of_block(camera, block_x, y0, block_x1, y0 + rows);
            start_distance(block_bound(store, &frustum, stop_depth, lod as f64), root_size)
        } else {
            0.0
        };
        if near == f32::INFINITY {
            // The beam pass found nothing the block's rays can hit, so every
            // one misses, as each traversal would find from +∞
            // (`Traversal::trace_from`): written here without setting their
            // packets up (camera directions, segments), the work a traversal
            // does before it sees that.
            miss_block((block_x, block_x1), w, (&mut *index, &mut *depth, &mut *cost));
            continue;
        }
        if T::SIXTEEN {
            let span = (y0, block_x, block_x1);
            trace_block16::<T, L, S, C>(
                store,
                camera,
                (stop_depth, lod),
                near,
                span,
                (index, depth, cost),
                counters,
            );
            continue;
        }
        for by in (0..rows).step_by(2) {
            for bx in (block_x..block_x1).step_by(4) {
                let rays = packet_4x2(camera, lod, (bx, by), y0, rows);
                let near = beam.then_some(near);
                let mut pc = counters.packet();
                let hits = cast_4x2::<T, L, S, _>(store, &rays, near, stop_depth, &mut pc);
                put_hits(&hits, C::pixel_visits(&pc), (bx, by), w, (index, &mut *depth, &mut *cost));
            }
        }
    }
}

/// Marks columns `x0..x1` of a tile `w` pixels wide as missed in its
/// targets (those it keeps): [`Hit::MISS`], and no visits.
fn miss_block((x0, x1): (u32, u32), w: u32, (index, depth, cost): (&mut [u32], &mut [f32], &mut [u32])) {
    let (w, x0, x1) = (w as usize, x0 as usize, x1 as usize);
    for row in index.chunks_mut(w) {
        row[x0..x1].fill(Hit::MISS.node);
    }
    for row in depth.chunks_mut(w) {
        row[x0..x1].fill(Hit::MISS.t);
    }
    for row in cost.chunks_mut(w) {
        row[x0..x1].fill(0);
    }
}

/// One 4×2 packet from the beam pass's start distance `near`, or from the
/// root's entry without one.
#[inline(always)]
fn cast_4x2<T: Traversal, L: LeafShape, S: NodeStore + ?Sized, C: Counters>(
    store: &S,
    rays: &RayPacket,
    near: Option<f32>,
    stop_depth: u32,
    counters: &mut C,
) -> [Hit; 8] {
    match near {
        Some(near) => T::trace_from::<L, S, _>(store, rays, near, stop_depth, counters),
        None => T::trace_shaped::<L, S, _>(store, rays, stop_depth, counters),
    }
}

/// The primary rays of one beam block (columns `block_x..block_x1` of the
/// tile at row `y0`) in 4×4 packets, each starting at `near`: the frame loop
/// of a [`Traversal::SIXTEEN`] traversal. The rays of each 4×2 half are the
/// eight-ray loop's, so the hits are the same, and so is each pixel's count
/// of visits.
// Kept out of the tile loop: inlined there it took 0.99–1.04× the time (the
// framed dragon at 10 levels, one thread each, side by side, 4 rounds), and
// with its counted and uncounted casts it makes that loop's code larger.
#[inline(never)]
fn trace_block16<T: Traversal, L: LeafShape, S: NodeStore + ?Sized, C: FrameCounters>(
    store: &S,
    camera: &Camera,
    (stop_depth, lod): (u32, f32),
    near: f32,
    (y0, block_x, block_x1): (u32, u32, u32),
    (index, depth, cost): (&mut [u32], &mut [f32], &mut [u32]),
    counters: &mut C,
) {
    let w = camera.width;
    let rows = (index.len() as u32) / w;
    let half = |bx: u32, by: u32| packet_4x2(camera, lod, (bx, by), y0, rows);
    for by in (0..rows).step_by(4) {
        for bx in (block_x..block_x1).step_by(4) {
            let (top, bottom) = (half(bx, by), half(bx, by + 2));
            // Per-pixel counts only for the cost view: a frame without one
            // keeps its visit loop free of them (`FrameCounters`).
            let mut pc = counters.packet();
            let hits = T::trace16::<L, S, _>(store, &top, &bottom, near, stop_depth, &mut pc);
            put_hits(&hits, C::pixel_visits(&pc), (bx, by), w, (&mut *index, &mut *depth, &mut *cost));
        }
    }
}

/// The primary rays of the 4×2 pixel block at column `bx`, row `by` of the
/// tile at image row `y0` (`rows` high): lanes past the picture's right edge
/// or the tile's bottom are not valid (and point along +z, never read).
#[inline(always)]
fn packet_4x2(camera: &Camera, lod: f32, (bx, by): (u32, u32), y0: u32, rows: u32) -> RayPacket {
    let mut rays = RayPacket { origin: camera.eye, dirs: camera.ray_dirs_4x2(bx, y0 + by), valid: 0, lod };
    // Lane k is pixel (bx + k mod 4, by + k div 4): the valid lanes are the
    // columns left in the row, in the rows left in the tile. (A loop testing
    // each lane took 2.6 M of a 512×384 frame's instructions.)
    let row = (1u32 << camera.width.saturating_sub(bx).min(4)) - 1;
    rays.valid = match rows.saturating_sub(by) {
        0 => 0,
        1 => row as u8,
        _ => (row | row << 4) as u8,
    };
    if rays.valid != 0xff {
        for k in 0..8 {
            if rays.valid >> k & 1 == 0 {
                rays.dirs[k] = glam::Vec3::Z;
            }
        }
    }
    rays
}

/// Writes the hits of a block four pixels wide at column `bx`, row `by` of
/// a tile `w` pixels wide (lane k at (bx + k mod 4, by + k / 4)) into the
/// tile's targets, the depth only where that target is kept and the visit
/// counts `lanes` only where there are any (the cost view's); pixels past
/// the picture's edge or the tile's bottom are left alone.
#[inline(always)]
fn put_hits(
    hits: &[Hit],
    lanes: &[u32],
    (bx, by): (u32, u32),
    w: u32,
    (index, depth, cost): (&mut [u32], &mut [f32], &mut [u32]),
) {
    let rows = index.len() as u32 / w;
    for (k, hit) in hits.iter().enumerate() {
        let (x, y) = (bx + (k as u32 & 3), by + (k as u32 >> 2));
        if x < w && y < rows {
            let p = (y * w + x) as usize;
            index[p] = hit.node;
            if !depth.is_empty() {
                depth[p] = hit.t;
            }
            if !lanes.is_empty() {
                cost[p] = lanes[k];
            }
        }
    }
}
