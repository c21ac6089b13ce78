//! An `.svo` file as given, opened and loaded whole by both whole-file paths
//! (`info`'s read and `render`'s page store) and rendered if accepted.
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    svocast_fuzz::load_whole(&svocast_fuzz::put("f.svo", data));
});
