//! Conservative voxelization: every voxel whose closed cube overlaps the
//! triangle.
//!
//! Candidates are enumerated column by column along the triangle's dominant
//! normal axis w: for each u-slab the v-range of the triangle within it, and for
//! each (u, v) column the w-range of the triangle's plane over it. That keeps
//! the work proportional to the voxels touched (a box-bounds scan would be
//! quadratic in a long diagonal sliver's length), and the exact triangle/box
//! test then decides each candidate.

use super::tribox::{closest_bary, tri_box_overlap};
use super::{cell_range, Grid, Rec, Region, BOX_EPS, RANGE_EPS};
use crate::mesh::Mesh;
use glam::DVec3;

/// Appends one record per voxel of `region` that triangle `t` touches.
pub(crate) fn triangle(
    grid: &Grid,
    mesh: &Mesh,
    t: usize,
    region: &Region,
    varying: bool,
    out: &mut Vec<Rec>,
) {
    let p = grid.triangle(mesh, t);
    let lo = p[0].min(p[1]).min(p[2]);
    let hi = p[0].max(p[1]).max(p[2]);
    let mut range = [(0u32, 0u32); 3];
    for k in 0..3 {
        match cell_range(lo[k], hi[k], region.lo[k], region.hi[k]) {
            Some(r) => range[k] = r,
            None => return,
        }
    }
    let n = (p[1] - p[0]).cross(p[2] - p[0]);
    let an = n.abs();
    let w = if an.x >= an.y && an.x >= an.z {
        0
    } else if an.y >= an.z {
        1
    } else {
        2
    };
    let (u, v) = ((w + 1) % 3, (w + 2) % 3);
    // The plane bounds w only when it is far from parallel to w; otherwise
    // (degenerate triangles) the whole w extent is scanned.
    let use_plane = an[w] > 1e-12 * (an.x + an.y + an.z) && an[w] > 0.0;
    let d = n.dot(p[0]);
    let flat = (!varying).then(|| mesh.color_at(t, glam::Vec3::splat(1.0 / 3.0)));
    let half = 0.5 + BOX_EPS;

    for iu in range[u].0..=range[u].1 {
        let (s0, s1) = (iu as f64 - RANGE_EPS, iu as f64 + 1.0 + RANGE_EPS);
        let Some((vlo, vhi)) = slab_range(&p, u, v, s0, s1) else {
            continue;
        };
        let Some((v0, v1)) = cell_range(vlo, vhi, range[v].0, range[v].1) else {
            continue;
        };
        for iv in v0..=v1 {
            let (wlo, whi) = if use_plane {
                let (t0, t1) = (iv as f64 - RANGE_EPS, iv as f64 + 1.0 + RANGE_EPS);
                let mut a = f64::INFINITY;
                let mut b = f64::NEG_INFINITY;
                for su in [s0, s1] {
                    for tv in [t0, t1] {
                        let x = (d - n[u] * su - n[v] * tv) / n[w];
                        a = a.min(x);
                        b = b.max(x);
                    }
                }
                (a.max(lo[w]), b.min(hi[w]))
            } else {
                (lo[w], hi[w])
            };
            let Some((w0, w1)) = cell_range(wlo, whi, range[w].0, range[w].1) else {
                continue;
            };
            for iw in w0..=w1 {
                let mut c = [0u32; 3];
                c[u] = iu;
                c[v] = iv;
                c[w] = iw;
                let centre = DVec3::new(c[0] as f64, c[1] as f64, c[2] as f64) + 0.5;
                if !tri_box_overlap(centre, half, &p) {
                    continue;
                }
                let color = match flat {
                    Some(f) => f,
                    None => mesh.color_at(t, closest_bary(centre, &p).as_vec3()),
                };
                out.push(Rec { key: grid.key(c), tri: t as u32, color });
            }
        }
    }
}

/// The v-extent of the triangle's part with u in [s0, s1], if any.
fn slab_range(p: &[DVec3; 3], u: usize, v: usize, s0: f64, s1: f64) -> Option<(f64, f64)> {
    let mut a = f64::INFINITY;
    let mut b = f64::NEG_INFINITY;
    for i in 0..3 {
        let (x, y) = (p[i], p[(i + 1) % 3]);
        if x[u] >= s0 && x[u] <= s1 {
            a = a.min(x[v]);
            b = b.max(x[v]);
        }
        for s in [s0, s1] {
            if (x[u] - s) * (y[u] - s) < 0.0 {
                let t = (s - x[u]) / (y[u] - x[u]);
                let q = x[v] + t * (y[v] - x[v]);
                a = a.min(q);
                b = b.max(q);
            }
        }
    }
    (a <= b).then_some((a, b))
}
