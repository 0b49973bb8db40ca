//! Decoding arbitrary payloads of every message of `data/stand.dbc` (built into the
//! acquire crate). The first input byte picks the message (and FD / remote / error kind
//! by its top bits), the second the length, the rest is the payload. Invariants: no
//! panic; every value marked valid is finite and inside the signal's valid range; a
//! known id is always recognised; remote and error frames decode nothing.
#![no_main]

mod alloc_limit;

use std::sync::OnceLock;

use hydrobench_acquire::decode::{Decoder, SampleStatus};
use hydrobench_acquire::frame::{Frame, FrameKind};
use hydrobench_acquire::stand::StandConfig;
use libfuzzer_sys::fuzz_target;

fn decoder() -> &'static Decoder {
    static D: OnceLock<Decoder> = OnceLock::new();
    D.get_or_init(|| {
        let stand = StandConfig::from_toml_str(hydrobench_acquire::STAND_TOML)
            .expect("repository stand.toml parses");
        Decoder::new(hydrobench_acquire::STAND_DBC, &stand).expect("repository DBC parses")
    })
}

fuzz_target!(|data: &[u8]| {
    let d = decoder();
    let [sel, len, payload @ ..] = data else {
        return;
    };
    let messages = d.messages();
    let m = &messages[usize::from(sel & 0x0F) % messages.len()];
    let mut frame = if sel & 0x10 != 0 {
        Frame::fd(1, 0, m.id, payload)
    } else {
        Frame::data(1, 0, m.id, payload)
    };
    frame.extended = m.extended;
    // a declared length may disagree with the bytes present (bytes past it are zero)
    frame.len = frame.len.min(*len);
    let kind = sel >> 5;
    if kind == 6 {
        frame.kind = FrameKind::Remote;
    } else if kind == 7 {
        frame.kind = FrameKind::Error;
    }
    let mut n = 0usize;
    let got = d.decode(&frame, &mut |s| {
        n += 1;
        let sig = &m.signals[usize::from(s.signal)];
        if s.status == SampleStatus::Valid {
            assert!(s.value.is_finite(), "{}: valid but {}", sig.name, s.value);
            if let Some((lo, hi)) = sig.valid {
                let tol = 1e-9 * lo.abs().max(hi.abs()).max(1.0);
                assert!(
                    s.value >= lo - tol && s.value <= hi + tol,
                    "{}: valid but {} outside [{lo}, {hi}]",
                    sig.name,
                    s.value
                );
            }
        }
    });
    match frame.kind {
        FrameKind::Remote | FrameKind::Error => assert!(got.is_none() && n == 0),
        _ => assert!(
            got.is_some(),
            "id 0x{:X} of {} not recognised",
            m.id,
            m.name
        ),
    }
});
