//! The deferred shading pass (thesis 4.2): each pixel's colour comes from the
//! node in the index buffer (its RGB8 attributes and its 16-bit octahedral
//! normal, decoded once per shaded pixel), like a deferred renderer's G-buffer
//! resolve. Only the view asked for is computed.

use super::{Camera, Frame};
use crate::octree::NodeStore;
use crate::traverse::Hit;
use glam::Vec3;
use rayon::prelude::*;
use wide::f32x8;

/// What the shading pass shows (the viewer's number keys).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum View {
    /// Node colour, Lambert-lit by a head light.
    #[default]
    Shaded,
    /// Node normals as colours.
    Normals,
    /// Depth, white near to black far, scaled to the frame's nearest hits
    /// (thesis figure 5.6).
    DepthNear,
    /// Depth scaled over the whole hit range (thesis figure 5.7).
    DepthFar,
    /// Each node index as a hashed colour.
    NodeIndex,
    /// Traversal cost (node visits) as a heat map.
    Cost,
}

impl View {
    /// The render targets this view needs beyond the index buffer.
    pub fn needs_depth(self) -> bool {
        matches!(self, View::DepthNear | View::DepthFar)
    }
    pub fn needs_cost(self) -> bool {
        self == View::Cost
    }
}

/// Shading parameters.
#[derive(Clone, Copy, Debug)]
pub struct Shading {
    pub view: View,
    /// Ambient term of the head-light Lambert model.
    pub ambient: f32,
    pub background: [u8; 3],
}

impl Default for Shading {
    fn default() -> Self {
        Shading { view: View::Shaded, ambient: 0.15, background: [24, 26, 32] }
    }
}

/// How many pixels ahead shading asks for a node's data.
const PREFETCH_AHEAD: usize = 16;

/// Shades `frame` into packed 0x00RRGGBB pixels, rows top to bottom.
pub fn shade<S: NodeStore + ?Sized>(
    store: &S,
    camera: &Camera,
    frame: &Frame,
    shading: &Shading,
    out: &mut Vec<u32>,
) {
    let w = frame.width as usize;
    out.resize(frame.index.len(), 0);
    let bg = pack(shading.background);
    let (lo, hi) = match shading.view {
        View::DepthNear | View::DepthFar => depth_range(frame, shading.view),
        _ => (0.0, 1.0),
    };
    let max_cost =
        if shading.view == View::Cost { frame.cost.iter().copied().max().unwrap_or(1).max(1) } else { 1 };
    // The shaded view reads its nodes in `shade_lit_row`.
    let reads_nodes = shading.view == View::Normals;
    out.par_chunks_mut(w).enumerate().for_each(|(y, row)| {
        if shading.view == View::Shaded {
            return shade_lit_row(store, camera, frame, shading, y, row);
        }
        for (x, px) in row.iter_mut().enumerate() {
            let p = y * w + x;
            let node = frame.index[p];
            if reads_nodes {
                prefetch_ahead(store, frame, p);
            }
            if shading.view == View::Cost {
                *px = heat(frame.cost[p] as f32 / max_cost as f32);
                continue;
            }
            if node == Hit::MISS_NODE {
                *px = bg;
                continue;
            }
            *px = match shading.view {
                View::Shaded => unreachable!("shaded by shade_lit_row"),
                View::Normals => {
                    let n = store.node(node).normal_vec();
                    pack(
                        (n * 0.5 + Vec3::splat(0.5))
                            .to_array()
                            .map(|c| (c * 255.0).round().clamp(0.0, 255.0) as u8),
                    )
                }
                View::DepthNear | View::DepthFar => {
                    let d = frame.depth[p];
                    let v = 1.0 - ((d - lo) / (hi - lo).max(1e-30)).clamp(0.0, 1.0);
                    let g = (v * 255.0).round() as u8;
                    pack([g, g, g])
                }
                View::NodeIndex => hash_color(node),
                View::Cost => unreachable!("handled above"),
            };
        }
    });
}

