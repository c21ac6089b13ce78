//! Run-time loading (thesis 3.2.3): which SubspaceLinks are resident, page
//! reference counts, reading pages into place, and publishing new page tables
//! in one step.
//!
//! A load step takes an axis-aligned region (the view frustum, tested against
//! each link's subspace cube) and a desired depth; walks the links depth-first
//! selecting those inside whose start depth is at most the desired depth (and
//! whose parent is selected); keeps them within the memory budget, nearest and
//! coarsest first; unloads resident links no longer selected (a page whose count
//! drops to zero leaves the table, and its slot is reused once no snapshot holds
//! it); reads the missing pages in file order straight into free slots, checking
//! each page's CRC and descriptors; and publishes the new table. Pages are used
//! as they are read: the thesis's creation of traversal data (ParentNodeLinks,
//! copying pages that gain links) is gone, because nodes store their children
//! and the page table says whether they are there.

use super::file::SvoFile;
use super::link::{SubspaceLink, NONE};
use super::pages::{page_bytes, Pools, Snapshot, NOT_LOADED};
use super::SvoError;
use crate::geom::RootCube;
use arc_swap::ArcSwap;
use glam::Vec3;
use std::collections::{HashSet, VecDeque};
use std::path::Path;
use std::sync::Arc;

/// Slots beyond the file's pages (or the budget's), for pages a view change
/// unloads while a renderer still holds the snapshot that shows them.
const SPARE_SLOTS: usize = 4;

/// What the renderer needs loaded.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Request {
    pub eye: Vec3,
    /// Inward-facing planes (n, d) with n·x + d ≥ 0 inside; `None`: everything.
    pub frustum: Option<[[f32; 4]; 5]>,
    /// Desired tree depth.
    pub depth: u32,
}

impl Request {
    /// Everything, to the leaves: a full load.
    pub fn everything(levels: u32) -> Request {
        Request { eye: Vec3::ZERO, frustum: None, depth: levels }
    }
}

#[derive(Clone, Copy, Debug, Default)]
struct LinkState {
    loaded: bool,
    failed: bool,
}

/// Cumulative loader figures.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct LoadStats {
    pub pages_read: u64,
    /// Node data read (descriptors and attributes, as used).
    pub bytes_read: u64,
    /// Time reading pages into place, checking and (if stored compressed)
    /// decompressing them.
    pub read_seconds: f64,
    /// Time in load steps, selection and publishing included.
    pub step_seconds: f64,
    pub damaged_pages: u64,
}

/// Result of one load step.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Step {
    /// Selected links still not resident (work left for later steps).
    pub pending: usize,
    pub loaded: usize,
    pub unloaded: usize,
    /// The depth the selection completes (the desired depth, or less where the
    /// budget does not hold it).
    pub depth: u32,
}

/// The run-time loader of one `.svo` file (thesis 3.2.3): which subspaces are
/// resident, the page pools they live in, and the page table it publishes.
pub struct Loader {
    file: SvoFile,
    links: Vec<SubspaceLink>,
    state: Vec<LinkState>,
    page_refs: Vec<u32>,
    table: Vec<u32>,
    free: Vec<u32>,
    retired: VecDeque<(Arc<Snapshot>, Vec<u32>)>,
    pools: Arc<Pools>,
    published: Arc<ArcSwap<Snapshot>>,
    version: u64,
    shift: u32,
    reported: HashSet<u64>,
    target_depth: u32,
    pub stats: LoadStats,
    /// Damage found while streaming, one per damaged page, for the caller to
    /// show; the page's subspaces stay at the coarser level.
    pub warnings: Vec<SvoError>,
}

