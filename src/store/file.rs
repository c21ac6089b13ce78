//! The `.svo` file: the octree's nodes in fixed-size pages, in the form the
//! renderer uses them (thesis 3.2, with chapter 7's "same hierarchy on disk and
//! in memory"), with checksums so that damage is found and located.
//!
//! Layout (all integers little-endian):
//!
//! ```text
//! 0   magic "SVOCAST\0"            8   version u32        12  header_bytes u32
//! 16  levels u32                   20  page_size u32 (slots per page)
//! 24  root_min [f32; 3]            36  root_size f32
//! 40  node_count u64 (nodes)       48  slot_count u64 (node indices, padding included)
//! 56  page_count u64               64  section_count u32
//! 68  header_crc u32 (CRC-32 of the header and section table, this field taken as zero)
//! 72  section table: section_count × { kind u32, layout u32, offset u64, length u64,
//!                                      crc u32, codec u32 }
//! ```
//!
//! Sections, in file order: the node pages, the page index (compressed files
//! only), the SubspaceLink array (depth-first), the page CRC table and the node
//! count per level, each of the last three with its own CRC-32. A page holds
//! `page_size` slots (the last page fewer): their 8-byte [`Descriptor`]s, then
//! their 4-byte [`Attributes`], exactly as a page slot holds them at run time, so
//! a loader reads a page into place, checks its CRC-32 and its descriptors, and
//! builds nothing. Nodes are in the SubspaceLink layout (thesis 3.2.2, with
//! sibling groups kept within a page, [`super::layout()`]); a node's children
//! are consecutive, so the descriptor names only the first. With the codec
//! `lz4` each page is compressed on its own (the CRC covers the stored bytes)
//! and the page index gives each page's offset and length in the node
//! section. Readers find sections through the table and skip kinds they do not
//! know. Files are written under a temporary name and renamed into place.
//!
//! Version 3 (this one) replaced version 2's 16-byte storage nodes, from which
//! the loader rebuilt 48 bytes of traversal data per node, with these pages;
//! older files are refused with a message to voxelize the mesh again.

use super::layout::{layout_stream, LayoutError, LevelSource, Slot, MAX_PAGE_SIZE, MIN_PAGE_SIZE};
use super::link::{check_links, LinkError, SubspaceLink, NONE};
use super::SvoError;
use crate::geom::RootCube;
use crate::octree::{Attributes, Descriptor, Octree, NODE_BYTES};
use crate::util::atomic::AtomicFile;
use glam::Vec3;
use std::collections::BTreeMap;
use std::io::{Read, Seek, SeekFrom, Write};
use std::ops::Range;
use std::path::Path;

pub const MAGIC: &[u8; 8] = b"SVOCAST\0";
/// Version 3: compact pages used as they are read (2 had storage nodes and
/// SubspaceLinks, 1 storage nodes breadth-first).
pub const VERSION: u32 = 3;
pub const HEADER_BYTES: usize = 72;
pub const SECTION_BYTES: usize = 32;
/// Nodes per page unless told otherwise (48 KiB pages).
pub const DEFAULT_PAGE_SIZE: u32 = 4096;

pub const SECTION_LEVELS: u32 = 1;
pub const SECTION_PAGE_CRCS: u32 = 2;
pub const SECTION_NODES: u32 = 3;
pub const SECTION_LINKS: u32 = 4;
pub const SECTION_PAGE_INDEX: u32 = 5;

/// Node order in the node section: the SubspaceLink layout with sibling groups
/// kept within a page (1 was version 2's, 0 version 1's breadth-first order).
pub const LAYOUT_COMPACT_PAGES: u32 = 2;

/// How node pages are stored.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Codec {
    /// As they are used.
    #[default]
    None,
    /// Each page LZ4-compressed (lz4_flex's block format).
    Lz4,
}

impl Codec {
    fn code(self) -> u32 {
        match self {
            Codec::None => 0,
            Codec::Lz4 => 1,
        }
    }
    fn from_code(c: u32) -> Option<Codec> {
        match c {
            0 => Some(Codec::None),
            1 => Some(Codec::Lz4),
            _ => None,
        }
    }
}

/// How [`write_with`] stores the nodes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct WriteOptions {
    /// Slots per page (at least [`MIN_PAGE_SIZE`]; the page store needs a power of two).
    pub page_size: u32,
    pub codec: Codec,
}

impl Default for WriteOptions {
    fn default() -> Self {
        WriteOptions { page_size: DEFAULT_PAGE_SIZE, codec: Codec::None }
    }
}

const DESC_BYTES: u64 = std::mem::size_of::<Descriptor>() as u64;
/// A page index entry: offset in the node section (u64), stored length (u32), zero (u32).
const INDEX_ENTRY_BYTES: usize = 16;
/// The most an LZ4 block expands: its densest code is a run of match-length
/// bytes of 255, each adding 255 bytes of output.
const LZ4_MAX_RATIO: u64 = 255;

fn io_err(path: &Path, action: impl Into<String>) -> impl FnOnce(std::io::Error) -> SvoError {
    let (path, action) = (path.to_path_buf(), action.into());
    move |source| SvoError::Io { path, action, source }
}

fn damaged(path: &Path, what: impl Into<String>, page: Option<u64>, bytes: Option<Range<u64>>) -> SvoError {
    SvoError::Damaged { path: path.to_path_buf(), what: what.into(), page, bytes }
}

/// A section table entry.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Section {
    pub kind: u32,
    pub layout: u32,
    pub offset: u64,
    pub length: u64,
    pub crc: u32,
    /// 0: stored as used; 1: LZ4 pages (the node section only).
    pub codec: u32,
}

impl Section {
    fn range(&self) -> Range<u64> {
        self.offset..self.offset + self.length
    }
}

/// The decoded header.
#[derive(Clone, Debug, PartialEq)]
pub struct Header {
    pub version: u32,
    pub levels: u32,
    pub page_size: u32,
    pub root: RootCube,
    /// Nodes in the tree.
    pub node_count: u64,
    /// Node indices: the nodes and the padding slots at the end of some pages.
    pub slot_count: u64,
    pub page_count: u64,
    pub sections: Vec<Section>,
}