/// The `Shaded` view of row `y` (the default view, the one the viewer shows
/// every frame), eight pixels at a time: each hit pixel's node is read and
/// its normal decoded one pixel at a time, then the eight ray directions,
/// the Lambert term and the rounding of the three channels run as vectors,
/// on the operations of the formula pixel by pixel (Lambert-lit by a head
/// light, two-sided: averaged voxel normals of thin parts may face away),
/// so the pixels are its bit for bit (the test
/// `vector_rows_shade_as_the_pixel_formula`). Pixel by pixel the pass took
/// about 150 instructions a pixel, a good part of them for the ray's
/// direction (two divisions, a square root and a third division) and the
/// rounding.
fn shade_lit_row<S: NodeStore + ?Sized>(
    store: &S,
    camera: &Camera,
    frame: &Frame,
    shading: &Shading,
    y: usize,
    row: &mut [u32],
) {
    let w = row.len();
    let bg = pack(shading.background);
    let (ambient, diffuse) = (f32x8::splat(shading.ambient), f32x8::splat(1.0 - shading.ambient));
    let lane = f32x8::new([0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0]);
    for (i, px) in row.chunks_mut(8).enumerate() {
        let (x0, p0) = (8 * i, y * w + 8 * i);
        let (mut n, mut c) = ([[0f32; 8]; 3], [[0f32; 8]; 3]);
        let mut hit = 0u8;
        for (k, out) in px.iter_mut().enumerate() {
            let p = p0 + k;
            prefetch_ahead(store, frame, p);
            let node = frame.index[p];
            if node == Hit::MISS_NODE {
                *out = bg;
                continue;
            }
            hit |= 1 << k;
            let v = store.node(node).normal_vec();
            let color = store.attributes(node).color;
            for a in 0..3 {
                n[a][k] = v[a];
                c[a][k] = color[a] as f32;
            }
        }
        if hit == 0 {
            continue;
        }
        let [dx, dy, dz] = camera.ray_dirs_at(f32x8::splat(x0 as f32) + lane, f32x8::splat(y as f32));
        // |n · (−d)| is |n · d| bit for bit: negation is exact and commutes
        // with the products and sums.
        let [nx, ny, nz] = n.map(f32x8::new);
        let k = ambient + diffuse * (nx * dx + ny * dy + nz * dz).abs();
        let [r, g, b] = c.map(|c| (f32x8::new(c) * k).round().fast_min(f32x8::splat(255.0)).to_array());
        for (k, out) in px.iter_mut().enumerate() {
            if hit & (1 << k) != 0 {
                *out = pack([r[k] as u8, g[k] as u8, b[k] as u8]);
            }
        }
    }
}

/// A pixel's node is seldom in cache (a traversal never reads the nodes at
/// its stop depth): asking for the one PREFETCH_AHEAD pixels after pixel `p`
/// now overlaps the misses.
#[inline(always)]
fn prefetch_ahead<S: NodeStore + ?Sized>(store: &S, frame: &Frame, p: usize) {
    if let Some(&ahead) = frame.index.get(p + PREFETCH_AHEAD) {
        if ahead != Hit::MISS_NODE {
            store.prefetch(ahead);
        }
    }
}

fn depth_range(frame: &Frame, view: View) -> (f32, f32) {
    let mut lo = f32::INFINITY;
    let mut hi = 0.0f32;
    for &d in frame.depth.iter().filter(|d| d.is_finite()) {
        lo = lo.min(d);
        hi = hi.max(d);
    }
    if !lo.is_finite() {
        return (0.0, 1.0);
    }
    match view {
        // Near: stretch the front tenth of the range over the grey scale.
        View::DepthNear => (lo, lo + 0.1 * (hi - lo).max(1e-30)),
        _ => (lo, hi),
    }
}