impl Loader {
    /// Opens `path` with room for `budget_bytes` of resident node data
    /// (descriptors and attributes), or for the whole file when `None`; a budget
    /// larger than the file holds the file.
    pub fn open(path: &Path, budget_bytes: Option<u64>) -> Result<Loader, SvoError> {
        let file = SvoFile::open(path)?;
        let h = &file.header;
        if !h.page_size.is_power_of_two() {
            return Err(SvoError::PageSize { path: path.to_path_buf(), page_size: h.page_size });
        }
        let pages = h.page_count as usize;
        let pb = page_bytes(h.page_size);
        let slots = match budget_bytes {
            None => pages + SPARE_SLOTS,
            Some(b) => {
                let slots = (b / pb) as usize;
                // The root's page and one more to swap with.
                if slots < 2 {
                    return Err(SvoError::Budget {
                        path: path.to_path_buf(),
                        budget_bytes: b,
                        page_bytes: pb,
                        slots,
                        needed: 2,
                    });
                }
                slots.min(pages + SPARE_SLOTS)
            }
        };
        let pools = Arc::new(Pools {
            nodes: super::pages::Pool::new(slots, h.page_size),
            attrs: super::pages::Pool::new(slots, h.page_size),
            slots,
        });
        let shift = h.page_size.trailing_zeros();
        let table = vec![NOT_LOADED; pages];
        let snapshot = Snapshot {
            table: table.clone(),
            pools: pools.clone(),
            shift,
            root: h.root,
            levels: h.levels,
            node_count: h.slot_count,
            page_size: h.page_size,
            pages_resident: 0,
            version: 0,
            target_depth: 0,
        };
        let links = file.links.clone();
        Ok(Loader {
            state: vec![LinkState::default(); links.len()],
            page_refs: vec![0; pages],
            table,
            free: (0..slots as u32).rev().collect(),
            retired: VecDeque::new(),
            published: Arc::new(ArcSwap::from_pointee(snapshot)),
            pools,
            version: 0,
            shift,
            reported: HashSet::new(),
            target_depth: 0,
            stats: LoadStats::default(),
            warnings: Vec::new(),
            links,
            file,
        })
    }

    /// Opens and loads the whole file through the store; any damage is an error.
    pub fn open_full(path: &Path) -> Result<Loader, SvoError> {
        let mut s = Loader::open(path, None)?;
        let levels = s.file.header.levels;
        s.step(&Request::everything(levels), usize::MAX);
        if !s.warnings.is_empty() {
            return Err(s.warnings.swap_remove(0));
        }
        // Selected links still pending are links not loaded.
        if let Some(i) = s.state.iter().position(|l| !l.loaded) {
            let page = s.page_of(i) as u64;
            return Err(SvoError::Damaged {
                path: path.to_path_buf(),
                what: format!("subspace link {i} could not be loaded"),
                page: Some(page),
                bytes: Some(s.file.page_bytes(page)),
            });
        }
        Ok(s)
    }

    /// The shared handle through which snapshots are published.
    pub fn published(&self) -> Arc<ArcSwap<Snapshot>> {
        self.published.clone()
    }
    pub fn snapshot(&self) -> Arc<Snapshot> {
        self.published.load_full()
    }
    pub fn root(&self) -> RootCube {
        self.file.header.root
    }
    pub fn levels(&self) -> u32 {
        self.file.header.levels
    }
    pub fn page_size(&self) -> u32 {
        self.file.header.page_size
    }
    /// The open file (header, level counts, links).
    pub fn file(&self) -> &SvoFile {
        &self.file
    }
    pub fn links(&self) -> &[SubspaceLink] {
        &self.links
    }
    pub fn disk_bytes(&self) -> u64 {
        self.file.disk_bytes
    }
    /// Bytes the pools reserve: the memory budget in pages.
    pub fn capacity_bytes(&self) -> u64 {
        self.pools.slots as u64 * page_bytes(self.page_size())
    }
    /// Bytes of node data resident now.
    pub fn resident_bytes(&self) -> u64 {
        self.resident_pages() as u64 * page_bytes(self.page_size())
    }
    pub fn loaded_links(&self) -> usize {
        self.state.iter().filter(|s| s.loaded).count()
    }
    /// Sum of page reference counts (zero once everything is unloaded).
    pub fn total_page_refs(&self) -> u64 {
        self.page_refs.iter().map(|&r| r as u64).sum()
    }
    pub fn resident_pages(&self) -> usize {
        self.table.iter().filter(|&&s| s != NOT_LOADED).count()
    }

