//! # svocast
//!
//! A CPU ray caster for sparse voxel octrees, after Markus Arvidsson's thesis
//! *Design and implementation of virtualized sparse octree ray casting* (Lund, 2010).
//!
//! The crate is a pipeline of small modules, each named for what it is, in the
//! order data flows through them; a module uses only those above it in this
//! list (`tests/module_flow.rs` checks it):
//!
//! * [`util`], [`geom`]: support code, and the octree's geometry conventions
//!   (root cube, cells, centre planes, child-index bits; thesis 2.1), below all;
//! * [`mesh`]: triangle meshes from OBJ (with MTL textures) and PLY files (5.1);
//! * [`generate`]: procedural models (the benchmark's hairball, 5.3);
//! * [`voxelize`]: triangle mesh → leaf voxels, and the root cube (3.1.2);
//! * [`octree`]: node formats, [`octree::NodeStore`], the builder, the in-memory
//!   [`octree::Octree`] (3.1);
//! * [`store`]: the virtualized octree: the `.svo` file, the SubspaceLink
//!   layout, the page store and the loader (3.2);
//! * [`bake`]: a mesh voxelized straight into an `.svo` file, a chunk at a time (5.1);
//! * [`traverse`]: the ray traversals behind one interface (2.1–2.3, appendix A.1);
//! * [`render`]: camera and level of detail, the index/depth render targets
//!   traced with a traversal chosen at run time, deferred shading, picture
//!   files (4.2);
//! * [`accuracy`]: the octree's picture against the exact picture of its mesh
//!   (ray/triangle hits through a BVH), for what accuracy costs in time;
//! * [`scene`]: scene files (model, camera, lights, ambient occlusion) and the
//!   passes that render only the effects a scene calls for, by secondary rays
//!   through the traversals;
//! * [`bench`](mod@bench): the thesis's Table 5.1 (5.3), with a chart under the `chart` feature;
//! * `viewer` (feature `viewer`): the interactive window, `svocast view` (5.2).
//!
//! The `svocast` binary (feature `cli`) is a thin shell over these. With
//! `--no-default-features` only the library is built.
//!
//! ```no_run
//! use svocast::{mesh::Mesh, octree::Octree, render, traverse::Algo, voxelize};
//! let mesh = Mesh::bundled();
//! let tree = Octree::from_mesh(&mesh, &voxelize::Options { levels: 8, method: Default::default(), progress: None })?;
//! let camera = render::Camera::framing(&tree.root, 320, 240);
//! let mut frame = render::Frame::default();
//! render::trace_frame(Algo::fastest(), &tree, &camera, tree.levels, render::Targets::default(), &mut frame);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

pub mod accuracy;
pub mod bake;
pub mod bench;
pub mod generate;
pub mod geom;
pub mod mesh;
pub mod octree;
pub mod render;
pub mod scene;
pub mod store;
pub mod traverse;
pub mod util;
#[cfg(feature = "viewer")]
pub mod viewer;
pub mod voxelize;
