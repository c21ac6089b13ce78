//! The window loop: input → trace → shade → present, on the main thread, with
//! the tracing and shading spread over rayon's global pool.

use super::controls::{help_text, Action, Controls};
use super::scene::{Scene, StreamingStats};
use super::script::Command;
use super::ViewerError;
use crate::octree::NodeStore;
use crate::render::{
    model_bounds, output, shade, trace_frame, Camera, Frame, Shading, Targets, View, DEFAULT_FOV,
};
use crate::scene::effects::{shade_scene, trace_scene, EffectBuffers, FrameSpec, Lighting, Pass, SceneView};
use crate::traverse::{Algo, Leaf};
use crate::util::stats;
use glam::Vec3;
use minifb::{InputCallback, Key, MouseButton, MouseMode, Window, WindowOptions};
use rayon::prelude::*;
use std::cell::RefCell;
use std::collections::VecDeque;
use std::fmt::Write as _;
use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::rc::Rc;
use std::time::{Duration, Instant};

/// How the viewer starts.
#[derive(Clone, Debug)]
pub struct Options {
    pub width: u32,
    pub height: u32,
    /// Shown in the title bar.
    pub name: String,
    /// Where the view starts (its eye, target, up and field of view; the
    /// window's size is `width`×`height`); without it, [`Camera::fit`] of the
    /// model with up +Y and a 40° field of view, `svocast render`'s default.
    pub camera: Option<Camera>,
    /// A fixed stop depth to start with (automatic LOD off).
    pub stop_depth: Option<u32>,
    pub algo: Option<Algo>,
    /// What a ray hits in a leaf.
    pub leaf: Leaf,
    /// The automatic level of detail's factor on the pixel footprint
    /// ([`Targets::lod`]; 1: a node no larger than its pixel).
    pub lod: f32,
    pub script: Option<Vec<Command>>,
    /// A CSV file to log every frame to: one row per frame, written and
    /// flushed as the frame ends, so the log holds every frame drawn however
    /// the viewer ends (killed too). Columns: `frame`, `t_s` (when the frame
    /// began, seconds since the first), `frame_ms`, then the frame's phases,
    /// which add up to it: `input_ms` (window events, keys, movement),
    /// `snapshot_ms` (taking the scene's snapshot: for a streamed .svo, the
    /// loader's latest page table), `trace_ms`, `shade_ms`, `lod_ms` (the
    /// nearest hit for automatic level of detail), `handoff_ms` (the request to
    /// the loader, its figures, releasing the snapshot), `present_ms`,
    /// `pace_ms` (sleeping to `min_frame`), `script_ms` (the title bar and the
    /// script's commands); `stop_depth`, `algo`, `view`; when streaming
    /// `resident_bytes` (node data in the page store), `budget_bytes` (what
    /// the page pools hold at most) and `pending_loads`; and `rss_bytes`, the
    /// process's resident set (Linux). A figure not known is left empty.
    pub frame_log: Option<PathBuf>,
    /// Move as if every frame took this many seconds, so that a scripted
    /// fly-through takes the same path at any frame rate.
    pub fixed_step: Option<f32>,
    /// Make every frame take at least this long (for tests of input that
    /// arrives while a frame is being drawn).
    pub min_frame: Option<Duration>,
    /// A scene's lights and ambient occlusion (`view --scene`): each frame
    /// runs their passes (keys I and O turn shadows and AO off and on) and
    /// the title shows each pass's milliseconds.
    pub lighting: Option<Lighting>,
    /// The colour of pixels that hit nothing [default: the plain render's].
    pub background: Option<[u8; 3]>,
}

/// Key presses in the order the window saw them, however short. minifb calls
/// [`InputCallback::set_key_state`] for every press and release as it reads
/// the window's events, where `get_keys_pressed` compares the key states of
/// two frames and so misses a press released before the next frame.
#[derive(Default)]
struct KeyEvents {
    presses: VecDeque<Key>,
    down: Vec<Key>,
}

/// The window's end of [`KeyEvents`]: the window owns its callback, the loop
/// drains the same queue.
struct KeyTap(Rc<RefCell<KeyEvents>>);

