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
