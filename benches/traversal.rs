//! Frame tracing throughput of the traversals, in rays per second: the bundled
//! bunny (9 levels, 512×384, framed view) always, and the packet traversal's
//! speed target, the Stanford dragon at 10 levels and 1024×768, when
//! `$SVOCAST_DRAGON` names `dragon_vrip.ply.gz` (and says it skips it otherwise).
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

fn traversal(c: &mut Criterion) {
    let opts = Options { levels: 9, method: Method::Conservative, progress: None };
    let tree = Octree::from_mesh(&Mesh::bundled(), &opts).expect("bundled bunny voxelizes");
    group(c, "bunny-9-512x384", &tree, (512, 384), 20);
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
}

criterion_group!(benches, traversal);
criterion_main!(benches);
