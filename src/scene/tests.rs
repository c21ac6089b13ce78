use super::*;

fn parse(text: &str) -> Result<Scene, SceneError> {
    Scene::parse(text, Path::new("dir/s.toml"))
}

/// The error's (line, key, message).
fn err(text: &str) -> (usize, String, String) {
    match parse(text).unwrap_err() {
        SceneError::Invalid { line, key, message, path } => {
            assert_eq!(path, Path::new("dir/s.toml"));
            (line, key, message)
        }
        e => panic!("{e}"),
    }
}

#[test]
fn the_issues_example_scene_reads_as_written() {
    let s = parse(
        r#"
model = "dragon.svo"
[camera]
eye = [0.05, 0.17, 0.2]
target = [0.0, 0.12, 0.0]
up = [0, 1, 0]
fov = 40
[image]
width = 1024
height = 768
background = [0.08, 0.08, 0.1]
[[light]]
type = "directional"
direction = [0.0, 2.0, 0.0]
color = [1, 1, 1]
intensity = 1.0
shadows = true
[[light]]
type = "point"
position = [1, 2, 3]
shadows = false
[ambient_occlusion]
samples = 16
radius = 0.02
"#,
    )
    .unwrap();
    assert_eq!(s.model.as_deref(), Some(Path::new("dir/dragon.svo")), "relative to the scene's directory");
    assert_eq!(s.camera.eye, Some(Vec3::new(0.05, 0.17, 0.2)));
    assert_eq!(s.camera.up, Some(Vec3::Y));
    assert_eq!(s.camera.fov, Some(40.0));
    assert_eq!((s.width, s.height), (Some(1024), Some(768)));
    assert_eq!(s.background, Some([20, 20, 26]));
    assert_eq!(s.lights.len(), 2);
    assert_eq!(s.lights[0].kind, LightKind::Directional { to_light: Vec3::Y }, "made unit length");
    assert!(s.lights[0].shadows);
    assert_eq!(s.lights[1].kind, LightKind::Point { position: Vec3::new(1.0, 2.0, 3.0) });
    assert!(!s.lights[1].shadows);
    assert_eq!(s.lights[1].color, Vec3::ONE);
    assert_eq!(s.ambient_occlusion, Some(AmbientOcclusion { samples: 16, radius: 0.02 }));
}

#[test]
fn an_empty_scene_has_no_effects_and_an_absolute_model_stays() {
    let s = parse("").unwrap();
    assert!(s.lights.is_empty() && s.ambient_occlusion.is_none() && s.model.is_none());
    let s = parse("model = \"/data/m.obj\"\nlevels = 7\nmethod = \"subdivide\"\nalgo = \"scalar\"").unwrap();
    assert_eq!(s.model.as_deref(), Some(Path::new("/data/m.obj")));
    assert_eq!((s.levels, s.method, s.algo), (Some(7), Some(Method::Subdivide), Some(Algo::Scalar)));
    assert_eq!(s.lod, None);
    assert_eq!(parse("lod = 1.5").unwrap().lod, Some(1.5));
}

#[test]
fn errors_name_the_line_and_the_key() {
    let (line, key, msg) = err("levels = 9\n[camera]\nfov = 40\nzoom = 2\n");
    assert_eq!((line, key.as_str()), (4, "camera.zoom"), "{msg}");
    assert!(msg.contains("unknown field `zoom`"), "{msg}");

    let (line, key, msg) = err("[camera]\neye = [0, 0, 1]\n\nfov = 200\n");
    assert_eq!((line, key.as_str()), (4, "camera.fov"), "{msg}");
    assert!(msg.contains("less than 180"), "{msg}");

    let text = "[[light]]\ntype = \"directional\"\ndirection = [1, 0, 0]\n[[light]]\ntype = \"point\"\nposition = [0, 0, 0]\ncolor = [1, -1, 0]\n";
    let (line, key, msg) = err(text);
    assert_eq!((line, key.as_str()), (7, "light[1].color"), "{msg}");

    let (line, key, msg) = err("[[light]]\ntype = \"spot\"\n");
    assert_eq!((line, key.as_str()), (2, "light[0].type"), "{msg}");
    assert!(msg.contains("spot"), "{msg}");

    let (line, key, msg) =
        err("model = \"m.obj\"\n[[light]]\ntype = \"directional\"\ndirection = [0, 0, 0]\n");
    assert_eq!((line, key.as_str()), (4, "light[0].direction"), "{msg}");

    let (line, key, msg) = err("levels = 30\n");
    assert_eq!((line, key.as_str()), (1, "levels"), "{msg}");
    let (_, key, msg) = err("levels = \"ten\"\n");
    assert_eq!(key, "levels", "{msg}");
    let (line, key, _) = err("\n\n[ambient_occlusion]\nsamples = 0\nradius = 1\n");
    assert_eq!((line, key.as_str()), (4, "ambient_occlusion.samples"));
    let (line, key, _) = err("[ambient_occlusion]\nsamples = 4\nradius = -1\n");
    assert_eq!((line, key.as_str()), (3, "ambient_occlusion.radius"));
    let (_, key, msg) = err("[ambient_occlusion]\nsamples = 4\n");
    assert!(key.starts_with("ambient_occlusion") && msg.contains("radius"), "{key}: {msg}");
    let (line, key, msg) = err("\nlod = -1\n");
    assert_eq!((line, key.as_str()), (2, "lod"), "{msg}");
    let (line, key, _) = err("colour = 3\n");
    assert_eq!((line, key.as_str()), (1, "colour"));
}

#[test]
fn judged_after_reading_errors_name_their_place_too() {
    // A directional light without a direction, a point light with one.
    let (line, key, msg) = err("ambient = 0.1\n\n[[light]]\ntype = \"directional\"\n");
    assert_eq!((line, key.as_str()), (3, "light[0]"), "{msg}");
    assert!(msg.contains("direction"), "{msg}");
    let (_, key, msg) = err("[[light]]\ntype = \"point\"\nposition = [0, 0, 0]\ndirection = [0, 1, 0]\n");
    assert_eq!(key, "light[0]", "{msg}");
    let (line, key, msg) = err("model = \"d.svo\"\nlevels = 9\n");
    assert_eq!((line, key.as_str()), (2, "levels"), "{msg}");
    let (line, key, msg) = err("algo = \"fastest\"\n");
    assert_eq!((line, key.as_str()), (1, "algo"), "{msg}");
    assert!(msg.contains("packet-fast"), "{msg}");
    let (_, key, msg) = err("[camera]\neye = [1, 2, 3]\ntarget = [1, 2, 3]\n");
    assert_eq!(key, "camera", "{msg}");
}

#[test]
fn broken_toml_and_unreadable_files_are_errors_not_panics() {
    let (line, _, _) = err("a = [1, 2\nb = 3\n");
    assert!(line >= 1);
    let (line, _, _) = err("[camera\n");
    assert_eq!(line, 1);
    let e = Scene::load(Path::new("/nonexistent/scene.toml")).unwrap_err().to_string();
    assert!(e.contains("/nonexistent/scene.toml") && e.contains("cannot read"), "{e}");
    let shown = parse("[camera]\nfov = 0\n").unwrap_err().to_string();
    assert!(shown.starts_with("dir/s.toml:2: camera.fov: "), "{shown}");
}
