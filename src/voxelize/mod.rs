//! Triangle mesh → leaf voxels (thesis 3.1.2, "Voxelization of a
//! Triangle Mesh").
//!
//! The grid is the mesh's root cube split into n = 2^levels cells a side; cell
//! (x, y, z) covers [min + x·h, min + (x+1)·h) with h = size / n, and the max
//! faces of the cube belong to the last cell (coordinates are clamped to
//! [0, n−1]).
//!
//! Two methods:
//!
//! * [`Method::Subdivide`], the thesis's: split each triangle along its shortest
//!   median (bisect the longest edge) until its vertices are neighbours in voxel
//!   space, then create the three vertex voxels, coloured at the vertices'
//!   barycentric coordinates in the original triangle. The thesis's rule is
//!   kept: vertex voxels pairwise 26-adjacent (or equal). It does not
//!   guarantee that every voxel the surface crosses is marked (a leaf whose
//!   vertices sit in (0,0,0) and (1,1,0) may cross (1,0,0) unmarked), so we
//!   checked closedness: the closed test meshes (icosphere, rotated cube,
//!   torus at 5–7 levels, and 600 randomly rotated cubes and icospheres at
//!   4–6 levels) never let a 6-connected flood fill of empty voxels in (see
//!   tests/voxelize_shapes.rs). A stricter rule that provably closes the
//!   surface — vertex voxels at most two face-adjacent cells, so each leaf lies
//!   inside its vertex cells — is available as
//!   [`voxelize_leaves_face_adjacent`] for comparison. Subdivision also stops
//!   once the longest edge is below h/4 (degenerate triangles, float
//!   midpoints; with the strict rule, triangles across a grid edge never
//!   satisfy it); such a leaf marks its vertex cells plus the other cells of
//!   their (at most 2×2×2) bounding box that it overlaps (exact test). An
//!   explicit stack replaces recursion.
//! * [`Method::Conservative`], every voxel whose *closed* cube overlaps the
//!   triangle (Akenine-Möller's separating-axis test, in f64 grid units with the
//!   cube grown by [`BOX_EPS`] = 10⁻⁶ voxel). Closed cubes and the epsilon make a
//!   triangle lying exactly in a voxel face mark the voxels on *both* sides,
//!   whatever the rounding of its coordinates; every marked voxel is within
//!   10⁻⁶ h of the triangle. Colour is sampled at the point of the triangle
//!   closest to the voxel centre (once per triangle for flat-coloured meshes).
//!
//! Merging: each triangle contributes at most one sample per voxel (a
//! triangle's own samples in one voxel are averaged first), and a voxel touched
//! by several triangles gets the rounded mean of their colours and the
//! normalised mean of their face normals. Degenerate (zero-area) triangles
//! still mark their voxels but contribute no normal; where the normals cancel,
//! or only degenerate triangles touch the voxel, the normal is that of the
//! lowest-indexed contributing triangle with a normal, else +z, so no voxel has
//! a zero normal.
//!
//! Memory: the grid is cut into 8^d spatial chunks (d ≤ 2; 64 chunks from
//! 6 levels on), each chunk voxelizes only the triangles whose bounds reach it
//! and keeps only its own voxels; a chunk's path keys form one contiguous range,
//! so the chunks, visited in key order, concatenate into the sorted output.
//! A chunk whose triangles would make more than [`CHUNK_RECORDS`] records (an
//! upper bound from each triangle's bounds, area and perimeter) is cut into its
//! eight children, again and again where needed, so no chunk is ever larger
//! than that whatever the mesh or the depth. Within a chunk triangles are
//! processed in parallel (rayon) into 16-byte (key, triangle, colour) records,
//! sorted, and reduced. Peak memory is the consumer's (all leaves for
//! [`voxelize_leaves`], one chunk's subtree for the file writer) plus one
//! chunk's records.

// Per-axis index loops over [x, y, z] arrays read better than zipped iterators.
#![allow(clippy::needless_range_loop)]

mod conservative;
mod subdivide;
#[cfg(test)]
mod testing;
mod tribox;

pub use tribox::{closest_bary, tri_box_overlap};

use crate::geom::{oct_decode_l1, oct_encode, RootCube, Slab, SLAB_STEPS};
use crate::mesh::Mesh;
use crate::util::morton::{path_key, path_key_coords};
use glam::{DVec3, Vec3};
use rayon::prelude::*;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;

/// How triangles become voxels.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Method {
    /// The thesis's triangle subdivision (vertex sampling).
    Subdivide,
    /// Every voxel the triangle touches.
    #[default]
    Conservative,
}

