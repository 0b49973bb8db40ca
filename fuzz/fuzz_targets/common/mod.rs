//! A small valid recording built in code, shared by the MCAP targets.
#![allow(dead_code)] // each target uses a part

use std::cell::RefCell;
use std::collections::HashSet;
use std::io::Cursor;

use hydrobench_acquire::decode::Decoder;
use hydrobench_acquire::frame::{Frame, FrameKind};
use hydrobench_acquire::reader::{Recording, read_recording};
use hydrobench_acquire::recover::recover;
use hydrobench_acquire::sink::{McapSink, SinkOptions};
use hydrobench_acquire::stand::StandConfig;

/// 48 frames on two interfaces, 1 ms apart (pressures, angle, an FD, a remote and an
/// error frame, an unknown id), a drop report, chunks closed every 10 ms of frame
/// time: five chunks, then the summary. (It had 120 frames and a dozen chunks: every
/// record kind and the chunk-to-chunk path are the same with five, at 40 % of the
/// bytes to scan, write and read back per execution.)
pub fn recording() -> Vec<u8> {
    let stand = StandConfig::from_toml_str(hydrobench_acquire::STAND_TOML).expect("stand.toml");
    let decoder = Decoder::new(hydrobench_acquire::STAND_DBC, &stand).expect("stand.dbc");
    let opts = SinkOptions {
        flush_ns: 10_000_000,
        ..SinkOptions::default()
    };
    let mut sink = McapSink::new(
        Cursor::new(Vec::new()),
        decoder,
        hydrobench_acquire::STAND_DBC,
        hydrobench_acquire::STAND_TOML,
        &[("operator".to_owned(), "fuzz".to_owned())].into(),
        opts,
    )
    .expect("sink");
    sink.add_interface("can0").expect("can0");
    sink.add_interface("can1").expect("can1");
    for k in 0..48u64 {
        let t = 1_700_000_000_000_000_000 + k * 1_000_000;
        let raw = (k * 331 % 40_000) as u16;
        let frame = match k % 6 {
            0 => Frame::data(
                t,
                0,
                0x101,
                &[raw as u8, (raw >> 8) as u8, 0x10, 0x27, 3, 0, 0, 0],
            ),
            1 => Frame::data(
                t,
                1,
                0x102,
                &[(raw >> 8) as u8, raw as u8, 0x4E, 0x20, 7, 0, 0, 0],
            ),
            2 => Frame::data(t, 0, 0x120, &[0x46, 0x50, 0, 0]),
            3 => Frame::fd(t, 1, 0x333, &[0xAB; 12]),
            4 => {
                let mut f = Frame::data(t, 0, 0x123, &[]);
                f.kind = FrameKind::Remote;
                f.len = 8;
                f
            }
            _ => {
                let mut f = Frame::data(t, 0, 0x40, &[0; 8]);
                f.kind = FrameKind::Error;
                f.extended = false;
                f
            }
        };
        sink.write_frame(&frame).expect("frame");
        if k == 24 {
            sink.write_drop(t, 0, 3, 3).expect("drop");
        }
    }
    sink.finish().expect("finish").into_inner()
}

/// Whether `rec`'s stand files are new to this process. `Recording::decoder` is a pure
/// function of the two attachments, and parsing the DBC was 38 % of an mcap_mutate
/// execution (perf, docs/fuzzing.md) although most inputs carry the same files: it runs
/// once per distinct pair (the dbc_text and stand_toml targets fuzz the parsers
/// themselves). The set is emptied when it reaches 256 pairs.
fn first_time(rec: &Recording) -> bool {
    thread_local! {
        static SEEN: RefCell<HashSet<[Option<Vec<u8>>; 2]>> = RefCell::new(HashSet::new());
    }
    let key = ["stand.dbc", "stand.toml"].map(|n| rec.attachment(n).map(|a| a.data.clone()));
    SEEN.with_borrow_mut(|seen| {
        if seen.len() >= 256 {
            seen.clear();
        }
        seen.insert(key)
    })
}

/// The invariants every MCAP input must keep: reading never panics; when it reads,
/// the embedded stand files go through the decoder without panicking; `recover` either
/// fails with an error or writes a file that reads back intact with exactly the
/// messages it says it copied. Returns the recording read, if any.
pub fn check(bytes: &[u8]) -> Option<Recording> {
    let rec = read_recording(bytes).ok();
    if let Some(r) = &rec {
        if first_time(r) {
            let _ = r.decoder();
        }
        assert!(r.frames.windows(2).all(|w| w[0].t_ns <= w[1].t_ns));
    }
    if let Ok((report, out)) = recover(bytes, Cursor::new(Vec::new())) {
        // Structurally valid and indexed for the official reader; channel and message
        // contents are copied as they were (a bad raw frame, or a raw channel without its
        // interface index, stays bad and is reported as such).
        let fixed = out.into_inner();
        let summary = mcap::Summary::read(&fixed)
            .expect("the recovered file's summary reads")
            .expect("the recovered file has a summary");
        let stats = summary.stats.expect("the recovered file has statistics");
        assert_eq!(stats.message_count, report.messages);
        let streamed = mcap::MessageStream::new(&fixed)
            .expect("the recovered file streams")
            .map(|m| m.map(|_| ()))
            .collect::<Result<Vec<()>, _>>()
            .expect("every recovered message reads");
        assert_eq!(streamed.len() as u64, report.messages);
        let again = read_recording(&fixed).expect("a recovered file is readable");
        assert_eq!(again.message_count, report.messages);
        if let Some(d) = &again.damage {
            assert!(
                d.structure.is_none(),
                "the recovered file has structural damage: {d}"
            );
        }
    }
    rec
}
