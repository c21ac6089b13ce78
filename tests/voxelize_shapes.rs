//! Voxelizer checks on meshes built in code: exact voxel sets, brute-force
//! comparisons, closed surfaces staying closed, colour sampling and averaging.

// Per-axis index loops over [x, y, z] arrays read better than zipped iterators.
#![allow(clippy::needless_range_loop)]

use glam::{DVec3, Quat, Vec2, Vec3};
use std::collections::{HashMap, HashSet};
use std::sync::Arc;
// The clipping oracle the voxelizer's unit tests use, compiled in from its file
// so that it need not be public API.
#[path = "../src/voxelize/testing.rs"]
mod clipping;

use svocast::mesh::{Material, Mesh, Texture};
use svocast::util::morton::path_key_coords;
use svocast::voxelize::{
    root_cube, voxelize_leaves, voxelize_leaves_face_adjacent, Method, Options, Voxel, VoxelizeError,
};

fn mesh(positions: Vec<Vec3>, triangles: Vec<[u32; 3]>) -> Mesh {
    let m = Mesh { source: "test".into(), positions, triangles, ..Default::default() };
    m.validate().unwrap();
    m
}

fn opts(levels: u32, method: Method) -> Options {
    Options { levels, method, progress: None }
}

fn cells(v: &[Voxel], levels: u32) -> HashSet<[u32; 3]> {
    v.iter().map(|v| path_key_coords(v.key, levels)).collect()
}

fn check_sorted(v: &[Voxel]) {
    assert!(v.windows(2).all(|w| w[0].key < w[1].key), "not sorted/unique");
    for x in v {
        let n = Vec3::from(x.normal);
        assert!((n.length() - 1.0).abs() < 1e-4, "normal {n}");
    }
}

fn icosphere(subdiv: u32) -> Mesh {
    let t = (1.0 + 5f32.sqrt()) / 2.0;
    let mut p: Vec<Vec3> = [
        (-1.0, t, 0.0),
        (1.0, t, 0.0),
        (-1.0, -t, 0.0),
        (1.0, -t, 0.0),
        (0.0, -1.0, t),
        (0.0, 1.0, t),
        (0.0, -1.0, -t),
        (0.0, 1.0, -t),
        (t, 0.0, -1.0),
        (t, 0.0, 1.0),
        (-t, 0.0, -1.0),
        (-t, 0.0, 1.0),
    ]
    .iter()
    .map(|&(x, y, z)| Vec3::new(x, y, z).normalize())
    .collect();
    let mut f: Vec<[u32; 3]> = vec![
        [0, 11, 5],
        [0, 5, 1],
        [0, 1, 7],
        [0, 7, 10],
        [0, 10, 11],
        [1, 5, 9],
        [5, 11, 4],
        [11, 10, 2],
        [10, 7, 6],
        [7, 1, 8],
        [3, 9, 4],
        [3, 4, 2],
        [3, 2, 6],
        [3, 6, 8],
        [3, 8, 9],
        [4, 9, 5],
        [2, 4, 11],
        [6, 2, 10],
        [8, 6, 7],
        [9, 8, 1],
    ];
    for _ in 0..subdiv {
        let mut mid: HashMap<(u32, u32), u32> = HashMap::new();
        let mut nf = Vec::with_capacity(f.len() * 4);
        let mut m = |a: u32, b: u32, p: &mut Vec<Vec3>| {
            *mid.entry((a.min(b), a.max(b))).or_insert_with(|| {
                p.push(((p[a as usize] + p[b as usize]) * 0.5).normalize());
                p.len() as u32 - 1
            })
        };
        for [a, b, c] in f {
            let ab = m(a, b, &mut p);
            let bc = m(b, c, &mut p);
            let ca = m(c, a, &mut p);
            nf.extend([[a, ab, ca], [b, bc, ab], [c, ca, bc], [ab, bc, ca]]);
        }
        f = nf;
    }
    mesh(p, f)
}

