//! The `svocast` command line: argument parsing and the subcommands, each a thin
//! layer over the library. Messages here may name flags; the library's do not.

mod bench;
mod generate;
mod render;
mod stream;
#[cfg(feature = "viewer")]
mod view;

use anyhow::{bail, Result};
use clap::{Parser, Subcommand, ValueEnum};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;
use svocast::mesh::Mesh;
use svocast::octree::Octree;
use svocast::store::file;
use svocast::traverse::Algo;
use svocast::voxelize::{self, Method, Progress, MAX_LEVELS};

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
    /// Render an octree (or a mesh, voxelized in memory) to a PNG.
    Render(render::RenderArgs),
    /// Open a window and fly around an octree (or a mesh, voxelized in memory).
    #[cfg(feature = "viewer")]
    View(view::ViewArgs),
    /// Generate a procedural model (the benchmark's hairball) as an OBJ file.
    Generate(generate::GenerateArgs),
    /// Print the thesis's Table 5.1: memory and frame rates of every traversal on two models.
    Bench(bench::BenchArgs),
}

#[derive(Clone, Copy, Debug, ValueEnum)]
pub(crate) enum MethodArg {
    /// The thesis's triangle subdivision (vertex sampling).
    Subdivide,
    /// Every voxel a triangle touches.
    Conservative,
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
    /// Input mesh.
    mesh: PathBuf,
    /// Output .svo file (written to a temporary name, then renamed).
    #[arg(short, long)]
    output: PathBuf,
    /// Octree depth: the grid has 2^levels voxels on a side.
    #[arg(long, default_value_t = DEFAULT_LEVELS)]
    levels: u32,
    #[arg(long, value_enum, default_value_t = MethodArg::Conservative)]
    method: MethodArg,
    /// Nodes per page in the file (a power of two).
    #[arg(long, default_value_t = file::DEFAULT_PAGE_SIZE)]
    page_size: u32,
    /// Print a JSON summary as the last line.
    #[arg(long)]
    json: bool,
}

#[derive(clap::Args, Debug)]
struct InfoArgs {
    file: PathBuf,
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
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Voxelize(a) => voxelize_cmd(a),
        Command::Info(a) => info_cmd(a),
        Command::Render(a) if a.stream => stream::run(a),
        Command::Render(a) => render::run(a),
        #[cfg(feature = "viewer")]
        Command::View(a) => view::run(a),
        Command::Generate(a) => generate::run(a),
        Command::Bench(a) => bench::run(a),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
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

/// `--levels` in range, checked before any loading.
pub(crate) fn check_levels(levels: u32) -> Result<()> {
    if !(1..=MAX_LEVELS).contains(&levels) {
        bail!("--levels must be between 1 and {MAX_LEVELS}, not {levels}");
    }
    Ok(())
}

/// `--width`/`--height` in range.
pub(crate) fn check_size(width: u32, height: u32) -> Result<()> {
    if width == 0 || height == 0 || width > 16384 || height > 16384 {
        bail!("--width and --height must be between 1 and 16384");
    }
    Ok(())
}

/// The rayon pool `--threads` asks for (all cores without it), and its size.
pub(crate) fn thread_pool(threads: Option<usize>) -> Result<(usize, rayon::ThreadPool)> {
    if threads == Some(0) {
        bail!("--threads must be at least 1");
    }
    let n = threads.unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
    let pool = rayon::ThreadPoolBuilder::new().num_threads(n).build()?;
    Ok((n, pool))
}

/// A progress bar on stderr for the voxelizer, hidden when `quiet`.
fn progress_bar(quiet: bool) -> (ProgressBar, Option<Progress>) {
    if quiet {
        return (ProgressBar::hidden(), None);
    }
    let bar = ProgressBar::with_draw_target(None, ProgressDrawTarget::stderr());
    if let Ok(style) =
        ProgressStyle::with_template("voxelizing {bar:40} {pos}/{len} triangle visits, {elapsed} (eta {eta})")
    {
        bar.set_style(style);
    }
    let b = bar.clone();
    let progress = Progress::new(move |done, total| {
        b.set_length(total);
        b.set_position(done);
    });
    (bar, Some(progress))
}

/// Voxelizes a mesh in memory, reporting time and node counts on stderr.
pub(crate) fn voxelize_mesh(mesh: &Mesh, levels: u32, method: Method, quiet: bool) -> Result<(Octree, f64)> {
    check_levels(levels)?;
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
            "voxelized {} triangles at {levels} levels ({method:?}) in {secs:.2} s: {} nodes, {} leaves",
            mesh.triangles.len(),
            tree.node_count(),
            tree.nodes_per_level.last().unwrap_or(&0)
        );
    }
    Ok((tree, secs))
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
    let levels = levels.unwrap_or(DEFAULT_LEVELS);
    check_levels(levels)?;
    Ok((levels, method.unwrap_or(MethodArg::Conservative)))
}

