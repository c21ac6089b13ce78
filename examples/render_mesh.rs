//! The library from end to end: voxelize a mesh straight into an `.svo` file,
//! open the file through the page store, ray cast one frame and write a PNG.
//!
//! `cargo run --release --example render_mesh [MESH] [OUT.png]` (default: the
//! bundled bunny, `render_mesh.png` in the system's temporary directory).

use std::path::PathBuf;
use svocast::mesh::Mesh;
use svocast::render::{
    model_bounds, output, shade, trace_frame, Camera, Frame, Shading, Targets, DEFAULT_FOV,
};
use svocast::store::{file, Loader};
use svocast::traverse::Algo;
use svocast::voxelize::{Method, Options};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args_os().skip(1).map(PathBuf::from);
    let mesh = match args.next() {
        Some(path) => Mesh::load(&path)?,
        None => Mesh::bundled(),
    };
    let png = args.next().unwrap_or_else(|| std::env::temp_dir().join("render_mesh.png"));

    // Voxelize a spatial chunk at a time into the file (thesis 3.1.2, 5.1).
    let svo = std::env::temp_dir().join(format!("render_mesh-{}.svo", std::process::id()));
    let opts = Options { levels: 8, method: Method::Conservative, progress: None };
    let built = svocast::bake::voxelize_to_file(&mesh, &opts, &svo, file::DEFAULT_PAGE_SIZE)?;

    // Load every subspace through the page table (thesis 3.2) and trace one
    // frame from the default view (`svocast render`'s: the whole model, centred,
    // up +Y, 40° field of view) with the fastest traversal.
    let loader = Loader::open_full(&svo)?;
    std::fs::remove_file(&svo)?;
    let snapshot = loader.snapshot();
    let camera = Camera::fit(&model_bounds(&*snapshot), glam::Vec3::Y, DEFAULT_FOV, 640, 480);
    let mut frame = Frame::default();
    trace_frame(Algo::fastest(), &*snapshot, &camera, loader.levels(), Targets::default(), &mut frame);

    // The deferred pass: colour each pixel from its node's storage data.
    let mut pixels = Vec::new();
    shade(&*snapshot, &camera, &frame, &Shading::default(), &mut pixels);
    output::write_png(&png, camera.width, camera.height, &pixels)?;
    println!(
        "{} nodes, {} of {} pixels hit -> {}",
        built.node_count(),
        frame.hit_pixels(),
        pixels.len(),
        png.display()
    );
    Ok(())
}
