//! What can go wrong with an `.svo` file (thesis 3.2's virtualized octree on
//! disk): every error names the file; damage also names the page and the byte
//! range at fault where they are known, so a user can tell a bad disk block
//! from a foreign file; I/O failures keep their `std::io::Error` as the source.

use super::layout::LayoutError;
use std::ops::Range;
use std::path::PathBuf;

/// A damaged, truncated or foreign `.svo` file, a file this build cannot read,
/// or an I/O failure.
#[derive(Debug, thiserror::Error)]
pub enum SvoError {
    /// The file could not be opened, read or written.
    #[error("{}: cannot {action}", path.display())]
    Io {
        path: PathBuf,
        /// What was being done: "open", "read page 3", "write", …
        action: String,
        #[source]
        source: std::io::Error,
    },
    /// Not an `.svo` file at all.
    #[error("{}: not an svocast octree ({reason})", path.display())]
    Foreign { path: PathBuf, reason: String },
    #[error(
        "{}: unsupported file version {version} (this build reads version {supported}); voxelize the mesh again to make one it reads",
        path.display()
    )]
    Version { path: PathBuf, version: u32, supported: u32 },
    /// The file ends before a part it declares.
    #[error("{}: file truncated: {what} needs bytes {}..{}, the file has {len}", path.display(), needed.start, needed.end)]
    Truncated { path: PathBuf, what: String, needed: Range<u64>, len: u64 },
    /// A checksum failed, or the checked contents contradict each other.
    #[error("{}: file damaged: {what}{}", path.display(), location(page, bytes))]
    Damaged { path: PathBuf, what: String, page: Option<u64>, bytes: Option<Range<u64>> },
    /// The run-time page table addresses pages with shifts.
    #[error(
        "{}: page size {page_size} is not a power of two, which the page store needs; voxelize the mesh again with one",
        path.display()
    )]
    PageSize { path: PathBuf, page_size: u32 },
    #[error(
        "{}: a memory budget of {:.1} MB holds {slots} pages of {:.0} KB; at least {needed} are needed",
        path.display(), *budget_bytes as f64 / 1e6, *page_bytes as f64 / 1e3
    )]
    Budget { path: PathBuf, budget_bytes: u64, page_bytes: u64, slots: usize, needed: usize },
    /// The hierarchy handed to the writer could not be laid out.
    #[error("{}: cannot lay out the octree", path.display())]
    Layout {
        path: PathBuf,
        #[source]
        source: LayoutError,
    },
}

fn location(page: &Option<u64>, bytes: &Option<Range<u64>>) -> String {
    match (page, bytes) {
        (Some(p), Some(b)) => format!(" (page {p}, bytes {}..{})", b.start, b.end),
        (Some(p), None) => format!(" (page {p})"),
        (None, Some(b)) => format!(" (bytes {}..{})", b.start, b.end),
        (None, None) => String::new(),
    }
}

impl SvoError {
    /// The file the error is about.
    pub fn path(&self) -> &std::path::Path {
        match self {
            SvoError::Io { path, .. }
            | SvoError::Foreign { path, .. }
            | SvoError::Version { path, .. }
            | SvoError::Truncated { path, .. }
            | SvoError::Damaged { path, .. }
            | SvoError::PageSize { path, .. }
            | SvoError::Budget { path, .. }
            | SvoError::Layout { path, .. } => path,
        }
    }
}
