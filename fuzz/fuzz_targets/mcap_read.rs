//! `read_recording` and `recover` on arbitrary bytes (seeds: small recordings, intact
//! and cut). Invariants in `common::check`.
#![no_main]

mod alloc_limit;
mod common;

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    common::check(data);
});