    fn page_of(&self, link: usize) -> usize {
        (self.links[link].start_node >> self.shift) as usize
    }

    /// World-space cube of a link's subspace.
    fn cube(&self, l: &SubspaceLink) -> (Vec3, f32) {
        let r = self.root();
        let size = r.size / (1u64 << l.subspace_depth) as f32;
        (r.min + Vec3::from(l.subspace_cell.map(|c| c as f32)) * size, size)
    }

    /// The links a request selects, and the depth they complete: the deepest
    /// depth D ≤ the desired one at which every selected link starting at or
    /// above D fits the budget. What does not fit is least needed: the deepest
    /// levels go first.
    fn selected(&self, req: &Request) -> (Vec<usize>, u32) {
        let mut found: Vec<(u32, usize)> = Vec::new();
        if self.links.is_empty() {
            return (Vec::new(), 0);
        }
        let mut todo = vec![0usize];
        while let Some(i) = todo.pop() {
            let l = &self.links[i];
            if self.state[i].failed || l.start_node_depth > req.depth {
                continue;
            }
            if let Some(planes) = &req.frustum {
                let (lo, size) = self.cube(l);
                let outside = planes.iter().any(|p| {
                    let n = Vec3::new(p[0], p[1], p[2]);
                    // The cube corner furthest along the plane normal.
                    let far = lo + Vec3::select(n.cmpge(Vec3::ZERO), Vec3::splat(size), Vec3::ZERO);
                    n.dot(far) + p[3] < 0.0
                });
                if outside {
                    continue;
                }
            }
            found.push((l.start_node_depth, i));
            todo.extend(l.children.iter().filter(|&&c| c != NONE).map(|&c| c as usize));
        }
        found.sort_unstable();
        let allowed = self.pools.slots;
        let mut pages = HashSet::new();
        let mut depth = req.depth;
        let mut k = 0;
        while k < found.len() {
            let d = found[k].0;
            let mut j = k;
            while j < found.len() && found[j].0 == d {
                pages.insert(self.page_of(found[j].1));
                j += 1;
            }
            if pages.len() > allowed {
                depth = d.saturating_sub(1);
                found.truncate(k);
                break;
            }
            k = j;
        }
        (found.into_iter().map(|(_, i)| i).collect(), depth)
    }

    /// Frees the slots of retired snapshots no reader holds any more, oldest
    /// first (a slot retired with one snapshot is in the older ones too).
    fn reclaim(&mut self) {
        while let Some((snap, _)) = self.retired.front_mut() {
            // `get_mut` succeeds only for the last reference (arc-swap counts
            // its guards on the old snapshot before `swap` returns it), and its
            // acquire load of the count synchronizes with each reader's release
            // of theirs: the readers' reads of these slots happen before the
            // loader writes into them. `strong_count` is a relaxed load and does
            // not order them; only dropping the last reference did.
            if Arc::get_mut(snap).is_none() {
                break;
            }
            let (_, slots) = self.retired.pop_front().unwrap();
            self.free.extend(slots);
        }
    }