impl Header {
    pub fn section(&self, kind: u32) -> Option<&Section> {
        self.sections.iter().find(|s| s.kind == kind)
    }
    /// Bytes of the header and section table.
    pub fn bytes(&self) -> u64 {
        (HEADER_BYTES + self.sections.len() * SECTION_BYTES) as u64
    }
    /// Slots of `page` (the last page may hold fewer).
    pub fn page_slots(&self, page: u64) -> Range<u64> {
        let ps = self.page_size as u64;
        page * ps..((page + 1) * ps).min(self.slot_count)
    }
    /// Bytes a full load through the page store holds: every page in a slot
    /// (the last one too, however few slots it uses).
    pub fn runtime_bytes(&self) -> u64 {
        self.page_count * super::pages::page_bytes(self.page_size)
    }
    /// Bytes a page takes in memory, as in an uncompressed file.
    pub fn page_bytes(&self, page: u64) -> u64 {
        let r = self.page_slots(page);
        (r.end - r.start) * NODE_BYTES
    }
}

fn encode_header(h: &Header) -> Vec<u8> {
    let mut b = Vec::with_capacity(h.bytes() as usize);
    b.extend_from_slice(MAGIC);
    b.extend_from_slice(&h.version.to_le_bytes());
    b.extend_from_slice(&(h.bytes() as u32).to_le_bytes());
    b.extend_from_slice(&h.levels.to_le_bytes());
    b.extend_from_slice(&h.page_size.to_le_bytes());
    for v in h.root.min.to_array() {
        b.extend_from_slice(&v.to_le_bytes());
    }
    b.extend_from_slice(&h.root.size.to_le_bytes());
    b.extend_from_slice(&h.node_count.to_le_bytes());
    b.extend_from_slice(&h.slot_count.to_le_bytes());
    b.extend_from_slice(&h.page_count.to_le_bytes());
    b.extend_from_slice(&(h.sections.len() as u32).to_le_bytes());
    b.extend_from_slice(&0u32.to_le_bytes());
    for s in &h.sections {
        b.extend_from_slice(&s.kind.to_le_bytes());
        b.extend_from_slice(&s.layout.to_le_bytes());
        b.extend_from_slice(&s.offset.to_le_bytes());
        b.extend_from_slice(&s.length.to_le_bytes());
        b.extend_from_slice(&s.crc.to_le_bytes());
        b.extend_from_slice(&s.codec.to_le_bytes());
    }
    let crc = crc32fast::hash(&b);
    b[68..72].copy_from_slice(&crc.to_le_bytes());
    b
}

// Callers check the buffer lengths first; these only decode.
fn u32_at(b: &[u8], o: usize) -> u32 {
    u32::from_le_bytes([b[o], b[o + 1], b[o + 2], b[o + 3]])
}
fn u64_at(b: &[u8], o: usize) -> u64 {
    u64::from(u32_at(b, o)) | (u64::from(u32_at(b, o + 4)) << 32)
}
fn f32_at(b: &[u8], o: usize) -> f32 {
    f32::from_bits(u32_at(b, o))
}

/// Reads and checks the header of an open `.svo` file of `file_len` bytes.
pub fn read_header<R: Read + Seek>(r: &mut R, path: &Path, file_len: u64) -> Result<Header, SvoError> {
    r.seek(SeekFrom::Start(0)).map_err(io_err(path, "read the header"))?;
    // Magic and version first: an older file's header has another shape.
    let mut start = [0u8; 12];
    if file_len < start.len() as u64 {
        return Err(SvoError::Foreign {
            path: path.to_path_buf(),
            reason: format!("{file_len} bytes is shorter than the header"),
        });
    }
    r.read_exact(&mut start).map_err(io_err(path, "read the header"))?;
    if &start[0..8] != MAGIC {
        return Err(SvoError::Foreign { path: path.to_path_buf(), reason: "bad magic number".into() });
    }
    let version = u32_at(&start, 8);
    if version != VERSION {
        return Err(SvoError::Version { path: path.to_path_buf(), version, supported: VERSION });
    }
    if file_len < HEADER_BYTES as u64 {
        return Err(SvoError::Foreign {
            path: path.to_path_buf(),
            reason: format!("{file_len} bytes is shorter than the header"),
        });
    }
    let mut fixed = [0u8; HEADER_BYTES];
    fixed[..12].copy_from_slice(&start);
    r.read_exact(&mut fixed[12..]).map_err(io_err(path, "read the header"))?;
    let count = u32_at(&fixed, 64) as usize;
    let header_bytes = u32_at(&fixed, 12) as usize;
    let header_range = Some(0..HEADER_BYTES as u64);
    if count > 64 || header_bytes != HEADER_BYTES + count * SECTION_BYTES {
        return Err(damaged(path, "the header's section table size is inconsistent", None, header_range));
    }
    if file_len < header_bytes as u64 {
        return Err(SvoError::Truncated {
            path: path.to_path_buf(),
            what: "the header".into(),
            needed: 0..header_bytes as u64,
            len: file_len,
        });
    }
    let mut all = fixed.to_vec();
    all.resize(header_bytes, 0);
    r.read_exact(&mut all[HEADER_BYTES..]).map_err(io_err(path, "read the header"))?;
    let stored_crc = u32_at(&all, 68);
    all[68..72].fill(0);
    let header_range = Some(0..header_bytes as u64);
    if crc32fast::hash(&all) != stored_crc {
        return Err(damaged(path, "the header fails its checksum", None, header_range));
    }
    let sections = (0..count)
        .map(|i| {
            let o = HEADER_BYTES + i * SECTION_BYTES;
            Section {
                kind: u32_at(&all, o),
                layout: u32_at(&all, o + 4),
                offset: u64_at(&all, o + 8),
                length: u64_at(&all, o + 16),
                crc: u32_at(&all, o + 24),
                codec: u32_at(&all, o + 28),
            }
        })
        .collect();
    let h = Header {
        version,
        levels: u32_at(&all, 16),
        page_size: u32_at(&all, 20),
        root: RootCube {
            min: Vec3::new(f32_at(&all, 24), f32_at(&all, 28), f32_at(&all, 32)),
            size: f32_at(&all, 36),
        },
        node_count: u64_at(&all, 40),
        slot_count: u64_at(&all, 48),
        page_count: u64_at(&all, 56),
        sections,
    };
    if h.levels == 0 || h.levels > crate::util::morton::MAX_LEVELS {
        return Err(damaged(path, format!("the header gives {} levels", h.levels), None, header_range));
    }
    if !(h.root.size > 0.0 && h.root.size.is_finite() && h.root.min.is_finite()) {
        return Err(damaged(path, "the header's root cube is not finite and positive", None, header_range));
    }
    // Checked before anything is sized by it: the page pools reserve whole pages.
    if h.page_size > MAX_PAGE_SIZE {
        let what = format!("the header's page size {} is past the largest, {MAX_PAGE_SIZE}", h.page_size);
        return Err(damaged(path, what, None, header_range.clone()));
    }
    // Padding fills at most seven slots at the end of a page (a sibling group
    // that did not fit), and node indices are u32.
    let padding_ok = h.slot_count >= h.node_count
        && h.slot_count - h.node_count <= h.page_count.saturating_mul(7)
        && h.slot_count <= u32::MAX as u64;
    if h.page_size < MIN_PAGE_SIZE || h.page_count != h.slot_count.div_ceil(h.page_size as u64) || !padding_ok
    {
        return Err(damaged(
            path,
            "the header's page size, page count, slot count and node count disagree",
            None,
            header_range,
        ));
    }
    for s in &h.sections {
        if s.offset.checked_add(s.length).is_none_or(|end| end > file_len) {
            return Err(SvoError::Truncated {
                path: path.to_path_buf(),
                what: format!("the {}", section_name(s.kind)),
                needed: s.offset..s.offset.saturating_add(s.length),
                len: file_len,
            });
        }
    }
    Ok(h)
}

