//! `svocast view`: the interactive viewer over an .svo, a mesh or the bundled model.

use super::args::{
    algo_parser, check_input, leaf_parser, parse_count, parse_levels, parse_lod, parse_megabytes,
    parse_seconds, parse_side, parse_threads, CameraArgs,
};
use super::{is_svo, load_coarse, load_input, mesh_settings, stop_depth, threads, MethodArg, INPUT};
use anyhow::{bail, Context, Result};
use std::path::PathBuf;
use std::sync::Arc;
use std::time::Duration;
use svocast::render::Camera;
use svocast::scene::effects::Lighting;
use svocast::scene::Scene;
use svocast::store::{Loader, Streamer};
use svocast::traverse::{Algo, Leaf};
use svocast::viewer::{self, Loaded, Options, Streamed, ViewerError};

#[derive(clap::Args, Debug)]
pub(crate) struct ViewArgs {
    /// An .svo file or a mesh (.obj, .ply, .ply.gz; voxelized in memory).
    /// Without it, the bundled Stanford bunny.
    input: Option<PathBuf>,
    #[arg(long, value_name = "PIXELS", default_value_t = 1024, value_parser = parse_side, allow_negative_numbers = true)]
    width: u32,
    #[arg(long, value_name = "PIXELS", default_value_t = 768, value_parser = parse_side, allow_negative_numbers = true)]
    height: u32,
    /// Where the view starts, as `svocast render` takes it.
    #[command(flatten)]
    camera: CameraArgs,
    /// A scene file (TOML, as `render --scene` takes it): model, camera,
    /// window size, lights with shadows, ambient occlusion; keys I and O
    /// toggle shadows and AO. Flags given on the command line override it.
    #[arg(long, value_name = "FILE.toml")]
    scene: Option<PathBuf>,
    /// Octree depth when INPUT is a mesh, 1 to 21 [default: 9].
    #[arg(long, value_name = "N", value_parser = parse_levels, allow_negative_numbers = true)]
    levels: Option<u32>,
    /// Voxelization method when INPUT is a mesh [default: conservative].
    #[arg(long, value_enum)]
    method: Option<MethodArg>,
    /// Start at this stop depth with automatic level of detail off.
    #[arg(long, value_name = "D", value_parser = parse_count, allow_negative_numbers = true)]
    stop_depth: Option<u32>,
    /// The automatic level of detail's factor on a pixel's footprint: a ray
    /// stops at the first node no larger than FACTOR × its pixel where it
    /// enters it, as `render --lod` [default: 1; key L toggles it].
    #[arg(long, value_name = "FACTOR", value_parser = parse_lod, allow_negative_numbers = true)]
    lod: Option<f32>,
    /// Traversal algorithm to start with [default: packet-fast; T cycles].
    #[arg(long, value_parser = algo_parser())]
    algo: Option<Algo>,
    /// What a ray hits in a leaf [default: cube].
    #[arg(long, value_parser = leaf_parser())]
    leaf: Option<Leaf>,
    /// Worker threads; 0 is one per core.
    #[arg(long, value_name = "N", default_value_t = 0, value_parser = parse_threads, allow_negative_numbers = true)]
    threads: usize,
    /// Run the commands in FILE (frames N, key NAME, hold NAME[+NAME] N,
    /// screenshot PATH, camera EYE TARGET, quit), then exit.
    #[arg(long, value_name = "FILE", long_help = script_help())]
    script: Option<PathBuf>,
    /// Cap on resident node data in MB when streaming an .svo [default: room for the whole file].
    #[arg(long, value_name = "MB", value_parser = parse_megabytes, allow_negative_numbers = true)]
    memory_budget: Option<f64>,
    /// Log every frame to FILE as CSV, a row as each frame ends: when it began,
    /// its time and each phase's (input, snapshot, trace, shade, lod, handoff,
    /// present, pace, script, in milliseconds), stop depth, algorithm, view,
    /// the page store's resident bytes, budget and pending loads, and the
    /// process's RSS (Linux).
    #[arg(long, value_name = "FILE.csv")]
    frame_log: Option<PathBuf>,
    /// Move as if each frame took SECONDS (reproducible scripted fly-throughs).
    #[arg(long, hide = true, value_parser = parse_seconds, allow_negative_numbers = true)]
    fixed_step: Option<f32>,
    /// Make every frame take at least MS milliseconds: a frame-rate cap, for
    /// steady measurements (and tests of key taps shorter than a frame).
    #[arg(long, value_name = "MS")]
    min_frame_ms: Option<u64>,
}

