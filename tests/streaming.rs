//! The page store through the CLI: full loads, streamed renders under a memory
//! budget on a real model, and damaged files.

mod common;

use std::path::Path;
use std::process::{Command, Output};

fn svocast(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_svocast")).args(args).output().expect("runs")
}

fn ok(o: &Output) -> String {
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success() && !err.contains("panicked"), "{err}");
    String::from_utf8_lossy(&o.stdout).into_owned()
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

fn bunny() -> String {
    common::arg(&common::bunny())
}

/// `svocast info FILE --json`, parsed.
fn info(p: &Path) -> serde_json::Value {
    serde_json::from_str(ok(&svocast(&["info", s(p), "--json"])).lines().last().unwrap()).unwrap()
}

fn read_u32s(p: &Path) -> Vec<u32> {
    std::fs::read(p).unwrap().chunks_exact(4).map(|c| u32::from_le_bytes(c.try_into().unwrap())).collect()
}

#[test]
fn a_streamed_render_under_a_budget_fills_in_to_the_full_load() {
    let d = tempfile::tempdir().unwrap();
    let svo = d.path().join("b.svo");
    ok(&svocast(&["voxelize", &bunny(), "-o", s(&svo), "--levels", "8", "--page-size", "256"]));
    let info = info(&svo);
    assert_eq!(info["page_size"], 256);
    assert!(info["subspaces"].as_u64().unwrap() > 10);
    let pages = info["pages"].as_u64().unwrap();
    // A budget of about a third of the file's pages.
    let budget_mb = (pages as f64 / 3.0 * 256.0 * 64.0 / 1e6).to_string();
    let idx = d.path().join("s.u32");
    let out = ok(&svocast(&[
        "render",
        s(&svo),
        "--stream",
        "--memory-budget",
        &budget_mb,
        "--frames",
        "3",
        "--until-loaded",
        "--width",
        "96",
        "--height",
        "72",
        "--json",
        "--index-out",
        s(&idx),
        "-o",
        s(&d.path().join("s.png")),
    ]));
    let lines: Vec<serde_json::Value> = out.lines().map(|l| serde_json::from_str(l).unwrap()).collect();
    let (frames, summary) = lines.split_at(lines.len() - 1);
    assert!(frames.len() >= 3);
    let budget = summary[0]["budget_bytes"].as_u64().unwrap();
    for f in frames {
        for key in ["frame", "ms", "resident_bytes", "pages_resident", "pending_loads", "hit_pixels"] {
            assert!(f.get(key).is_some(), "{key} in {f}");
        }
        assert!(f["resident_bytes"].as_u64().unwrap() <= budget, "{f}");
    }
    let s0 = &summary[0];
    assert_eq!(s0["summary"], true);
    assert_eq!(s0["pending_loads"], 0);
    let depth = s0["target_depth"].as_u64().unwrap();
    assert!(depth >= 3, "{s0}");
    // The filled-in picture is the full load's at the depth the budget holds.
    let full = d.path().join("f.u32");
    ok(&svocast(&[
        "render",
        s(&svo),
        "--stop-depth",
        &depth.to_string(),
        "--width",
        "96",
        "--height",
        "72",
        "--index-out",
        s(&full),
        "-o",
        s(&d.path().join("f.png")),
    ]));
    assert_eq!(read_u32s(&idx), read_u32s(&full));
}

