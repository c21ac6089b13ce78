//! What accuracy costs in time (the user's first ask; thesis 5.2 measures
//! only speed and memory): the octree's picture against the exact picture of
//! the mesh it came from ([`mod@reference`]), for each voxel resolution, method
//! and stop depth, beside the time and memory each costs.
//!
//! Errors are measured on the same rays: a pixel the mesh covers but the
//! octree misses is *missed*, the opposite *extra* (both as shares of the
//! mesh's hit pixels, the silhouette mismatch); where both hit, the depth
//! error is the distance between the two hits along the ray, in world units
//! and in voxels of the tree's leaf size, and the normal error is the angle
//! between the node's normal and the hit triangle's.

#[cfg(feature = "chart")]
pub mod chart;
pub mod reference;

pub use reference::{RefFrame, Reference};

use crate::geom::{oct_decode, RootCube};
use crate::octree::NodeStore;
use crate::render::{Bounds, Camera, Frame};
use crate::traverse::Hit;
use glam::Vec3;

/// The errors of one or more frames, pixel by pixel.
#[derive(Clone, Debug, Default)]
pub struct Errors {
    /// Pixels where the mesh is hit.
    pub reference_hits: u64,
    /// Pixels the octree hits and the mesh does not.
    pub extra: u64,
    /// Pixels the mesh covers and the octree does not.
    pub missed: u64,
    /// |octree depth − mesh depth| (world units) where both hit.
    pub depth: Vec<f32>,
    /// Angle (degrees) between the node's normal and the triangle's.
    pub normal_deg: Vec<f32>,
}

impl Errors {
    /// Adds `frame` (traced with its depth target on `store`) against the
    /// reference's picture of the same camera.
    pub fn add<S: NodeStore + ?Sized>(&mut self, frame: &Frame, reference: &RefFrame, store: &S) {
        assert_eq!(frame.depth.len(), reference.depth.len(), "frames of one camera, with depth");
        for (i, (&node, &truth)) in frame.index.iter().zip(&reference.depth).enumerate() {
            let hit = node != Hit::MISS_NODE;
            match (hit, truth.is_finite()) {
                (true, true) => {
                    self.reference_hits += 1;
                    self.depth.push((frame.depth[i] - truth).abs());
                    let n = oct_decode(store.node(node).normal);
                    let m = reference.normal[i];
                    if m != Vec3::ZERO {
                        self.normal_deg.push(n.dot(m).clamp(-1.0, 1.0).acos().to_degrees());
                    }
                }
                (true, false) => self.extra += 1,
                (false, true) => {
                    self.reference_hits += 1;
                    self.missed += 1;
                }
                (false, false) => {}
            }
        }
    }

    /// The summary at leaf size `voxel` (world units).
    pub fn summary(&mut self, voxel: f32) -> Summary {
        self.depth.sort_unstable_by(f32::total_cmp);
        self.normal_deg.sort_unstable_by(f32::total_cmp);
        let q = |v: &[f32], p: f64| {
            if v.is_empty() {
                f64::NAN
            } else {
                v[((v.len() - 1) as f64 * p).round() as usize] as f64
            }
        };
        let share =
            |n: u64| if self.reference_hits == 0 { 0.0 } else { n as f64 / self.reference_hits as f64 };
        let (median, p90, p99) = (q(&self.depth, 0.5), q(&self.depth, 0.9), q(&self.depth, 0.99));
        let v = voxel as f64;
        Summary {
            reference_hits: self.reference_hits,
            extra_hit_share: share(self.extra),
            missed_hit_share: share(self.missed),
            median_world: median,
            p90_world: p90,
            p99_world: p99,
            median_vox: median / v,
            p90_vox: p90 / v,
            p99_vox: p99 / v,
            normal_median_deg: q(&self.normal_deg, 0.5),
        }
    }
}

/// Error statistics of [`Errors`].
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Summary {
    pub reference_hits: u64,
    pub extra_hit_share: f64,
    pub missed_hit_share: f64,
    pub median_world: f64,
    pub p90_world: f64,
    pub p99_world: f64,
    pub median_vox: f64,
    pub p90_vox: f64,
    pub p99_vox: f64,
    pub normal_median_deg: f64,
}

