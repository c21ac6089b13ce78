//! The deferred shading pass (thesis 4.2): each pixel's colour comes from the
//! node in the index buffer (its RGB8 attributes and its 16-bit octahedral
//! normal, decoded once per shaded pixel), like a deferred renderer's G-buffer
//! resolve. Only the view asked for is computed.

use super::{Camera, Frame};
use crate::octree::NodeStore;
use crate::traverse::Hit;
use glam::Vec3;
use rayon::prelude::*;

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
    let reads_nodes = matches!(shading.view, View::Shaded | View::Normals);
    out.par_chunks_mut(w).enumerate().for_each(|(y, row)| {
        for (x, px) in row.iter_mut().enumerate() {
            let p = y * w + x;
            let node = frame.index[p];
            // A pixel's node is seldom in cache (a traversal never reads the
            // nodes at its stop depth): asking for the one PREFETCH_AHEAD
            // pixels on now overlaps the misses.
            if reads_nodes {
                if let Some(&ahead) = frame.index.get(p + PREFETCH_AHEAD) {
                    if ahead != Hit::MISS_NODE {
                        store.prefetch(ahead);
                    }
                }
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
                View::Shaded => {
                    let n = store.node(node).normal_vec();
                    let color = store.attributes(node).color;
                    let l = -camera.ray_dir(x as u32, y as u32);
                    // Two-sided: averaged voxel normals of thin parts may face away.
                    let k = shading.ambient + (1.0 - shading.ambient) * n.dot(l).abs();
                    pack(color.map(|c| (c as f32 * k).round().min(255.0) as u8))
                }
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
