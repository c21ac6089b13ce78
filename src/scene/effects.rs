//! The passes of a scene's frame: the primary rays ([`crate::render`]'s frame
//! tracing), then one secondary pass per effect the scene calls for, then the
//! shading. A shadowing light costs one shadow pass (a ray per pixel that faces
//! the light), ambient occlusion one pass of `samples` rays per hit pixel; a
//! scene without them runs neither, allocates no buffer for them and traces no
//! depth target it does not read, so its frame is plain `render`'s.
//!
//! Secondary rays go through the traversals' [`Traversal::occluded`] (any-hit,
//! each lane its own origin and end) in 4×2 pixel packets, as primary rays do,
//! and stop at the primary rays' stop depth, so an effect sees the level of
//! detail its pixel shows.
//!
//! **Leaving the surface.** A hit point is where the primary ray enters a
//! voxel, on the voxel's face; the surface the voxel stands for lies
//! somewhere inside it, and its neighbours on a voxelized surface stick out
//! of the true surface by up to √3 voxel edges (a conservative voxelization
//! keeps every voxel a triangle touches). A secondary ray therefore starts
//! [`SURFACE_OFFSET`] voxel edges (at the stop depth) off the hit point along
//! the voxel's normal turned towards the eye: above every voxel of a locally
//! flat surface, so a ray leaving it (n·l > 0) meets none of its own
//! surface's voxels (no acne), and on the side the eye sees, so it cannot
//! start behind the wall it is shading (no leaks). The cost is contact
//! shadow and occlusion closer than two voxels, which the offset skips.

use super::{AmbientOcclusion, Light, Scene};
use crate::octree::NodeStore;
use crate::render::{pack, shade, trace_frame, Camera, Frame, Shading, Targets, View};
use crate::traverse::{Algo, AlgoVisitor, Hit, NoCounters, SecondaryPacket, Traversal};
use glam::Vec3;
use rayon::prelude::*;
use std::time::Instant;

/// How far a secondary ray starts off its hit point along the normal, in
/// voxel edges at the stop depth (see the module doc).
pub const SURFACE_OFFSET: f32 = 2.0;

/// Pixel rows per rayon work item, as the primary pass's tiles.
const TILE_ROWS: usize = 8;

/// What a scene's frame lights a hit with: the lights, ambient occlusion and
/// the ambient term.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Lighting {
    pub lights: Vec<Light>,
    pub ambient_occlusion: Option<AmbientOcclusion>,
    /// The ambient term [0, 1]; `None` is the head-light shading's.
    pub ambient: Option<f32>,
    /// The traversal of the ambient-occlusion rays, if not the frame's:
    /// they are incoherent (a packet's rays point every way), so the packet
    /// traversals' shared work buys little for them.
    pub ao_algo: Option<Algo>,
}

impl Lighting {
    pub fn of(scene: &Scene) -> Lighting {
        Lighting {
            lights: scene.lights.clone(),
            ambient_occlusion: scene.ambient_occlusion,
            ambient: scene.ambient,
            ao_algo: None,
        }
    }

    /// Whether shading reads hit positions (shadow and AO rays start there,
    /// a point light's direction depends on them): then the primary pass
    /// fills the depth target.
    pub fn needs_depth(&self) -> bool {
        self.ambient_occlusion.is_some()
            || self.lights.iter().any(|l| l.shadows || matches!(l.kind, super::LightKind::Point { .. }))
    }

    /// Whether any secondary ray is cast.
    pub fn has_secondary(&self) -> bool {
        self.ambient_occlusion.is_some() || self.lights.iter().any(|l| l.shadows)
    }
}

/// A pixel's state towards one light, in a shadow buffer.
pub mod light_state {
    /// No hit, or no shadow ray was cast.
    pub const NONE: u8 = 0;
    /// The surface faces away from the light (n·l ≤ 0).
    pub const FACING_AWAY: u8 = 1;
    /// The shadow ray reached the light.
    pub const LIT: u8 = 2;
    /// The shadow ray was blocked.
    pub const SHADOWED: u8 = 3;
}
use light_state::*;

