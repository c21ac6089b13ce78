//! Issue 15's faults, each reproduced through the `svocast` binary: inputs
//! that are not what they claim (a device as a material library, a FIFO as a
//! mesh, a PLY header claiming more than its data holds), outputs that would
//! replace an input, and temporary files that must never be left behind or
//! written through (a failed rename, a planted symlink, a signal, a run killed
//! earlier).

mod common;

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

fn svocast(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_svocast")).args(args).output().expect("runs")
}

/// Runs `svocast args`, killing it and failing the test after `limit`: the
/// faults here used to read or block for ever.
fn svocast_within(args: &[&str], limit: Duration) -> Output {
    let mut child = Command::new(env!("CARGO_BIN_EXE_svocast"))
        .args(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("runs");
    let start = Instant::now();
    while child.try_wait().expect("waits").is_none() {
        if start.elapsed() > limit {
            let _ = child.kill();
            let _ = child.wait();
            panic!("svocast {args:?} still running after {limit:?}");
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    child.wait_with_output().expect("output")
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// The run failed with exit 1, one `error:` line containing `what`, no panic.
fn fails_with(o: &Output, what: &str) -> String {
    let err = stderr(o);
    assert_eq!(o.status.code(), Some(1), "expected exit 1: {err}");
    assert!(!err.contains("panicked"), "{err}");
    assert!(err.lines().any(|l| l.starts_with("error: ") && l.contains(what)), "expected '{what}': {err}");
    err
}

fn succeeds(o: &Output) -> String {
    let err = stderr(o);
    assert!(o.status.success(), "failed: {err}");
    assert!(!err.contains("panicked"), "{err}");
    err
}

/// The names in `dir`, sorted.
fn names(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> =
        std::fs::read_dir(dir).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into()).collect();
    v.sort();
    v
}

/// One triangle, with `head` (an `mtllib` line) before it.
fn triangle_obj(dir: &Path, name: &str, head: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, format!("{head}v 0 0 0\nv 1 0 0\nv 0 1 0\nusemtl m\nf 1 2 3\n")).unwrap();
    p
}

/// A process id that does not exist now: a child that has exited and been reaped.
fn dead_pid() -> u32 {
    let mut child = Command::new("true").spawn().unwrap();
    let pid = child.id();
    child.wait().unwrap();
    pid
}

// Row 2: `voxelize x.obj -o x.obj` replaced the mesh; `render good.svo
// --index-out good.svo` the octree.
#[test]
fn an_output_that_is_an_input_is_refused_and_the_input_kept() {
    let d = tempfile::tempdir().unwrap();
    let obj = triangle_obj(d.path(), "x.obj", "");
    let before = std::fs::read(&obj).unwrap();
    let e = fails_with(&svocast(&["voxelize", s(&obj), "-o", s(&obj), "--levels", "3"]), "is the input");
    assert!(e.contains("x.obj"), "{e}");
    assert_eq!(std::fs::read(&obj).unwrap(), before, "the mesh is untouched");

    let svo = d.path().join("good.svo");
    succeeds(&svocast(&["voxelize", s(&common::bunny()), "-o", s(&svo), "--levels", "5"]));
    let good = std::fs::read(&svo).unwrap();
    let png = d.path().join("r.png");
    let small = ["--width", "16", "--height", "16"];
    // The same file under another name: a `dir/../` detour and a hard link.
    std::fs::create_dir(d.path().join("sub")).unwrap();
    let detour = d.path().join("sub/../good.svo");
    let hard = d.path().join("hard.svo");
    std::fs::hard_link(&svo, &hard).unwrap();
    for (flag, out) in [("--index-out", &svo), ("--depth-out", &detour), ("--index-out", &hard)] {
        let mut args = vec!["render", s(&svo), "-o", s(&png), flag, s(out)];
        args.extend(small);
        fails_with(&svocast(&args), &format!("{flag} {} is the input", out.display()));
        assert_eq!(std::fs::read(&svo).unwrap(), good, "the octree is untouched ({flag} {})", out.display());
    }
    let e = fails_with(&svocast(&["render", s(&svo), "-o", s(&hard), "--stream"]), "is the input");
    assert!(e.contains("hard.svo"), "{e}");
    assert_eq!(std::fs::read(&svo).unwrap(), good);
    assert!(!png.exists(), "refused before rendering");
}

// Row 11: a directory named as the output: the complete picture was left
// under its temporary name when the rename failed.
#[test]
fn a_directory_as_the_output_leaves_no_temporary_file() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("adir.png");
    std::fs::create_dir(&out).unwrap();
    let e = fails_with(&svocast(&["render", "-o", s(&out), "--width", "16", "--height", "16"]), "adir.png");
    assert!(e.contains("directory"), "{e}");
    assert_eq!(names(d.path()), ["adir.png"], "no temporary file beside the output");
    assert_eq!(names(&out), Vec::<String>::new());
}

// Row 12: symlinks planted at `.out.png.<pid>.tmp` for the next process ids
// made the render write through them into their target.
#[cfg(target_os = "linux")]
#[test]
fn planted_symlinks_at_temporary_names_are_never_written_through() {
    let Ok(last) = std::fs::read_to_string("/proc/sys/kernel/ns_last_pid") else { return };
    let last: u32 = last.trim().parse().unwrap();
    let d = tempfile::tempdir().unwrap();
    let victim = d.path().join("victim.txt");
    std::fs::write(&victim, b"precious").unwrap();
    // The render's process id is among the next few hundred (the old names
    // were `.out.png.<pid>.tmp`).
    for pid in last + 1..last + 400 {
        std::os::unix::fs::symlink(&victim, d.path().join(format!(".out.png.{pid}.tmp"))).unwrap();
    }
    let out = d.path().join("out.png");
    succeeds(&svocast(&["render", "-o", s(&out), "--width", "16", "--height", "16"]));
    assert_eq!(std::fs::read(&victim).unwrap(), b"precious", "the symlink's target is untouched");
    let meta = std::fs::symlink_metadata(&out).unwrap();
    assert!(meta.file_type().is_file(), "out.png is a regular file, not a symlink");
    assert_eq!(image::open(&out).unwrap().width(), 16);
    let tmps = names(d.path()).into_iter().filter(|n| n.ends_with(".tmp")).count();
    assert_eq!(tmps, 399, "the planted links stay, no temporary file is added");
}

// Row 8: `mtllib /dev/zero` read for ever (4 GB in 5 s); a FIFO named as
// the mesh blocked for ever.
#[cfg(unix)]
#[test]
fn devices_fifos_and_oversized_files_are_refused_without_reading_them() {
    let d = tempfile::tempdir().unwrap();
    let svo = d.path().join("t.svo");
    let limit = Duration::from_secs(30);
    let obj = triangle_obj(d.path(), "devzero.obj", "mtllib /dev/zero\n");
    let e = succeeds(&svocast_within(&["voxelize", s(&obj), "-o", s(&svo), "--levels", "3"], limit));
    assert!(e.contains("/dev/zero") && e.contains("a device, not a regular file"), "{e}");

    std::fs::write(d.path().join("tex.mtl"), "newmtl m\nKd 1 0 0\nmap_Kd /dev/urandom\n").unwrap();
    let obj = triangle_obj(d.path(), "tex.obj", "mtllib tex.mtl\n");
    let e = succeeds(&svocast_within(&["voxelize", s(&obj), "-o", s(&svo), "--levels", "3"], limit));
    assert!(e.contains("/dev/urandom") && e.contains("a device, not a regular file"), "{e}");

    // Over the caps: sparse files, so nothing is written or read to know.
    let big = std::fs::File::create(d.path().join("big.mtl")).unwrap();
    big.set_len(svocast::mesh::MTL_LIMIT + 1).unwrap();
    let obj = triangle_obj(d.path(), "big.obj", "mtllib big.mtl\n");
    let e = succeeds(&svocast_within(&["voxelize", s(&obj), "-o", s(&svo), "--levels", "3"], limit));
    assert!(e.contains("big.mtl") && e.contains("larger than the limit of 64 MiB"), "{e}");
    let big = std::fs::File::create(d.path().join("big.png")).unwrap();
    big.set_len(svocast::mesh::TEXTURE_FILE_LIMIT + 1).unwrap();
    std::fs::write(d.path().join("bigtex.mtl"), "newmtl m\nmap_Kd big.png\n").unwrap();
    let obj = triangle_obj(d.path(), "bigtex.obj", "mtllib bigtex.mtl\n");
    let e = succeeds(&svocast_within(&["voxelize", s(&obj), "-o", s(&svo), "--levels", "3"], limit));
    assert!(e.contains("big.png") && e.contains("larger than the limit of 256 MiB"), "{e}");

    for name in ["fifo.obj", "fifo.ply"] {
        let fifo = d.path().join(name);
        if !Command::new("mkfifo").arg(&fifo).status().is_ok_and(|s| s.success()) {
            return;
        }
        let o = svocast_within(&["voxelize", s(&fifo), "-o", s(&svo), "--levels", "3"], limit);
        fails_with(&o, &format!("{}: cannot", fifo.display()));
        assert!(stderr(&o).contains("a FIFO, not a regular file"), "{}", stderr(&o));
    }
}

/// A gzip PLY whose header claims `claim` faces, followed by three vertices
/// and `zeros` zero bytes (each an empty face list).
fn ply_bomb(path: &Path, claim: u64, zeros: usize) {
    let mut gz =
        flate2::write::GzEncoder::new(std::fs::File::create(path).unwrap(), flate2::Compression::best());
    write!(
        gz,
        "ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\nproperty float y\n\
         property float z\nelement face {claim}\nproperty list uchar int vertex_indices\nend_header\n"
    )
    .unwrap();
    for v in [0.0f32, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0] {
        gz.write_all(&v.to_le_bytes()).unwrap();
    }
    let block = vec![0u8; 1 << 20];
    for _ in 0..zeros >> 20 {
        gz.write_all(&block).unwrap();
    }
    gz.finish().unwrap();
}

// Row 9: a header claiming 2^32 faces over a stream of zeros grew to 6 GB:
// every empty face was kept (48 bytes) before any was looked at. Under a
// 1 GiB address-space limit the old loader aborted on 2^25 faces; now it
// needs a few megabytes.
#[cfg(target_os = "linux")]
#[test]
fn a_ply_header_claiming_more_than_its_data_holds_costs_only_the_data() {
    let d = tempfile::tempdir().unwrap();
    let svo = d.path().join("b.svo");
    let limited = |ply: &Path| {
        let script = r#"ulimit -v 1048576 && exec "$0" "$@""#;
        Command::new("sh")
            .args([
                "-c",
                script,
                env!("CARGO_BIN_EXE_svocast"),
                "voxelize",
                s(ply),
                "-o",
                s(&svo),
                "--levels",
                "4",
            ])
            .output()
            .expect("runs")
    };
    let claims_more = d.path().join("claims_more.ply.gz");
    ply_bomb(&claims_more, 1 << 32, 1 << 25);
    fails_with(&limited(&claims_more), "end of file after 33554432 of the header's 4294967296 faces");
    let all_empty = d.path().join("all_empty.ply.gz");
    ply_bomb(&all_empty, 1 << 25, 1 << 25);
    let e = fails_with(&limited(&all_empty), "has no triangles");
    assert!(e.contains("skipped 33554432 face(s)"), "{e}");
    assert!(!svo.exists());
}

// Row 7: `--page-size 2147483648` aborted on a 34 GB allocation, leaving
// temporary and spill files; 2^30 still asked for 16 GiB.
#[test]
fn page_sizes_past_the_limit_are_refused_up_front() {
    let d = tempfile::tempdir().unwrap();
    let svo = d.path().join("p.svo");
    for size in ["1073741824", "2147483648", "2097152"] {
        let o = svocast(&["voxelize", s(&common::bunny()), "-o", s(&svo), "--page-size", size]);
        let e = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "a usage error: {e}");
        assert!(e.contains("2^20 (1048576)"), "{e}");
    }
    assert_eq!(names(d.path()), Vec::<String>::new(), "nothing created");
}

