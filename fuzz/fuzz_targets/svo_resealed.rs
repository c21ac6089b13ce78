//! An `.svo` file with every checksum recomputed first
//! (`svocast::store::file::reseal`), so that mutations reach past the CRCs to
//! the structural checks, then loaded whole and rendered as `svo_open` does.
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let mut b = data.to_vec();
    svocast::store::file::reseal(&mut b);
    svocast_fuzz::load_whole(&svocast_fuzz::put("r.svo", &b));
});