/// The secondary passes' buffers, kept between frames; empty (and never
/// allocated) for effects the scene does not call for.
#[derive(Clone, Debug, Default)]
pub struct EffectBuffers {
    /// Per shadowing light, its index in [`Lighting::lights`] and a
    /// [`light_state`] per pixel.
    pub shadow: Vec<(usize, Vec<u8>)>,
    /// Per pixel, the share of ambient-occlusion rays that escaped (1 =
    /// unoccluded); empty without ambient occlusion.
    pub ao: Vec<f32>,
}

impl EffectBuffers {
    /// The shadow buffer of light `i`, if it casts shadows.
    pub fn shadow_of(&self, i: usize) -> Option<&[u8]> {
        self.shadow.iter().find(|(l, _)| *l == i).map(|(_, b)| &b[..])
    }
}

/// One pass of a frame: its name (`primary`, `shadow:N`, `ao`, `shade`), its
/// wall-clock time and the rays it cast.
#[derive(Clone, Debug, PartialEq)]
pub struct Pass {
    pub name: String,
    pub ms: f64,
    pub rays: u64,
}

/// What a scene's picture shows.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SceneView {
    /// One of the deferred pass's views; `Shaded` is lit by the scene.
    Render(View),
    /// The first light's visibility: white where it reaches the hit point,
    /// black where it is shadowed, dark grey where the surface faces away,
    /// the background on misses.
    Light,
    /// The ambient-occlusion term, white (open) to black (occluded).
    Ao,
}

/// The grey of a surface facing away from the light, in the light view.
pub const FACING_AWAY_GREY: u8 = 64;

/// Everything a scene's frame needs besides the store.
#[derive(Clone, Copy)]
pub struct FrameSpec<'a> {
    pub algo: Algo,
    pub camera: &'a Camera,
    pub stop_depth: u32,
    pub lighting: &'a Lighting,
    /// Targets the view itself reads (the depth views, the cost view).
    pub targets: Targets,
}

/// Traces a scene's frame: the primary pass, then the secondary passes the
/// lighting calls for, into `frame` and `buffers`. Returns the passes run.
pub fn trace_scene<S: NodeStore + ?Sized>(
    store: &S,
    spec: &FrameSpec<'_>,
    frame: &mut Frame,
    buffers: &mut EffectBuffers,
) -> Vec<Pass> {
    let l = spec.lighting;
    let targets = Targets { depth: spec.targets.depth || l.needs_depth(), ..spec.targets };
    let t = Instant::now();
    trace_frame(spec.algo, store, spec.camera, spec.stop_depth, targets, frame);
    let (w, h) = (spec.camera.width as u64, spec.camera.height as u64);
    let mut passes = vec![Pass { name: "primary".into(), ms: ms_since(t), rays: w * h }];
    if !l.has_secondary() {
        buffers.shadow.clear();
        buffers.ao = Vec::new();
        return passes;
    }
    let shadowing: Vec<usize> = (0..l.lights.len()).filter(|&i| l.lights[i].shadows).collect();
    buffers.shadow.retain(|(i, _)| shadowing.contains(i));
    for &i in &shadowing {
        let t = Instant::now();
        let slot = match buffers.shadow.iter().position(|(j, _)| *j == i) {
            Some(s) => s,
            None => {
                buffers.shadow.push((i, Vec::new()));
                buffers.shadow.len() - 1
            }
        };
        let out = &mut buffers.shadow[slot].1;
        let rays = spec.algo.dispatch(ShadowPass { store, spec, frame, light: &l.lights[i], out });
        passes.push(Pass { name: format!("shadow:{i}"), ms: ms_since(t), rays });
    }
    match l.ambient_occlusion {
        Some(ao) => {
            let t = Instant::now();
            let algo = l.ao_algo.unwrap_or(spec.algo);
            let rays = algo.dispatch(AoPass { store, spec, frame, ao, out: &mut buffers.ao });
            passes.push(Pass { name: "ao".into(), ms: ms_since(t), rays });
        }
        None => buffers.ao = Vec::new(),
    }
    passes
}

/// Shades a traced scene frame into packed pixels; returns the `shade` pass.
/// A scene without lights and ambient occlusion shades exactly as
/// [`crate::render::shade`] (it is that call).
pub fn shade_scene<S: NodeStore + ?Sized>(
    store: &S,
    spec: &FrameSpec<'_>,
    frame: &Frame,
    buffers: &EffectBuffers,
    view: SceneView,
    shading: &Shading,
    out: &mut Vec<u32>,
) -> Pass {
    let t = Instant::now();
    let l = spec.lighting;
    match view {
        SceneView::Render(v)
            if v != View::Shaded || (l.lights.is_empty() && l.ambient_occlusion.is_none()) =>
        {
            shade(store, spec.camera, frame, &Shading { view: v, ..*shading }, out)
        }
        _ => shade_lit(store, spec, frame, buffers, view, shading, out),
    }
    Pass { name: "shade".into(), ms: ms_since(t), rays: 0 }
}

