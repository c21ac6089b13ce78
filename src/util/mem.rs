//! Process memory figures from /proc (Linux); `None` elsewhere.

/// Peak resident set size (VmHWM) in bytes.
pub fn peak_rss_bytes() -> Option<u64> {
    proc_status_kb("VmHWM:").map(|kb| kb * 1024)
}

/// Current resident set size (VmRSS) in bytes.
pub fn rss_bytes() -> Option<u64> {
    proc_status_kb("VmRSS:").map(|kb| kb * 1024)
}

/// Memory the system could give a process now without swapping
/// (MemAvailable of /proc/meminfo), in bytes.
pub fn available_bytes() -> Option<u64> {
    kb_field("/proc/meminfo", "MemAvailable:").map(|kb| kb * 1024)
}

fn proc_status_kb(field: &str) -> Option<u64> {
    kb_field("/proc/self/status", field)
}

fn kb_field(file: &str, field: &str) -> Option<u64> {
    let s = std::fs::read_to_string(file).ok()?;
    let line = s.lines().find(|l| l.starts_with(field))?;
    line[field.len()..].trim().trim_end_matches("kB").trim().parse().ok()
}

#[cfg(test)]
mod tests {
    #[test]
    fn available_memory_is_some_where_proc_is() {
        if std::path::Path::new("/proc/meminfo").exists() {
            assert!(super::available_bytes().is_some_and(|b| b > 0));
        }
    }

    #[test]
    fn peak_is_at_least_current() {
        if let (Some(p), Some(c)) = (super::peak_rss_bytes(), super::rss_bytes()) {
            assert!(p >= c && c > 0);
        }
    }
}
