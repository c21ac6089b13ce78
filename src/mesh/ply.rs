//! PLY input through ply-rs-bw: ASCII or binary (either byte order), plain or
//! gzip-compressed (detected from the data, not the name).
//!
//! Elements are read into typed structs through `PropertyAccess` rather than
//! ply-rs's `DefaultElement`, which builds a hash map per element and is several
//! times slower on million-face scans.
use super::{Mesh, MeshError};
use crate::util::files::open_regular;
use flate2::read::GzDecoder;
use glam::{Vec2, Vec3};
use ply_rs_bw::parser::{Parser, Reader};
use ply_rs_bw::ply::{
    BeginList, ElementDef, Encoding, Property, PropertyAccess, PropertyAccessResult, PropertyType, ScalarType,
};
use std::cell::RefCell;
use std::io::{BufRead, BufReader, Read};
use std::path::Path;
use std::rc::Rc;

const FACE_LISTS: [&str; 2] = ["vertex_indices", "vertex_index"];
const UV_NAMES: [(&str, &str); 3] = [("u", "v"), ("s", "t"), ("texture_u", "texture_v")];

#[derive(Default)]
struct Vertex {
    p: [f32; 3],
    uv: [f32; 2],
    c: [u8; 3],
}

impl Vertex {
    fn set_f32(&mut self, name: &str, v: f32) -> PropertyAccessResult {
        match name {
            "x" => self.p[0] = v,
            "y" => self.p[1] = v,
            "z" => self.p[2] = v,
            "u" | "s" | "texture_u" => self.uv[0] = v,
            "v" | "t" | "texture_v" => self.uv[1] = v,
            // Float colours are 0..1 by convention.
            "red" | "green" | "blue" => {
                return self.set_color(name, (v.clamp(0.0, 1.0) * 255.0).round() as u8)
            }
            _ => return PropertyAccessResult::Ignored,
        }
        PropertyAccessResult::Set
    }

    fn set_color(&mut self, name: &str, v: u8) -> PropertyAccessResult {
        match name {
            "red" => self.c[0] = v,
            "green" => self.c[1] = v,
            "blue" => self.c[2] = v,
            _ => return PropertyAccessResult::Ignored,
        }
        PropertyAccessResult::Set
    }
}

impl PropertyAccess for Vertex {
    fn new() -> Self {
        Self::default()
    }
    fn set_property(&mut self, name: &str, property: Property) -> PropertyAccessResult {
        if matches!(name, "red" | "green" | "blue") {
            if let Some(c) = property.to_u8_color_lossy() {
                return self.set_color(name, c);
            }
        }
        match property.to_f32_lossy() {
            Some(v) => self.set_f32(name, v),
            None => PropertyAccessResult::Ignored,
        }
    }
    fn set_float(&mut self, name: &str, v: f32) -> PropertyAccessResult {
        self.set_f32(name, v)
    }
    fn set_double(&mut self, name: &str, v: f64) -> PropertyAccessResult {
        self.set_f32(name, v as f32)
    }
    fn set_uchar(&mut self, name: &str, v: u8) -> PropertyAccessResult {
        match name {
            "red" | "green" | "blue" => self.set_color(name, v),
            _ => self.set_f32(name, v as f32),
        }
    }
}

/// A face's vertex list; signed and unsigned index types are kept apart so the
/// common `int`/`uint` lists are filled in place without conversion.
#[derive(Default)]
struct Face {
    signed: Vec<i32>,
    unsigned: Vec<u32>,
}

impl Face {
    fn indices(&self) -> impl Iterator<Item = i64> + '_ {
        let s = self.signed.iter().map(|&i| i as i64);
        let u = self.unsigned.iter().map(|&i| i as i64);
        s.chain(u)
    }
}

