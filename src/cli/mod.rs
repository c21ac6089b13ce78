//! The `svocast` command line: argument parsing and the subcommands, each a thin
//! layer over the library. Messages here may name flags; the library's do not.

mod accuracy;
mod args;
mod bench;
mod generate;
mod render;
mod stream;
#[cfg(feature = "viewer")]
mod view;

use anyhow::{bail, Result};
use args::{check_input, check_output_not_input, parse_levels, parse_page_size};
use clap::{CommandFactory, FromArgMatches, Parser, Subcommand, ValueEnum};
use glam::Vec3;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;
use svocast::mesh::Mesh;
use svocast::octree::{Octree, NODE_BYTES};
use svocast::render::framing::BOUNDS_DEPTH;
use svocast::store::{file, Loader, Request};
use svocast::traverse::leaf::{slab_of, SLAB_BYTES};
use svocast::util::files::human_bytes;
use svocast::util::plural;
use svocast::voxelize::{self, Method, Progress};

#[derive(Parser, Debug)]
#[command(name = "svocast", version, about = "Sparse voxel octree ray casting on the CPU")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Voxelize a triangle mesh (.obj, .ply, .ply.gz) into an .svo octree file.
    Voxelize(VoxelizeArgs),
    /// Describe an .svo file.
    Info(InfoArgs),
    /// Render an octree (or a mesh, voxelized in memory) to a PNG or JPEG picture.
    Render(render::RenderArgs),
    /// Open a window and fly around an octree (or a mesh, voxelized in memory).
    #[cfg(feature = "viewer")]
    #[command(after_help = svocast::viewer::help_text())]
    View(view::ViewArgs),
    /// Generate a procedural model (the benchmark's hairball) as an OBJ file.
    Generate(generate::GenerateArgs),
    /// Print the thesis's Table 5.1: memory and frame rates of every traversal on two models.
    Bench(bench::BenchArgs),
    /// Measure what accuracy costs: each setting's error against the mesh beside its time and memory.
    Accuracy(accuracy::AccuracyArgs),
}

#[derive(Clone, Copy, Debug, ValueEnum)]
pub(crate) enum MethodArg {
    /// The thesis's triangle subdivision (vertex sampling).
    Subdivide,
    /// Every voxel a triangle touches.
    Conservative,
}

impl MethodArg {
    /// The name `--method` takes.
    pub(crate) fn name(self) -> &'static str {
        match self {
            MethodArg::Subdivide => "subdivide",
            MethodArg::Conservative => "conservative",
        }
    }
}

impl From<MethodArg> for Method {
    fn from(m: MethodArg) -> Method {
        match m {
            MethodArg::Subdivide => Method::Subdivide,
            MethodArg::Conservative => Method::Conservative,
        }
    }
}

/// Octree depth of a mesh voxelized without `--levels`.
pub(crate) const DEFAULT_LEVELS: u32 = 9;

#[derive(clap::Args, Debug)]
struct VoxelizeArgs {
    /// Input mesh: .obj (with its .mtl and textures), .ply or .ply.gz.
    mesh: PathBuf,
    /// Output .svo file (written to a temporary name, then renamed).
    #[arg(short, long)]
    output: PathBuf,
    /// Octree depth, 1 to 21: the grid has 2^levels voxels on a side.
    #[arg(long, value_name = "N", default_value_t = DEFAULT_LEVELS, value_parser = parse_levels, allow_negative_numbers = true)]
    levels: u32,
    /// Which voxels a triangle fills.
    #[arg(long, value_enum, default_value_t = MethodArg::Conservative)]
    method: MethodArg,
    /// Nodes per page in the file (a power of two).
    #[arg(long, value_name = "N", default_value_t = file::DEFAULT_PAGE_SIZE, value_parser = parse_page_size, allow_negative_numbers = true)]
    page_size: u32,
    /// Store each page LZ4-compressed: a smaller file, pages decompressed as they load.
    #[arg(long)]
    lz4: bool,
    /// Print a JSON summary as the last line of stdout.
    #[arg(long)]
    json: bool,
}

