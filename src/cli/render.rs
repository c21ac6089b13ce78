//! `svocast render`: trace frames, shade, write the PNG and the raw targets.

use super::args::{
    algo_parser, check_input, check_output_not_input, leaf_parser, parse_count, parse_levels, parse_lod,
    parse_megabytes, parse_positive, parse_seconds, parse_side, parse_threads, parse_vec3, show,
    warm_up_seconds, CameraArgs,
};
use super::{is_svo, load_input, mesh_settings, stop_depth, thread_pool, MethodArg, INPUT};
use anyhow::{bail, Result};
use clap::ValueEnum;
use glam::Vec3;
use std::path::PathBuf;
use std::time::Instant;
use svocast::accuracy::Reference;
use svocast::octree::{NodeStore, Octree};
use svocast::render::{
    output, shade, time_frames, trace_frame, warm_up, Frame, ImageFormat, Shading, Targets, View,
};
use svocast::scene::compare::{compare_light, LightComparison};
use svocast::scene::effects::{
    shade_scene, trace_scene, EffectBuffers, FrameSpec, Lighting, Pass, SceneView,
};
use svocast::scene::{Light, Scene};
use svocast::store::Loader;
use svocast::traverse::{Algo, DepthCount, Leaf};
use svocast::util::{plural, stats};

#[derive(Clone, Copy, Debug, ValueEnum, PartialEq, Eq)]
pub(crate) enum ViewArg {
    /// The node colours, lit by a light at the eye.
    Shaded,
    /// The node normals as colours (x, y, z as red, green, blue).
    Normals,
    /// Distance from the eye, white (near) to black, stretched over the nearest
    /// part of the model: from the nearest hit to a tenth of the way to the
    /// farthest, black beyond, so the detail close to the eye shows (thesis
    /// figure 5.6).
    DepthNear,
    /// Distance from the eye, white to black over the whole model, nearest hit
    /// to farthest (thesis figure 5.7).
    DepthFar,
    /// Each node's index as a colour of its own: which node each pixel hit.
    Index,
    /// Node visits per pixel as a heat map: where traversal works hardest.
    Cost,
    /// With --scene: the first light's visibility, white where it reaches
    /// the surface, black where it is shadowed, dark grey where the surface
    /// faces away from it.
    Light,
    /// With --scene: the ambient-occlusion term, white (open) to black.
    Ao,
}

impl From<ViewArg> for View {
    fn from(v: ViewArg) -> View {
        match v {
            ViewArg::Shaded => View::Shaded,
            ViewArg::Normals => View::Normals,
            ViewArg::DepthNear => View::DepthNear,
            ViewArg::DepthFar => View::DepthFar,
            ViewArg::Index => View::NodeIndex,
            ViewArg::Cost => View::Cost,
            // Refused without a scene (check), which renders them itself.
            ViewArg::Light | ViewArg::Ao => View::Shaded,
        }
    }
}

impl ViewArg {
    /// What a scene's picture shows for this view.
    fn scene_view(self) -> SceneView {
        match self {
            ViewArg::Light => SceneView::Light,
            ViewArg::Ao => SceneView::Ao,
            v => SceneView::Render(v.into()),
        }
    }
}

