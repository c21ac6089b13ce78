//! OBJ + MTL input through tobj.
//!
//! tobj does the parsing; around it this module adds what tobj leaves to the
//! caller or gets wrong for us: a pre-pass that checks face indices (tobj reports
//! only "out of bounds", without a line, and overflows on some negative indices),
//! MTL files resolved relative to the OBJ and textures relative to the MTL,
//! Windows paths in `mtllib`/`map_Kd`, and malformed `Kd` lines that would make
//! tobj panic.
use super::{Material, Mesh, MeshError, Texture, DEFAULT_COLOR};
use crate::util::files::read_regular;
use glam::{Vec2, Vec3};
use std::cell::RefCell;
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// Diffuse colour of a material without `Kd`: the same grey as a surface with no
/// material at all, so a bare `newmtl` does not change how a model looks.
const DEFAULT_DIFFUSE: [f32; 3] =
    [DEFAULT_COLOR[0] as f32 / 255.0, DEFAULT_COLOR[1] as f32 / 255.0, DEFAULT_COLOR[2] as f32 / 255.0];

/// Largest material library read: real ones are kilobytes.
pub const MTL_LIMIT: u64 = 64 << 20;

/// Loads an OBJ file, printing warnings (missing MTL or textures) to stderr.
pub fn load(path: &Path) -> Result<Mesh, MeshError> {
    let mut warnings = Vec::new();
    let mesh = load_with_warnings(path, &mut warnings);
    for w in &warnings {
        eprintln!("warning: {w}");
    }
    mesh
}

/// Like [`load`], but collects the warnings instead of printing them.
pub(crate) fn load_with_warnings(path: &Path, warnings: &mut Vec<String>) -> Result<Mesh, MeshError> {
    // Only a regular file: a device or FIFO named as the mesh would be read forever.
    let bytes =
        read_regular(path, u64::MAX).map_err(|e| MeshError::caused_by(path, "cannot read file", e))?;
    let text = String::from_utf8(bytes).map_err(|e| {
        MeshError::new(
            path,
            format!(
                "not a valid OBJ file: not UTF-8 text (invalid byte at offset {})",
                e.utf8_error().valid_up_to()
            ),
        )
    })?;
    parse(path, &text, warnings)
}

/// Parses OBJ `text` as if read from `path` (material libraries and textures
/// are resolved relative to it).
pub(crate) fn parse(path: &Path, text: &str, warnings: &mut Vec<String>) -> Result<Mesh, MeshError> {
    let err = |msg: String| MeshError::new(path, msg);
    check_indices(path, text)?;

    let obj_dir = path.parent().unwrap_or(Path::new("")).to_path_buf();
    // (MTL path, number of materials it contributed), in tobj's merge order, so
    // each material can find the directory its texture paths are relative to.
    let libs: RefCell<Vec<(PathBuf, usize)>> = RefCell::new(Vec::new());
    let lib_warnings: RefCell<Vec<String>> = RefCell::new(Vec::new());
    let options =
        tobj::LoadOptions { triangulate: true, single_index: true, ignore_points: true, ignore_lines: true };
    let result = tobj::load_obj_buf(&mut text.as_bytes(), &options, |mtl: &Path| {
        let full = obj_dir.join(normalize_relative(&mtl.to_string_lossy()));
        let without = |why: String| {
            let warning = format!("{}: {why}; the mesh is loaded without its materials", full.display());
            lib_warnings.borrow_mut().push(warning);
            None
        };
        // A material library is a small text file: a device (`mtllib /dev/zero`),
        // a FIFO or anything over the cap is refused instead of read for ever.
        let text = read_regular(&full, MTL_LIMIT).and_then(|b| {
            String::from_utf8(b)
                .map_err(|_| std::io::Error::new(std::io::ErrorKind::InvalidData, "not UTF-8 text"))
        });
        let loaded = match text {
            Ok(mtl_text) => {
                let (clean, notes) = sanitize_mtl(&mtl_text);
                for n in notes {
                    lib_warnings.borrow_mut().push(format!("{}: {n}", full.display()));
                }
                match tobj::load_mtl_buf(&mut clean.as_bytes()) {
                    Ok(loaded) => Some(loaded),
                    Err(e) => without(format!("not a valid MTL file: {e}")),
                }
            }
            Err(e) => without(format!("cannot read material library: {e}")),
        };
        libs.borrow_mut().push((full, loaded.as_ref().map_or(0, |(m, _)| m.len())));
        loaded.ok_or(tobj::LoadError::OpenFileFailed)
    });
    warnings.extend(lib_warnings.into_inner());
    let (models, materials) = result.map_err(|e| err(format!("not a valid OBJ file: {e}")))?;
    // A failed library was already reported above.
    let tobj_materials = materials.unwrap_or_default();

    let mut dirs = Vec::with_capacity(tobj_materials.len());
    for (lib, count) in libs.into_inner() {
        let dir = lib.parent().unwrap_or(Path::new("")).to_path_buf();
        dirs.extend(std::iter::repeat_n(dir, count));
    }
    let mut cache = HashMap::new();
    let materials: Vec<Material> = tobj_materials
        .iter()
        .enumerate()
        .map(|(i, m)| {
            let dir = dirs.get(i).map(PathBuf::as_path).unwrap_or(&obj_dir);
            convert_material(m, dir, &mut cache, warnings)
        })
        .collect();

    let mut mesh = Mesh { source: path.to_string_lossy().into_owned(), ..Default::default() };
    for model in &models {
        append_model(&mut mesh, model, materials.len(), warnings);
    }
    let n = mesh.positions.len();
    if !mesh.texcoords.is_empty() {
        mesh.texcoords.resize(n, Vec2::ZERO);
    }
    if !mesh.colors.is_empty() {
        mesh.colors.resize(n, DEFAULT_COLOR);
    }
    mesh.materials = materials;
    if mesh.materials.is_empty() {
        mesh.triangle_materials.clear();
    }
    Ok(mesh)
}

