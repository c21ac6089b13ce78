//! The viewer's `--script` language: any text parses to commands or to an
//! error naming its line.
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let text = String::from_utf8_lossy(data);
    match svocast::viewer::script::parse(&text) {
        Ok(cmds) => assert!(cmds.len() <= text.lines().count()),
        Err(e) => {
            let s = e.to_string();
            assert!(s.starts_with("line "), "{s}");
        }
    }
});
