//! Output files that appear whole or not at all: write to a temporary name beside
//! the target ([`super::temp`]: created exclusively under an unpredictable name),
//! flush and sync, then rename over it. An interrupted or failed run leaves the
//! user's previous file untouched and no temporary file behind.

use super::temp::TempPath;
use std::fs::File;
use std::io::{self, BufWriter, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};

/// A file being written under a temporary name; [`AtomicFile::commit`] renames it
/// into place. Dropping it uncommitted, or a failing commit, deletes the
/// temporary file.
pub struct AtomicFile {
    // Declared first so that it is dropped (flushing into the file) before the
    // temporary path removes the file.
    writer: BufWriter<File>,
    tmp: TempPath,
    target: PathBuf,
}

impl AtomicFile {
    /// Starts writing `target`; refuses a target that is a directory, or that
    /// exists as anything but a regular file (a device such as `/dev/null`,
    /// which the rename would replace, a FIFO, a socket), before creating
    /// anything.
    pub fn create(target: &Path) -> io::Result<Self> {
        if let Ok(meta) = std::fs::metadata(target) {
            if meta.is_dir() {
                return Err(io::Error::new(io::ErrorKind::IsADirectory, "the output is a directory"));
            }
            if !meta.is_file() {
                let what = super::files::kind(&meta);
                return Err(io::Error::new(
                    io::ErrorKind::InvalidInput,
                    format!("the output exists as {what}, not a regular file that could be replaced"),
                ));
            }
        }
        let (tmp, file) = TempPath::create_beside(target, None)?;
        Ok(Self { writer: BufWriter::with_capacity(1 << 20, file), tmp, target: target.to_path_buf() })
    }

    pub fn writer(&mut self) -> &mut BufWriter<File> {
        &mut self.writer
    }

    /// Overwrites the start of the file with `bytes` (a header written last),
    /// leaving the write position at the end.
    pub fn rewrite_start(&mut self, bytes: &[u8]) -> io::Result<()> {
        let w = &mut self.writer;
        let end = w.stream_position()?;
        w.seek(SeekFrom::Start(0))?;
        w.write_all(bytes)?;
        w.seek(SeekFrom::Start(end))?;
        Ok(())
    }

    /// Moves the write position to `offset`, for parts written out of order.
    pub fn seek_to(&mut self, offset: u64) -> io::Result<()> {
        self.writer.seek(SeekFrom::Start(offset)).map(|_| ())
    }

    /// Flushes, syncs and renames the file into place. On any failure the
    /// temporary file is removed and the target left as it was.
    pub fn commit(self) -> io::Result<()> {
        let AtomicFile { writer, tmp, target } = self;
        let file = writer.into_inner().map_err(|e| e.into_error())?;
        file.sync_all()?;
        drop(file);
        tmp.persist(&target)
    }
}

impl Write for AtomicFile {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        self.writer.write(buf)
    }
    fn flush(&mut self) -> io::Result<()> {
        self.writer.flush()
    }
}

/// Writes `bytes` to `target` atomically.
pub fn write_all(target: &Path, bytes: &[u8]) -> io::Result<()> {
    let mut f = AtomicFile::create(target)?;
    f.write_all(bytes)?;
    f.commit()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn names(dir: &Path) -> Vec<String> {
        let mut v: Vec<String> = std::fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into())
            .collect();
        v.sort();
        v
    }

    #[test]
    fn uncommitted_file_leaves_target_untouched() {
        let dir = tempfile::tempdir().unwrap();
        let target = dir.path().join("out.bin");
        std::fs::write(&target, b"old").unwrap();
        {
            let mut f = AtomicFile::create(&target).unwrap();
            f.write_all(b"new but interrupted").unwrap();
        }
        assert_eq!(std::fs::read(&target).unwrap(), b"old");
        assert_eq!(names(dir.path()), ["out.bin"], "temporary file removed");
        write_all(&target, b"new").unwrap();
        assert_eq!(std::fs::read(&target).unwrap(), b"new");
        assert_eq!(names(dir.path()), ["out.bin"]);
    }

    #[test]
    fn a_failing_commit_leaves_no_temporary_file() {
        let dir = tempfile::tempdir().unwrap();
        // The rename fails: the target became a directory after the file was started.
        let target = dir.path().join("late_dir");
        let mut f = AtomicFile::create(&target).unwrap();
        f.write_all(&[7u8; 100_000]).unwrap();
        std::fs::create_dir(&target).unwrap();
        std::fs::write(target.join("inside"), b"x").unwrap();
        assert!(f.commit().is_err());
        assert_eq!(names(dir.path()), ["late_dir"], "no temporary file left");
        // A directory named as the output is refused before anything is created.
        let e = write_all(&target, b"data").unwrap_err();
        assert_eq!(e.kind(), io::ErrorKind::IsADirectory);
        assert_eq!(names(dir.path()), ["late_dir"]);
    }

    #[cfg(unix)]
    #[test]
    fn an_output_that_exists_as_a_device_is_refused() {
        let dir = tempfile::tempdir().unwrap();
        // A symlink to /dev/null: the rename would replace the link, but the
        // user named a device and is told so.
        let target = dir.path().join("null.png");
        std::os::unix::fs::symlink("/dev/null", &target).unwrap();
        let e = write_all(&target, b"data").unwrap_err();
        assert!(e.to_string().contains("a device, not a regular file"), "{e}");
        assert_eq!(names(dir.path()), ["null.png"]);
    }

    #[cfg(target_os = "linux")]
    #[test]
    fn a_full_disk_leaves_no_temporary_file() {
        // /dev/full takes opens but fails every write with ENOSPC; a symlink
        // to it stands in for the temporary file on a full disk.
        if !Path::new("/dev/full").exists() {
            return;
        }
        let dir = tempfile::tempdir().unwrap();
        let target = dir.path().join("out.png");
        let file = std::fs::OpenOptions::new().write(true).open("/dev/full").unwrap();
        let tmp_path = dir.path().join(".out.png.full.tmp");
        std::os::unix::fs::symlink("/dev/full", &tmp_path).unwrap();
        let mut f =
            AtomicFile { writer: BufWriter::new(file), tmp: TempPath::adopt(tmp_path.clone()), target };
        f.write_all(&[1u8; 1000]).unwrap(); // buffered
        let e = f.commit().unwrap_err();
        assert_eq!(e.raw_os_error(), Some(28), "ENOSPC: {e}");
        assert!(!tmp_path.exists(), "temporary name removed");
        assert_eq!(names(dir.path()), Vec::<String>::new());
    }
}
