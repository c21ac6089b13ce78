//! `svocast render --stream`: frames render from whatever the loader thread has
//! published while it pages subspaces in and out (thesis 3.2.3, 4.2). Each
//! frame's nearest depth sets the desired depth of the next request, so that one
//! node covers about one pixel.

use super::render::{check, write_outputs, RenderArgs};
use super::{is_svo, load_coarse, mesh_settings, stop_depth, thread_pool};
use anyhow::{bail, Result};
use std::time::Instant;
use svocast::geom::RootCube;
use svocast::render::{shade, time_frames, Camera, Frame, Shading, Targets, View};
use svocast::store::{Loader, Request, Streamer};
use svocast::traverse::Algo;
use svocast::util::error_chain as chain;
use svocast::util::{plural, stats};

/// The desired depth for a frame: one node per pixel at the nearest hit, or,
/// before anything is hit, at the root cube's nearest point; `current` is the
/// depth last asked for, kept near a threshold (the level-of-detail rule).
fn desired_depth(frame: &Frame, camera: &Camera, root: &RootCube, levels: u32, current: Option<u32>) -> u32 {
    let nearest = frame.depth.iter().copied().filter(|d| d.is_finite()).fold(f32::INFINITY, f32::min);
    let z = if nearest.is_finite() {
        nearest
    } else {
        (camera.eye.clamp(root.min, root.max()) - camera.eye).length()
    };
    camera.lod_depth(root, levels, z, current)
}

/// How long `--until-loaded` waits by default. A full streamed load of the
/// 11-level dragon takes seconds; a minute leaves room for a busy machine and
/// still ends a load that cannot finish (issue 15 row 1 once spun forever).
const UNTIL_LOADED_TIMEOUT_S: f32 = 60.0;