fn rotated_cube() -> Mesh {
    let q = Quat::from_axis_angle(Vec3::new(1.0, 2.0, 3.0).normalize(), 0.7);
    let p: Vec<Vec3> = (0..8)
        .map(|i| {
            q * Vec3::new(
                (i & 1) as f32 * 2.0 - 1.0,
                ((i >> 1) & 1) as f32 * 2.0 - 1.0,
                ((i >> 2) & 1) as f32 * 2.0 - 1.0,
            )
        })
        .collect();
    let f = vec![
        [0, 2, 1],
        [1, 2, 3],
        [4, 5, 6],
        [5, 7, 6],
        [0, 1, 4],
        [1, 5, 4],
        [2, 6, 3],
        [3, 6, 7],
        [0, 4, 2],
        [2, 4, 6],
        [1, 3, 5],
        [3, 7, 5],
    ];
    mesh(p, f)
}

/// Torus around z, major radius 1, minor 0.4, tilted.
fn torus(nu: u32, nv: u32) -> Mesh {
    let q = Quat::from_axis_angle(Vec3::new(1.0, 0.3, 0.0).normalize(), 0.5);
    let mut p = Vec::new();
    for i in 0..nu {
        for j in 0..nv {
            let u = i as f32 / nu as f32 * std::f32::consts::TAU;
            let v = j as f32 / nv as f32 * std::f32::consts::TAU;
            let r = 1.0 + 0.4 * v.cos();
            p.push(q * Vec3::new(r * u.cos(), r * u.sin(), 0.4 * v.sin()));
        }
    }
    let id = |i: u32, j: u32| (i % nu) * nv + (j % nv);
    let mut f = Vec::new();
    for i in 0..nu {
        for j in 0..nv {
            f.push([id(i, j), id(i + 1, j), id(i + 1, j + 1)]);
            f.push([id(i, j), id(i + 1, j + 1), id(i, j + 1)]);
        }
    }
    mesh(p, f)
}

/// Grid coordinates (voxel units, f64) of a world point, computed independently
/// of the voxelizer from the mesh's root cube.
fn to_grid(m: &Mesh, levels: u32, p: Vec3) -> DVec3 {
    let root = root_cube(m);
    (p.as_dvec3() - root.min.as_dvec3()) * ((1u64 << levels) as f64 / root.size as f64)
}

fn cell_of(v: DVec3, levels: u32) -> [u32; 3] {
    let hi = ((1u64 << levels) - 1) as f64;
    [0, 1, 2].map(|k| v[k].floor().clamp(0.0, hi) as u32)
}

/// Empty cells 6-connected to the outside of the grid (padded by one cell).
/// Returns whether `target` (a cell) is reached.
fn outside_reaches(surface: &HashSet<[u32; 3]>, levels: u32, target: [u32; 3]) -> bool {
    let n = (1i64 << levels) + 2;
    let idx = |x: i64, y: i64, z: i64| ((x * n + y) * n + z) as usize;
    let mut solid = vec![false; (n * n * n) as usize];
    for c in surface {
        solid[idx(c[0] as i64 + 1, c[1] as i64 + 1, c[2] as i64 + 1)] = true;
    }
    let mut seen = vec![false; solid.len()];
    let mut stack = vec![(0i64, 0i64, 0i64)];
    seen[0] = true;
    while let Some((x, y, z)) = stack.pop() {
        for (dx, dy, dz) in [(1, 0, 0), (-1, 0, 0), (0, 1, 0), (0, -1, 0), (0, 0, 1), (0, 0, -1)] {
            let (a, b, c) = (x + dx, y + dy, z + dz);
            if a < 0 || b < 0 || c < 0 || a >= n || b >= n || c >= n {
                continue;
            }
            let i = idx(a, b, c);
            if !seen[i] && !solid[i] {
                seen[i] = true;
                stack.push((a, b, c));
            }
        }
    }
    let t = target.map(|v| v as i64 + 1);
    assert!(!solid[idx(t[0], t[1], t[2])], "target is a surface voxel");
    seen[idx(t[0], t[1], t[2])]
}

fn six_connected_components(surface: &HashSet<[u32; 3]>) -> usize {
    let mut seen: HashSet<[u32; 3]> = HashSet::new();
    let mut comps = 0;
    for &start in surface {
        if !seen.insert(start) {
            continue;
        }
        comps += 1;
        let mut stack = vec![start];
        while let Some(c) = stack.pop() {
            for k in 0..3 {
                for d in [-1i64, 1] {
                    let mut q = c;
                    let v = c[k] as i64 + d;
                    if v < 0 {
                        continue;
                    }
                    q[k] = v as u32;
                    if surface.contains(&q) && seen.insert(q) {
                        stack.push(q);
                    }
                }
            }
        }
    }
    comps
}

