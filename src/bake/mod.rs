//! Voxelizing straight into an `.svo` file, a spatial chunk at a time (thesis
//! 5.1: "each mesh will be completely processed and written to disk before
//! processing of the next one is started ... we only need to have the nodes for
//! one \[part\] in memory at a time").
//!
//! The voxelizer hands out chunks in path-key order (cubes at any depth, cut
//! deeper where the surface is dense); [`ChunkedBuild`] builds each chunk's
//! subtree bottom-up and the nodes above from the chunk roots, and hands
//! every node below the first chunk depth to one temporary file per level,
//! which keeps every level in path-key order; the few dozen nodes above stay
//! in memory. The SubspaceLink layout
//! then reads each level front to back ([`crate::store::layout::LevelSource`])
//! while node pages stream into the output. Peak memory is one chunk's subtree
//! plus the layout's queues, not the hierarchy.

use crate::geom::RootCube;
use crate::mesh::Mesh;
use crate::octree::{Attributes, BuildNode, ChunkedBuild, Descriptor, LevelSink};
use crate::store::file::{self, WriteOptions};
use crate::store::layout::{LayoutError, LevelSource, NodeData};
use crate::store::SvoError;
use crate::util::temp::TempPath;
use crate::voxelize::{self, ChunkError, VoxelizeError};
use std::fs::File;
use std::io::{BufReader, BufWriter, Read, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};

/// What [`voxelize_to_file`] built.
#[derive(Clone, Debug)]
pub struct Built {
    pub root: RootCube,
    pub levels: u32,
    pub nodes_per_level: Vec<u64>,
    pub disk_bytes: u64,
    /// Bytes the octree occupies when fully loaded: its pages.
    pub runtime_bytes: u64,
}

impl Built {
    pub fn node_count(&self) -> u64 {
        self.nodes_per_level.iter().sum()
    }
}