fn ms_since(t: Instant) -> f64 {
    t.elapsed().as_secs_f64() * 1e3
}

/// The normal `n` turned to face against the ray direction `d` (towards the eye).
#[inline]
pub fn face_forward(n: Vec3, d: Vec3) -> Vec3 {
    if n.dot(d) > 0.0 {
        -n
    } else {
        n
    }
}

/// Where the secondary rays of pixel `p` start and the eye-facing normal
/// there, or `None` for a miss.
#[inline]
fn surface<S: NodeStore + ?Sized>(
    store: &S,
    camera: &Camera,
    frame: &Frame,
    x: u32,
    y: u32,
    offset: f32,
) -> Option<(Vec3, Vec3, Vec3)> {
    let p = (y * frame.width + x) as usize;
    let node = frame.index[p];
    if node == Hit::MISS_NODE {
        return None;
    }
    let d = camera.ray_dir(x, y);
    let hit = camera.eye + d * frame.depth[p];
    let n = face_forward(store.node(node).normal_vec(), d);
    Some((hit, n, hit + n * offset))
}

/// The offset of [`SURFACE_OFFSET`] voxel edges at `stop_depth`.
fn offset_of<S: NodeStore + ?Sized>(store: &S, stop_depth: u32) -> f32 {
    SURFACE_OFFSET * store.root_cube().node_size(stop_depth.min(store.levels()))
}

/// Calls `f(tile, y0, rows)` for each band of [`TILE_ROWS`] rows of `out`
/// (`width` pixels a row) in parallel, summing what it returns.
fn tiles<T: Send>(out: &mut [T], width: u32, f: impl Fn(&mut [T], u32, u32) -> u64 + Sync) -> u64 {
    let w = width as usize;
    out.par_chunks_mut(w * TILE_ROWS)
        .enumerate()
        .map(|(ti, tile)| {
            let rows = (tile.len() / w) as u32;
            f(tile, (ti * TILE_ROWS) as u32, rows)
        })
        .sum()
}

struct ShadowPass<'a, S: NodeStore + ?Sized> {
    store: &'a S,
    spec: &'a FrameSpec<'a>,
    frame: &'a Frame,
    light: &'a Light,
    out: &'a mut Vec<u8>,
}

impl<S: NodeStore + ?Sized> AlgoVisitor for ShadowPass<'_, S> {
    type Output = u64;
    fn visit<T: Traversal>(self) -> u64 {
        shadow_pass::<T, S>(self.store, self.spec, self.frame, self.light, self.out)
    }
}

/// One shadow ray per hit pixel facing `light`, in 4×2 packets; fills `out`
/// with a [`light_state`] per pixel and returns the rays cast.
pub fn shadow_pass<T: Traversal, S: NodeStore + ?Sized>(
    store: &S,
    spec: &FrameSpec<'_>,
    frame: &Frame,
    light: &Light,
    out: &mut Vec<u8>,
) -> u64 {
    let (camera, stop) = (spec.camera, spec.stop_depth);
    let w = frame.width;
    out.clear();
    out.resize(frame.index.len(), NONE);
    let offset = offset_of(store, stop);
    tiles(out, w, |tile, y0, rows| {
        let mut cast = 0;
        for by in (0..rows).step_by(2) {
            for bx in (0..w).step_by(4) {
                let mut rays = SecondaryPacket::EMPTY;
                for k in 0..8u32 {
                    let (x, y) = (bx + (k & 3), by + (k >> 2));
                    if x >= w || y >= rows {
                        continue;
                    }
                    let Some((hit, n, origin)) = surface(store, camera, frame, x, y0 + y, offset) else {
                        continue;
                    };
                    let at = (y * w + x) as usize;
                    let facing = light.toward(hit).filter(|(l, _)| n.dot(*l) > 0.0);
                    // The ray runs from the offset origin to the light.
                    match facing.and_then(|_| light.toward(origin)) {
                        Some((l, dist)) => {
                            rays.origins[k as usize] = origin;
                            rays.dirs[k as usize] = l;
                            rays.t_max[k as usize] = dist;
                            rays.valid |= 1 << k;
                        }
                        None => tile[at] = FACING_AWAY,
                    }
                }
                if rays.valid == 0 {
                    continue;
                }
                let blocked = T::occluded(store, &rays, stop, &mut NoCounters);
                for k in 0..8u32 {
                    if rays.valid & (1 << k) != 0 {
                        let (x, y) = (bx + (k & 3), by + (k >> 2));
                        tile[(y * w + x) as usize] = if blocked & (1 << k) != 0 { SHADOWED } else { LIT };
                        cast += 1;
                    }
                }
            }
        }
        cast
    })
}

