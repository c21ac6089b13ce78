//! The thesis's Table 5.1 (section 5.3) for this machine: disk and run-time
//! memory of octree models and the frame rate of every traversal at the
//! resolutions asked for (`svocast bench` uses 1024×768 and 1280×720).
//!
//! The thesis compared its traversal with the Laine–Karras one on a surface
//! model (RHINO) and HAIRBALL, both at 9 levels; `svocast bench` uses the bundled
//! bunny and the generated hairball. Every traversal in [`Algo::ALL`] is timed,
//! so a new one appears in the table without changes here. Every model is read
//! through the page store, as in the thesis's comparison.

#[cfg(feature = "chart")]
pub mod chart;

use crate::octree::Octree;
use crate::render::{time_frames, trace_frame, warm_up, Camera, Frame, Targets};
use crate::store::{file, Loader, SvoError};
use crate::traverse::{Algo, Leaf};
use crate::util::stats;

/// One model: its memory figures and the page store the frames render from.
pub struct Model {
    pub name: String,
    pub tree: Octree,
    pub disk_bytes: u64,
    pub loader: Loader,
}

impl Model {
    /// Writes `tree`'s `.svo` to a scratch file in the system's temporary
    /// directory, loads it whole through the page store and removes the file.
    pub fn virtualize(name: String, tree: Octree) -> Result<Model, SvoError> {
        static NEXT: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
        let tag = NEXT.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        let path = std::env::temp_dir().join(format!("svocast-bench-{}-{tag}.svo", std::process::id()));
        let result = file::write(&tree, &path, file::DEFAULT_PAGE_SIZE)
            .and_then(|bytes| Ok((bytes, Loader::open_full(&path)?)));
        let _ = std::fs::remove_file(&path);
        let (disk_bytes, loader) = result?;
        Ok(Model { name, tree, disk_bytes, loader })
    }
}

/// One timed (model, traversal, resolution).
#[derive(Clone, Debug, serde::Serialize)]
pub struct Record {
    pub model: String,
    pub algo: &'static str,
    /// The leaf shape (`--leaf`).
    pub leaf: &'static str,
    /// Whether primary rays started at the beam pass's distances (`--no-beam`).
    pub beam: bool,
    pub width: u32,
    pub height: u32,
    pub fps: f64,
    pub mrays_per_s: f64,
    pub median_ms: f64,
    pub frame_ms: Vec<f64>,
    pub disk_bytes: u64,
    pub runtime_bytes: u64,
    pub nodes: u64,
    pub threads: usize,
    pub levels: u32,
    pub frames: usize,
    /// The warm-up before the timed frames ([`Timing::warmup_s`]) and the
    /// frames it took.
    pub warmup_s: f64,
    pub warmup_frames: usize,
    pub cpu: String,
}

/// How [`measure`] times each figure: `frames` timed frames (the median is
/// the figure), after one untimed frame and then untimed ones until
/// `warmup_s` seconds have passed ([`crate::render::WARM_UP_S`]).
#[derive(Clone, Copy, Debug)]
pub struct Timing {
    pub frames: usize,
    pub warmup_s: f64,
}

/// The CPU's model name as /proc/cpuinfo gives it.
pub fn cpu_name() -> String {
    std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("model name"))
                .and_then(|l| l.split_once(':'))
                .map(|(_, v)| v.trim().to_string())
        })
        .unwrap_or_else(|| "unknown CPU".into())
}

/// What [`measure`] is about to time, for a progress display.
#[derive(Clone, Copy, Debug)]
pub struct Step<'a> {
    /// Records done so far, of `total`.
    pub done: usize,
    pub total: usize,
    pub model: &'a str,
    pub algo: Algo,
    pub width: u32,
    pub height: u32,
}