/// The colours of an error heat map ([`error_image`]).
pub mod heat {
    /// Neither the octree nor the mesh is hit.
    pub const BACKGROUND: [u8; 3] = [0, 0, 0];
    /// The octree hits where the mesh does not (an extra silhouette pixel).
    pub const EXTRA: [u8; 3] = [230, 25, 25];
    /// The mesh is hit where the octree is not (a hole).
    pub const MISSED: [u8; 3] = [255, 255, 255];
    /// Both hit: the depth error's ramp (viridis), from [`LOW_VOX`] voxel or
    /// less to [`HIGH_VOX`] voxels or more, on a log scale so that a plane
    /// leaf's hundredths of a voxel and a cube's voxels both show.
    pub const RAMP: [[u8; 3]; 5] =
        [[68, 1, 84], [59, 82, 139], [33, 145, 140], [94, 201, 98], [253, 231, 37]];
    pub const LOW_VOX: f32 = 1.0 / 64.0;
    pub const HIGH_VOX: f32 = 4.0;
}

/// The heat-map colour of a depth error of `vox` voxels.
fn ramp(vox: f32) -> [u8; 3] {
    let (lo, hi) = (heat::LOW_VOX.log2(), heat::HIGH_VOX.log2());
    // NaN (an error of 0/0 cannot occur: `vox` is finite) and 0 go to the low end.
    let x =
        ((vox.max(heat::LOW_VOX).log2() - lo) / (hi - lo)).clamp(0.0, 1.0) * (heat::RAMP.len() - 1) as f32;
    let i = (x as usize).min(heat::RAMP.len() - 2);
    let f = x - i as f32;
    let (a, b) = (heat::RAMP[i], heat::RAMP[i + 1]);
    std::array::from_fn(|k| (a[k] as f32 + (b[k] as f32 - a[k] as f32) * f).round() as u8)
}

/// The per-pixel error of `frame` (traced with its depth target) against the
/// reference's picture of the same camera, as RGB8 rows, top to bottom: the
/// depth error in voxels of size `voxel` on the [`heat`] ramp where both hit,
/// [`heat::EXTRA`] and [`heat::MISSED`] where only one does, where a user would
/// rather look than read.
pub fn error_image(frame: &Frame, reference: &RefFrame, voxel: f32) -> Vec<u8> {
    assert_eq!(frame.depth.len(), reference.depth.len(), "frames of one camera, with depth");
    let mut rgb = Vec::with_capacity(frame.depth.len() * 3);
    for (&d, &truth) in frame.depth.iter().zip(&reference.depth) {
        let c = match (d.is_finite(), truth.is_finite()) {
            (true, true) => ramp((d - truth).abs() / voxel),
            (true, false) => heat::EXTRA,
            (false, true) => heat::MISSED,
            (false, false) => heat::BACKGROUND,
        };
        rgb.extend_from_slice(&c);
    }
    rgb
}

/// The leaf size of a tree of `levels` in `root`.
pub fn voxel_size(root: &RootCube, levels: u32) -> f32 {
    root.size / (1u64 << levels) as f32
}

