//! An OBJ with its material library and texture: the input is the three
//! files joined by lines of `%%%%` (OBJ, then MTL, then the image, PNG or
//! JPEG), written as m.obj, m.mtl and t.img beside it for the OBJ's `mtllib`
//! and the MTL's `map_Kd` to name; loaded through the mesh loader and
//! voxelized at 4 levels by both methods.
#![no_main]
use libfuzzer_sys::fuzz_target;
use svocast::mesh::Mesh;

const SEPARATOR: &[u8] = b"\n%%%%\n";

fn split(data: &[u8]) -> (&[u8], &[u8]) {
    match data.windows(SEPARATOR.len()).position(|w| w == SEPARATOR) {
        Some(i) => (&data[..i], &data[i + SEPARATOR.len()..]),
        None => (data, &[]),
    }
}

fuzz_target!(|data: &[u8]| {
    let (obj, rest) = split(data);
    let (mtl, image) = split(rest);
    svocast_fuzz::put("m.mtl", mtl);
    svocast_fuzz::put("t.img", image);
    let p = svocast_fuzz::put("m.obj", obj);
    let mesh = match Mesh::load(&p) {
        Ok(m) => m,
        Err(e) => {
            assert!(e.to_string().contains(svocast_fuzz::scratch().to_str().unwrap()), "{e}");
            return;
        }
    };
    svocast_fuzz::voxelize(&mesh);
});
