//! The `.svo` file: the octree's storage data, in fixed-size pages, with
//! checksums so that damage is found and located.
//!
//! Layout (all integers little-endian):
//!
//! ```text
//! 0   magic "SVOCAST\0"            8   version u32        12  header_bytes u32
//! 16  levels u32                   20  page_size u32 (nodes per page)
//! 24  root_min [f32; 3]            36  root_size f32
//! 40  node_count u64               48  page_count u64
//! 56  section_count u32            60  header_crc u32 (CRC-32 of the header and
//!                                      section table, this field taken as zero)
//! 64  section table: section_count × { kind u32, layout u32, offset u64, length u64,
//!                                      crc u32, reserved u32 }
//! ```
//!
//! Sections: the node count per level (CRC over the section), one CRC-32 per
//! node page (CRC over that table), and the node array itself, 16-byte
//! [`StorageNode`]s in pages of `page_size` nodes, each page covered by its own
//! CRC. Only storage data is stored: traversal data is rebuilt on load (thesis
//! 3.1). The node section's `layout` says how nodes are ordered; layout 0 is
//! breadth-first. Readers skip section kinds they do not know, so later
//! versions add sections (the page store's SubspaceLinks) without breaking the frame.
//! Files are written under a temporary name and renamed into place.

use super::{Octree, RootCube, StorageNode};
use crate::util::atomic::AtomicFile;
use glam::Vec3;
use std::io::{Read, Seek, SeekFrom, Write};
use std::path::Path;

pub const MAGIC: &[u8; 8] = b"SVOCAST\0";
pub const VERSION: u32 = 1;
pub const HEADER_BYTES: usize = 64;
pub const SECTION_BYTES: usize = 32;
/// Nodes per page unless told otherwise (64 KiB pages).
pub const DEFAULT_PAGE_SIZE: u32 = 4096;

pub const SECTION_LEVELS: u32 = 1;
pub const SECTION_PAGE_CRCS: u32 = 2;
pub const SECTION_NODES: u32 = 3;

/// Node order in the node section.
pub const LAYOUT_BREADTH_FIRST: u32 = 0;

const NODE_BYTES: usize = std::mem::size_of::<StorageNode>();

/// A damaged, truncated or foreign `.svo` file, or an I/O failure, with the file named.
#[derive(Debug, thiserror::Error)]
#[error("{}: {message}", path.display())]
pub struct FileError {
    pub path: std::path::PathBuf,
    pub message: String,
}

fn ferr(path: &Path, message: impl Into<String>) -> FileError {
    FileError { path: path.to_path_buf(), message: message.into() }
}

/// A section table entry.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Section {
    pub kind: u32,
    pub layout: u32,
    pub offset: u64,
    pub length: u64,
    pub crc: u32,
}

/// The decoded header.
#[derive(Clone, Debug, PartialEq)]
pub struct Header {
    pub version: u32,
    pub levels: u32,
    pub page_size: u32,
    pub root: RootCube,
    pub node_count: u64,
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
    b.extend_from_slice(&h.page_count.to_le_bytes());
    b.extend_from_slice(&(h.sections.len() as u32).to_le_bytes());
    b.extend_from_slice(&0u32.to_le_bytes());
    for s in &h.sections {
        b.extend_from_slice(&s.kind.to_le_bytes());
        b.extend_from_slice(&s.layout.to_le_bytes());
        b.extend_from_slice(&s.offset.to_le_bytes());
        b.extend_from_slice(&s.length.to_le_bytes());
        b.extend_from_slice(&s.crc.to_le_bytes());
        b.extend_from_slice(&0u32.to_le_bytes());
    }
    let crc = crc32fast::hash(&b);
    b[60..64].copy_from_slice(&crc.to_le_bytes());
    b
}

fn u32_at(b: &[u8], o: usize) -> u32 {
    u32::from_le_bytes(b[o..o + 4].try_into().unwrap())
}
fn u64_at(b: &[u8], o: usize) -> u64 {
    u64::from_le_bytes(b[o..o + 8].try_into().unwrap())
}
fn f32_at(b: &[u8], o: usize) -> f32 {
    f32::from_le_bytes(b[o..o + 4].try_into().unwrap())
}

