//! A seeded hairball: thin curved tubes tangled through a ball (after the
//! HAIRBALL model of the thesis's section 5.3).
//!
//! Each strand is a smooth random curve, a sum of three sinusoids per axis with
//! random frequencies and phases, squashed into the ball by r ↦ R·r/√(1 + r²)
//! (smooth, one-to-one, and never leaving the ball). It is swept with a small
//! regular polygon kept perpendicular to the curve by parallel transport, so
//! tubes do not twist, and coloured by a ramp along the strand: the thesis gave
//! its hairball a colour ramp texture because the model had no texture
//! coordinates.

use crate::mesh::Mesh;
use crate::util::atomic::AtomicFile;
use glam::Vec3;
use std::io::Write;
use std::path::Path;

/// Hairball parameters. The default voxelizes at 9 levels in a few seconds.
#[derive(Clone, Debug)]
pub struct HairballOptions {
    pub strands: usize,
    pub seed: u64,
    /// Curve segments per strand.
    pub segments: usize,
    /// Sides of the tube's cross-section.
    pub sides: usize,
    /// Radius of the ball the strands fill.
    pub radius: f32,
    /// Tube radius, relative to `radius`.
    pub thickness: f32,
}

impl Default for HairballOptions {
    fn default() -> Self {
        HairballOptions { strands: 1500, seed: 1, segments: 24, sides: 4, radius: 1.0, thickness: 0.003 }
    }
}

/// SplitMix64, so the model depends on the seed alone and not on a crate's
/// generator, which may change between versions.
struct Rng(u64);
impl Rng {
    fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// Uniform in [0, 1).
    fn f32(&mut self) -> f32 {
        (self.next_u64() >> 40) as f32 / (1u64 << 24) as f32
    }
    fn range(&mut self, lo: f32, hi: f32) -> f32 {
        lo + (hi - lo) * self.f32()
    }
}

/// The colour ramp: deep blue through cyan and yellow to red.
fn ramp(u: f32) -> [u8; 3] {
    const STOPS: [[f32; 3]; 5] =
        [[0.10, 0.15, 0.60], [0.10, 0.65, 0.90], [0.35, 0.85, 0.35], [0.95, 0.85, 0.15], [0.85, 0.15, 0.10]];
    let x = u.clamp(0.0, 1.0) * (STOPS.len() - 1) as f32;
    let i = (x as usize).min(STOPS.len() - 2);
    let f = x - i as f32;
    let c = Vec3::from(STOPS[i]).lerp(Vec3::from(STOPS[i + 1]), f);
    c.to_array().map(|v| (v * 255.0).round() as u8)
}

/// One strand's random curve, u ∈ [0, 1].
struct Curve {
    /// Per axis and term: amplitude, angular frequency, phase.
    terms: [[(f32, f32, f32); 3]; 3],
    offset: Vec3,
}

impl Curve {
    fn random(rng: &mut Rng) -> Curve {
        let mut terms = [[(0.0, 0.0, 0.0); 3]; 3];
        for axis in terms.iter_mut() {
            for (j, t) in axis.iter_mut().enumerate() {
                // Lower frequencies carry more amplitude: long smooth arcs with
                // some wiggle, like hair.
                let f = (j + 1) as f32;
                *t =
                    (rng.range(0.6, 1.6) / f, rng.range(1.0, 3.5) * f, rng.range(0.0, std::f32::consts::TAU));
            }
        }
        let offset = Vec3::new(rng.range(-0.5, 0.5), rng.range(-0.5, 0.5), rng.range(-0.5, 0.5));
        Curve { terms, offset }
    }

    fn raw(&self, u: f32) -> Vec3 {
        let a =
            |axis: usize| self.terms[axis].iter().map(|&(amp, f, ph)| amp * (f * u + ph).sin()).sum::<f32>();
        self.offset + Vec3::new(a(0), a(1), a(2))
    }

    fn at(&self, u: f32, radius: f32) -> Vec3 {
        let c = self.raw(u);
        c * (radius / (1.0 + c.length_squared()).sqrt())
    }
}

