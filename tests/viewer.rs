//! `svocast view` under a virtual X server: a script drives the real window and
//! its screenshots show what was drawn. Needs the `Xvfb` binary (package xvfb);
//! without it these tests fail rather than pass unseen.

use std::collections::HashSet;
use std::io::{BufRead, BufReader};
use std::path::Path;
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

/// A private Xvfb, killed when dropped (also when a test fails).
struct Xvfb {
    child: Child,
    display: String,
}

impl Xvfb {
    fn start() -> Xvfb {
        // -displayfd makes Xvfb pick a free display number itself and report it,
        // so concurrent test runs cannot collide.
        let mut child = match Command::new("Xvfb")
            .args(["-displayfd", "1", "-screen", "0", "1280x1024x24", "-nolisten", "tcp"])
            .stdout(Stdio::piped())
            .stderr(Stdio::null())
            .spawn()
        {
            Ok(c) => c,
            Err(e) => panic!(
                "cannot run Xvfb ({e}): the viewer tests need a virtual X server; install it with \
                 `apt-get install -y xvfb`"
            ),
        };
        let (tx, rx) = std::sync::mpsc::channel();
        let out = child.stdout.take().expect("piped");
        std::thread::spawn(move || {
            let mut line = String::new();
            let _ = BufReader::new(out).read_line(&mut line);
            let _ = tx.send(line);
        });
        let line = match rx.recv_timeout(Duration::from_secs(20)) {
            Ok(l) if !l.trim().is_empty() => l,
            _ => {
                let _ = child.kill();
                panic!("Xvfb did not report a display number within 20 s");
            }
        };
        Xvfb { child, display: format!(":{}", line.trim()) }
    }
}