impl InputCallback for KeyTap {
    fn add_char(&mut self, _: u32) {}
    fn set_key_state(&mut self, key: Key, down: bool) {
        let mut e = self.0.borrow_mut();
        let was_down = e.down.contains(&key);
        if down && !was_down {
            e.presses.push_back(key);
            e.down.push(key);
        } else if !down {
            e.down.retain(|&k| k != key);
        }
        // A press of a key already down is X's auto-repeat (minifb asks for
        // detectable auto-repeat, which sends presses without releases): one
        // physical press takes effect once.
    }
}

/// A frame step longer than this (a stall, a dragged window) moves the camera as
/// if it took this long, so the view never jumps across the model.
const MAX_STEP: f32 = 0.1;
const TITLE_EVERY: Duration = Duration::from_millis(250);

/// Opens the window and runs the loop until Esc, the window closing, or the
/// end of the script.
pub fn run<S: Scene>(scene: &S, opts: Options) -> Result<(), ViewerError> {
    let (w, h) = (opts.width, opts.height);
    // Before the window opens, so that a bad path fails first.
    let mut log = FrameLog::create(opts.frame_log.as_deref())?;
    let mut window =
        Window::new("svocast", w as usize, h as usize, WindowOptions::default()).map_err(|source| {
            ViewerError::Window {
                width: w,
                height: h,
                display: std::env::var("DISPLAY").unwrap_or_default(),
                source,
            }
        })?;
    // Frames are paced by rendering, not by minifb's default 250 Hz sleep.
    window.set_target_fps(0);
    let keys = Rc::new(RefCell::new(KeyEvents::default()));
    window.set_input_callback(Box::new(KeyTap(keys.clone())));

    let first = scene.snapshot();
    let start = match opts.camera {
        Some(c) => Camera::new(c.eye, c.target, c.up, c.fov_deg, w, h),
        None => Camera::fit(&model_bounds(&*first), Vec3::Y, DEFAULT_FOV, w, h),
    };
    let mut ctl = Controls::new(first.root_cube(), first.levels(), &start);
    drop(first);
    ctl.lod = opts.lod;
    if let Some(d) = opts.stop_depth {
        ctl.auto_lod = false;
        ctl.stop_depth = d.clamp(1, ctl.levels.max(1));
    }
    if let Some(a) = opts.algo {
        ctl.algo = a;
    }
    let mut shading = Shading::default();
    if let Some(bg) = opts.background {
        shading.background = bg;
    }
    let mut buffers = EffectBuffers::default();
    let mut pixels = vec![crate::render::pack(shading.background); (w * h) as usize];
    let mut frame = Frame::default();
    let mut script = opts.script.map(Script::new);
    let mut mouse: Option<(f32, f32)> = None;
    let mut last = Instant::now();
    let mut title = Title::default();
    eprintln!(
        "svocast view: {} at {w}x{h}, {}; press H for the controls",
        opts.name,
        crate::util::plural(rayon::current_num_threads(), "thread")
    );

    let began = Instant::now();
    let outcome = 'frames: loop {
        if !window.is_open() {
            break 'frames Ok(());
        }
        let t0 = Instant::now();
        let dt = opts.fixed_step.unwrap_or_else(|| (t0 - last).as_secs_f32().min(MAX_STEP));
        last = t0;

        let pressed: Vec<Key> = keys.borrow_mut().presses.drain(..).collect();
        for &key in &pressed {
            match handle_key(&mut ctl, key, &pixels, w, h) {
                Ok(true) => break 'frames Ok(()),
                Ok(false) => {}
                Err(e) => break 'frames Err(e),
            }
        }
        // A key pressed and released since the last frame still moves the
        // camera for this one, as a scripted `key` does.
        let mut held = window.get_keys();
        let tapped: Vec<Key> = pressed.iter().copied().filter(|k| !held.contains(k)).collect();
        held.extend(tapped);
        if let Some(s) = &script {
            held.extend(s.held());
        }
        let drag = if window.get_mouse_down(MouseButton::Left) {
            let pos = window.get_mouse_pos(MouseMode::Pass);
            let d = match (mouse, pos) {
                (Some(a), Some(b)) => (b.0 - a.0, b.1 - a.1),
                _ => (0.0, 0.0),
            };
            mouse = pos;
            d
        } else {
            mouse = None;
            (0.0, 0.0)
        };
        ctl.step(&held, dt, drag, h);

        // Depth is traced only when something reads it.
        let targets = Targets {
            depth: ctl.auto_lod || ctl.view.needs_depth(),
            cost: ctl.view.needs_cost(),
            leaf: opts.leaf,
            lod: if ctl.auto_lod { ctl.lod } else { 0.0 },
            ..Targets::default()
        };
        let t_snapshot = Instant::now();
        let store = scene.snapshot();
        let camera = ctl.camera(w, h);
        let (stop, algo) = (ctl.stop_depth, ctl.algo);
        let t_trace = Instant::now();
        let sh = Shading { view: ctl.view, ..shading };
        let t_shade;
        match &opts.lighting {
            None => {
                trace_frame(algo, &*store, &camera, stop, targets, &mut frame);
                t_shade = Instant::now();
                shade(&*store, &camera, &frame, &sh, &mut pixels);
            }
            Some(l) => {
                // The effects the keys leave on.
                let mut lighting = l.clone();
                if !ctl.shadows {
                    lighting.lights.iter_mut().for_each(|l| l.shadows = false);
                }
                if !ctl.ao {
                    lighting.ambient_occlusion = None;
                }
                let spec =
                    FrameSpec { algo, camera: &camera, stop_depth: stop, lighting: &lighting, targets };
                title.passes = trace_scene(&*store, &spec, &mut frame, &mut buffers);
                t_shade = Instant::now();
                let view = SceneView::Render(ctl.view);
                title.passes.push(shade_scene(&*store, &spec, &frame, &buffers, view, &sh, &mut pixels));
            }
        }
        let t_lod = Instant::now();
        if targets.depth {
            ctl.update_lod(&camera, nearest_hit(&frame));
        }
        let t_handoff = Instant::now();
        scene.after_frame(&camera, ctl.stop_depth);
        let streaming = scene.streaming();
        drop(store);
        let t_present = Instant::now();
        if let Err(e) = window.update_with_buffer(&pixels, w as usize, h as usize) {
            break 'frames Err(ViewerError::Present(e));
        }
        let t_pace = Instant::now();
        if let Some(min) = opts.min_frame {
            std::thread::sleep(min.saturating_sub(t0.elapsed()));
        }
        let t_script = Instant::now();
        title.frame(t_script, ms(t_shade - t_trace));
        if t_script.duration_since(title.shown) >= TITLE_EVERY || log.frames == 0 {
            window.set_title(&title.text(&opts.name, &ctl, w * h, &streaming));
            title.shown = t_script;
        }
        let go_on = match &mut script {
            Some(s) => s.after_frame(&mut ctl, &pixels, w, h),
            None => Ok(true),
        };
        let t_end = Instant::now();
        let rec = FrameRecord {
            at_s: (t0 - began).as_secs_f64(),
            total_ms: ms(t_end - t0),
            input_ms: ms(t_snapshot - t0),
            snapshot_ms: ms(t_trace - t_snapshot),
            trace_ms: ms(t_shade - t_trace),
            shade_ms: ms(t_lod - t_shade),
            lod_ms: ms(t_handoff - t_lod),
            handoff_ms: ms(t_present - t_handoff),
            present_ms: ms(t_pace - t_present),
            pace_ms: ms(t_script - t_pace),
            script_ms: ms(t_end - t_script),
            stop_depth: stop,
            algo,
            view: sh.view,
            streaming,
        };
        if let Err(e) = log.frame(&rec) {
            break 'frames Err(e);
        }
        match go_on {
            Ok(true) => {}
            Ok(false) => break 'frames Ok(()),
            Err(e) => break 'frames Err(e),
        }
    };
    log.finish(w, h);
    outcome
}

