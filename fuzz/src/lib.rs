//! What the fuzz targets share: a scratch directory for the files a reader
//! opens, rendering whatever a reader accepted, and the whole-file load paths
//! (`svocast info` and `svocast render` without `--stream`).

use glam::Vec3;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;
use svocast::octree::NodeStore;
use svocast::render::{model_bounds, shade, trace_frame, Camera, Frame, Shading, Targets, View};
use svocast::store::{file, Loader, SvoError};
use svocast::traverse::leaf::Leaf;
use svocast::traverse::Algo;

/// Frame size: enough rays to reach every level of a small tree, few enough
/// to keep executions fast.
pub const WIDTH: u32 = 16;
pub const HEIGHT: u32 = 12;

/// This process's scratch directory (removed when it exits normally).
pub fn scratch() -> &'static Path {
    static DIR: OnceLock<tempfile::TempDir> = OnceLock::new();
    DIR.get_or_init(|| {
        tempfile::Builder::new().prefix("svocast-fuzz").tempdir().expect("a scratch directory")
    })
    .path()
}

/// Writes `bytes` to `name` in the scratch directory.
pub fn put(name: &str, bytes: &[u8]) -> PathBuf {
    let p = scratch().join(name);
    std::fs::write(&p, bytes).expect("writing the scratch file");
    p
}

/// The views a render of `store` is checked from: the default (fitted to the
/// model's bounds, as `svocast render` places it), the harness's framing, and
/// one from inside the root cube; those without a finite, valid view are left
/// out (the command line refuses them).
pub fn cameras<S: NodeStore + ?Sized>(store: &S) -> Vec<Camera> {
    let root = store.root_cube();
    let fit = Camera::fit(&model_bounds(store), Vec3::Y, 40.0, WIDTH, HEIGHT);
    let inside =
        Camera::new(root.center(), root.center() + Vec3::new(0.3, -0.2, 1.0), Vec3::Y, 70.0, WIDTH, HEIGHT);
    [fit, Camera::framing(&root, WIDTH, HEIGHT), inside]
        .into_iter()
        .filter(|c| c.is_valid() && c.eye.is_finite() && c.target.is_finite())
        .collect()
}

/// Renders `store` with every traversal and shades the scalar frame in every
/// view: none may panic, and every hit must name a node of the store.
pub fn render<S: NodeStore + Sync + ?Sized>(store: &S, slots: u64, stop: u32) {
    let mut frame = Frame::default();
    let mut pixels = Vec::new();
    for cam in cameras(store) {
        for &algo in Algo::ALL {
            // Cube leaves, and plane leaves: a damaged file's slabs and
            // parent slabs are read and tested as they stand.
            for leaf in [Leaf::Cube, Leaf::Plane] {
                let targets = Targets { depth: true, cost: true, leaf, ..Targets::default() };
                trace_frame(algo, store, &cam, stop, targets, &mut frame);
                if let Some(bad) = frame.index.iter().find(|&&i| i != u32::MAX && i as u64 >= slots) {
                    panic!("{} ({} leaves): a hit on node {bad} of {slots}", algo.name(), leaf.name());
                }
            }
        }
        trace_frame(Algo::Scalar, store, &cam, stop, Targets { depth: true, cost: true, ..Targets::default() }, &mut frame);
        for view in
            [View::Shaded, View::Normals, View::DepthNear, View::DepthFar, View::NodeIndex, View::Cost]
        {
            shade(store, &cam, &frame, &Shading { view, ..Shading::default() }, &mut pixels);
        }
    }
}

/// What `svocast info` and `svocast render` make of the `.svo` at `p`: a full
/// read into flat arrays and a full load through the page store, each
/// rendered if it succeeds. The two must judge the file alike (the page store
/// alone needs a power-of-two page size).
pub fn load_whole(p: &Path) {
    let flat = file::read(p);
    let paged = Loader::open_full(p);
    match (&flat, &paged) {
        (Ok(_), Ok(_)) | (Err(_), Err(_)) | (Ok(_), Err(SvoError::PageSize { .. })) => {}
        (Ok(_), Err(e)) => panic!("read accepts what the page store refuses: {e}"),
        (Err(e), Ok(_)) => panic!("the page store accepts what read refuses: {e}"),
    }
    for e in [flat.as_ref().err(), paged.as_ref().err()].into_iter().flatten() {
        assert_eq!(e.path(), p, "{e}");
    }
    if let Ok(t) = &flat {
        render(t, t.slots() as u64, t.levels);
    }
    if let Ok(l) = &paged {
        let snap = l.snapshot();
        render(&*snap, snap.node_count, l.levels());
    }
}

/// Leaf depth meshes are voxelized at: a mesh of a few triangles spanning
/// the grid stays a few thousand voxels.
pub const MESH_LEVELS: u32 = 4;

/// Voxelizes `mesh` at [`MESH_LEVELS`] by both methods, each into an octree
/// that renders.
pub fn voxelize(mesh: &svocast::mesh::Mesh) {
    use svocast::voxelize::{Method, Options};
    for method in [Method::Conservative, Method::Subdivide] {
        let opts = Options { levels: MESH_LEVELS, method, progress: None };
        let t = svocast::octree::Octree::from_mesh(mesh, &opts).expect("4 levels are allowed");
        assert_eq!(t.nodes_per_level.len() as u32, MESH_LEVELS + 1);
        if t.node_count() > 0 {
            render(&t, t.slots() as u64, t.levels);
        }
    }
}