/// What a section holds, for messages.
fn section_name(kind: u32) -> String {
    match kind {
        SECTION_LEVELS => "level counts".into(),
        SECTION_PAGE_CRCS => "page checksums".into(),
        SECTION_NODES => "node pages".into(),
        SECTION_LINKS => "subspace links".into(),
        SECTION_PAGE_INDEX => "page index".into(),
        k => format!("section of kind {k}"),
    }
}

/// What [`write_levels`] wrote.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Written {
    pub disk_bytes: u64,
    pub slot_count: u64,
    pub page_count: u64,
    pub page_size: u32,
}

impl Written {
    /// Bytes a full load holds: every page in a slot.
    pub fn runtime_bytes(&self) -> u64 {
        self.page_count * super::pages::page_bytes(self.page_size)
    }
}

/// Writes `tree` to `path` atomically: nodes in the SubspaceLink layout (thesis
/// 3.2.2) in pages of `page_size` slots, stored as used. Returns the file size.
pub fn write(tree: &Octree, path: &Path, page_size: u32) -> Result<u64, SvoError> {
    write_with(tree, path, WriteOptions { page_size, codec: Codec::None }).map(|w| w.disk_bytes)
}

/// [`write()`] with a choice of page codec.
pub fn write_with(tree: &Octree, path: &Path, opts: WriteOptions) -> Result<Written, SvoError> {
    let mut src = super::layout::tree_levels(tree);
    write_levels(&mut src, tree.root, tree.levels, &tree.nodes_per_level, path, opts)
}

/// A page being filled.
struct OpenPage {
    nodes: Vec<Descriptor>,
    attrs: Vec<Attributes>,
    /// Inner nodes whose first child has not come yet.
    waiting: u32,
}

/// The node array as the layout emits it, assembled into pages: a node's
/// `first_child` is set when that child arrives, and a page is handed on once
/// it is complete and none of its nodes waits for its children any more. A
/// node's children are written from its own queue or the queues its overflow
/// makes, which the layout processes right after it, so only the pages of the
/// queues on the layout's stack are open at once, not the hierarchy.
struct PageAssembler {
    page_size: u32,
    next: u32,
    nodes: u64,
    open: BTreeMap<u32, OpenPage>,
}

impl PageAssembler {
    fn new(page_size: u32) -> Self {
        PageAssembler { page_size, next: 0, nodes: 0, open: BTreeMap::new() }
    }

    fn push<E>(
        &mut self,
        slot: Slot,
        done: &mut impl FnMut(u32, OpenPage) -> Result<(), E>,
    ) -> Result<(), E> {
        let ps = self.page_size;
        let i = self.next;
        self.next += 1;
        let (desc, attrs) = match slot {
            Slot::Node { parent, first, node: (desc, attrs) } => {
                self.nodes += 1;
                if first && parent != NONE {
                    let page =
                        self.open.get_mut(&(parent / ps)).expect("a parent's page waits for its first child");
                    page.nodes[(parent % ps) as usize].first_child = i;
                    page.waiting -= 1;
                    self.close_if_done(parent / ps, done)?;
                }
                (desc, attrs)
            }
            Slot::Padding => (Descriptor::default(), Attributes::default()),
        };
        let page = self.open.entry(i / ps).or_insert_with(|| OpenPage {
            nodes: Vec::with_capacity(ps as usize),
            attrs: Vec::with_capacity(ps as usize),
            waiting: 0,
        });
        // An inner node's first child is set when it arrives; a leaf's
        // `first_child` holds its shape data.
        let first_child = if desc.is_leaf() { desc.first_child } else { 0 };
        page.nodes.push(Descriptor { first_child, ..desc });
        page.attrs.push(attrs);
        page.waiting += !desc.is_leaf() as u32;
        self.close_if_done(i / ps, done)
    }

    fn close_if_done<E>(
        &mut self,
        p: u32,
        done: &mut impl FnMut(u32, OpenPage) -> Result<(), E>,
    ) -> Result<(), E> {
        let full = |pg: &OpenPage| pg.nodes.len() == self.page_size as usize;
        if self.open.get(&p).is_some_and(|pg| pg.waiting == 0 && full(pg)) {
            let pg = self.open.remove(&p).expect("present");
            done(p, pg)?;
        }
        Ok(())
    }

    /// Hands on the last pages; returns the slot count.
    fn finish<E>(mut self, done: &mut impl FnMut(u32, OpenPage) -> Result<(), E>) -> Result<u64, E> {
        while let Some((p, pg)) = self.open.pop_first() {
            debug_assert_eq!(pg.waiting, 0, "page {p}: every child was laid out");
            done(p, pg)?;
        }
        Ok(self.next as u64)
    }
}

