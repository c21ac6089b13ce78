//! The default view of a model (the camera of thesis 4.2, placed for a user who
//! gave none): the whole model in the picture, centred, clear of every border,
//! for any picture size and field of view. `svocast render` and `svocast view`
//! both start from it.
//!
//! The rule: look at the centre of the model's bounding box from the direction
//! (0.25, 0.2, 1) (right, up, back of the up vector; the Embree harness's
//! direction, so pictures keep their familiar angle), from the nearest distance
//! at which all eight corners of the box project inside the central
//! [`FIT_MARGIN`] of the picture, across and up. The box is convex and so is the
//! view frustum, so the whole box, and the model in it, is then in view. The box
//! is that of the occupied cells at depth [`BOUNDS_DEPTH`] (or the leaves, if
//! shallower): it holds every leaf, and is at most one such cell larger than the
//! model on each side.

use super::Camera;
use crate::geom::child_planes;
use crate::geom::RootCube;
use crate::octree::NodeStore;
use glam::Vec3;

/// Fraction of the picture's half-width and half-height the bounding box may
/// reach: the rest is a border the model never touches.
pub const FIT_MARGIN: f32 = 0.9;

/// The default vertical field of view, degrees (`svocast render`'s and
/// `svocast view`'s; the Embree harness's too).
pub const DEFAULT_FOV: f32 = 40.0;

/// Depth of the cells whose union bounds the model: 1/64 of the root cube,
/// and at most 8^6 cells to visit however deep the tree.
pub const BOUNDS_DEPTH: u32 = 6;

/// An axis-aligned box in world space.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Bounds {
    pub min: Vec3,
    pub max: Vec3,
}

impl Bounds {
    pub fn center(&self) -> Vec3 {
        0.5 * (self.min + self.max)
    }

    pub fn corners(&self) -> [Vec3; 8] {
        let (a, b) = (self.min, self.max);
        std::array::from_fn(|i| {
            Vec3::new(
                if i & 4 != 0 { b.x } else { a.x },
                if i & 2 != 0 { b.y } else { a.y },
                if i & 1 != 0 { b.z } else { a.z },
            )
        })
    }
}

impl From<RootCube> for Bounds {
    fn from(c: RootCube) -> Bounds {
        Bounds { min: c.min, max: c.max() }
    }
}

/// The bounding box of the model in `store`: the occupied cells at
/// [`BOUNDS_DEPTH`], or where children are not resident, their resident parent's
/// cell (larger, so the box still holds the model). The root cube when nothing
/// is resident.
pub fn model_bounds<S: NodeStore + ?Sized>(store: &S) -> Bounds {
    let root = store.root_cube();
    if store.is_empty() {
        return root.into();
    }
    let limit = store.levels().min(BOUNDS_DEPTH);
    // In voxel space, where the root is [−1, 1]³ and a node at depth d spans its
    // centre planes ± 2^−d.
    let (mut lo, mut hi) = (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY));
    // Each entry: node index, centre planes, depth (planes are derived, not stored).
    let mut stack = vec![(0u32, [0.0f32; 3], 0u32)];
    while let Some((i, planes, depth)) = stack.pop() {
        let d = store.node(i);
        if depth >= limit || d.is_leaf() || !store.children_resident(d.first_child) {
            let (p, half) = (Vec3::from(planes), 0.5f32.powi(depth as i32));
            lo = lo.min(p - half);
            hi = hi.max(p + half);
            continue;
        }
        stack.extend(
            (0..8)
                .filter(|&k| d.has_child(k))
                .map(|k| (d.child(k), child_planes(planes, depth, k), depth + 1)),
        );
    }
    if !(lo.is_finite() && hi.is_finite()) {
        return root.into();
    }
    let to_world = |v: Vec3| root.center() + v * (0.5 * root.size);
    Bounds { min: to_world(lo), max: to_world(hi) }
}

/// Unit vectors (back, right, up) of the default view for the up vector `up`:
/// back is +Z made perpendicular to `up` (−Y for a Z-up model), so that for the
/// usual Y-up model they are +Z, +X, +Y.
pub(crate) fn view_basis(up: Vec3) -> (Vec3, Vec3, Vec3) {
    let u = up.normalize();
    let back = [Vec3::Z, Vec3::NEG_Y]
        .into_iter()
        .map(|v| v - v.dot(u) * u)
        .find(|v| v.length() > 1e-3)
        .unwrap_or(Vec3::Z)
        .normalize();
    (back, u.cross(back), u)
}