/// Voxelization settings.
#[derive(Clone, Debug)]
pub struct Options {
    /// Leaf depth; the grid has 2^levels cells on a side.
    pub levels: u32,
    pub method: Method,
    /// Told how far the voxelizer has got, if anyone is listening.
    pub progress: Option<Progress>,
}

/// A listener for the voxelizer's progress: called with (work done, total
/// work) in triangle visits (a triangle is visited once per spatial chunk it
/// reaches), from the worker threads, as parts of the work finish.
#[derive(Clone)]
pub struct Progress(Arc<dyn Fn(u64, u64) + Send + Sync>);

impl Progress {
    pub fn new(f: impl Fn(u64, u64) + Send + Sync + 'static) -> Progress {
        Progress(Arc::new(f))
    }
}

impl std::fmt::Debug for Progress {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("Progress(..)")
    }
}

/// The deepest supported tree.
pub const MAX_LEVELS: u32 = crate::util::morton::MAX_LEVELS;

/// How much (in voxels) the conservative test grows each closed cube, so that
/// surfaces lying exactly in grid planes survive rounding.
pub const BOX_EPS: f64 = 1e-6;

/// Slack (in voxels) of the candidate ranges around the exact test: larger than
/// [`BOX_EPS`] so that the candidates are always a superset.
const RANGE_EPS: f64 = 1e-5;

/// Errors of the voxelizer.
#[derive(Debug, thiserror::Error)]
pub enum VoxelizeError {
    /// The octree depth is outside 1..=[`MAX_LEVELS`].
    #[error("an octree has between 1 and {MAX_LEVELS} levels, not {0}")]
    Levels(u32),
}

/// One leaf voxel: its [`crate::util::morton::path_key`] at the tree's leaf depth,
/// colour, normal, and the slab a plane leaf is hit on ([`leaf_slab`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Voxel {
    pub key: u64,
    pub color: [u8; 3],
    pub normal: [f32; 3],
    pub slab: Option<Slab>,
}

/// The octree's root cube for `mesh` (thesis 3.1.2): the bounding cube, edge =
/// the bounding box's longest side, centred on the bounding box.
pub fn root_cube(mesh: &Mesh) -> RootCube {
    let (lo, hi) = mesh.bounds();
    let size = (hi - lo).max_element();
    let center = 0.5 * (lo + hi);
    RootCube { min: center - Vec3::splat(0.5 * size), size }
}

/// The voxel grid in f64 grid units (1 = one voxel).
#[derive(Clone, Copy, Debug)]
pub(crate) struct Grid {
    min: DVec3,
    scale: f64,
    pub n: u32,
    pub levels: u32,
}

impl Grid {
    fn new(mesh: &Mesh, levels: u32) -> Grid {
        let root = root_cube(mesh);
        let n = 1u32 << levels;
        Grid { min: root.min.as_dvec3(), scale: n as f64 / root.size as f64, n, levels }
    }

    #[inline]
    pub fn grid_point(&self, p: Vec3) -> DVec3 {
        (p.as_dvec3() - self.min) * self.scale
    }

    #[inline]
    pub fn cell(&self, v: DVec3) -> [u32; 3] {
        let hi = (self.n - 1) as f64;
        [0, 1, 2].map(|k| v[k].floor().clamp(0.0, hi) as u32)
    }

    #[inline]
    pub fn key(&self, c: [u32; 3]) -> u64 {
        path_key(c[0], c[1], c[2], self.levels)
    }

    pub fn triangle(&self, mesh: &Mesh, t: usize) -> [DVec3; 3] {
        mesh.triangles[t].map(|i| self.grid_point(mesh.positions[i as usize]))
    }
}

/// An inclusive box of cells.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Region {
    pub lo: [u32; 3],
    pub hi: [u32; 3],
}

impl Region {
    #[inline]
    pub fn contains(&self, c: [u32; 3]) -> bool {
        (0..3).all(|k| c[k] >= self.lo[k] && c[k] <= self.hi[k])
    }
}

/// Cells whose closed cubes may meet the closed interval [lo, hi] (grid units),
/// clamped to `[rlo, rhi]`; `None` if empty.
#[inline]
pub(crate) fn cell_range(lo: f64, hi: f64, rlo: u32, rhi: u32) -> Option<(u32, u32)> {
    let a = (lo - 1.0 - RANGE_EPS).ceil().max(rlo as f64);
    let b = (hi + RANGE_EPS).floor().min(rhi as f64);
    (a <= b).then_some((a as u32, b as u32))
}

/// One triangle's contribution to one voxel.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Rec {
    pub key: u64,
    pub tri: u32,
    pub color: [u8; 3],
}

