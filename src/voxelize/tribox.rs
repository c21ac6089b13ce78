//! Triangle/box overlap (Akenine-Möller's separating-axis test) and the closest
//! point of a triangle, both in f64 grid coordinates.
//!
//! f64 because grid coordinates reach 2²¹ and the 13 axis projections subtract
//! nearly equal products; in f32 a triangle lying in a voxel face would land on
//! either side at random.

use glam::DVec3;

/// Whether the closed axis-aligned cube of half-edge `half` centred on `c`
/// overlaps the closed triangle `tri` (degenerate triangles included: a zero
/// cross-product axis never separates, so segments and points fall back to the
/// remaining axes, which suffice for them).
pub fn tri_box_overlap(c: DVec3, half: f64, tri: &[DVec3; 3]) -> bool {
    let v = [tri[0] - c, tri[1] - c, tri[2] - c];
    // Box face normals first: the cheapest and most often separating.
    for k in 0..3 {
        let lo = v[0][k].min(v[1][k]).min(v[2][k]);
        let hi = v[0][k].max(v[1][k]).max(v[2][k]);
        if lo > half || hi < -half {
            return false;
        }
    }
    let e = [v[1] - v[0], v[2] - v[1], v[0] - v[2]];
    // The triangle's plane.
    let n = e[0].cross(e[1]);
    let d = n.dot(v[0]);
    let r = half * (n.x.abs() + n.y.abs() + n.z.abs());
    if d.abs() > r {
        return false;
    }
    // The nine cross products of box axes and triangle edges.
    let axes = [DVec3::X, DVec3::Y, DVec3::Z];
    for edge in &e {
        for unit in &axes {
            let a = unit.cross(*edge);
            let p0 = a.dot(v[0]);
            let p1 = a.dot(v[1]);
            let p2 = a.dot(v[2]);
            let rad = half * (a.x.abs() + a.y.abs() + a.z.abs());
            if p0.min(p1).min(p2) > rad || p0.max(p1).max(p2) < -rad {
                return false;
            }
        }
    }
    true
}

/// Barycentric weights (of `tri[0..3]`) of the point of the closed triangle
/// closest to `p` (Ericson, Real-Time Collision Detection 5.1.5). A degenerate
/// triangle gives the weights of one of its closest points.
pub fn closest_bary(p: DVec3, tri: &[DVec3; 3]) -> DVec3 {
    let [a, b, c] = *tri;
    let ab = b - a;
    let ac = c - a;
    let ap = p - a;
    let d1 = ab.dot(ap);
    let d2 = ac.dot(ap);
    if d1 <= 0.0 && d2 <= 0.0 {
        return DVec3::X;
    }
    let bp = p - b;
    let d3 = ab.dot(bp);
    let d4 = ac.dot(bp);
    if d3 >= 0.0 && d4 <= d3 {
        return DVec3::Y;
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        let denom = d1 - d3;
        let v = if denom > 0.0 { d1 / denom } else { 0.0 };
        return DVec3::new(1.0 - v, v, 0.0);
    }
    let cp = p - c;
    let d5 = ab.dot(cp);
    let d6 = ac.dot(cp);
    if d6 >= 0.0 && d5 <= d6 {
        return DVec3::Z;
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        let denom = d2 - d6;
        let w = if denom > 0.0 { d2 / denom } else { 0.0 };
        return DVec3::new(1.0 - w, 0.0, w);
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
        let denom = (d4 - d3) + (d5 - d6);
        let w = if denom > 0.0 { (d4 - d3) / denom } else { 0.0 };
        return DVec3::new(0.0, 1.0 - w, w);
    }
    let sum = va + vb + vc;
    if sum.abs() < f64::MIN_POSITIVE {
        return DVec3::new(1.0, 0.0, 0.0);
    }
    let v = vb / sum;
    let w = vc / sum;
    DVec3::new(1.0 - v - w, v, w)
}

#[cfg(test)]
mod tests {
    use super::*;

    use super::super::testing::overlap_by_clipping;

    struct Lcg(u64);
    impl Lcg {
        fn next(&mut self) -> f64 {
            self.0 = self.0.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (self.0 >> 11) as f64 / (1u64 << 53) as f64
        }
        fn point(&mut self, s: f64) -> DVec3 {
            DVec3::new(self.next(), self.next(), self.next()) * s - DVec3::splat(s / 2.0)
        }
    }