/// Why [`voxelize_to_file`] failed.
#[derive(Debug, thiserror::Error)]
pub enum BuildError {
    #[error(transparent)]
    Voxelize(#[from] VoxelizeError),
    #[error(transparent)]
    Svo(#[from] SvoError),
    /// A temporary per-level file beside the output could not be written.
    #[error("{}: cannot write a temporary level file", path.display())]
    Spill {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    /// The mesh (named) lies in no voxel.
    #[error("{0}: voxelization produced no voxels")]
    Empty(String),
}

/// One spilled node: its path key, and its descriptor (children not placed)
/// and attributes.
const RECORD: usize = 8 + std::mem::size_of::<Descriptor>() + std::mem::size_of::<Attributes>();

/// The levels down to the first chunk depth in memory (a few dozen nodes),
/// those below in spill files.
struct Levels {
    top: Vec<Vec<(u64, NodeData)>>,
    next_top: Vec<usize>,
    readers: Vec<Option<BufReader<File>>>,
}

impl LevelSource for Levels {
    fn next(&mut self, depth: u32) -> Result<(NodeData, Option<u64>), LayoutError> {
        let d = depth as usize;
        if d < self.top.len() {
            let (key, node) = *self.top[d].get(self.next_top[d]).ok_or(LayoutError::Exhausted(depth))?;
            self.next_top[d] += 1;
            return Ok((node, Some(key)));
        }
        let r = self.readers.get_mut(d).and_then(Option::as_mut).ok_or(LayoutError::Exhausted(depth))?;
        let mut rec = [0u8; RECORD];
        r.read_exact(&mut rec).map_err(|source| LayoutError::Read { depth, source })?;
        let desc: Descriptor = bytemuck::pod_read_unaligned(&rec[8..16]);
        let attrs: Attributes = bytemuck::pod_read_unaligned(&rec[16..]);
        Ok(((desc, attrs), Some(u64::from_le_bytes(rec[..8].try_into().expect("8 bytes")))))
    }
}

/// The bake's [`LevelSink`]: quantised nodes, with their keys, to the level's
/// spill file or, for the top levels, to memory.
struct Spill<'a, W> {
    top: Vec<Vec<(u64, NodeData)>>,
    writers: &'a mut [Option<W>],
    counts: &'a mut [u64],
    record: Vec<u8>,
}

impl<W: Write> LevelSink for Spill<'_, W> {
    type Error = (usize, std::io::Error);
    fn node(&mut self, depth: u32, key: u64, node: &BuildNode) -> Result<(), Self::Error> {
        let d = depth as usize;
        self.counts[d] += 1;
        let (desc, attrs) = node.quantise();
        if d < self.top.len() {
            self.top[d].push((key, (desc, attrs)));
            return Ok(());
        }
        self.record.clear();
        self.record.extend_from_slice(&key.to_le_bytes());
        self.record.extend_from_slice(bytemuck::bytes_of(&desc));
        self.record.extend_from_slice(bytemuck::bytes_of(&attrs));
        match self.writers[d].as_mut() {
            Some(w) => w.write_all(&self.record).map_err(|e| (d, e)),
            None => Ok(()),
        }
    }
}

/// Voxelizes `mesh` into the `.svo` file `path` (written atomically) without
/// holding the hierarchy in memory.
pub fn voxelize_to_file(
    mesh: &Mesh,
    opts: &voxelize::Options,
    path: &Path,
    file_opts: WriteOptions,
) -> Result<Built, BuildError> {
    voxelize_to_file_within(mesh, opts, path, file_opts, voxelize::CHUNK_RECORDS)
}

/// [`voxelize_to_file`] with another chunk budget
/// ([`voxelize::for_each_chunk_within`]), for tests of the cutting.
#[doc(hidden)]
pub fn voxelize_to_file_within(
    mesh: &Mesh,
    opts: &voxelize::Options,
    path: &Path,
    file_opts: WriteOptions,
    max_records: u64,
) -> Result<Built, BuildError> {
    let levels = opts.levels;
    if levels == 0 || levels > voxelize::MAX_LEVELS {
        return Err(VoxelizeError::Levels(levels).into());
    }
    let c = voxelize::chunk_depth(levels) as usize;
    let l = levels as usize;
    // Spill files beside the output, created exclusively under unpredictable
    // names (a name planted in advance is never written through) and removed
    // when `spills` drops, on success, error or a signal (util::temp).
    let mut spills: Vec<Option<TempPath>> = Vec::with_capacity(l + 1);
    let mut writers: Vec<Option<BufWriter<File>>> = Vec::with_capacity(l + 1);
    for d in 0..=l {
        if d > c {
            let (tmp, file) = TempPath::create_beside(path, Some(&format!("level{d}")))
                .map_err(|source| BuildError::Spill { path: path.to_path_buf(), source })?;
            spills.push(Some(tmp));
            writers.push(Some(BufWriter::with_capacity(1 << 20, file)));
        } else {
            spills.push(None);
            writers.push(None);
        }
    }
    let spill_path =
        |d: usize| spills[d].as_ref().map_or_else(|| path.to_path_buf(), |t| t.path().to_path_buf());
    let spill_err = |d: usize| move |source| BuildError::Spill { path: spill_path(d), source };
    let mut counts = vec![0u64; l + 1];
    let mut sink = Spill {
        top: vec![Vec::new(); c + 1],
        writers: &mut writers,
        counts: &mut counts,
        record: Vec::new(),
    };
    let mut build = ChunkedBuild::new(levels);
    voxelize::for_each_chunk_within(mesh, opts, max_records, |depth, _, voxels| {
        build.add_chunk(depth, voxels, &mut sink)
    })
    .map_err(|e| match e {
        ChunkError::Voxelize(v) => BuildError::Voxelize(v),
        ChunkError::Sink((d, e)) => spill_err(d)(e),
    })?;
    if build.is_empty() {
        return Err(BuildError::Empty(mesh.source.clone()));
    }
    build.finish(&mut sink).map_err(|(d, e)| spill_err(d)(e))?;
    let top = sink.top;
    let mut readers: Vec<Option<BufReader<File>>> = Vec::with_capacity(l + 1);
    for (d, w) in writers.into_iter().enumerate() {
        readers.push(match w {
            Some(w) => {
                let mut file = w.into_inner().map_err(|e| spill_err(d)(e.into_error()))?;
                file.seek(SeekFrom::Start(0)).map_err(spill_err(d))?;
                Some(BufReader::with_capacity(1 << 20, file))
            }
            None => None,
        });
    }
    let mut src = Levels { next_top: vec![0; top.len()], top, readers };
    let root = voxelize::root_cube(mesh);
    let w = file::write_levels(&mut src, root, levels, &counts, path, file_opts)?;
    drop(spills);
    Ok(Built {
        root,
        levels,
        nodes_per_level: counts,
        disk_bytes: w.disk_bytes,
        runtime_bytes: w.runtime_bytes(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::Mesh;
    use crate::store::file::Codec;
    use crate::voxelize::{Method, Options};

    #[test]
    fn the_incremental_file_equals_the_in_memory_one() {
        let mesh = Mesh::bundled();
        let dir = tempfile::tempdir().unwrap();
        for (levels, method, ps, codec) in [
            (7u32, Method::Conservative, 256u32, Codec::None),
            (6, Method::Subdivide, 64, Codec::None),
            (2, Method::Conservative, 16, Codec::None),
            (7, Method::Conservative, 512, Codec::Lz4),
            (5, Method::Subdivide, 9, Codec::None),
        ] {
            let opts = Options { levels, method, progress: None };
            let (a, b) = (dir.path().join("a.svo"), dir.path().join("b.svo"));
            let fo = WriteOptions { page_size: ps, codec };
            // The default budget, and a tiny one that cuts chunks to all depths.
            let built = voxelize_to_file(&mesh, &opts, &a, fo).unwrap();
            let c = dir.path().join("c.svo");
            let cut = voxelize_to_file_within(&mesh, &opts, &c, fo, 200).unwrap();
            assert_eq!(std::fs::read(&a).unwrap(), std::fs::read(&c).unwrap(), "{levels} levels, cut");
            assert_eq!(cut.nodes_per_level, built.nodes_per_level);
            std::fs::remove_file(&c).unwrap();
            let tree = crate::octree::Octree::from_mesh(&mesh, &opts).unwrap();
            let w = file::write_with(&tree, &b, fo).unwrap();
            assert_eq!(built.runtime_bytes, w.runtime_bytes());
            assert_eq!(std::fs::read(&a).unwrap(), std::fs::read(&b).unwrap(), "{levels} levels");
            assert_eq!(built.nodes_per_level, tree.nodes_per_level);
            assert_eq!(built.disk_bytes, std::fs::metadata(&a).unwrap().len());
            let names: Vec<_> =
                std::fs::read_dir(dir.path()).unwrap().map(|e| e.unwrap().file_name()).collect();
            assert_eq!(names.len(), 2, "spill files removed: {names:?}");
        }
    }

    /// Issue 15, row 12: spill files were created with `File::create` at
    /// `.NAME.levelD.PID.tmp`, so a symlink planted there was written through.
    #[cfg(unix)]
    #[test]
    fn planted_spill_names_are_never_written_through() {
        let mesh = Mesh::bundled();
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("out.svo");
        let victim = dir.path().join("victim");
        std::fs::write(&victim, b"keep me").unwrap();
        let levels = 7u32;
        for d in 0..=levels {
            let planted = dir.path().join(format!(".out.svo.level{d}.{}.tmp", std::process::id()));
            std::os::unix::fs::symlink(&victim, planted).unwrap();
        }
        let opts = Options { levels, method: Method::Conservative, progress: None };
        voxelize_to_file(&mesh, &opts, &out, WriteOptions::default()).unwrap();
        assert_eq!(std::fs::read(&victim).unwrap(), b"keep me");
        assert!(std::fs::symlink_metadata(&out).unwrap().file_type().is_file());
        let temps = std::fs::read_dir(dir.path())
            .unwrap()
            .filter_map(|e| e.unwrap().file_name().into_string().ok())
            .filter(|n| {
                n.ends_with(".tmp") && std::fs::symlink_metadata(dir.path().join(n)).unwrap().is_file()
            })
            .count();
        assert_eq!(temps, 0, "no spill file left behind");
    }
}
