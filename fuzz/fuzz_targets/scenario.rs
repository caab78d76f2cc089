//! A scenario file: it loads, or it is refused with `fuzz.toml:line: field: what`.
//! Load and validation only: a solve, even capped, takes libFuzzer from thousands
//! of executions a second to one; the seeded mutation test
//! (crates/sitstand-core/tests/fuzz_scenarios.rs) solves what is cheap.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    // scenario files are read as UTF-8 text; other bytes are refused before TOML
    let Ok(src) = std::str::from_utf8(data) else {
        return;
    };
    if let Err(finding) = sitstand_core::fuzz::scenario(src, false) {
        panic!("{finding}");
    }
});