impl PropertyAccess for Face {
    fn new() -> Self {
        Self::default()
    }
    fn begin_list_int(&mut self, name: &str, _len: usize) -> BeginList<'_, i32> {
        if FACE_LISTS.contains(&name) {
            BeginList::Fill(&mut self.signed)
        } else {
            BeginList::UseSetter
        }
    }
    fn begin_list_uint(&mut self, name: &str, _len: usize) -> BeginList<'_, u32> {
        if FACE_LISTS.contains(&name) {
            BeginList::Fill(&mut self.unsigned)
        } else {
            BeginList::UseSetter
        }
    }
    fn set_property(&mut self, name: &str, property: Property) -> PropertyAccessResult {
        if !FACE_LISTS.contains(&name) {
            return PropertyAccessResult::Ignored;
        }
        match property {
            Property::ListChar(v) => self.signed = v.into_iter().map(i32::from).collect(),
            Property::ListShort(v) => self.signed = v.into_iter().map(i32::from).collect(),
            Property::ListUChar(v) => self.unsigned = v.into_iter().map(u32::from).collect(),
            Property::ListUShort(v) => self.unsigned = v.into_iter().map(u32::from).collect(),
            _ => return PropertyAccessResult::UnsupportedType,
        }
        PropertyAccessResult::Set
    }
}

/// Elements other than vertex and face, read only to get past them.
struct Skip;

impl PropertyAccess for Skip {
    fn new() -> Self {
        Skip
    }
}

/// Remembers the first I/O error of the decompressor, so a parse failure caused
/// by corrupt gzip data is reported as such and not as a malformed PLY.
struct Tracked<R> {
    inner: R,
    error: Rc<RefCell<Option<std::io::Error>>>,
}

impl<R: Read> Read for Tracked<R> {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        match self.inner.read(buf) {
            Err(e) => {
                // Keep the first error; the parser gets one of the same kind.
                let again = std::io::Error::new(e.kind(), e.to_string());
                self.error.borrow_mut().get_or_insert(e);
                Err(again)
            }
            ok => ok,
        }
    }
}

pub fn load(path: &Path) -> Result<Mesh, MeshError> {
    let err = |msg: String| MeshError::new(path, msg);
    // Only a regular file: a device or FIFO named as the mesh would be read for ever.
    let (file, _) = open_regular(path).map_err(|e| MeshError::caused_by(path, "cannot open file", e))?;
    let mut raw = BufReader::new(file);
    let magic = raw.fill_buf().map_err(|e| MeshError::caused_by(path, "cannot read file", e))?;
    let gz_error = Rc::new(RefCell::new(None));
    let magic_is_gz = magic.starts_with(&[0x1f, 0x8b]);
    let source: Box<dyn Read> = if magic_is_gz {
        Box::new(Tracked { inner: GzDecoder::new(raw), error: Rc::clone(&gz_error) })
    } else {
        Box::new(raw)
    };
    let mut reader = Reader::new(BufReader::with_capacity(1 << 16, source));
    // Prefer the decompressor's complaint: the parser's would describe symptoms.
    let gz_corrupt =
        || gz_error.borrow_mut().take().map(|g| MeshError::caused_by(path, "gzip data corrupt", g));
    let parse_err = |what: &str, e: ply_rs_bw::parser::ParseError| match gz_corrupt() {
        Some(g) => g,
        None => MeshError::caused_by(path, what, e),
    };

    let header =
        Parser::<Skip>::new().read_header(&mut reader).map_err(|e| parse_err("not a valid PLY file", e))?;
    let vdef = header.elements.get("vertex").ok_or_else(|| err("PLY file has no 'vertex' element".into()))?;
    let fdef = header.elements.get("face").ok_or_else(|| err("PLY file has no 'face' element".into()))?;
    for axis in ["x", "y", "z"] {
        match vdef.properties.get(axis).map(|p| &p.data_type) {
            Some(PropertyType::Scalar(_)) => {}
            Some(PropertyType::List(..)) => {
                return Err(err(format!("PLY vertex property '{axis}' is a list")))
            }
            None => return Err(err(format!("PLY vertex element has no '{axis}' property"))),
        }
    }
    check_face_list(path, fdef)?;
    let has = |name: &str| vdef.properties.contains_key(name);
    let has_colors = has("red") && has("green") && has("blue");
    let has_uv = UV_NAMES.iter().any(|(u, v)| has(u) && has(v));

    let mut vertices = None;
    let mut faces = None;
    for (name, def) in &header.elements {
        let read = match name.as_str() {
            "vertex" => Parser::<Vertex>::new()
                .read_payload_for_element(&mut reader, def, &header)
                .map(|v| vertices = Some(v)),
            "face" => {
                let read = read_faces(reader.get_mut(), def, header.encoding);
                faces = Some(read.map_err(|e| gz_corrupt().unwrap_or(e.into_mesh_error(path)))?);
                Ok(())
            }
            _ => Parser::<Skip>::new().read_payload_for_element(&mut reader, def, &header).map(drop),
        };
        read.map_err(|e| parse_err(&format!("invalid PLY data in element '{name}'"), e))?;
        if vertices.is_some() && faces.is_some() {
            break;
        }
    }
    // Reading to the end makes the decompressor verify its checksum, which is
    // how corruption that still inflates to plausible bytes is caught.
    if gz_error.borrow().is_none() && magic_is_gz {
        let _ = std::io::copy(reader.get_mut(), &mut std::io::sink());
    }
    if let Some(g) = gz_corrupt() {
        return Err(g);
    }
    let (Some(vertices), Some(faces)) = (vertices, faces) else {
        return Err(err("PLY data ended before the vertex and face elements".into()));
    };

    let n = vertices.len();
    let mut mesh = Mesh {
        source: path.to_string_lossy().into_owned(),
        positions: vertices.iter().map(|v| Vec3::from(v.p)).collect(),
        ..Default::default()
    };
    // Reported here with the file's own vertex numbering; validate() would
    // only see the position index.
    if let Some(i) = mesh.positions.iter().position(|p| !p.is_finite()) {
        return Err(err(format!("vertex {i} has a non-finite coordinate ({})", mesh.positions[i])));
    }
    if has_colors {
        mesh.colors = vertices.iter().map(|v| v.c).collect();
    }
    if has_uv {
        mesh.texcoords = vertices.iter().map(|v| Vec2::from(v.uv)).collect();
    }
    if let Some((f, i)) = faces.largest.filter(|&(_, i)| i >= n as u64) {
        return Err(err(format!("face {f} refers to vertex {i}, but the file has {n} vertices")));
    }
    mesh.triangles = faces.triangles;
    let skipped = faces.skipped;
    if skipped > 0 {
        eprintln!("warning: {}: skipped {skipped} face(s) with fewer than 3 vertices", path.display());
    }
    Ok(mesh)
}