#[derive(clap::Args, Debug)]
pub(crate) struct RenderArgs {
    /// An .svo file or a mesh (.obj, .ply, .ply.gz; voxelized in memory).
    /// Without it, the scene's model or the bundled Stanford bunny.
    pub(crate) input: Option<PathBuf>,
    /// A scene file (TOML): the model, camera, picture size, lights with
    /// hard shadows, ambient occlusion (see the README). Flags given on the
    /// command line override it.
    #[arg(long, value_name = "FILE.toml", conflicts_with = "stream")]
    pub(crate) scene: Option<PathBuf>,
    /// With --scene: cast the first light's shadows on this mesh too (exact
    /// ray/triangle reference) and report the share of lit pixels that
    /// disagree with the octree's.
    #[arg(long, value_name = "MESH", requires = "scene")]
    pub(crate) compare_mesh: Option<PathBuf>,
    /// Output picture, PNG or JPEG as the extension says (.png, .jpg, .jpeg;
    /// written to a temporary name, then renamed).
    #[arg(short, long, default_value = "render.png")]
    pub(crate) output: PathBuf,
    #[arg(long, value_name = "PIXELS", default_value_t = 1024, value_parser = parse_side, allow_negative_numbers = true)]
    pub(crate) width: u32,
    #[arg(long, value_name = "PIXELS", default_value_t = 768, value_parser = parse_side, allow_negative_numbers = true)]
    pub(crate) height: u32,
    #[command(flatten)]
    pub(crate) camera: CameraArgs,
    /// Depth at which rays stop, 0 (the root cube) to the leaves [default: the leaves].
    #[arg(long, value_name = "D", value_parser = parse_count, allow_negative_numbers = true)]
    pub(crate) stop_depth: Option<u32>,
    /// Level of detail per pixel: a ray stops at the first node no larger
    /// than FACTOR × its pixel's footprint where it enters the node (a ray
    /// cone, as ESVO does), hit as a cube unless it is a leaf; FACTOR above 1
    /// is coarser, below 1 finer [default FACTOR: 1]. --stop-depth still
    /// applies (whichever comes first); shadow and AO rays keep the stop depth.
    #[arg(long, value_name = "FACTOR", num_args = 0..=1, default_missing_value = "1", value_parser = parse_lod, allow_negative_numbers = true)]
    pub(crate) lod: Option<f32>,
    /// Traversal algorithm [default: packet-fast].
    #[arg(long, value_parser = algo_parser())]
    pub(crate) algo: Option<Algo>,
    /// What a ray hits in a leaf; --depth-out is the distance to that hit [default: cube].
    #[arg(long, value_parser = leaf_parser())]
    pub(crate) leaf: Option<Leaf>,
    /// Worker threads; 0 is one per core.
    #[arg(long, value_name = "N", default_value_t = 0, value_parser = parse_threads, allow_negative_numbers = true)]
    pub(crate) threads: usize,
    /// Render this many frames and report timings.
    #[arg(long, value_name = "N", default_value_t = 1, value_parser = parse_positive, allow_negative_numbers = true)]
    pub(crate) frames: usize,
    /// Before timing, trace untimed frames for this long, so the timed ones are
    /// steady-state [default: 0.5 when --frames is above 1, else 0].
    #[arg(long, value_name = "SECONDS", value_parser = parse_seconds, allow_negative_numbers = true)]
    pub(crate) warmup: Option<f32>,
    /// Octree depth when INPUT is a mesh, 1 to 21 [default: 9].
    #[arg(long, value_name = "N", value_parser = parse_levels, allow_negative_numbers = true)]
    pub(crate) levels: Option<u32>,
    /// Voxelization method when INPUT is a mesh [default: conservative].
    #[arg(long, value_enum)]
    pub(crate) method: Option<MethodArg>,
    /// What the picture shows.
    #[arg(long, value_enum, default_value_t = ViewArg::Shaded)]
    pub(crate) view: ViewArg,
    /// Write the depth target as a PFM (distance to the node entry; +inf = miss).
    #[arg(long, value_name = "FILE.pfm")]
    pub(crate) depth_out: Option<PathBuf>,
    /// Write the node-index target as raw little-endian u32 (0xFFFFFFFF = miss).
    #[arg(long, value_name = "FILE")]
    pub(crate) index_out: Option<PathBuf>,
    /// Print one JSON object as the last line of stdout.
    #[arg(long)]
    pub(crate) json: bool,
    /// Trace primary rays without the beam pass (its start distances): the
    /// same picture, for comparing speed.
    #[arg(long)]
    pub(crate) no_beam: bool,
    /// Count node visits (slower): adds lane occupancy, regroup splits per
    /// packet and node visits per ray to the report and the JSON.
    #[arg(long, conflicts_with = "stream")]
    pub(crate) stats: bool,
    /// How an .svo input is held when loaded whole: through the page store
    /// (paged, the default) or in flat arrays (flat, for measuring the page
    /// table's cost).
    #[arg(long, value_enum, conflicts_with = "stream")]
    pub(crate) store: Option<StoreArg>,
    /// Stream the .svo instead of loading it whole: a loader thread pages
    /// subspaces in (and out) while frames render.
    #[arg(long)]
    pub(crate) stream: bool,
    /// With --stream: cap on resident node data (descriptors and attributes), in MB
    /// [default: room for the whole file].
    #[arg(long, value_name = "MB", requires = "stream", value_parser = parse_megabytes, allow_negative_numbers = true)]
    pub(crate) memory_budget: Option<f64>,
    /// With --stream: keep rendering after --frames until loading has finished.
    #[arg(long, requires = "stream")]
    pub(crate) until_loaded: bool,
    /// With --stream --until-loaded: fail (exit 1, no picture written) if loading
    /// has not finished after this many seconds [default: 60].
    #[arg(long, value_name = "SECS", value_parser = parse_seconds, allow_negative_numbers = true, requires = "until_loaded")]
    pub(crate) until_loaded_timeout: Option<f32>,
    /// With --stream --until-loaded: once loaded, jump the eye here (same target)
    /// and render until loaded again, timing the jump.
    #[arg(long, value_name = "X,Y,Z", value_parser = parse_vec3, allow_hyphen_values = true, requires = "until_loaded")]
    pub(crate) jump: Option<Vec3>,
}

