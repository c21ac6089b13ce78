//! The pinhole camera. Its convention is the CLI contract (and the Embree anchor's):
//! vertical field of view in degrees, pixel (x, y) from the top-left, the ray
//! through the pixel centre normalize(f + sx·r + sy·u) with f = normalize(target −
//! eye), r = normalize(f × up), u = r × f, sx = (2(x + 0.5)/W − 1)·tan(fov/2)·W/H,
//! sy = (1 − 2(y + 0.5)/H)·tan(fov/2). The arithmetic follows the anchor's order
//! so both cast bit-identical rays.

use crate::geom::RootCube;
use glam::Vec3;
use wide::f32x8;

/// Slack, in levels, before [`Camera::lod_depth`] leaves the depth in use.
pub const LOD_HYSTERESIS: f32 = 0.1;

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Camera {
    pub eye: Vec3,
    pub target: Vec3,
    pub up: Vec3,
    /// Vertical field of view, degrees.
    pub fov_deg: f32,
    pub width: u32,
    pub height: u32,
    forward: Vec3,
    right: Vec3,
    true_up: Vec3,
    tan_half: f32,
    aspect: f32,
}

impl Camera {
    pub fn new(eye: Vec3, target: Vec3, up: Vec3, fov_deg: f32, width: u32, height: u32) -> Camera {
        // Scale-free: a model at 1e-30 or 1e30 still has a view direction.
        let forward = crate::geom::unit(target - eye);
        let right = crate::geom::unit(forward.cross(up));
        let true_up = right.cross(forward);
        let tan_half = (fov_deg * std::f32::consts::PI / 360.0).tan();
        Camera {
            eye,
            target,
            up,
            fov_deg,
            width,
            height,
            forward,
            right,
            true_up,
            tan_half,
            aspect: width as f32 / height as f32,
        }
    }

    /// The Embree harness's framing of a root cube: eye = centre + (0.25, 0.2,
    /// 1.0)·edge looking at the centre, fov 40°. It crops most models, so
    /// svocast's default view is [`Camera::fit`]; this one stays for comparisons
    /// with the harness and with earlier measurements (the "framed" camera).
    pub fn framing(cube: &RootCube, width: u32, height: u32) -> Camera {
        let c = cube.center();
        let eye = c + Vec3::new(0.25, 0.2, 1.0) * cube.size;
        Camera::new(eye, c, Vec3::Y, 40.0, width, height)
    }

    /// Whether the view is well defined (eye ≠ target, up not along the view).
    pub fn is_valid(&self) -> bool {
        self.forward.is_finite() && self.right.is_finite() && self.width > 0 && self.height > 0
    }

    /// Unit direction of the ray through the centre of pixel (x, y).
    #[inline(always)]
    pub fn ray_dir(&self, x: u32, y: u32) -> Vec3 {
        let (w, h) = (self.width as f32, self.height as f32);
        let sx = (2.0 * ((x as f32 + 0.5) / w) - 1.0) * self.tan_half * self.aspect;
        let sy = (1.0 - 2.0 * ((y as f32 + 0.5) / h)) * self.tan_half;
        let f = self.forward;
        let (r, u) = (self.right, self.true_up);
        Vec3::new(f.x + sx * r.x + sy * u.x, f.y + sx * r.y + sy * u.y, f.z + sx * r.z + sy * u.z).normalize()
    }

    /// [`Camera::ray_dir`] for the 4×2 pixels from (`x0`, `y0`), lane k at
    /// (x0 + k mod 4, y0 + k div 4) as the traversals' packets take them,
    /// bit for bit ([`Camera::ray_dirs_at`]).
    #[inline(always)]
    pub fn ray_dirs_4x2(&self, x0: u32, y0: u32) -> [Vec3; 8] {
        let pixel = |k: u32| ((x0 + (k & 3)) as f32, (y0 + (k >> 2)) as f32);
        let lanes = [0, 1, 2, 3, 4, 5, 6, 7].map(pixel);
        let [dx, dy, dz] = self
            .ray_dirs_at(f32x8::new(lanes.map(|p| p.0)), f32x8::new(lanes.map(|p| p.1)))
            .map(f32x8::to_array);
        [0, 1, 2, 3, 4, 5, 6, 7].map(|k| Vec3::new(dx[k], dy[k], dz[k]))
    }