// Row 10: a run killed without cleaning up (kill -9) left its temporary and
// spill files for ever; the next run beside the same output removes them.
#[test]
fn stale_temporary_files_of_dead_processes_are_removed_by_the_next_run() {
    let d = tempfile::tempdir().unwrap();
    let dead = dead_pid();
    let stale = [format!(".m.svo.{dead}.tmp"), format!(".m.svo.level7.{dead}.tmp")];
    let kept = [format!(".other.svo.{dead}.tmp"), "notes.txt".to_string()];
    for f in stale.iter().chain(&kept) {
        std::fs::write(d.path().join(f), b"left by a killed run").unwrap();
    }
    let svo = d.path().join("m.svo");
    succeeds(&svocast(&["voxelize", s(&common::bunny()), "-o", s(&svo), "--levels", "5"]));
    let mut want: Vec<String> = kept.to_vec();
    want.push("m.svo".into());
    want.sort();
    assert_eq!(names(d.path()), want);
}

// Row 10: Ctrl-C or SIGTERM during voxelize left the per-level spill files
// (up to 345 MB) and the `.svo` temporary (230 MB) for ever.
#[cfg(unix)]
#[test]
fn a_signal_during_voxelize_removes_its_temporary_files() {
    use std::os::unix::process::ExitStatusExt;
    for sig in ["INT", "TERM"] {
        let d = tempfile::tempdir().unwrap();
        let svo = d.path().join("big.svo");
        // The bunny at 11 levels takes seconds, writing spill files all along.
        let mut child = Command::new(env!("CARGO_BIN_EXE_svocast"))
            .args(["voxelize", s(&common::bunny()), "-o", s(&svo), "--levels", "11", "--json"])
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .unwrap();
        let start = Instant::now();
        let spilling = || {
            std::fs::read_dir(d.path()).unwrap().flatten().any(|e| {
                e.file_name().to_string_lossy().ends_with(".tmp") && e.metadata().is_ok_and(|m| m.len() > 0)
            })
        };
        while !spilling() {
            assert!(child.try_wait().unwrap().is_none(), "voxelize ended before writing its spill files");
            assert!(start.elapsed() < Duration::from_secs(60), "no spill file after 60 s");
            std::thread::sleep(Duration::from_millis(10));
        }
        assert!(Command::new("kill")
            .args([&format!("-{sig}"), &child.id().to_string()])
            .status()
            .unwrap()
            .success());
        let status = child.wait().unwrap();
        let signo = if sig == "INT" { 2 } else { 15 };
        assert_eq!(status.signal(), Some(signo), "dies of SIG{sig}, as without the handler: {status:?}");
        assert_eq!(names(d.path()), Vec::<String>::new(), "SIG{sig}: no temporary or spill file left");
    }
}

