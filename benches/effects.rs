//! What an effect nobody asks for costs: a scene with no light and no ambient
//! occlusion against plain `render` with the same camera, frames interleaved
//! in one run (so both see the same machine), and the ratio of their median
//! frame times (trace and shade each).
//!
//! `cargo bench --bench effects -- [MODEL.svo] [--eye X,Y,Z --target X,Y,Z]
//! [--width W --height H] [--frames N] [--algo NAME]`; without a model, the
//! bundled bunny at 9 levels with the default view. With `AA=1` in the
//! environment the "scene" side runs plain `render`'s code too: the ratio
//! then is the run's noise floor.

use glam::Vec3;
use std::time::Instant;
use svocast::mesh::Mesh;
use svocast::octree::Octree;
use svocast::render::{model_bounds, shade, trace_frame, Camera, Frame, Shading, Targets, View};
use svocast::scene::effects::{shade_scene, trace_scene, EffectBuffers, FrameSpec, Lighting, SceneView};
use svocast::traverse::Algo;
use svocast::util::stats;
use svocast::voxelize::{Method, Options};

fn main() {
    let mut args = std::env::args().skip(1).filter(|a| a != "--bench");
    let (mut model, mut eye, mut target) = (None, None, None);
    let (mut width, mut height, mut frames, mut algo) = (1024u32, 768u32, 40usize, Algo::fastest());
    let vec3 = |s: String| svocast::geom::parse_vec3(&s).expect("X,Y,Z");
    while let Some(a) = args.next() {
        match a.as_str() {
            "--eye" => eye = args.next().map(vec3),
            "--target" => target = args.next().map(vec3),
            "--width" => width = args.next().and_then(|s| s.parse().ok()).expect("--width N"),
            "--height" => height = args.next().and_then(|s| s.parse().ok()).expect("--height N"),
            "--frames" => frames = args.next().and_then(|s| s.parse().ok()).expect("--frames N"),
            "--algo" => algo = args.next().and_then(|s| Algo::from_name(&s)).expect("--algo NAME"),
            _ => model = Some(a),
        }
    }
    let tree = match &model {
        Some(p) => svocast::store::file::read(std::path::Path::new(p)).expect("an .svo file"),
        None => Octree::from_mesh(
            &Mesh::bundled(),
            &Options { levels: 9, method: Method::Conservative, progress: None },
        )
        .expect("the bundled model voxelizes"),
    };
    let fit = Camera::fit(&model_bounds(&tree), Vec3::Y, 40.0, width, height);
    let target = target.unwrap_or(fit.target);
    let eye = eye.unwrap_or(target + (fit.eye - fit.target));
    let camera = Camera::new(eye, target, Vec3::Y, 40.0, width, height);
    let stop = tree.levels;
    // What plain `render` traces for the shaded view: no depth target.
    let targets = Targets { depth: false, cost: false, ..Targets::default() };
    let shading = Shading { view: View::Shaded, ..Shading::default() };
    let lighting = Lighting::default();
    let spec = FrameSpec { algo, camera: &camera, stop_depth: stop, lighting: &lighting, targets };
    let (mut plain_frame, mut scene_frame) = (Frame::default(), Frame::default());
    let (mut plain_px, mut scene_px) = (Vec::new(), Vec::new());
    let mut buffers = EffectBuffers::default();
    let mut plain = || {
        let t = Instant::now();
        trace_frame(algo, &tree, &camera, stop, targets, &mut plain_frame);
        shade(&tree, &camera, &plain_frame, &shading, &mut plain_px);
        t.elapsed().as_secs_f64() * 1e3
    };
    let aa = std::env::var_os("AA").is_some();
    let mut scene = || {
        let t = Instant::now();
        if aa {
            trace_frame(algo, &tree, &camera, stop, targets, &mut scene_frame);
            shade(&tree, &camera, &scene_frame, &shading, &mut scene_px);
            return t.elapsed().as_secs_f64() * 1e3;
        }
        let passes = trace_scene(&tree, &spec, &mut scene_frame, &mut buffers);
        shade_scene(
            &tree,
            &spec,
            &scene_frame,
            &buffers,
            SceneView::Render(View::Shaded),
            &shading,
            &mut scene_px,
        );
        assert_eq!(passes.len(), 1, "a scene without effects runs the primary pass alone");
        t.elapsed().as_secs_f64() * 1e3
    };
    for _ in 0..3 {
        plain();
        scene();
    }
    let (mut p, mut s) = (Vec::new(), Vec::new());
    // Alternating which goes first, so neither always runs on a warmer cache.
    for i in 0..frames {
        if i % 2 == 0 {
            p.push(plain());
            s.push(scene());
        } else {
            s.push(scene());
            p.push(plain());
        }
    }
    assert_eq!(plain_px, scene_px, "the same picture");
    assert!(buffers.shadow.capacity() == 0 && buffers.ao.capacity() == 0, "no buffer for an effect");
    let (mp, ms) = (stats::median(&p), stats::median(&s));
    println!(
        "{}: {width}x{height}, {}, {frames} frames each, interleaved: plain render median {mp:.2} ms, \
         no-effect scene median {ms:.2} ms, ratio {:.4}",
        model.as_deref().unwrap_or("bundled bunny, 9 levels"),
        algo.name(),
        ms / mp
    );
}
