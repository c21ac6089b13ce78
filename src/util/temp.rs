//! Temporary files beside an output: the `.svo` being written, its per-level
//! spill files, a PNG before its rename.
//!
//! Each is created exclusively (`O_CREAT | O_EXCL`: a name that exists, a
//! planted symlink included, is never opened, so no other file is written
//! through it) under a name that carries the process id and 64 random bits,
//! `.{target}.{tag.}{pid}.{random}.tmp`, so that no one can plant the next name
//! in advance. A [`TempPath`] removes its file when dropped, however the work
//! ends; while it lives its path is registered, so that a signal handler can
//! remove every temporary file of the process ([`remove_all`]) before the
//! process dies. A run killed without cleaning up (`kill -9`, power loss)
//! leaves names with its process id: the next run creating a temporary file
//! beside the same target removes those whose process no longer exists.

use std::ffi::OsString;
use std::fs::{File, OpenOptions};
use std::io;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Mutex;

/// Temporary files of this process that exist now.
static REGISTRY: Mutex<Vec<PathBuf>> = Mutex::new(Vec::new());
/// Set by [`remove_all`]: the process is ending, no new temporary file may outlive it.
static ENDING: AtomicBool = AtomicBool::new(false);

fn registry() -> std::sync::MutexGuard<'static, Vec<PathBuf>> {
    // A panic while the lock was held leaves a valid list.
    REGISTRY.lock().unwrap_or_else(|e| e.into_inner())
}

/// Removes every registered temporary file of this process, and makes any
/// created from now on fail (its file removed at once). For a handler of
/// SIGINT/SIGTERM that then ends the process; returns how many were removed.
pub fn remove_all() -> usize {
    let mut reg = registry();
    ENDING.store(true, Ordering::SeqCst);
    let n = reg.iter().filter(|p| std::fs::remove_file(p).is_ok()).count();
    reg.clear();
    n
}

/// A temporary file's path; dropping it removes the file.
#[derive(Debug)]
pub struct TempPath {
    path: PathBuf,
}

impl TempPath {
    /// Creates an empty temporary file beside `target` (same directory, so a
    /// rename onto `target` is atomic), opened for reading and writing.
    /// `tag` distinguishes several temporary files of one target (`level3`).
    /// Stale temporary files of `target` left by dead processes are removed
    /// first.
    pub fn create_beside(target: &Path, tag: Option<&str>) -> io::Result<(TempPath, File)> {
        let name = target
            .file_name()
            .ok_or_else(|| io::Error::new(io::ErrorKind::InvalidInput, "output path has no file name"))?;
        let dir = dir_of(target);
        remove_stale_of(target);
        let pid = std::process::id();
        let mut last = None;
        // A clash with an existing name (chance 2⁻⁶⁴, or a name planted on
        // purpose) is retried under another random name.
        for _ in 0..16 {
            let mut tmp_name = OsString::from(".");
            tmp_name.push(name);
            tmp_name.push(".");
            if let Some(t) = tag {
                tmp_name.push(t);
                tmp_name.push(".");
            }
            tmp_name.push(format!("{pid}.{:016x}.tmp", random()));
            let path = dir.join(tmp_name);
            match create_exclusive(&path) {
                Ok(file) => {
                    let tmp = TempPath::register(path)?;
                    return Ok((tmp, file));
                }
                Err(e) if e.kind() == io::ErrorKind::AlreadyExists => last = Some(e),
                Err(e) => return Err(e),
            }
        }
        Err(last.unwrap_or_else(|| io::Error::other("no free temporary name")))
    }

    fn register(path: PathBuf) -> io::Result<TempPath> {
        let mut reg = registry();
        if ENDING.load(Ordering::SeqCst) {
            let _ = std::fs::remove_file(&path);
            return Err(io::Error::new(io::ErrorKind::Interrupted, "the process is ending"));
        }
        reg.push(path.clone());
        Ok(TempPath { path })
    }

    /// Takes charge of an existing file (tests that need a file with a given
    /// behaviour at the temporary path).
    #[cfg(test)]
    pub(crate) fn adopt(path: PathBuf) -> TempPath {
        TempPath::register(path).unwrap()
    }

    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Renames the file onto `target`, replacing it; on failure the temporary
    /// file is removed.
    pub fn persist(mut self, target: &Path) -> io::Result<()> {
        std::fs::rename(&self.path, target)?;
        // Renamed: nothing is left to remove, only to forget (after the rename,
        // so that a signal between the two leaves no file behind). The empty
        // path tells drop there is nothing to do: forgetting `self` instead
        // leaked the path's buffer (a leak Miri reports).
        self.unregister();
        self.path = PathBuf::new();
        Ok(())
    }