/// Writes a hierarchy given as per-level streams (see [`LevelSource`]) to `path`
/// atomically, laying it out as it goes: each page is written behind a
/// placeholder header as soon as it is complete and its nodes know their
/// children (so out of order, at its place; compressed pages in the order they
/// complete, found through the page index), then the SubspaceLinks, page
/// checksums and level counts, and the header last.
pub fn write_levels<S: LevelSource>(
    src: &mut S,
    root: RootCube,
    levels: u32,
    nodes_per_level: &[u64],
    path: &Path,
    opts: WriteOptions,
) -> Result<Written, SvoError> {
    let io = |source| SvoError::Io { path: path.to_path_buf(), action: "write".into(), source };
    let layout_err = |source| SvoError::Layout { path: path.to_path_buf(), source };
    let ps = opts.page_size;
    if ps < MIN_PAGE_SIZE {
        return Err(layout_err(LayoutError::SmallPages(ps)));
    }
    if ps > MAX_PAGE_SIZE {
        return Err(layout_err(LayoutError::LargePages(ps)));
    }
    let n: u64 = nodes_per_level.iter().sum();
    let mut kinds = vec![SECTION_NODES];
    if opts.codec != Codec::None {
        kinds.push(SECTION_PAGE_INDEX);
    }
    kinds.extend([SECTION_LINKS, SECTION_PAGE_CRCS, SECTION_LEVELS]);
    let mut header = Header {
        version: VERSION,
        levels,
        page_size: ps,
        root,
        node_count: n,
        slot_count: 0,
        page_count: 0,
        sections: kinds
            .into_iter()
            .map(|kind| Section { kind, layout: 0, offset: 0, length: 0, crc: 0, codec: 0 })
            .collect(),
    };
    header.sections[0].layout = LAYOUT_COMPACT_PAGES;
    header.sections[0].codec = opts.codec.code();
    let nodes_at = header.bytes();
    let mut f = AtomicFile::create(path).map_err(io)?;
    f.write_all(&vec![0u8; nodes_at as usize]).map_err(io)?;
    let mut page_crcs: Vec<u32> = Vec::new();
    let mut index: Vec<(u64, u32)> = Vec::new();
    let mut appended = 0u64;
    let mut bytes = Vec::with_capacity(ps as usize * NODE_BYTES as usize);
    let mut write_page = |p: u32, page: OpenPage| -> std::io::Result<()> {
        bytes.clear();
        bytes.extend_from_slice(bytemuck::cast_slice(&page.nodes));
        bytes.extend_from_slice(bytemuck::cast_slice(&page.attrs));
        let p = p as usize;
        if page_crcs.len() <= p {
            page_crcs.resize(p + 1, 0);
            index.resize(p + 1, (0, 0));
        }
        let at = match opts.codec {
            Codec::None => {
                page_crcs[p] = crc32fast::hash(&bytes);
                p as u64 * ps as u64 * NODE_BYTES
            }
            Codec::Lz4 => {
                bytes = lz4_flex::block::compress(&bytes);
                page_crcs[p] = crc32fast::hash(&bytes);
                let at = appended;
                index[p] = (at, bytes.len() as u32);
                appended += bytes.len() as u64;
                at
            }
        };
        f.seek_to(nodes_at + at)?;
        f.write_all(&bytes)
    };
    let mut asm = PageAssembler::new(ps);
    let (links, slots) = if n == 0 {
        (Vec::new(), 0)
    } else {
        let links = layout_stream(src, ps, |slot| asm.push(slot, &mut write_page).map_err(WriteFailure::Io))
            .map_err(|e| match e {
                WriteFailure::Io(e) => io(e),
                WriteFailure::Layout(e) => layout_err(e),
            })?;
        let written = asm.nodes;
        if written != n {
            return Err(layout_err(LayoutError::Count { found: written, declared: n }));
        }
        (links, asm.finish(&mut write_page).map_err(io)?)
    };
    header.slot_count = slots;
    header.page_count = slots.div_ceil(ps as u64);
    let node_bytes = match opts.codec {
        Codec::None => slots * NODE_BYTES,
        Codec::Lz4 => appended,
    };
    let link_bytes: &[u8] = bytemuck::cast_slice(&links);
    let crc_bytes: Vec<u8> = page_crcs.iter().flat_map(|c| c.to_le_bytes()).collect();
    let index_bytes: Vec<u8> =
        index.iter().flat_map(|&(o, l)| [o.to_le_bytes(), (l as u64).to_le_bytes()]).flatten().collect();
    let levels_bytes: Vec<u8> = nodes_per_level.iter().flat_map(|c| c.to_le_bytes()).collect();
    let mut offset = nodes_at;
    let mut tail = Vec::new();
    for s in header.sections.iter_mut() {
        let body: Option<&[u8]> = match s.kind {
            SECTION_PAGE_INDEX => Some(&index_bytes),
            SECTION_LINKS => Some(link_bytes),
            SECTION_PAGE_CRCS => Some(&crc_bytes),
            SECTION_LEVELS => Some(&levels_bytes),
            _ => None,
        };
        s.offset = offset;
        s.length = body.map_or(node_bytes, |b| b.len() as u64);
        s.crc = body.map_or(0, crc32fast::hash);
        offset += s.length;
        tail.extend_from_slice(body.unwrap_or(&[]));
    }
    f.seek_to(nodes_at + node_bytes).map_err(io)?;
    f.write_all(&tail).map_err(io)?;
    f.rewrite_start(&encode_header(&header)).map_err(io)?;
    f.commit().map_err(io)?;
    Ok(Written { disk_bytes: offset, slot_count: slots, page_count: header.page_count, page_size: ps })
}

/// Why streaming nodes into the file stopped: the layout, or the disk.
enum WriteFailure {
    Layout(LayoutError),
    Io(std::io::Error),
}

impl From<LayoutError> for WriteFailure {
    fn from(e: LayoutError) -> Self {
        WriteFailure::Layout(e)
    }
}

/// The first node of a page whose descriptor breaks what the traversals rely
/// on: an inner node's children after it, in the node array and in one page
/// (so one page-table look-up finds them). This is all a page needs to be used
/// as it is; it reads each descriptor once and writes nothing.
pub fn check_descriptors(first_slot: u64, nodes: &[Descriptor], slots: u64, page_size: u32) -> Option<u64> {
    let ps = page_size as u64;
    nodes.iter().enumerate().find_map(|(k, d)| {
        let i = first_slot + k as u64;
        let (f, n) = (d.first_child as u64, d.child_count() as u64);
        let bad = n != 0 && (f <= i || f + n > slots || f / ps != (f + n - 1) / ps);
        bad.then_some(i)
    })
}

/// An open, checked `.svo` file: header, level counts, SubspaceLinks and page
/// checksums are read and verified on open; node pages are read on demand.
pub struct SvoFile {
    pub path: std::path::PathBuf,
    pub header: Header,
    pub nodes_per_level: Vec<u64>,
    pub links: Vec<SubspaceLink>,
    page_crcs: Vec<u32>,
    /// Compressed files: each page's offset in the node section and stored length.
    page_index: Option<Vec<(u64, u64)>>,
    codec: Codec,
    nodes: Section,
    links_offset: u64,
    file: std::fs::File,
    scratch: Vec<u8>,
    unpacked: Vec<u8>,
    pub disk_bytes: u64,
}