#[derive(clap::Args, Debug)]
struct InfoArgs {
    /// The .svo file to describe (written by `svocast voxelize`).
    file: PathBuf,
    /// Print one JSON object instead of the text: version, levels, root_min,
    /// root_size, nodes, nodes_per_level, disk_bytes, runtime_bytes, page_size,
    /// pages, subspaces, codec, plane_leaves (leaves with a plane-leaf slab),
    /// leaf_shape_bytes (the descriptor bytes those slabs use) and
    /// leaf_shape_added_bytes (what they add to the nodes: 0) and parent_slabs
    /// (inner nodes whose leaves lie in one thin slab, in bytes they have free).
    #[arg(long)]
    json: bool,
}

/// Entry point of the binary: errors become one line on stderr and exit code 1.
pub fn main() -> ExitCode {
    // Like other Unix tools, end quietly when the reader of stdout goes away
    // (`svocast render --json | head`) instead of failing on every write.
    #[cfg(unix)]
    // SAFETY: restoring the default disposition of one signal at start-up.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    remove_temporaries_on_signals();
    let matches = Cli::command().get_matches();
    let cli = Cli::from_arg_matches(&matches).unwrap_or_else(|e| e.exit());
    let result = match cli.command {
        Command::Voxelize(a) => voxelize_cmd(a),
        Command::Info(a) => info_cmd(a),
        Command::Render(a) if a.stream => stream::run(a),
        Command::Render(a) => render::run(a, &given(&matches, "render")),
        #[cfg(feature = "viewer")]
        Command::View(a) => view::run(a, &given(&matches, "view")),
        Command::Generate(a) => generate::run(a),
        Command::Bench(a) => bench::run(a),
        Command::Accuracy(a) => accuracy::run(a),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}

/// The flags of subcommand `name` given on the command line (not defaults):
/// a scene file fills in the others.
fn given(matches: &clap::ArgMatches, name: &str) -> Vec<String> {
    let Some(m) = matches.subcommand_matches(name) else { return Vec::new() };
    m.ids()
        .filter(|id| m.value_source(id.as_str()) == Some(clap::parser::ValueSource::CommandLine))
        .map(|id| id.to_string())
        .collect()
}

/// On SIGINT, SIGTERM or SIGHUP (Ctrl-C, `kill`, a closed terminal) the
/// temporary files of the run (an `.svo` or PNG being written, the bake's
/// per-level spill files) are removed, then the process dies of the signal as
/// it would have without the handler, so that the shell sees exit 128 + signal
/// (130, 143, 129) and a loop around the command stops on Ctrl-C. The handler
/// is a thread fed by signal-hook's self-pipe, so the removal runs as ordinary
/// code, not in signal context.
fn remove_temporaries_on_signals() {
    use signal_hook::consts::{SIGHUP, SIGINT, SIGTERM};
    let Ok(mut signals) = signal_hook::iterator::Signals::new([SIGINT, SIGTERM, SIGHUP]) else {
        return;
    };
    std::thread::spawn(move || {
        if let Some(sig) = signals.forever().next() {
            svocast::util::temp::remove_all();
            let _ = signal_hook::low_level::emulate_default_handler(sig);
            std::process::exit(128 + sig);
        }
    });
}

/// The number of worker threads `--threads` asks for: 0 means one per core.
pub(crate) fn threads(threads: usize) -> usize {
    match threads {
        0 => std::thread::available_parallelism().map_or(1, |n| n.get()),
        n => n,
    }
}

/// The rayon pool `--threads` asks for, and its size.
pub(crate) fn thread_pool(n: usize) -> Result<(usize, rayon::ThreadPool)> {
    let n = threads(n);
    let pool = rayon::ThreadPoolBuilder::new().num_threads(n).build()?;
    Ok((n, pool))
}

/// The stop depth `--stop-depth` asks for, within the `levels` of the octree
/// `name`; a depth past the leaves is the leaves, and says so.
pub(crate) fn stop_depth(asked: Option<u32>, levels: u32, name: &str) -> u32 {
    match asked {
        Some(d) if d > levels => {
            eprintln!(
                "warning: --stop-depth {d} is below the leaves of {name}, which has {}; using {levels}",
                plural(levels as usize, "level")
            );
            levels
        }
        Some(d) => d,
        None => levels,
    }
}

/// Before any voxel is made, what the output will take on disk, from the
/// mesh's surface ([`voxelize::estimate_leaves`]; about 4/3 as many nodes as
/// leaves, of [`NODE_BYTES`] each before compression), against the room on the
/// output's disk: more than 8 times that room is refused (a leaf count read
/// off the surface is within a few per cent for the conservative method and
/// at most about 1.6 times too many for subdivision, so that is no file that
/// could fit, and the run would otherwise write for hours before the disk
/// filled), more than the room warned of.
fn check_room(mesh: &Mesh, levels: u32, output: &Path) -> Result<()> {
    // The output's temporary file is made beside it, so that is the disk.
    let dir = svocast::util::temp::dir_of(output);
    let Some(free) = svocast::util::files::free_bytes(dir) else {
        return Ok(());
    };
    let room = format!("{} has {} free", dir.display(), human_bytes(free));
    check_size(mesh, levels, "on disk", &room, free, 8.0, &output.display().to_string())
}

/// The same for an octree voxelized in memory (`render`, `view`, `bench` and
/// `accuracy` of a mesh), against the memory the system has available: an
/// estimate over twice that is refused (it would end in the out-of-memory
/// killer after minutes of work), over it warned of. Twice, not 8 times:
/// an estimate is at most about 1.6 times the tree, so that tree does not fit
/// either.
fn check_memory(mesh: &Mesh, levels: u32) -> Result<()> {
    let Some(avail) = svocast::util::mem::available_bytes() else {
        return Ok(());
    };
    let room = format!("the system has {} of memory available", human_bytes(avail));
    check_size(mesh, levels, "in memory", &room, avail, 2.0, &mesh.source)
}

/// Refuses an octree whose estimated size `place` is over `margin` times
/// `room_bytes`, naming `what` (the output, or the mesh), and warns of one
/// over `room_bytes`.
fn check_size(
    mesh: &Mesh,
    levels: u32,
    place: &str,
    room: &str,
    room_bytes: u64,
    margin: f64,
    what: &str,
) -> Result<()> {
    let leaves = voxelize::estimate_leaves(mesh, levels);
    let bytes = leaves * 4.0 / 3.0 * NODE_BYTES as f64;
    let why = format!(
        "at {} the octree would take about {} {place} (about {leaves:.2e} leaves, estimated from the mesh's surface), and {room}",
        plural(levels as usize, "level"),
        // `as` saturates: an estimate past u64 reads as the largest size.
        human_bytes(bytes as u64),
    );
    if bytes > margin * room_bytes as f64 {
        bail!("{what}: {why}; choose fewer --levels (each level takes about 4 times the one before)");
    }
    if bytes > room_bytes as f64 {
        eprintln!("warning: {what}: {why}");
    }
    Ok(())
}

/// Says so on stderr when f32 holds the mesh's vertices more coarsely than
/// the leaves at `levels` (see [`Mesh::precision_warning`]).
fn warn_precision(mesh: &Mesh, levels: u32) {
    if let Some(w) = mesh.precision_warning(levels) {
        eprintln!("warning: {w}");
    }
}

/// A progress bar on stderr in `template`'s style (indicatif draws it only on
/// a terminal, so stdout's table or JSON is never mixed with it).
pub(crate) fn stderr_bar(template: &str) -> ProgressBar {
    let bar = ProgressBar::with_draw_target(None, ProgressDrawTarget::stderr());
    if let Ok(style) = ProgressStyle::with_template(template) {
        bar.set_style(style);
    }
    bar
}

/// A progress bar on stderr for the voxelizer, hidden when `quiet`.
fn progress_bar(quiet: bool) -> (ProgressBar, Option<Progress>) {
    if quiet {
        return (ProgressBar::hidden(), None);
    }
    let bar = stderr_bar("voxelizing {bar:40} {pos}/{len} triangle visits, {elapsed} (eta {eta})");
    let b = bar.clone();
    let progress = Progress::new(move |done, total| {
        b.set_length(total);
        b.set_position(done);
    });
    (bar, Some(progress))
}

/// Voxelizes a mesh in memory, reporting time and node counts on stderr.
pub(crate) fn voxelize_mesh(mesh: &Mesh, levels: u32, method: Method, quiet: bool) -> Result<(Octree, f64)> {
    warn_precision(mesh, levels);
    check_memory(mesh, levels)?;
    let t = Instant::now();
    let (bar, progress) = progress_bar(quiet);
    let tree = Octree::from_mesh(mesh, &voxelize::Options { levels, method, progress });
    bar.finish_and_clear();
    let tree = tree?;
    let secs = t.elapsed().as_secs_f64();
    if tree.node_count() == 0 {
        bail!("{}: voxelization produced no voxels", mesh.source);
    }
    if !quiet {
        eprintln!(
            "voxelized {} at {} ({}) in {secs:.2} s: {} nodes, {} leaves",
            plural(mesh.triangles.len(), "triangle"),
            plural(levels as usize, "level"),
            format!("{method:?}").to_lowercase(),
            tree.node_count(),
            tree.nodes_per_level.last().unwrap_or(&0)
        );
    }
    Ok((tree, secs))
}

/// Before streaming from `loader`, loads the coarse levels the default view
/// needs to find the model's bounds ([`svocast::render::model_bounds`]), unless
/// `camera` places the eye and target itself.
pub(crate) fn load_coarse(loader: &mut Loader, camera: &args::CameraArgs) {
    if camera.eye.is_none() || camera.target.is_none() {
        let depth = loader.levels().min(BOUNDS_DEPTH);
        loader.step(&Request { eye: Vec3::ZERO, frustum: None, depth }, usize::MAX);
    }
}

/// The flags of `render` and `view` that a scene can set, borrowed from
/// either command's arguments.
pub(crate) struct SceneFlags<'a> {
    pub(crate) input: &'a mut Option<PathBuf>,
    pub(crate) levels: &'a mut Option<u32>,
    pub(crate) method: &'a mut Option<MethodArg>,
    pub(crate) stop_depth: &'a mut Option<u32>,
    pub(crate) lod: &'a mut Option<f32>,
    pub(crate) algo: &'a mut Option<svocast::traverse::Algo>,
    pub(crate) leaf: &'a mut Option<svocast::traverse::Leaf>,
    pub(crate) width: &'a mut u32,
    pub(crate) height: &'a mut u32,
    pub(crate) camera: &'a mut args::CameraArgs,
}