    fn unregister(&self) {
        let mut reg = registry();
        if let Some(i) = reg.iter().rposition(|p| *p == self.path) {
            reg.swap_remove(i);
        }
    }
}

impl Drop for TempPath {
    fn drop(&mut self) {
        if self.path.as_os_str().is_empty() {
            return; // persisted
        }
        let _ = std::fs::remove_file(&self.path);
        self.unregister();
    }
}

/// Creates `path` for reading and writing, failing if anything exists there:
/// `O_EXCL` also refuses a symlink, dangling or not, so none is followed.
fn create_exclusive(path: &Path) -> io::Result<File> {
    OpenOptions::new().read(true).write(true).create_new(true).open(path)
}

/// 64 unpredictable bits, from the operating system's generator.
fn random() -> u64 {
    getrandom::u64().unwrap_or_else(|_| {
        // No OS generator: std's hasher keys are still seeded from the OS once
        // per thread where it can be, and differ per call.
        use std::hash::BuildHasher;
        std::hash::RandomState::new().hash_one((std::process::id(), std::time::SystemTime::now()))
    })
}

/// The process id in a temporary name of `target_name` made by this module
/// (or by earlier versions, which used `.{target}.{pid}.tmp` and
/// `.{target}.level{d}.{pid}.tmp`), or `None` for any other name.
fn temp_pid(file: &str, target_name: &str) -> Option<u32> {
    let rest = file.strip_prefix('.')?.strip_prefix(target_name)?.strip_prefix('.')?.strip_suffix(".tmp")?;
    let mut parts: Vec<&str> = rest.split('.').collect();
    if parts.first().is_some_and(|t| t.strip_prefix("level").is_some_and(all_digits)) {
        parts.remove(0);
    }
    let pid = match parts[..] {
        [pid] => pid,
        [pid, random] if random.len() == 16 && random.bytes().all(|b| b.is_ascii_hexdigit()) => pid,
        _ => return None,
    };
    if !all_digits(pid) {
        return None;
    }
    pid.parse().ok()
}

fn all_digits(s: &str) -> bool {
    !s.is_empty() && s.bytes().all(|b| b.is_ascii_digit())
}

/// Whether process `pid` exists; `None` where this cannot be told (no /proc).
fn process_exists(pid: u32) -> Option<bool> {
    if !cfg!(target_os = "linux") || !Path::new("/proc/self").exists() {
        return None;
    }
    Some(Path::new("/proc").join(pid.to_string()).exists())
}

/// Removes the temporary files of `target` whose process is gone: what a run
/// killed without cleaning up left behind.
fn remove_stale_of(target: &Path) {
    let me = std::process::id();
    remove_temps_of(target, |pid| pid != me && process_exists(pid) == Some(false));
}

/// Removes the temporary files beside `target` (regular files only, a symlink
/// is not followed) whose process id satisfies `which`; returns how many.
/// Best effort: a file that cannot be removed (another user's) stays.
fn remove_temps_of(target: &Path, which: impl Fn(u32) -> bool) -> usize {
    let (Some(name), Ok(entries)) =
        (target.file_name().and_then(|n| n.to_str()), std::fs::read_dir(dir_of(target)))
    else {
        return 0;
    };
    let mut n = 0;
    for e in entries.flatten() {
        let file = e.file_name();
        let Some(pid) = file.to_str().and_then(|f| temp_pid(f, name)) else {
            continue;
        };
        if which(pid) && e.file_type().is_ok_and(|t| t.is_file()) && std::fs::remove_file(e.path()).is_ok() {
            n += 1;
        }
    }
    n
}

