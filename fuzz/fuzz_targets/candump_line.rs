//! The candump line parser on arbitrary bytes. Invariants: no panic; what it accepts,
//! the writer writes back byte-identically (plus the newline), and the written line
//! parses to the same value.
#![no_main]

mod alloc_limit;

use hydrobench_acquire::candump::{parse_line, write_line};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(line) = parse_line(data) else {
        return;
    };
    let mut out = Vec::with_capacity(data.len() + 1);
    write_line(&mut out, &line);
    assert_eq!(
        out.strip_suffix(b"\n"),
        Some(data),
        "accepted line is not written back identically"
    );
    let again = parse_line(data).expect("a written line parses");
    assert_eq!(again, line);
});
