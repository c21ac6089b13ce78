//! Frame tracing throughput of the traversals on the bundled bunny (9 levels,
//! 512×384, framed view), in rays per second.
use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use svocast::mesh::Mesh;
use svocast::octree::Octree;
use svocast::render::{trace_frame_with, Camera, Frame, Targets};
use svocast::traverse::packet::Packet;
use svocast::traverse::packet_fast::PacketFast;
use svocast::traverse::scalar::Scalar;
use svocast::traverse::Traversal;
use svocast::voxelize::{voxelize, Method, Options};

fn bench_one<T: Traversal>(
    c: &mut criterion::BenchmarkGroup<'_, criterion::measurement::WallTime>,
    t: &Octree,
) {
    let cam = Camera::framing(&t.root, 512, 384);
    let mut frame = Frame::default();
    let targets = Targets { depth: true, cost: false };
    c.bench_function(T::NAME, |b| {
        b.iter(|| trace_frame_with::<T, _>(t, &cam, t.levels, targets, &mut frame))
    });
}

fn traversal(c: &mut Criterion) {
    let opts = Options { levels: 9, method: Method::Conservative, progress: false };
    let tree = voxelize(&Mesh::bundled(), &opts).expect("bundled bunny voxelizes");
    let mut g = c.benchmark_group("bunny-9-512x384");
    g.throughput(Throughput::Elements(512 * 384));
    g.sample_size(20);
    bench_one::<Scalar>(&mut g, &tree);
    bench_one::<Packet>(&mut g, &tree);
    bench_one::<PacketFast>(&mut g, &tree);
    g.finish();
}

criterion_group!(benches, traversal);
criterion_main!(benches);