#[derive(Clone, Copy, Debug, ValueEnum, PartialEq, Eq)]
pub(crate) enum StoreArg {
    Paged,
    Flat,
}

/// Where a render reads nodes from.
enum Source {
    /// A mesh voxelized in memory: flat arrays.
    Flat(Octree),
    /// An .svo file loaded whole through the page store.
    Paged(Box<Loader>),
}

/// The checks every render makes before loading anything (each flag's own
/// value is judged as it is parsed).
pub(crate) fn check(a: &RenderArgs) -> Result<()> {
    if let Some(p) = &a.input {
        check_input(p, INPUT)?;
        check_output_not_input(p, &a.output, "-o")?;
        for (flag, out) in [("--depth-out", &a.depth_out), ("--index-out", &a.index_out)] {
            if let Some(out) = out {
                check_output_not_input(p, out, flag)?;
            }
        }
    }
    ImageFormat::from_path(&a.output)?;
    if a.scene.is_none() && matches!(a.view, ViewArg::Light | ViewArg::Ao) {
        bail!(
            "--view {} shows a scene's effect; give --scene FILE.toml",
            if a.view == ViewArg::Light { "light" } else { "ao" }
        );
    }
    a.camera.check()
}

/// Fills the flags not given on the command line from the scene.
fn apply_scene(a: &mut RenderArgs, s: &Scene, given: &[String]) {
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

/// `svocast render` without `--stream`: the whole octree in memory.
pub(crate) fn run(mut a: RenderArgs, given: &[String]) -> Result<()> {
    let scene = a.scene.as_deref().map(Scene::load).transpose()?;
    if let Some(s) = &scene {
        apply_scene(&mut a, s, given);
        if matches!(a.view, ViewArg::Light) && s.lights.is_empty() {
            bail!(
                "--view light shows the first light's visibility, but {} has no [[light]]",
                s.path.display()
            );
        }
        if matches!(a.view, ViewArg::Ao) && s.ambient_occlusion.is_none() {
            bail!("--view ao shows ambient occlusion, but {} has no [ambient_occlusion]", s.path.display());
        }
        if a.compare_mesh.is_some() && s.lights.is_empty() {
            bail!(
                "--compare-mesh compares the first light's shadows, but {} has no [[light]]",
                s.path.display()
            );
        }
    }
    check(&a)?;
    let (levels, method) = mesh_settings(a.input.as_ref(), a.levels, a.method)?;
    let (threads, pool) = thread_pool(a.threads)?;
    let svo = a.input.as_ref().filter(|p| is_svo(p));
    let t_load = Instant::now();
    if a.store.is_some() && svo.is_none() {
        bail!("--store applies to an .svo input; a mesh is voxelized into flat arrays");
    }
    let (source, name) = match svo {
        Some(p) if a.store != Some(StoreArg::Flat) => {
            (Source::Paged(Box::new(Loader::open_full(p)?)), p.display().to_string())
        }
        _ => {
            let (tree, name) = load_input(a.input.as_ref(), levels, method, a.json)?;
            (Source::Flat(tree), name)
        }
    };
    let load_s = t_load.elapsed().as_secs_f64();
    let scene = scene.as_ref();
    match &source {
        Source::Flat(t) => render(&a, t, &name, threads, &pool, "flat", load_s, scene),
        Source::Paged(s) => render(&a, &*s.snapshot(), &name, threads, &pool, "paged", load_s, scene),
    }
}

/// The traversal of ambient-occlusion rays when no `--algo` (or scene
/// `algo`) names one: `esvo` led the AO pass on the dragon at both 4 and 16
/// samples per pixel (README, "Scenes").
pub(crate) const AO_ALGO: Algo = Algo::Esvo;

#[allow(clippy::too_many_arguments)]
fn render<S: NodeStore>(
    a: &RenderArgs,
    store: &S,
    name: &str,
    threads: usize,
    pool: &rayon::ThreadPool,
    store_kind: &str,
    load_s: f64,
    scene: Option<&Scene>,
) -> Result<()> {
    let camera = a.camera.camera(store, a.width, a.height)?;
    let levels = store.levels();
    let stop = stop_depth(a.stop_depth, levels, name);
    let algo = a.algo.unwrap_or_else(Algo::fastest);
    let view: View = a.view.into();
    // Only the targets something reads are filled.
    let leaf = a.leaf.unwrap_or_default();
    let targets = Targets {
        depth: a.depth_out.is_some() || view.needs_depth(),
        cost: a.stats || view.needs_cost(),
        leaf,
        lod: a.lod.unwrap_or(0.0),
        beam: !a.no_beam,
    };

    let mut frame = Frame::default();
    let mut pixels = Vec::new();
    let mut shading = Shading { view, ..Shading::default() };
    // A view of one effect runs that effect's pass alone.
    let lighting = scene.map(Lighting::of).map(|mut l| {
        match a.view {
            ViewArg::Light => {
                l.lights.truncate(1);
                l.ambient_occlusion = None;
            }
            ViewArg::Ao => l.lights.clear(),
            _ => {}
        }
        // Unless a traversal was named, ambient occlusion's incoherent rays
        // take the one measured fastest for them (README, "Scenes").
        if a.algo.is_none() {
            l.ao_algo = Some(AO_ALGO);
        }
        l
    });
    let mut buffers = EffectBuffers::default();
    let warm_s = warm_up_seconds(a.warmup, a.frames);
    let warm_frames: usize;
    let (ms, mut passes, shade_ms) = match &lighting {
        None => {
            warm_frames = pool
                .install(|| warm_up(warm_s, || trace_frame(algo, store, &camera, stop, targets, &mut frame)));
            let ms = pool.install(|| time_frames(algo, store, &camera, stop, targets, &mut frame, a.frames));
            let t_shade = Instant::now();
            pool.install(|| shade(store, &camera, &frame, &shading, &mut pixels));
            let shade_ms = t_shade.elapsed().as_secs_f64() * 1e3;
            let rays = a.width as u64 * a.height as u64;
            let primary = Pass { name: "primary".into(), ms: stats::median(&ms), rays };
            (ms, vec![primary], shade_ms)
        }
        Some(lighting) => {
            if let Some(bg) = scene.and_then(|s| s.background) {
                shading.background = bg;
            }
            let spec = FrameSpec { algo, camera: &camera, stop_depth: stop, lighting, targets };
            // Each frame runs every pass; a pass's figure is its median.
            let mut runs: Vec<Vec<Pass>> = Vec::new();
            let mut ms = Vec::new();
            warm_frames = pool.install(|| {
                warm_up(warm_s, || {
                    trace_scene(store, &spec, &mut frame, &mut buffers);
                })
            });
            for _ in 0..a.frames {
                let t = Instant::now();
                runs.push(pool.install(|| trace_scene(store, &spec, &mut frame, &mut buffers)));
                ms.push(t.elapsed().as_secs_f64() * 1e3);
            }
            let passes: Vec<Pass> = (0..runs[0].len())
                .map(|i| {
                    let times: Vec<f64> = runs.iter().map(|r| r[i].ms).collect();
                    Pass { ms: stats::median(&times), ..runs[0][i].clone() }
                })
                .collect();
            let sv = a.view.scene_view();
            let shade_pass =
                pool.install(|| shade_scene(store, &spec, &frame, &buffers, sv, &shading, &mut pixels));
            (ms, passes, shade_pass.ms)
        }
    };
    passes.push(Pass { name: "shade".into(), ms: shade_ms, rays: 0 });

    write_outputs(a, &frame, &pixels)?;
    let (best, median) = (stats::best(&ms), stats::median(&ms));
    let rays = (a.width * a.height) as f64;
    let hits = frame.hit_pixels();
    eprintln!(
        "{name}: {}x{} {} rays, {} ({} leaves{}) at stop depth {stop}/{levels}{}, {}, {}: best {best:.2} ms, median {median:.2} ms, {:.2} Mrays/s; shading {shade_ms:.2} ms; {hits} hit pixels -> {}",
        a.width,
        a.height,
        rays,
        algo.name(),
        leaf.name(),
        match algo.packet_rays() {
            1 => String::new(),
            n => format!(", {n}-ray packets"),
        },
        a.lod.map(|f| format!(" with level of detail x{f}")).unwrap_or_default(),
        plural(threads, "thread"),
        if warm_frames > 0 {
            format!("{} after {} ({warm_s} s)", plural(a.frames, "frame"), plural(warm_frames, "warm-up frame"))
        } else {
            plural(a.frames, "frame")
        },
        rays / median / 1e3,
        a.output.display()
    );
    // The camera as flags, so that `view`, a later `render` or the Embree
    // harness can be given the same view.
    eprintln!(
        "camera: --eye {} --target {} --up {} --fov {}",
        show(camera.eye),
        show(camera.target),
        show(camera.up),
        camera.fov_deg
    );
    if a.stats {
        let line: Vec<String> =
            traversal_stats(&frame, a.width, a.height).iter().map(|(k, v)| format!("{k} {v:.3}")).collect();
        eprintln!("traversal stats: {}", line.join(", "));
        let rows: Vec<String> = depth_rows(&frame)
            .iter()
            .map(|(d, c)| {
                let share = 100.0 * c.visits as f64 / frame.lanes.visits.max(1) as f64;
                let lanes = c.active_lanes as f64 / c.visits as f64;
                let d = d.map_or("stand-in".to_string(), |d| d.to_string());
                let place = match c.in_place {
                    0 => String::new(),
                    n => format!(", {n} in place"),
                };
                format!("{d} {} ({share:.1} %, {lanes:.2} lanes{place})", c.visits)
            })
            .collect();
        eprintln!("visits by depth: {}", rows.join(", "));
    }
    if passes.len() > 2 {
        let line: Vec<String> = passes
            .iter()
            .map(|p| {
                if p.rays > 0 {
                    format!(
                        "{} {:.2} ms ({} rays, {:.2} Mrays/s)",
                        p.name,
                        p.ms,
                        p.rays,
                        p.rays as f64 / p.ms / 1e3
                    )
                } else {
                    format!("{} {:.2} ms", p.name, p.ms)
                }
            })
            .collect();
        eprintln!("passes: {}", line.join(", "));
    }
    let comparison = match (&a.compare_mesh, scene) {
        (Some(mesh), Some(s)) => {
            Some(compare(mesh, s, store, &camera, stop, algo, targets, &frame, &buffers, pool)?)
        }
        _ => None,
    };
    if a.json {
        let mut j = serde_json::json!({
            "input": name, "algo": algo.name(), "leaf": leaf.name(), "width": a.width, "height": a.height,
            "threads": threads, "frames": a.frames, "levels": levels, "stop_depth": stop, "lod": a.lod,
            "best_ms": best, "median_ms": median, "frame_ms": ms,
            "mrays_per_s": rays / median / 1e3, "hit_pixels": hits, "shade_ms": shade_ms,
            "eye": camera.eye.to_array(), "target": camera.target.to_array(),
            "store": store_kind, "depth_target": !frame.depth.is_empty(), "load_s": load_s,
            "beam": targets.beam, "warmup_s": warm_s, "warmup_frames": warm_frames,
            "packet_rays": algo.packet_rays(),
        });
        if a.stats {
            for (k, v) in traversal_stats(&frame, a.width, a.height) {
                j[k] = serde_json::json!(v);
            }
            j["visits_by_depth"] = depth_rows(&frame)
                .iter()
                .map(|(d, c)| {
                    let depth = d.map_or(serde_json::json!("stand-in"), |d| serde_json::json!(d));
                    serde_json::json!({"depth": depth, "visits": c.visits, "active_lanes": c.active_lanes, "in_place": c.in_place})
                })
                .collect();
        }
        j["passes"] =
            passes.iter().map(|p| serde_json::json!({"name": p.name, "ms": p.ms, "rays": p.rays})).collect();
        if let Some(s) = scene {
            j["scene"] = serde_json::json!(s.path);
        }
        if let Some(ao) = lighting.as_ref().filter(|l| l.ambient_occlusion.is_some()) {
            j["ao_algo"] = serde_json::json!(ao.ao_algo.unwrap_or(algo).name());
        }
        if let Some(c) = comparison {
            j["shadow_comparison"] = serde_json::json!({
                "both_hit": c.both_hit, "lit_mesh": c.lit_mesh, "lit_octree": c.lit_octree,
                "disagree": c.disagree, "disagree_share": c.disagree_share(),
            });
        }
        println!("{j}");
    }
    Ok(())
}

/// The first light's shadows against the mesh's (`--compare-mesh`): the
/// octree's light states (from its shadow pass, cast now if the light does
/// not cast shadows in the picture) and the exact reference's.
#[allow(clippy::too_many_arguments)]
fn compare<S: NodeStore>(
    mesh_path: &std::path::Path,
    s: &Scene,
    store: &S,
    camera: &svocast::render::Camera,
    stop: u32,
    algo: Algo,
    targets: Targets,
    frame: &Frame,
    buffers: &EffectBuffers,
    pool: &rayon::ThreadPool,
) -> Result<LightComparison> {
    check_input(mesh_path, "a mesh (.obj, .ply, .ply.gz)")?;
    let mesh = svocast::mesh::Mesh::load(mesh_path)?;
    let light = s.lights[0];
    let t = Instant::now();
    let (c, _) = pool.install(|| -> Result<_> {
        let reference = Reference::new(&mesh);
        // The octree's states need the hit positions the depth target holds.
        let lighting = Lighting { lights: vec![Light { shadows: true, ..light }], ..Lighting::default() };
        let owned;
        let (frame, states) = match buffers.shadow_of(0) {
            Some(b) if !frame.depth.is_empty() => (frame, b.to_vec()),
            _ => {
                let mut f = Frame::default();
                let mut b = EffectBuffers::default();
                let targets = Targets { depth: true, cost: false, ..targets };
                let spec = FrameSpec { algo, camera, stop_depth: stop, lighting: &lighting, targets };
                trace_scene(store, &spec, &mut f, &mut b);
                owned = f;
                (&owned, b.shadow_of(0).map(<[u8]>::to_vec).unwrap_or_default())
            }
        };
        // The mesh's shadow rays leave its exact surface: a millionth of the
        // root cube clears f32 rounding of the hit point.
        let eps = store.root_cube().size * 1e-6;
        Ok(compare_light(&reference, camera, frame, &states, &light, eps))
    })?;
    eprintln!(
        "shadows against {} (exact mesh reference, {:.1} s): {} pixels hit in both, lit {} (mesh) and {} (octree), {} disagree: {:.2} % of lit pixels",
        mesh_path.display(),
        t.elapsed().as_secs_f64(),
        c.both_hit,
        c.lit_mesh,
        c.lit_octree,
        c.disagree,
        100.0 * c.disagree_share()
    );
    Ok(c)
}

/// Lane and cost figures of a frame traced with the cost target.
fn traversal_stats(frame: &Frame, width: u32, height: u32) -> [(&'static str, f64); 3] {
    let l = &frame.lanes;
    let packets = (width.div_ceil(4) * height.div_ceil(2)) as f64;
    [
        ("lane_occupancy", l.active_lanes as f64 / l.visits.max(1) as f64),
        ("splits_per_packet", l.splits as f64 / packets),
        ("node_visits_per_ray", l.active_lanes as f64 / (width as f64 * height as f64)),
    ]
}

/// The depths a frame's traversal visited, with their counts (`None` for
/// stand-ins of non-resident children).
fn depth_rows(frame: &Frame) -> Vec<(Option<usize>, DepthCount)> {
    let rows = &frame.lanes.per_depth;
    rows.iter()
        .enumerate()
        .filter(|(_, c)| c.visits > 0)
        .map(|(d, c)| ((d + 1 < rows.len()).then_some(d), *c))
        .collect()
}

/// Writes the PNG and whichever render targets were asked for.
pub(crate) fn write_outputs(a: &RenderArgs, frame: &Frame, pixels: &[u32]) -> Result<()> {
    output::write_image(&a.output, a.width, a.height, pixels)?;
    if let Some(p) = &a.depth_out {
        output::write_depth(p, frame)?;
    }
    if let Some(p) = &a.index_out {
        output::write_index(p, frame)?;
    }
    Ok(())
}
