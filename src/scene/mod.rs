//! Scenes: a TOML file that names a model, a camera, a picture, and the
//! effects the picture calls for (lights, hard shadows, ambient occlusion),
//! and the passes that render them ([`effects`]) with only those effects'
//! secondary rays. [`compare`] checks a light's shadows against the source
//! mesh's (the exact reference of [`crate::accuracy`]).
//!
//! ```toml
//! model = "../bunny.obj"      # relative to this file's directory
//! levels = 9
//! [camera]
//! eye = [0.05, 0.17, 0.2]
//! target = [0.0, 0.12, 0.0]
//! [[light]]
//! type = "directional"
//! direction = [0.4, 1.0, 0.3]  # from the scene towards the light
//! shadows = true
//! [ambient_occlusion]
//! samples = 16
//! radius = 0.02
//! ```
//!
//! Every key is optional but a light's `type` (and its `direction` or
//! `position`); an unknown key is an error. Errors name the file, the line and
//! the key ([`SceneError`]).

pub mod compare;
pub mod effects;

use crate::traverse::{Algo, Leaf};
use crate::voxelize::Method;
use glam::Vec3;
use serde::Deserialize;
use std::path::{Path, PathBuf};
use toml::Spanned;

/// A scene, read and judged.
#[derive(Clone, Debug, PartialEq)]
pub struct Scene {
    /// The scene file.
    pub path: PathBuf,
    /// The model (an .svo or a mesh), a relative `model` resolved against the
    /// scene file's directory; `None` is the bundled bunny.
    pub model: Option<PathBuf>,
    /// Octree depth and voxelization method for a mesh model.
    pub levels: Option<u32>,
    pub method: Option<Method>,
    pub stop_depth: Option<u32>,
    /// Level of detail per pixel, the factor on the pixel's footprint (`--lod`).
    pub lod: Option<f32>,
    pub algo: Option<Algo>,
    /// The leaf shape primary rays hit (`--leaf`).
    pub leaf: Option<Leaf>,
    pub camera: CameraSpec,
    pub width: Option<u32>,
    pub height: Option<u32>,
    /// The colour of pixels that hit nothing.
    pub background: Option<[u8; 3]>,
    /// The light every hit pixel gets without any light source, 0 to 1 (the
    /// head-light shading's ambient term without lights).
    pub ambient: Option<f32>,
    pub lights: Vec<Light>,
    pub ambient_occlusion: Option<AmbientOcclusion>,
}

/// The `[camera]` table; what it leaves out is the default view's.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct CameraSpec {
    pub eye: Option<Vec3>,
    pub target: Option<Vec3>,
    pub up: Option<Vec3>,
    /// Vertical field of view, degrees.
    pub fov: Option<f32>,
}

/// A light source (`[[light]]`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Light {
    pub kind: LightKind,
    /// Linear RGB, each 0 or more.
    pub color: Vec3,
    pub intensity: f32,
    /// Whether the light casts hard shadows (one shadow ray per lit pixel).
    pub shadows: bool,
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub enum LightKind {
    /// Light from infinitely far: `to_light` is the unit direction from the
    /// scene towards the light.
    Directional { to_light: Vec3 },
    /// Light from a point (no fall-off with distance).
    Point { position: Vec3 },
}

impl Light {
    /// The unit direction from `p` towards the light and the distance to it
    /// (+∞ for a directional light); `None` when `p` is the light's position.
    #[inline]
    pub fn toward(&self, p: Vec3) -> Option<(Vec3, f32)> {
        match self.kind {
            LightKind::Directional { to_light } => Some((to_light, f32::INFINITY)),
            LightKind::Point { position } => {
                let v = position - p;
                let d = crate::geom::length(v);
                (d > 0.0 && d.is_finite()).then(|| (v / d, d))
            }
        }
    }
}

/// The `[ambient_occlusion]` table.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AmbientOcclusion {
    /// Rays per hit pixel, cosine-weighted over the normal's hemisphere.
    pub samples: u32,
    /// How far an occluder counts, in world units.
    pub radius: f32,
}

/// Most `samples` of ambient occlusion.
pub const MAX_AO_SAMPLES: u32 = 1024;

/// A scene file that could not be read or is not a scene.
#[derive(Debug, thiserror::Error)]
pub enum SceneError {
    #[error("{}: cannot read the scene file", path.display())]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    /// What is wrong, where: the file, the line (1-based) and the key
    /// (dotted, arrays of tables indexed: `light[1].direction`).
    #[error("{}:{line}: {}: {message}", path.display(), if key.is_empty() { "(top level)" } else { key })]
    Invalid { path: PathBuf, line: usize, key: String, message: String },
}

