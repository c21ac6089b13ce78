//! `svocast bench`: the thesis's Table 5.1 for this machine (library module
//! `bench`), on the bundled bunny (or `--model`) and the generated hairball.

use super::args::{leaf_parser, parse_levels, parse_positive, parse_seconds, parse_threads};
use super::{is_svo, load_input, stderr_bar, thread_pool, voxelize_mesh, MethodArg};
use anyhow::{Context, Result};
use indicatif::ProgressBar;
use std::path::PathBuf;
use svocast::bench::{measure, table, Model, Step, Timing};
use svocast::generate::{hairball, HairballOptions};
use svocast::render::WARM_UP_S;
use svocast::traverse::Leaf;
use svocast::util::plural;

#[derive(clap::Args, Debug)]
pub(crate) struct BenchArgs {
    /// Replaces the first model (default: the bundled bunny): an .svo file or a
    /// mesh (.obj, .ply, .ply.gz), voxelized in memory.
    #[arg(long)]
    model: Option<PathBuf>,
    /// Octree depth of the voxelized models, 1 to 21 (the thesis used 9).
    #[arg(long, value_name = "N", default_value_t = 9, value_parser = parse_levels, allow_negative_numbers = true)]
    levels: u32,
    /// Timed frames per figure (the median is reported), after the warm-up.
    #[arg(long, value_name = "N", default_value_t = 10, value_parser = parse_positive, allow_negative_numbers = true)]
    frames: usize,
    /// Before each figure's timed frames, one untimed frame and then more
    /// until this long has passed, so that the timed ones are steady-state.
    #[arg(long, value_name = "SECONDS", default_value_t = WARM_UP_S as f32, value_parser = parse_seconds, allow_negative_numbers = true)]
    warmup: f32,
    /// What a ray hits in a leaf [default: cube].
    #[arg(long, value_parser = leaf_parser())]
    leaf: Option<Leaf>,
    /// Trace primary rays without the beam pass (the same pictures), for
    /// comparing speed.
    #[arg(long)]
    no_beam: bool,
    /// Worker threads; 0 is one per core.
    #[arg(long, value_name = "N", default_value_t = 0, value_parser = parse_threads, allow_negative_numbers = true)]
    threads: usize,
    /// Print one JSON object per record on stdout (the table goes to stderr).
    #[arg(long)]
    json: bool,
    /// Also draw a grouped bar chart of Mrays/s to this PNG.
    #[cfg(feature = "chart")]
    #[arg(long)]
    chart: Option<PathBuf>,
    /// Resolutions, WxH comma-separated (for quick test runs).
    #[arg(long, hide = true, value_delimiter = ',', default_value = "1024x768,1280x720", value_parser = parse_resolution)]
    resolutions: Vec<(u32, u32)>,
    /// Strands of the generated hairball (for quick test runs).
    #[arg(long, hide = true, default_value_t = HairballOptions::default().strands, value_parser = parse_positive, allow_negative_numbers = true)]
    strands: usize,
}

fn parse_resolution(s: &str) -> Result<(u32, u32), String> {
    let (w, h) = s.split_once('x').ok_or_else(|| format!("expected WxH, got '{s}'"))?;
    let p = |v: &str| v.trim().parse::<u32>().ok().filter(|&n| (1..=16384).contains(&n));
    match (p(w), p(h)) {
        (Some(w), Some(h)) => Ok((w, h)),
        _ => Err(format!("expected WxH with sides between 1 and 16384, got '{s}'")),
    }
}

pub(crate) fn run(a: BenchArgs) -> Result<()> {
    let (threads, pool) = thread_pool(a.threads)?;
    eprintln!(
        "svocast bench: 2 models, {} traversals, {} resolutions, {} each after a warm-up of {} s, {}",
        svocast::traverse::Algo::ALL.len(),
        a.resolutions.len(),
        plural(a.frames, "frame"),
        a.warmup,
        plural(threads, "thread")
    );

    let (first, first_name) = load_input(a.model.as_ref(), a.levels, MethodArg::Conservative, false)?;
    // The table's column heads name the model, not where it lives.
    let first_name = match &a.model {
        Some(p) => p.file_name().map_or(first_name, |f| f.to_string_lossy().into_owned()),
        None => first_name,
    };
    if a.model.as_ref().is_some_and(|p| is_svo(p)) && first.levels != a.levels {
        eprintln!(
            "note: {first_name} has {} levels; --levels {} applies to the hairball",
            first.levels, a.levels
        );
    }
    let mesh = hairball(&HairballOptions { strands: a.strands, ..Default::default() });
    eprintln!("generated the hairball: {}", plural(mesh.triangles.len(), "triangle"));
    let (ball, _) = pool.install(|| voxelize_mesh(&mesh, a.levels, MethodArg::Conservative.into(), false))?;
    drop(mesh);
    let mut models = Vec::new();
    for (tree, name) in [(first, first_name), (ball, "hairball".to_string())] {
        models.push(Model::virtualize(name, tree).context("writing the benchmark's scratch .svo")?);
    }

    let bar = stderr_bar("timing {bar:30} {pos}/{len} figures, {elapsed} (eta {eta}): {msg}");
    let records = pool.install(|| {
        let timing = Timing { frames: a.frames, warmup_s: f64::from(a.warmup) };
        measure(&models, &a.resolutions, timing, threads, a.leaf.unwrap_or_default(), !a.no_beam, |s| {
            show(&bar, s)
        })
    });
    bar.finish_and_clear();
    let table = table(&models, &records, &a.resolutions);
    if a.json {
        eprint!("{table}");
        for r in &records {
            println!("{}", serde_json::to_string(r)?);
        }
    } else {
        print!("{table}");
    }
    #[cfg(feature = "chart")]
    if let Some(path) = &a.chart {
        svocast::bench::chart::draw(path, &records)?;
    }
    Ok(())
}

fn show(bar: &ProgressBar, s: Step) {
    bar.set_length(s.total as u64);
    bar.set_position(s.done as u64);
    if s.done < s.total {
        bar.set_message(format!("{} {} {}x{}", s.model, s.algo.name(), s.width, s.height));
    }
}
