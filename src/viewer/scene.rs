//! Where the viewer's octree comes from. The render loop takes a fresh snapshot
//! each frame and never waits on the source, so a streaming store (thesis 3.2.3:
//! pages loaded on a separate thread so rendering never stalls) can publish new
//! data by swapping the `Arc` while frames in flight keep the old one.

use crate::octree::{NodeStore, Octree};
use std::sync::Arc;

/// Figures a streaming store reports for the title bar; `None` fields are not
/// shown.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct StreamingStats {
    /// Bytes of octree data resident in memory.
    pub resident_bytes: Option<u64>,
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
}

/// A whole octree loaded before the window opens.
pub struct Loaded(pub Arc<Octree>);

impl Scene for Loaded {
    type Store = Octree;
    fn snapshot(&self) -> Arc<Octree> {
        Arc::clone(&self.0)
    }
}