/// The face element, read as triangles.
struct Faces {
    triangles: Vec<[u32; 3]>,
    /// Faces of fewer than 3 vertices, left out.
    skipped: usize,
    /// The largest vertex index of any face, and the first face that has it
    /// (checked against the vertex count once both elements are read).
    largest: Option<(usize, u64)>,
}

/// Why the face element could not be read.
enum FaceError {
    /// Face `face` has a negative vertex index.
    Negative { face: usize, index: i64 },
    /// The data ended after `read` of the header's `count` faces.
    Ended { read: usize, count: usize },
    /// Face `face` could not be parsed.
    Parse { face: usize, source: ply_rs_bw::parser::ParseError },
}

impl FaceError {
    fn into_mesh_error(self, path: &Path) -> MeshError {
        match self {
            FaceError::Negative { face, index } => {
                MeshError::new(path, format!("face {face} has a negative vertex index ({index})"))
            }
            FaceError::Ended { read, count } => MeshError::new(
                path,
                format!("invalid PLY data in element 'face': end of file after {read} of the header's {count} faces"),
            ),
            FaceError::Parse { face, source } => {
                MeshError::caused_by(path, format!("invalid PLY data in element 'face' (face {face})"), source)
            }
        }
    }
}

/// Reads the face element one face at a time, straight into triangles, so
/// that memory follows what the data holds rather than what the header
/// claims: ply-rs's element vector keeps 48 bytes for every face, even an
/// empty one, and a header claiming 2^32 faces over a gzip stream of zeros
/// asked for hundreds of gigabytes.
fn read_faces<R: BufRead>(reader: &mut R, def: &ElementDef, encoding: Encoding) -> Result<Faces, FaceError> {
    let parser = Parser::<Face>::new();
    let mut out = Faces { triangles: Vec::new(), skipped: 0, largest: None };
    let mut line = String::new();
    let mut poly = Vec::new();
    let ended = |read| FaceError::Ended { read, count: def.count };
    for f in 0..def.count {
        let face = match encoding {
            Encoding::Ascii => {
                line.clear();
                match reader.read_line(&mut line) {
                    Ok(0) => return Err(ended(f)),
                    Ok(_) => parser.read_ascii_element(&line, def),
                    Err(e) => Err(e.into()),
                }
            }
            Encoding::BinaryLittleEndian => parser.read_little_endian_element(reader, def),
            Encoding::BinaryBigEndian => parser.read_big_endian_element(reader, def),
        };
        let face = match face {
            Ok(face) => face,
            Err(e) if e.kind() == std::io::ErrorKind::UnexpectedEof => return Err(ended(f)),
            Err(source) => return Err(FaceError::Parse { face: f, source }),
        };
        poly.clear();
        for i in face.indices() {
            if i < 0 {
                return Err(FaceError::Negative { face: f, index: i });
            }
            if out.largest.is_none_or(|(_, m)| i as u64 > m) {
                out.largest = Some((f, i as u64));
            }
            // An index past u32 is past any vertex count this loader takes;
            // reported with the count above.
            poly.push(i.min(u32::MAX as i64) as u32);
        }
        if poly.len() < 3 {
            out.skipped += 1;
            continue;
        }
        for k in 1..poly.len() - 1 {
            out.triangles.push([poly[0], poly[k], poly[k + 1]]);
        }
    }
    Ok(out)
}