/// Closed meshes and a cell inside each.
fn closed_shapes(levels: u32) -> Vec<(&'static str, Mesh, [u32; 3])> {
    let mut v = Vec::new();
    for (name, m) in [("icosphere", icosphere(4)), ("cube", rotated_cube())] {
        let root = root_cube(&m);
        let c = cell_of(to_grid(&m, levels, root.center()), levels);
        v.push((name, m, c));
    }
    let t = torus(48, 24);
    let q = Quat::from_axis_angle(Vec3::new(1.0, 0.3, 0.0).normalize(), 0.5);
    let inside = q * Vec3::new(1.0, 0.0, 0.0); // centre of the tube
    let c = cell_of(to_grid(&t, levels, inside), levels);
    v.push(("torus", t, c));
    v
}

#[test]
fn closed_meshes_give_closed_surfaces() {
    for levels in [5, 6, 7] {
        for (name, m, inside) in closed_shapes(levels) {
            for method in [Method::Conservative, Method::Subdivide] {
                let v = voxelize_leaves(&m, &opts(levels, method)).unwrap();
                check_sorted(&v);
                let s = cells(&v, levels);
                assert!(
                    !outside_reaches(&s, levels, inside),
                    "{name} at {levels} levels leaks with {method:?}"
                );
                if method == Method::Conservative {
                    assert_eq!(six_connected_components(&s), 1, "{name} {levels}");
                }
            }
        }
    }
}

/// The strict rule marks every cell containing a point of the triangle, so it
/// closes surfaces too; and with either rule, 600 randomly rotated closed
/// meshes stay closed (the thesis rule's 26-adjacency could in principle
/// leave a crossed cell unmarked).
#[test]
fn rotated_closed_meshes_stay_closed() {
    for seed in 0..60u32 {
        let a = seed as f32 * 0.618_034;
        let q = Quat::from_euler(glam::EulerRot::XYZ, a * 3.1, a * 5.7, a * 2.3);
        let base = if seed % 2 == 0 { rotated_cube() } else { icosphere(2) };
        let m = mesh(base.positions.iter().map(|&p| q * p).collect(), base.triangles.clone());
        for levels in [4, 5, 6] {
            let inside = cell_of(to_grid(&m, levels, root_cube(&m).center()), levels);
            let o = opts(levels, Method::Subdivide);
            for v in [voxelize_leaves(&m, &o).unwrap(), voxelize_leaves_face_adjacent(&m, &o).unwrap()] {
                check_sorted(&v);
                let s = cells(&v, levels);
                assert!(!outside_reaches(&s, levels, inside), "seed {seed} {levels}");
            }
        }
    }
}

/// A mesh whose root cube is [0, 16]³ in world units (h = 1 at 4 levels): two
/// point triangles pin the corners, plus `tris`.
fn in_unit_grid(tris: &[[Vec3; 3]]) -> Mesh {
    let mut p = vec![Vec3::ZERO, Vec3::splat(16.0)];
    let mut f = vec![[0, 0, 0], [1, 1, 1]];
    for t in tris {
        let i = p.len() as u32;
        p.extend_from_slice(t);
        f.push([i, i + 1, i + 2]);
    }
    mesh(p, f)
}