/// The directory `target` is in (`.` for a bare file name): where its
/// temporary file is made, and so where `voxelize` asks for free room.
pub fn dir_of(target: &Path) -> &Path {
    match target.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A process id that does not exist now: a child that has exited and been reaped.
    fn dead_pid() -> u32 {
        let mut child = std::process::Command::new("true").spawn().unwrap();
        let pid = child.id();
        child.wait().unwrap();
        pid
    }

    #[test]
    fn temp_names_are_recognised_exactly() {
        assert_eq!(temp_pid(".out.svo.123.tmp", "out.svo"), Some(123));
        assert_eq!(temp_pid(".out.svo.level7.123.tmp", "out.svo"), Some(123));
        assert_eq!(temp_pid(".out.svo.123.0123456789abcdef.tmp", "out.svo"), Some(123));
        assert_eq!(temp_pid(".out.svo.level12.9.0123456789abcdef.tmp", "out.svo"), Some(9));
        for other in [
            "out.svo",
            ".out.svo.tmp",
            ".out.svo.x12.tmp",
            ".out.svo.12.345.tmp",
            ".out.svo.level.12.tmp",
            ".other.svo.12.tmp",
            ".out.svo.12.0123456789abcdef",
            ".out.svo.12.0123456789abcdeg.tmp",
        ] {
            assert_eq!(temp_pid(other, "out.svo"), None, "{other}");
        }
    }

    #[test]
    fn created_exclusively_under_unpredictable_names_and_removed_when_dropped() {
        let dir = tempfile::tempdir().unwrap();
        let target = dir.path().join("out.png");
        let (a, _fa) = TempPath::create_beside(&target, None).unwrap();
        let (b, _fb) = TempPath::create_beside(&target, Some("level3")).unwrap();
        assert_ne!(a.path(), b.path());
        let name = |p: &Path| p.file_name().unwrap().to_str().unwrap().to_string();
        assert_eq!(temp_pid(&name(a.path()), "out.png"), Some(std::process::id()));
        assert!(name(b.path()).starts_with(".out.png.level3."), "{}", name(b.path()));
        assert!(registry().contains(&a.path().to_path_buf()));
        let (pa, pb) = (a.path().to_path_buf(), b.path().to_path_buf());
        drop(a);
        drop(b);
        assert!(!pa.exists() && !pb.exists());
        assert!(!registry().contains(&pa));
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);
    }

    #[test]
    fn stale_files_of_dead_processes_go_and_live_ones_stay() {
        let dir = tempfile::tempdir().unwrap();
        let target = dir.path().join("m.svo");
        let dead = dead_pid();
        let stale = [
            format!(".m.svo.{dead}.tmp"),
            format!(".m.svo.level4.{dead}.tmp"),
            format!(".m.svo.{dead}.00000000deadbeef.tmp"),
        ];
        // Our own pid's (a live process), another target's, a directory.
        let kept = [format!(".m.svo.{}.tmp", std::process::id()), format!(".n.svo.{dead}.tmp")];
        for f in stale.iter().chain(&kept) {
            std::fs::write(dir.path().join(f), b"x").unwrap();
        }
        std::fs::create_dir(dir.path().join(format!(".m.svo.level2.{dead}.tmp"))).unwrap();
        let (t, _f) = TempPath::create_beside(&target, None).unwrap();
        for f in &stale {
            assert!(!dir.path().join(f).exists(), "{f} removed");
        }
        for f in &kept {
            assert!(dir.path().join(f).exists(), "{f} kept");
        }
        assert!(dir.path().join(format!(".m.svo.level2.{dead}.tmp")).is_dir());
        drop(t);
    }

    #[cfg(unix)]
    #[test]
    fn a_planted_symlink_is_never_written_through() {
        let dir = tempfile::tempdir().unwrap();
        let victim = dir.path().join("victim");
        std::fs::write(&victim, b"precious").unwrap();
        let planted = dir.path().join(".out.png.1.tmp");
        std::os::unix::fs::symlink(&victim, &planted).unwrap();
        let e = create_exclusive(&planted).unwrap_err();
        assert_eq!(e.kind(), io::ErrorKind::AlreadyExists);
        let dangling = dir.path().join(".out.png.2.tmp");
        std::os::unix::fs::symlink(dir.path().join("nothing"), &dangling).unwrap();
        assert_eq!(create_exclusive(&dangling).unwrap_err().kind(), io::ErrorKind::AlreadyExists);
        assert!(!dir.path().join("nothing").exists());
        assert_eq!(std::fs::read(&victim).unwrap(), b"precious");
        // Names differ in their random part, so the next one cannot be planted.
        let target = dir.path().join("out.png");
        let names: std::collections::HashSet<PathBuf> =
            (0..64).map(|_| TempPath::create_beside(&target, None).unwrap().0.path().to_path_buf()).collect();
        assert_eq!(names.len(), 64);
    }
}
