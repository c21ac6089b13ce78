//! The interactive viewer, `svocast view`: the counterpart of the thesis's demo
//! application (section 5.2, figures 5.4–5.7). A window shows the octree ray cast
//! every frame; keys fly the camera, change the traversal stop depth (by hand or
//! by automatic level of detail), pick what the deferred pass shows (shaded,
//! normals, depth near and far, node index, traversal cost) and cycle the
//! traversal algorithm. Scripts drive the same key handling for tests and timing.
//!
//! * [`controls`]: the state the keys change, the key bindings and automatic LOD;
//! * [`script`]: the `--script` command language;
//! * [`scene`]: octree snapshots the loop renders from, so loading never stalls it;
//! * [`app`]: the window loop.

pub mod app;
pub mod controls;
pub mod scene;
pub mod script;

pub use app::{check_display, run, Options};
pub use controls::{help_text, lod_depth, Controls, HELP};
pub use scene::{Loaded, Scene, Streamed, StreamingStats};