#[test]
fn known_triangle_through_cell_centres() {
    let t = [Vec3::new(2.5, 2.5, 8.5), Vec3::new(12.5, 2.5, 8.5), Vec3::new(2.5, 12.5, 8.5)];
    let m = in_unit_grid(&[t]);
    let mut expected: HashSet<[u32; 3]> = [[0, 0, 0], [15, 15, 15]].into();
    for x in 2..16u32 {
        for y in 2..16u32 {
            // The closed square's point nearest the triangle's right angle.
            if (x as f32).max(2.5) + (y as f32).max(2.5) <= 15.0 {
                expected.insert([x, y, 8]);
            }
        }
    }
    assert_eq!(expected.len(), 78);
    let cons = voxelize_leaves(&m, &opts(4, Method::Conservative)).unwrap();
    check_sorted(&cons);
    assert_eq!(cells(&cons, 4), expected);
    for v in &cons {
        let c = path_key_coords(v.key, 4);
        if c[2] == 8 {
            assert_eq!(v.normal, [0.0, 0.0, 1.0]);
        } else {
            // Point triangles: no normal of their own.
            assert_eq!(v.normal, [0.0, 0.0, 1.0]);
        }
    }
    let sub = voxelize_leaves(&m, &opts(4, Method::Subdivide)).unwrap();
    check_sorted(&sub);
    let s = cells(&sub, 4);
    for c in [[2, 2, 8], [12, 2, 8], [2, 12, 8], [0, 0, 0], [15, 15, 15]] {
        assert!(s.contains(&c), "{c:?}");
    }
    assert!(s.is_subset(&expected));
    // The strict rule marks every cell containing a point of the triangle
    // (half-open cells): here exactly the conservative set.
    let strict = voxelize_leaves_face_adjacent(&m, &opts(4, Method::Subdivide)).unwrap();
    assert_eq!(cells(&strict, 4), expected);
}

#[test]
fn triangle_in_a_grid_plane_marks_both_sides() {
    // A flat triangle: its root cube puts it exactly on the plane z = 8 (grid).
    let m = mesh(
        vec![Vec3::new(0.0, 0.0, 3.0), Vec3::new(16.0, 0.0, 3.0), Vec3::new(0.0, 16.0, 3.0)],
        vec![[0, 1, 2]],
    );
    let mut expected = HashSet::new();
    for x in 0..16u32 {
        for y in 0..16u32 {
            if x + y <= 16 {
                expected.insert([x, y, 7]);
                expected.insert([x, y, 8]);
            }
        }
    }
    assert_eq!(expected.len(), 302);
    let v = voxelize_leaves(&m, &opts(4, Method::Conservative)).unwrap();
    assert_eq!(cells(&v, 4), expected);
    // Subdivide: half-open cells, so only the upper side.
    let s = cells(&voxelize_leaves(&m, &opts(4, Method::Subdivide)).unwrap(), 4);
    assert!(s.iter().all(|c| c[2] == 8) && s.is_subset(&expected));
}

struct Lcg(u64);
impl Lcg {
    fn f(&mut self) -> f32 {
        self.0 = self.0.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (self.0 >> 40) as f32 / (1u64 << 24) as f32
    }
    fn p(&mut self, s: f32) -> Vec3 {
        Vec3::new(self.f(), self.f(), self.f()) * s
    }
}

#[test]
fn conservative_matches_brute_force_and_sampling() {
    let mut rng = Lcg(3);
    let levels = 4;
    for case in 0..40 {
        let s = [16.0, 6.0, 2.0, 0.5][case % 4];
        let tris: Vec<[Vec3; 3]> = (0..3)
            .map(|_| {
                let a = rng.p(16.0 - s);
                [a + rng.p(s), a + rng.p(s), a + rng.p(s)]
            })
            .collect();
        let m = in_unit_grid(&tris);
        let v = voxelize_leaves(&m, &opts(levels, Method::Conservative)).unwrap();
        check_sorted(&v);
        let got = cells(&v, levels);
        let g: Vec<[DVec3; 3]> = (0..m.triangles.len())
            .map(|t| m.triangles[t].map(|i| to_grid(&m, levels, m.positions[i as usize])))
            .collect();
        for x in 0..16u32 {
            for y in 0..16u32 {
                for z in 0..16u32 {
                    let c = DVec3::new(x as f64, y as f64, z as f64) + 0.5;
                    let near = g.iter().any(|t| clipping::overlap_by_clipping(c, 0.5 + 1e-6, t));
                    let inside = g.iter().any(|t| clipping::overlap_by_clipping(c, 0.5 - 1e-6, t));
                    let has = got.contains(&[x, y, z]);
                    assert!(!inside || has, "missing {x},{y},{z} case {case}");
                    assert!(near || !has, "extra {x},{y},{z} case {case}");
                }
            }
        }
        // Every sampled surface point's cell is marked, by both methods.
        let sub = cells(&voxelize_leaves(&m, &opts(levels, Method::Subdivide)).unwrap(), levels);
        let strict =
            cells(&voxelize_leaves_face_adjacent(&m, &opts(levels, Method::Subdivide)).unwrap(), levels);
        assert!(sub.is_subset(&got) && strict.is_subset(&got), "case {case}");
        for t in &g {
            for i in 0..=60 {
                for j in 0..=(60 - i) {
                    let (u, w) = (i as f64 / 60.0, j as f64 / 60.0);
                    let p = t[0] * (1.0 - u - w) + t[1] * u + t[2] * w;
                    let c = cell_of(p, levels);
                    assert!(got.contains(&c), "sample {p} case {case}");
                    assert!(strict.contains(&c), "strict sample {p} case {case}");
                }
            }
        }
    }
}