#[test]
fn damaged_pages_fail_a_full_load_and_stay_coarse_while_streaming() {
    let d = tempfile::tempdir().unwrap();
    let svo = d.path().join("b.svo");
    ok(&svocast(&["voxelize", &bunny(), "-o", s(&svo), "--levels", "7", "--page-size", "128"]));
    let info = info(&svo);
    let mut bytes = std::fs::read(&svo).unwrap();
    let n = bytes.len();
    // A bit in page 1, which holds coarse subspaces every view loads.
    let nodes_start = svocast::store::file::SvoFile::open(&svo).unwrap().node_offset() as usize;
    let node_bytes = svocast::octree::NODE_BYTES as usize;
    assert!(nodes_start + node_bytes * info["nodes"].as_u64().unwrap() as usize <= n);
    bytes[nodes_start + 128 * node_bytes + 21] ^= 0x08;
    std::fs::write(&svo, &bytes).unwrap();
    let o =
        svocast(&["render", s(&svo), "-o", s(&d.path().join("x.png")), "--width", "32", "--height", "24"]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(err.contains("damaged") && err.contains("page") && err.contains("b.svo"), "{err}");
    // From far away, so the whole model (and so the damaged page) is in view.
    let o = svocast(&[
        "render",
        s(&svo),
        "--stream",
        "--frames",
        "4",
        "--until-loaded",
        "--width",
        "320",
        "--height",
        "240",
        "--eye",
        "-1,10,25",
        "--target",
        "0,4.8,0",
        "-o",
        s(&d.path().join("y.png")),
    ]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    assert_eq!(err.matches("fail their checksum").count(), 1, "reported once: {err}");
    assert!(err.contains("coarser level"), "{err}");
    // Truncated: a full load names the problem.
    bytes.truncate(n / 2);
    std::fs::write(&svo, &bytes).unwrap();
    let o = svocast(&["info", s(&svo)]);
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains("truncated"));
}

#[test]
fn page_sizes_must_be_powers_of_two() {
    let d = tempfile::tempdir().unwrap();
    let o = svocast(&[
        "voxelize",
        &bunny(),
        "-o",
        s(&d.path().join("x.svo")),
        "--levels",
        "4",
        "--page-size",
        "1000",
    ]);
    // A usage error, judged as the flag is parsed, before the mesh is read.
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("power of two"));
}

/// `info`'s memory figures are what a full load holds and what the disk holds,
/// and a file of an older version is refused with a message saying what to do.
#[test]
fn info_memory_figures_are_the_full_loads_and_old_files_are_refused() {
    let d = tempfile::tempdir().unwrap();
    let svo = d.path().join("m.svo");
    ok(&svocast(&["voxelize", &bunny(), "-o", s(&svo), "--levels", "7", "--page-size", "128"]));
    let info = info(&svo);
    let (nodes, pages) = (info["nodes"].as_u64().unwrap(), info["pages"].as_u64().unwrap());
    let (runtime, disk) = (info["runtime_bytes"].as_u64().unwrap(), info["disk_bytes"].as_u64().unwrap());
    assert_eq!(disk, std::fs::metadata(&svo).unwrap().len());
    assert_eq!(runtime, pages * 128 * svocast::octree::NODE_BYTES, "every page in a slot");
    let per_node = info["bytes_per_node"].as_f64().unwrap();
    assert!((per_node - runtime as f64 / nodes as f64).abs() < 1e-9, "{info}");
    assert!((info["disk_bytes_per_node"].as_f64().unwrap() - disk as f64 / nodes as f64).abs() < 1e-9);
    assert!(per_node <= 16.0, "{per_node} bytes per node");
    // A full load through the page store holds exactly that.
    let full = svocast::store::Loader::open_full(&svo).unwrap();
    assert_eq!(full.resident_pages() as u64, pages);
    assert_eq!(full.resident_bytes(), runtime);
    drop(full);
    // Version 2 (16-byte storage nodes) is refused, naming the cure.
    let mut bytes = std::fs::read(&svo).unwrap();
    bytes[8..12].copy_from_slice(&2u32.to_le_bytes());
    std::fs::write(&svo, &bytes).unwrap();
    for cmd in ["info", "render"] {
        let o =
            svocast(&[cmd, s(&svo), "-o", s(&d.path().join("v.png"))][..if cmd == "info" { 2 } else { 4 }]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(1), "{err}");
        assert!(
            err.contains("m.svo") && err.contains("unsupported file version 2") && err.contains("voxelize"),
            "{err}"
        );
        assert!(!err.contains("panicked"), "{err}");
    }
}