fn ms(d: Duration) -> f64 {
    d.as_secs_f64() * 1e3
}

/// One key press, from the window or a script. Returns whether to quit.
fn handle_key(ctl: &mut Controls, key: Key, pixels: &[u32], w: u32, h: u32) -> Result<bool, ViewerError> {
    let before = status(ctl);
    match ctl.press(key) {
        Some(Action::Quit) => return Ok(true),
        Some(Action::Help) => print!("{}", help_text()),
        Some(Action::Screenshot) => {
            let path = next_shot_name();
            write_png(&path, w, h, pixels)?;
            eprintln!("saved {}", path.display());
        }
        None => {}
    }
    let after = status(ctl);
    if after != before {
        eprintln!("view: {after}");
    }
    Ok(false)
}

/// Stop depth, algorithm and view, as the title bar and the key log show them.
fn status(ctl: &Controls) -> String {
    format!(
        "depth {}/{}{} | {} | {}",
        ctl.stop_depth,
        ctl.levels,
        if ctl.auto_lod { " auto" } else { "" },
        ctl.algo.name(),
        view_name(ctl.view)
    )
}

pub fn view_name(v: View) -> &'static str {
    match v {
        View::Shaded => "shaded",
        View::Normals => "normals",
        View::DepthNear => "depth near",
        View::DepthFar => "depth far",
        View::NodeIndex => "node index",
        View::Cost => "cost",
    }
}

