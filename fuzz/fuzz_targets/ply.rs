//! A PLY file (ASCII, binary little- or big-endian; or gzip-compressed, the
//! loader goes by the magic number), loaded as given as m.ply and again
//! gzip-compressed as m.ply.gz: both must give the same mesh or both fail.
//! An accepted mesh is voxelized at 4 levels by both methods.
#![no_main]
use flate2::{write::GzEncoder, Compression};
use libfuzzer_sys::fuzz_target;
use std::io::Write;
use svocast::mesh::Mesh;

fuzz_target!(|data: &[u8]| {
    let plain = Mesh::load(&svocast_fuzz::put("m.ply", data));
    let mut gz = GzEncoder::new(Vec::new(), Compression::fast());
    gz.write_all(data).unwrap();
    let packed = Mesh::load(&svocast_fuzz::put("m.ply.gz", &gz.finish().unwrap()));
    // A gzip input compressed again is gzip inside gzip: not a PLY.
    if !data.starts_with(&[0x1f, 0x8b]) {
        match (&plain, &packed) {
            (Ok(a), Ok(b)) => {
                assert_eq!((&a.positions, &a.triangles, &a.colors), (&b.positions, &b.triangles, &b.colors));
            }
            (Err(_), Err(_)) => {}
            (a, b) => panic!("plain {:?}, compressed {:?}", a.as_ref().err(), b.as_ref().err()),
        }
    }
    for m in [plain, packed] {
        match m {
            Ok(m) => svocast_fuzz::voxelize(&m),
            Err(e) => assert!(e.to_string().contains("m.ply"), "{e}"),
        }
    }
});
