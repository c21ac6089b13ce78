//! Frame tracing throughput of the traversals, in rays per second: the bundled
//! bunny (9 levels, 512×384, framed view) always, and the packet traversal's
//! speed target, the Stanford dragon at 10 levels and 1024×768, when
//! `$SVOCAST_DRAGON` names `dragon_vrip.ply.gz` (and says it skips it otherwise);
//! and what level of detail costs (`--lod 1`, `packet-fast`): the same mesh
//! voxelized four levels apart, the same camera and pixels, the bunny at 6 and
//! 10 levels and, with `$SVOCAST_DRAGON`, the dragon at 8 and 12 (issue 14's
//! bullet; `tools/lod_cost.py` sweeps the camera's distance).
use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use std::path::PathBuf;
use svocast::mesh::Mesh;
use svocast::octree::Octree;
use svocast::render::{trace_frame_with, Camera, Frame, Targets};
use svocast::traverse::packet::Packet;
use svocast::traverse::packet_fast::PacketFast;
use svocast::traverse::scalar::Scalar;
use svocast::traverse::Traversal;
use svocast::voxelize::{Method, Options};

fn bench_one<T: Traversal>(
    c: &mut criterion::BenchmarkGroup<'_, criterion::measurement::WallTime>,
    t: &Octree,
    (w, h): (u32, u32),
) {
    let cam = Camera::framing(&t.root, w, h);
    let mut frame = Frame::default();
    let targets = Targets { depth: false, cost: false, ..Targets::default() };
    c.bench_function(T::NAME, |b| {
        b.iter(|| trace_frame_with::<T, _>(t, &cam, t.levels, targets, &mut frame))
    });
}

fn group(c: &mut Criterion, name: &str, tree: &Octree, size: (u32, u32), samples: usize) {
    let mut g = c.benchmark_group(name);
    g.throughput(Throughput::Elements(size.0 as u64 * size.1 as u64));
    g.sample_size(samples);
    bench_one::<Scalar>(&mut g, tree, size);
    bench_one::<Packet>(&mut g, tree, size);
    bench_one::<PacketFast>(&mut g, tree, size);
    g.finish();
}

/// `packet-fast` with `--lod 1` on `mesh` voxelized at each of `levels`, one
/// benchmark per tree, from the framing of the deepest tree's root cube (the
/// trees share it).
fn lod_group(
    c: &mut Criterion,
    name: &str,
    mesh: &Mesh,
    levels: [u32; 2],
    (w, h): (u32, u32),
    samples: usize,
) {
    let trees = levels.map(|l| {
        let opts = Options { levels: l, method: Method::Conservative, progress: None };
        Octree::from_mesh(mesh, &opts).unwrap_or_else(|e| panic!("{name}: {e}"))
    });
    let cam = Camera::framing(&trees[1].root, w, h);
    let targets = Targets { depth: false, cost: false, lod: 1.0, ..Targets::default() };
    let mut frame = Frame::default();
    let mut g = c.benchmark_group(name);
    g.throughput(Throughput::Elements(w as u64 * h as u64));
    g.sample_size(samples);
    for t in &trees {
        g.bench_function(format!("{} levels", t.levels), |b| {
            b.iter(|| trace_frame_with::<PacketFast, _>(t, &cam, t.levels, targets, &mut frame))
        });
    }
    g.finish();
}

fn traversal(c: &mut Criterion) {
    let opts = Options { levels: 9, method: Method::Conservative, progress: None };
    let tree = Octree::from_mesh(&Mesh::bundled(), &opts).expect("bundled bunny voxelizes");
    group(c, "bunny-9-512x384", &tree, (512, 384), 20);
    lod_group(c, "lod-bunny-512x384", &Mesh::bundled(), [6, 10], (512, 384), 20);
    let Some(dragon) = std::env::var_os("SVOCAST_DRAGON").map(PathBuf::from) else {
        eprintln!(
            "skipping the dragon benchmark: SVOCAST_DRAGON is not set (the path of dragon_vrip.ply.gz)"
        );
        return;
    };
    let mesh = Mesh::load(&dragon).unwrap_or_else(|e| panic!("SVOCAST_DRAGON: {e}"));
    let opts = Options { levels: 10, ..opts };
    let tree = Octree::from_mesh(&mesh, &opts).expect("the dragon voxelizes");
    group(c, "dragon-10-1024x768", &tree, (1024, 768), 10);
    lod_group(c, "lod-dragon-1024x768", &mesh, [8, 12], (1024, 768), 10);
}

criterion_group!(benches, traversal);
criterion_main!(benches);
