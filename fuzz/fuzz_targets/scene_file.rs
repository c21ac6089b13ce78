//! Scene files: any bytes are a scene or an error naming the file, a line
//! within the text and a key (never a panic).
#![no_main]
use libfuzzer_sys::fuzz_target;
use std::path::Path;
use svocast::scene::{Scene, SceneError};

fuzz_target!(|data: &[u8]| {
    let text = String::from_utf8_lossy(data);
    match Scene::parse(&text, Path::new("fuzz/scene.toml")) {
        Ok(s) => {
            for l in &s.lights {
                assert!(l.color.is_finite() && l.intensity.is_finite() && l.intensity >= 0.0);
            }
            if let Some(ao) = s.ambient_occlusion {
                assert!(ao.samples >= 1 && ao.radius > 0.0 && ao.radius.is_finite());
            }
        }
        Err(SceneError::Invalid { line, path, .. }) => {
            assert_eq!(path, Path::new("fuzz/scene.toml"));
            assert!(line >= 1 && line <= text.lines().count().max(1) + 1, "line {line}");
        }
        Err(e) => panic!("not an I/O error from text: {e}"),
    }
});
