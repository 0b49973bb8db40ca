//! Arbitrary DBC bytes (read as UTF-8 or Windows-1252, as `--dbc` reads them) through the
//! decoder's constructor (with an empty stand, so the DBC itself is what is tested, and
//! with the repository's stand.toml), then a frame of every accepted message decoded from
//! the same bytes. Invariants: no panic, and a value the sink writes as a JSON number
//! (valid, out of range, unknown multiplexor value) is finite.
#![no_main]

mod alloc_limit;

use std::sync::OnceLock;

use hydrobench_acquire::decode::{DbcEncoding, Decoder, SampleStatus, dbc_text};
use hydrobench_acquire::frame::Frame;
use hydrobench_acquire::stand::StandConfig;
use libfuzzer_sys::fuzz_target;

fn stands() -> &'static [StandConfig; 2] {
    static S: OnceLock<[StandConfig; 2]> = OnceLock::new();
    S.get_or_init(|| {
        [
            StandConfig::from_toml_str("[stand]\nname = \"fuzz\"\n").expect("empty stand"),
            StandConfig::from_toml_str(hydrobench_acquire::STAND_TOML).expect("stand.toml"),
        ]
    })
}

fuzz_target!(|data: &[u8]| {
    // as `--dbc` reads a file: UTF-8, else Windows-1252
    let Ok(text) = dbc_text(data, DbcEncoding::Auto) else {
        return;
    };
    for stand in stands() {
        // With the empty stand (no roles) only the DBC can fail; the roles are checked
        // after the whole DBC, so a DBC rejected there is rejected with the repository's
        // stand.toml as well: stop instead of parsing the same text again.
        let Ok(d) = Decoder::new(&text, stand) else {
            break;
        };
        let payload: Vec<u8> = data.iter().rev().take(64).copied().collect();
        for m in d.messages() {
            for frame in [
                Frame::data(1, 0, m.id, &payload),
                Frame::fd(1, 0, m.id, &payload),
            ] {
                let mut frame = frame;
                frame.extended = m.extended;
                d.decode(&frame, &mut |s| {
                    if s.status == SampleStatus::Valid || s.status.keeps_value() {
                        assert!(
                            s.value.is_finite(),
                            "{}.{}: {} but {}",
                            m.name,
                            d.signal_name(&s),
                            s.status.as_str(),
                            s.value
                        );
                    }
                });
            }
        }
    }
});