impl Camera {
    /// The default view of a model bounded by `bounds` (this module's rule),
    /// with the vertical field of view `fov_deg` and up vector `up`. A zero
    /// `up` gives a camera that is not [valid](Camera::is_valid).
    pub fn fit(bounds: &Bounds, up: Vec3, fov_deg: f32, width: u32, height: u32) -> Camera {
        let c = bounds.center();
        let (back, right, u) = view_basis(up);
        let forward = -(0.25 * right + 0.2 * u + back).normalize();
        let r = forward.cross(u).normalize();
        let u = r.cross(forward);
        let tan_v = (fov_deg * std::f32::consts::PI / 360.0).tan() * FIT_MARGIN;
        let tan_h = tan_v * width as f32 / height as f32;
        // A corner at q from the centre, seen from distance d, is at depth
        // d + q·forward and lateral offsets q·r, q·u: inside the margin when
        // |q·r| ≤ tan_h·depth and |q·u| ≤ tan_v·depth.
        let near = 1e-3 * crate::geom::length(bounds.max - bounds.min);
        let d = bounds.corners().iter().fold(0.0f32, |d, &p| {
            let q = p - c;
            let z = q.dot(forward);
            d.max(q.dot(r).abs() / tan_h - z).max(q.dot(u).abs() / tan_v - z).max(near - z)
        });
        Camera::new(c - forward * d, c, up, fov_deg, width, height)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::octree::Octree;

    /// Where a world point lands in the picture, in [−1, 1] across and up.
    fn project(c: &Camera, p: Vec3) -> (f32, f32) {
        let q = p - c.eye;
        let z = q.dot(c.forward());
        let a = c.width as f32 / c.height as f32;
        (q.dot(c.right()) / z / (c.tan_half_fov() * a), q.dot(c.true_up()) / z / c.tan_half_fov())
    }

    #[test]
    fn the_box_fits_inside_the_margin_for_any_shape_fov_and_up() {
        let boxes = [
            Bounds { min: Vec3::ZERO, max: Vec3::ONE },
            Bounds { min: Vec3::new(-5.0, 0.0, 0.0), max: Vec3::new(5.0, 0.1, 0.2) },
            Bounds { min: Vec3::new(1e3, 1e3, 1e3), max: Vec3::new(1e3 + 0.01, 1e3 + 0.5, 1e3 + 0.02) },
        ];
        for b in &boxes {
            for &(w, h) in &[(1024, 768), (100, 1000), (4000, 300), (1, 1)] {
                for fov in [1.0, 20.0, 40.0, 90.0, 170.0] {
                    for up in [Vec3::Y, Vec3::Z, Vec3::new(1.0, 1.0, 0.0)] {
                        let c = Camera::fit(b, up, fov, w, h);
                        assert!(c.is_valid());
                        let (mut xmax, mut ymax) = (0.0f32, 0.0f32);
                        for p in b.corners() {
                            assert!((p - c.eye).dot(c.forward()) > 0.0, "every corner in front of the eye");
                            let (x, y) = project(&c, p);
                            xmax = xmax.max(x.abs());
                            ymax = ymax.max(y.abs());
                        }
                        // f32 rounding of an eye far from the origin but near a
                        // small box (a wide field of view) moves its projection.
                        let ulps =
                            8.0 * f32::EPSILON * c.eye.abs().max_element() / (c.eye - c.target).length();
                        let tol = 1e-3 + ulps;
                        assert!(xmax <= FIT_MARGIN + tol && ymax <= FIT_MARGIN + tol, "{b:?} {w}x{h} {fov}");
                        // As near as the rule allows: one direction touches the margin.
                        assert!(xmax.max(ymax) > FIT_MARGIN - tol, "{b:?} {w}x{h} {fov}: {xmax} {ymax}");
                        assert!((project(&c, b.center()).0).abs() < 1e-4, "centred");
                    }
                }
            }
        }
    }

    #[test]
    fn y_up_keeps_the_familiar_direction() {
        let b = Bounds { min: Vec3::ZERO, max: Vec3::ONE };
        let c = Camera::fit(&b, Vec3::Y, 40.0, 64, 48);
        let dir = (c.eye - c.target).normalize();
        assert!((dir - Vec3::new(0.25, 0.2, 1.0).normalize()).length() < 1e-6);
        let z = Camera::fit(&b, Vec3::Z, 40.0, 64, 48);
        assert!((z.eye - z.target).normalize().y < -0.9, "a Z-up model is seen from −Y");
        assert!(!Camera::fit(&b, Vec3::ZERO, 40.0, 64, 48).is_valid());
    }

    #[test]
    fn model_bounds_hold_every_leaf_and_little_more() {
        let mesh = crate::mesh::Mesh::bundled();
        let opts = crate::voxelize::Options { levels: 7, method: Default::default(), progress: None };
        let tree = Octree::from_mesh(&mesh, &opts).unwrap();
        let b = model_bounds(&tree);
        let (lo, hi) = mesh.bounds();
        let cell = tree.root.node_size(BOUNDS_DEPTH);
        for k in 0..3 {
            assert!(b.min[k] <= lo[k] + 1e-4 * tree.root.size && b.max[k] >= hi[k] - 1e-4 * tree.root.size);
            assert!(b.min[k] >= lo[k] - cell - 1e-6 && b.max[k] <= hi[k] + cell + 1e-6, "{b:?} {lo} {hi}");
        }
        // The bunny is not a cube: its bounds are tighter than the root cube on two axes.
        let root: Bounds = tree.root.into();
        assert!((0..3).filter(|&k| b.max[k] - b.min[k] < 0.9 * (root.max[k] - root.min[k])).count() >= 1);
        let empty = Octree { nodes: vec![], attrs: vec![], nodes_per_level: vec![], ..tree };
        assert_eq!(model_bounds(&empty), root);
    }
}