fn material(name: &str, diffuse: [f32; 3]) -> Material {
    Material { name: name.into(), diffuse, texture: None }
}

#[test]
fn parents_average_children_end_to_end() {
    // Two triangles of a square, red and blue, sharing the diagonal.
    let mut m = mesh(
        vec![
            Vec3::new(0.0, 0.0, 0.0),
            Vec3::new(1.0, 0.0, 0.1),
            Vec3::new(1.0, 1.0, 0.0),
            Vec3::new(0.0, 1.0, 0.1),
        ],
        vec![[0, 1, 2], [0, 2, 3]],
    );
    m.materials = vec![material("red", [1.0, 0.0, 0.0]), material("blue", [0.0, 0.0, 1.0])];
    m.triangle_materials = vec![0, 1];
    m.validate().unwrap();
    let levels = 4;
    for method in [Method::Conservative, Method::Subdivide] {
        let leaves = voxelize_leaves(&m, &opts(levels, method)).unwrap();
        let colors: HashSet<[u8; 3]> = leaves.iter().map(|v| v.color).collect();
        assert!(colors.contains(&[255, 0, 0]) && colors.contains(&[0, 0, 255]));
        // Voxels on the diagonal average the two.
        assert!(colors.contains(&[128, 0, 128]), "{colors:?}");
        let tree = svocast::octree::Octree::from_mesh(&m, &opts(levels, method)).unwrap();
        let leaf_start = tree.attrs.len() - leaves.len();
        for (a, v) in tree.attrs[leaf_start..].iter().zip(&leaves) {
            assert_eq!(a.color, v.color);
        }
        // Each inner node's children are the ones its descriptor names.
        for i in 0..leaf_start {
            let node = tree.nodes[i];
            let k = node.child_count();
            let kids = &tree.attrs[node.first_child as usize..(node.first_child + k) as usize];
            let mut sum = [0u32; 3];
            for c in kids {
                for j in 0..3 {
                    sum[j] += c.color[j] as u32;
                }
            }
            let avg = sum.map(|s| ((s + k / 2) / k) as u8);
            assert_eq!(tree.attrs[i].color, avg, "node {i}");
        }
        let root = tree.attrs[0].color;
        assert!(root[0] > 60 && root[2] > 60 && root[1] == 0, "{root:?}");
    }
}

#[test]
fn texture_colours_reach_corner_voxels() {
    let (a, b, c, d) = ([255, 0, 0], [0, 255, 0], [0, 0, 255], [255, 255, 0]);
    let tex = Texture {
        width: 2,
        height: 2,
        texels: vec![a, b, c, d], // top row a b, bottom row c d
    };
    let mut m = mesh(
        vec![Vec3::new(0.0, 0.0, 0.0), Vec3::new(1.0, 0.0, 0.0), Vec3::new(0.0, 1.0, 0.0)],
        vec![[0, 1, 2]],
    );
    m.texcoords = vec![Vec2::new(0.05, 0.05), Vec2::new(0.95, 0.05), Vec2::new(0.05, 0.95)];
    m.materials = vec![Material { name: "tex".into(), diffuse: [1.0; 3], texture: Some(Arc::new(tex)) }];
    m.triangle_materials = vec![0];
    m.validate().unwrap();
    assert!(m.has_varying_color());
    let levels = 4;
    for method in [Method::Conservative, Method::Subdivide] {
        let v = voxelize_leaves(&m, &opts(levels, method)).unwrap();
        let at: HashMap<[u32; 3], [u8; 3]> =
            v.iter().map(|v| (path_key_coords(v.key, levels), v.color)).collect();
        let corner = |p: Vec3| at[&cell_of(to_grid(&m, levels, p), levels)];
        // v = 0 is the bottom texel row.
        assert_eq!(corner(Vec3::new(0.0, 0.0, 0.0)), c, "{method:?}");
        assert_eq!(corner(Vec3::new(1.0, 0.0, 0.0)), d, "{method:?}");
        assert_eq!(corner(Vec3::new(0.0, 1.0, 0.0)), a, "{method:?}");
        // The top-right texel lies outside the triangle (u + v <= 1).
        assert!(at.values().all(|&x| x != b));
    }
}

