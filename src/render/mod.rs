//! Rendering (thesis 4.2): a pinhole camera casts one ray per pixel into the
//! octree, filling the thesis's two render targets, a node-index buffer and a
//! depth buffer; a deferred pass then shades each pixel from its node's storage
//! data. Tiles of pixels are the rayon work items; [`framing`] places the
//! default camera; [`output`] writes pictures and targets to files; `chart`
//! (feature `chart`) holds what the charts of `bench` and `accuracy` share.

pub mod beam;
mod camera;
#[cfg(feature = "chart")]
pub mod chart;
mod frame;
pub mod framing;
pub mod output;
mod shade;

pub use camera::{Camera, LOD_HYSTERESIS};
pub use frame::{
    time_frames, trace_frame, trace_frame_shaped, trace_frame_with, warm_up, Frame, Targets, WARM_UP_S,
};
pub use framing::{model_bounds, Bounds, DEFAULT_FOV};
pub use output::{ImageFormat, OutputError};
pub use shade::{pack, shade, unpack, Shading, View};