/// Fills the flags not given on the command line (`given`: clap's ids of
/// those that were) from the scene. A scene's `levels` and `method` apply to
/// a mesh model only: an .svo keeps its own, with a warning where the scene
/// sets them (said, not silently dropped).
pub(crate) fn apply_scene(s: &svocast::scene::Scene, given: &[String], f: SceneFlags<'_>) {
    let not = |id: &str| !given.iter().any(|g| g == id);
    if not("input") && s.model.is_some() {
        *f.input = s.model.clone();
    }
    if let Some(svo) = f.input.as_ref().filter(|p| is_svo(p)) {
        if s.levels.is_some() || s.method.is_some() {
            eprintln!(
                "warning: {}: levels and method apply to a mesh model; {} is an .svo and keeps its own",
                s.path.display(),
                svo.display()
            );
        }
    } else {
        if not("levels") && s.levels.is_some() {
            *f.levels = s.levels;
        }
        if let (true, Some(m)) = (not("method"), s.method) {
            *f.method = Some(match m {
                Method::Conservative => MethodArg::Conservative,
                Method::Subdivide => MethodArg::Subdivide,
            });
        }
    }
    if not("stop_depth") && s.stop_depth.is_some() {
        *f.stop_depth = s.stop_depth;
    }
    if not("lod") && s.lod.is_some() {
        *f.lod = s.lod;
    }
    if not("algo") && s.algo.is_some() {
        *f.algo = s.algo;
    }
    if not("leaf") && s.leaf.is_some() {
        *f.leaf = s.leaf;
    }
    if let (true, Some(w)) = (not("width"), s.width) {
        *f.width = w;
    }
    if let (true, Some(h)) = (not("height"), s.height) {
        *f.height = h;
    }
    let c = &s.camera;
    if not("eye") && c.eye.is_some() {
        f.camera.eye = c.eye;
    }
    if not("target") && c.target.is_some() {
        f.camera.target = c.target;
    }
    if let (true, Some(up)) = (not("up"), c.up) {
        f.camera.up = up;
    }
    if let (true, Some(fov)) = (not("fov"), c.fov) {
        f.camera.fov = fov;
    }
}