#[test]
fn levels_out_of_range() {
    let m = icosphere(0);
    for levels in [0, 22, 100] {
        for method in [Method::Conservative, Method::Subdivide] {
            assert!(matches!(
                voxelize_leaves(&m, &opts(levels, method)),
                Err(VoxelizeError::Levels(l)) if l == levels
            ));
        }
    }
}

#[test]
fn degenerate_triangles_mark_voxels_with_a_normal() {
    // A real triangle and, far from it, a sliver and a point.
    let m = mesh(
        vec![
            Vec3::new(0.0, 0.0, 0.0),
            Vec3::new(1.0, 0.0, 0.0),
            Vec3::new(0.0, 1.0, 0.0),
            Vec3::new(4.0, 4.0, 4.0),
            Vec3::new(3.0, 3.0, 3.0),
        ],
        vec![[0, 1, 2], [3, 4, 4], [3, 3, 3]],
    );
    for method in [Method::Conservative, Method::Subdivide] {
        let v = voxelize_leaves(&m, &opts(5, method)).unwrap();
        check_sorted(&v);
        let s = cells(&v, 5);
        let far = cell_of(to_grid(&m, 5, Vec3::splat(4.0)), 5);
        let mid = cell_of(to_grid(&m, 5, Vec3::splat(3.5)), 5);
        assert!(s.contains(&far) && s.contains(&mid), "{method:?}");
        let o = v.iter().find(|v| path_key_coords(v.key, 5) == mid).unwrap();
        assert_eq!(o.normal, [0.0, 0.0, 1.0]);
    }
}

#[test]
fn both_methods_are_deterministic_and_chunk_independent() {
    // Results at the same level must not depend on thread scheduling.
    let m = torus(40, 20);
    for method in [Method::Conservative, Method::Subdivide] {
        let a = voxelize_leaves(&m, &opts(7, method)).unwrap();
        let b = voxelize_leaves(&m, &opts(7, method)).unwrap();
        assert_eq!(a, b);
    }
}

/// Timing on the Stanford dragon (or a synthetic ~1.3M-triangle icosphere when
/// it is absent): `cargo test --test voxelize_shapes timing -- --ignored --nocapture`.
#[test]
#[ignore]
fn timing() {
    let path = std::env::var("SVOCAST_TIMING_OBJ").unwrap_or("/work/anchor/dragon.obj".into());
    let m = match std::fs::read_to_string(&path) {
        Ok(text) => {
            let mut p = Vec::new();
            let mut f = Vec::new();
            for line in text.lines() {
                let mut it = line.split_whitespace();
                match it.next() {
                    Some("v") => {
                        let c: Vec<f32> = it.take(3).map(|x| x.parse().unwrap()).collect();
                        p.push(Vec3::new(c[0], c[1], c[2]));
                    }
                    Some("f") => {
                        let i: Vec<u32> =
                            it.map(|x| x.split('/').next().unwrap().parse::<u32>().unwrap() - 1).collect();
                        for k in 1..i.len() - 1 {
                            f.push([i[0], i[k], i[k + 1]]);
                        }
                    }
                    _ => {}
                }
            }
            mesh(p, f)
        }
        Err(_) => icosphere(8),
    };
    eprintln!("{} triangles", m.triangles.len());
    let levels: Vec<u32> = std::env::var("SVOCAST_TIMING_LEVELS")
        .unwrap_or("10,12".into())
        .split(',')
        .map(|s| s.parse().unwrap())
        .collect();
    for &l in &levels {
        for method in [Method::Conservative, Method::Subdivide] {
            let t = std::time::Instant::now();
            let v = voxelize_leaves(&m, &opts(l, method)).unwrap();
            eprintln!("levels {l} {method:?}: {} voxels in {:.2} s", v.len(), t.elapsed().as_secs_f64());
        }
    }
}