/// Leaf voxels of `mesh` at `opts.levels` in the mesh's root cube, sorted by key,
/// unique (several triangles touching one voxel average their colour and normal).
pub fn voxelize_leaves(mesh: &Mesh, opts: &Options) -> Result<Vec<Voxel>, VoxelizeError> {
    voxelize_leaves_with(mesh, opts, subdivide::Stop::Thesis)
}

/// [`Method::Subdivide`] with the strict stop rule (vertex voxels at most two
/// face-adjacent cells): every cell containing a point of the surface is marked,
/// so closed meshes give provably 6-closed surfaces, at a higher cost.
#[doc(hidden)]
pub fn voxelize_leaves_face_adjacent(mesh: &Mesh, opts: &Options) -> Result<Vec<Voxel>, VoxelizeError> {
    let opts = Options { method: Method::Subdivide, ..opts.clone() };
    voxelize_leaves_with(mesh, &opts, subdivide::Stop::FaceAdjacent)
}

fn voxelize_leaves_with(
    mesh: &Mesh,
    opts: &Options,
    stop: subdivide::Stop,
) -> Result<Vec<Voxel>, VoxelizeError> {
    let mut out: Vec<Voxel> = Vec::new();
    for_each_chunk_with(mesh, opts, stop, CHUNK_RECORDS, |_, _, voxels| {
        out.extend_from_slice(voxels);
        Ok::<(), std::convert::Infallible>(())
    })
    .map_err(|e| match e {
        ChunkError::Voxelize(v) => v,
        ChunkError::Sink(never) => match never {},
    })?;
    Ok(out)
}

/// Error of [`for_each_chunk`]: the voxelizer's, or the consumer's.
#[derive(Debug)]
pub enum ChunkError<E> {
    Voxelize(VoxelizeError),
    Sink(E),
}

/// The shallowest chunk depth: space is first cut into 8^depth chunks. A
/// chunk whose triangles would make more than [`CHUNK_RECORDS`] records is cut
/// again, so a chunk may lie deeper than this.
pub fn chunk_depth(levels: u32) -> u32 {
    (levels / 3).min(2)
}

/// The most records one chunk is expected to make before it is cut into its
/// eight children (issue 15, row 13: with chunks fixed at depth 2, a mesh
/// spanning the root at 16 levels put billions of records in one chunk). At 16
/// bytes a record, and a copy while sorting, a chunk then needs about 130 MB,
/// whatever the mesh and the depth; the 10-level dragon is never cut deeper.
pub const CHUNK_RECORDS: u64 = 1 << 22;

/// Voxelizes `mesh` one spatial chunk at a time, in path-key order, handing
/// each chunk's sorted, unique leaf voxels (with the chunk's depth and cell at
/// that depth: at least [`chunk_depth`], deeper where the surface is dense) to
/// `sink`; so that a consumer such as the file writer never needs every leaf
/// at once. The chunks' cells are disjoint and together hold every voxel.
pub fn for_each_chunk<E>(
    mesh: &Mesh,
    opts: &Options,
    sink: impl FnMut(u32, [u32; 3], &[Voxel]) -> Result<(), E>,
) -> Result<(), ChunkError<E>> {
    for_each_chunk_with(mesh, opts, subdivide::Stop::Thesis, CHUNK_RECORDS, sink)
}

/// [`for_each_chunk`] with another chunk budget, for tests of the cutting.
#[doc(hidden)]
pub fn for_each_chunk_within<E>(
    mesh: &Mesh,
    opts: &Options,
    max_records: u64,
    sink: impl FnMut(u32, [u32; 3], &[Voxel]) -> Result<(), E>,
) -> Result<(), ChunkError<E>> {
    for_each_chunk_with(mesh, opts, subdivide::Stop::Thesis, max_records, sink)
}

/// What every chunk of one voxelization shares.
struct Run<'a, F> {
    mesh: &'a Mesh,
    opts: &'a Options,
    stop: subdivide::Stop,
    grid: Grid,
    varying: bool,
    normals: Vec<Vec3>,
    max_records: u64,
    /// Triangle visits done, for the progress listener; `total` of them.
    done: AtomicU64,
    total: u64,
    out: Vec<Voxel>,
    sink: F,
}

/// The leaf cells triangle `t`'s bounds reach (the candidates of both
/// methods), per axis.
fn tri_cells(grid: &Grid, p: &[DVec3; 3]) -> [(u32, u32); 3] {
    let lo = p[0].min(p[1]).min(p[2]);
    let hi = p[0].max(p[1]).max(p[2]);
    [0, 1, 2].map(|k| cell_range(lo[k], hi[k], 0, grid.n - 1).unwrap_or((0, 0)))
}