pub(crate) fn is_svo(path: &Path) -> bool {
    path.extension().is_some_and(|e| e.eq_ignore_ascii_case("svo"))
}

/// A mesh input's voxelization settings; refused for an `.svo`, which has its own.
pub(crate) fn mesh_settings(
    input: Option<&PathBuf>,
    levels: Option<u32>,
    method: Option<MethodArg>,
) -> Result<(u32, MethodArg)> {
    if let Some(p) = input.filter(|p| is_svo(p)) {
        if levels.is_some() || method.is_some() {
            bail!(
                "--levels and --method apply to a mesh input, voxelized in memory; {} is already an octree (with its own levels)",
                p.display()
            );
        }
    }
    Ok((levels.unwrap_or(DEFAULT_LEVELS), method.unwrap_or(MethodArg::Conservative)))
}

/// What `render`, `view` and `bench` read.
pub(crate) const INPUT: &str = "an .svo file or a mesh (.obj, .ply, .ply.gz)";

/// Loads the octree a render, view or bench names: an `.svo` read whole into
/// flat arrays, a mesh voxelized in memory, or the bundled bunny.
pub(crate) fn load_input(
    input: Option<&PathBuf>,
    levels: u32,
    method: MethodArg,
    quiet: bool,
) -> Result<(Octree, String)> {
    if let Some(p) = input {
        check_input(p, INPUT)?;
    }
    Ok(match input {
        Some(p) if is_svo(p) => (file::read(p)?, p.display().to_string()),
        Some(p) => {
            let mesh = Mesh::load(p)?;
            (voxelize_mesh(&mesh, levels, method.into(), quiet)?.0, p.display().to_string())
        }
        None => (voxelize_mesh(&Mesh::bundled(), levels, method.into(), quiet)?.0, "bundled bunny".into()),
    })
}

