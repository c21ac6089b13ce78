//! The pinhole camera. Its convention is the CLI contract (and the Embree anchor's):
//! vertical field of view in degrees, pixel (x, y) from the top-left, the ray
//! through the pixel centre normalize(f + sx·r + sy·u) with f = normalize(target −
//! eye), r = normalize(f × up), u = r × f, sx = (2(x + 0.5)/W − 1)·tan(fov/2)·W/H,
//! sy = (1 − 2(y + 0.5)/H)·tan(fov/2). The arithmetic follows the anchor's order
//! so both cast bit-identical rays.

use crate::octree::RootCube;
use glam::Vec3;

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
        let forward = (target - eye).normalize();
        let right = forward.cross(up).normalize();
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

    /// The default view of a model: eye = centre + (0.25, 0.2, 1.0)·extent looking
    /// at the centre, fov 40°, as the Embree anchor frames a mesh's bounding box.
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
}