/// About how many leaves voxelizing `mesh` at `levels` makes, from its surface
/// alone, before any voxel is made: a flat patch of area A with unit normal n
/// crosses about A·(|nₓ| + |n_y| + |n_z|) voxels of unit edge, so the sum of
/// that over the triangles in voxel units (no more than the grid's 8^levels
/// cells). For a surface that is flat at the voxels' scale, as every model is
/// at the depths where a file gets large, it is within a few per cent of the
/// count (the test `leaf_estimate_is_close_where_files_get_large`): a little
/// over where triangles share voxels, under where a part is thinner than a
/// voxel. It lets `voxelize` say what an output will take before writing it.
pub fn estimate_leaves(mesh: &Mesh, levels: u32) -> f64 {
    let grid = Grid::new(mesh, levels.min(MAX_LEVELS));
    let crossed: f64 = (0..mesh.triangles.len())
        .into_par_iter()
        .map(|t| {
            let p = grid.triangle(mesh, t);
            let n = 0.5 * (p[1] - p[0]).cross(p[2] - p[0]);
            n.x.abs() + n.y.abs() + n.z.abs()
        })
        .sum();
    crossed.min((grid.n as f64).powi(3))
}

/// An upper bound on the voxels triangle `t` marks inside `region` (a cube of
/// `side` cells): the cells of its bounds there, no more than a plane can
/// cross in such a cube, and no more than its area and perimeter reach (the
/// cells meeting a triangle lie in its Minkowski sum with a 2-voxel cube).
fn tri_estimate(grid: &Grid, mesh: &Mesh, t: usize, region: &Region, side: f64) -> f64 {
    let p = grid.triangle(mesh, t);
    let r = tri_cells(grid, &p);
    let mut boxed = 1.0f64;
    for k in 0..3 {
        let (a, b) = (r[k].0.max(region.lo[k]), r[k].1.min(region.hi[k]));
        if a > b {
            return 0.0;
        }
        boxed *= (b - a + 1) as f64;
    }
    let area = 0.5 * (p[1] - p[0]).cross(p[2] - p[0]).length();
    let perimeter = (p[1] - p[0]).length() + (p[2] - p[1]).length() + (p[0] - p[2]).length();
    let reach = 3.5 * area + 4.0 * perimeter + 8.0;
    let plane = 2.0 * (side + 2.0) * (side + 2.0);
    boxed.min(reach).min(plane)
}

fn for_each_chunk_with<E>(
    mesh: &Mesh,
    opts: &Options,
    stop: subdivide::Stop,
    max_records: u64,
    sink: impl FnMut(u32, [u32; 3], &[Voxel]) -> Result<(), E>,
) -> Result<(), ChunkError<E>> {
    if opts.levels == 0 || opts.levels > MAX_LEVELS {
        return Err(ChunkError::Voxelize(VoxelizeError::Levels(opts.levels)));
    }
    if mesh.triangles.is_empty() {
        return Ok(());
    }
    let grid = Grid::new(mesh, opts.levels);

    // The first chunks, in path-key order, and the triangles reaching each.
    let depth = chunk_depth(opts.levels);
    let shift = opts.levels - depth;
    let side = 1u32 << depth;
    let mut chunks: Vec<(u64, [u32; 3])> = Vec::new();
    for x in 0..side {
        for y in 0..side {
            for z in 0..side {
                chunks.push((path_key(x, y, z, depth), [x, y, z]));
            }
        }
    }
    chunks.sort_unstable_by_key(|c| c.0);
    let index_of = |c: [u32; 3]| ((c[0] * side + c[1]) * side + c[2]) as usize;
    let mut bins: Vec<Vec<u32>> = vec![Vec::new(); chunks.len()];
    for t in 0..mesh.triangles.len() {
        let r = tri_cells(&grid, &grid.triangle(mesh, t)).map(|(a, b)| (a >> shift, b >> shift));
        for x in r[0].0..=r[0].1 {
            for y in r[1].0..=r[1].1 {
                for z in r[2].0..=r[2].1 {
                    bins[index_of([x, y, z])].push(t as u32);
                }
            }
        }
    }

    let total: u64 = bins.iter().map(|b| b.len() as u64).sum();
    let mut run = Run {
        mesh,
        opts,
        stop,
        grid,
        varying: mesh.has_varying_color(),
        normals: (0..mesh.triangles.len()).into_par_iter().map(|t| mesh.face_normal(t)).collect(),
        max_records,
        done: AtomicU64::new(0),
        total,
        out: Vec::new(),
        sink,
    };
    run.report(0.0);
    let mut reached = 0u64;
    for &(_, c) in &chunks {
        let tris = std::mem::take(&mut bins[index_of(c)]);
        if tris.is_empty() {
            continue;
        }
        reached += tris.len() as u64;
        let weight = tris.len() as f64;
        run.chunk(depth, c, tris, weight)?;
        // Cut chunks report fractions of their visits; settle the rounding.
        run.done.fetch_max(reached, Ordering::Relaxed);
        run.report(0.0);
    }
    Ok(())
}