/// `--script`'s long help: the commands and every key name.
fn script_help() -> String {
    format!(
        "Run the commands in FILE, one a line, then exit:\n  \
         frames N           render N frames\n  \
         key NAME           press and release a key\n  \
         hold NAME N        hold a key down for N frames; NAME+NAME holds several\n  \
         screenshot PATH    save the frame on screen (.png, .jpg or .jpeg)\n  \
         camera EYE TARGET  jump to EYE looking at TARGET, each X,Y,Z as --eye takes it\n                     \
         (no spaces); the up vector and field of view stay\n  \
         quit               exit 0\n\
         # starts a comment. Key names, in any case: {}.",
        viewer::script::key_names_help()
    )
}

/// Fills the flags not given on the command line from the scene.
fn apply_scene(a: &mut ViewArgs, s: &Scene, given: &[String]) {
    let flags = super::SceneFlags {
        input: &mut a.input,
        levels: &mut a.levels,
        method: &mut a.method,
        stop_depth: &mut a.stop_depth,
        lod: &mut a.lod,
        algo: &mut a.algo,
        leaf: &mut a.leaf,
        width: &mut a.width,
        height: &mut a.height,
        camera: &mut a.camera,
    };
    super::apply_scene(s, given, flags);
}

pub(crate) fn run(mut a: ViewArgs, given: &[String]) -> Result<()> {
    let scene = a.scene.as_deref().map(Scene::load).transpose()?;
    if let Some(s) = &scene {
        apply_scene(&mut a, s, given);
    }
    let lighting = scene.as_ref().map(|s| {
        let mut l = Lighting::of(s);
        if a.algo.is_none() {
            l.ao_algo = Some(super::render::AO_ALGO);
        }
        l
    });
    let background = scene.as_ref().and_then(|s| s.background);
    if let Some(p) = &a.input {
        check_input(p, INPUT)?;
    }
    a.camera.check()?;
    let (levels, method) = mesh_settings(a.input.as_ref(), a.levels, a.method)?;
    let svo = a.input.as_ref().filter(|p| is_svo(p));
    if a.memory_budget.is_some() && svo.is_none() {
        bail!("--memory-budget applies to an .svo input, which streams (voxelize the mesh first)");
    }
    // Fail on a bad script or a missing display before spending time loading.
    let script = a.script.as_deref().map(viewer::script::load).transpose()?;
    viewer::check_display().map_err(with_hint)?;
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads(a.threads))
        .build_global()
        .context("starting worker threads")?;
    let opts = |name: String, camera: Camera, levels: u32| Options {
        width: a.width,
        height: a.height,
        stop_depth: a.stop_depth.map(|d| {
            if d == 0 {
                eprintln!("warning: --stop-depth 0 is the root cube alone; the viewer starts at depth 1");
            }
            stop_depth(Some(d), levels, &name)
        }),
        name,
        camera: Some(camera),
        algo: a.algo,
        leaf: a.leaf.unwrap_or_default(),
        lod: a.lod.unwrap_or(1.0),
        script,
        frame_log: a.frame_log.clone(),
        fixed_step: a.fixed_step,
        min_frame: a.min_frame_ms.map(Duration::from_millis),
        lighting: lighting.clone(),
        background,
    };
    // An .svo streams through the page store; a mesh is voxelized in memory.
    if let Some(p) = svo {
        let mut store = Loader::open(p, a.memory_budget.map(|mb| (mb * 1e6) as u64))?;
        load_coarse(&mut store, &a.camera);
        let camera = a.camera.camera(&*store.snapshot(), a.width, a.height)?;
        let levels = store.levels();
        let opts = opts(p.display().to_string(), camera, levels);
        return viewer::run(&Streamed(Streamer::start(store)), opts).map_err(with_hint);
    }
    let (tree, name) = load_input(a.input.as_ref(), levels, method, false)?;
    let camera = a.camera.camera(&tree, a.width, a.height)?;
    let levels = tree.levels;
    viewer::run(&Loaded(Arc::new(tree)), opts(name, camera, levels)).map_err(with_hint)
}

/// Window errors point to the way to render without one.
fn with_hint(e: ViewerError) -> anyhow::Error {
    match e {
        ViewerError::NoDisplay(why) => anyhow::anyhow!(
            "`svocast view` opens a window, but {why}; to render to a PNG without a display use `svocast render`"
        ),
        e @ ViewerError::Window { .. } => {
            anyhow::anyhow!("{}; to render without a window use `svocast render`", svocast::util::error_chain(&e))
        }
        e => e.into(),
    }
}
