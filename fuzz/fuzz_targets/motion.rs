//! A recorded motion as `sitstand id` and `compare` read it (CSV, or OpenSim
//! storage when the first byte is odd): it reads, or the error names the file;
//! its inverse dynamics are finite or an error.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Some((&kind, rest)) = data.split_first() else {
        return;
    };
    let Ok(text) = std::str::from_utf8(rest) else {
        return;
    };
    let (origin, ext) = if kind % 2 == 1 {
        ("fuzz.mot", Some("mot"))
    } else {
        ("fuzz.csv", Some("csv"))
    };
    if let Err(finding) = sitstand_core::fuzz::motion(text, origin, ext) {
        panic!("{finding}");
    }
});