struct AoPass<'a, S: NodeStore + ?Sized> {
    store: &'a S,
    spec: &'a FrameSpec<'a>,
    frame: &'a Frame,
    ao: AmbientOcclusion,
    out: &'a mut Vec<f32>,
}

impl<S: NodeStore + ?Sized> AlgoVisitor for AoPass<'_, S> {
    type Output = u64;
    fn visit<T: Traversal>(self) -> u64 {
        ao_pass::<T, S>(self.store, self.spec, self.frame, self.ao, self.out)
    }
}

/// `ao.samples` cosine-weighted rays over the hemisphere of each hit pixel's
/// eye-facing normal, ending at `ao.radius`; lane k of a packet is pixel k of
/// a 4×2 block, one packet per sample. Fills `out` with the share of rays that
/// escaped (1.0 for misses) and returns the rays cast.
pub fn ao_pass<T: Traversal, S: NodeStore + ?Sized>(
    store: &S,
    spec: &FrameSpec<'_>,
    frame: &Frame,
    ao: AmbientOcclusion,
    out: &mut Vec<f32>,
) -> u64 {
    let (camera, stop) = (spec.camera, spec.stop_depth);
    let w = frame.width;
    out.clear();
    out.resize(frame.index.len(), 1.0);
    let offset = offset_of(store, stop);
    tiles(out, w, |tile, y0, rows| {
        let mut cast = 0;
        for by in (0..rows).step_by(2) {
            for bx in (0..w).step_by(4) {
                let mut rays = SecondaryPacket { t_max: [ao.radius; 8], ..SecondaryPacket::EMPTY };
                let mut frames = [(Vec3::ZERO, Vec3::ZERO, Vec3::ZERO); 8];
                let mut pixel = [0u32; 8];
                for k in 0..8u32 {
                    let (x, y) = (bx + (k & 3), by + (k >> 2));
                    if x >= w || y >= rows {
                        continue;
                    }
                    if let Some((_, n, origin)) = surface(store, camera, frame, x, y0 + y, offset) {
                        rays.origins[k as usize] = origin;
                        frames[k as usize] = basis(n);
                        pixel[k as usize] = (y0 + y) * w + x;
                        rays.valid |= 1 << k;
                    }
                }
                if rays.valid == 0 {
                    continue;
                }
                let mut open = [0u32; 8];
                for s in 0..ao.samples {
                    for k in 0..8 {
                        if rays.valid & (1 << k) != 0 {
                            rays.dirs[k] = cosine_dir(frames[k], sample_uv(pixel[k], s));
                        }
                    }
                    let blocked = T::occluded(store, &rays, stop, &mut NoCounters);
                    for (k, o) in open.iter_mut().enumerate() {
                        *o += (rays.valid >> k & 1 & !(blocked >> k)) as u32;
                    }
                }
                for k in 0..8u32 {
                    if rays.valid & (1 << k) != 0 {
                        let (x, y) = (bx + (k & 3), by + (k >> 2));
                        tile[(y * w + x) as usize] = open[k as usize] as f32 / ao.samples as f32;
                        cast += ao.samples as u64;
                    }
                }
            }
        }
        cast
    })
}

/// An orthonormal basis (t, b, n) around the unit normal `n` (Duff et al.,
/// "Building an Orthonormal Basis, Revisited", 2017).
#[inline]
fn basis(n: Vec3) -> (Vec3, Vec3, Vec3) {
    let sign = 1.0f32.copysign(n.z);
    let a = -1.0 / (sign + n.z);
    let b = n.x * n.y * a;
    let t = Vec3::new(1.0 + sign * n.x * n.x * a, sign * b, -sign * n.x);
    let bt = Vec3::new(b, sign + n.y * n.y * a, -n.y);
    (t, bt, n)
}