/// The face element must carry its vertex list as integers; anything else would
/// silently produce a mesh without faces.
fn check_face_list(path: &Path, fdef: &ElementDef) -> Result<(), MeshError> {
    let prop = FACE_LISTS.iter().find_map(|name| fdef.properties.get(*name)).ok_or_else(|| {
        MeshError::new(path, "PLY face element has no 'vertex_indices' (or 'vertex_index') list")
    })?;
    match &prop.data_type {
        PropertyType::List(_, t) if !matches!(t, ScalarType::Float | ScalarType::Double) => Ok(()),
        other => Err(MeshError::new(
            path,
            format!("PLY face property '{}' must be a list of integers, found {other:?}", prop.name),
        )),
    }
}

#[cfg(test)]
mod tests {
    use crate::mesh::Mesh;
    use flate2::write::GzEncoder;
    use std::io::Write;
    use std::path::{Path, PathBuf};

    const HEADER_END: &str = "end_header\n";

    fn write(dir: &Path, name: &str, bytes: &[u8]) -> PathBuf {
        let p = dir.join(name);
        std::fs::write(&p, bytes).unwrap();
        p
    }

    fn load_err(path: &Path) -> String {
        let e = crate::util::error_chain(&Mesh::load(path).expect_err("load should fail"));
        let name = path.file_name().unwrap().to_string_lossy();
        assert!(e.contains(&*name), "error does not name the file: {e}");
        e
    }

    fn ascii_square(faces: &str, nfaces: usize) -> String {
        format!(
            "ply\nformat ascii 1.0\ncomment unit square\nelement vertex 4\nproperty float x\n\
             property float y\nproperty float z\nelement face {nfaces}\n\
             property list uchar int vertex_indices\n{HEADER_END}\
             0 0 0\n1 0 0\n1 1 0\n0 1 0\n{faces}"
        )
    }

