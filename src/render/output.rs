//! The render targets and shaded pictures as files (thesis 4.2: the index and
//! depth buffers the traversal fills, and the deferred pass's colours): PNG or
//! JPEG for pictures, as the file's extension names, raw little-endian u32 for
//! the node-index target, PFM for the depth target. Every file is written to a
//! temporary name and renamed, so a failed write leaves what was there.

use super::{unpack, Frame};
use crate::util::{atomic, pfm};
use std::path::{Path, PathBuf};

/// A picture or render target that could not be written.
#[derive(Debug, thiserror::Error)]
pub enum OutputError {
    #[error("{}: cannot write", path.display())]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error("{}: cannot encode the {} picture", path.display(), format.name())]
    Encode {
        path: PathBuf,
        format: ImageFormat,
        #[source]
        source: image::ImageError,
    },
    /// The file name does not end in an extension of a format written here.
    #[error("{}: {}; pictures are written as {}", path.display(), match extension {
        Some(e) => format!("'.{e}' is not a picture format svocast writes"),
        None => "the name has no extension to say which picture format to write".into(),
    }, ImageFormat::EXTENSIONS)]
    Format { path: PathBuf, extension: Option<String> },
    #[error("{}: {len} values do not make a {width}x{height} picture", path.display())]
    Size { path: PathBuf, width: u32, height: u32, len: usize },
}

fn io(path: &Path) -> impl FnOnce(std::io::Error) -> OutputError + '_ {
    move |source| OutputError::Io { path: path.to_path_buf(), source }
}

/// The picture formats written here, chosen by the file's extension.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ImageFormat {
    Png,
    /// At quality 90: the shading's smooth gradients band at image's default 75.
    Jpeg,
}

impl ImageFormat {
    /// The extensions [`ImageFormat::from_path`] accepts, for messages.
    pub const EXTENSIONS: &'static str = ".png, .jpg or .jpeg";

    /// The format's name, for messages.
    pub fn name(self) -> &'static str {
        match self {
            ImageFormat::Png => "PNG",
            ImageFormat::Jpeg => "JPEG",
        }
    }

    /// The format `path`'s extension names (any case), or why there is none.
    pub fn from_path(path: &Path) -> Result<ImageFormat, OutputError> {
        let ext = path.extension().map(|e| e.to_string_lossy().into_owned());
        match ext.as_deref().map(str::to_ascii_lowercase).as_deref() {
            Some("png") => Ok(ImageFormat::Png),
            Some("jpg" | "jpeg") => Ok(ImageFormat::Jpeg),
            _ => Err(OutputError::Format { path: path.to_path_buf(), extension: ext }),
        }
    }
}

/// Writes packed 0x00RRGGBB pixels (rows top to bottom, as
/// [`shade`](super::shade) makes them) in the format the extension names.
pub fn write_image(path: &Path, width: u32, height: u32, pixels: &[u32]) -> Result<(), OutputError> {
    let format = ImageFormat::from_path(path)?;
    encode(path, format, width, height, pixels.iter().flat_map(|&p| unpack(p)).collect())
}

/// Writes RGB bytes (rows top to bottom) in the format the extension names.
pub fn write_rgb_image(path: &Path, width: u32, height: u32, rgb: Vec<u8>) -> Result<(), OutputError> {
    encode(path, ImageFormat::from_path(path)?, width, height, rgb)
}

/// Writes packed 0x00RRGGBB pixels as a PNG, whatever the name.
pub fn write_png(path: &Path, width: u32, height: u32, pixels: &[u32]) -> Result<(), OutputError> {
    encode(path, ImageFormat::Png, width, height, pixels.iter().flat_map(|&p| unpack(p)).collect())
}

fn encode(
    path: &Path,
    format: ImageFormat,
    width: u32,
    height: u32,
    rgb: Vec<u8>,
) -> Result<(), OutputError> {
    let len = rgb.len();
    let size = || OutputError::Size { path: path.to_path_buf(), width, height, len: len / 3 };
    if len % 3 != 0 {
        return Err(size());
    }
    let img = image::RgbImage::from_raw(width, height, rgb).ok_or_else(size)?;
    let mut bytes = Vec::new();
    let encoded = match format {
        ImageFormat::Png => img.write_to(&mut std::io::Cursor::new(&mut bytes), image::ImageFormat::Png),
        ImageFormat::Jpeg => {
            image::codecs::jpeg::JpegEncoder::new_with_quality(&mut bytes, 90).encode_image(&img)
        }
    };
    encoded.map_err(|source| OutputError::Encode { path: path.to_path_buf(), format, source })?;
    atomic::write_all(path, &bytes).map_err(io(path))
}

