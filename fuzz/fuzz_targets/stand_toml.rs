//! Arbitrary text through the stand.toml loader, then (when accepted) against the
//! repository's DBC. Invariants: no panic; accepted ranges are finite with min < max.
#![no_main]

mod alloc_limit;

use hydrobench_acquire::decode::Decoder;
use hydrobench_acquire::stand::StandConfig;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let Ok(stand) = StandConfig::from_toml_str(text) else {
        return;
    };
    for r in &stand.roles {
        let (lo, hi) = r.valid;
        assert!(lo.is_finite() && hi.is_finite() && lo < hi, "{r:?}");
        assert!(r.to_column.is_finite() && r.to_column > 0.0, "{r:?}");
    }
    let _ = Decoder::new(hydrobench_acquire::STAND_DBC, &stand);
});