/// Tells the progress listener, if any, of `visits` more triangle visits.
fn report(opts: &Options, done: &AtomicU64, total: u64, visits: f64) {
    if let Some(p) = &opts.progress {
        let n = visits.round() as u64;
        (p.0)((done.fetch_add(n, Ordering::Relaxed) + n).min(total), total);
    }
}

impl<E, F: FnMut(u32, [u32; 3], &[Voxel]) -> Result<(), E>> Run<'_, F> {
    fn report(&self, visits: f64) {
        report(self.opts, &self.done, self.total, visits);
    }

    /// Voxelizes the chunk at `cell` (depth `depth`) from the triangles
    /// reaching it, or cuts it into its children if it would make too many
    /// records; `weight` is its share of the progress total.
    fn chunk(
        &mut self,
        depth: u32,
        cell: [u32; 3],
        tris: Vec<u32>,
        weight: f64,
    ) -> Result<(), ChunkError<E>> {
        let levels = self.opts.levels;
        let shift = levels - depth;
        let region = Region { lo: cell.map(|v| v << shift), hi: cell.map(|v| ((v + 1) << shift) - 1) };
        if depth < levels {
            let side = (1u64 << shift) as f64;
            let estimate: f64 =
                tris.iter().map(|&t| tri_estimate(&self.grid, self.mesh, t as usize, &region, side)).sum();
            if estimate > self.max_records as f64 {
                return self.cut(depth, cell, tris, weight);
            }
        }
        let (grid, mesh, varying, stop, opts) = (&self.grid, self.mesh, self.varying, self.stop, self.opts);
        let (done, total) = (&self.done, self.total);
        let scale = weight / tris.len() as f64;
        let parts: Vec<Vec<Rec>> = tris
            .par_chunks(256)
            .map_init(subdivide::Scratch::default, |scratch, part| {
                let mut recs = Vec::new();
                for &t in part {
                    let t = t as usize;
                    match opts.method {
                        Method::Conservative => {
                            conservative::triangle(grid, mesh, t, &region, varying, &mut recs)
                        }
                        Method::Subdivide => {
                            subdivide::triangle(grid, mesh, t, &region, varying, stop, scratch, &mut recs)
                        }
                    }
                }
                report(opts, done, total, part.len() as f64 * scale);
                recs
            })
            .collect();
        drop(tris);
        let mut recs: Vec<Rec> = Vec::with_capacity(parts.iter().map(|p| p.len()).sum());
        for p in parts {
            recs.extend_from_slice(&p);
        }
        // (key, tri) order makes the float sums, and so the output, deterministic.
        recs.par_sort_unstable_by_key(|r| (r.key, r.tri));
        let mut out = std::mem::take(&mut self.out);
        out.clear();
        merge(&recs, &self.normals, &mut out);
        add_slabs(&recs, grid, mesh, &mut out);
        drop(recs);
        let sent =
            if out.is_empty() { Ok(()) } else { (self.sink)(depth, cell, &out).map_err(ChunkError::Sink) };
        self.out = out;
        sent
    }

    /// [`Run::chunk`] on each of `cell`'s eight children in path-key order,
    /// with the triangles reaching each (found one child at a time, so that
    /// the lists held are at most one per depth).
    fn cut(&mut self, depth: u32, cell: [u32; 3], tris: Vec<u32>, weight: f64) -> Result<(), ChunkError<E>> {
        let shift = self.opts.levels - depth - 1;
        let mut kids: Vec<(u64, [u32; 3])> = (0..8u32)
            .map(|i| {
                let c = [2 * cell[0] + (i >> 2 & 1), 2 * cell[1] + (i >> 1 & 1), 2 * cell[2] + (i & 1)];
                (path_key(c[0], c[1], c[2], depth + 1), c)
            })
            .collect();
        kids.sort_unstable_by_key(|k| k.0);
        let reaches = |r: &[(u32, u32); 3], c: [u32; 3]| {
            (0..3).all(|k| r[k].0 >> shift <= c[k] && c[k] <= r[k].1 >> shift)
        };
        // Which children each triangle reaches, as a mask over `kids`: one
        // pass over the triangles' bounds, however many children follow.
        let reached: Vec<u8> = tris
            .iter()
            .map(|&t| {
                let r = tri_cells(&self.grid, &self.grid.triangle(self.mesh, t as usize));
                kids.iter().enumerate().fold(0u8, |m, (i, &(_, c))| m | (reaches(&r, c) as u8) << i)
            })
            .collect();
        let counts: [u64; 8] =
            std::array::from_fn(|i| reached.iter().filter(|&&m| m >> i & 1 == 1).count() as u64);
        let visits: u64 = counts.iter().sum();
        for (i, &(_, c)) in kids.iter().enumerate() {
            if counts[i] == 0 {
                continue;
            }
            let mine: Vec<u32> =
                tris.iter().zip(&reached).filter(|&(_, &m)| m >> i & 1 == 1).map(|(&t, _)| t).collect();
            self.chunk(depth + 1, c, mine, weight * counts[i] as f64 / visits as f64)?;
        }
        Ok(())
    }
}