#[inline]
pub fn pack(c: [u8; 3]) -> u32 {
    ((c[0] as u32) << 16) | ((c[1] as u32) << 8) | c[2] as u32
}

/// Splits packed pixels into RGB bytes.
pub fn unpack(p: u32) -> [u8; 3] {
    [(p >> 16) as u8, (p >> 8) as u8, p as u8]
}

fn hash_color(i: u32) -> u32 {
    let mut h = i.wrapping_mul(0x9E37_79B9);
    h ^= h >> 15;
    h = h.wrapping_mul(0x85EB_CA6B);
    h ^= h >> 13;
    h & 0x00FF_FFFF | 0x0040_4040
}

fn heat(v: f32) -> u32 {
    // Black → blue → red → yellow → white.
    let stops = [[0.0, 0.0, 0.0], [0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [1.0, 1.0, 0.0], [1.0, 1.0, 1.0]];
    let x = v.clamp(0.0, 1.0) * 4.0;
    let i = (x.floor() as usize).min(3);
    let f = x - i as f32;
    let c: [f32; 3] = std::array::from_fn(|k| stops[i][k] * (1.0 - f) + stops[i + 1][k] * f);
    pack(c.map(|c| (c * 255.0).round() as u8))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::Mesh;
    use crate::octree::Octree;
    use crate::render::{trace_frame, Targets};
    use crate::traverse::testing::Rng;
    use crate::traverse::Algo;
    use crate::voxelize::{Method, Options};

    /// The `Shaded` view of one pixel, as the pass computed it pixel by pixel.
    fn lit(n: Vec3, color: [u8; 3], dir: Vec3, ambient: f32) -> u32 {
        let l = -dir;
        let k = ambient + (1.0 - ambient) * n.dot(l).abs();
        pack(color.map(|c| (c as f32 * k).round().min(255.0) as u8))
    }

    #[test]
    fn vector_rows_shade_as_the_pixel_formula() {
        let opts = Options { levels: 6, method: Method::Conservative, progress: None };
        let mut t = Octree::from_mesh(&Mesh::bundled(), &opts).unwrap();
        // Every colour and normal code, not only the bunny's.
        let mut rng = Rng(41);
        for (n, a) in t.nodes.iter_mut().zip(t.attrs.iter_mut()) {
            a.color = [0; 3].map(|_| rng.below(256) as u8);
            n.normal = rng.below(1 << 16) as u16;
        }
        let c = t.root.center();
        let mut hits = 0;
        // Widths that are and are not multiples of the eight-pixel vectors.
        for (w, h) in [(64, 48), (37, 23), (1, 1), (9, 5), (200, 3)] {
            for _ in 0..4 {
                let eye = c + rng.dir() * t.root.size * (0.3 + 2.0 * rng.f32());
                let camera = Camera::new(eye, c, Vec3::Y, 20.0 + 100.0 * rng.f32(), w, h);
                let mut frame = Frame::default();
                trace_frame(Algo::fastest(), &t, &camera, t.levels, Targets::default(), &mut frame);
                for ambient in [0.15, 0.0, 1.0, 0.37, -0.2, 1.3] {
                    let shading = Shading { view: View::Shaded, ambient, background: [1, 2, 3] };
                    let mut out = Vec::new();
                    shade(&t, &camera, &frame, &shading, &mut out);
                    for (p, &got) in out.iter().enumerate() {
                        let (x, y) = ((p % w as usize) as u32, (p / w as usize) as u32);
                        let node = frame.index[p];
                        let want = if node == Hit::MISS_NODE {
                            pack(shading.background)
                        } else {
                            hits += 1;
                            let n = t.node(node).normal_vec();
                            lit(n, t.attributes(node).color, camera.ray_dir(x, y), ambient)
                        };
                        assert_eq!(got, want, "pixel ({x}, {y}) of {w}x{h}, ambient {ambient}, {camera:?}");
                    }
                }
            }
        }
        assert!(hits > 10_000, "only {hits} hit pixels compared");
    }
}