/// Two uniform numbers in [0, 1) for sample `s` of pixel `pixel`, the same
/// every frame and on any number of threads (splitmix64 of the pair).
#[inline]
pub fn sample_uv(pixel: u32, s: u32) -> (f32, f32) {
    let mut z = ((pixel as u64) << 20 | s as u64).wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^= z >> 31;
    let unit = |bits: u64| (bits >> 40) as f32 * (1.0 / (1u64 << 24) as f32);
    (unit(z), unit(z << 24))
}

/// The cosine-weighted direction for `(u, v)` about `(t, b, n)`: the
/// hemisphere's density is cos θ / π (Malley's method).
#[inline]
fn cosine_dir((t, b, n): (Vec3, Vec3, Vec3), (u, v): (f32, f32)) -> Vec3 {
    let phi = std::f32::consts::TAU * u;
    let r = v.sqrt();
    let z = (1.0 - v).max(0.0).sqrt();
    (t * (r * phi.cos()) + b * (r * phi.sin()) + n * z).normalize()
}

/// The scene's shading of the lit views: base colour × (ambient · AO + Σ
/// lights' colour · intensity · max(n·l, 0) · visibility); without lights,
/// the head-light shading × AO. Light and AO views as [`SceneView`] says.
fn shade_lit<S: NodeStore + ?Sized>(
    store: &S,
    spec: &FrameSpec<'_>,
    frame: &Frame,
    buffers: &EffectBuffers,
    view: SceneView,
    shading: &Shading,
    out: &mut Vec<u32>,
) {
    let (camera, l) = (spec.camera, spec.lighting);
    let w = frame.width as usize;
    out.resize(frame.index.len(), 0);
    let bg = pack(shading.background);
    let ambient = l.ambient.unwrap_or(shading.ambient);
    let shadows: Vec<Option<&[u8]>> = (0..l.lights.len()).map(|i| buffers.shadow_of(i)).collect();
    let ao = |p: usize| buffers.ao.get(p).copied().unwrap_or(1.0);
    out.par_chunks_mut(w).enumerate().for_each(|(y, row)| {
        for (x, px) in row.iter_mut().enumerate() {
            let p = y * w + x;
            let node = frame.index[p];
            if node == Hit::MISS_NODE {
                *px = bg;
                continue;
            }
            let d = camera.ray_dir(x as u32, y as u32);
            let n = face_forward(store.node(node).normal_vec(), d);
            let hit = || camera.eye + d * frame.depth[p];
            // The state towards light i: from its shadow buffer, or n·l alone.
            let state = |i: usize| match shadows[i] {
                Some(b) => b[p],
                None => match l.lights[i].toward(if frame.depth.is_empty() { Vec3::ZERO } else { hit() }) {
                    Some((dir, _)) if n.dot(dir) > 0.0 => LIT,
                    _ => FACING_AWAY,
                },
            };
            *px = match view {
                SceneView::Light => match state(0) {
                    LIT => pack([255; 3]),
                    SHADOWED => 0,
                    _ => pack([FACING_AWAY_GREY; 3]),
                },
                SceneView::Ao => {
                    let g = (ao(p) * 255.0).round() as u8;
                    pack([g, g, g])
                }
                SceneView::Render(_) => {
                    let color = Vec3::from(store.attributes(node).color.map(|c| c as f32));
                    let k = if l.lights.is_empty() {
                        Vec3::splat((ambient + (1.0 - ambient) * n.dot(-d).abs()) * ao(p))
                    } else {
                        let mut k = Vec3::splat(ambient * ao(p));
                        let at = if frame.depth.is_empty() { Vec3::ZERO } else { hit() };
                        for (i, light) in l.lights.iter().enumerate() {
                            if state(i) != LIT {
                                continue;
                            }
                            if let Some((dir, _)) = light.toward(at) {
                                k += light.color * (light.intensity * n.dot(dir).max(0.0));
                            }
                        }
                        k
                    };
                    let c = color * k;
                    pack(c.to_array().map(|v| v.round().clamp(0.0, 255.0) as u8))
                }
            };
        }
    });
}