/// Reads and checks the header of an open `.svo` file of `file_len` bytes.
pub fn read_header<R: Read + Seek>(r: &mut R, path: &Path, file_len: u64) -> Result<Header, FileError> {
    let mut fixed = [0u8; HEADER_BYTES];
    r.seek(SeekFrom::Start(0)).map_err(|e| ferr(path, format!("cannot read: {e}")))?;
    if file_len < HEADER_BYTES as u64 || r.read_exact(&mut fixed).is_err() {
        return Err(ferr(
            path,
            format!("not an svocast octree: {file_len} bytes is shorter than the header"),
        ));
    }
    if &fixed[0..8] != MAGIC {
        return Err(ferr(path, "not an svocast octree (bad magic number)"));
    }
    let version = u32_at(&fixed, 8);
    if version != VERSION {
        return Err(ferr(
            path,
            format!("unsupported file version {version} (this build reads version {VERSION})"),
        ));
    }
    let count = u32_at(&fixed, 56) as usize;
    let header_bytes = u32_at(&fixed, 12) as usize;
    if count > 64 || header_bytes != HEADER_BYTES + count * SECTION_BYTES {
        return Err(ferr(path, "header damaged (inconsistent section table size)"));
    }
    if file_len < header_bytes as u64 {
        return Err(ferr(
            path,
            format!("file truncated inside the header ({file_len} of {header_bytes} bytes)"),
        ));
    }
    let mut all = fixed.to_vec();
    all.resize(header_bytes, 0);
    r.read_exact(&mut all[HEADER_BYTES..]).map_err(|e| ferr(path, format!("cannot read header: {e}")))?;
    let stored_crc = u32_at(&all, 60);
    all[60..64].fill(0);
    if crc32fast::hash(&all) != stored_crc {
        return Err(ferr(
            path,
            "header damaged (checksum mismatch in bytes 0..".to_string() + &format!("{header_bytes})"),
        ));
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
        page_count: u64_at(&all, 48),
        sections,
    };
    if h.levels == 0 || h.levels > crate::util::morton::MAX_LEVELS {
        return Err(ferr(path, format!("header damaged (levels = {})", h.levels)));
    }
    if !(h.root.size > 0.0 && h.root.size.is_finite() && h.root.min.is_finite()) {
        return Err(ferr(path, "header damaged (root cube is not finite and positive)"));
    }
    if h.page_size == 0 || h.page_count != h.node_count.div_ceil(h.page_size as u64) {
        return Err(ferr(path, "header damaged (page size and page count disagree with node count)"));
    }
    for s in &h.sections {
        if s.offset.checked_add(s.length).is_none_or(|end| end > file_len) {
            return Err(ferr(
                path,
                format!(
                    "file truncated: section {} needs bytes {}..{}, the file has {file_len}",
                    s.kind,
                    s.offset,
                    s.offset.saturating_add(s.length)
                ),
            ));
        }
    }
    Ok(h)
}

