//! Asynchronous streaming (thesis 3.2.3, 4.2): a loader thread owns the
//! [`Loader`] and works toward the latest request; the render thread picks up
//! whatever snapshot is published, never waiting for I/O.

use super::loader::{LoadStats, Loader, Request};
use super::pages::Snapshot;
use super::SvoError;
use arc_swap::ArcSwap;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::mpsc::{channel, Receiver, RecvTimeoutError, Sender};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// Pages read per published step: small enough that the picture refines
/// progressively, large enough that publishing is a small share of the work.
const PAGES_PER_STEP: usize = 32;

/// Figures the loader shares with the renderer.
#[derive(Default)]
struct Shared {
    pending: AtomicUsize,
    busy: AtomicBool,
    /// When the loader last finished everything asked of it.
    idle_at: Mutex<Option<Instant>>,
    stats: Mutex<LoadStats>,
    warnings: Mutex<Vec<SvoError>>,
    /// Why the loader thread died, if it did.
    failure: Mutex<Option<String>>,
}

/// A running loader thread.
pub struct Streamer {
    published: Arc<ArcSwap<Snapshot>>,
    tx: Option<Sender<Request>>,
    shared: Arc<Shared>,
    handle: Option<JoinHandle<Loader>>,
    capacity_bytes: u64,
}

impl Streamer {
    /// Moves `store` to a new loader thread.
    pub fn start(store: Loader) -> Streamer {
        Streamer::spawn(store, run)
    }

    /// Starts the loader thread running `body` (tests inject failures here).
    fn spawn(store: Loader, body: fn(Loader, Receiver<Request>, Arc<Shared>) -> Loader) -> Streamer {
        let published = store.published();
        let capacity_bytes = store.capacity_bytes();
        let shared = Arc::new(Shared::default());
        let (tx, rx) = channel();
        let sh = shared.clone();
        let handle = std::thread::Builder::new()
            .name("svocast-loader".into())
            .spawn(move || {
                let failure = sh.clone();
                match std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| body(store, rx, sh))) {
                    Ok(store) => store,
                    Err(payload) => {
                        let why = payload
                            .downcast_ref::<&str>()
                            .map(|s| s.to_string())
                            .or_else(|| payload.downcast_ref::<String>().cloned())
                            .unwrap_or_else(|| "no message".into());
                        let mut f = failure.failure.lock().unwrap_or_else(|e| e.into_inner());
                        *f = Some(format!("the loader thread panicked: {why}"));
                        drop(f);
                        std::panic::resume_unwind(payload)
                    }
                }
            })
            .expect("spawning the loader thread");
        Streamer { published, tx: Some(tx), shared, handle: Some(handle), capacity_bytes }
    }

    /// The latest published snapshot (never blocks on loading).
    pub fn snapshot(&self) -> Arc<Snapshot> {
        self.published.load_full()
    }

    /// Asks the loader to work toward `req`, superseding earlier requests.
    pub fn request(&self, req: Request) {
        if let Some(tx) = &self.tx {
            self.shared.busy.store(true, Ordering::SeqCst);
            let _ = tx.send(req);
        }
    }

    /// Selected subspaces not yet resident, as of the loader's last step.
    pub fn pending(&self) -> usize {
        self.shared.pending.load(Ordering::SeqCst)
    }

    /// Whether the loader has finished everything asked of it.
    pub fn idle(&self) -> bool {
        !self.shared.busy.load(Ordering::SeqCst)
    }

    /// When the loader last finished everything asked of it: what a renderer
    /// that checks [`idle`](Self::idle) once a frame learns only a frame later.
    pub fn idle_since(&self) -> Option<Instant> {
        *self.shared.idle_at.lock().unwrap()
    }

    pub fn stats(&self) -> LoadStats {
        self.shared.stats.lock().unwrap().clone()
    }

    /// Damage reports not yet taken (each damaged page is reported once; its
    /// subspaces stay at the coarser level).
    pub fn take_warnings(&self) -> Vec<SvoError> {
        std::mem::take(&mut *self.shared.warnings.lock().unwrap())
    }

    /// The memory budget the pools were sized to.
    pub fn capacity_bytes(&self) -> u64 {
        self.capacity_bytes
    }

    /// Why the loader thread died, once it has: it ends on its own only by
    /// panicking, and a render that went on would show whatever was resident
    /// as if loading had merely stopped (issue 15 row 4 once exited 0 so).
    pub fn failure(&self) -> Option<String> {
        self.shared.failure.lock().unwrap_or_else(|e| e.into_inner()).clone()
    }

    /// Stops the loader and returns its store.
    pub fn stop(mut self) -> Loader {
        self.tx.take();
        self.handle.take().unwrap().join().expect("loader thread")
    }
}