    #[test]
    fn sat_agrees_with_clipping_on_random_triangles() {
        let mut rng = Lcg(7);
        let mut hits = 0;
        for i in 0..200_000 {
            // Mix of big, small and sliver triangles around a unit box.
            let s = [0.6, 2.0, 4.0][i % 3];
            let a = rng.point(s);
            let b = if i % 7 == 0 { a + rng.point(0.01) } else { rng.point(s) };
            let c = rng.point(s);
            let tri = [a, b, c];
            let sat = tri_box_overlap(DVec3::ZERO, 0.5, &tri);
            // Cases within a hair of touching may legitimately differ; the
            // reference is evaluated on slightly shrunk and grown boxes.
            let grown = overlap_by_clipping(DVec3::ZERO, 0.5 + 1e-9, &tri);
            let shrunk = overlap_by_clipping(DVec3::ZERO, 0.5 - 1e-9, &tri);
            if shrunk {
                assert!(sat, "missed overlap {tri:?}");
            }
            if !grown {
                assert!(!sat, "false overlap {tri:?}");
            }
            hits += sat as u32;
        }
        assert!(hits > 20_000 && hits < 190_000, "{hits}");
    }

    #[test]
    fn touching_faces_edges_and_corners_overlap() {
        let h = 0.5;
        // Triangle lying in the box's +x face plane.
        let t = [DVec3::new(0.5, -0.2, -0.2), DVec3::new(0.5, 0.3, -0.2), DVec3::new(0.5, 0.0, 0.3)];
        assert!(tri_box_overlap(DVec3::ZERO, h, &t));
        // Touching only at a corner.
        let t = [DVec3::new(0.5, 0.5, 0.5), DVec3::new(2.0, 0.5, 0.5), DVec3::new(0.5, 2.0, 3.0)];
        assert!(tri_box_overlap(DVec3::ZERO, h, &t));
        // Just past the corner along the diagonal.
        let t = [DVec3::new(0.6, 0.6, 0.6), DVec3::new(2.0, 0.6, 0.6), DVec3::new(0.6, 2.0, 3.0)];
        assert!(!tri_box_overlap(DVec3::ZERO, h, &t));
        // A plane slicing near the corner but missing it: only the plane test separates.
        let t = [DVec3::new(1.6, 0.0, 0.0), DVec3::new(0.0, 1.6, 0.0), DVec3::new(0.0, 0.0, 1.6)];
        assert!(!tri_box_overlap(DVec3::ZERO, h, &t));
        // Degenerate: a point inside, a segment through, a segment outside.
        let p = DVec3::new(0.1, 0.2, 0.3);
        assert!(tri_box_overlap(DVec3::ZERO, h, &[p, p, p]));
        let s = [DVec3::new(-2.0, 0.1, 0.1), DVec3::new(2.0, 0.1, 0.1)];
        assert!(tri_box_overlap(DVec3::ZERO, h, &[s[0], s[1], s[1]]));
        let s = [DVec3::new(-2.0, 0.9, 0.1), DVec3::new(0.0, 2.0, 0.1)];
        assert!(!tri_box_overlap(DVec3::ZERO, h, &[s[0], s[1], s[0]]));
    }

    #[test]
    fn closest_point_is_closest() {
        let mut rng = Lcg(11);
        for _ in 0..20_000 {
            let tri = [rng.point(2.0), rng.point(2.0), rng.point(2.0)];
            let p = rng.point(3.0);
            let b = closest_bary(p, &tri);
            assert!(b.min_element() >= -1e-12 && (b.element_sum() - 1.0).abs() < 1e-9);
            let q = tri[0] * b.x + tri[1] * b.y + tri[2] * b.z;
            let d = (q - p).length();
            // No point of a dense sampling is closer.
            for i in 0..=20 {
                for j in 0..=(20 - i) {
                    let (u, v) = (i as f64 / 20.0, j as f64 / 20.0);
                    let s = tri[0] * (1.0 - u - v) + tri[1] * u + tri[2] * v;
                    assert!((s - p).length() >= d - 1e-9);
                }
            }
        }
    }
}