impl SvoFile {
    pub fn open(path: &Path) -> Result<SvoFile, SvoError> {
        let mut file = std::fs::File::open(path).map_err(io_err(path, "open"))?;
        let len = file.metadata().map_err(io_err(path, "read"))?.len();
        let h = read_header(&mut file, path, len)?;
        let header_range = Some(0..h.bytes());
        let mut section = |kind: u32| -> Result<(Section, Vec<u8>), SvoError> {
            let name = section_name(kind);
            let s = *h.section(kind).ok_or_else(|| {
                damaged(path, format!("the header lists no {name}"), None, header_range.clone())
            })?;
            let mut buf = vec![0u8; s.length as usize];
            file.seek(SeekFrom::Start(s.offset))
                .and_then(|_| file.read_exact(&mut buf))
                .map_err(io_err(path, format!("read the {name}")))?;
            if crc32fast::hash(&buf) != s.crc {
                let bytes = Some(s.range());
                return Err(damaged(path, format!("the {name} fail their checksum"), None, bytes));
            }
            Ok((s, buf))
        };
        let (levels_s, levels_bytes) = section(SECTION_LEVELS)?;
        let levels_range = Some(levels_s.range());
        if levels_bytes.len() != 8 * (h.levels as usize + 1) {
            return Err(damaged(path, "the level count table has the wrong size", None, levels_range));
        }
        let nodes_per_level: Vec<u64> = levels_bytes.chunks_exact(8).map(|c| u64_at(c, 0)).collect();
        // Checked: counts that wrap around could add up to anything.
        let total = nodes_per_level.iter().try_fold(0u64, |sum, &c| sum.checked_add(c));
        if total != Some(h.node_count) {
            return Err(damaged(
                path,
                "the level counts do not add up to the node count",
                None,
                levels_range,
            ));
        }
        let (crcs_s, crc_bytes) = section(SECTION_PAGE_CRCS)?;
        if crc_bytes.len() as u64 != 4 * h.page_count {
            let bytes = Some(crcs_s.range());
            return Err(damaged(path, "the page checksum table has the wrong size", None, bytes));
        }
        let page_crcs = crc_bytes.chunks_exact(4).map(|c| u32_at(c, 0)).collect();
        let (links_s, link_bytes) = section(SECTION_LINKS)?;
        if link_bytes.len() % std::mem::size_of::<SubspaceLink>() != 0 {
            let bytes = Some(links_s.range());
            return Err(damaged(path, "the subspace link table has the wrong size", None, bytes));
        }
        let links: Vec<SubspaceLink> = bytemuck::pod_collect_to_vec(&link_bytes);
        let nodes = *h
            .section(SECTION_NODES)
            .ok_or_else(|| damaged(path, "the header lists no node pages", None, header_range.clone()))?;
        if nodes.layout != LAYOUT_COMPACT_PAGES {
            return Err(SvoError::Foreign {
                path: path.to_path_buf(),
                reason: format!("unknown node layout {}", nodes.layout),
            });
        }
        let codec = Codec::from_code(nodes.codec).ok_or_else(|| SvoError::Foreign {
            path: path.to_path_buf(),
            reason: format!("unknown page codec {}", nodes.codec),
        })?;
        let page_index = match codec {
            Codec::None => {
                if nodes.length != h.slot_count * NODE_BYTES {
                    let what = "the node section's length disagrees with the slot count";
                    return Err(damaged(path, what, None, header_range));
                }
                None
            }
            Codec::Lz4 => {
                let (index_s, index_bytes) = section(SECTION_PAGE_INDEX)?;
                let entries: Vec<(u64, u64)> = index_bytes
                    .chunks_exact(INDEX_ENTRY_BYTES)
                    .map(|c| (u64_at(c, 0), u64_at(c, 8)))
                    .collect();
                let fits = |&(o, l): &(u64, u64)| o.checked_add(l).is_some_and(|e| e <= nodes.length);
                if index_bytes.len() as u64 != INDEX_ENTRY_BYTES as u64 * h.page_count
                    || !entries.iter().all(fits)
                {
                    let what = "the page index disagrees with the page count or the node section";
                    return Err(damaged(path, what, None, Some(index_s.range())));
                }
                // A page stored in fewer bytes than LZ4 can expand to its slots
                // is damage, found before a whole load sizes its arrays by the
                // slot count: memory follows what the file holds (a 20 KB file
                // claiming 200 pages of 2^20 slots would take 2.5 GB).
                let short =
                    (0..h.page_count).find(|&p| h.page_bytes(p) > LZ4_MAX_RATIO * entries[p as usize].1);
                if let Some(p) = short {
                    let (at, stored) = (index_s.offset + p * INDEX_ENTRY_BYTES as u64, entries[p as usize].1);
                    let what = format!(
                        "page {p} is stored in {stored} bytes, too few to decompress to its {} bytes",
                        h.page_bytes(p)
                    );
                    return Err(damaged(path, what, Some(p), Some(at..at + INDEX_ENTRY_BYTES as u64)));
                }
                Some(entries)
            }
        };
        let f = SvoFile {
            path: path.to_path_buf(),
            header: h,
            nodes_per_level,
            links,
            page_crcs,
            page_index,
            codec,
            nodes,
            links_offset: links_s.offset,
            file,
            scratch: Vec::new(),
            unpacked: Vec::new(),
            disk_bytes: len,
        };
        let h = &f.header;
        check_links(&f.links, h.node_count, h.slot_count, h.page_size, h.levels)
            .map_err(|e| f.link_damage(e))?;
        Ok(f)
    }

    /// Where a link error's damage lies: the link's entry in the link table and
    /// the page its nodes are in.
    pub fn link_damage(&self, e: LinkError) -> SvoError {
        let link_bytes = std::mem::size_of::<SubspaceLink>() as u64;
        let ps = self.header.page_size as u64;
        let (page, bytes) = match e.link() {
            Some(l) => {
                let page = self.links.get(l as usize).map(|k| k.start_node as u64 / ps);
                let at = self.links_offset + l as u64 * link_bytes;
                (page, Some(at..at + link_bytes))
            }
            None => {
                let end = self.links_offset + self.links.len() as u64 * link_bytes;
                (None, Some(self.links_offset..end))
            }
        };
        damaged(&self.path, e.to_string(), page, bytes)
    }

    /// The page codec.
    pub fn codec(&self) -> Codec {
        self.codec
    }

    /// Byte range of `page` in the file, as stored.
    pub fn page_bytes(&self, page: u64) -> Range<u64> {
        let base = self.nodes.offset;
        match &self.page_index {
            None => {
                let r = self.header.page_slots(page);
                base + r.start * NODE_BYTES..base + r.end * NODE_BYTES
            }
            Some(ix) => {
                let (o, l) = ix.get(page as usize).copied().unwrap_or((0, 0));
                base + o..base + o + l
            }
        }
    }

    /// Byte offset of the node section in the file.
    pub fn node_offset(&self) -> u64 {
        self.nodes.offset
    }

    /// Node index range of `page`.
    pub fn page_nodes(&self, page: u64) -> Range<u64> {
        self.header.page_slots(page)
    }

