//! Unfinished files: a cut at any byte yields every closed chunk's messages, and
//! `recover` turns the rest into a valid indexed file.

mod common;

use std::io::Cursor;

use common::SinkFixture;
use hydrobench_acquire::frame::Frame;
use hydrobench_acquire::reader::read_recording;
use hydrobench_acquire::recover::recover;

type TestResult = Result<(), Box<dyn std::error::Error>>;

/// 300 PressuresBoom frames 1 ms apart, chunks closed every 20 ms of frame time.
fn recording() -> Result<Vec<u8>, Box<dyn std::error::Error>> {
    let mut sink = SinkFixture::new()
        .with_flush_ns(20_000_000)
        .with_interface("can0")
        .build()?;
    for k in 0..300u64 {
        let raw = (k * 37 % 40_000) as u16;
        sink.write_frame(&Frame::data(
            1_000_000_000 + k * 1_000_000,
            0,
            0x101,
            &[raw as u8, (raw >> 8) as u8, 0, 0, 0, 0, 0, 0],
        ))?;
    }
    Ok(sink.finish()?.into_inner())
}

#[test]
fn truncated_chunk_is_recovered() -> TestResult {
    let bytes = recording()?;
    // The official mcap crate's view of the intact file: where each chunk ends and how
    // many messages it holds.
    let summary = mcap::Summary::read(&bytes)?.ok_or("intact file has a summary")?;
    let mut chunks = Vec::new();
    for ci in &summary.chunk_indexes {
        let n = summary.stream_chunk(&bytes, ci)?.count() as u64;
        chunks.push((ci.chunk_start_offset + ci.chunk_length, n));
    }
    assert!(chunks.len() >= 10, "{} chunks", chunks.len());
    let full = read_recording(&bytes)?;
    assert_eq!(full.damage, None);
    assert_eq!(full.frames.len(), 300);
    for cut in (8..bytes.len()).step_by(97).chain([bytes.len() - 1]) {
        let rec = read_recording(&bytes[..cut])?;
        let closed: u64 = chunks
            .iter()
            .filter(|(end, _)| *end as usize <= cut)
            .map(|(_, n)| n)
            .sum();
        assert_eq!(rec.message_count, closed, "cut at {cut}");
        assert!(rec.damage.is_some(), "cut at {cut} not reported");
        // raw frames are a prefix of the full recording's
        assert_eq!(
            rec.frames[..],
            full.frames[..rec.frames.len()],
            "cut at {cut}"
        );
        if cut as u64 >= summary.chunk_indexes[0].chunk_start_offset {
            assert_eq!(
                rec.attachments.len(),
                2,
                "attachments come before the first chunk"
            );
            assert!(rec.metadata.contains_key("run"), "run metadata comes first");
        }
    }
    // Recover a file cut in the middle of a chunk.
    let cut = (chunks[4].0 + chunks[5].0) as usize / 2;
    let cut_rec = read_recording(&bytes[..cut])?;
    let damage = cut_rec.damage.clone().ok_or("damaged")?.to_string();
    assert!(damage.contains("chunk"), "{damage}");
    let (report, out) = recover(&bytes[..cut], Cursor::new(Vec::new()))?;
    let fixed = out.into_inner();
    assert_eq!(report.messages, cut_rec.message_count);
    // valid and indexed for the official reader (strict: needs the summary and end magic)
    let n = mcap::MessageStream::new(&fixed)?
        .collect::<Result<Vec<_>, _>>()?
        .len() as u64;
    assert_eq!(n, cut_rec.message_count);
    assert!(mcap::Summary::read(&fixed)?.is_some_and(|s| !s.chunk_indexes.is_empty()));
    let again = read_recording(&fixed)?;
    assert_eq!(again.damage, None);
    assert_eq!(again.frames, cut_rec.frames);
    assert_eq!(again.metadata["recovery"]["damage"], damage);
    assert_eq!(again.metadata["run"], full.metadata["run"]);
    again.decoder()?;
    Ok(())
}

#[test]
fn garbage_is_not_an_mcap_file() {
    let e = read_recording(b"(1.000000) can0 123#00\n").expect_err("not MCAP");
    assert!(e.to_string().contains("not an MCAP file"), "{e}");
}

#[test]
fn corrupted_bytes_never_panic() -> TestResult {
    let bytes = recording()?;
    // a fixed linear congruential sequence of positions and values (no rand crate)
    let mut x: u64 = 0x2545_F491_4F6C_DD1D;
    for _ in 0..300 {
        x = x
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        let mut bad = bytes.clone();
        let at = (x >> 33) as usize % bad.len();
        bad[at] ^= (x >> 8) as u8 | 1;
        // Ok with damage, Ok (a byte the reader does not check), or a clear error: never a panic
        if let Ok(rec) = read_recording(&bad) {
            assert!(rec.frames.len() <= 300);
        }
    }
    Ok(())
}