fn append_model(mesh: &mut Mesh, model: &tobj::Model, n_materials: usize, warnings: &mut Vec<String>) {
    let m = &model.mesh;
    let base = mesh.positions.len();
    let nv = m.positions.len() / 3;
    mesh.positions.extend(m.positions.chunks_exact(3).map(|p| Vec3::new(p[0], p[1], p[2])));
    // tobj appends attributes only for face vertices that have them, so a model
    // mixing faces with and without `vt` yields a misaligned array; such
    // attributes cannot be attributed to vertices and are dropped.
    if !m.texcoords.is_empty() {
        if m.texcoords.len() == nv * 2 {
            mesh.texcoords.resize(base, Vec2::ZERO);
            mesh.texcoords.extend(m.texcoords.chunks_exact(2).map(|t| Vec2::new(t[0], t[1])));
        } else {
            warnings.push(format!(
                "{}: object '{}' gives texture coordinates for only some face vertices; ignoring them",
                mesh.source, model.name
            ));
        }
    }
    if !m.vertex_color.is_empty() && m.vertex_color.len() == nv * 3 {
        mesh.colors.resize(base, DEFAULT_COLOR);
        mesh.colors.extend(
            m.vertex_color
                .chunks_exact(3)
                .map(|c| [c[0], c[1], c[2]].map(|x| (x.clamp(0.0, 1.0) * 255.0).round() as u8)),
        );
    }
    let first_tri = mesh.triangles.len();
    mesh.triangles.extend(m.indices.chunks_exact(3).map(|t| [t[0], t[1], t[2]].map(|i| i + base as u32)));
    let material = match m.material_id {
        Some(id) if id < n_materials => id as u32,
        _ => u32::MAX,
    };
    mesh.triangle_materials.resize(first_tri, u32::MAX);
    mesh.triangle_materials.resize(mesh.triangles.len(), material);
}

fn convert_material(
    m: &tobj::Material,
    dir: &Path,
    cache: &mut HashMap<PathBuf, Result<Arc<Texture>, Arc<MeshError>>>,
    warnings: &mut Vec<String>,
) -> Material {
    let texture = m.diffuse_texture.as_deref().and_then(|spec| {
        let file = texture_file_name(spec);
        let full = dir.join(normalize_relative(file));
        let entry =
            cache.entry(full.clone()).or_insert_with(|| Texture::load(&full).map(Arc::new).map_err(Arc::new));
        match entry {
            Ok(t) => Some(Arc::clone(t)),
            Err(e) => {
                warnings.push(format!(
                    "texture of material '{}' not loaded: {}; using the material colour instead",
                    m.name,
                    crate::util::error_chain(&**e)
                ));
                None
            }
        }
    });
    Material { name: m.name.clone(), diffuse: m.diffuse.unwrap_or(DEFAULT_DIFFUSE), texture }
}