    /// [`Camera::ray_dir`] for eight pixels (lane k at (`x[k]`, `y[k]`),
    /// whole numbers) as the x, y and z lanes, bit for bit: the same
    /// operations in the same order (glam's normalize is v · (1 / √(x² + y² +
    /// z²))), eight lanes per instruction. Per ray the scalar form pays two
    /// divisions, a square root and a third division one at a time.
    #[inline(always)]
    pub fn ray_dirs_at(&self, x: f32x8, y: f32x8) -> [f32x8; 3] {
        let (w, h) = (f32x8::splat(self.width as f32), f32x8::splat(self.height as f32));
        let (one, two, half) = (f32x8::ONE, f32x8::splat(2.0), f32x8::splat(0.5));
        let t = f32x8::splat(self.tan_half);
        let sx = (two * ((x + half) / w) - one) * t * f32x8::splat(self.aspect);
        let sy = (one - two * ((y + half) / h)) * t;
        let (f, r, u) = (self.forward, self.right, self.true_up);
        let axis = |f: f32, r: f32, u: f32| f32x8::splat(f) + sx * f32x8::splat(r) + sy * f32x8::splat(u);
        let (dx, dy, dz) = (axis(f.x, r.x, u.x), axis(f.y, r.y, u.y), axis(f.z, r.z, u.z));
        let rcp = one / (dx * dx + dy * dy + dz * dz).sqrt();
        [dx * rcp, dy * rcp, dz * rcp]
    }

    /// The view frustum as five inward-facing planes (n, d), n·x + d ≥ 0 inside:
    /// left, right, top, bottom, and the plane through the eye facing forward.
    pub fn frustum_planes(&self) -> [[f32; 4]; 5] {
        let (f, r, u) = (self.forward, self.right, self.true_up);
        let (a, t) = (self.tan_half * self.aspect, self.tan_half);
        let normals = [(f - a * r).cross(u), u.cross(f + a * r), (f + t * u).cross(r), r.cross(f - t * u), f];
        normals.map(|n| {
            let n = n.normalize();
            [n.x, n.y, n.z, -n.dot(self.eye)]
        })
    }

    /// Edge length of a pixel's footprint at distance `z` (for level of detail).
    pub fn pixel_footprint(&self, z: f32) -> f32 {
        2.0 * z * self.tan_half / self.height as f32
    }

    /// The level of detail (thesis 4.2): the depth at which one node covers
    /// about one pixel at distance `z`, the smallest d with root_size/2^d ≤ the
    /// pixel footprint, clamped to [1, `levels`] (depth 0, the root cube alone,
    /// shows nothing of the model, so neither the viewer's keys nor this rule go
    /// there). With `current`, the depth in use, that depth is kept while the
    /// ideal (fractional) depth is within [`LOD_HYSTERESIS`] of its range:
    /// coarser nodes are entered nearer the eye, so without the slack a view at
    /// a threshold would flip between two depths every frame.
    pub fn lod_depth(&self, root: &RootCube, levels: u32, z: f32, current: Option<u32>) -> u32 {
        let footprint = self.pixel_footprint(z.max(0.0));
        let hi = levels.max(1);
        // Node size ≤ footprint ⇔ d ≥ log2(size / footprint).
        let ideal = (root.size / footprint).log2();
        if footprint.is_nan() || footprint <= 0.0 || ideal.is_nan() {
            return hi;
        }
        let d = (ideal.ceil().max(1.0) as u32).clamp(1, hi);
        match current {
            Some(c)
                if c != d
                    && (1..=hi).contains(&c)
                    && ideal > c as f32 - 1.0 - LOD_HYSTERESIS
                    && ideal < c as f32 + LOD_HYSTERESIS =>
            {
                c
            }
            _ => d,
        }
    }

