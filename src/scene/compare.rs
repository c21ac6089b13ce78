//! A light's shadows against the same shadows cast on the source mesh: the
//! exact reference ([`crate::accuracy::Reference`], ray/triangle through a
//! BVH) casts the camera's rays, then from each hit a shadow ray towards the
//! light, and the octree's light states ([`super::effects::shadow_pass`]) are
//! compared pixel by pixel where both pictures hit.

use super::effects::{face_forward, light_state};
use super::Light;
use crate::accuracy::{RefFrame, Reference};
use crate::render::{Camera, Frame};
use crate::traverse::Hit;
use glam::Vec3;
use rayon::prelude::*;
use serde::Serialize;

/// How the octree's light states compare with the mesh's.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct LightComparison {
    /// Pixels both the octree and the mesh hit.
    pub both_hit: u64,
    /// Of those, lit in the mesh's picture (facing the light, shadow ray free).
    pub lit_mesh: u64,
    /// Of those, lit in the octree's.
    pub lit_octree: u64,
    /// Of those, lit in one picture and not in the other.
    pub disagree: u64,
}

impl LightComparison {
    /// The share of lit pixels that disagree: pixels lit in one picture and not
    /// the other, over pixels lit in either.
    pub fn disagree_share(&self) -> f64 {
        let either = (self.lit_mesh + self.lit_octree + self.disagree) / 2;
        self.disagree as f64 / either.max(1) as f64
    }
}

/// Whether the mesh's hit `hit` (unit face normal `n`, seen along `d`) is lit
/// by `light`: it faces the light and a shadow ray, started `eps` off the
/// surface along the eye-facing normal, reaches it.
pub fn mesh_lit(reference: &Reference, light: &Light, hit: Vec3, n: Vec3, d: Vec3, eps: f32) -> bool {
    let n = face_forward(n, d);
    if light.toward(hit).is_none_or(|(l, _)| n.dot(l) <= 0.0) {
        return false;
    }
    let origin = hit + n * eps;
    let Some((l, dist)) = light.toward(origin) else { return false };
    match reference.hit(origin, l) {
        Some((t, _)) => t >= dist,
        None => true,
    }
}

/// Compares `states` (the octree's light states of `frame` towards `light`)
/// with the mesh's, cast by `reference` from `camera`; `eps` is the mesh
/// shadow rays' offset off the surface (world units).
pub fn compare_light(
    reference: &Reference,
    camera: &Camera,
    frame: &Frame,
    states: &[u8],
    light: &Light,
    eps: f32,
) -> (LightComparison, RefFrame) {
    let mesh = reference.cast(camera);
    let w = camera.width;
    let c = (0..frame.index.len())
        .into_par_iter()
        .map(|p| {
            let mut c = LightComparison::default();
            if frame.index[p] == Hit::MISS_NODE || !mesh.depth[p].is_finite() {
                return c;
            }
            let (x, y) = (p as u32 % w, p as u32 / w);
            let d = camera.ray_dir(x, y);
            let lit_m = mesh_lit(reference, light, camera.eye + d * mesh.depth[p], mesh.normal[p], d, eps);
            let lit_o = states[p] == light_state::LIT;
            c.both_hit = 1;
            c.lit_mesh = lit_m as u64;
            c.lit_octree = lit_o as u64;
            c.disagree = (lit_m != lit_o) as u64;
            c
        })
        .reduce(LightComparison::default, |a, b| LightComparison {
            both_hit: a.both_hit + b.both_hit,
            lit_mesh: a.lit_mesh + b.lit_mesh,
            lit_octree: a.lit_octree + b.lit_octree,
            disagree: a.disagree + b.disagree,
        });
    (c, mesh)
}