impl Scene {
    /// Reads and judges the scene file at `path`.
    pub fn load(path: &Path) -> Result<Scene, SceneError> {
        let bytes = std::fs::read(path).map_err(|source| SceneError::Io { path: path.into(), source })?;
        let text = String::from_utf8(bytes).map_err(|e| SceneError::Invalid {
            path: path.into(),
            line: line_of(&String::from_utf8_lossy(e.as_bytes()), e.utf8_error().valid_up_to()),
            key: String::new(),
            message: "the file is not UTF-8 text".into(),
        })?;
        Scene::parse(&text, path)
    }

    /// Judges `text` as the scene file `path` (relative models resolve
    /// against `path`'s directory).
    pub fn parse(text: &str, path: &Path) -> Result<Scene, SceneError> {
        let invalid = |span: Option<std::ops::Range<usize>>, key: Option<String>, message: String| {
            let pos = span.map_or(0, |s| s.start);
            SceneError::Invalid {
                path: path.into(),
                line: line_of(text, pos),
                key: key.or_else(|| key_at(text, pos, &message)).unwrap_or_default(),
                message,
            }
        };
        let raw: RawScene = toml::from_str(text).map_err(|e| invalid(e.span(), None, e.message().into()))?;
        let at = |span: std::ops::Range<usize>, key: &str, message: String| {
            invalid(Some(span), Some(key.into()), message)
        };
        let dir = path.parent().unwrap_or(Path::new(""));
        let model = raw.model.as_ref().map(|m| {
            let p = Path::new(m.get_ref());
            if p.is_absolute() {
                p.to_path_buf()
            } else {
                dir.join(p)
            }
        });
        let is_svo =
            model.as_ref().is_some_and(|p| p.extension().is_some_and(|e| e.eq_ignore_ascii_case("svo")));
        if let (true, Some(m)) = (is_svo, &raw.model) {
            for (key, span) in [
                ("levels", raw.levels.as_ref().map(|l| l.span())),
                ("method", raw.method.as_ref().map(|m| m.span())),
            ] {
                if let Some(span) = span {
                    return Err(at(
                        span,
                        key,
                        format!(
                            "applies to a mesh model, voxelized in memory; {} is already an octree",
                            m.get_ref()
                        ),
                    ));
                }
            }
        }
        let algo = match &raw.algo {
            Some(a) => Some(Algo::from_name(a.get_ref()).ok_or_else(|| {
                let names: Vec<&str> = Algo::ALL.iter().map(|a| a.name()).collect();
                at(
                    a.span(),
                    "algo",
                    format!("'{}' is not a traversal; one of {}", a.get_ref(), names.join(", ")),
                )
            })?),
            None => None,
        };
        let leaf = match &raw.leaf {
            Some(l) => Some(Leaf::from_name(l.get_ref()).ok_or_else(|| {
                let names: Vec<&str> = Leaf::ALL.iter().map(|l| l.name()).collect();
                at(
                    l.span(),
                    "leaf",
                    format!("'{}' is not a leaf shape; one of {}", l.get_ref(), names.join(", ")),
                )
            })?),
            None => None,
        };
        let camera = match &raw.camera {
            Some(c) => {
                let r = c.get_ref();
                let spec = CameraSpec {
                    eye: r.eye.map(|v| v.0),
                    target: r.target.map(|v| v.0),
                    up: r.up.map(|v| v.0),
                    fov: r.fov.map(|f| f.0),
                };
                if let (Some(e), Some(t)) = (spec.eye, spec.target) {
                    if e == t {
                        return Err(at(c.span(), "camera", "eye and target are the same point".into()));
                    }
                    if let Some(up) = spec.up {
                        if crate::geom::unit(t - e).cross(crate::geom::unit(up)).length() < 1e-6 {
                            return Err(at(
                                c.span(),
                                "camera.up",
                                "is parallel to the view direction".into(),
                            ));
                        }
                    }
                }
                spec
            }
            None => CameraSpec::default(),
        };
        let image = raw.image.unwrap_or_default();
        let mut lights = Vec::with_capacity(raw.light.len());
        for (i, l) in raw.light.iter().enumerate() {
            let key = format!("light[{i}]");
            let r = l.get_ref();
            let kind = match (r.kind, r.direction, r.position) {
                (LightType::Directional, Some(d), None) => LightKind::Directional { to_light: d.0 },
                (LightType::Point, None, Some(p)) => LightKind::Point { position: p.0 },
                (LightType::Directional, _, _) => {
                    return Err(at(
                        l.span(),
                        &key,
                        "a directional light needs `direction` (towards the light) and no `position`".into(),
                    ))
                }
                (LightType::Point, _, _) => {
                    return Err(at(
                        l.span(),
                        &key,
                        "a point light needs `position` and no `direction`".into(),
                    ))
                }
            };
            lights.push(Light {
                kind,
                color: r.color.map_or(Vec3::ONE, |c| Vec3::from(c.0)),
                intensity: r.intensity.map_or(1.0, |i| i.0),
                shadows: r.shadows.unwrap_or(true),
            });
        }
        Ok(Scene {
            path: path.into(),
            model,
            levels: raw.levels.map(|l| l.into_inner().0),
            method: raw.method.map(|m| match m.into_inner() {
                MethodName::Conservative => Method::Conservative,
                MethodName::Subdivide => Method::Subdivide,
            }),
            stop_depth: raw.stop_depth,
            lod: raw.lod.map(|l| l.0),
            algo,
            leaf,
            camera,
            width: image.width.map(|s| s.0),
            height: image.height.map(|s| s.0),
            background: image.background.map(|c| c.0.map(|v| (v.min(1.0) * 255.0).round() as u8)),
            ambient: raw.ambient.map(|a| a.0),
            lights,
            ambient_occlusion: raw
                .ambient_occlusion
                .map(|a| AmbientOcclusion { samples: a.samples.0, radius: a.radius.0 }),
        })
    }
}