/// `svocast render --stream`.
pub(crate) fn run(args: RenderArgs) -> Result<()> {
    let a = &args;
    check(a)?;
    let Some(path) = a.input.as_ref().filter(|p| is_svo(p)) else {
        bail!("--stream needs an .svo file (voxelize the mesh first)");
    };
    mesh_settings(a.input.as_ref(), a.levels, a.method)?;
    let (threads, pool) = thread_pool(a.threads)?;
    let budget = a.memory_budget.map(|mb| (mb * 1e6) as u64);
    let mut store = Loader::open(path, budget)?;
    let (root, levels) = (store.root(), store.levels());
    let disk = store.disk_bytes();
    let name = path.display().to_string();
    load_coarse(&mut store, &a.camera);
    let mut camera = a.camera.camera(&*store.snapshot(), a.width, a.height)?;
    let stop = stop_depth(a.stop_depth, levels, &name);
    let algo = a.algo.unwrap_or_else(Algo::fastest);
    let streamer = Streamer::start(store);
    let t_start = Instant::now();
    let last_request = std::cell::Cell::new(None::<Request>);
    let request = |camera: &Camera, depth: u32| {
        let req = Request { eye: camera.eye, frustum: Some(camera.frustum_planes()), depth: depth.min(stop) };
        // Sent again, the same request would only keep the loader from
        // looking idle when a frame ends.
        let new = last_request.get() != Some(req);
        if new {
            last_request.set(Some(req));
            streamer.request(req);
        }
        new
    };
    let mut want = desired_depth(&Frame::default(), &camera, &root, levels, None);
    request(&camera, want);
    let mut jump = a.jump;
    let mut jumped_at: Option<f64> = None;
    let mut jump_loaded: Option<f64> = None;
    // When the loader itself finished after the jump (`jump_loaded` is when a
    // frame's end first saw it).
    let mut jump_resident: Option<f64> = None;
    // The depth target drives the level of detail, so streaming always fills it.
    let view: View = a.view.into();
    let targets = Targets {
        depth: true,
        cost: view.needs_cost(),
        leaf: a.leaf.unwrap_or_default(),
        lod: a.lod.unwrap_or(0.0),
        beam: !a.no_beam,
    };
    let mut frame = Frame::default();
    let mut ms = Vec::new();
    let mut filled_at: Option<f64> = None;
    // --until-loaded ends when the load does, or at its time cap; never on a
    // frame count, which ended an unfinished load with exit 0.
    let timeout = a.until_loaded.then(|| a.until_loaded_timeout.unwrap_or(UNTIL_LOADED_TIMEOUT_S));
    let max_frames = if a.until_loaded { usize::MAX } else { a.frames };
    let mut timed_out = false;
    let mut n = 0;
    let mut last_snapshot = streamer.snapshot();
    while n < max_frames {
        // Loaded before this frame's snapshot: the frame shows the finished load.
        let settled = streamer.idle() && streamer.pending() == 0;
        let snap = streamer.snapshot();
        // Stop where the loader is completing, so the finished picture is the
        // full load's at that depth; until then non-resident nodes stop rays early.
        let stop = stop.min(snap.target_depth);
        let frame_ms = pool.install(|| time_frames(algo, &*snap, &camera, stop, targets, &mut frame, 1))[0];
        ms.push(frame_ms);
        want = desired_depth(&frame, &camera, &root, levels, Some(want));
        let asked = request(&camera, want);
        for w in streamer.take_warnings() {
            eprintln!("warning: {}; its subspaces stay at the coarser level", chain(&w));
        }
        if let Some(why) = streamer.failure() {
            bail!("{name}: {why}; nothing was written");
        }
        let pending = streamer.pending();
        let loaded = settled && !asked;
        if loaded && filled_at.is_none() {
            filled_at = Some(t_start.elapsed().as_secs_f64());
        }
        if let (true, Some(at), None) = (loaded, jumped_at, jump_loaded) {
            jump_loaded = Some(t_start.elapsed().as_secs_f64() - at);
            jump_resident = streamer.idle_since().map(|t| t.duration_since(t_start).as_secs_f64() - at);
        }
        if a.json {
            let j = serde_json::json!({
                "frame": n, "ms": frame_ms, "resident_bytes": snap.resident_bytes(),
                "pages_resident": snap.pages_resident, "pending_loads": pending,
                "hit_pixels": frame.hit_pixels(), "desired_depth": want, "target_depth": snap.target_depth,
                "snapshot": snap.version,
                "elapsed_s": t_start.elapsed().as_secs_f64(),
            });
            println!("{j}");
        }
        last_snapshot = snap;
        n += 1;
        if a.until_loaded && n >= a.frames && loaded {
            if let Some(eye) = jump.take() {
                camera = Camera::new(eye, camera.target, camera.up, camera.fov_deg, a.width, a.height);
                jumped_at = Some(t_start.elapsed().as_secs_f64());
                want = desired_depth(&Frame::default(), &camera, &root, levels, None);
                request(&camera, want);
                // The loader needs a moment to see the request before "idle" means done.
                std::thread::sleep(std::time::Duration::from_millis(1));
                continue;
            }
            break;
        }
        if timeout.is_some_and(|t| t_start.elapsed().as_secs_f32() >= t) {
            timed_out = true;
            break;
        }
    }
    if let Some(why) = streamer.failure() {
        bail!("{name}: {why}; nothing was written");
    }
    if let (true, Some(t)) = (timed_out, timeout) {
        // The picture and figures asked for are the finished load's: a partial
        // one under exit 0 would pass for it.
        bail!(
            "{name}: loading did not finish within the {t} s of --until-loaded-timeout ({} pending after {}{}); nothing was written",
            plural(streamer.pending(), "load"),
            plural(n, "frame"),
            if jumped_at.is_some() { ", after the jump" } else { "" }
        );
    }
    let mut pixels = Vec::new();
    let shading = Shading { view, ..Shading::default() };
    pool.install(|| shade(&*last_snapshot, &camera, &frame, &shading, &mut pixels));
    write_outputs(a, &frame, &pixels)?;
    let ls = streamer.stats();
    let (best, median) = (stats::best(&ms), stats::median(&ms));
    let rays = (a.width * a.height) as f64;
    let mb = |b: u64| b as f64 / 1e6;
    eprintln!(
        "{name}: streamed {} ({}x{}, {}, {}): median {median:.2} ms; read {} ({:.1} MB) at {:.0} MB/s; {} resident ({:.1} MB of a {:.1} MB budget); {}",
        plural(n, "frame"),
        a.width,
        a.height,
        algo.name(),
        plural(threads, "thread"),
        plural(ls.pages_read as usize, "page"),
        mb(ls.bytes_read),
        mb(ls.bytes_read) / ls.read_seconds.max(1e-9),
        plural(last_snapshot.pages_resident, "page"),
        mb(last_snapshot.resident_bytes()),
        mb(streamer.capacity_bytes()),
        match filled_at {
            Some(s) => format!("loading finished after {s:.2} s"),
            None => format!("{} pending", plural(streamer.pending(), "load")),
        }
    );
    if a.json {
        let j = serde_json::json!({
            "summary": true, "input": path, "algo": algo.name(), "beam": targets.beam,
            "width": a.width, "height": a.height,
            "threads": threads, "frames": n, "best_ms": best, "median_ms": median,
            "mrays_per_s": rays / median / 1e3, "hit_pixels": frame.hit_pixels(),
            "resident_bytes": last_snapshot.resident_bytes(), "pages_resident": last_snapshot.pages_resident,
            "budget_bytes": streamer.capacity_bytes(), "pending_loads": streamer.pending(),
            "pages_read": ls.pages_read, "bytes_read": ls.bytes_read, "read_seconds": ls.read_seconds,
            "load_mb_per_s": mb(ls.bytes_read) / ls.read_seconds.max(1e-9),
            "pages_per_s": ls.pages_read as f64 / ls.read_seconds.max(1e-9),
            "loaded_after_s": filled_at, "damaged_pages": ls.damaged_pages, "disk_bytes": disk,
            "target_depth": last_snapshot.target_depth, "jump_loaded_after_s": jump_loaded,
            "jump_resident_after_s": jump_resident,
            "peak_rss_bytes": svocast::util::mem::peak_rss_bytes(),
        });
        println!("{j}");
    }
    Ok(())
}
