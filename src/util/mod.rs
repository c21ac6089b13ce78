//! Support code shared by the pipeline stages: Morton codes, atomic file output,
//! PFM images, timing statistics.

pub mod atomic;
pub mod mem;
pub mod morton;
pub mod pfm;
pub mod stats;
