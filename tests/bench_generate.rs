//! `svocast generate` and `svocast bench` through the binary.

use std::process::{Command, Output};
use svocast::traverse::Algo;

fn svocast(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_svocast")).args(args).output().expect("runs")
}

fn ok(o: &Output) -> String {
    let (out, err) = (String::from_utf8_lossy(&o.stdout), String::from_utf8_lossy(&o.stderr));
    assert!(o.status.success(), "failed: {out}\n{err}");
    assert!(!err.contains("panicked"), "{err}");
    out.into_owned()
}

#[test]
fn generate_writes_a_loadable_coloured_obj() {
    let d = tempfile::tempdir().unwrap();
    let p = d.path().join("hairball.obj");
    ok(&svocast(&["generate", "hairball", "-o", p.to_str().unwrap(), "--strands", "40", "--seed", "5"]));
    let mesh = svocast::mesh::Mesh::load(&p).unwrap();
    assert!(mesh.triangles.len() > 1000);
    assert_eq!(mesh.colors.len(), mesh.positions.len());
    assert!(mesh.colors.iter().any(|c| c != &mesh.colors[0]), "a colour ramp, not one colour");
    // Only the renamed file is left behind.
    assert_eq!(std::fs::read_dir(d.path()).unwrap().count(), 1);
    let again = d.path().join("again.obj");
    ok(&svocast(&["generate", "hairball", "-o", again.to_str().unwrap(), "--strands", "40", "--seed", "5"]));
    assert_eq!(std::fs::read(&p).unwrap(), std::fs::read(&again).unwrap(), "deterministic for a seed");
}

#[test]
fn bench_json_has_a_record_per_model_algo_and_resolution_and_draws_a_chart() {
    let d = tempfile::tempdir().unwrap();
    let chart = d.path().join("chart.png");
    let out = ok(&svocast(&[
        "bench",
        "--levels",
        "5",
        "--frames",
        "2",
        "--resolutions",
        "64x48,32x24",
        "--strands",
        "30",
        "--threads",
        "1",
        "--warmup",
        "0.01",
        "--json",
        "--chart",
        chart.to_str().unwrap(),
    ]));
    let records: Vec<serde_json::Value> =
        out.lines().map(|l| serde_json::from_str(l).expect("JSON line")).collect();
    assert_eq!(records.len(), 2 * Algo::ALL.len() * 2, "{out}");
    for r in &records {
        for key in [
            "model",
            "algo",
            "width",
            "height",
            "fps",
            "mrays_per_s",
            "disk_bytes",
            "runtime_bytes",
            "threads",
            "levels",
            "cpu",
        ] {
            assert!(r.get(key).is_some(), "record has {key}: {r}");
        }
        assert!(r["fps"].as_f64().unwrap() > 0.0 && r["disk_bytes"].as_u64().unwrap() > 0);
        assert_eq!(r["levels"], 5);
        assert_eq!(r["threads"], 1);
        assert_eq!(r["warmup_s"].as_f64(), Some(f64::from(0.01f32)));
        assert!(r["warmup_frames"].as_u64().unwrap() >= 1, "one warm-up frame at least: {r}");
    }
    for algo in Algo::ALL {
        for model in ["bundled bunny", "hairball"] {
            for (w, h) in [(64, 48), (32, 24)] {
                assert!(
                    records.iter().any(|r| r["algo"] == algo.name()
                        && r["model"] == model
                        && r["width"] == w
                        && r["height"] == h),
                    "{model} {} {w}x{h}",
                    algo.name()
                );
            }
        }
    }
    let img = image::open(&chart).unwrap();
    assert!(img.width() > 100 && img.height() > 100);
}

#[test]
fn bench_prints_the_table() {
    let out = ok(&svocast(&[
        "bench",
        "--levels",
        "4",
        "--frames",
        "1",
        "--resolutions",
        "16x12",
        "--strands",
        "10",
    ]));
    assert!(out.contains("disk memory size") && out.contains("run-time memory size"), "{out}");
    for algo in Algo::ALL {
        assert!(out.contains(&format!("frames/sec, {}, 16x12", algo.name())), "{out}");
    }
}
