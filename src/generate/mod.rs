//! Procedural test models. The thesis benchmarks (section 5.3, Table 5.1) a
//! surface model and Laine's HAIRBALL, chosen for its volumetric tangle of thin
//! strands; [`hairball`](fn@hairball) generates a model of that kind, since the original is
//! not redistributable here.

pub mod hairball;

pub use hairball::{hairball, write_obj, HairballOptions};
