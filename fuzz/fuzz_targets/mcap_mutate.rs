//! A valid indexed recording (built once in code) damaged as the input says, so the
//! fuzzer always starts from a real file: the input is a list of 9-byte edits
//! `[op, offset u32 LE, value u32 LE]` (op % 4: 0 cut the file at offset, 1 flip one
//! bit, 2 write a u64 length of `value << 32 | value` at offset, 3 set one byte).
//! Invariants: those of `common::check`, and after cuts only (no other edit), the
//! frames read are a prefix of the original ones: nothing invented, reordered or
//! skipped, and an uncut file reads intact.
#![no_main]

mod alloc_limit;
mod common;

use std::sync::OnceLock;

use hydrobench_acquire::frame::Frame;
use hydrobench_acquire::reader::read_recording;
use libfuzzer_sys::fuzz_target;

fn original() -> &'static (Vec<u8>, Vec<Frame>) {
    static O: OnceLock<(Vec<u8>, Vec<Frame>)> = OnceLock::new();
    O.get_or_init(|| {
        let bytes = common::recording();
        let rec = read_recording(&bytes).expect("fixture reads");
        assert_eq!(rec.damage, None);
        (bytes, rec.frames)
    })
}

fuzz_target!(|data: &[u8]| {
    let (orig, frames) = original();
    let mut bytes = orig.clone();
    let mut only_cuts = true;
    for op in data.chunks_exact(9) {
        if bytes.is_empty() {
            break;
        }
        let at = u32::from_le_bytes([op[1], op[2], op[3], op[4]]) as usize % bytes.len();
        let v = u32::from_le_bytes([op[5], op[6], op[7], op[8]]);
        match op[0] % 4 {
            0 => bytes.truncate(at),
            1 => {
                only_cuts = false;
                bytes[at] ^= 1 << (v % 8);
            }
            2 => {
                only_cuts = false;
                let len = (u64::from(v) << 32 | u64::from(v)).to_le_bytes();
                let end = (at + 8).min(bytes.len());
                bytes[at..end].copy_from_slice(&len[..end - at]);
            }
            _ => {
                only_cuts = false;
                bytes[at] = v as u8;
            }
        }
    }
    let rec = common::check(&bytes);
    if only_cuts {
        let rec = rec.expect("a cut recording is readable");
        assert!(rec.frames.len() <= frames.len());
        assert_eq!(
            rec.frames[..],
            frames[..rec.frames.len()],
            "frames of a cut file are a prefix"
        );
        if bytes.len() == orig.len() {
            assert_eq!(rec.damage, None);
            assert_eq!(rec.frames.len(), frames.len());
        } else {
            assert!(
                rec.damage.is_some(),
                "a cut at byte {} is not reported",
                bytes.len()
            );
        }
    }
});
