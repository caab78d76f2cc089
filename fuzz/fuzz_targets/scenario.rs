//! A scenario file: it loads, or it is refused with `fuzz.toml:line: field: what`;
//! what loads and is cheap to solve succeeds with finite numbers or says it did not.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    // scenario files are read as UTF-8 text; other bytes are refused before TOML
    let Ok(src) = std::str::from_utf8(data) else {
        return;
    };
    if let Err(finding) = sitstand_core::io::fuzz::scenario(src, true) {
        panic!("{finding}");
    }
});
