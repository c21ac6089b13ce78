//! The exact picture: the camera's rays against the source mesh's triangles,
//! through obvhs's compressed wide BVH, so that svocast measures its own
//! error without an outside tool. The rays are [`Camera::ray_dir`]'s, the same
//! as every traversal's; a hit's depth is the distance from the eye (the
//! direction is unit length), as in the depth target.

use crate::mesh::Mesh;
use crate::render::Camera;
use glam::{DVec3, Vec3};
use glam_bvh::Vec3A;
use obvhs::cwbvh::{builder::build_cwbvh_from_tris, CwBvh};
use obvhs::ray::{Ray, RayHit};
use obvhs::triangle::Triangle;
use obvhs::BvhBuildParams;
use rayon::prelude::*;

/// The source mesh, ready to be cast against.
pub struct Reference {
    bvh: CwBvh,
    /// Vertices in f64, in the BVH's primitive order (a leaf's triangles are
    /// read in turn).
    tris: Vec<[DVec3; 3]>,
    /// Unit face normals in the same order (zero for degenerate triangles).
    normals: Vec<Vec3>,
}

/// The reference's picture: per pixel, rows top to bottom.
#[derive(Clone, Debug, Default)]
pub struct RefFrame {
    pub width: u32,
    pub height: u32,
    /// Distance from the eye to the nearest triangle; +∞ for a miss.
    pub depth: Vec<f32>,
    /// The hit triangle's unit face normal (zero for a miss).
    pub normal: Vec<Vec3>,
}

impl RefFrame {
    pub fn hit_pixels(&self) -> usize {
        self.depth.iter().filter(|d| d.is_finite()).count()
    }
}

fn a(v: Vec3) -> Vec3A {
    Vec3A::new(v.x, v.y, v.z)
}

impl Reference {
    pub fn new(mesh: &Mesh) -> Reference {
        let tris: Vec<Triangle> = mesh
            .triangles
            .iter()
            .map(|t| {
                let p = t.map(|i| a(mesh.positions[i as usize]));
                Triangle { v0: p[0], v1: p[1], v2: p[2] }
            })
            .collect();
        let bvh = build_cwbvh_from_tris(&tris, BvhBuildParams::medium_build(), &mut Default::default());
        let order = &bvh.primitive_indices;
        let normals = order.iter().map(|&i| mesh.face_normal(i as usize)).collect();
        let tris = order
            .iter()
            .map(|&i| mesh.triangles[i as usize].map(|v| mesh.positions[v as usize].as_dvec3()))
            .collect();
        Reference { bvh, tris, normals }
    }

    /// The nearest hit along the ray from `origin` in the unit direction
    /// `dir`: its distance and the triangle's face normal.
    pub fn hit(&self, origin: Vec3, dir: Vec3) -> Option<(f32, Vec3)> {
        let ray = Ray::new_inf(a(origin), a(dir));
        let mut hit = RayHit::none();
        let (o, d) = (origin.as_dvec3(), dir.as_dvec3());
        self.bvh
            .ray_traverse(ray, &mut hit, |ray, id| {
                let t = intersect(&self.tris[id], o, d);
                if t <= ray.tmax as f64 {
                    t as f32
                } else {
                    f32::INFINITY
                }
            })
            .then(|| (hit.t, self.normals[hit.primitive_id as usize]))
    }

    /// Casts every pixel of `camera`, rows in parallel.
    pub fn cast(&self, camera: &Camera) -> RefFrame {
        let (w, h) = (camera.width, camera.height);
        let rows: Vec<Vec<(f32, Vec3)>> = (0..h)
            .into_par_iter()
            .map(|y| {
                (0..w)
                    .map(|x| {
                        self.hit(camera.eye, camera.ray_dir(x, y)).unwrap_or((f32::INFINITY, Vec3::ZERO))
                    })
                    .collect()
            })
            .collect();
        let (depth, normal) = rows.into_iter().flatten().unzip();
        RefFrame { width: w, height: h, depth, normal }
    }
}

/// Möller–Trumbore in f64 (obvhs's `intersect_embree` returns its distance
/// unnormalised, and its f32 test leaves gaps along shared edges): the
/// distance along `d` (unit) to the triangle, +∞ for a miss. In f64 the
/// rounding is far below the f32 inputs' own steps, so a ray through a
/// shared edge finds one of the two triangles.
fn intersect(p: &[DVec3; 3], o: DVec3, d: DVec3) -> f64 {
    let (e1, e2) = (p[1] - p[0], p[2] - p[0]);
    let q = d.cross(e2);
    let det = e1.dot(q);
    if det == 0.0 {
        return f64::INFINITY;
    }
    let inv = 1.0 / det;
    let s = o - p[0];
    let u = s.dot(q) * inv;
    let r = s.cross(e1);
    let v = d.dot(r) * inv;
    let t = e2.dot(r) * inv;
    if u >= 0.0 && v >= 0.0 && u + v <= 1.0 && t > 0.0 {
        t
    } else {
        f64::INFINITY
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Möller–Trumbore against every triangle, in f64: what the BVH must find.
    fn brute(mesh: &Mesh, o: Vec3, d: Vec3) -> Option<f64> {
        let (o, d) = (o.as_dvec3(), d.as_dvec3());
        let mut best: Option<f64> = None;
        for t in &mesh.triangles {
            let [p0, p1, p2] = t.map(|i| mesh.positions[i as usize].as_dvec3());
            let (e1, e2) = (p1 - p0, p2 - p0);
            let q = d.cross(e2);
            let det = e1.dot(q);
            if det.abs() < 1e-300 {
                continue;
            }
            let s = o - p0;
            let u = s.dot(q) / det;
            let r = s.cross(e1);
            let v = d.dot(r) / det;
            let dist = e2.dot(r) / det;
            if u >= 0.0 && v >= 0.0 && u + v <= 1.0 && dist > 0.0 && best.is_none_or(|b| dist < b) {
                best = Some(dist);
            }
        }
        best
    }

    #[test]
    fn the_bvh_finds_the_nearest_triangle() {
        let mesh = Mesh::bundled();
        let root = crate::voxelize::root_cube(&mesh);
        let camera = Camera::framing(&root, 40, 30);
        let r = Reference::new(&mesh);
        let frame = r.cast(&camera);
        let mut hits = 0;
        for y in 0..30 {
            for x in 0..40 {
                let got = frame.depth[(y * 40 + x) as usize];
                let want = brute(&mesh, camera.eye, camera.ray_dir(x, y));
                match want {
                    // Rays within float rounding of an edge may go either way.
                    Some(t) => {
                        hits += 1;
                        assert!(
                            (got as f64 - t).abs() <= 1e-5 * t || !got.is_finite(),
                            "pixel {x},{y}: {got} against {t}"
                        );
                    }
                    None => assert!(!got.is_finite(), "pixel {x},{y}: a hit at {got} where no triangle is"),
                }
            }
        }
        assert!(hits > 200, "the bunny fills the view: {hits} hits");
        assert!(frame.hit_pixels() as i64 >= hits - 2);
    }
}
