//! The analyse crate's MCAP loading path: arbitrary bytes (seeds: the mcap_read seeds)
//! through the acquire reader, then `recording_to_trace` (decode with the recording's
//! own DBC and stand.toml, zero-order hold onto the piston-pressure time base).
//! Invariants: no panic; a loaded trace has one value per time in every column and
//! non-decreasing times. Off by default (polars): `FUZZ_ANALYSE=1 fuzz/run analyse_load`.
#![no_main]

mod alloc_limit;

use hydrobench_acquire::reader::read_recording;
use hydrobench_analyse::load::{LoadOptions, recording_to_trace};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(rec) = read_recording(data) else {
        return;
    };
    let Ok(run) = recording_to_trace(&rec, &LoadOptions::default()) else {
        return;
    };
    let t = run.trace.t_s();
    assert!(t.windows(2).all(|w| w[0] <= w[1]), "times go back");
    for (name, column) in run.trace.columns() {
        assert_eq!(column.len(), t.len(), "column {name}");
    }
});