    /// Reads `page` into `nodes` and `attrs` (each as long as the page has
    /// slots), checking its checksum and its descriptors
    /// ([`check_descriptors`]); a damaged page is an error saying which and
    /// where. Uncompressed, the bytes go straight from the file into place.
    pub fn read_page_into(
        &mut self,
        page: u64,
        nodes: &mut [Descriptor],
        attrs: &mut [Attributes],
    ) -> Result<(), SvoError> {
        let r = self.page_nodes(page);
        let n = (r.end - r.start) as usize;
        assert!(nodes.len() == n && attrs.len() == n, "page {page} has {n} slots");
        let range = self.page_bytes(page);
        let read_err = io_err(&self.path, format!("read page {page}"));
        let crc = match self.codec {
            Codec::None => {
                let (d, a): (&mut [u8], &mut [u8]) =
                    (bytemuck::cast_slice_mut(nodes), bytemuck::cast_slice_mut(attrs));
                self.file
                    .seek(SeekFrom::Start(range.start))
                    .and_then(|_| self.file.read_exact(d))
                    .and_then(|_| self.file.read_exact(a))
                    .map_err(read_err)?;
                let mut h = crc32fast::Hasher::new();
                h.update(d);
                h.update(a);
                h.finalize()
            }
            Codec::Lz4 => {
                self.scratch.resize((range.end - range.start) as usize, 0);
                self.file
                    .seek(SeekFrom::Start(range.start))
                    .and_then(|_| self.file.read_exact(&mut self.scratch))
                    .map_err(read_err)?;
                crc32fast::hash(&self.scratch)
            }
        };
        if self.page_crcs.get(page as usize).copied() != Some(crc) {
            let what = format!("nodes {}..{} fail their checksum", r.start, r.end);
            return Err(damaged(&self.path, what, Some(page), Some(range)));
        }
        if self.codec == Codec::Lz4 {
            self.unpacked.resize(n * NODE_BYTES as usize, 0);
            let ok = lz4_flex::block::decompress_into(&self.scratch, &mut self.unpacked);
            if ok.ok() != Some(self.unpacked.len()) {
                let what = format!("nodes {}..{} do not decompress to their page", r.start, r.end);
                return Err(damaged(&self.path, what, Some(page), Some(range)));
            }
            let (d, a) = self.unpacked.split_at(n * DESC_BYTES as usize);
            bytemuck::cast_slice_mut::<_, u8>(nodes).copy_from_slice(d);
            bytemuck::cast_slice_mut::<_, u8>(attrs).copy_from_slice(a);
        }
        let h = &self.header;
        if let Some(i) = check_descriptors(r.start, nodes, h.slot_count, h.page_size) {
            let what = format!("node {i} names children outside one page after it");
            // Uncompressed, the descriptor's own bytes; compressed, the page's.
            let bytes = match self.codec {
                Codec::None => {
                    let at = range.start + (i - r.start) * DESC_BYTES;
                    at..at + DESC_BYTES
                }
                Codec::Lz4 => range,
            };
            return Err(damaged(&self.path, what, Some(page), Some(bytes)));
        }
        Ok(())
    }
}

/// Recomputes every checksum of the `.svo` file image `b` in place, as a forger
/// would: each page's (uncompressed pages by their slots, LZ4 pages through the
/// page index), then each section's but the node pages' (which have none),
/// then the header's. Whatever was changed then passes every CRC, so only the
/// structural checks can find it: for tests and fuzzing. Fields that do not
/// fit `b` are left alone; it never panics, whatever `b` holds.
#[doc(hidden)]
pub fn reseal(b: &mut [u8]) {
    let get32 = |b: &[u8], o: usize| b.get(o..o.checked_add(4)?).map(|s| u32_at(s, 0));
    let get64 = |b: &[u8], o: usize| b.get(o..o.checked_add(8)?).map(|s| u64_at(s, 0));
    let Some(count) = get32(b, 64) else { return };
    // (where the entry is, the entry), as the reader decodes it.
    let sections: Vec<(usize, Section)> = (0..(count as usize).min(64))
        .map(|i| HEADER_BYTES + i * SECTION_BYTES)
        .filter_map(|o| {
            let e = b.get(o..o + SECTION_BYTES)?;
            let s = Section {
                kind: u32_at(e, 0),
                layout: u32_at(e, 4),
                offset: u64_at(e, 8),
                length: u64_at(e, 16),
                crc: u32_at(e, 24),
                codec: u32_at(e, 28),
            };
            Some((o, s))
        })
        .collect();
    let size = b.len() as u64;
    let within = |start: u64, len: u64| -> Option<Range<usize>> {
        let end = start.checked_add(len)?;
        (end <= size).then_some(start as usize..end as usize)
    };
    // The reader takes the first section of a kind.
    let first = |kind: u32| sections.iter().map(|(_, s)| *s).find(|s| s.kind == kind);
    let (page_size, slots) = (get32(b, 20).unwrap_or(0) as u64, get64(b, 48).unwrap_or(0));
    if let (Some(nodes), Some(crcs)) = (first(SECTION_NODES), first(SECTION_PAGE_CRCS)) {
        let index: Option<Vec<(u64, u64)>> = match Codec::from_code(nodes.codec) {
            Some(Codec::Lz4) => first(SECTION_PAGE_INDEX).and_then(|s| within(s.offset, s.length)).map(|r| {
                b[r].chunks_exact(INDEX_ENTRY_BYTES).map(|c| (u64_at(c, 0), u64_at(c, 8))).collect()
            }),
            _ => None,
        };
        let page = |p: u64| -> Option<Range<usize>> {
            let (start, len) = match &index {
                None if page_size == 0 => return None,
                None => {
                    let first = p.checked_mul(page_size)?;
                    let end = first.checked_add(page_size)?.min(slots);
                    let (at, len) =
                        (first.checked_mul(NODE_BYTES)?, end.checked_sub(first)?.checked_mul(NODE_BYTES)?);
                    (nodes.offset.checked_add(at)?, len)
                }
                Some(ix) => {
                    let &(o, l) = ix.get(p as usize)?;
                    (nodes.offset.checked_add(o)?, l)
                }
            };
            within(start, len)
        };
        if let Some(table) = within(crcs.offset, crcs.length) {
            for p in 0..(table.len() / 4) as u64 {
                if let Some(r) = page(p) {
                    let crc = crc32fast::hash(&b[r]);
                    let at = table.start + 4 * p as usize;
                    b[at..at + 4].copy_from_slice(&crc.to_le_bytes());
                }
            }
        }
    }
    for (entry, s) in &sections {
        if s.kind != SECTION_NODES {
            if let Some(r) = within(s.offset, s.length) {
                let crc = crc32fast::hash(&b[r]);
                b[entry + 24..entry + 28].copy_from_slice(&crc.to_le_bytes());
            }
        }
    }
    if let Some(header) = get32(b, 12).map(|n| n as usize).filter(|&n| n >= HEADER_BYTES && n <= b.len()) {
        b[68..72].fill(0);
        let crc = crc32fast::hash(&b[..header]);
        b[68..72].copy_from_slice(&crc.to_le_bytes());
    }
}