/// Writes `tree` to `path` atomically, in pages of `page_size` nodes.
pub fn write(tree: &Octree, path: &Path, page_size: u32) -> Result<u64, FileError> {
    let io = |e: std::io::Error| ferr(path, format!("cannot write: {e}"));
    assert!(page_size > 0);
    let n = tree.storage.len() as u64;
    let pages = n.div_ceil(page_size as u64);
    let levels_bytes: Vec<u8> = tree.nodes_per_level.iter().flat_map(|c| c.to_le_bytes()).collect();
    let node_bytes: &[u8] = bytemuck::cast_slice(&tree.storage);
    let page_crcs: Vec<u8> = node_bytes
        .chunks(page_size as usize * NODE_BYTES)
        .flat_map(|p| crc32fast::hash(p).to_le_bytes())
        .collect();
    let mut header = Header {
        version: VERSION,
        levels: tree.levels,
        page_size,
        root: tree.root,
        node_count: n,
        page_count: pages,
        sections: vec![
            Section {
                kind: SECTION_LEVELS,
                layout: 0,
                offset: 0,
                length: levels_bytes.len() as u64,
                crc: crc32fast::hash(&levels_bytes),
            },
            Section {
                kind: SECTION_PAGE_CRCS,
                layout: 0,
                offset: 0,
                length: page_crcs.len() as u64,
                crc: crc32fast::hash(&page_crcs),
            },
            Section {
                kind: SECTION_NODES,
                layout: LAYOUT_BREADTH_FIRST,
                offset: 0,
                length: node_bytes.len() as u64,
                crc: 0,
            },
        ],
    };
    let mut offset = header.bytes();
    for s in header.sections.iter_mut() {
        s.offset = offset;
        offset += s.length;
    }
    let mut f = AtomicFile::create(path).map_err(io)?;
    f.write_all(&encode_header(&header)).map_err(io)?;
    f.write_all(&levels_bytes).map_err(io)?;
    f.write_all(&page_crcs).map_err(io)?;
    f.write_all(node_bytes).map_err(io)?;
    f.commit().map_err(io)?;
    Ok(offset)
}

/// Reads a whole `.svo` file, checking every checksum, and rebuilds the
/// traversal data.
pub fn read(path: &Path) -> Result<Octree, FileError> {
    let mut f = std::fs::File::open(path).map_err(|e| ferr(path, format!("cannot open: {e}")))?;
    let len = f.metadata().map_err(|e| ferr(path, format!("cannot read: {e}")))?.len();
    let h = read_header(&mut f, path, len)?;
    let mut section = |kind: u32, name: &str| -> Result<(Section, Vec<u8>), FileError> {
        let s = *h.section(kind).ok_or_else(|| ferr(path, format!("file damaged: no {name} section")))?;
        let mut buf = vec![0u8; s.length as usize];
        f.seek(SeekFrom::Start(s.offset))
            .and_then(|_| f.read_exact(&mut buf))
            .map_err(|e| ferr(path, format!("cannot read {name}: {e}")))?;
        Ok((s, buf))
    };
    let (ls, levels_bytes) = section(SECTION_LEVELS, "level counts")?;
    if crc32fast::hash(&levels_bytes) != ls.crc || levels_bytes.len() != 8 * (h.levels as usize + 1) {
        return Err(ferr(
            path,
            format!(
                "file damaged: level counts (bytes {}..{}) fail their checksum",
                ls.offset,
                ls.offset + ls.length
            ),
        ));
    }
    let nodes_per_level: Vec<u64> =
        levels_bytes.chunks_exact(8).map(|c| u64::from_le_bytes(c.try_into().unwrap())).collect();
    if nodes_per_level.iter().sum::<u64>() != h.node_count {
        return Err(ferr(path, "file damaged: level counts do not add up to the node count"));
    }
    let (cs, crc_bytes) = section(SECTION_PAGE_CRCS, "page checksums")?;
    if crc32fast::hash(&crc_bytes) != cs.crc || crc_bytes.len() as u64 != 4 * h.page_count {
        return Err(ferr(
            path,
            format!(
                "file damaged: page checksum table (bytes {}..{}) fails its checksum",
                cs.offset,
                cs.offset + cs.length
            ),
        ));
    }
    let (ns, node_bytes) = section(SECTION_NODES, "nodes")?;
    if ns.layout != LAYOUT_BREADTH_FIRST {
        return Err(ferr(path, format!("unsupported node layout {}", ns.layout)));
    }
    if ns.length != h.node_count * NODE_BYTES as u64 {
        return Err(ferr(path, "file damaged: node section length disagrees with the node count"));
    }
    let page_bytes = h.page_size as usize * NODE_BYTES;
    for (p, (page, crc)) in node_bytes.chunks(page_bytes).zip(crc_bytes.chunks_exact(4)).enumerate() {
        if crc32fast::hash(page) != u32::from_le_bytes(crc.try_into().unwrap()) {
            let start = ns.offset + (p * page_bytes) as u64;
            return Err(ferr(
                path,
                format!(
                    "file damaged: page {p} (nodes {}..{}, bytes {start}..{}) fails its checksum",
                    p as u64 * h.page_size as u64,
                    p as u64 * h.page_size as u64 + (page.len() / NODE_BYTES) as u64,
                    start + page.len() as u64
                ),
            ));
        }
    }
    let storage: Vec<StorageNode> = bytemuck::pod_collect_to_vec(&node_bytes);
    check_structure(&storage, &nodes_per_level).map_err(|m| ferr(path, format!("file damaged: {m}")))?;
    let traversal = Octree::traversal_from_storage(&storage);
    Ok(Octree { root: h.root, levels: h.levels, storage, traversal, nodes_per_level })
}