/// Writes the node-index target as raw little-endian u32, rows top to bottom,
/// [`Hit::MISS_NODE`](crate::traverse::Hit::MISS_NODE) (0xFFFFFFFF) for a miss.
pub fn write_index(path: &Path, frame: &Frame) -> Result<(), OutputError> {
    let bytes: Vec<u8> = frame.index.iter().flat_map(|i| i.to_le_bytes()).collect();
    atomic::write_all(path, &bytes).map_err(io(path))
}

/// Writes the depth target as a greyscale PFM (distance to the node entry, +∞
/// for a miss); the frame must have been traced with the depth target.
pub fn write_depth(path: &Path, frame: &Frame) -> Result<(), OutputError> {
    let (w, h) = (frame.width, frame.height);
    if frame.depth.len() != (w as usize) * (h as usize) {
        return Err(OutputError::Size {
            path: path.to_path_buf(),
            width: w,
            height: h,
            len: frame.depth.len(),
        });
    }
    pfm::write(path, w as usize, h as usize, &frame.depth).map_err(io(path))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pictures_and_targets_round_trip_and_size_mismatches_are_errors() {
        let dir = tempfile::tempdir().unwrap();
        let png = dir.path().join("p.png");
        write_png(&png, 2, 1, &[0x00FF_8001, 0x0000_00FF]).unwrap();
        let img = image::open(&png).unwrap().to_rgb8();
        assert_eq!(img.get_pixel(0, 0).0, [255, 128, 1]);
        assert_eq!(img.get_pixel(1, 0).0, [0, 0, 255]);
        let e = write_png(&png, 3, 1, &[0; 2]).unwrap_err();
        assert!(matches!(e, OutputError::Size { len: 2, .. }), "{e}");
        assert!(e.to_string().contains("p.png"), "{e}");
        let frame = Frame {
            width: 2,
            height: 1,
            index: vec![7, u32::MAX],
            depth: vec![1.5, f32::INFINITY],
            ..Default::default()
        };
        let (idx, pfm) = (dir.path().join("i.u32"), dir.path().join("d.pfm"));
        write_index(&idx, &frame).unwrap();
        assert_eq!(std::fs::read(&idx).unwrap(), [7, 0, 0, 0, 255, 255, 255, 255]);
        write_depth(&pfm, &frame).unwrap();
        assert_eq!(
            crate::util::pfm::decode(&std::fs::read(&pfm).unwrap()).unwrap(),
            (2, 1, frame.depth.clone())
        );
        let no_depth = Frame { depth: Vec::new(), ..frame };
        assert!(write_depth(&pfm, &no_depth).is_err());
        let e = write_index(&dir.path().join("missing/dir/i.u32"), &no_depth).unwrap_err();
        assert!(std::error::Error::source(&e).is_some(), "the I/O error is kept as the source");
    }

    #[test]
    fn the_extension_names_the_picture_format() {
        let dir = tempfile::tempdir().unwrap();
        let pixels = vec![0x0080_4020u32; 16 * 8];
        for (name, format) in [
            ("a.png", image::ImageFormat::Png),
            ("b.JPG", image::ImageFormat::Jpeg),
            ("c.jpeg", image::ImageFormat::Jpeg),
        ] {
            let p = dir.path().join(name);
            write_image(&p, 16, 8, &pixels).unwrap();
            let bytes = std::fs::read(&p).unwrap();
            assert_eq!(image::guess_format(&bytes).unwrap(), format, "{name}");
            let img = image::load_from_memory(&bytes).unwrap().to_rgb8();
            assert_eq!(img.dimensions(), (16, 8));
            let px = img.get_pixel(3, 3).0;
            assert!(px.iter().zip([0x80u8, 0x40, 0x20]).all(|(&a, b)| a.abs_diff(b) <= 2), "{name}: {px:?}");
        }
        for (name, needle) in [("d.tiff", "'.tiff' is not a picture format"), ("noext", "no extension")] {
            let p = dir.path().join(name);
            let e = write_image(&p, 16, 8, &pixels).unwrap_err();
            let msg = e.to_string();
            assert!(
                msg.contains(needle) && msg.contains(name) && msg.contains(".png, .jpg or .jpeg"),
                "{msg}"
            );
            assert!(!p.exists(), "nothing written for a refused format");
        }
    }
}
