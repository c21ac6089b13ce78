//! Diffuse textures: decoded once to RGB8, sampled nearest-texel.
use super::MeshError;
use crate::util::files::{human_bytes, open_regular};
use glam::Vec2;
use std::path::Path;

/// Largest texture file read.
pub const TEXTURE_FILE_LIMIT: u64 = 256 << 20;

/// An RGB texture, rows stored top to bottom as image files store them.
#[derive(Clone, Debug)]
pub struct Texture {
    pub width: u32,
    pub height: u32,
    pub texels: Vec<[u8; 3]>,
}

impl Texture {
    /// Converts a decoded image; alpha is dropped because voxels carry only RGB.
    pub fn from_image(image: &image::DynamicImage) -> Texture {
        let rgb = image.to_rgb8();
        let (width, height) = rgb.dimensions();
        let texels = rgb.pixels().map(|p| p.0).collect();
        Texture { width, height, texels }
    }

    /// Reads and decodes an image file (PNG or JPEG, detected from its content so
    /// a misnamed file still works).
    pub fn load(path: &Path) -> Result<Texture, MeshError> {
        // Only a regular file of at most TEXTURE_FILE_LIMIT bytes: a device
        // named as a texture would be read for ever. (Decoding is bounded by
        // the image crate's own allocation limit.)
        let (file, len) =
            open_regular(path).map_err(|e| MeshError::caused_by(path, "cannot open texture", e))?;
        if len > TEXTURE_FILE_LIMIT {
            return Err(MeshError::new(
                path,
                format!(
                    "texture file is {len} bytes, larger than the limit of {}",
                    human_bytes(TEXTURE_FILE_LIMIT)
                ),
            ));
        }
        let reader = image::ImageReader::new(std::io::BufReader::new(file))
            .with_guessed_format()
            .map_err(|e| MeshError::caused_by(path, "cannot read texture", e))?;
        let image = reader.decode().map_err(|e| MeshError::caused_by(path, "cannot decode texture", e))?;
        let texture = Texture::from_image(&image);
        if texture.texels.is_empty() {
            return Err(MeshError::new(path, "texture has no texels"));
        }
        Ok(texture)
    }

    /// Nearest-texel lookup with wrapping; v = 0 is the bottom row (OBJ convention).
    pub fn sample(&self, uv: Vec2) -> [u8; 3] {
        let u = uv.x - uv.x.floor();
        let v = 1.0 - (uv.y - uv.y.floor());
        let x = ((u * self.width as f32) as u32).min(self.width - 1);
        let y = ((v * self.height as f32) as u32).min(self.height - 1);
        self.texels[(y * self.width + x) as usize]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn checker() -> Texture {
        // 2×2: top row red, green; bottom row blue, white.
        let mut img = image::RgbImage::new(2, 2);
        img.put_pixel(0, 0, image::Rgb([255, 0, 0]));
        img.put_pixel(1, 0, image::Rgb([0, 255, 0]));
        img.put_pixel(0, 1, image::Rgb([0, 0, 255]));
        img.put_pixel(1, 1, image::Rgb([255, 255, 255]));
        Texture::from_image(&image::DynamicImage::ImageRgb8(img))
    }

    #[test]
    fn sample_bottom_row_is_v0_and_wraps() {
        let t = checker();
        assert_eq!(t.sample(Vec2::new(0.25, 0.25)), [0, 0, 255]);
        assert_eq!(t.sample(Vec2::new(0.75, 0.25)), [255, 255, 255]);
        assert_eq!(t.sample(Vec2::new(0.25, 0.75)), [255, 0, 0]);
        assert_eq!(t.sample(Vec2::new(1.75, -0.25)), [0, 255, 0]);
    }

    #[test]
    fn load_png_and_report_bad_files() {
        let dir = tempfile::tempdir().unwrap();
        let png = dir.path().join("c.png");
        let mut img = image::RgbaImage::new(2, 2);
        img.put_pixel(1, 1, image::Rgba([10, 20, 30, 0]));
        img.save(&png).unwrap();
        let t = Texture::load(&png).unwrap();
        assert_eq!((t.width, t.height), (2, 2));
        assert_eq!(t.texels[3], [10, 20, 30]);

        let missing = dir.path().join("missing.png");
        let err = Texture::load(&missing).unwrap_err();
        let e = err.to_string();
        assert!(e.contains("missing.png") && e.contains("cannot open"), "{e}");
        let io = std::error::Error::source(&err).and_then(|s| s.downcast_ref::<std::io::Error>());
        assert_eq!(io.map(|e| e.kind()), Some(std::io::ErrorKind::NotFound), "the I/O error is the source");

        let garbage = dir.path().join("garbage.png");
        std::fs::write(&garbage, b"not an image at all").unwrap();
        let e = Texture::load(&garbage).unwrap_err().to_string();
        assert!(e.contains("garbage.png") && e.contains("decode"), "{e}");
    }
}