fn nearest_hit(frame: &Frame) -> Option<f32> {
    let z = frame.depth.par_iter().copied().filter(|d| d.is_finite()).reduce(|| f32::INFINITY, f32::min);
    z.is_finite().then_some(z)
}

/// The first free `svocast-shot-NNN.png` in the current directory.
fn next_shot_name() -> PathBuf {
    (0u32..)
        .map(|i| PathBuf::from(format!("svocast-shot-{i:03}.png")))
        .find(|p| !p.exists())
        .expect("some number is free")
}

fn write_png(path: &Path, w: u32, h: u32, pixels: &[u32]) -> Result<(), ViewerError> {
    output::write_image(path, w, h, pixels).map_err(ViewerError::Screenshot)
}

/// A running script: commands run between frames until one asks for frames.
struct Script {
    commands: std::vec::IntoIter<Command>,
    frames_left: u32,
    /// Keys held down by the script, with the frames they stay down for.
    holds: Vec<(Key, u32)>,
}

impl Script {
    fn new(commands: Vec<Command>) -> Script {
        Script { commands: commands.into_iter(), frames_left: 0, holds: Vec::new() }
    }

    fn held(&self) -> impl Iterator<Item = Key> + '_ {
        self.holds.iter().map(|&(k, _)| k)
    }

    /// Called after each presented frame; returns whether to keep running.
    fn after_frame(
        &mut self,
        ctl: &mut Controls,
        pixels: &[u32],
        w: u32,
        h: u32,
    ) -> Result<bool, ViewerError> {
        for hold in &mut self.holds {
            hold.1 -= 1;
        }
        self.holds.retain(|&(_, n)| n > 0);
        self.frames_left = self.frames_left.saturating_sub(1);
        while self.frames_left == 0 {
            let Some(cmd) = self.commands.next() else { return Ok(false) };
            match cmd {
                Command::Frames(n) => self.frames_left = n,
                // A press, then held through the next frame like a tapped key.
                Command::Key(k) => {
                    if handle_key(ctl, k, pixels, w, h)? {
                        return Ok(false);
                    }
                    self.holds.push((k, 1));
                }
                Command::Hold(keys, n) => {
                    for k in keys {
                        if handle_key(ctl, k, pixels, w, h)? {
                            return Ok(false);
                        }
                        if n > 0 {
                            self.holds.push((k, n));
                        }
                    }
                    self.frames_left = n;
                }
                Command::Screenshot(p) => {
                    write_png(&p, w, h, pixels)?;
                    eprintln!("saved {}", p.display());
                }
                Command::Camera { eye, target } => ctl.look_at(eye, target),
                Command::Quit => return Ok(false),
            }
        }
        Ok(true)
    }
}

/// One frame's timings, each phase of the loop in turn; they add up to
/// `total_ms`.
#[derive(Clone, Copy, Debug)]
struct FrameRecord {
    /// When the frame began, in seconds since the loop started.
    at_s: f64,
    total_ms: f64,
    /// Window events, keys, camera movement.
    input_ms: f64,
    /// Taking the scene's snapshot (for a streamed .svo, the loader's latest
    /// published page table).
    snapshot_ms: f64,
    trace_ms: f64,
    shade_ms: f64,
    /// The nearest hit for automatic level of detail.
    lod_ms: f64,
    /// Handing the view to the loader, reading its figures, releasing the
    /// snapshot.
    handoff_ms: f64,
    /// Showing the frame in the window.
    present_ms: f64,
    /// Sleeping to `--min-frame-ms`.
    pace_ms: f64,
    /// The title bar and the script's commands after the frame.
    script_ms: f64,
    stop_depth: u32,
    algo: Algo,
    view: View,
    streaming: StreamingStats,
}