fn voxelize_cmd(a: VoxelizeArgs) -> Result<()> {
    check_input(&a.mesh, "a mesh (.obj, .ply, .ply.gz)")?;
    check_output_not_input(&a.mesh, &a.output, "-o")?;
    let t_load = Instant::now();
    let mesh = Mesh::load(&a.mesh)?;
    let load_s = t_load.elapsed().as_secs_f64();
    eprintln!("loaded {} ({}) in {load_s:.2} s", a.mesh.display(), plural(mesh.triangles.len(), "triangle"));
    warn_precision(&mesh, a.levels);
    check_room(&mesh, a.levels, &a.output)?;
    // Straight to the file, a spatial chunk at a time: the hierarchy is never
    // held in memory whole.
    let t_build = Instant::now();
    let (bar, progress) = progress_bar(a.json);
    let opts = voxelize::Options { levels: a.levels, method: a.method.into(), progress };
    let built = svocast::bake::voxelize_to_file(
        &mesh,
        &opts,
        &a.output,
        file::WriteOptions {
            page_size: a.page_size,
            codec: if a.lz4 { file::Codec::Lz4 } else { file::Codec::None },
        },
    );
    bar.finish_and_clear();
    let built = built?;
    let build_s = t_build.elapsed().as_secs_f64();
    let peak = svocast::util::mem::peak_rss_bytes();
    eprintln!(
        "voxelized {} at {} ({}) into {} in {build_s:.2} s: {} nodes, {} leaves, {} bytes; nodes per level {:?}; peak memory {}",
        plural(mesh.triangles.len(), "triangle"),
        plural(a.levels as usize, "level"),
        a.method.name(),
        a.output.display(),
        built.node_count(),
        built.nodes_per_level.last().unwrap_or(&0),
        built.disk_bytes,
        built.nodes_per_level,
        peak.map(|b| format!("{:.0} MB", b as f64 / 1e6)).unwrap_or_else(|| "unknown".into())
    );
    if a.json {
        let j = serde_json::json!({
            "mesh": a.mesh, "output": a.output, "levels": a.levels,
            "method": a.method.name(), "page_size": a.page_size,
            "triangles": mesh.triangles.len(), "load_s": load_s, "voxelize_s": build_s,
            "nodes": built.node_count(), "leaves": built.nodes_per_level.last(),
            "nodes_per_level": built.nodes_per_level, "disk_bytes": built.disk_bytes,
            "runtime_bytes": built.runtime_bytes, "peak_rss_bytes": peak,
        });
        println!("{j}");
    }
    Ok(())
}

