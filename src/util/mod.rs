//! Support code shared by the pipeline stages: Morton codes, atomic file output
//! and its temporary files, defensive input reading, PFM images, timing statistics,
//! a cache prefetch hint.

pub mod atomic;
pub mod files;
pub mod mem;
pub mod morton;
pub mod pfm;
pub mod prefetch;
pub mod stats;
pub mod temp;

/// An error followed by its sources, "a: b: c", as one line for a message
/// (the library's errors keep what caused them as `source()`, not in their text).
pub fn error_chain(e: &(dyn std::error::Error + 'static)) -> String {
    let mut s = e.to_string();
    let mut source = e.source();
    while let Some(c) = source {
        s.push_str(": ");
        s.push_str(&c.to_string());
        source = c.source();
    }
    s
}

/// A count with its noun, singular for one: "1 thread", "2 threads".
pub fn plural(n: usize, noun: &str) -> String {
    format!("{n} {noun}{}", if n == 1 { "" } else { "s" })
}

#[cfg(test)]
mod tests {
    #[test]
    fn plural_is_singular_for_one() {
        assert_eq!(super::plural(1, "thread"), "1 thread");
        assert_eq!(super::plural(0, "frame"), "0 frames");
        assert_eq!(super::plural(2, "frame"), "2 frames");
    }
}
