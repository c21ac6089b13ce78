//! Triangle meshes as the voxelizer reads them: OBJ files with MTL materials and
//! `map_Kd` textures (through tobj and image), and PLY files, ASCII or binary,
//! optionally gzip-compressed (through ply-rs-bw). Every input is validated: a
//! mesh that could not be voxelized is an error naming the file and the problem.
//! Only regular files are read (a device or FIFO named as a mesh, material
//! library or texture is refused without reading it), material libraries and
//! textures under a size cap, and memory follows what a file's data holds,
//! not what its header claims.

mod error;
mod obj;
mod ply;
mod texture;

pub use error::MeshError;
pub use obj::MTL_LIMIT;
pub use texture::{Texture, TEXTURE_FILE_LIMIT};

use glam::{Vec2, Vec3};
use std::path::Path;
use std::sync::Arc;

/// A surface material: diffuse colour (linear 0..1 per channel, as MTL `Kd`) and
/// an optional diffuse texture (`map_Kd`).
#[derive(Clone, Debug)]
pub struct Material {
    pub name: String,
    pub diffuse: [f32; 3],
    pub texture: Option<Arc<Texture>>,
}

/// Default colour of a surface with neither material nor vertex colours.
pub const DEFAULT_COLOR: [u8; 3] = [200, 200, 200];

/// An indexed triangle mesh with per-vertex attributes.
#[derive(Clone, Debug, Default)]
pub struct Mesh {
    /// Where the mesh came from, for messages.
    pub source: String,
    pub positions: Vec<Vec3>,
    /// Per-vertex texture coordinates: empty, or one per position.
    pub texcoords: Vec<Vec2>,
    /// Per-vertex colours (PLY `red green blue`): empty, or one per position.
    pub colors: Vec<[u8; 3]>,
    pub triangles: Vec<[u32; 3]>,
    /// Per-triangle index into `materials`: empty, or one per triangle.
    pub triangle_materials: Vec<u32>,
    pub materials: Vec<Material>,
}

impl Mesh {
    /// Loads an OBJ (`.obj`) or PLY (`.ply`, `.ply.gz`) file, chosen by extension,
    /// and validates it. Missing textures are warnings on stderr.
    pub fn load(path: &Path) -> Result<Mesh, MeshError> {
        if path.is_dir() {
            return Err(MeshError::new(path, "is a directory, not a mesh file (.obj, .ply or .ply.gz)"));
        }
        let name = path.to_string_lossy().to_lowercase();
        let mesh = if name.ends_with(".obj") {
            obj::load(path)?
        } else if name.ends_with(".ply") || name.ends_with(".ply.gz") {
            ply::load(path)?
        } else {
            return Err(MeshError::new(path, "unknown mesh format (expected .obj, .ply or .ply.gz)"));
        };
        mesh.validate()?;
        Ok(mesh)
    }

    /// The bundled default model (the Stanford bunny, assets/bunny.obj), compiled
    /// into the binary so that `svocast render` works without any file.
    pub fn bundled() -> Mesh {
        const BUNNY: &str = include_str!("../../assets/bunny.obj");
        let mut warnings = Vec::new();
        obj::parse(Path::new("assets/bunny.obj"), BUNNY, &mut warnings).expect("the bundled model parses")
    }

    /// Checks that the mesh can be voxelized: at least one triangle, finite
    /// coordinates, indices in range, attribute arrays of matching lengths, a
    /// bounding box of non-zero extent.
    pub fn validate(&self) -> Result<(), MeshError> {
        let err = |msg: String| Err(MeshError::new(Path::new(&self.source), msg));
        if self.triangles.is_empty() {
            return err("mesh has no triangles".into());
        }
        if let Some(i) = self.positions.iter().position(|p| !p.is_finite()) {
            return err(format!("vertex {i} has a non-finite coordinate ({})", self.positions[i]));
        }
        let n = self.positions.len() as u64;
        for (t, tri) in self.triangles.iter().enumerate() {
            if let Some(&bad) = tri.iter().find(|&&i| i as u64 >= n) {
                return err(format!("triangle {t} refers to vertex {bad}, but the mesh has {n} vertices"));
            }
        }
        if !self.texcoords.is_empty() && self.texcoords.len() != self.positions.len() {
            return err("texture coordinate count differs from vertex count".into());
        }
        if let Some(i) = self.texcoords.iter().position(|t| !t.is_finite()) {
            return err(format!("texture coordinate {i} is not finite"));
        }
        if !self.colors.is_empty() && self.colors.len() != self.positions.len() {
            return err("vertex colour count differs from vertex count".into());
        }
        if !self.triangle_materials.is_empty() {
            if self.triangle_materials.len() != self.triangles.len() {
                return err("material count differs from triangle count".into());
            }
            let m = self.materials.len() as u32;
            if let Some(t) = self.triangle_materials.iter().position(|&i| i >= m && i != u32::MAX) {
                return err(format!("triangle {t} refers to a missing material"));
            }
        }
        let (lo, hi) = self.bounds();
        if (hi - lo).max_element() <= 0.0 {
            return err("mesh has zero extent (all vertices coincide)".into());
        }
        Ok(())
    }

    /// Bounding box of the vertices that triangles use.
    pub fn bounds(&self) -> (Vec3, Vec3) {
        let mut lo = Vec3::splat(f32::INFINITY);
        let mut hi = Vec3::splat(f32::NEG_INFINITY);
        for tri in &self.triangles {
            for &i in tri {
                let p = self.positions[i as usize];
                lo = lo.min(p);
                hi = hi.max(p);
            }
        }
        (lo, hi)
    }