/// The 1-based line of byte `pos` of `text`.
fn line_of(text: &str, pos: usize) -> usize {
    text.as_bytes()[..pos.min(text.len())].iter().filter(|&&b| b == b'\n').count() + 1
}

/// The dotted key at byte `pos` of `text`: the deepest key whose name or
/// value holds `pos` (for a missing key, the table it is missing from).
fn key_at(text: &str, pos: usize, message: &str) -> Option<String> {
    let root = toml::de::DeTable::parse(text).ok()?;
    let tables_only = message.starts_with("missing field");
    let mut path = Vec::new();
    find_in_table(root.get_ref(), pos, tables_only, &mut path).then(|| path.join("."))
}

fn find_in_table(t: &toml::de::DeTable<'_>, pos: usize, tables_only: bool, path: &mut Vec<String>) -> bool {
    for (k, v) in t.iter() {
        let name = k.get_ref().to_string();
        let mut inner = Vec::new();
        if find_in_value(v, pos, tables_only, &mut inner) {
            path.push(name + &inner.concat());
            return true;
        }
        let holds = |s: std::ops::Range<usize>| s.contains(&pos) || (s.is_empty() && s.start == pos);
        let is_table = v.get_ref().is_table() || v.get_ref().is_array();
        if (!tables_only || is_table) && (holds(k.span()) || holds(v.span())) {
            path.push(name);
            return true;
        }
    }
    false
}

/// Inside a value: `.key…` of a table, `[i]…` of an array.
fn find_in_value(
    v: &Spanned<toml::de::DeValue<'_>>,
    pos: usize,
    tables_only: bool,
    out: &mut Vec<String>,
) -> bool {
    match v.get_ref() {
        toml::de::DeValue::Table(t) => {
            let mut p = Vec::new();
            if find_in_table(t, pos, tables_only, &mut p) {
                out.push(format!(".{}", p.join(".")));
                return true;
            }
            false
        }
        toml::de::DeValue::Array(a) => {
            for (i, e) in a.iter().enumerate() {
                let mut p = Vec::new();
                if find_in_value(e, pos, tables_only, &mut p) {
                    out.push(format!("[{i}]{}", p.concat()));
                    return true;
                }
                if e.span().contains(&pos) && (!tables_only || e.get_ref().is_table()) {
                    out.push(format!("[{i}]"));
                    return true;
                }
            }
            false
        }
        _ => false,
    }
}