/// The frame log (see [`Options::frame_log`]) and the summary printed at exit.
#[derive(Default)]
struct FrameLog {
    out: Option<(PathBuf, std::io::BufWriter<std::fs::File>)>,
    /// Frames logged.
    frames: usize,
    /// Frame and trace times but the first frame's, for the summary at exit,
    /// in fixed memory: keeping every frame's (16 bytes a frame) made the RSS
    /// climb through the whole 10-minute soak of issue 15 point 5.
    total: stats::Histogram,
    trace: stats::Histogram,
}

const FRAME_LOG_HEADER: &str = "frame,t_s,frame_ms,input_ms,snapshot_ms,trace_ms,shade_ms,lod_ms,handoff_ms,\
                                present_ms,pace_ms,script_ms,stop_depth,algo,view,resident_bytes,\
                                budget_bytes,pending_loads,rss_bytes";

impl FrameLog {
    fn create(path: Option<&Path>) -> Result<FrameLog, ViewerError> {
        let mut log = FrameLog::default();
        if let Some(p) = path {
            let err = |source| ViewerError::FrameLog { path: p.to_path_buf(), source };
            let mut out = std::io::BufWriter::new(std::fs::File::create(p).map_err(err)?);
            writeln!(out, "{FRAME_LOG_HEADER}").and_then(|_| out.flush()).map_err(err)?;
            log.out = Some((p.to_path_buf(), out));
        }
        Ok(log)
    }

    fn frame(&mut self, f: &FrameRecord) -> Result<(), ViewerError> {
        let i = self.frames;
        self.frames += 1;
        // The first frame maps the window and warms caches; it is left out.
        if i > 0 {
            self.total.add(f.total_ms);
            self.trace.add(f.trace_ms);
        }
        let Some((path, out)) = &mut self.out else { return Ok(()) };
        let row = frame_row(i, f, crate::util::mem::rss_bytes());
        writeln!(out, "{row}")
            .and_then(|_| out.flush())
            .map_err(|source| ViewerError::FrameLog { path: path.clone(), source })
    }

    /// Prints a summary to stderr.
    fn finish(&self, w: u32, h: u32) {
        let (total, trace) = (&self.total, &self.trace);
        if total.count() == 0 {
            return;
        }
        let (med, trace_med) = (total.quantile(0.5), trace.quantile(0.5));
        eprintln!(
            "svocast view: {} frames at {w}x{h} (first left out): frame median {med:.2} ms, p90 {:.2} ms, max {:.2} ms, {:.1} fps; trace median {:.2} ms, {:.1} Mrays/s",
            total.count(),
            total.quantile(0.9),
            total.max(),
            1e3 / med,
            trace_med,
            (w * h) as f64 / trace_med / 1e3
        );
    }
}

/// One frame's row of the frame log (no line end).
fn frame_row(i: usize, f: &FrameRecord, rss: Option<u64>) -> String {
    let opt = |v: Option<u64>| v.map(|v| v.to_string()).unwrap_or_default();
    let mut row = format!("{i},{:.6}", f.at_s);
    for v in [
        f.total_ms,
        f.input_ms,
        f.snapshot_ms,
        f.trace_ms,
        f.shade_ms,
        f.lod_ms,
        f.handoff_ms,
        f.present_ms,
        f.pace_ms,
        f.script_ms,
    ] {
        let _ = write!(row, ",{v:.3}");
    }
    let s = &f.streaming;
    let _ = write!(
        row,
        ",{},{},{},{},{},{},{}",
        f.stop_depth,
        f.algo.name(),
        view_name(f.view),
        opt(s.resident_bytes),
        opt(s.budget_bytes),
        opt(s.pending_loads),
        opt(rss)
    );
    row
}

/// Frame rate over the last half second, for the title bar.
struct Title {
    recent: std::collections::VecDeque<(Instant, f64)>,
    shown: Instant,
    /// The last frame's passes, with a scene.
    passes: Vec<Pass>,
}

impl Default for Title {
    fn default() -> Self {
        Title { recent: Default::default(), shown: Instant::now(), passes: Vec::new() }
    }
}

impl Title {
    fn frame(&mut self, at: Instant, trace_ms: f64) {
        self.recent.push_back((at, trace_ms));
        while self.recent.len() > 2
            && at.duration_since(self.recent.front().expect("non-empty").0) > Duration::from_millis(500)
        {
            self.recent.pop_front();
        }
    }

