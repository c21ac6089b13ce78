//! PLY input through ply-rs-bw (skeleton: implemented by the mesh-input work).
use super::{Mesh, MeshError};
use std::path::Path;

pub fn load(path: &Path) -> Result<Mesh, MeshError> {
    Err(MeshError::new(path, "PLY input not implemented yet"))
}