/// The bundled bunny with every vertex `v * scale + offset`, as an OBJ.
fn moved_bunny(dir: &Path, name: &str, scale: f64, offset: f64) -> PathBuf {
    let text = std::fs::read_to_string(common::bunny()).unwrap();
    let mut out = String::new();
    for line in text.lines() {
        match line.strip_prefix("v ") {
            Some(v) => {
                let c: Vec<f64> = v.split_whitespace().map(|x| x.parse().unwrap()).collect();
                out += &format!(
                    "v {:e} {:e} {:e}\n",
                    c[0] * scale + offset,
                    c[1] * scale + offset,
                    c[2] * scale + offset
                );
            }
            None => out += &format!("{line}\n"),
        }
    }
    let p = dir.join(name);
    std::fs::write(&p, out).unwrap();
    p
}

fn render_pixels(input: &Path, out: &Path) -> (Vec<[u8; 3]>, String) {
    let o = svocast(&["render", s(input), "-o", s(out), "--levels", "7", "--width", "96", "--height", "72"]);
    let err = succeeds(&o);
    (image::open(out).unwrap().to_rgb8().pixels().map(|p| p.0).collect(), err)
}

// Rows 15 and 16: the bunny scaled by 1e-15 lost its face normals (flat
// picture) and, like 1e-30 and 1e30, was refused with "the camera is
// degenerate" though no --eye was given; a model spanning ±1e38 has no
// default camera within f32, and now says so.
#[test]
fn tiny_and_huge_models_render_as_the_bunny_does_with_a_true_message_past_f32() {
    let d = tempfile::tempdir().unwrap();
    let (want, _) = render_pixels(&common::bunny(), &d.path().join("b.png"));
    for scale in [1e-15, 1e-30, 1e30] {
        let obj = moved_bunny(d.path(), &format!("s{scale:e}.obj"), scale, 0.0);
        let (got, _) = render_pixels(&obj, &d.path().join(format!("s{scale:e}.png")));
        let same = want
            .iter()
            .zip(&got)
            .filter(|(a, b)| a.iter().zip(b.iter()).all(|(x, y)| x.abs_diff(*y) <= 8))
            .count();
        assert!(
            same * 100 >= want.len() * 98,
            "scale {scale}: {same} of {} pixels as the bunny's",
            want.len()
        );
    }
    let big = 1e38;
    let mut huge = String::new();
    for i in 0..8 {
        let c = |b: usize| if i & b != 0 { big } else { -big };
        huge += &format!("v {:e} {:e} {:e}\n", c(4), c(2), c(1));
    }
    huge += "f 1 2 4\nf 1 4 3\nf 5 7 8\nf 5 8 6\nf 1 5 6\nf 1 6 2\n";
    let obj = d.path().join("huge.obj");
    std::fs::write(&obj, huge).unwrap();
    let o = svocast(&["render", s(&obj), "-o", s(&d.path().join("h.png")), "--levels", "4"]);
    let e = fails_with(&o, "too large for f32 to place a camera");
    assert!(!e.contains("same point"), "{e}");
}

// Row 14: the bunny moved by 1e7 rendered in slabs without a word.
#[test]
fn coordinates_f32_holds_coarsely_are_warned_about() {
    let d = tempfile::tempdir().unwrap();
    let far = moved_bunny(d.path(), "far.obj", 1.0, 1e7);
    let svo = d.path().join("far.svo");
    let e = succeeds(&svocast(&["voxelize", s(&far), "-o", s(&svo), "--levels", "7"]));
    assert!(e.contains("warning: ") && e.contains("far.obj") && e.contains("shows in slabs"), "{e}");
    let (_, e) = render_pixels(&far, &d.path().join("far.png"));
    assert!(e.contains("shows in slabs"), "{e}");
    let (_, e) = render_pixels(&common::bunny(), &d.path().join("b.png"));
    assert!(!e.contains("warning"), "{e}");
}