/// Loads the octree a render, view or bench names: an `.svo` read whole into
/// flat arrays, a mesh voxelized in memory, or the bundled bunny.
pub(crate) fn load_input(
    input: Option<&PathBuf>,
    levels: u32,
    method: MethodArg,
    quiet: bool,
) -> Result<(Octree, String)> {
    Ok(match input {
        Some(p) if is_svo(p) => (file::read(p)?, p.display().to_string()),
        Some(p) => {
            let mesh = Mesh::load(p)?;
            (voxelize_mesh(&mesh, levels, method.into(), quiet)?.0, p.display().to_string())
        }
        None => (voxelize_mesh(&Mesh::bundled(), levels, method.into(), quiet)?.0, "bundled bunny".into()),
    })
}

pub(crate) fn parse_algo(s: &str) -> Result<Algo, String> {
    Algo::from_name(s).ok_or_else(|| {
        let names: Vec<&str> = Algo::ALL.iter().map(|a| a.name()).collect();
        format!("unknown traversal '{s}' (one of: {})", names.join(", "))
    })
}

fn voxelize_cmd(a: VoxelizeArgs) -> Result<()> {
    check_levels(a.levels)?;
    if !a.page_size.is_power_of_two() {
        bail!(
            "--page-size must be a power of two (the page table splits node indices with shifts), not {}",
            a.page_size
        );
    }
    let t_load = Instant::now();
    let mesh = Mesh::load(&a.mesh)?;
    let load_s = t_load.elapsed().as_secs_f64();
    eprintln!("loaded {} ({} triangles) in {load_s:.2} s", a.mesh.display(), mesh.triangles.len());
    // Straight to the file, a spatial chunk at a time: the hierarchy is never
    // held in memory whole.
    let t_build = Instant::now();
    let (bar, progress) = progress_bar(a.json);
    let opts = voxelize::Options { levels: a.levels, method: a.method.into(), progress };
    let built = svocast::bake::voxelize_to_file(&mesh, &opts, &a.output, a.page_size);
    bar.finish_and_clear();
    let built = built?;
    let build_s = t_build.elapsed().as_secs_f64();
    let peak = svocast::util::mem::peak_rss_bytes();
    eprintln!(
        "voxelized {} triangles at {} levels ({:?}) into {} in {build_s:.2} s: {} nodes, {} leaves, {} bytes; nodes per level {:?}; peak memory {}",
        mesh.triangles.len(),
        a.levels,
        a.method,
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
            "method": format!("{:?}", a.method).to_lowercase(), "page_size": a.page_size,
            "triangles": mesh.triangles.len(), "load_s": load_s, "voxelize_s": build_s,
            "nodes": built.node_count(), "leaves": built.nodes_per_level.last(),
            "nodes_per_level": built.nodes_per_level, "disk_bytes": built.disk_bytes,
            "runtime_bytes": built.runtime_bytes(), "peak_rss_bytes": peak,
        });
        println!("{j}");
    }
    Ok(())
}

fn info_cmd(a: InfoArgs) -> Result<()> {
    let tree = file::read(&a.file)?;
    let svo = file::SvoFile::open(&a.file)?;
    let (header, disk) = (&svo.header, svo.disk_bytes);
    if a.json {
        let j = serde_json::json!({
            "file": a.file, "version": header.version, "levels": tree.levels,
            "root_min": tree.root.min.to_array(), "root_size": tree.root.size,
            "nodes": tree.node_count(), "nodes_per_level": tree.nodes_per_level,
            "disk_bytes": disk, "runtime_bytes": tree.runtime_bytes(),
            "page_size": header.page_size, "pages": header.page_count, "subspaces": svo.links.len(),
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
            "  pages       {} of {} nodes, {} subspace links",
            header.page_count,
            header.page_size,
            svo.links.len()
        );
        println!("  disk        {:.2} MB", disk as f64 / 1e6);
        println!("  run-time    {:.2} MB", tree.runtime_bytes() as f64 / 1e6);
    }
    Ok(())
}