/// Generates the hairball: the same options give the same mesh, bit for bit.
pub fn hairball(opts: &HairballOptions) -> Mesh {
    let sides = opts.sides.max(3);
    let segments = opts.segments.max(1);
    let ring = sides as u32;
    let tube = opts.thickness * opts.radius;
    let mut rng = Rng(opts.seed ^ 0x6861_6972_6261_6c6c);
    let verts = opts.strands * (segments + 1) * sides;
    let mut mesh = Mesh {
        source: format!("hairball (seed {}, {} strands)", opts.seed, opts.strands),
        positions: Vec::with_capacity(verts),
        colors: Vec::with_capacity(verts),
        triangles: Vec::with_capacity(opts.strands * segments * sides * 2),
        ..Default::default()
    };
    // A strand covers part of its curve's period, so strands differ in length.
    for _ in 0..opts.strands {
        let curve = Curve::random(&mut rng);
        let (u0, len) = (rng.range(0.0, 1.0), rng.range(0.25, 0.5));
        let points: Vec<Vec3> =
            (0..=segments).map(|i| curve.at(u0 + len * i as f32 / segments as f32, opts.radius)).collect();
        let tangent = |i: usize| {
            let (a, b) = (points[i.saturating_sub(1)], points[(i + 1).min(segments)]);
            (b - a).normalize_or(Vec3::X)
        };
        let t0 = tangent(0);
        let helper = if t0.x.abs() < 0.9 { Vec3::X } else { Vec3::Y };
        let mut normal = t0.cross(helper).normalize();
        let base = mesh.positions.len() as u32;
        for (i, &p) in points.iter().enumerate() {
            let t = tangent(i);
            // Parallel transport: remove the normal's component along the new tangent.
            normal = (normal - t * normal.dot(t)).normalize_or(t.any_orthonormal_vector());
            let binormal = t.cross(normal);
            let color = ramp(i as f32 / segments as f32);
            for s in 0..sides {
                let a = std::f32::consts::TAU * s as f32 / sides as f32;
                mesh.positions.push(p + (normal * a.cos() + binormal * a.sin()) * tube);
                mesh.colors.push(color);
            }
        }
        for i in 0..segments as u32 {
            for s in 0..ring {
                let (s1, r0, r1) = ((s + 1) % ring, base + i * ring, base + (i + 1) * ring);
                mesh.triangles.push([r0 + s, r0 + s1, r1 + s1]);
                mesh.triangles.push([r0 + s, r1 + s1, r1 + s]);
            }
        }
    }
    mesh
}

/// Writes `mesh` as an OBJ with vertex colours (`v x y z r g b`, colours in 0..1),
/// atomically.
pub fn write_obj(mesh: &Mesh, path: &Path) -> std::io::Result<()> {
    let mut f = AtomicFile::create(path)?;
    writeln!(f, "# {}: {} vertices, {} triangles", mesh.source, mesh.positions.len(), mesh.triangles.len())?;
    for (i, p) in mesh.positions.iter().enumerate() {
        write!(f, "v {} {} {}", p.x, p.y, p.z)?;
        if let Some(c) = mesh.colors.get(i) {
            // Four decimals recover the byte exactly: (c / 255) rounds back to c.
            write!(f, " {:.4} {:.4} {:.4}", c[0] as f32 / 255.0, c[1] as f32 / 255.0, c[2] as f32 / 255.0)?;
        }
        writeln!(f)?;
    }
    for t in &mesh.triangles {
        writeln!(f, "f {} {} {}", t[0] + 1, t[1] + 1, t[2] + 1)?;
    }
    f.commit()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn small(seed: u64) -> HairballOptions {
        HairballOptions { strands: 100, seed, ..Default::default() }
    }

    #[test]
    fn the_same_seed_gives_the_same_mesh_and_another_seed_another() {
        let (a, b, c) = (hairball(&small(7)), hairball(&small(7)), hairball(&small(8)));
        assert_eq!(a.positions, b.positions);
        assert_eq!(a.colors, b.colors);
        assert_eq!(a.triangles, b.triangles);
        assert_eq!(a.triangles.len(), c.triangles.len());
        assert_ne!(a.positions, c.positions);
    }

    #[test]
    fn it_is_a_valid_coloured_mesh_filling_a_ball() {
        let o = HairballOptions::default();
        let m = hairball(&o);
        m.validate().unwrap();
        assert_eq!(m.triangles.len(), o.strands * o.segments * o.sides * 2);
        assert_eq!(m.colors.len(), m.positions.len());
        let r = o.radius * (1.0 + o.thickness);
        assert!(m.positions.iter().all(|p| p.length() <= r * 1.0001));
        // The tangle fills the ball: its bounds nearly reach the sphere on every
        // axis, and there are strands near the centre as well as near the surface.
        let (lo, hi) = m.bounds();
        assert!(lo.max_element() < -0.8 * o.radius && hi.min_element() > 0.8 * o.radius, "{lo} {hi}");
        let inner = m.positions.iter().filter(|p| p.length() < 0.5 * o.radius).count();
        let outer = m.positions.iter().filter(|p| p.length() > 0.8 * o.radius).count();
        assert!(inner > m.positions.len() / 50 && outer > m.positions.len() / 50, "{inner} {outer}");
        // The ramp runs along each strand.
        let n = (o.segments + 1) * o.sides;
        assert_ne!(m.colors[0], m.colors[n - 1]);
    }

    #[test]
    fn the_obj_round_trips_with_colours() {
        let m = hairball(&small(3));
        let d = tempfile::tempdir().unwrap();
        let p = d.path().join("h.obj");
        write_obj(&m, &p).unwrap();
        let back = Mesh::load(&p).unwrap();
        // The loader may renumber vertices: compare triangle corners.
        assert_eq!(back.triangles.len(), m.triangles.len());
        let corners =
            |m: &Mesh, t: usize| m.triangles[t].map(|i| (m.positions[i as usize], m.colors[i as usize]));
        let same = (0..m.triangles.len()).all(|t| {
            corners(&back, t)
                .iter()
                .zip(corners(&m, t))
                .all(|(a, b)| (a.0 - b.0).length() < 1e-5 && a.1 == b.1)
        });
        assert!(same, "the OBJ keeps every corner's position and colour");
    }
}