impl Drop for Streamer {
    fn drop(&mut self) {
        self.tx.take();
        if let Some(h) = self.handle.take() {
            let _ = h.join();
        }
    }
}

fn run(mut store: Loader, rx: Receiver<Request>, shared: Arc<Shared>) -> Loader {
    let mut current: Option<Request> = None;
    loop {
        // Block only when there is nothing left to do.
        let next = if current.is_some() {
            match rx.try_recv() {
                Ok(r) => Some(r),
                Err(std::sync::mpsc::TryRecvError::Empty) => None,
                Err(std::sync::mpsc::TryRecvError::Disconnected) => return store,
            }
        } else {
            match rx.recv_timeout(Duration::from_millis(100)) {
                Ok(r) => Some(r),
                Err(RecvTimeoutError::Timeout) => continue,
                Err(RecvTimeoutError::Disconnected) => return store,
            }
        };
        if let Some(r) = next {
            current = Some(r);
            // Only the latest request matters.
            while let Ok(r) = rx.try_recv() {
                current = Some(r);
            }
        }
        let Some(req) = current else { continue };
        let step = store.step(&req, PAGES_PER_STEP);
        shared.pending.store(step.pending, Ordering::SeqCst);
        *shared.stats.lock().unwrap() = store.stats.clone();
        if !store.warnings.is_empty() {
            shared.warnings.lock().unwrap().append(&mut store.warnings);
        }
        let stuck = step.loaded == 0 && step.unloaded == 0;
        if step.pending == 0 || stuck {
            current = None;
            *shared.idle_at.lock().unwrap() = Some(Instant::now());
            shared.busy.store(false, Ordering::SeqCst);
            if stuck && step.pending > 0 {
                // Waiting for retired pages to be released by readers.
                std::thread::sleep(Duration::from_millis(2));
                current = Some(req);
                shared.busy.store(true, Ordering::SeqCst);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geom::RootCube;
    use crate::octree::NodeStore;
    use crate::render::{trace_frame, Camera, Frame, Targets};
    use crate::store::file;
    use crate::traverse::testing::{random_tree, Rng};
    use crate::traverse::Algo;
    use glam::Vec3;

    #[test]
    fn a_loader_thread_that_dies_is_reported_not_waited_for() {
        let dir = tempfile::tempdir().unwrap();
        let t = random_tree(&mut Rng(3), RootCube { min: Vec3::splat(-1.0), size: 2.0 }, 5, 10, 2);
        let p = dir.path().join("d.svo");
        file::write(&t, &p, 16).unwrap();
        let streamer = Streamer::spawn(Loader::open(&p, None).unwrap(), |_, _, _| panic!("injected fault"));
        let t0 = std::time::Instant::now();
        let why = loop {
            if let Some(why) = streamer.failure() {
                break why;
            }
            assert!(t0.elapsed().as_secs() < 30, "the failure is seen");
            std::thread::sleep(std::time::Duration::from_millis(1));
        };
        assert_eq!(why, "the loader thread panicked: injected fault");
        let running = Streamer::start(Loader::open(&p, None).unwrap());
        std::thread::sleep(std::time::Duration::from_millis(5));
        assert_eq!(running.failure(), None, "a live loader has not failed");
    }

    /// The loader thread evicting and refilling three slots while this thread
    /// reads every published snapshot's pages, at a size Miri runs.
    #[test]
    fn snapshots_read_on_the_render_thread_hold_the_file_while_the_loader_thread_evicts() {
        use crate::store::loader::tests::{assert_pages_hold_the_file, octant_requests, tiny_file};
        let dir = tempfile::tempdir().unwrap();
        let (p, flat) = tiny_file(dir.path());
        let streamer =
            Streamer::start(Loader::open(&p, Some(3 * super::super::pages::page_bytes(16))).unwrap());
        let (mut looks, mut most) = (0, 0);
        let t0 = std::time::Instant::now();
        for req in &octant_requests(&flat.root, 4) {
            streamer.request(*req);
            // Read snapshots while the loader works, until it has done this request.
            loop {
                let done = streamer.idle() && streamer.pending() == 0;
                most = most.max(assert_pages_hold_the_file(&streamer.snapshot(), &flat));
                looks += 1;
                if done {
                    break;
                }
                assert!(t0.elapsed().as_secs() < 600, "the loader finishes");
                std::thread::yield_now();
            }
        }
        assert_eq!(
            assert_pages_hold_the_file(&streamer.snapshot(), &flat),
            1,
            "everything, at depth 1: the root page"
        );
        assert!(most <= 3, "{most} pages in three slots after {looks} looks");
        assert!(streamer.stop().stats.pages_read > 3);
    }

    #[test]
    #[cfg_attr(miri, ignore = "renders over rayon (Stacked Borrows fails crossbeam-epoch); slow")]
    fn rendering_and_loading_run_concurrently_under_camera_jumps() {
        let dir = tempfile::tempdir().unwrap();
        let mut rng = Rng(31);
        let root = RootCube { min: Vec3::splat(-1.0), size: 2.0 };
        let t = random_tree(&mut rng, root, 8, 80, 4);
        let p = dir.path().join("c.svo");
        file::write(&t, &p, 32).unwrap();
        // 80 of the file's 231 pages: jumps evict, the settled view (55 pages) fits.
        let budget = 80 * super::super::pages::page_bytes(32);
        let streamer = Streamer::start(Loader::open(&p, Some(budget)).unwrap());
        let mut f = Frame::default();
        for i in 0..400 {
            let eye = root.center() + rng.dir() * (0.1 + 2.5 * rng.f32());
            let cam = Camera::new(eye, root.center() + rng.dir() * 0.5, Vec3::Y, 60.0, 24, 16);
            let snap = streamer.snapshot();
            trace_frame(Algo::Scalar, &*snap, &cam, 8, Targets::default(), &mut f);
            assert!(snap.resident_bytes() <= budget);
            for &n in &f.index {
                if n != u32::MAX {
                    assert!((n as u64) < snap.node_count);
                    assert!(snap.node(n).normal_vec().is_finite());
                }
            }
            streamer.request(Request { eye, frustum: Some(cam.frustum_planes()), depth: (i % 9) as u32 });
            if i % 50 == 0 {
                std::thread::sleep(std::time::Duration::from_millis(1));
            }
        }
        // Settle on one view: the picture fills in to the full load's, at a
        // depth whose subspaces fit the budget.
        let cam = Camera::framing(&root, 32, 24);
        streamer.request(Request { eye: cam.eye, frustum: Some(cam.frustum_planes()), depth: 4 });
        let t0 = std::time::Instant::now();
        std::thread::sleep(std::time::Duration::from_millis(5));
        while !(streamer.idle() && streamer.pending() == 0) {
            assert!(t0.elapsed().as_secs() < 30, "loader finishes");
            std::thread::sleep(std::time::Duration::from_millis(2));
        }
        let snap = streamer.snapshot();
        let (mut a, mut b) = (Frame::default(), Frame::default());
        let flat = file::read(&p).unwrap();
        trace_frame(Algo::Scalar, &flat, &cam, 4, Targets::default(), &mut a);
        trace_frame(Algo::Scalar, &*snap, &cam, 4, Targets::default(), &mut b);
        let differ = a.index.iter().zip(&b.index).filter(|(x, y)| x != y).count();
        assert_eq!(differ, 0, "{differ} pixels differ from the full load");
        assert!(a.hit_pixels() > 0);
        assert!(streamer.take_warnings().is_empty());
        drop(snap);
        let store = streamer.stop();
        assert!(store.loaded_links() > 0);
    }
}
