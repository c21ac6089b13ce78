//! `svocast accuracy`: what each voxel resolution, voxelization method and
//! stop depth buys in accuracy against the mesh and costs in time and memory
//! (library module `accuracy`).

use super::args::{check_input, check_output_not_input, show};
use super::args::{
    leaf_parser, parse_levels, parse_positive, parse_seconds, parse_side, parse_threads, warm_up_seconds,
};
use super::{stderr_bar, thread_pool, voxelize_mesh, MethodArg};
use anyhow::{Context, Result};
use std::path::PathBuf;
use svocast::accuracy::{cameras, error_image, voxel_size, Errors, Reference, Summary};
use svocast::mesh::Mesh;
use svocast::render::output::write_rgb_image;
use svocast::render::{model_bounds, time_frames, trace_frame, warm_up, Frame, Targets};
use svocast::store::file;
use svocast::traverse::{Algo, Leaf};
use svocast::util::{plural, stats::median, temp::TempPath};

#[derive(clap::Args, Debug)]
pub(crate) struct AccuracyArgs {
    /// The mesh (.obj, .ply, .ply.gz): voxelized at each setting, and cast
    /// exactly (ray/triangle) as the reference.
    mesh: PathBuf,
    /// Octree depths to measure, comma-separated.
    #[arg(long, value_name = "N,…", value_delimiter = ',', default_value = "8,9,10", value_parser = parse_levels)]
    levels: Vec<u32>,
    /// Voxelization methods to measure, comma-separated.
    #[arg(long, value_name = "METHOD,…", value_delimiter = ',', default_value = "conservative,subdivide")]
    method: Vec<MethodArg>,
    /// Leaf shapes to measure, comma-separated (each on the same tree).
    #[arg(long, value_name = "SHAPE,…", value_delimiter = ',', default_value = "cube", value_parser = leaf_parser())]
    leaf: Vec<Leaf>,
    /// Stop depths to measure (each at most the tree's levels); default: the leaves.
    #[arg(long, value_name = "N,…", value_delimiter = ',', value_parser = parse_levels)]
    stop_depth: Vec<u32>,
    /// Picture width of each camera.
    #[arg(long, value_name = "W", default_value_t = 1024, value_parser = parse_side)]
    width: u32,
    /// Picture height of each camera.
    #[arg(long, value_name = "H", default_value_t = 768, value_parser = parse_side)]
    height: u32,
    /// Views measured: the framed view, a close-up, a grazing view, then
    /// views circling the model.
    #[arg(long, value_name = "N", default_value_t = 3, value_parser = parse_positive, allow_negative_numbers = true)]
    cameras: usize,
    /// Timed frames per camera for Mrays/s (the median is taken).
    #[arg(long, value_name = "N", default_value_t = 3, value_parser = parse_positive, allow_negative_numbers = true)]
    frames: usize,
    /// Before each camera's timed frames, trace untimed ones for this long, so
    /// that the timed ones are steady-state [default: 0.5 when --frames is
    /// above 1, else 0].
    #[arg(long, value_name = "SECONDS", value_parser = parse_seconds, allow_negative_numbers = true)]
    warmup: Option<f32>,
    /// Worker threads; 0 is one per core.
    #[arg(long, value_name = "N", default_value_t = 0, value_parser = parse_threads, allow_negative_numbers = true)]
    threads: usize,
    /// One JSON object per record on stdout (the table goes to stderr).
    #[arg(long)]
    json: bool,
    /// Also write the reference's depth of each camera to DIR/camera-K.pfm
    /// and print each camera's flags, to check the reference against
    /// another ray tracer (the Embree harness's --depth-out).
    #[arg(long, value_name = "DIR")]
    reference_depth: Option<PathBuf>,
    /// Draw error against time (a Pareto plot: median depth error and
    /// silhouette mismatch against ms per frame, one series per leaf shape,
    /// points labelled by levels) to this PNG.
    #[cfg(feature = "chart")]
    #[arg(long, value_name = "FILE.png")]
    chart: Option<PathBuf>,
    /// Write a per-pixel error heat map of every setting and camera to
    /// DIR/L<levels>-<method>-<leaf>-stop<depth>-camera<k>.png (DIR is
    /// created): depth error where both hit, dark purple at 1/64 voxel or
    /// less through blue and green to yellow at 4 voxels or more (log scale);
    /// red where only the octree hits, white where only the mesh does.
    #[arg(long, value_name = "DIR")]
    error_image: Option<PathBuf>,
}

