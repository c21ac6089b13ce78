//! Whole images of real models, one way of casting them against another, bit
//! for bit: the beam pass on and off ([`beam`]), the packet and ESVO
//! traversals against the scalar one ([`packet_equivalence`]), and the scene
//! passes' shadow and ambient-occlusion buffers ([`effects`]). One test
//! binary for the three because each instantiates the frame loops for every
//! traversal and leaf shape: as three crates they took 15–17 unit-seconds of
//! every test build apiece.

#[path = "../common/mod.rs"]
mod common;

mod beam;
mod effects;
mod packet_equivalence;