/// Times every traversal on every model at every resolution from the framed
/// view ([`Camera::framing`], the Embree harness's, so that figures stay
/// comparable with earlier ones and with Embree): `frames` frames after a
/// warm-up one, each record giving the median. Runs on the
/// current rayon pool, whose size the caller gives as `threads`; `progress`
/// hears of each record before it is timed, and once more when all are done.
/// Leaves are hit as `leaf`; `beam` turns the beam pass on ([`Targets::beam`]).
pub fn measure(
    models: &[Model],
    resolutions: &[(u32, u32)],
    timing: Timing,
    threads: usize,
    leaf: Leaf,
    beam: bool,
    mut progress: impl FnMut(Step),
) -> Vec<Record> {
    let cpu = cpu_name();
    let mut records = Vec::new();
    let mut frame = Frame::default();
    let total = models.len() * Algo::ALL.len() * resolutions.len();
    for m in models {
        let snapshot = m.loader.snapshot();
        for &algo in Algo::ALL {
            for &(w, h) in resolutions {
                let done = records.len();
                progress(Step { done, total, model: &m.name, algo, width: w, height: h });
                let camera = Camera::framing(&m.tree.root, w, h);
                let (stop, targets) = (m.tree.levels, Targets { leaf, beam, ..Targets::default() });
                // One untimed frame always (the warm-up before there was a
                // warm-up time), then the warm-up.
                let mut untimed = || trace_frame(algo, &*snapshot, &camera, stop, targets, &mut frame);
                untimed();
                let warmup_frames = 1 + warm_up(timing.warmup_s, untimed);
                let ms = time_frames(algo, &*snapshot, &camera, stop, targets, &mut frame, timing.frames);
                let median = stats::median(&ms);
                let rays = (w as f64) * (h as f64);
                records.push(Record {
                    model: m.name.clone(),
                    algo: algo.name(),
                    leaf: leaf.name(),
                    beam,
                    width: w,
                    height: h,
                    fps: 1e3 / median,
                    mrays_per_s: rays / median / 1e3,
                    median_ms: median,
                    frame_ms: ms,
                    disk_bytes: m.disk_bytes,
                    runtime_bytes: m.loader.resident_bytes(),
                    nodes: m.tree.node_count(),
                    threads,
                    levels: m.tree.levels,
                    frames: timing.frames,
                    warmup_s: timing.warmup_s,
                    warmup_frames,
                    cpu: cpu.clone(),
                });
            }
        }
    }
    if let (Some(m), Some(&(width, height))) = (models.last(), resolutions.last()) {
        progress(Step {
            done: total,
            total,
            model: &m.name,
            algo: Algo::ALL[Algo::ALL.len() - 1],
            width,
            height,
        });
    }
    records
}

/// The records as the thesis's table: models in columns, memory and frame
/// rates in rows.
pub fn table(models: &[Model], records: &[Record], resolutions: &[(u32, u32)]) -> String {
    let (threads, frames, warmup) =
        records.first().map_or((0, 0, 0.0), |r| (r.threads, r.frames, r.warmup_s));
    let cpu = records.first().map_or_else(cpu_name, |r| r.cpu.clone());
    let mb = |b: u64| format!("{:.2} MB", b as f64 / 1e6);
    let mut rows: Vec<(String, Vec<String>)> = vec![
        ("disk memory size".into(), models.iter().map(|m| mb(m.disk_bytes)).collect()),
        ("run-time memory size".into(), models.iter().map(|m| mb(m.loader.resident_bytes())).collect()),
    ];
    for &(w, h) in resolutions {
        for &algo in Algo::ALL {
            let cells = models
                .iter()
                .map(|m| {
                    records
                        .iter()
                        .find(|r| r.model == m.name && r.algo == algo.name() && (r.width, r.height) == (w, h))
                        .map_or_else(String::new, |r| {
                            format!("{:.1} FPS ({:.1} Mrays/s)", r.fps, r.mrays_per_s)
                        })
                })
                .collect();
            rows.push((format!("frames/sec, {}, {w}x{h}", algo.name()), cells));
        }
    }
    let head: Vec<String> = models.iter().map(|m| m.name.to_uppercase()).collect();
    let w0 = rows.iter().map(|r| r.0.chars().count()).max().unwrap_or(0).max("OCTREE MODEL".len());
    let wc: Vec<usize> = (0..models.len())
        .map(|i| {
            rows.iter().map(|r| r.1[i].chars().count()).chain([head[i].chars().count()]).max().unwrap_or(0)
        })
        .collect();
    let levels: Vec<String> = models.iter().map(|m| m.tree.levels.to_string()).collect();
    let mut out = format!(
        "Table 5.1: benchmark table for our octree models ({} levels; {threads} threads, {cpu}; median of {frames} frames after a warm-up of {warmup} s)\n",
        levels.join("/")
    );
    let line = |label: &str, cells: &[String]| {
        let mut s = format!("{label:<w0$}");
        for (c, w) in cells.iter().zip(&wc) {
            s.push_str(&format!("  {c:>w$}"));
        }
        s.push('\n');
        s
    };
    out.push_str(&line("OCTREE MODEL", &head));
    for (label, cells) in &rows {
        out.push_str(&line(label, cells));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn progress_hears_of_every_record_in_order() {
        let mesh = crate::mesh::Mesh::bundled();
        let opts = crate::voxelize::Options { levels: 4, method: Default::default(), progress: None };
        let tree = Octree::from_mesh(&mesh, &opts).unwrap();
        let models = [Model::virtualize("bunny".into(), tree).unwrap()];
        let resolutions = [(16, 12), (8, 6)];
        let mut steps = Vec::new();
        let records =
            measure(&models, &resolutions, Timing { frames: 1, warmup_s: 0.0 }, 1, Leaf::Cube, true, |s| {
                steps.push((s.done, s.total, s.algo, s.width))
            });
        let total = Algo::ALL.len() * resolutions.len();
        assert_eq!(records.len(), total);
        assert_eq!(steps.len(), total + 1, "one step per record and one at the end");
        for (i, &(done, t, algo, width)) in steps[..total].iter().enumerate() {
            assert_eq!((done, t), (i, total));
            assert_eq!(
                (algo.name(), width),
                (records[i].algo, records[i].width),
                "announced before it is timed"
            );
        }
        assert_eq!(steps[total].0, total);
    }
}