    /// One load step toward `req`, reading `max_pages` new pages (fewer if
    /// fewer are missing or free slots run out), then publishing. Call
    /// repeatedly until `pending` is zero. While the step has spent less time
    /// reading than selecting, it reads on past `max_pages`: selection costs
    /// time in the number of links, so with small pages a fixed page count per
    /// step made a full load quadratic (the 9-level bunny at 16 nodes a page,
    /// 185,702 links: 48 ms a step for 32 pages, two minutes; issue 15 row 1).
    pub fn step(&mut self, req: &Request, max_pages: usize) -> Step {
        let t_step = std::time::Instant::now();
        self.reclaim();
        let (wanted, depth) = self.selected(req);
        self.target_depth = depth;
        let wanted_set: HashSet<usize> = wanted.iter().copied().collect();
        let mut step = Step::default();
        let mut retire: Vec<u32> = Vec::new();

        // Unload what is no longer wanted.
        for s in 0..self.links.len() {
            if !self.state[s].loaded || wanted_set.contains(&s) {
                continue;
            }
            self.state[s].loaded = false;
            let p = self.page_of(s);
            self.page_refs[p] -= 1;
            if self.page_refs[p] == 0 {
                retire.push(std::mem::replace(&mut self.table[p], NOT_LOADED));
            }
            step.unloaded += 1;
        }

        // Read the missing pages of wanted links, in file order, into free slots.
        let mut to_read: Vec<usize> = wanted
            .iter()
            .filter(|&&s| !self.state[s].loaded)
            .map(|&s| self.page_of(s))
            .filter(|&p| self.table[p] == NOT_LOADED)
            .collect::<HashSet<_>>()
            .into_iter()
            .collect();
        to_read.sort_unstable();
        to_read.truncate(self.free.len());
        let t_read = std::time::Instant::now();
        let selecting = t_read - t_step;
        for (k, &p) in to_read.iter().enumerate() {
            if k >= max_pages && t_read.elapsed() >= selecting {
                break;
            }
            let slot = self.free.pop().expect("counted above");
            let slots = self.file.page_nodes(p as u64);
            let n = (slots.end - slots.start) as usize;
            // SAFETY: a free slot is one no table names (never used, or retired
            // and reclaimed: dropped from the table, and every snapshot that
            // named it released, in an order `reclaim` makes happen before this
            // write); it is published only after this read, by the swap in
            // `publish` (release, and readers load with acquire). The loader
            // holds no other reference into it: `nodes` and `attrs` are in two
            // pools, and both end with this iteration.
            let (nodes, attrs) = unsafe {
                (
                    self.pools.nodes.slot_mut_unpublished(slot as usize, n),
                    self.pools.attrs.slot_mut_unpublished(slot as usize, n),
                )
            };
            match self.file.read_page_into(p as u64, nodes, attrs) {
                Ok(()) => {
                    self.table[p] = slot;
                    self.stats.pages_read += 1;
                    self.stats.bytes_read += n as u64 * crate::octree::NODE_BYTES;
                }
                Err(e) => {
                    self.free.push(slot);
                    self.mark_page_failed(p, e);
                }
            }
        }
        self.stats.read_seconds += t_read.elapsed().as_secs_f64();

        // A wanted link whose page is resident is loaded.
        for &s in &wanted {
            let p = self.page_of(s);
            let st = &mut self.state[s];
            if st.loaded || st.failed || self.table[p] == NOT_LOADED {
                continue;
            }
            st.loaded = true;
            self.page_refs[p] += 1;
            step.loaded += 1;
        }
        step.pending = wanted.iter().filter(|&&s| !self.state[s].loaded && !self.state[s].failed).count();
        step.depth = depth;
        if step.loaded + step.unloaded > 0
            || !retire.is_empty()
            || self.published.load().target_depth != depth
        {
            self.publish(retire);
        }
        self.stats.step_seconds += t_step.elapsed().as_secs_f64();
        step
    }

    /// Unloads every link (for tests and shutdown).
    pub fn unload_all(&mut self) -> Step {
        let none = Request { eye: Vec3::ZERO, frustum: None, depth: 0 };
        // Depth 0 still selects the root link; an empty frustum selects nothing.
        let nothing = Request { frustum: Some([[0.0, 0.0, 0.0, -1.0]; 5]), ..none };
        self.step(&nothing, 0)
    }

    fn mark_page_failed(&mut self, p: usize, error: SvoError) {
        for (i, l) in self.links.iter().enumerate() {
            if (l.start_node >> self.shift) as usize == p {
                self.state[i].failed = true;
            }
        }
        if self.reported.insert(p as u64) {
            self.stats.damaged_pages += 1;
            self.warnings.push(error);
        }
    }