/// Checks that breadth-first child masks describe exactly the stored nodes, so a
/// file that passes its checksums but was written wrongly cannot make the loader
/// index out of bounds.
fn check_structure(storage: &[StorageNode], per_level: &[u64]) -> Result<(), String> {
    let mut start = 0u64;
    for (d, &count) in per_level.iter().enumerate() {
        let level = &storage[start as usize..(start + count) as usize];
        let children: u64 = level.iter().map(|n| n.child_mask.count_ones() as u64).sum();
        let next = per_level.get(d + 1).copied().unwrap_or(0);
        if children != next {
            return Err(format!("depth {d} nodes name {children} children but depth {} holds {next}", d + 1));
        }
        if level.iter().any(|n| !Vec3::from(n.normal).is_finite()) {
            return Err(format!("a node at depth {d} has a non-finite normal"));
        }
        start += count;
    }
    if per_level.first() != Some(&1) && !storage.is_empty() {
        return Err("the root level must hold one node".into());
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::octree::{build_from_voxels, Voxel};
    use crate::util::morton::path_key;

    fn sample_tree() -> Octree {
        let mut v: Vec<Voxel> = (0..300u32)
            .map(|i| Voxel {
                key: path_key(i % 32, (i * 7) % 32, (i * 13) % 32, 5),
                color: [i as u8, 2, 3],
                normal: [0.0, 1.0, 0.0],
            })
            .collect();
        v.sort_by_key(|v| v.key);
        v.dedup_by_key(|v| v.key);
        build_from_voxels(RootCube { min: Vec3::new(-1.0, 2.0, 3.0), size: 4.5 }, 5, &v)
    }

    #[test]
    fn round_trip_rebuilds_identical_tree() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("t.svo");
        let t = sample_tree();
        let bytes = write(&t, &p, 64).unwrap();
        assert_eq!(std::fs::metadata(&p).unwrap().len(), bytes);
        let back = read(&p).unwrap();
        assert_eq!(back.storage, t.storage);
        assert_eq!(back.traversal, t.traversal);
        assert_eq!(back.nodes_per_level, t.nodes_per_level);
        assert_eq!(back.root, t.root);
        assert_eq!(back.levels, 5);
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
        let e = damaged(|b| {
            let last = b.len() - 100;
            b[last] ^= 0x10
        });
        assert!(e.contains("damaged") && e.contains("page"), "{e}");
    }

    #[test]
    fn flipped_bit_in_header_is_detected() {
        let e = damaged(|b| b[17] ^= 1);
        assert!(e.contains("header damaged"), "{e}");
    }

    #[test]
    fn truncation_wrong_version_and_foreign_files_are_errors() {
        let e = damaged(|b| b.truncate(b.len() - 7));
        assert!(e.contains("truncated"), "{e}");
        let e = damaged(|b| b[8] = 9);
        assert!(e.contains("unsupported file version 9"), "{e}");
        let e = damaged(|b| b[0] = b'X');
        assert!(e.contains("not an svocast octree"), "{e}");
        let e = damaged(|b| b.truncate(10));
        assert!(e.contains("shorter than the header"), "{e}");
        let e = damaged(|b| b[200] ^= 4);
        assert!(e.contains("damaged"), "{e}");
    }
}
