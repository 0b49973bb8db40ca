//! Arbitrary text through the model's parameter-file loader. Invariants: no panic; an
//! accepted file has every value finite and inside its [min, max].
#![no_main]

mod alloc_limit;

use hydrobench_model::params::Params;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let Ok(params) = Params::from_toml_str(text) else {
        return;
    };
    for (key, e) in params.entries() {
        assert!(e.value.is_finite(), "{key} = {}", e.value);
        assert!(e.min <= e.value && e.value <= e.max, "{key}: {e:?}");
        assert_eq!(params.get(key), Some(e.value), "{key}");
    }
});