/// `voxelize --lz4` stores the same pages compressed: a smaller file that
/// renders the same picture, whole or streamed.
#[test]
fn lz4_pages_make_a_smaller_file_with_the_same_picture() {
    let d = tempfile::tempdir().unwrap();
    let (plain, packed) = (d.path().join("p.svo"), d.path().join("z.svo"));
    ok(&svocast(&["voxelize", &bunny(), "-o", s(&plain), "--levels", "7", "--page-size", "256"]));
    ok(&svocast(&["voxelize", &bunny(), "-o", s(&packed), "--levels", "7", "--page-size", "256", "--lz4"]));
    let (a, b) = (info(&plain), info(&packed));
    assert_eq!((a["codec"].as_str(), b["codec"].as_str()), (Some("none"), Some("lz4")));
    assert_eq!(a["runtime_bytes"], b["runtime_bytes"]);
    assert!(b["disk_bytes"].as_u64().unwrap() < a["disk_bytes"].as_u64().unwrap() * 3 / 4, "{a} {b}");
    let render = |p: &Path, extra: &[&str]| {
        let (idx, png) = (d.path().join("i.u32"), d.path().join("r.png"));
        let mut args = vec!["render", s(p), "-o", s(&png), "--index-out", s(&idx)];
        args.extend_from_slice(&["--width", "64", "--height", "48", "--stop-depth", "5"]);
        args.extend_from_slice(extra);
        ok(&svocast(&args));
        read_u32s(&idx)
    };
    assert_eq!(render(&plain, &[]), render(&packed, &[]));
    let streamed = ["--stream", "--frames", "2", "--until-loaded"];
    assert_eq!(render(&plain, &streamed), render(&packed, &streamed));
}

/// `render SVO -o PNG --stream --until-loaded` at 640×480 with the time cap
/// `timeout` (seconds) and `extra` flags.
fn until_loaded(svo: &Path, png: &Path, timeout: &str, extra: &[&str]) -> Output {
    let args =
        ["render", s(svo), "-o", s(png), "--stream", "--until-loaded", "--until-loaded-timeout", timeout];
    svocast(&[&args[..], &["--width", "640", "--height", "480"], extra].concat())
}

/// Issue 15 row 1: `--until-loaded` with no budget ends, the load finished, on
/// the bundled bunny (default pages, and 16-node pages, whose 185,702 links
/// once made every 32-page step cost 48 ms of selection: two minutes), the
/// decimated dragon and (with `SVOCAST_DRAGON`) the full one, at 10 levels.
#[test]
fn until_loaded_with_no_budget_finishes_the_load() {
    let d = tempfile::tempdir().unwrap();
    let dragon = common::data("stanford-dragon/dragon_vrip_res3.ply.gz");
    let full = common::full_dragon("until_loaded_with_no_budget_finishes_the_load");
    let mut models =
        vec![(bunny(), "10", "4096"), (bunny(), "9", "16"), (common::arg(&dragon), "10", "4096")];
    models.extend(full.map(|p| (common::arg(&p), "10", "4096")));
    for (k, (mesh, levels, page_size)) in models.iter().enumerate() {
        let svo = d.path().join(format!("m{k}.svo"));
        ok(&svocast(&["voxelize", mesh, "-o", s(&svo), "--levels", levels, "--page-size", page_size]));
        let png = d.path().join(format!("m{k}.png"));
        let t0 = std::time::Instant::now();
        let out = ok(&until_loaded(&svo, &png, "120", &["--json"]));
        let j: serde_json::Value = serde_json::from_str(out.lines().last().unwrap()).unwrap();
        let what = format!("{mesh} at {levels} levels, pages of {page_size}: {j}");
        assert_eq!(j["pending_loads"], 0, "{what}");
        assert!(j["loaded_after_s"].as_f64().is_some(), "{what}");
        assert!(j["pages_read"].as_u64().unwrap() > 0 && png.is_file(), "{what}");
        eprintln!("{what}: ended in {:.2} s", t0.elapsed().as_secs_f64());
    }
}

/// Issue 15 row 1: `--until-loaded` has a time cap; reaching it is an error
/// saying so, and no picture is written that could pass for the finished load.
#[test]
fn until_loaded_gives_up_at_its_timeout_with_an_error() {
    let d = tempfile::tempdir().unwrap();
    let svo = d.path().join("b.svo");
    ok(&svocast(&["voxelize", &bunny(), "-o", s(&svo), "--levels", "9", "--page-size", "16"]));
    let png = d.path().join("b.png");
    let o = until_loaded(&svo, &png, "0", &[]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(
        err.contains("b.svo") && err.contains("did not finish within the 0 s of --until-loaded-timeout"),
        "{err}"
    );
    assert!(!err.contains("panicked") && !png.exists(), "{err}");
    for bad in ["-1", "nan", "x"] {
        let o = svocast(&[
            "render",
            s(&svo),
            "-o",
            s(&png),
            "--stream",
            "--until-loaded",
            "--until-loaded-timeout",
            bad,
        ]);
        assert_eq!(o.status.code(), Some(2), "--until-loaded-timeout {bad}");
    }
}