/// The slab of a plane leaf (see [`crate::traverse::leaf`]) for every voxel of
/// `out` (the merge of `recs`): the interval of n·(p − c) over the voxel's
/// triangles clipped to its closed cube (grown by [`BOX_EPS`]), n the normal
/// as it will be stored (its octahedral code's point of the octahedron,
/// [`crate::geom::oct_decode_l1`]), c the cube's centre,
/// rounded outwards to the slab's steps. None where no triangle meets the
/// cube in more than that epsilon, or where the slab holds the whole cube
/// (the cube is the same shape, and cheaper).
fn add_slabs(recs: &[Rec], grid: &Grid, mesh: &Mesh, out: &mut [Voxel]) {
    // Each voxel's records: consecutive runs of one key, in out's order.
    let mut starts = Vec::with_capacity(out.len() + 1);
    for (i, r) in recs.iter().enumerate() {
        if i == 0 || recs[i - 1].key != r.key {
            starts.push(i);
        }
    }
    starts.push(recs.len());
    debug_assert_eq!(starts.len(), out.len() + 1);
    out.par_iter_mut().enumerate().for_each(|(v, voxel)| {
        let tris = recs[starts[v]..starts[v + 1]].iter().map(|r| grid.triangle(mesh, r.tri as usize));
        let cell = path_key_coords(voxel.key, grid.levels);
        voxel.slab = leaf_slab(tris, cell, Vec3::from(voxel.normal));
    });
}

/// The plane-leaf slab of the leaf at integer `cell` (grid units) holding
/// triangles `tris`, along `normal` as stored (the slab of its triangles clipped to its closed cube, see [`crate::traverse::leaf`]).
pub fn leaf_slab(tris: impl Iterator<Item = [DVec3; 3]>, cell: [u32; 3], normal: Vec3) -> Option<Slab> {
    let n = oct_decode_l1(oct_encode(normal)).as_dvec3();
    let lo_corner = DVec3::new(cell[0] as f64, cell[1] as f64, cell[2] as f64);
    let centre = lo_corner + DVec3::splat(0.5);
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for tri in tris {
        let (poly, len) = clip_to_cell(&tri, lo_corner);
        for p in &poly[..len] {
            let s = n.dot(*p - centre);
            lo = lo.min(s);
            hi = hi.max(s);
        }
    }
    if lo > hi {
        return None;
    }
    // Grid units (edge 1) to steps of 1/SLAB_STEPS of the half edge.
    let steps = 2.0 * SLAB_STEPS as f64;
    let (qlo, qhi) = ((lo * steps).floor(), (hi * steps).ceil());
    let reach = 0.5 * (n.x.abs() + n.y.abs() + n.z.abs()) * steps;
    if qlo <= -reach && qhi >= reach {
        return None;
    }
    let q = |v: f64| v.clamp(i16::MIN as f64, i16::MAX as f64) as i16;
    Some(Slab { lo: q(qlo), hi: q(qhi) })
}

/// Triangle `tri` clipped to the closed unit cube at `corner` grown by
/// [`BOX_EPS`] (Sutherland–Hodgman): the polygon's vertices and their count.
fn clip_to_cell(tri: &[DVec3; 3], corner: DVec3) -> ([DVec3; 12], usize) {
    let (mut a, mut b) = ([DVec3::ZERO; 12], [DVec3::ZERO; 12]);
    a[..3].copy_from_slice(tri);
    let (mut poly, mut next) = (&mut a, &mut b);
    let mut len = 3;
    for axis in 0..3 {
        for (bound, keep_below) in [(corner[axis] - BOX_EPS, false), (corner[axis] + 1.0 + BOX_EPS, true)] {
            let inside = |p: DVec3| if keep_below { p[axis] <= bound } else { p[axis] >= bound };
            // Most of a leaf's triangles lie on the inner side of most faces.
            if poly[..len].iter().all(|&p| inside(p)) {
                continue;
            }
            let mut m = 0;
            for i in 0..len {
                let (p, q) = (poly[i], poly[(i + 1) % len]);
                if inside(p) {
                    next[m] = p;
                    m += 1;
                }
                if inside(p) != inside(q) {
                    let f = (bound - p[axis]) / (q[axis] - p[axis]);
                    let mut x = p + (q - p) * f;
                    x[axis] = bound;
                    next[m] = x;
                    m += 1;
                }
            }
            std::mem::swap(&mut poly, &mut next);
            len = m;
            if len == 0 {
                return (*poly, 0);
            }
        }
    }
    (*poly, len)
}

