//! The reader's paths agree: chunks unpacked ahead or in line, a file read whole or in
//! pieces.

use std::io::Cursor;

use super::assemble::{read, read_file_in_pieces};
use super::*;
use crate::sink::{McapSink, SinkOptions};

/// 2000 PressuresBoom frames 1 ms apart, chunks closed every 20 ms of frame time
/// (100 chunks).
fn recording() -> Result<Vec<u8>> {
    let stand = StandConfig::from_toml_str(hydrobench_can::STAND_TOML)?;
    let decoder = Decoder::new(hydrobench_can::STAND_DBC, &stand)?;
    let opts = SinkOptions {
        flush_ns: 20_000_000,
        ..SinkOptions::default()
    };
    let mut sink = McapSink::new(
        Cursor::new(Vec::new()),
        decoder,
        hydrobench_can::STAND_DBC,
        hydrobench_can::STAND_TOML,
        &Default::default(),
        opts,
    )?;
    sink.add_interface("can0")?;
    for k in 0..2000u64 {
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

fn read_both(bytes: &[u8]) -> (Result<Recording>, Result<Recording>) {
    let with = |ahead| {
        let mut frames = Vec::new();
        read(bytes, ahead, &mut |_, f| frames.push(*f)).map(|mut r| {
            r.frames = frames;
            r
        })
    };
    (with(true), with(false))
}

/// The chunks unpacked on the second thread read exactly as those unpacked in line:
/// intact, cut anywhere, with a flipped byte.
#[test]
fn chunks_unpacked_ahead_read_as_unpacked_in_line() -> Result<()> {
    let bytes = recording()?;
    let (ahead, in_line) = read_both(&bytes);
    let ahead = ahead?;
    assert_eq!(ahead.frames.len(), 2000);
    assert_eq!(ahead.damage, None);
    assert_eq!(Some(&ahead), in_line.as_ref().ok());
    for cut in (0..bytes.len()).step_by(331) {
        let (a, b) = read_both(&bytes[..cut]);
        assert_eq!(format!("{a:?}"), format!("{b:?}"), "cut at byte {cut}");
    }
    for at in (0..bytes.len()).step_by(509) {
        let mut bad = bytes.clone();
        bad[at] ^= 0x5A;
        let (a, b) = read_both(&bad);
        assert_eq!(format!("{a:?}"), format!("{b:?}"), "byte {at} flipped");
    }
    Ok(())
}

/// A file read in pieces (of 1000 bytes here, so that records straddle them) reads as
/// its bytes do: intact, cut anywhere, with a flipped byte, unpacked ahead or in line.
#[test]
fn file_read_in_pieces_reads_as_its_bytes() -> Result<()> {
    let bytes = recording()?;
    let dir = tempfile::tempdir()?;
    let path = dir.path().join("r.mcap");
    let check = |bytes: &[u8], what: &str| -> Result<()> {
        std::fs::write(&path, bytes)?;
        let (whole, _) = read_both(bytes);
        for ahead in [true, false] {
            let mut frames = Vec::new();
            let pieces = read_file_in_pieces(&path, 1000, ahead, &mut |_, f| frames.push(*f)).map(
                |mut r| {
                    r.frames = frames;
                    r
                },
            );
            assert_eq!(
                format!("{whole:?}"),
                format!("{pieces:?}"),
                "{what}, ahead {ahead}"
            );
        }
        Ok(())
    };
    check(&bytes, "intact")?;
    for cut in (0..bytes.len()).step_by(977) {
        check(&bytes[..cut], &format!("cut at byte {cut}"))?;
    }
    for at in (0..bytes.len()).step_by(1361) {
        let mut bad = bytes.clone();
        bad[at] ^= 0x5A;
        check(&bad, &format!("byte {at} flipped"))?;
    }
    Ok(())
}