    pub fn forward(&self) -> Vec3 {
        self.forward
    }
    pub fn right(&self) -> Vec3 {
        self.right
    }
    pub fn true_up(&self) -> Vec3 {
        self.true_up
    }
    /// tan(fov/2).
    pub fn tan_half_fov(&self) -> f32 {
        self.tan_half
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn centre_ray_looks_at_target_and_corners_are_symmetric() {
        let c = Camera::new(Vec3::new(0.0, 0.0, 5.0), Vec3::ZERO, Vec3::Y, 90.0, 4, 2);
        let tl = c.ray_dir(0, 0);
        let br = c.ray_dir(3, 1);
        assert!(tl.x < 0.0 && tl.y > 0.0 && br.x > 0.0 && br.y < 0.0);
        assert!((tl.x + br.x).abs() < 1e-6 && (tl.y + br.y).abs() < 1e-6);
        // Pixel (0,0) centre: sx = (2·0.125 − 1)·1·2 = −1.5, sy = 0.5.
        let want = Vec3::new(-1.5, 0.5, -1.0).normalize();
        assert!((tl - want).length() < 1e-6);
    }

    #[test]
    fn packets_of_ray_directions_are_the_single_rays_bit_for_bit() {
        let mut seed = 11u64;
        let mut next = |m: u32| {
            seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            ((seed >> 33) as u32) % m
        };
        for _ in 0..200 {
            let f = |v: u32| v as f32 * 0.37 - 3.0;
            let eye = Vec3::new(f(next(20)), f(next(20)), f(next(20))) * 10f32.powi(next(9) as i32 - 4);
            let target = eye + Vec3::new(f(next(20)) + 0.1, f(next(20)), f(next(20)));
            let (w, h) = (1 + next(2000), 1 + next(1500));
            let c = Camera::new(eye, target, Vec3::Y, 1.0 + next(170) as f32, w, h);
            for _ in 0..20 {
                let (x0, y0) = (next(w + 4), next(h + 2));
                let got = c.ray_dirs_4x2(x0, y0);
                for (k, d) in got.iter().enumerate() {
                    let want = c.ray_dir(x0 + (k as u32 & 3), y0 + (k as u32 >> 2));
                    assert_eq!(
                        d.to_array().map(f32::to_bits),
                        want.to_array().map(f32::to_bits),
                        "{c:?} {x0} {y0} {k}"
                    );
                }
            }
        }
    }

    #[test]
    fn frustum_contains_every_pixel_ray_and_not_what_is_behind() {
        let c = Camera::new(Vec3::new(1.0, 2.0, 3.0), Vec3::new(-2.0, 0.5, 0.0), Vec3::Y, 50.0, 64, 32);
        let planes = c.frustum_planes();
        let inside = |p: Vec3| planes.iter().all(|q| Vec3::new(q[0], q[1], q[2]).dot(p) + q[3] >= -1e-4);
        for (x, y) in [(0, 0), (63, 31), (10, 20), (63, 0)] {
            assert!(inside(c.eye + c.ray_dir(x, y) * 7.0));
        }
        assert!(!inside(c.eye - c.forward() * 2.0));
        assert!(!inside(c.eye + (c.forward() + c.right() * 5.0) * 3.0));
    }

    #[test]
    fn lod_depth_gives_about_a_node_per_pixel() {
        let c = Camera::new(Vec3::ZERO, Vec3::NEG_Z, Vec3::Y, 90.0, 100, 100);
        let root = RootCube { min: Vec3::splat(-1.0), size: 2.0 };
        // At z = 1 a pixel is 0.02 wide: 2/2^7 = 0.0156 is the first edge below it.
        assert_eq!(c.lod_depth(&root, 12, 1.0, None), 7);
        // Clamped to the tree and to at least depth 1.
        assert_eq!(c.lod_depth(&root, 5, 1.0, None), 5);
        assert_eq!(c.lod_depth(&root, 12, 1e9, None), 1);
        assert_eq!(c.lod_depth(&root, 12, 0.0, None), 12);
        assert_eq!(c.lod_depth(&root, 0, 1.0, None), 1);
        // Twice as far: one level coarser; a little nearer than a threshold: finer.
        let unit = RootCube { min: Vec3::ZERO, size: 1.0 };
        let c = Camera::new(Vec3::ZERO, Vec3::NEG_Z, Vec3::Y, 90.0, 512, 512);
        assert_eq!(c.lod_depth(&unit, 12, 2.0, None), 7);
        assert_eq!(c.lod_depth(&unit, 12, 0.9, None), 9);
    }

    #[test]
    fn lod_holds_its_depth_near_a_threshold() {
        let unit = RootCube { min: Vec3::ZERO, size: 1.0 };
        let c = Camera::new(Vec3::ZERO, Vec3::NEG_Z, Vec3::Y, 90.0, 512, 512);
        // ideal = 8.05: just over the 8 boundary, so 9 from afar but 8 is kept.
        let z = 1.0 / 2f32.powf(0.05);
        assert_eq!(c.lod_depth(&unit, 12, z, None), 9);
        assert_eq!(c.lod_depth(&unit, 12, z, Some(1)), 9);
        assert_eq!(c.lod_depth(&unit, 12, z, Some(8)), 8);
        assert_eq!(c.lod_depth(&unit, 12, z, Some(9)), 9);
        assert_eq!(c.lod_depth(&unit, 12, z * 0.5, Some(8)), 10);
    }
}