/// The views accuracy is measured from, `n` of them: the Embree harness's
/// framing ([`Camera::framing`], the figures the project quotes), a close-up
/// of the same view at a third of the distance, a grazing view along the
/// model's base from the side, then views circling the model.
pub fn cameras(root: &RootCube, bounds: &Bounds, n: usize, width: u32, height: u32) -> Vec<Camera> {
    let framed = Camera::framing(root, width, height);
    let mut out = vec![framed];
    if n > 1 {
        let eye = framed.target + (framed.eye - framed.target) / 3.0;
        out.push(Camera::new(eye, framed.target, Vec3::Y, framed.fov_deg, width, height));
    }
    if n > 2 {
        // Level with the bottom tenth of the model, looking across it.
        let c = bounds.center();
        let h = bounds.min.y + 0.1 * (bounds.max.y - bounds.min.y);
        let target = Vec3::new(c.x, h, c.z);
        let eye = target + Vec3::X * 1.2 * root.size + Vec3::Y * 0.02 * root.size;
        out.push(Camera::new(eye, target, Vec3::Y, framed.fov_deg, width, height));
    }
    for k in 3..n {
        let a = (k - 3) as f32 / (n - 3) as f32 * std::f32::consts::TAU + 0.5;
        let c = bounds.center();
        let eye = c + Vec3::new(a.sin(), 0.45, a.cos()) * 1.4 * root.size;
        out.push(Camera::new(eye, c, Vec3::Y, framed.fov_deg, width, height));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::Mesh;
    use crate::octree::Octree;
    use crate::render::{model_bounds, trace_frame, Targets};
    use crate::traverse::Algo;
    use crate::voxelize::{Method, Options};

    /// Measured on the bunny: finer leaves sit closer to the surface, and cube
    /// leaves of the conservative method are never more than a few voxels
    /// off where both hit (a voxel's diagonal, plus grazing entries).
    #[test]
    fn errors_shrink_with_the_voxels_and_stay_within_them() {
        let mesh = Mesh::bundled();
        let reference = Reference::new(&mesh);
        let mut medians = Vec::new();
        for levels in [5, 7] {
            let tree =
                Octree::from_mesh(&mesh, &Options { levels, method: Method::Conservative, progress: None })
                    .unwrap();
            let cams = cameras(&tree.root, &model_bounds(&tree), 3, 64, 48);
            let mut e = Errors::default();
            for cam in &cams {
                let mut frame = Frame::default();
                trace_frame(Algo::Scalar, &tree, cam, levels, Targets::default(), &mut frame);
                e.add(&frame, &reference.cast(cam), &tree);
            }
            let s = e.summary(voxel_size(&tree.root, levels));
            assert!(s.reference_hits > 1000, "{s:?}");
            // Conservative cubes cover the surface: they miss almost nothing.
            assert!(s.missed_hit_share < 0.01, "{levels} levels: {s:?}");
            assert!(s.median_vox < 2.0 && s.median_vox > 0.0, "{levels} levels: {s:?}");
            medians.push(s.median_world);
        }
        assert!(medians[1] < medians[0] * 0.5, "7 levels is closer than 5: {medians:?}");
    }

    #[test]
    fn the_heat_map_tells_each_kind_of_error_apart() {
        let v = 0.5;
        let frame = Frame {
            width: 6,
            height: 1,
            index: vec![1, 1, 1, 1, Hit::MISS_NODE, Hit::MISS_NODE],
            depth: vec![2.0, 2.0 + v / 8.0, 2.0 + 100.0 * v, 3.0, f32::INFINITY, f32::INFINITY],
            ..Frame::default()
        };
        let inf = f32::INFINITY;
        let reference = RefFrame {
            width: 6,
            height: 1,
            depth: vec![2.0, 2.0, 2.0, inf, 1.0, inf],
            normal: vec![Vec3::Z; 6],
        };
        let rgb = error_image(&frame, &reference, v);
        let px: Vec<[u8; 3]> = rgb.chunks(3).map(|c| [c[0], c[1], c[2]]).collect();
        assert_eq!(px[0], heat::RAMP[0], "no error is the ramp's low end");
        assert_eq!(px[2], heat::RAMP[4], "errors past HIGH_VOX saturate");
        // An eighth of a voxel lies strictly inside the ramp, between its ends.
        assert!(px[1] != heat::RAMP[0] && px[1] != heat::RAMP[4], "{:?}", px[1]);
        assert_eq!(&px[3..], &[heat::EXTRA, heat::MISSED, heat::BACKGROUND]);
        // The ramp rises monotonically in its green channel up to its last stop.
        let greens: Vec<u8> = [0.01, 0.05, 0.2, 0.8, 3.0].iter().map(|&e| ramp(e)[1]).collect();
        assert!(greens.windows(2).all(|w| w[0] < w[1]), "{greens:?}");
    }

    #[test]
    fn a_picture_equal_to_the_reference_has_no_error() {
        let mesh = Mesh::bundled();
        let tree =
            Octree::from_mesh(&mesh, &Options { levels: 4, method: Method::Conservative, progress: None })
                .unwrap();
        let cam = Camera::framing(&tree.root, 32, 24);
        let mut frame = Frame::default();
        trace_frame(Algo::Scalar, &tree, &cam, 4, Targets::default(), &mut frame);
        // A reference that is the octree's own picture.
        let fake = RefFrame {
            width: 32,
            height: 24,
            depth: frame.depth.clone(),
            normal: frame
                .index
                .iter()
                .map(|&i| if i == Hit::MISS_NODE { Vec3::ZERO } else { oct_decode(tree.node(i).normal) })
                .collect(),
        };
        let mut e = Errors::default();
        e.add(&frame, &fake, &tree);
        let s = e.summary(1.0);
        assert_eq!((s.extra_hit_share, s.missed_hit_share, s.p99_world), (0.0, 0.0, 0.0));
        assert!(s.normal_median_deg < 0.1);
        assert_eq!(s.reference_hits as usize, frame.hit_pixels());
    }
}