/// The file name in a `map_Kd` value. Options (`-s 1 1 1 file.png`) precede the
/// name; their arity varies, so with options present the last word is taken, at
/// the cost of names with spaces in that case.
fn texture_file_name(spec: &str) -> &str {
    let spec = spec.trim();
    if spec.starts_with('-') {
        spec.split_whitespace().last().unwrap_or(spec)
    } else {
        spec
    }
}

/// Accepts Windows-style relative paths (`.\tex.jpg`) as written by many
/// exporters: backslashes become separators and a leading `./` is dropped.
fn normalize_relative(p: &str) -> PathBuf {
    let mut s = p.trim().replace('\\', "/");
    while let Some(rest) = s.strip_prefix("./") {
        s = rest.trim_start_matches('/').to_string();
    }
    PathBuf::from(s)
}

/// Rewrites colour lines tobj cannot take: it panics on `Kd` with fewer than
/// three numbers. One number means grey (MTL allows `Kd r`); other short forms
/// are dropped with a note.
fn sanitize_mtl(text: &str) -> (String, Vec<String>) {
    let mut out = String::with_capacity(text.len());
    let mut notes = Vec::new();
    for (n, line) in text.lines().enumerate() {
        let mut words = line.split_whitespace();
        let key = words.next();
        if let Some(k @ ("Ka" | "Kd" | "Ks" | "Ke")) = key {
            let values: Vec<&str> = words.collect();
            match values.len() {
                1 => {
                    let v = values[0];
                    out.push_str(&format!("{k} {v} {v} {v}\n"));
                    continue;
                }
                0 | 2 => {
                    notes.push(format!(
                        "line {}: '{k}' needs 1 or 3 values, found {}; ignored",
                        n + 1,
                        values.len()
                    ));
                    continue;
                }
                _ => {}
            }
        }
        out.push_str(line);
        out.push('\n');
    }
    (out, notes)
}