    /// The same two-triangle square, in binary: double y, an `edge` element
    /// between vertex and face, and `uchar uint` index lists.
    fn binary_square(big_endian: bool) -> Vec<u8> {
        let fmt = if big_endian { "big" } else { "little" };
        let mut out = format!(
            "ply\nformat binary_{fmt}_endian 1.0\nelement vertex 4\nproperty float x\n\
             property double y\nproperty float z\nelement edge 1\nproperty int a\n\
             property int b\nelement face 2\nproperty list uchar uint vertex_index\n{HEADER_END}"
        )
        .into_bytes();
        let f32b = |v: f32| {
            if big_endian {
                v.to_be_bytes()
            } else {
                v.to_le_bytes()
            }
        };
        let f64b = |v: f64| {
            if big_endian {
                v.to_be_bytes()
            } else {
                v.to_le_bytes()
            }
        };
        let u32b = |v: u32| {
            if big_endian {
                v.to_be_bytes()
            } else {
                v.to_le_bytes()
            }
        };
        for [x, y, z] in [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 1.0, 0.0], [0.0, 1.0, 0.0]] {
            out.extend(f32b(x));
            out.extend(f64b(y as f64));
            out.extend(f32b(z));
        }
        out.extend(u32b(0));
        out.extend(u32b(1));
        for tri in [[0u32, 1, 2], [0, 2, 3]] {
            out.push(3);
            for i in tri {
                out.extend(u32b(i));
            }
        }
        out
    }

    fn assert_square(mesh: &Mesh) {
        assert_eq!(mesh.positions.len(), 4);
        assert_eq!(mesh.positions[2], glam::Vec3::new(1.0, 1.0, 0.0));
        assert_eq!(mesh.triangles, vec![[0, 1, 2], [0, 2, 3]]);
    }

    #[test]
    fn ascii() {
        let dir = tempfile::tempdir().unwrap();
        let p = write(dir.path(), "a.ply", ascii_square("3 0 1 2\n3 0 2 3\n", 2).as_bytes());
        assert_square(&Mesh::load(&p).unwrap());
    }

    #[test]
    fn binary_little_and_big_endian() {
        let dir = tempfile::tempdir().unwrap();
        for big in [false, true] {
            let p = write(dir.path(), "b.ply", &binary_square(big));
            assert_square(&Mesh::load(&p).unwrap());
        }
    }

    #[test]
    fn gzip_detected_from_content() {
        let dir = tempfile::tempdir().unwrap();
        let mut gz = GzEncoder::new(Vec::new(), flate2::Compression::default());
        gz.write_all(&binary_square(false)).unwrap();
        let bytes = gz.finish().unwrap();
        assert_square(&Mesh::load(&write(dir.path(), "c.ply.gz", &bytes)).unwrap());
        // A gzip stream under a plain .ply name still loads.
        assert_square(&Mesh::load(&write(dir.path(), "c.ply", &bytes)).unwrap());
    }

    #[test]
    fn polygons_are_fan_triangulated_and_short_faces_skipped() {
        let dir = tempfile::tempdir().unwrap();
        let p = write(dir.path(), "q.ply", ascii_square("4 0 1 2 3\n2 0 1\n", 2).as_bytes());
        assert_square(&Mesh::load(&p).unwrap());
    }

    #[test]
    fn vertex_colors_and_texcoords() {
        let dir = tempfile::tempdir().unwrap();
        let text = format!(
            "ply\nformat ascii 1.0\nelement vertex 3\nproperty double x\nproperty double y\n\
             property double z\nproperty uchar red\nproperty uchar green\nproperty uchar blue\n\
             property float s\nproperty float t\nelement face 1\n\
             property list uchar ushort vertex_indices\n{HEADER_END}\
             0 0 0 255 0 0 0 0\n1 0 0 0 255 0 1 0\n0 1 0 0 0 255 0 1\n3 0 1 2\n"
        );
        let mesh = Mesh::load(&write(dir.path(), "c.ply", text.as_bytes())).unwrap();
        assert_eq!(mesh.colors, vec![[255, 0, 0], [0, 255, 0], [0, 0, 255]]);
        assert_eq!(mesh.texcoords[1], glam::Vec2::new(1.0, 0.0));
        assert!(mesh.has_varying_color());
        assert_eq!(mesh.color_at(0, glam::Vec3::new(0.0, 1.0, 0.0)), [0, 255, 0]);
        assert_eq!(mesh.color_at(0, glam::Vec3::new(0.5, 0.0, 0.5)), [128, 0, 128]);
    }

    #[test]
    fn missing_and_garbage_files() {
        let dir = tempfile::tempdir().unwrap();
        let e = load_err(&dir.path().join("nope.ply"));
        assert!(e.contains("cannot open file"), "{e}");
        let garbage: Vec<u8> = (0..2000u32).map(|i| (i * 7919 % 251) as u8).collect();
        let e = load_err(&write(dir.path(), "garbage.ply", &garbage));
        assert!(e.contains("not a valid PLY file"), "{e}");
        let e = load_err(&write(dir.path(), "text.ply", b"hello world\n"));
        assert!(e.contains("not a valid PLY file"), "{e}");
    }

    #[test]
    fn truncated_binary() {
        let dir = tempfile::tempdir().unwrap();
        let full = binary_square(false);
        let e = load_err(&write(dir.path(), "t.ply", &full[..full.len() - 5]));
        assert!(e.contains("invalid PLY data in element 'face'"), "{e}");
        assert!(e.to_lowercase().contains("end of file"), "{e}");
    }

    #[test]
    fn corrupt_gzip() {
        let dir = tempfile::tempdir().unwrap();
        let mut gz = GzEncoder::new(Vec::new(), flate2::Compression::default());
        gz.write_all(ascii_square("3 0 1 2\n3 0 2 3\n", 2).as_bytes()).unwrap();
        let good = gz.finish().unwrap();
        // Garbage after a valid gzip magic number.
        let mut bad = good[..10].to_vec();
        bad.extend([0xff; 40]);
        let e = load_err(&write(dir.path(), "g1.ply.gz", &bad));
        assert!(e.contains("gzip data corrupt"), "{e}");
        // A damaged checksum: inflates fine, fails verification.
        let mut bad = good.clone();
        let n = bad.len();
        bad[n - 6] ^= 0x55;
        let e = load_err(&write(dir.path(), "g2.ply.gz", &bad));
        assert!(e.contains("gzip data corrupt"), "{e}");
        // Truncated stream.
        let e = load_err(&write(dir.path(), "g3.ply.gz", &good[..good.len() / 2]));
        assert!(e.contains("gzip data corrupt"), "{e}");
    }

    #[test]
    fn bad_values() {
        let dir = tempfile::tempdir().unwrap();
        // Vertex 2's x (each vertex is float, double, float = 16 bytes).
        let mut nan = binary_square(false);
        let at = nan.windows(HEADER_END.len()).position(|w| w == HEADER_END.as_bytes());
        let at = at.unwrap() + HEADER_END.len() + 2 * 16;
        nan[at..at + 4].copy_from_slice(&f32::NAN.to_le_bytes());
        let e = load_err(&write(dir.path(), "nan.ply", &nan));
        assert!(e.contains("vertex 2 has a non-finite coordinate"), "{e}");
        nan[at..at + 4].copy_from_slice(&f32::INFINITY.to_le_bytes());
        let e = load_err(&write(dir.path(), "inf.ply", &nan));
        assert!(e.contains("vertex 2 has a non-finite coordinate"), "{e}");
        // ply-rs's ASCII grammar has no NaN literal: a parse error, with the line.
        let text = ascii_square("3 0 1 2\n", 1).replace("1 1 0\n", "1 nan 0\n");
        let e = load_err(&write(dir.path(), "nan_ascii.ply", text.as_bytes()));
        assert!(e.contains("invalid PLY data in element 'vertex'") && e.contains("nan"), "{e}");
        let e = load_err(&write(dir.path(), "range.ply", ascii_square("3 0 1 9\n", 1).as_bytes()));
        assert!(e.contains("face 0 refers to vertex 9, but the file has 4 vertices"), "{e}");
        let e = load_err(&write(dir.path(), "neg.ply", ascii_square("3 0 -1 2\n", 1).as_bytes()));
        assert!(e.contains("negative vertex index (-1)"), "{e}");
        let e = load_err(&write(dir.path(), "empty.ply", ascii_square("", 0).as_bytes()));
        assert!(e.contains("no triangles"), "{e}");
        let e = load_err(&write(dir.path(), "word.ply", ascii_square("3 0 one 2\n", 1).as_bytes()));
        assert!(e.contains("invalid PLY data in element 'face'"), "{e}");
    }

    #[test]
    fn bad_structure() {
        let dir = tempfile::tempdir().unwrap();
        let no_face = "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\n\
                       property float y\nproperty float z\nend_header\n0 0 0\n";
        let e = load_err(&write(dir.path(), "noface.ply", no_face.as_bytes()));
        assert!(e.contains("no 'face' element"), "{e}");
        let no_vertex = "ply\nformat ascii 1.0\nelement face 0\n\
                         property list uchar int vertex_indices\nend_header\n";
        let e = load_err(&write(dir.path(), "novertex.ply", no_vertex.as_bytes()));
        assert!(e.contains("no 'vertex' element"), "{e}");
        let no_z = ascii_square("", 0).replace("property float z\n", "");
        let e = load_err(&write(dir.path(), "noz.ply", no_z.as_bytes()));
        assert!(e.contains("no 'z' property"), "{e}");
        let float_list = ascii_square("", 0).replace("uchar int vertex", "uchar float vertex");
        let e = load_err(&write(dir.path(), "fl.ply", float_list.as_bytes()));
        assert!(e.contains("must be a list of integers"), "{e}");
        let no_list = ascii_square("", 0).replace("vertex_indices", "corners");
        let e = load_err(&write(dir.path(), "nolist.ply", no_list.as_bytes()));
        assert!(e.contains("no 'vertex_indices'"), "{e}");
    }

    #[test]
    fn unknown_extension() {
        let dir = tempfile::tempdir().unwrap();
        let p = write(dir.path(), "model.stl", b"solid x\n");
        let e = load_err(&p);
        assert!(e.contains("unknown mesh format"), "{e}");
    }
}
