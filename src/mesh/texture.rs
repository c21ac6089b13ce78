//! Diffuse textures (skeleton: implemented by the mesh-input work).
use glam::Vec2;

/// An RGB texture.
#[derive(Clone, Debug)]
pub struct Texture {
    pub width: u32,
    pub height: u32,
    pub texels: Vec<[u8; 3]>,
}

impl Texture {
    /// Nearest-texel lookup with wrapping; v = 0 is the bottom row (OBJ convention).
    pub fn sample(&self, uv: Vec2) -> [u8; 3] {
        let u = uv.x - uv.x.floor();
        let v = 1.0 - (uv.y - uv.y.floor());
        let x = ((u * self.width as f32) as u32).min(self.width - 1);
        let y = ((v * self.height as f32) as u32).min(self.height - 1);
        self.texels[(y * self.width + x) as usize]
    }
}