/// One measured setting.
#[derive(serde::Serialize)]
struct Record {
    levels: u32,
    method: &'static str,
    /// The leaf shape (`--leaf`).
    leaf: &'static str,
    stop_depth: u32,
    nodes: u64,
    disk_bytes: u64,
    runtime_bytes: u64,
    voxelize_s: f64,
    algo: &'static str,
    mrays_per_s: f64,
    cameras: usize,
    voxel_world: f64,
    #[serde(flatten)]
    errors: Summary,
}

pub(crate) fn run(mut a: AccuracyArgs) -> Result<()> {
    check_input(&a.mesh, "a mesh (.obj, .ply, .ply.gz)")?;
    #[cfg(feature = "chart")]
    if let Some(chart) = &a.chart {
        check_output_not_input(&a.mesh, chart, "--chart")?;
        // A name that cannot be written as a PNG fails now, not after the run.
        svocast::render::ImageFormat::from_path(chart)?;
    }
    if let Some(dir) = &a.error_image {
        std::fs::create_dir_all(dir)
            .with_context(|| format!("{}: cannot create --error-image", dir.display()))?;
    }
    let (threads, pool) = thread_pool(a.threads)?;
    let warm_s = warm_up_seconds(a.warmup, a.frames);
    let mesh = Mesh::load(&a.mesh)?;
    let t = std::time::Instant::now();
    let reference = pool.install(|| Reference::new(&mesh));
    eprintln!(
        "{}: {}; reference BVH built in {:.2} s; {} of {}x{}, {}",
        a.mesh.display(),
        plural(mesh.triangles.len(), "triangle"),
        t.elapsed().as_secs_f64(),
        plural(a.cameras, "camera"),
        a.width,
        a.height,
        plural(threads, "thread")
    );
    let settings: Vec<(u32, MethodArg)> =
        a.levels.iter().flat_map(|&l| a.method.iter().map(move |&m| (l, m))).collect();
    let bar = stderr_bar("measuring {bar:40} {pos}/{len} settings, {elapsed} (eta {eta})");
    bar.set_length(settings.len() as u64);
    let algo = Algo::fastest();
    let mut records = Vec::new();
    let mut shots = None;
    for (levels, method) in settings {
        let (tree, voxelize_s) = pool.install(|| voxelize_mesh(&mesh, levels, method.into(), true))?;
        // The same views for every setting: those of the first tree.
        let cams = shots
            .get_or_insert_with(|| {
                let cams = cameras(&tree.root, &model_bounds(&tree), a.cameras, a.width, a.height);
                let truth: Vec<_> = cams.iter().map(|c| pool.install(|| reference.cast(c))).collect();
                (cams, truth)
            })
            .clone();
        if let Some(dir) = a.reference_depth.take() {
            for (k, (c, truth)) in cams.0.iter().zip(&cams.1).enumerate() {
                let path = dir.join(format!("camera-{k}.pfm"));
                svocast::util::pfm::write(&path, truth.width as usize, truth.height as usize, &truth.depth)
                    .with_context(|| format!("{}: cannot write the reference depth", path.display()))?;
                eprintln!(
                    "{}: --eye {} --target {} --up {} --fov {}",
                    path.display(),
                    show(c.eye),
                    show(c.target),
                    show(c.up),
                    c.fov_deg
                );
            }
        }
        let scratch = std::env::temp_dir().join(format!("svocast-accuracy-{}.svo", std::process::id()));
        let (tmp, _) = TempPath::create_beside(&scratch, None).context("a scratch file for the .svo size")?;
        let written = file::write_with(&tree, tmp.path(), file::WriteOptions::default())?;
        drop(tmp);
        let depths: Vec<u32> = if a.stop_depth.is_empty() {
            vec![levels]
        } else {
            let mut d: Vec<u32> = a.stop_depth.iter().map(|&d| d.min(levels)).collect();
            d.dedup();
            d
        };
        for (stop_depth, leaf) in depths.iter().flat_map(|&d| a.leaf.iter().map(move |&l| (d, l))) {
            let mut errors = Errors::default();
            let mut ms = 0.0;
            let mut frame = Frame::default();
            let voxel = voxel_size(&tree.root, levels);
            for (k, (cam, truth)) in cams.0.iter().zip(&cams.1).enumerate() {
                pool.install(|| {
                    let targets = Targets { depth: false, cost: false, leaf, ..Targets::default() };
                    warm_up(warm_s, || trace_frame(algo, &tree, cam, stop_depth, targets, &mut frame));
                    let t = time_frames(algo, &tree, cam, stop_depth, targets, &mut frame, a.frames);
                    ms += median(&t);
                    trace_frame(
                        algo,
                        &tree,
                        cam,
                        stop_depth,
                        Targets { leaf, ..Targets::default() },
                        &mut frame,
                    );
                });
                errors.add(&frame, truth, &tree);
                if let Some(dir) = &a.error_image {
                    let name =
                        format!("L{levels}-{}-{}-stop{stop_depth}-camera{k}.png", method.name(), leaf.name());
                    write_rgb_image(
                        &dir.join(name),
                        frame.width,
                        frame.height,
                        error_image(&frame, truth, voxel),
                    )?;
                }
            }
            let rays = (a.width as f64) * (a.height as f64) * cams.0.len() as f64;
            records.push(Record {
                levels,
                method: method.name(),
                leaf: leaf.name(),
                stop_depth,
                nodes: tree.node_count(),
                disk_bytes: written.disk_bytes,
                runtime_bytes: tree.runtime_bytes(),
                voxelize_s,
                algo: algo.name(),
                mrays_per_s: rays / (ms * 1e3),
                cameras: cams.0.len(),
                voxel_world: voxel as f64,
                errors: errors.summary(voxel),
            });
            if a.json {
                println!("{}", serde_json::to_string(records.last().expect("just pushed"))?);
            }
        }
        bar.inc(1);
    }
    bar.finish_and_clear();
    #[cfg(feature = "chart")]
    if let Some(path) = &a.chart {
        chart(path, &a, &records)?;
    }
    let table = table(&records);
    if a.json {
        eprint!("{table}");
    } else {
        print!("{table}");
    }
    Ok(())
}