    fn publish(&mut self, retire: Vec<u32>) {
        self.version += 1;
        let h = &self.file.header;
        let snap = Arc::new(Snapshot {
            table: self.table.clone(),
            pools: self.pools.clone(),
            shift: self.shift,
            root: h.root,
            levels: h.levels,
            node_count: h.slot_count,
            page_size: h.page_size,
            pages_resident: self.table.iter().filter(|&&s| s != NOT_LOADED).count(),
            version: self.version,
            target_depth: self.target_depth,
        });
        let old = self.published.swap(snap);
        self.retired.push_back((old, retire));
        self.reclaim();
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::octree::Octree;
    use crate::render::{trace_frame, Camera, Frame, Targets};
    use crate::store::file;
    use crate::traverse::testing::{random_tree, Rng};
    use crate::traverse::Algo;

    fn sample_file(dir: &Path, page_size: u32) -> (std::path::PathBuf, Octree) {
        let mut rng = Rng(21);
        let t = random_tree(&mut rng, RootCube { min: Vec3::new(-1.0, -1.0, -1.0), size: 2.0 }, 7, 60, 3);
        let p = dir.join("s.svo");
        file::write(&t, &p, page_size).unwrap();
        (p.clone(), file::read(&p).unwrap())
    }

    fn frame<S: crate::octree::NodeStore + ?Sized>(s: &S, cam: &Camera, stop: u32) -> Frame {
        let mut f = Frame::default();
        trace_frame(Algo::Scalar, s, cam, stop, Targets::default(), &mut f);
        f
    }

    fn cameras(root: &RootCube) -> Vec<Camera> {
        vec![
            Camera::framing(root, 48, 36),
            Camera::new(Vec3::new(0.3, 0.2, 0.1), Vec3::new(-1.0, -0.5, 0.0), Vec3::Y, 80.0, 40, 30),
            Camera::new(Vec3::new(-3.0, 0.5, 0.0), Vec3::new(0.0, -0.2, 0.1), Vec3::Y, 30.0, 40, 30),
        ]
    }

    /// 80 voxels scattered over 4 levels, in pages of 16 nodes: 14 pages, and
    /// octants whose links fill three slots at depths 2 to 4. Small enough for
    /// Miri, and built without rayon, whose crossbeam-epoch Miri's Stacked
    /// Borrows rejects (crossbeam-rs/crossbeam#545; it passes Tree Borrows).
    pub(crate) fn tiny_file(dir: &Path) -> (std::path::PathBuf, Octree) {
        let t = random_tree(&mut Rng(21), RootCube { min: Vec3::splat(-1.0), size: 2.0 }, 4, 80, 1);
        let p = dir.join("tiny.svo");
        file::write(&t, &p, 16).unwrap();
        (p.clone(), file::read(&p).unwrap())
    }

    /// Checks every node and attribute of every page `snap`'s table names
    /// against the file's; returns the pages checked.
    pub(crate) fn assert_pages_hold_the_file(snap: &Snapshot, flat: &Octree) -> usize {
        use crate::octree::NodeStore;
        let ps = snap.page_size as usize;
        let mut pages = 0;
        for (p, &slot) in snap.table.iter().enumerate().filter(|(_, &s)| s != NOT_LOADED) {
            for i in p * ps..((p + 1) * ps).min(flat.nodes.len()) {
                let v = snap.version;
                assert_eq!(
                    snap.node(i as u32),
                    flat.nodes[i],
                    "node {i}, page {p}, slot {slot}, version {v}"
                );
                assert_eq!(
                    snap.attributes(i as u32),
                    flat.attrs[i],
                    "node {i}, page {p}, slot {slot}, version {v}"
                );
            }
            pages += 1;
        }
        pages
    }

    /// The eight octants of the root cube as frusta (each a little inside its
    /// octant, so that cubes beside it, which touch its planes, stay out), then
    /// everything: requests that swap pages in and out.
    pub(crate) fn octant_requests(root: &RootCube, depth: u32) -> Vec<Request> {
        let h = root.size / 2.0;
        let mut out: Vec<Request> = (0..8)
            .map(|o| {
                let lo = root.min + Vec3::new((o & 1) as f32, (o >> 1 & 1) as f32, (o >> 2) as f32) * h;
                let (lo, hi) = (lo + Vec3::splat(h / 64.0), lo + Vec3::splat(h * 63.0 / 64.0));
                // x and y on both sides, z on the side of the middle.
                let z = if o >> 2 == 0 { [0.0, 0.0, -1.0, hi.z] } else { [0.0, 0.0, 1.0, -lo.z] };
                let planes = [
                    [1.0, 0.0, 0.0, -lo.x],
                    [-1.0, 0.0, 0.0, hi.x],
                    [0.0, 1.0, 0.0, -lo.y],
                    [0.0, -1.0, 0.0, hi.y],
                    z,
                ];
                Request { eye: lo, frustum: Some(planes), depth }
            })
            .collect();
        out.push(Request::everything(depth));
        out
    }

    /// Snapshots held across load steps keep their pages intact while a budget
    /// of three slots evicts pages and reads others into the freed slots.
    #[test]
    fn held_snapshots_keep_their_pages_while_a_tiny_budget_evicts_and_reuses_slots() {
        let dir = tempfile::tempdir().unwrap();
        let (p, flat) = tiny_file(dir.path());
        let mut s = Loader::open(&p, Some(3 * page_bytes(16))).unwrap();
        assert_eq!(s.pools.slots, 3);
        let mut held: VecDeque<Arc<Snapshot>> = VecDeque::new();
        let mut slot_page: Vec<HashSet<usize>> = vec![HashSet::new(); 3];
        for (i, req) in octant_requests(&s.root(), 4).iter().cycle().take(18).enumerate() {
            s.step(req, 1 + i % 2);
            let snap = s.snapshot();
            for (p, &slot) in snap.table.iter().enumerate().filter(|(_, &s)| s != NOT_LOADED) {
                slot_page[slot as usize].insert(p);
            }
            held.push_back(snap);
            // Hold the last three snapshots (one held pins its slots), dropping
            // the oldest sometimes first and sometimes last.
            if held.len() > 3 {
                let _ = if i % 3 == 0 { held.pop_back() } else { held.pop_front() };
            }
            for h in &held {
                assert_pages_hold_the_file(h, &flat);
            }
        }
        assert!(s.stats.pages_read > 3, "{} pages read", s.stats.pages_read);
        assert!(slot_page.iter().any(|p| p.len() > 1), "a slot held different pages: {slot_page:?}");
        drop(held);
        s.unload_all();
        assert_eq!((s.total_page_refs(), s.resident_pages()), (0, 0));
    }

    /// A reader on another thread checks a snapshot and drops it while the
    /// loader waits for that snapshot's slots: the loader may write them only
    /// after the reader's reads (Miri's race detector checks that it does).
    #[test]
    fn slots_are_refilled_only_after_the_reader_that_held_them_is_done() {
        let dir = tempfile::tempdir().unwrap();
        let (p, flat) = tiny_file(dir.path());
        let pages = SvoFile::open(&p).unwrap().header.page_count as usize;
        // A slot a page: a full load leaves none free.
        let mut s = Loader::open(&p, Some(pages as u64 * page_bytes(16))).unwrap();
        assert_eq!(s.pools.slots, pages);
        let all = Request::everything(4);
        s.step(&all, usize::MAX);
        let snap = s.snapshot();
        assert_eq!(snap.pages_resident, pages);
        let flat = Arc::new(flat);
        let reader = {
            let flat = flat.clone();
            // The snapshot moves to the reader, which drops it when done.
            std::thread::spawn(move || assert_pages_hold_the_file(&snap, &flat))
        };
        s.unload_all();
        let mut steps = 0;
        while s.step(&all, usize::MAX).pending > 0 {
            steps += 1;
            assert!(steps < 100_000, "the reader releases its snapshot");
            // Let the reader run (under Miri, rather than step again).
            std::thread::sleep(std::time::Duration::from_millis(1));
        }
        assert_eq!(reader.join().unwrap(), pages);
        assert_eq!(assert_pages_hold_the_file(&s.snapshot(), &flat), pages);
        assert_eq!(s.stats.pages_read, 2 * pages as u64);
    }

    /// Two readers on other threads take published snapshots (counted ones,
    /// and through arc-swap's uncounted guards, in turn) and check their pages
    /// while the loader swaps pages through three slots.
    #[test]
    fn concurrent_readers_see_only_whole_pages_while_the_loader_evicts() {
        let dir = tempfile::tempdir().unwrap();
        let (p, flat) = tiny_file(dir.path());
        let flat = Arc::new(flat);
        let mut s = Loader::open(&p, Some(3 * page_bytes(16))).unwrap();
        let published = s.published();
        let done = Arc::new(std::sync::atomic::AtomicBool::new(false));
        let readers: Vec<_> = (0..2)
            .map(|r| {
                let (flat, published, done) = (flat.clone(), published.clone(), done.clone());
                std::thread::spawn(move || {
                    let (mut looks, mut versions) = (0, HashSet::new());
                    while looks < 2 || (looks < 24 && !done.load(std::sync::atomic::Ordering::Relaxed)) {
                        let v = if (looks + r) % 2 == 0 {
                            let snap = published.load_full();
                            assert_pages_hold_the_file(&snap, &flat);
                            snap.version
                        } else {
                            let snap = published.load();
                            assert_pages_hold_the_file(&snap, &flat);
                            snap.version
                        };
                        versions.insert(v);
                        looks += 1;
                        std::thread::yield_now();
                    }
                    versions.len()
                })
            })
            .collect();
        // At least 18 steps, and on until the loader has swapped pages through
        // its slots: a reader's snapshot keeps the slots it names from being
        // reclaimed, so how many pages 18 steps read depends on how the threads
        // interleave (3, once, in CI on two cores, where the test asked for more).
        for (i, req) in octant_requests(&s.root(), 4).iter().cycle().enumerate() {
            s.step(req, 1 + i % 2);
            std::thread::yield_now();
            if (i + 1 >= 18 && s.stats.pages_read > 3) || i + 1 >= 10_000 {
                break;
            }
        }
        done.store(true, std::sync::atomic::Ordering::Relaxed);
        for r in readers {
            assert!(r.join().unwrap() >= 1);
        }
        assert!(s.stats.pages_read > 3, "{} pages read", s.stats.pages_read);
    }

    #[test]
    #[cfg_attr(miri, ignore = "renders over rayon (Stacked Borrows fails crossbeam-epoch); slow")]
    fn a_full_load_through_the_store_renders_like_the_flat_octree() {
        let dir = tempfile::tempdir().unwrap();
        let (p, flat) = sample_file(dir.path(), 64);
        let store = Loader::open_full(&p).unwrap();
        let snap = store.snapshot();
        assert_eq!(store.loaded_links(), store.links().len());
        for cam in cameras(&flat.root) {
            let (a, b) = (frame(&flat, &cam, 7), frame(&*snap, &cam, 7));
            assert_eq!(a.index, b.index);
            assert_eq!(a.depth, b.depth);
            assert!(a.hit_pixels() > 0);
        }
    }

    #[test]
    #[cfg_attr(miri, ignore = "renders over rayon (Stacked Borrows fails crossbeam-epoch); slow")]
    fn streamed_loads_equal_the_full_load_at_their_depth_and_unload_to_zero() {
        let dir = tempfile::tempdir().unwrap();
        let (p, flat) = sample_file(dir.path(), 16);
        for cam in cameras(&flat.root) {
            for depth in [2u32, 4, 7] {
                let mut s = Loader::open(&p, Some(1 << 30)).unwrap();
                let req = Request { eye: cam.eye, frustum: Some(cam.frustum_planes()), depth };
                let mut steps = 0;
                while s.step(&req, 3).pending > 0 {
                    steps += 1;
                    assert!(steps < 10_000);
                }
                let snap = s.snapshot();
                let (a, b) = (frame(&flat, &cam, depth), frame(&*snap, &cam, depth));
                assert_eq!(a.index, b.index, "depth {depth}");
                assert_eq!(a.depth, b.depth);
                drop(snap);
                s.unload_all();
                assert_eq!(s.total_page_refs(), 0);
                assert_eq!(s.loaded_links(), 0);
                assert_eq!(s.resident_pages(), 0);
            }
        }
    }

    #[test]
    #[cfg_attr(miri, ignore = "renders over rayon (Stacked Borrows fails crossbeam-epoch); slow")]
    fn a_budget_too_small_for_the_desired_depth_completes_a_shallower_one() {
        let dir = tempfile::tempdir().unwrap();
        let (p, flat) = sample_file(dir.path(), 16);
        let cam = Camera::framing(&flat.root, 48, 36);
        let mut s = Loader::open(&p, Some(30 * page_bytes(16))).unwrap();
        let req = Request { eye: cam.eye, frustum: Some(cam.frustum_planes()), depth: 7 };
        let mut step = s.step(&req, 5);
        while step.pending > 0 {
            step = s.step(&req, 5);
        }
        assert!(step.depth < 7 && step.depth > 0, "depth {}", step.depth);
        let snap = s.snapshot();
        assert_eq!(snap.target_depth, step.depth);
        let (a, b) = (frame(&flat, &cam, step.depth), frame(&*snap, &cam, step.depth));
        assert_eq!(a.index, b.index);
        assert!(snap.resident_bytes() <= 30 * page_bytes(16));
    }

    #[test]
    #[cfg_attr(miri, ignore = "renders over rayon (Stacked Borrows fails crossbeam-epoch); slow")]
    fn the_budget_holds_through_a_fly_through() {
        let dir = tempfile::tempdir().unwrap();
        let (p, flat) = sample_file(dir.path(), 16);
        let budget = 24 * page_bytes(16);
        let mut s = Loader::open(&p, Some(budget)).unwrap();
        let mut rng = Rng(5);
        for i in 0..200 {
            let eye = flat.root.center() + rng.dir() * (0.2 + 2.0 * rng.f32());
            let cam = Camera::new(eye, flat.root.center() + rng.dir() * 0.3, Vec3::Y, 60.0, 32, 24);
            let req = Request { eye, frustum: Some(cam.frustum_planes()), depth: 1 + i % 7 };
            for _ in 0..3 {
                s.step(&req, 4);
                let snap = s.snapshot();
                assert!(snap.resident_bytes() <= budget, "frame {i}: {} > {budget}", snap.resident_bytes());
                assert!(s.resident_pages() * page_bytes(16) as usize <= budget as usize);
                // Every picture is valid while pages come and go.
                let f = frame(&*snap, &cam, 7);
                assert!(f.index.iter().all(|&n| n == u32::MAX || (n as u64) < snap.node_count));
            }
        }
    }

    #[test]
    #[cfg_attr(miri, ignore = "renders over rayon (Stacked Borrows fails crossbeam-epoch); slow")]
    fn a_damaged_page_leaves_its_subspace_coarse_and_is_reported_once() {
        let dir = tempfile::tempdir().unwrap();
        let (p, flat) = sample_file(dir.path(), 16);
        let mut bytes = std::fs::read(&p).unwrap();
        let f = SvoFile::open(&p).unwrap();
        let pages = f.header.page_count;
        // Flip a bit in the last page's nodes.
        let last = (f.node_offset() + f.header.slot_count * crate::octree::NODE_BYTES - 5) as usize;
        drop(f);
        bytes[last] ^= 0x20;
        std::fs::write(&p, &bytes).unwrap();
        let e = Loader::open_full(&p).err().expect("a full load fails").to_string();
        assert!(
            e.contains("s.svo") && e.contains("damaged") && e.contains(&format!("page {}", pages - 1)),
            "{e}"
        );
        let mut s = Loader::open(&p, None).unwrap();
        let req = Request::everything(7);
        for _ in 0..5 {
            s.step(&req, usize::MAX);
        }
        assert_eq!(s.warnings.len(), 1, "{:?}", s.warnings);
        assert_eq!(s.stats.damaged_pages, 1);
        assert!(s.loaded_links() < s.links().len());
        let snap = s.snapshot();
        let cam = Camera::framing(&flat.root, 48, 36);
        let (a, b) = (frame(&flat, &cam, 7), frame(&*snap, &cam, 7));
        assert!(b.hit_pixels() >= a.hit_pixels() * 9 / 10, "the rest renders");
    }
}
