//! An `.svo` file streamed as `svocast render --stream` loads it: opened for
//! streaming under a memory budget, the coarse levels for the model's bounds
//! first, then page by page toward each view's requests, a frame rendered
//! from every snapshot published, then everything, then nothing. The first
//! byte chooses: bit 0, recompute every checksum first (as `svo_resealed`);
//! bits 1–2, the budget (the whole file, or 2, 3 or 6 pages).
//!
//! Every load must end: with no reader holding a snapshot, a step that leaves
//! loads pending must have made progress, or the loader thread would spin.
#![no_main]
use libfuzzer_sys::fuzz_target;
use svocast::render::framing::BOUNDS_DEPTH;
use svocast::render::{trace_frame, Frame, Targets};
use svocast::store::{file, pages, Loader, Request};
use svocast::traverse::Algo;

/// Loads toward `req` one page a step, rendering each snapshot, until
/// nothing is pending; panics if that takes more than `limit` steps.
fn load(l: &mut Loader, req: &Request, limit: usize) {
    let mut frame = Frame::default();
    let cam = svocast_fuzz::cameras(&*l.snapshot()).into_iter().next();
    for steps in 0.. {
        let s = l.step(req, 1);
        let snap = l.snapshot();
        if let Some(cam) = &cam {
            let stop = snap.levels.min(snap.target_depth);
            trace_frame(Algo::Scalar, &*snap, cam, stop, Targets::default(), &mut frame);
            let n = snap.node_count;
            assert!(frame.index.iter().all(|&i| i == u32::MAX || (i as u64) < n), "a hit past {n} slots");
        }
        if s.pending == 0 {
            return;
        }
        assert!(steps < limit, "the load does not end: {s:?} after {steps} steps toward {req:?}");
    }
}

fuzz_target!(|data: &[u8]| {
    let Some((&flags, svo)) = data.split_first() else { return };
    let mut b = svo.to_vec();
    if flags & 1 != 0 {
        file::reseal(&mut b);
    }
    let page_size = b.get(20..24).map_or(0, |s| u32::from_le_bytes(s.try_into().unwrap()));
    let budget = match (flags >> 1) & 3 {
        0 => None,
        k => Some([2, 3, 6][k as usize - 1] * pages::page_bytes(page_size)),
    };
    let p = svocast_fuzz::put("s.svo", &b);
    let mut l = match Loader::open(&p, budget) {
        Ok(l) => l,
        Err(e) => {
            assert_eq!(e.path(), p, "{e}");
            return;
        }
    };
    let levels = l.levels();
    let limit = 2 * (l.links().len() + l.file().header.page_count as usize) + 8;
    // As `render --stream` starts: the coarse levels the default view needs.
    l.step(&Request { eye: glam::Vec3::ZERO, frustum: None, depth: levels.min(BOUNDS_DEPTH) }, usize::MAX);
    // (Not in the loop's head, which would hold that snapshot, and with it
    // its pages' slots, through the loop.)
    let cameras = svocast_fuzz::cameras(&*l.snapshot());
    for cam in cameras {
        for depth in [1, levels / 2, levels] {
            load(&mut l, &Request { eye: cam.eye, frustum: Some(cam.frustum_planes()), depth }, limit);
        }
    }
    load(&mut l, &Request::everything(levels), limit);
    if budget.is_none() && l.warnings.is_empty() {
        assert_eq!(l.loaded_links(), l.links().len(), "an undamaged full load holds every link");
    }
    {
        let snap = l.snapshot();
        svocast_fuzz::render(&*snap, snap.node_count, levels);
    }
    l.unload_all();
    assert_eq!((l.loaded_links(), l.total_page_refs()), (0, 0), "everything unloads");
    for w in &l.warnings {
        assert_eq!(w.path(), p, "{w}");
    }
});