impl Drop for Xvfb {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

fn view(display: Option<&str>, dir: &Path, args: &[&str]) -> Output {
    let mut c = Command::new(env!("CARGO_BIN_EXE_svocast"));
    c.arg("view").args(args).current_dir(dir).env_remove("WAYLAND_DISPLAY").stdin(Stdio::null());
    match display {
        Some(d) => c.env("DISPLAY", d),
        None => c.env_remove("DISPLAY"),
    };
    let mut child = c.stdout(Stdio::piped()).stderr(Stdio::piped()).spawn().expect("runs");
    // A viewer that never quits would hang the suite; give it a generous bound.
    let start = Instant::now();
    while child.try_wait().expect("waits").is_none() {
        if start.elapsed() > Duration::from_secs(120) {
            let _ = child.kill();
            panic!("svocast view did not exit within 120 s");
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    child.wait_with_output().expect("output")
}

fn rgb(path: &Path) -> image::RgbImage {
    image::open(path).unwrap_or_else(|e| panic!("{}: {e}", path.display())).to_rgb8()
}

fn distinct_colours(img: &image::RgbImage) -> usize {
    img.pixels().map(|p| p.0).collect::<HashSet<_>>().len()
}

/// Of horizontally adjacent pixel pairs on the model, the fraction with equal
/// colours: big flat-shaded nodes make long runs.
fn flatness(img: &image::RgbImage, bg: [u8; 3]) -> f64 {
    let (mut same, mut pairs) = (0usize, 0usize);
    for y in 0..img.height() {
        for x in 1..img.width() {
            let (a, b) = (img.get_pixel(x - 1, y).0, img.get_pixel(x, y).0);
            if a != bg && b != bg {
                pairs += 1;
                same += (a == b) as usize;
            }
        }
    }
    same as f64 / pairs.max(1) as f64
}

fn differing_pixels(a: &image::RgbImage, b: &image::RgbImage) -> usize {
    a.pixels().zip(b.pixels()).filter(|(x, y)| x != y).count()
}

#[test]
fn scripted_viewer_draws_the_model_and_keys_change_it() {
    let x = Xvfb::start();
    let dir = tempfile::tempdir().unwrap();
    let script = "\
# pin the stop depth at the leaves (automatic LOD may start a level short), draw,
# then lower it four levels, then the normals view, a P screenshot and Esc
key Equal
key Equal
frames 3
screenshot full.png
key Minus
key Minus
key Minus
key Minus
frames 2
screenshot coarse.png
key Key2
frames 2
screenshot normals.png
key P
# Esc quits at once: what follows never runs.
key Escape
frames 50
screenshot never.png
";
    std::fs::write(dir.path().join("s.txt"), script).unwrap();
    let o = view(
        Some(&x.display),
        dir.path(),
        &["--width", "320", "--height", "240", "--levels", "8", "--script", "s.txt"],
    );
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(0), "Esc exits 0: {err}");
    assert!(!dir.path().join("never.png").exists(), "Esc quit before the rest of the script");
    let shot = rgb(&dir.path().join("svocast-shot-000.png"));
    assert!(!err.contains("panicked"), "{err}");
    assert!(err.contains("depth 4/8"), "four Minus presses from depth 8 reach depth 4: {err}");

    let full = rgb(&dir.path().join("full.png"));
    let coarse = rgb(&dir.path().join("coarse.png"));
    let normals = rgb(&dir.path().join("normals.png"));
    assert_eq!(full.dimensions(), (320, 240));
    let bg = full.get_pixel(0, 0).0;
    let model = full.pixels().filter(|p| p.0 != bg).count();
    assert!(model > 320 * 240 / 10, "the model covers much of the window: {model} pixels");

    // Depth-4 nodes are big flat-shaded blocks.
    assert!(differing_pixels(&full, &coarse) > 320 * 240 / 20, "a lower stop depth changes the picture");
    let (ff, fc) = (flatness(&full, bg), flatness(&coarse, bg));
    assert!(fc > ff + 0.15, "depth 4 is blockier than depth 8: {fc:.2} vs {ff:.2} flat");
    let (cf, cc) = (distinct_colours(&full), distinct_colours(&coarse));
    assert!(cc <= cf, "no more shades at depth 4 than at 8: {cc} vs {cf}");

    assert!(differing_pixels(&coarse, &normals) > 320 * 240 / 20, "the normals view changes the picture");
    eprintln!("flat pairs: depth 8 {ff:.2}, depth 4 {fc:.2}; colours {cf} vs {cc}");
    let greys = normals.pixels().filter(|p| p.0 != bg && p.0[0] == p.0[1] && p.0[1] == p.0[2]).count();
    assert!(greys < model / 10, "normals are coloured, not grey: {greys} grey pixels");
    assert!(shot == normals, "P saves the frame on screen");
}

#[test]
fn unknown_script_key_names_the_line() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("s.txt"), "frames 1\nkey Minsu\n").unwrap();
    // The script is checked before the display, so no X server is needed.
    let o = view(None, dir.path(), &["--script", "s.txt"]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(err.contains("line 2") && err.contains("Minsu"), "{err}");
    assert!(!err.contains("panicked"), "{err}");
}

#[test]
fn without_a_display_view_exits_1_and_points_to_render() {
    let dir = tempfile::tempdir().unwrap();
    let o = view(None, dir.path(), &["--levels", "6"]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(!err.contains("panicked"), "must not panic: {err}");
    assert!(err.lines().any(|l| l.starts_with("error: ")), "{err}");
    assert!(err.contains("svocast render"), "points to the headless path: {err}");
}

#[test]
fn a_display_that_cannot_be_opened_is_an_error_not_a_panic() {
    let dir = tempfile::tempdir().unwrap();
    // A display number no server listens on.
    let o = view(Some(":65000"), dir.path(), &["--levels", "6"]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(!err.contains("panicked"), "must not panic: {err}");
    assert!(err.contains("svocast render"), "{err}");
}

/// Runs xdotool on `display` with `args`; a missing xdotool fails the test.
fn xdotool(display: &str, args: &[&str]) -> Output {
    Command::new("xdotool").args(args).env("DISPLAY", display).output().unwrap_or_else(|e| {
        panic!("cannot run xdotool ({e}): the key-tap test needs it; install it with `apt-get install -y xdotool`")
    })
}

#[test]
fn key_taps_shorter_than_a_frame_take_effect_once_each() {
    let x = Xvfb::start();
    let dir = tempfile::tempdir().unwrap();
    // Frames of at least 250 ms, so every tap below (20 ms down) begins and
    // ends between two frames: reading the key state once a frame misses it.
    let mut child = Command::new(env!("CARGO_BIN_EXE_svocast"))
        .args(["view", "--levels", "6", "--width", "160", "--height", "120", "--stop-depth", "6"])
        .args(["--min-frame-ms", "250"])
        .current_dir(dir.path())
        .env("DISPLAY", &x.display)
        .env_remove("WAYLAND_DISPLAY")
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("runs");
    let start = Instant::now();
    let window = loop {
        let o = xdotool(&x.display, &["search", "--name", "^svocast"]);
        if let Some(id) = String::from_utf8_lossy(&o.stdout).lines().next() {
            break id.to_string();
        }
        if start.elapsed() > Duration::from_secs(60) || child.try_wait().expect("waits").is_some() {
            let _ = child.kill();
            panic!("no svocast window appeared: {:?}", child.wait_with_output().map(|o| o.stderr));
        }
        std::thread::sleep(Duration::from_millis(100));
    };
    // Without a window manager nothing gives the window the keyboard.
    assert!(xdotool(&x.display, &["windowfocus", "--sync", &window]).status.success());
    std::thread::sleep(Duration::from_millis(600));
    let tap = |keys: &[&str]| {
        let mut args = Vec::new();
        for (i, k) in keys.iter().enumerate() {
            if i > 0 {
                args.extend(["sleep", "0.03"]);
            }
            args.extend(["keydown", k, "sleep", "0.02", "keyup", k]);
        }
        let o = xdotool(&x.display, &args);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        std::thread::sleep(Duration::from_millis(700));
    };
    tap(&["h"]); // once: the controls are printed once
    tap(&["minus", "minus"]); // two quick presses, both inside one frame: depth 6 to 4
    tap(&["2"]); // the normals view
    tap(&["Escape"]); // quits
    let quit = Instant::now();
    while child.try_wait().expect("waits").is_none() {
        if quit.elapsed() > Duration::from_secs(20) {
            let _ = child.kill();
            panic!("a tapped Escape did not quit: {:?}", child.wait_with_output().map(|o| o.stderr));
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    let o = child.wait_with_output().expect("output");
    let (out, err) = (String::from_utf8_lossy(&o.stdout), String::from_utf8_lossy(&o.stderr));
    assert_eq!(o.status.code(), Some(0), "{err}");
    assert_eq!(out.matches("svocast view controls:").count(), 1, "one H tap, one help: {out}");
    let changes: Vec<&str> = err.lines().filter(|l| l.starts_with("view: ")).collect();
    assert_eq!(
        changes,
        [
            "view: depth 5/6 | packet-fast | shaded",
            "view: depth 4/6 | packet-fast | shaded",
            "view: depth 4/6 | packet-fast | normals"
        ],
        "two Minus taps lower the depth twice, 2 once: {err}"
    );
    // The frames really were longer than the taps.
    let median: f64 = err
        .split("frame median ")
        .nth(1)
        .and_then(|r| r.split(' ').next())
        .and_then(|v| v.parse().ok())
        .unwrap_or_else(|| panic!("no frame summary: {err}"));
    assert!(median >= 240.0, "frames of at least 250 ms: {median}");
}

/// The bounding box of the pixels that are not `bg`: (min x, min y, max x, max y).
fn model_box(img: &image::RgbImage, bg: [u8; 3]) -> (u32, u32, u32, u32) {
    let mut b = (u32::MAX, u32::MAX, 0, 0);
    for (x, y, p) in img.enumerate_pixels() {
        if p.0 != bg {
            b = (b.0.min(x), b.1.min(y), b.2.max(x), b.3.max(y));
        }
    }
    b
}

fn render(dir: &Path, args: &[&str]) {
    let o = Command::new(env!("CARGO_BIN_EXE_svocast"))
        .arg("render")
        .args(args)
        .current_dir(dir)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

#[test]
fn the_viewer_opens_where_render_looks() {
    let x = Xvfb::start();
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("s.txt"), "frames 2\nscreenshot view.png\nquit\n").unwrap();
    let size = ["--levels", "8", "--width", "320", "--height", "240"];
    let cameras: [&[&str]; 2] =
        [&[], &["--eye", "0.3,0.2,0.1", "--target", "0,0.1,0", "--up", "0,0,1", "--fov", "60"]];
    for camera in cameras {
        // At the leaves, as render draws, with automatic LOD off.
        let mut args = vec!["--stop-depth", "8", "--script", "s.txt"];
        args.extend(size);
        args.extend(camera);
        let o = view(Some(&x.display), dir.path(), &args);
        assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
        let mut args = vec!["-o", "render.png"];
        args.extend(size);
        args.extend(camera);
        render(dir.path(), &args);
        let (v, r) = (rgb(&dir.path().join("view.png")), rgb(&dir.path().join("render.png")));
        let vb = assert_same_view(&v, &r, &format!("{camera:?}"));
        if camera.is_empty() {
            assert!(vb.0 > 0 && vb.1 > 0 && vb.2 < 319 && vb.3 < 239, "the whole model in view: {vb:?}");
        }
    }
}

/// The viewer's picture is render's up to rounding: the viewer keeps its camera
/// as eye, yaw and pitch, which may move an edge pixel. Returns the model's box.
fn assert_same_view(v: &image::RgbImage, r: &image::RgbImage, what: &str) -> (u32, u32, u32, u32) {
    let bg = [24, 26, 32];
    let (vb, rb) = (model_box(v, bg), model_box(r, bg));
    let near = |a: u32, b: u32| a.abs_diff(b) <= 1;
    assert!(
        near(vb.0, rb.0) && near(vb.1, rb.1) && near(vb.2, rb.2) && near(vb.3, rb.3),
        "{what}: view {vb:?}, render {rb:?}"
    );
    let differ = differing_pixels(v, r);
    let (w, h) = v.dimensions();
    assert!(differ < (w * h / 100) as usize, "{what}: {differ} pixels differ");
    vb
}

#[test]
fn a_scripted_camera_jump_shows_what_render_shows_from_there() {
    let x = Xvfb::start();
    let dir = tempfile::tempdir().unwrap();
    let (eye, target) = ("-0.05,0.12,0.2", "0.02,0.08,-0.01");
    let script = format!(
        "frames 2\nscreenshot before.png\ncamera {eye} {target}\nframes 2\nscreenshot after.png\nquit\n"
    );
    std::fs::write(dir.path().join("s.txt"), script).unwrap();
    let size = ["--levels", "8", "--width", "320", "--height", "240"];
    let mut args = vec!["--stop-depth", "8", "--script", "s.txt"];
    args.extend(size);
    let o = view(Some(&x.display), dir.path(), &args);
    assert_eq!(o.status.code(), Some(0), "{}", String::from_utf8_lossy(&o.stderr));
    let mut args = vec!["-o", "render.png", "--eye", eye, "--target", target];
    args.extend(size);
    render(dir.path(), &args);
    let (before, after) = (rgb(&dir.path().join("before.png")), rgb(&dir.path().join("after.png")));
    assert!(differing_pixels(&before, &after) > 320 * 240 / 10, "the jump changes the picture");
    let b = assert_same_view(&after, &rgb(&dir.path().join("render.png")), "after the jump");
    assert!(b.2 > b.0 && b.3 > b.1, "the model in view after the jump: {b:?}");
}

#[test]
fn the_frame_log_has_a_row_per_frame_within_the_memory_budget() {
    let x = Xvfb::start();
    let dir = tempfile::tempdir().unwrap();
    let bunny = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/bunny.obj");
    let o = Command::new(env!("CARGO_BIN_EXE_svocast"))
        .args(["voxelize", bunny.to_str().unwrap(), "-o", "b.svo", "--levels", "8", "--page-size", "256"])
        .current_dir(dir.path())
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    // 32 pages of 256 nodes (12 bytes each): less than the view wants, so the
    // loader evicts; a close-up jump asks for deep pages.
    let budget = 0.1e6;
    let script = "frames 15\ncamera 0.02,0.12,0.06 -0.02,0.1,0\nframes 10\ncamera 0.3,0.2,0.3 0,0.1,0\nframes 5\nquit\n";
    std::fs::write(dir.path().join("s.txt"), script).unwrap();
    let o = view(
        Some(&x.display),
        dir.path(),
        &["b.svo", "--width", "160", "--height", "120", "--memory-budget", "0.1"]
            .into_iter()
            .chain(["--script", "s.txt", "--frame-log", "log.csv"])
            .collect::<Vec<_>>(),
    );
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(0), "{err}");
    let log = std::fs::read_to_string(dir.path().join("log.csv")).unwrap();
    let mut lines = log.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |name: &str| header.iter().position(|&h| h == name).unwrap_or_else(|| panic!("{name}"));
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    // The first frame is drawn before the script's first command.
    assert_eq!(rows.len(), 1 + 15 + 10 + 5, "one row per frame: {log}");
    assert!(err.contains("30 frames"), "the summary counts the same frames: {err}");
    let num = |r: &[&str], name: &str| -> f64 {
        r[col(name)].parse().unwrap_or_else(|_| panic!("{name} in {r:?}"))
    };
    let phases = [
        "input_ms",
        "snapshot_ms",
        "trace_ms",
        "shade_ms",
        "lod_ms",
        "handoff_ms",
        "present_ms",
        "pace_ms",
        "script_ms",
    ];
    let mut last_t = -1.0;
    let mut depths = HashSet::new();
    for (i, r) in rows.iter().enumerate() {
        assert_eq!(r.len(), header.len(), "row {i}");
        assert_eq!(num(r, "frame"), i as f64);
        let t = num(r, "t_s");
        assert!(t > last_t, "row {i}: time goes forward");
        last_t = t;
        let sum: f64 = phases.iter().map(|p| num(r, p)).sum();
        assert!((sum - num(r, "frame_ms")).abs() < 0.02, "row {i}: the phases add up to the frame: {r:?}");
        assert!(num(r, "budget_bytes") <= budget && num(r, "budget_bytes") >= budget - 3072.0, "{r:?}");
        assert!(num(r, "resident_bytes") <= num(r, "budget_bytes"), "row {i}: {r:?}");
        assert!(num(r, "rss_bytes") > 1e6, "row {i}: {r:?}");
        num(r, "pending_loads");
        depths.insert(r[col("stop_depth")]);
    }
    assert!(num(&rows[rows.len() - 1], "resident_bytes") > 0.0);
    assert!(depths.len() > 1, "the close-up asks for another depth: {depths:?}");
}

#[test]
fn a_scene_in_the_viewer_has_its_shadows_and_ao_and_keys_toggle_them() {
    let x = Xvfb::start();
    let dir = tempfile::tempdir().unwrap();
    let scene = format!(
        "model = {:?}\nlevels = 7\n[image]\nwidth = 160\nheight = 120\n\
         [[light]]\ntype = \"directional\"\ndirection = [0.4, 1, 0.3]\n\
         [ambient_occlusion]\nsamples = 4\nradius = 1.0\n",
        Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/bunny.obj")
    );
    std::fs::write(dir.path().join("s.toml"), scene).unwrap();
    let script = "frames 2\nscreenshot both.png\nkey I\nframes 2\nscreenshot no_shadows.png\n\
                  key O\nframes 2\nscreenshot neither.png\nkey I\nkey O\nframes 2\nscreenshot again.png\nquit\n";
    std::fs::write(dir.path().join("s.txt"), script).unwrap();
    let o =
        view(Some(&x.display), dir.path(), &["--scene", "s.toml", "--stop-depth", "7", "--script", "s.txt"]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(0), "{err}");
    assert!(!err.contains("panicked"), "{err}");
    let [both, no_shadows, neither, again] =
        ["both", "no_shadows", "neither", "again"].map(|n| rgb(&dir.path().join(format!("{n}.png"))));
    assert_eq!(both.dimensions(), (160, 120), "the window's size from the scene");
    assert!(differing_pixels(&both, &no_shadows) > 50, "I turns shadows off");
    assert!(differing_pixels(&no_shadows, &neither) > 50, "O turns AO off");
    assert!(both == again, "I and O again turn both back on");
}