    fn text(&self, name: &str, ctl: &Controls, rays: u32, streaming: &StreamingStats) -> String {
        let n = self.recent.len();
        let fps = match (self.recent.front(), self.recent.back()) {
            (Some(a), Some(b)) if n > 1 => (n - 1) as f64 / b.0.duration_since(a.0).as_secs_f64().max(1e-9),
            _ => 0.0,
        };
        let trace_ms = self.recent.iter().map(|r| r.1).sum::<f64>() / n.max(1) as f64;
        let mut t = format!(
            "svocast | {name} | {fps:.1} fps | {:.1} Mrays/s | {}",
            rays as f64 / trace_ms / 1e3,
            status(ctl)
        );
        t.push_str(&streaming_text(streaming));
        if !self.passes.is_empty() {
            let p: Vec<String> = self.passes.iter().map(|p| format!("{} {:.1}", p.name, p.ms)).collect();
            let _ = write!(t, " | {} ms", p.join(" "));
        }
        t
    }
}

/// The streaming store's figures, only those it reports.
fn streaming_text(s: &StreamingStats) -> String {
    let mut t = String::new();
    if let Some(b) = s.resident_bytes {
        let _ = write!(t, " | resident {:.1} MB", b as f64 / 1e6);
    }
    if let Some(p) = s.pending_loads {
        let _ = write!(t, " | {p} loads pending");
    }
    t
}

/// Refuses early, before any loading, when there is no display to open.
pub fn check_display() -> Result<(), ViewerError> {
    let set = |v: &str| std::env::var_os(v).is_some_and(|s| !s.is_empty());
    if !set("DISPLAY") {
        return Err(ViewerError::NoDisplay(if set("WAYLAND_DISPLAY") {
            "the window needs an X11 display (DISPLAY is unset; under Wayland, XWayland provides one)"
        } else {
            "there is no display to open the window on (DISPLAY and WAYLAND_DISPLAY are unset)"
        }));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn streaming_figures_show_only_when_present() {
        assert_eq!(streaming_text(&StreamingStats::default()), "");
        let s =
            StreamingStats { resident_bytes: Some(12_500_000), pending_loads: Some(3), ..Default::default() };
        assert_eq!(streaming_text(&s), " | resident 12.5 MB | 3 loads pending");
    }

    fn a_record() -> FrameRecord {
        FrameRecord {
            at_s: 1.5,
            total_ms: 10.0,
            input_ms: 0.1,
            snapshot_ms: 0.2,
            trace_ms: 6.0,
            shade_ms: 2.0,
            lod_ms: 0.3,
            handoff_ms: 0.4,
            present_ms: 0.5,
            pace_ms: 0.25,
            script_ms: 0.25,
            stop_depth: 9,
            algo: Algo::Scalar,
            view: View::DepthNear,
            streaming: StreamingStats {
                resident_bytes: Some(100),
                budget_bytes: Some(200),
                pending_loads: Some(3),
            },
        }
    }

    #[test]
    fn a_frame_log_row_has_every_column() {
        let f = a_record();
        let row = frame_row(7, &f, Some(4096));
        assert_eq!(
            row,
            "7,1.500000,10.000,0.100,0.200,6.000,2.000,0.300,0.400,0.500,0.250,0.250,9,scalar,depth near,100,200,3,4096"
        );
        assert_eq!(row.split(',').count(), FRAME_LOG_HEADER.split(',').count());
        let plain = frame_row(0, &FrameRecord { streaming: StreamingStats::default(), ..f }, None);
        assert!(plain.ends_with(",depth near,,,,"), "{plain}");
    }

    /// The summary keeps histograms (fixed memory: see `stats::Histogram`'s
    /// test), not every frame's times as it once did (16 bytes a frame, a slow
    /// RSS growth in a long run), and still counts and ranks every frame but
    /// the first.
    #[test]
    fn the_summary_ranks_every_frame_but_the_first() {
        let mut log = FrameLog::create(None).unwrap();
        let f = |ms: f64| FrameRecord { total_ms: ms, trace_ms: ms / 2.0, ..a_record() };
        log.frame(&f(1000.0)).unwrap();
        for i in 0..300_000 {
            log.frame(&f(10.0 + (i % 100) as f64)).unwrap();
        }
        assert_eq!((log.frames, log.total.count()), (300_001, 300_000));
        assert_eq!(log.total.max(), 109.0, "the first frame is left out");
        assert!((log.total.quantile(0.5) / 59.0 - 1.0).abs() < 1e-3);
        assert!((log.trace.quantile(0.9) / 49.5 - 1.0).abs() < 1e-3);
    }
}