/// Checks every face index against the vertex, texcoord and normal counts, so a
/// bad index is reported with its line rather than as tobj's bare "out of
/// bounds" (and never reaches tobj's unchecked arithmetic on relative indices).
fn check_indices(path: &Path, text: &str) -> Result<(), MeshError> {
    let err = |m: String| MeshError::new(path, format!("not a valid OBJ file: {m}"));
    const KINDS: [&str; 3] = ["vertex", "texture coordinate", "normal"];
    let mut count = [0i64; 3];
    // Largest positive index of each kind and its line: OBJ allows faces to
    // refer to elements defined later, so these are checked at the end.
    let mut max_ref = [(0i64, 0usize); 3];
    for (n, line) in text.lines().enumerate() {
        let line_no = n + 1;
        let mut words = line.split_whitespace();
        match words.next() {
            Some("v") => count[0] += 1,
            Some("vt") => count[1] += 1,
            Some("vn") => count[2] += 1,
            Some("f") => {
                for word in words {
                    for (k, part) in word.split('/').enumerate().take(3) {
                        if part.is_empty() {
                            continue;
                        }
                        let i: i64 = part.parse().map_err(|_| {
                            err(format!("line {line_no}: face index '{part}' is not an integer"))
                        })?;
                        let kind = KINDS[k];
                        if i == 0 {
                            return Err(err(format!(
                                "line {line_no}: {kind} index 0 in a face (OBJ indices start at 1)"
                            )));
                        }
                        if i < 0 && -i > count[k] {
                            return Err(err(format!(
                                "line {line_no}: negative (relative) {kind} index {i} reaches \
                                 before the first {kind}: only {} defined so far",
                                count[k]
                            )));
                        }
                        if i > max_ref[k].0 {
                            max_ref[k] = (i, line_no);
                        }
                    }
                }
            }
            _ => {}
        }
    }
    if count[0] == 0 && max_ref[0].0 == 0 {
        return Err(err("no vertex ('v') or face ('f') statements".into()));
    }
    for k in 0..3 {
        let (i, line_no) = max_ref[k];
        // tobj ignores texcoord/normal references when the file has none.
        if i > count[k] && (k == 0 || count[k] > 0) {
            return Err(err(format!(
                "line {line_no}: face refers to {} {i}, but the file defines only {}",
                KINDS[k], count[k]
            )));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec3;

    fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
        let p = dir.join(name);
        if let Some(parent) = p.parent() {
            std::fs::create_dir_all(parent).unwrap();
        }
        std::fs::write(&p, text).unwrap();
        p
    }

    fn load_err(path: &Path) -> String {
        let e = Mesh::load(path).expect_err("load should fail").to_string();
        let name = path.file_name().unwrap().to_string_lossy();
        assert!(e.contains(&*name), "error does not name the file: {e}");
        e
    }

    /// A unit square in two triangles with texture coordinates, after `head`.
    fn square(head: &str) -> String {
        format!(
            "{head}\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\n\
             usemtl tex\nf 1/1 2/2 3/3\nusemtl plain\nf 1/1 3/3 4/4\n"
        )
    }

    /// 2×2 PNG: bottom-left texel (u,v ≈ 0) is pure green.
    fn write_png(path: &Path) {
        std::fs::create_dir_all(path.parent().unwrap()).unwrap();
        let mut img = image::RgbImage::from_pixel(2, 2, image::Rgb([9, 9, 9]));
        img.put_pixel(0, 1, image::Rgb([0, 255, 0]));
        img.save(path).unwrap();
    }

    #[test]
    fn mtl_and_texture_resolved_relative_to_mtl_with_windows_paths() {
        let dir = tempfile::tempdir().unwrap();
        write_png(&dir.path().join("mat/tex/c.png"));
        write(
            dir.path(),
            "mat/lib.mtl",
            "newmtl tex\nKd 1 0 0\nmap_Kd .\\tex\\c.png\n\
             newmtl plain\nKd 0.5\n\
             newmtl same\nmap_Kd -s 1 1 1 tex/c.png\n",
        );
        let obj = write(dir.path(), "m.obj", &square("mtllib mat\\lib.mtl"));
        let mut warnings = Vec::new();
        let mesh = load_with_warnings(&obj, &mut warnings).unwrap();
        mesh.validate().unwrap();
        assert!(warnings.is_empty(), "{warnings:?}");
        assert_eq!(mesh.triangles.len(), 2);
        assert_eq!(mesh.materials.len(), 3);
        let [tex, plain, same] = [0, 1, 2].map(|i| &mesh.materials[i]);
        assert_eq!(plain.diffuse, [0.5; 3]);
        assert!(plain.texture.is_none());
        // No Kd: the untextured colour is the mesh default.
        assert_eq!(same.diffuse, DEFAULT_DIFFUSE);
        // One image behind two materials is decoded once.
        assert!(Arc::ptr_eq(tex.texture.as_ref().unwrap(), same.texture.as_ref().unwrap()));
        assert_eq!(mesh.triangle_materials, vec![0, 1]);
        // Near vertex 1 (uv 0,0) the texture's green shows, not Kd red.
        assert_eq!(mesh.color_at(0, Vec3::new(0.9, 0.05, 0.05)), [0, 255, 0]);
        assert_eq!(mesh.color_at(1, Vec3::splat(1.0 / 3.0)), [128, 128, 128]);
    }

    #[test]
    fn missing_texture_falls_back_to_material_colour() {
        let dir = tempfile::tempdir().unwrap();
        write(dir.path(), "m.mtl", "newmtl tex\nKd 1 0 0\nmap_Kd gone.png\nnewmtl plain\nKd 0 0 1\n");
        let obj = write(dir.path(), "m.obj", &square("mtllib m.mtl"));
        let mut warnings = Vec::new();
        let mesh = load_with_warnings(&obj, &mut warnings).unwrap();
        assert_eq!(warnings.len(), 1, "{warnings:?}");
        assert!(warnings[0].contains("gone.png") && warnings[0].contains("'tex'"));
        assert!(mesh.materials[0].texture.is_none());
        assert_eq!(mesh.color_at(0, Vec3::splat(1.0 / 3.0)), [255, 0, 0]);
        // The printing entry point succeeds as well.
        assert!(Mesh::load(&obj).is_ok());
    }

    #[test]
    fn missing_mtl_is_a_warning() {
        let dir = tempfile::tempdir().unwrap();
        let obj = write(dir.path(), "m.obj", &square("mtllib absent.mtl"));
        let mut warnings = Vec::new();
        let mesh = load_with_warnings(&obj, &mut warnings).unwrap();
        assert!(warnings[0].contains("absent.mtl"), "{warnings:?}");
        assert!(mesh.materials.is_empty() && mesh.triangle_materials.is_empty());
        assert_eq!(mesh.color_at(0, Vec3::splat(1.0 / 3.0)), DEFAULT_COLOR);
        mesh.validate().unwrap();
    }

    #[test]
    fn malformed_kd_does_not_panic() {
        let dir = tempfile::tempdir().unwrap();
        write(dir.path(), "m.mtl", "newmtl tex\nKd\nnewmtl plain\nKd 0.1 0.2\n");
        let obj = write(dir.path(), "m.obj", &square("mtllib m.mtl"));
        let mut warnings = Vec::new();
        let mesh = load_with_warnings(&obj, &mut warnings).unwrap();
        assert_eq!(warnings.len(), 2, "{warnings:?}");
        assert!(warnings[0].contains("line 2") && warnings[0].contains("'Kd'"));
        assert_eq!(mesh.materials[1].diffuse, DEFAULT_DIFFUSE);
    }

    #[test]
    fn groups_merge_with_offsets_and_quads_triangulate() {
        let dir = tempfile::tempdir().unwrap();
        let text = "o a\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3 4\n\
                    o b\nv 0 0 1\nv 1 0 1\nv 0 1 1\nf -3 -2 -1\n";
        let mesh = Mesh::load(&write(dir.path(), "g.obj", text)).unwrap();
        assert_eq!(mesh.triangles.len(), 3);
        assert_eq!(mesh.positions.len(), 7);
        let z: Vec<f32> = mesh.triangles[2].iter().map(|&i| mesh.positions[i as usize].z).collect();
        assert_eq!(z, vec![1.0; 3]);
        assert!(mesh.texcoords.is_empty());
    }

    #[test]
    fn errors_name_file_and_problem() {
        let dir = tempfile::tempdir().unwrap();
        let d = dir.path();
        let e = load_err(&d.join("nothere.obj"));
        assert!(e.contains("cannot read file"), "{e}");
        let garbage: Vec<u8> = (0..2000u32).map(|i| (i * 7919 % 251) as u8).collect();
        std::fs::write(d.join("garbage.obj"), garbage).unwrap();
        let e = load_err(&d.join("garbage.obj"));
        assert!(e.contains("not a valid OBJ file"), "{e}");
        let e = load_err(&write(d, "words.obj", "hello there\nthis is text\n"));
        assert!(e.contains("no vertex ('v') or face ('f') statements"), "{e}");
        let e = load_err(&write(d, "nan.obj", "v 0 0 0\nv 1 nan 0\nv 0 1 0\nf 1 2 3\n"));
        assert!(e.contains("non-finite coordinate"), "{e}");
        let e = load_err(&write(d, "range.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 7\n"));
        assert!(e.contains("line 4: face refers to vertex 7, but the file defines only 3"), "{e}");
        let e = load_err(&write(d, "neg.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 -4\n"));
        assert!(e.contains("negative (relative) vertex index -4"), "{e}");
        let e = load_err(&write(d, "negvt.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1/-1 2 3\nvt 0 0\n"));
        assert!(e.contains("texture coordinate index -1"), "{e}");
        let e = load_err(&write(d, "zero.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 0 1 2\n"));
        assert!(e.contains("index 0"), "{e}");
        let e = load_err(&write(d, "noint.obj", "v 0 0 0\nf 1 x 2\n"));
        assert!(e.contains("'x' is not an integer"), "{e}");
        let e = load_err(&write(d, "badv.obj", "v 0 zero 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n"));
        assert!(e.contains("not a valid OBJ file: position parse error"), "{e}");
        let e = load_err(&write(d, "empty.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\n"));
        assert!(e.contains("no triangles"), "{e}");
        let e = load_err(&write(d, "flat.obj", "v 1 1 1\nv 1 1 1\nv 1 1 1\nf 1 2 3\n"));
        assert!(e.contains("zero extent"), "{e}");
    }
}