/// Reads a whole `.svo` file into flat arrays, checking every checksum and
/// every page's descriptors, as a full load through the page store does.
pub fn read(path: &Path) -> Result<Octree, SvoError> {
    let mut f = SvoFile::open(path)?;
    let slots = f.header.slot_count as usize;
    let mut nodes = vec![Descriptor::default(); slots];
    let mut attrs = vec![Attributes::default(); slots];
    for p in 0..f.header.page_count {
        let r = f.page_nodes(p);
        let r = r.start as usize..r.end as usize;
        f.read_page_into(p, &mut nodes[r.clone()], &mut attrs[r])?;
    }
    Ok(Octree {
        root: f.header.root,
        levels: f.header.levels,
        nodes,
        attrs,
        nodes_per_level: f.nodes_per_level,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::octree::build_from_voxels;
    use crate::traverse::leaf::Slab;
    use crate::util::morton::path_key;
    use crate::voxelize::Voxel;

    fn sample_tree() -> Octree {
        let mut v: Vec<Voxel> = (0..300u32)
            .map(|i| Voxel {
                key: path_key(i % 32, (i * 7) % 32, (i * 13) % 32, 5),
                color: [i as u8, 2, 3],
                normal: [0.0, 1.0, 0.0],
                // Plane-leaf slabs on most leaves: the file carries them.
                slab: (i % 3 != 0).then_some(Slab { lo: i as i16 - 400, hi: i as i16 }),
            })
            .collect();
        v.sort_by_key(|v| v.key);
        v.dedup_by_key(|v| v.key);
        build_from_voxels(RootCube { min: Vec3::new(-1.0, 2.0, 3.0), size: 4.5 }, 5, &v)
    }

    #[test]
    fn round_trip_gives_the_relaid_out_tree() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("t.svo");
        let t = sample_tree();
        for codec in [Codec::None, Codec::Lz4] {
            let w = write_with(&t, &p, WriteOptions { page_size: 64, codec }).unwrap();
            assert_eq!(std::fs::metadata(&p).unwrap().len(), w.disk_bytes);
            let back = read(&p).unwrap();
            let re = super::super::relayout(&t, 64);
            assert_eq!(back.nodes, re.nodes);
            assert_eq!(back.attrs, re.attrs);
            assert_eq!(back.nodes_per_level, t.nodes_per_level);
            assert_eq!(back.root, t.root);
            assert_eq!(back.levels, 5);
        }
    }

    /// Where page `page` of 64 slots starts in an uncompressed file.
    fn page_at(page: usize) -> usize {
        HEADER_BYTES + 4 * SECTION_BYTES + page * 64 * NODE_BYTES as usize
    }

    fn damaged(f: impl FnOnce(&mut Vec<u8>)) -> String {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("t.svo");
        write(&sample_tree(), &p, 64).unwrap();
        let mut b = std::fs::read(&p).unwrap();
        f(&mut b);
        std::fs::write(&p, &b).unwrap();
        let e = read(&p).unwrap_err().to_string();
        assert!(e.contains("t.svo"), "error names the file: {e}");
        e
    }

    #[test]
    fn flipped_bit_in_a_page_is_located() {
        // Nodes follow the header and section table; this is in page 1.
        let e = damaged(|b| b[page_at(1) + 40] ^= 0x10);
        let bytes = format!("bytes {}..{}", page_at(1), page_at(2));
        assert!(e.contains("damaged") && e.contains("nodes 64..128") && e.contains("page 1,"), "{e}");
        assert!(e.contains(&bytes), "{e}");
    }

    #[test]
    fn flipped_bit_in_header_is_detected() {
        let e = damaged(|b| b[17] ^= 1);
        assert!(e.contains("damaged: the header fails its checksum (bytes 0..200)"), "{e}");
    }

    #[test]
    fn truncation_wrong_version_and_foreign_files_are_errors() {
        let e = damaged(|b| b.truncate(b.len() - 7));
        assert!(e.contains("truncated"), "{e}");
        let e = damaged(|b| b[8] = 9);
        assert!(e.contains("unsupported file version 9") && e.contains("voxelize"), "{e}");
        let e = damaged(|b| b[0] = b'X');
        assert!(e.contains("not an svocast octree"), "{e}");
        let e = damaged(|b| b.truncate(10));
        assert!(e.contains("shorter than the header"), "{e}");
        let e = damaged(|b| b[300] ^= 4);
        assert!(e.contains("damaged"), "{e}");
    }

    /// Resealing undoes what damage did to the checksums, for both codecs: a
    /// changed header field, a page checksum and a page's bytes all pass again,
    /// and the change is what the file then holds.
    #[test]
    fn reseal_makes_a_changed_file_pass_every_checksum() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("t.svo");
        let t = sample_tree();
        for codec in [Codec::None, Codec::Lz4] {
            write_with(&t, &p, WriteOptions { page_size: 64, codec }).unwrap();
            let good = std::fs::read(&p).unwrap();
            let f = SvoFile::open(&p).unwrap();
            let crcs = f.header.section(SECTION_PAGE_CRCS).unwrap().offset as usize;
            let attr = f.page_bytes(1).start as usize + 64 * DESC_BYTES as usize;
            drop(f);
            let mut b = good.clone();
            b[36..40].copy_from_slice(&9.5f32.to_le_bytes());
            b[crcs + 4] ^= 0x40;
            if codec == Codec::None {
                // The first attribute of page 1: its colour's red byte.
                b[attr] ^= 0x01;
            }
            std::fs::write(&p, &b).unwrap();
            assert!(read(&p).is_err());
            reseal(&mut b);
            std::fs::write(&p, &b).unwrap();
            let back = read(&p).unwrap_or_else(|e| panic!("{codec:?}: {e}"));
            assert_eq!(back.root.size, 9.5);
            let changed = back.attrs[64] != super::super::relayout(&t, 64).attrs[64];
            assert_eq!(changed, codec == Codec::None);
            // The untouched file is left as it was.
            let mut same = good.clone();
            reseal(&mut same);
            assert_eq!(same, good, "{codec:?}");
        }
        // Anything at all: no panic.
        for n in [0, 12, 71, 72, 200] {
            reseal(&mut vec![0xff; n]);
        }
    }

    /// Level counts whose sum wraps around to the node count (two of them
    /// raised by 2^63, checksums forged) are damage, not an overflow (found by
    /// fuzzing, fuzz/seeds/svo through svo_resealed).
    #[test]
    fn level_counts_that_overflow_are_damage() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("t.svo");
        write(&sample_tree(), &p, 64).unwrap();
        let mut b = std::fs::read(&p).unwrap();
        let levels = SvoFile::open(&p).unwrap().header.section(SECTION_LEVELS).unwrap().offset as usize;
        for level in [0, 1] {
            let at = levels + 8 * level;
            let c = u64_at(&b, at).wrapping_add(1 << 63);
            b[at..at + 8].copy_from_slice(&c.to_le_bytes());
        }
        reseal(&mut b);
        std::fs::write(&p, &b).unwrap();
        let e = read(&p).unwrap_err().to_string();
        assert!(e.contains("t.svo") && e.contains("the level counts do not add up to the node count"), "{e}");
    }

    /// A header claiming more pages than 7 × the count fits in a u64 (checksum
    /// forged) is damage, not an overflow in the padding check (found by
    /// fuzzing, svo_resealed and svo_stream; the overflow panics only where
    /// overflow checks are on, as in `cargo test`).
    #[test]
    fn a_page_count_past_u64_over_7_is_damage() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("t.svo");
        write(&sample_tree(), &p, 64).unwrap();
        let good = std::fs::read(&p).unwrap();
        for pages in [u64::MAX / 7 + 1, u64::MAX] {
            let mut b = good.clone();
            b[56..64].copy_from_slice(&pages.to_le_bytes());
            reseal(&mut b);
            std::fs::write(&p, &b).unwrap();
            let e = read(&p).unwrap_err().to_string();
            assert!(
                e.contains("t.svo") && e.contains("page count, slot count and node count disagree"),
                "{e}"
            );
        }
    }

    /// An LZ4 file whose header, links and levels claim 40 full pages of
    /// 2^20 slots (503 MB of nodes) while its page index stores each page in
    /// one byte: damage on open, before a whole load sizes anything by the
    /// claim. A page of zeros, LZ4's best case, stays within the bound.
    #[test]
    fn lz4_pages_too_short_for_their_slots_are_damage_on_open() {
        let ps = MAX_PAGE_SIZE;
        let zeros = vec![0u8; (ps as u64 * NODE_BYTES) as usize];
        assert!(zeros.len() as u64 <= LZ4_MAX_RATIO * lz4_flex::block::compress(&zeros).len() as u64);
        let pages = 40u32;
        let nodes = pages as u64 * ps as u64;
        let links: Vec<SubspaceLink> = (0..pages)
            .map(|i| {
                let mut children = [NONE; 8];
                for (k, c) in children.iter_mut().enumerate() {
                    let child = 8 * i + 1 + k as u32;
                    if child < pages {
                        *c = child;
                    }
                }
                let (parent, start_parent) = if i == 0 { (NONE, NONE) } else { ((i - 1) / 8, 0) };
                SubspaceLink {
                    subspace_depth: 0,
                    subspace_planes: [0; 3],
                    node_count: ps,
                    start_node: i * ps,
                    start_node_parent: start_parent,
                    start_node_parent_child_index: 0,
                    start_node_depth: 1,
                    parent,
                    children,
                    subspace_cell: [0; 3],
                }
            })
            .collect();
        let index: Vec<u8> =
            (0..pages as u64).flat_map(|p| [p.to_le_bytes(), 1u64.to_le_bytes()]).flatten().collect();
        let levels: Vec<u8> = [1u64, nodes - 1].iter().flat_map(|c| c.to_le_bytes()).collect();
        let bodies: [(u32, Vec<u8>); 5] = [
            (SECTION_NODES, vec![0; pages as usize]),
            (SECTION_PAGE_INDEX, index),
            (SECTION_LINKS, bytemuck::cast_slice(&links).to_vec()),
            (SECTION_PAGE_CRCS, vec![0; 4 * pages as usize]),
            (SECTION_LEVELS, levels),
        ];
        let mut header = Header {
            version: VERSION,
            levels: 1,
            page_size: ps,
            root: RootCube { min: Vec3::ZERO, size: 1.0 },
            node_count: nodes,
            slot_count: nodes,
            page_count: pages as u64,
            sections: Vec::new(),
        };
        let mut offset = (HEADER_BYTES + bodies.len() * SECTION_BYTES) as u64;
        for (kind, body) in &bodies {
            let (layout, codec) = if *kind == SECTION_NODES { (LAYOUT_COMPACT_PAGES, 1) } else { (0, 0) };
            header.sections.push(Section {
                kind: *kind,
                layout,
                offset,
                length: body.len() as u64,
                crc: 0,
                codec,
            });
            offset += body.len() as u64;
        }
        let mut b = encode_header(&header);
        bodies.iter().for_each(|(_, body)| b.extend_from_slice(body));
        reseal(&mut b);
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("claim.svo");
        std::fs::write(&p, &b).unwrap();
        let e = SvoFile::open(&p).err().expect("refused on open").to_string();
        assert!(
            e.contains("claim.svo") && e.contains("page 0 is stored in 1 bytes, too few to decompress"),
            "{e}"
        );
    }

    /// A page whose checksum was forged to match still cannot make a node
    /// name children outside one page after it: the descriptor check catches it.
    #[test]
    fn descriptors_naming_children_outside_their_page_are_damage() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("t.svo");
        let t = sample_tree();
        write(&t, &p, 64).unwrap();
        let f = SvoFile::open(&p).unwrap();
        let slots = f.header.slot_count as u32;
        let re = super::super::relayout(&t, 64);
        let inner = (1..re.slots()).find(|&i| re.nodes[i].child_count() >= 2).unwrap();
        let page = inner as u64 / 64;
        let page_range = f.page_bytes(page);
        drop(f);
        let end_of_childs_page = (re.nodes[inner].first_child / 64 + 1) * 64 - 1;
        for first in [0u32, inner as u32, slots - 1, u32::MAX - 3, end_of_childs_page] {
            let mut b = std::fs::read(&p).unwrap();
            let at = page_range.start as usize + (inner % 64) * DESC_BYTES as usize;
            b[at..at + 4].copy_from_slice(&first.to_le_bytes());
            // Forge the page's checksum, the checksum table's, and the header's.
            reseal(&mut b);
            std::fs::write(&p, &b).unwrap();
            let e = read(&p).unwrap_err().to_string();
            assert!(e.contains(&format!("node {inner} names children outside")), "first {first}: {e}");
            assert!(e.contains(&format!("page {page},")), "{e}");
        }
    }
}