/// Reduces records sorted by (key, tri) into voxels appended to `out`.
fn merge(recs: &[Rec], normals: &[Vec3], out: &mut Vec<Voxel>) {
    out.reserve(recs.len() / 2);
    let mut i = 0;
    while i < recs.len() {
        let key = recs[i].key;
        let mut sum = [0u32; 3];
        let mut count = 0u32;
        let mut nsum = Vec3::ZERO;
        let mut first: Option<Vec3> = None;
        let mut with_normal = 0u32;
        while i < recs.len() && recs[i].key == key {
            let r = &recs[i];
            for k in 0..3 {
                sum[k] += r.color[k] as u32;
            }
            count += 1;
            let n = normals[r.tri as usize];
            if n != Vec3::ZERO {
                first.get_or_insert(n);
                nsum += n;
                with_normal += 1;
            }
            i += 1;
        }
        let color = sum.map(|s| ((s + count / 2) / count) as u8);
        let len = nsum.length();
        let normal = if with_normal > 0 && len > 1e-6 * with_normal as f32 {
            nsum / len
        } else {
            first.unwrap_or(Vec3::Z)
        };
        out.push(Voxel { key, color, normal: normal.to_array(), slab: None });
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A sheet across the whole root cube (two triangles, tilted so that it
    /// crosses every axis), plus a small triangle in one corner to set the
    /// bounds: the mesh of issue 15 row 13, where one first-depth chunk holds a
    /// quarter of a plane of leaves.
    fn sheet() -> Mesh {
        let p = |x: f32, y: f32, z: f32| Vec3::new(x, y, z);
        Mesh {
            source: "sheet".into(),
            positions: vec![
                p(0.0, 0.0, 0.2),
                p(1.0, 0.0, 0.5),
                p(1.0, 1.0, 0.8),
                p(0.0, 1.0, 0.5),
                p(0.0, 0.0, 1.0),
                p(0.01, 0.0, 1.0),
                p(0.0, 0.01, 1.0),
            ],
            triangles: vec![[0, 1, 2], [0, 2, 3], [4, 5, 6]],
            ..Default::default()
        }
    }

    #[test]
    fn leaf_estimate_is_close_where_files_get_large() {
        for (name, mesh) in [("bunny", Mesh::bundled()), ("sheet", sheet())] {
            for levels in [4, 6, 8, 9] {
                for method in [Method::Conservative, Method::Subdivide] {
                    let opts = Options { levels, method, progress: None };
                    let leaves = voxelize_leaves(&mesh, &opts).unwrap().len() as f64;
                    let ratio = estimate_leaves(&mesh, levels) / leaves;
                    // Measured: conservative 1.000–1.054 (bunny), 0.94–1.000
                    // (sheet, at 4–6 levels its corner triangle is below a
                    // voxel); subdivision 1.29–1.60.
                    let (lo, hi) = match (method, levels >= 8) {
                        (Method::Conservative, true) => (0.99, 1.01),
                        (Method::Conservative, false) => (0.9, 1.1),
                        (Method::Subdivide, _) => (1.0, 1.7),
                    };
                    assert!(ratio >= lo && ratio <= hi, "{name} at {levels} levels, {method:?}: {ratio}");
                }
            }
        }
    }

    fn chunks(mesh: &Mesh, opts: &Options, budget: u64) -> Vec<(u32, [u32; 3], Vec<Voxel>)> {
        let mut out = Vec::new();
        for_each_chunk_within(mesh, opts, budget, |d, c, v| {
            out.push((d, c, v.to_vec()));
            Ok::<(), std::convert::Infallible>(())
        })
        .unwrap();
        out
    }

    /// Issue 15, row 13: chunks were fixed at depth 2, so their size grew with
    /// 4^levels. Cut by their estimated records, no chunk exceeds the budget,
    /// and the leaves are those of one uncut pass, in the same order.
    #[test]
    fn chunks_are_cut_to_the_budget_and_keep_the_output() {
        let mesh = sheet();
        for method in [Method::Conservative, Method::Subdivide] {
            let opts = Options { levels: 8, method, progress: None };
            let whole: Vec<Voxel> = chunks(&mesh, &opts, u64::MAX).into_iter().flat_map(|c| c.2).collect();
            assert!(whole.len() > 65_000, "a plane of leaves: {}", whole.len());
            let budget = 2_000;
            let first = chunks(&mesh, &opts, u64::MAX).iter().map(|c| c.2.len()).max().unwrap();
            assert!(first as u64 > budget, "uncut, a first-depth chunk has {first} voxels");
            let cut = chunks(&mesh, &opts, budget);
            let biggest = cut.iter().map(|c| c.2.len()).max().unwrap();
            assert!(biggest as u64 <= budget, "{method:?}: a chunk of {biggest} voxels");
            assert!(cut.iter().any(|c| c.0 > chunk_depth(8)), "some chunks lie deeper");
            // Each chunk's voxels lie in its cell.
            for (d, c, v) in &cut {
                let shift = 3 * (8 - d);
                let cell_key = path_key(c[0], c[1], c[2], *d);
                assert!(v.iter().all(|x| x.key >> shift == cell_key), "{method:?}: voxel outside its chunk");
            }
            let joined: Vec<Voxel> = cut.into_iter().flat_map(|c| c.2).collect();
            assert_eq!(joined, whole, "{method:?}");
        }
    }

    /// A plane leaf's slab holds the leaf's triangles clipped to its cube,
    /// rounded outwards: a flat sheet gives a slab one step thick at its
    /// offset, both sides of a thin sheet one slab, a triangle outside the
    /// cube nothing, and a slab as thick as the cube the cube.
    #[test]
    fn leaf_slabs_hold_the_clipped_triangles() {
        let sheet = |z: f64| {
            let p = |x: f64, y: f64| DVec3::new(x, y, z);
            [[p(-1.0, -1.0), p(3.0, -1.0), p(-1.0, 3.0)], [p(3.0, -1.0), p(3.0, 3.0), p(-1.0, 3.0)]]
        };
        let cell = [4, 5, 6];
        let at = |z: f64| sheet(z).map(|t| t.map(|v| v + DVec3::new(4.0, 5.0, 6.0)));
        let steps = 2.0 * SLAB_STEPS as f64;
        let flat = leaf_slab(at(0.3).into_iter(), cell, Vec3::Z).unwrap();
        assert_eq!((flat.lo, flat.hi), ((-0.2 * steps).floor() as i16, (-0.2 * steps).ceil() as i16));
        let both = leaf_slab(at(0.2).into_iter().chain(at(0.7)), cell, Vec3::Z).unwrap();
        assert_eq!((both.lo, both.hi), ((-0.3 * steps).floor() as i16, (0.2 * steps).ceil() as i16));
        assert_eq!(leaf_slab(at(1.5).into_iter(), cell, Vec3::Z), None, "outside the cube");
        assert_eq!(leaf_slab(at(0.0).into_iter().chain(at(1.0)), cell, Vec3::Z), None, "the whole cube");
        // A tilted triangle: every vertex of its clipped polygon lies in the slab.
        let tri = [DVec3::new(3.2, 4.1, 5.0), DVec3::new(5.9, 5.3, 7.4), DVec3::new(4.4, 6.8, 6.1)];
        let n = Vec3::new(0.3, -0.5, 0.8).normalize();
        let slab = leaf_slab([tri].into_iter(), cell, n).unwrap();
        let m = oct_decode_l1(oct_encode(n)).as_dvec3();
        let (poly, len) = clip_to_cell(&tri, DVec3::new(4.0, 5.0, 6.0));
        assert!(len >= 3);
        for p in &poly[..len] {
            let s = m.dot(*p - DVec3::new(4.5, 5.5, 6.5)) * steps;
            assert!(slab.lo as f64 <= s && s <= slab.hi as f64, "{s} outside {slab:?}");
            assert!((0..3).all(|k| p[k] >= 4.0 + k as f64 - 1e-5 && p[k] <= 5.0 + k as f64 + 1e-5));
        }
    }

    /// The progress listener still counts up to its total exactly once cut.
    #[test]
    fn progress_reaches_its_total_when_chunks_are_cut() {
        let seen = Arc::new(std::sync::Mutex::new(Vec::new()));
        let s = seen.clone();
        let progress = Progress::new(move |done, total| s.lock().unwrap().push((done, total)));
        let opts = Options { levels: 8, method: Method::Conservative, progress: Some(progress) };
        chunks(&sheet(), &opts, 2_000);
        let seen = seen.lock().unwrap();
        let total = seen[0].1;
        assert!(seen.iter().all(|&(d, t)| t == total && d <= total));
        assert_eq!(seen.iter().map(|s| s.0).max(), Some(total));
    }
}