fn info_cmd(a: InfoArgs) -> Result<()> {
    check_input(&a.file, "an .svo file")?;
    let tree = file::read(&a.file)?;
    let svo = file::SvoFile::open(&a.file)?;
    let (header, disk) = (&svo.header, svo.disk_bytes);
    // What a full load through the page store holds: every page in a slot.
    let runtime = header.runtime_bytes();
    let per_node = |bytes: u64| bytes as f64 / tree.node_count().max(1) as f64;
    // Plane leaves' slabs live in bytes a leaf's descriptor has free: they use
    // SLAB_BYTES of each such leaf and add none to the node's 12.
    let plane_leaves = tree.nodes.iter().filter(|d| slab_of(d).is_some()).count() as u64;
    let leaf_shape_bytes = plane_leaves * SLAB_BYTES;
    // Their parents' slabs use an inner node's free flag and attribute bytes.
    let parent_slabs = tree.parent_slab_count();
    if a.json {
        let j = serde_json::json!({
            "file": a.file, "version": header.version, "levels": tree.levels,
            "root_min": tree.root.min.to_array(), "root_size": tree.root.size,
            "nodes": tree.node_count(), "nodes_per_level": tree.nodes_per_level,
            "disk_bytes": disk, "runtime_bytes": runtime,
            "bytes_per_node": per_node(runtime), "disk_bytes_per_node": per_node(disk),
            "page_size": header.page_size, "pages": header.page_count, "subspaces": svo.links.len(),
            "codec": format!("{:?}", svo.codec()).to_lowercase(),
            "plane_leaves": plane_leaves, "leaf_shape_bytes": leaf_shape_bytes, "leaf_shape_added_bytes": 0,
            "parent_slabs": parent_slabs,
        });
        println!("{j}");
    } else {
        println!("{}: svocast octree, version {}", a.file.display(), header.version);
        println!("  levels      {} (grid {}³)", tree.levels, 1u64 << tree.levels);
        println!("  root cube   min {} size {}", tree.root.min, tree.root.size);
        println!(
            "  nodes       {} ({} leaves)",
            tree.node_count(),
            tree.nodes_per_level.last().unwrap_or(&0)
        );
        println!("  per level   {:?}", tree.nodes_per_level);
        println!(
            "  plane leaves {} ({} bytes of slabs, in the leaves' free descriptor bytes: none added)",
            plane_leaves, leaf_shape_bytes
        );
        println!(
            "  parent slabs {} (flat groups of plane leaves, in the parents' free flag and attribute bytes: none added)",
            parent_slabs
        );
        println!(
            "  pages       {} of {} nodes, {} subspace links",
            header.page_count,
            header.page_size,
            svo.links.len()
        );
        println!("  disk        {:.2} MB ({:.2} bytes per node)", disk as f64 / 1e6, per_node(disk));
        println!("  run-time    {:.2} MB ({:.2} bytes per node)", runtime as f64 / 1e6, per_node(runtime));
    }
    Ok(())
}
