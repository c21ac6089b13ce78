//! Triangle mesh → leaf voxels → octree (thesis 3.1.2).
//!
//! Two methods: [`Method::Subdivide`], the thesis's (split each triangle along its
//! shortest median until its vertices are neighbours in voxel space, then create
//! the three vertex voxels), and [`Method::Conservative`], every voxel a triangle
//! touches (triangle/box overlap test), the accurate one.
//! (Skeleton: implemented by the voxelizer work.)

use crate::mesh::Mesh;
use crate::octree::{build_from_voxels, Octree, Voxel};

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
    /// Draw a progress bar on stderr.
    pub progress: bool,
}

/// The deepest supported tree.
pub const MAX_LEVELS: u32 = crate::util::morton::MAX_LEVELS;

/// Errors of the voxelizer.
#[derive(Debug, thiserror::Error)]
pub enum VoxelizeError {
    #[error("--levels must be between 1 and {MAX_LEVELS}, not {0}")]
    Levels(u32),
}

/// Leaf voxels of `mesh` at `opts.levels` in the mesh's root cube, sorted by key,
/// unique (several triangles touching one voxel average their colour and normal).
pub fn voxelize_leaves(mesh: &Mesh, opts: &Options) -> Result<Vec<Voxel>, VoxelizeError> {
    if opts.levels == 0 || opts.levels > MAX_LEVELS {
        return Err(VoxelizeError::Levels(opts.levels));
    }
    let _ = mesh;
    Ok(Vec::new())
}

/// Voxelizes `mesh` into an octree.
pub fn voxelize(mesh: &Mesh, opts: &Options) -> Result<Octree, VoxelizeError> {
    let leaves = voxelize_leaves(mesh, opts)?;
    Ok(build_from_voxels(mesh.root_cube(), opts.levels, &leaves))
}