    /// A warning when f32 cannot hold this mesh's vertices finely enough for
    /// `levels`: far from the origin (the bunny moved by 1e7) the step between
    /// neighbouring f32 values is larger than a leaf voxel, so the vertices
    /// were already snapped to a coarse grid when they were read and the model
    /// shows in slabs. `None` when every vertex is held to within half a leaf.
    pub fn precision_warning(&self, levels: u32) -> Option<String> {
        let (lo, hi) = self.bounds();
        let far = lo.abs().max(hi.abs()).max_element();
        let extent = (hi - lo).max_element();
        // The spacing of f32 values at `far` (an upper bound within its binade).
        let step = far * f32::EPSILON;
        let leaf = extent * 0.5f32.powi(levels as i32);
        let coarse = step.is_finite() && leaf.is_finite() && step > 0.5 * leaf;
        if !coarse {
            return None;
        }
        Some(format!(
            "{}: vertices lie up to {far:e} from the origin, where f32 holds coordinates only to steps of \
             {step:.3e}, coarser than the {leaf:.3e} leaf voxels at {levels} levels: the model shows in slabs; \
             move it near the origin (or voxelize fewer levels)",
            self.source
        ))
    }

    /// Whether any triangle's colour varies across its surface (a texture or
    /// vertex colours); flat-coloured meshes skip per-sample colour lookups.
    pub fn has_varying_color(&self) -> bool {
        !self.colors.is_empty()
            || (!self.texcoords.is_empty() && self.materials.iter().any(|m| m.texture.is_some()))
    }

    /// The surface colour of triangle `tri` at barycentric coordinates `bary`
    /// (weights of its three vertices): the diffuse texture at the interpolated
    /// UV, else interpolated vertex colours, else the material colour.
    pub fn color_at(&self, tri: usize, bary: Vec3) -> [u8; 3] {
        let [a, b, c] = self.triangles[tri];
        let material = self.triangle_materials.get(tri).and_then(|&m| self.materials.get(m as usize));
        if let Some(m) = material {
            if let (Some(tex), false) = (&m.texture, self.texcoords.is_empty()) {
                let uv = self.texcoords[a as usize] * bary.x
                    + self.texcoords[b as usize] * bary.y
                    + self.texcoords[c as usize] * bary.z;
                return tex.sample(uv);
            }
        }
        if !self.colors.is_empty() {
            let f = |i: u32| Vec3::from(self.colors[i as usize].map(|v| v as f32));
            let v = f(a) * bary.x + f(b) * bary.y + f(c) * bary.z;
            return v.to_array().map(|x| x.round().clamp(0.0, 255.0) as u8);
        }
        match material {
            Some(m) => m.diffuse.map(|x| (x.clamp(0.0, 1.0) * 255.0).round() as u8),
            None => DEFAULT_COLOR,
        }
    }

    /// The geometric (face) normal of triangle `tri`, unit length, or zero for a
    /// degenerate triangle. Scale-free: the cross product of edges of 1e-16
    /// underflows f32 (of 1e20, overflows), so there the edges are made unit
    /// first; ordinary triangles give the same bits as the plain formula.
    pub fn face_normal(&self, tri: usize) -> Vec3 {
        let [a, b, c] = self.triangles[tri].map(|i| self.positions[i as usize]);
        let n = (b - a).cross(c - a);
        if n.length_squared().is_normal() {
            return n.normalize();
        }
        crate::geom::unit_or_zero(crate::geom::unit_or_zero(b - a).cross(crate::geom::unit_or_zero(c - a)))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn triangle(scale: f32, offset: f32) -> Mesh {
        let p = [Vec3::ZERO, Vec3::X, Vec3::new(0.0, 2.0, 0.0)].map(|v| v * scale + Vec3::splat(offset));
        Mesh {
            positions: p.to_vec(),
            triangles: vec![[0, 1, 2]],
            source: "t.obj".into(),
            ..Default::default()
        }
    }

    #[test]
    fn face_normals_do_not_depend_on_scale() {
        assert_eq!(triangle(1.0, 0.0).face_normal(0), Vec3::Z);
        for s in [1e-15f32, 1e-20, 1e-30, 1e20, 1e30] {
            let n = triangle(s, 0.0).face_normal(0);
            assert!((n - Vec3::Z).length() < 1e-6, "scale {s}: {n}");
        }
        let flat = Mesh { positions: vec![Vec3::ONE; 3], triangles: vec![[0, 1, 2]], ..Default::default() };
        assert_eq!(flat.face_normal(0), Vec3::ZERO, "a degenerate triangle has none");
    }

    #[test]
    fn coordinates_too_far_out_for_f32_are_warned_about() {
        assert_eq!(triangle(1.0, 0.0).precision_warning(21), None);
        assert_eq!(triangle(1e-30, 0.0).precision_warning(12), None, "small is not imprecise");
        assert_eq!(triangle(10.0, 1e3).precision_warning(9), None);
        let w = triangle(10.0, 1e7).precision_warning(9).expect("a warning");
        assert!(w.starts_with("t.obj: ") && w.contains("shows in slabs") && w.contains("9 levels"), "{w}");
        // The same mesh is fine at few enough levels.
        assert_eq!(triangle(10.0, 1e7).precision_warning(2), None);
    }
}
