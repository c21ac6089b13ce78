//! Where the viewer's octree comes from. The render loop takes a fresh snapshot
//! each frame and never waits on the source, so a streaming store (thesis 3.2.3:
//! pages loaded on a separate thread so rendering never stalls) can publish new
//! data by swapping the `Arc` while frames in flight keep the old one.

use crate::octree::{NodeStore, Octree};
use crate::render::Camera;
use crate::store::{Request, Snapshot, Streamer};
use std::sync::Arc;

/// Figures a streaming store reports for the title bar; `None` fields are not
/// shown.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct StreamingStats {
    /// Bytes of octree data resident in memory.
    pub resident_bytes: Option<u64>,
    /// The most octree data the store holds (its memory budget, in whole pages).
    pub budget_bytes: Option<u64>,
    /// Page loads requested but not yet resident.
    pub pending_loads: Option<u64>,
}

/// A source of immutable octree snapshots.
pub trait Scene: Send + Sync {
    type Store: NodeStore + Send + Sync + ?Sized;
    /// The data to render the next frame from; must not block on loading.
    fn snapshot(&self) -> Arc<Self::Store>;
    fn streaming(&self) -> StreamingStats {
        StreamingStats::default()
    }
    /// Called after each frame with the camera and the depth the viewer wants
    /// (its level of detail); a streaming source asks its loader for it.
    fn after_frame(&self, _camera: &Camera, _depth: u32) {}
}

/// An .svo file streamed through the page store: a loader thread pages
/// subspaces in for the view while frames render from published snapshots.
pub struct Streamed(pub Streamer);

impl Scene for Streamed {
    type Store = Snapshot;
    fn snapshot(&self) -> Arc<Snapshot> {
        self.0.snapshot()
    }
    fn streaming(&self) -> StreamingStats {
        StreamingStats {
            resident_bytes: Some(self.0.snapshot().resident_bytes()),
            budget_bytes: Some(self.0.capacity_bytes()),
            pending_loads: Some(self.0.pending() as u64),
        }
    }
    fn after_frame(&self, camera: &Camera, depth: u32) {
        self.0.request(Request { eye: camera.eye, frustum: Some(camera.frustum_planes()), depth });
    }
}

/// A whole octree loaded before the window opens.
pub struct Loaded(pub Arc<Octree>);

impl Scene for Loaded {
    type Store = Octree;
    fn snapshot(&self) -> Arc<Octree> {
        Arc::clone(&self.0)
    }
}