/// The Pareto plot of `records`, depth error in voxels of a 10-level tree of
/// the same root (every setting in one unit, whatever its own levels).
#[cfg(feature = "chart")]
fn chart(path: &std::path::Path, a: &AccuracyArgs, records: &[Record]) -> Result<()> {
    use svocast::accuracy::chart::{draw, Point};
    let levels: Vec<u32> = records.iter().map(|r| r.levels).collect();
    let points: Vec<Point> = records
        .iter()
        .map(|r| Point {
            series: r.leaf.to_string(),
            method: r.method.to_string(),
            label: if r.stop_depth == r.levels {
                r.levels.to_string()
            } else {
                format!("{}@{}", r.levels, r.stop_depth)
            },
            ms: (a.width as f64 * a.height as f64) / (r.mrays_per_s * 1e3),
            median_error: r.errors.median_world / (r.voxel_world * (1u64 << r.levels) as f64 / 1024.0),
            mismatch: r.errors.extra_hit_share + r.errors.missed_hit_share,
        })
        .collect();
    let name =
        a.mesh.file_name().map_or_else(|| a.mesh.display().to_string(), |n| n.to_string_lossy().into());
    let title = format!(
        "{name}: error against time, {}x{}, {} ({} levels)",
        a.width,
        a.height,
        plural(records.first().map_or(0, |r| r.cameras), "camera"),
        match (levels.iter().min(), levels.iter().max()) {
            (Some(lo), Some(hi)) if lo != hi => format!("{lo}-{hi}"),
            (Some(lo), _) => lo.to_string(),
            _ => String::new(),
        }
    );
    draw(path, &title, "voxels at 10 levels", &points)?;
    Ok(())
}

fn table(records: &[Record]) -> String {
    let mut s = format!(
        "{:>6} {:>12} {:>5} {:>5} {:>10} {:>9} {:>8} {:>8} {:>7} {:>7} {:>7} {:>7} {:>7} {:>7}\n",
        "levels",
        "method",
        "leaf",
        "stop",
        "nodes",
        "MB run",
        "vox s",
        "Mrays/s",
        "extra%",
        "miss%",
        "med vx",
        "p90 vx",
        "p99 vx",
        "n° med"
    );
    for r in records {
        let e = &r.errors;
        s += &format!(
            "{:>6} {:>12} {:>5} {:>5} {:>10} {:>9.2} {:>8.2} {:>8.2} {:>7.3} {:>7.3} {:>7.3} {:>7.3} {:>7.3} {:>7.2}\n",
            r.levels,
            r.method,
            r.leaf,
            r.stop_depth,
            r.nodes,
            r.runtime_bytes as f64 / 1e6,
            r.voxelize_s,
            r.mrays_per_s,
            100.0 * e.extra_hit_share,
            100.0 * e.missed_hit_share,
            e.median_vox,
            e.p90_vox,
            e.p99_vox,
            e.normal_median_deg
        );
    }
    s
}
