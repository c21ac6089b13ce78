//! The `.svo` file.
