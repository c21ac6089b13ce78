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

fn read_u32s(p: &Path) -> Vec<u32> {
    std::fs::read(p).unwrap().chunks_exact(4).map(|c| u32::from_le_bytes(c.try_into().unwrap())).collect()
}

#[test]
fn a_streamed_render_under_a_budget_fills_in_to_the_full_load() {
    let d = tempfile::tempdir().unwrap();
    let svo = d.path().join("b.svo");
    ok(&svocast(&["voxelize", &bunny(), "-o", s(&svo), "--levels", "8", "--page-size", "256"]));
    let info: serde_json::Value =
        serde_json::from_str(ok(&svocast(&["info", s(&svo), "--json"])).lines().last().unwrap()).unwrap();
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
    let info: serde_json::Value =
        serde_json::from_str(ok(&svocast(&["info", s(&svo), "--json"])).lines().last().unwrap()).unwrap();
    let mut bytes = std::fs::read(&svo).unwrap();
    let n = bytes.len();
    // A bit in page 1, which holds coarse subspaces every view loads.
    let nodes_start = svocast::store::file::SvoFile::open(&svo).unwrap().node_offset() as usize;
    assert!(nodes_start + 16 * info["nodes"].as_u64().unwrap() as usize <= n);
    bytes[nodes_start + 128 * 16 + 21] ^= 0x08;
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
