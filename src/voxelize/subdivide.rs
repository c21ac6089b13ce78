//! The thesis's voxelization by triangle subdivision (3.1.2); the stop rules are
//! discussed in the module doc of [`super`].

use super::tribox::tri_box_overlap;
use super::{Grid, Rec, Region, BOX_EPS};
use crate::mesh::Mesh;
use glam::{DVec3, Vec3};

/// When a sub-triangle is small enough to emit its vertex voxels.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Stop {
    /// The thesis's rule: vertex voxels pairwise 26-adjacent (or equal).
    Thesis,
    /// Vertex voxels span at most two face-adjacent cells.
    FaceAdjacent,
}

/// Below this longest edge (in voxels) subdivision stops regardless: a
/// triangle across a grid edge never meets the face-adjacency rule, and float
/// midpoints stop shrinking eventually.
const MIN_EDGE: f64 = 0.25;

#[derive(Clone, Copy)]
struct Sub {
    p: [DVec3; 3],
    /// Barycentrics of each vertex in the original triangle.
    b: [DVec3; 3],
}

/// Per-thread buffers reused across triangles.
#[derive(Default)]
pub(crate) struct Scratch {
    stack: Vec<Sub>,
    emitted: Vec<(u64, [u8; 3])>,
}

/// Appends one record per voxel of `region` that triangle `t` marks; a
/// triangle's own samples in one voxel are averaged into one record.
#[allow(clippy::too_many_arguments)]
pub(crate) fn triangle(
    grid: &Grid,
    mesh: &Mesh,
    t: usize,
    region: &Region,
    varying: bool,
    stop: Stop,
    scratch: &mut Scratch,
    out: &mut Vec<Rec>,
) {
    let flat = (!varying).then(|| mesh.color_at(t, Vec3::splat(1.0 / 3.0)));
    let color = |b: DVec3| match flat {
        Some(f) => f,
        None => mesh.color_at(t, b.as_vec3()),
    };
    let Scratch { stack, emitted } = scratch;
    stack.clear();
    emitted.clear();
    stack.push(Sub { p: grid.triangle(mesh, t), b: [DVec3::X, DVec3::Y, DVec3::Z] });
    while let Some(s) = stack.pop() {
        let c = s.p.map(|v| grid.cell(v));
        let mut clo = c[0];
        let mut chi = c[0];
        for ci in &c[1..] {
            for k in 0..3 {
                clo[k] = clo[k].min(ci[k]);
                chi[k] = chi[k].max(ci[k]);
            }
        }
        // The sub-triangle lies within its vertex cells' box: prune it when that
        // misses the region.
        if (0..3).any(|k| chi[k] < region.lo[k] || clo[k] > region.hi[k]) {
            continue;
        }
        let spans = [0, 1, 2].map(|k| chi[k] - clo[k]);
        let neighbours = spans.iter().all(|&s| s <= 1);
        let done = match stop {
            Stop::Thesis => neighbours,
            Stop::FaceAdjacent => neighbours && spans.iter().sum::<u32>() <= 1,
        };
        let e = [s.p[1] - s.p[0], s.p[2] - s.p[1], s.p[0] - s.p[2]];
        let l = e.map(|e| e.length_squared());
        let tiny = l[0].max(l[1]).max(l[2]) < MIN_EDGE * MIN_EDGE;
        if done || tiny {
            for i in 0..3 {
                if region.contains(c[i]) {
                    emitted.push((grid.key(c[i]), color(s.b[i])));
                }
            }
            if !done {
                // Edges below a quarter voxel: the box is at most 2×2×2; add the
                // cells other than vertex cells that the leaf actually touches.
                let centroid = (s.b[0] + s.b[1] + s.b[2]) / 3.0;
                for x in clo[0]..=chi[0] {
                    for y in clo[1]..=chi[1] {
                        for z in clo[2]..=chi[2] {
                            let q = [x, y, z];
                            if c.contains(&q) || !region.contains(q) {
                                continue;
                            }
                            let centre = DVec3::new(x as f64, y as f64, z as f64) + 0.5;
                            if tri_box_overlap(centre, 0.5 + BOX_EPS, &s.p) {
                                emitted.push((grid.key(q), color(centroid)));
                            }
                        }
                    }
                }
            }
            continue;
        }
        // Bisect the longest edge (the shortest median runs to its midpoint).
        let i = if l[0] >= l[1] && l[0] >= l[2] {
            0
        } else if l[1] >= l[2] {
            1
        } else {
            2
        };
        let (j, k) = ((i + 1) % 3, (i + 2) % 3);
        let mp = (s.p[i] + s.p[j]) * 0.5;
        let mb = (s.b[i] + s.b[j]) * 0.5;
        stack.push(Sub { p: [s.p[i], mp, s.p[k]], b: [s.b[i], mb, s.b[k]] });
        stack.push(Sub { p: [mp, s.p[j], s.p[k]], b: [mb, s.b[j], s.b[k]] });
    }
    emitted.sort_unstable_by_key(|e| e.0);
    let mut i = 0;
    while i < emitted.len() {
        let key = emitted[i].0;
        let mut sum = [0u32; 3];
        let mut n = 0u32;
        while i < emitted.len() && emitted[i].0 == key {
            for k in 0..3 {
                sum[k] += emitted[i].1[k] as u32;
            }
            n += 1;
            i += 1;
        }
        out.push(Rec { key, tri: t as u32, color: sum.map(|s| ((s + n / 2) / n) as u8) });
    }
}