// The file as written: every value judged as it is read, so that its error
// carries the value's place in the file.

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawScene {
    model: Option<Spanned<String>>,
    levels: Option<Spanned<Levels>>,
    method: Option<Spanned<MethodName>>,
    stop_depth: Option<u32>,
    lod: Option<Positive>,
    algo: Option<Spanned<String>>,
    leaf: Option<Spanned<String>>,
    ambient: Option<Unit>,
    camera: Option<Spanned<RawCamera>>,
    image: Option<RawImage>,
    #[serde(default)]
    light: Vec<Spanned<RawLight>>,
    ambient_occlusion: Option<RawAo>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawCamera {
    eye: Option<Point>,
    target: Option<Point>,
    up: Option<Direction>,
    fov: Option<Fov>,
}

#[derive(Deserialize, Default)]
#[serde(deny_unknown_fields)]
struct RawImage {
    width: Option<Side>,
    height: Option<Side>,
    background: Option<Color>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawLight {
    #[serde(rename = "type")]
    kind: LightType,
    direction: Option<Direction>,
    position: Option<Point>,
    color: Option<Color>,
    intensity: Option<NonNegative>,
    shadows: Option<bool>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawAo {
    samples: Samples,
    radius: Positive,
}

#[derive(Deserialize, Clone, Copy)]
#[serde(rename_all = "lowercase")]
enum LightType {
    Directional,
    Point,
}

#[derive(Deserialize, Clone, Copy)]
#[serde(rename_all = "lowercase")]
enum MethodName {
    Conservative,
    Subdivide,
}

fn finite3(v: [f64; 3]) -> Result<[f32; 3], String> {
    let f = v.map(|c| c as f32);
    if f.iter().all(|c| c.is_finite()) {
        Ok(f)
    } else {
        Err("expected three finite numbers".into())
    }
}

#[derive(Deserialize, Clone, Copy)]
#[serde(try_from = "[f64; 3]")]
struct Point(Vec3);
impl TryFrom<[f64; 3]> for Point {
    type Error = String;
    fn try_from(v: [f64; 3]) -> Result<Self, String> {
        finite3(v).map(|f| Point(Vec3::from(f)))
    }
}

/// A direction: not zero, made unit length.
#[derive(Deserialize, Clone, Copy)]
#[serde(try_from = "[f64; 3]")]
struct Direction(Vec3);
impl TryFrom<[f64; 3]> for Direction {
    type Error = String;
    fn try_from(v: [f64; 3]) -> Result<Self, String> {
        let u = crate::geom::unit_or_zero(Vec3::from(finite3(v)?));
        if u == Vec3::ZERO {
            return Err("a direction must not be [0, 0, 0]".into());
        }
        Ok(Direction(u))
    }
}

#[derive(Deserialize, Clone, Copy)]
#[serde(try_from = "[f64; 3]")]
struct Color([f32; 3]);
impl TryFrom<[f64; 3]> for Color {
    type Error = String;
    fn try_from(v: [f64; 3]) -> Result<Self, String> {
        let f = finite3(v)?;
        if f.iter().any(|&c| c < 0.0) {
            return Err("colour components must be 0 or more".into());
        }
        Ok(Color(f))
    }
}

/// Defines a newtype over a number read as `$from`, accepted where `$ok`.
macro_rules! number {
    ($name:ident($t:ty) from $from:literal as $raw:ty, $ok:expr, $rule:literal) => {
        #[derive(Deserialize, Clone, Copy)]
        #[serde(try_from = $from)]
        struct $name($t);
        impl TryFrom<$raw> for $name {
            type Error = String;
            fn try_from(v: $raw) -> Result<Self, String> {
                let ok: fn($raw) -> bool = $ok;
                if ok(v) {
                    Ok($name(v as $t))
                } else {
                    Err(format!(concat!($rule, ", not {}"), v))
                }
            }
        }
    };
}

number!(Levels(u32) from "i64" as i64, |v| (1..=crate::voxelize::MAX_LEVELS as i64).contains(&v), "must be between 1 and 21");
number!(Side(u32) from "i64" as i64, |v| (1..=16384).contains(&v), "must be between 1 and 16384 pixels");
number!(Samples(u32) from "i64" as i64, |v| (1..=MAX_AO_SAMPLES as i64).contains(&v), "must be between 1 and 1024 rays per pixel");
number!(Fov(f32) from "f64" as f64, |v| v > 0.0 && v < 180.0, "must be greater than 0 and less than 180 degrees");
number!(Unit(f32) from "f64" as f64, |v| (0.0..=1.0).contains(&v), "must be between 0 and 1");
number!(NonNegative(f32) from "f64" as f64, |v| v >= 0.0 && v.is_finite() && (v as f32).is_finite(), "must be a finite number, 0 or more");
number!(Positive(f32) from "f64" as f64, |v| v > 0.0 && (v as f32).is_finite() && (v as f32) > 0.0, "must be a finite number more than 0");

#[cfg(test)]
mod tests;