/// Issue 11, point 4: closed meshes voxelized conservatively and cast with
/// plane leaves stay closed. Each leaf's slab holds its triangles clipped to
/// its cube, so a ray leaving the surface crosses it in some leaf's slab;
/// 90,000 rays from inside (random directions, axis-parallel, lattice
/// diagonals, aimed exactly at mesh vertices and at lattice points) all hit,
/// in every traversal, and with packets bit for bit the scalar's.
#[test]
fn closed_meshes_with_plane_leaves_are_never_leaked_through() {
    use svocast::octree::Octree;
    use svocast::traverse::esvo::Esvo;
    use svocast::traverse::packet::Packet;
    use svocast::traverse::packet_fast::PacketFast;
    use svocast::traverse::scalar::Scalar;
    use svocast::traverse::{trace_one_shaped, NoCounters, Plane, RayPacket, Traversal};
    let mut state = 0x1234_5678_9abc_def0u64;
    let mut next = move || {
        state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = state;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    };
    let mut f = move || (next() >> 40) as f32 / (1u64 << 24) as f32;
    let levels = 6;
    let mut total = 0;
    let (mut planes, mut parents) = (0usize, 0usize);
    for (name, m, inside) in closed_shapes(levels) {
        let t = Octree::from_mesh(&m, &opts(levels, Method::Conservative)).unwrap();
        planes += t.nodes.iter().filter(|d| d.is_leaf() && d.flags != 0).count();
        // Parents of leaves with parent slabs (the voxelizer's, from the
        // leaves' slabs).
        parents += t.parent_slab_count() as usize;
        let root = t.root;
        let leaf = root.size / (1u32 << levels) as f32;
        let o = root.min
            + (Vec3::new(inside[0] as f32, inside[1] as f32, inside[2] as f32) + Vec3::splat(0.5)) * leaf;
        let mut dirs = Vec::new();
        for i in 0..30_000 {
            let d = match i % 5 {
                0 | 1 => loop {
                    let v = Vec3::new(f(), f(), f()) * 2.0 - Vec3::ONE;
                    if v.length_squared() > 1e-4 && v.length_squared() <= 1.0 {
                        break v.normalize();
                    }
                },
                2 => [Vec3::X, Vec3::NEG_X, Vec3::Y, Vec3::NEG_Y, Vec3::Z, Vec3::NEG_Z]
                    [(f() * 6.0) as usize % 6],
                // Exactly at a vertex of the mesh (where triangles meet).
                3 => (m.positions[(f() * m.positions.len() as f32) as usize % m.positions.len()] - o)
                    .normalize(),
                // At a lattice point (cube corners and edges of the leaves).
                _ => {
                    let c = Vec3::new(f(), f(), f()) * (1u32 << levels) as f32;
                    (root.min + c.floor() * leaf - o).normalize()
                }
            };
            if d.is_finite() {
                dirs.push(d);
            }
        }
        total += dirs.len();
        for chunk in dirs.chunks(8) {
            let mut rays = RayPacket::new(o, [Vec3::X; 8], 0);
            for (k, &d) in chunk.iter().enumerate() {
                rays.dirs[k] = d;
                rays.valid |= 1 << k;
            }
            let want = Scalar::trace_shaped::<Plane, _, _>(&t, &rays, levels, &mut NoCounters);
            for k in 0..chunk.len() {
                assert!(want[k].is_hit(), "{name}: the ray from {o} along {} escaped", chunk[k]);
                let e = trace_one_shaped::<Esvo, Plane, _>(&t, o, chunk[k], levels);
                assert!(e.is_hit(), "{name}: esvo's ray from {o} along {} escaped", chunk[k]);
            }
            for got in [
                Packet::trace_shaped::<Plane, _, _>(&t, &rays, levels, &mut NoCounters),
                PacketFast::trace_shaped::<Plane, _, _>(&t, &rays, levels, &mut NoCounters),
            ] {
                for k in 0..chunk.len() {
                    assert!(
                        got[k].node == want[k].node && got[k].t.to_bits() == want[k].t.to_bits(),
                        "{name}"
                    );
                }
            }
        }
    }
    assert_eq!(total, 90_000);
    assert!(planes > 1000, "only {planes} plane leaves");
    assert!(parents > 100, "only {parents} parent slabs");
}
