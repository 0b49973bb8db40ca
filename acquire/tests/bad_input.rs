//! Bad input gives a clear error and keeps what was already written.

mod common;

use std::io::{self, Cursor, Seek, SeekFrom, Write};
use std::sync::{Arc, Mutex};

use hydrobench_acquire::decode::Decoder;
use hydrobench_acquire::frame::Frame;
use hydrobench_acquire::reader::{Recording, read_recording};
use hydrobench_acquire::sink::{McapSink, SinkOptions};
use hydrobench_acquire::stand::StandConfig;

type TestResult = Result<(), Box<dyn std::error::Error>>;

fn stderr(o: &std::process::Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

#[test]
fn malformed_line_names_its_number_and_keeps_the_frames_before() -> TestResult {
    let dir = tempfile::tempdir()?;
    let log = dir.path().join("bad.log");
    std::fs::write(
        &log,
        "(1700000000.000000) can0 101#3930F401070F0000\n(1700000000.001000) can0 101#3930F401070F0000\n(1700000000.002000) can0 1G1#00\n(1700000000.003000) can0 101#00\n",
    )?;
    let out = dir.path().join("run.mcap");
    let o = common::bin()
        .arg("import")
        .arg(&log)
        .arg("--out")
        .arg(&out)
        .output()?;
    assert!(!o.status.success());
    assert!(
        stderr(&o).contains("candump line 3, column 27"),
        "{}",
        stderr(&o)
    );
    let rec = Recording::open(&out)?;
    assert_eq!(rec.damage, None, "the file is finished properly");
    assert_eq!(rec.frames.len(), 2);
    // with --skip-bad the line is counted and the rest imported
    let o = common::bin()
        .arg("import")
        .arg(&log)
        .arg("--out")
        .arg(&out)
        .arg("--skip-bad")
        .output()?;
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stderr(&o).contains("skipped line 3"), "{}", stderr(&o));
    let rec = Recording::open(&out)?;
    assert_eq!(rec.frames.len(), 3);
    assert_eq!(rec.metadata["acquisition"]["bad_lines_skipped"], "1");
    Ok(())
}

#[test]
fn unknown_interface_and_missing_can_support_are_explained() -> TestResult {
    let dir = tempfile::tempdir()?;
    let out = dir.path().join("r.mcap");
    let o = common::bin()
        .args(["record", "--iface", "nosuchcan0", "--out"])
        .arg(&out)
        .output()?;
    assert!(!o.status.success());
    assert!(
        stderr(&o).contains("unknown interface nosuchcan0"),
        "{}",
        stderr(&o)
    );
    // `lo` exists but is no CAN interface (and this kernel has no AF_CAN at all)
    let o = common::bin()
        .args(["record", "--iface", "lo", "--out"])
        .arg(&out)
        .output()?;
    assert!(!o.status.success());
    let e = stderr(&o);
    assert!(e.contains("can-raw") && e.contains("vcan"), "{e}");
    Ok(())
}

#[test]
fn bad_dbc_and_missing_file_are_clear_errors() -> TestResult {
    let dir = tempfile::tempdir()?;
    let log = dir.path().join("in.log");
    std::fs::write(&log, common::every_kind_log())?;
    let dbc = dir.path().join("bad.dbc");
    std::fs::write(&dbc, "BO_ 257 Broken 8 X\n")?;
    let out = dir.path().join("r.mcap");
    let o = common::bin()
        .arg("import")
        .arg(&log)
        .arg("--out")
        .arg(&out)
        .arg("--dbc")
        .arg(&dbc)
        .output()?;
    assert!(!o.status.success());
    assert!(
        stderr(&o).contains("bad.dbc") && stderr(&o).contains("DBC:"),
        "{}",
        stderr(&o)
    );
    let o = common::bin()
        .arg("import")
        .arg(dir.path().join("missing.log"))
        .arg("--out")
        .arg(&out)
        .output()?;
    assert!(!o.status.success());
    assert!(
        stderr(&o).contains("missing.log") && stderr(&o).contains("No such file"),
        "{}",
        stderr(&o)
    );
    let o = common::bin()
        .arg("info")
        .arg(dir.path().join("missing.mcap"))
        .output()?;
    assert!(stderr(&o).contains("missing.mcap"), "{}", stderr(&o));
    Ok(())
}

#[test]
fn disk_full_is_an_error_not_a_panic() -> TestResult {
    let dir = tempfile::tempdir()?;
    let log = dir.path().join("in.log");
    std::fs::write(&log, common::every_kind_log().repeat(20))?;
    let o = common::bin()
        .arg("import")
        .arg(&log)
        .args(["--out", "/dev/full"])
        .output()?;
    assert!(!o.status.success());
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("No space left on device"),
        "{}",
        stderr(&o)
    );
    assert!(!stderr(&o).contains("panicked"), "{}", stderr(&o));
    Ok(())
}

/// A Write + Seek over a shared buffer that fails with ENOSPC past `limit` bytes.
struct Full {
    buf: Arc<Mutex<Cursor<Vec<u8>>>>,
    limit: u64,
}

impl Write for Full {
    fn write(&mut self, data: &[u8]) -> io::Result<usize> {
        let mut b = self.buf.lock().map_err(|_| io::Error::other("poisoned"))?;
        if b.position() + data.len() as u64 > self.limit {
            return Err(io::Error::from_raw_os_error(28));
        }
        b.write(data)
    }
    fn flush(&mut self) -> io::Result<()> {
        Ok(())
    }
}

impl Seek for Full {
    fn seek(&mut self, pos: SeekFrom) -> io::Result<u64> {
        self.buf
            .lock()
            .map_err(|_| io::Error::other("poisoned"))?
            .seek(pos)
    }
}

#[test]
fn disk_full_keeps_the_chunks_already_written() -> TestResult {
    let stand = StandConfig::from_toml_str(hydrobench_acquire::STAND_TOML)?;
    let decoder = Decoder::new(hydrobench_acquire::STAND_DBC, &stand)?;
    let buf = Arc::new(Mutex::new(Cursor::new(Vec::new())));
    let w = Full {
        buf: Arc::clone(&buf),
        limit: 20_000,
    };
    let opts = SinkOptions {
        flush_ns: 10_000_000,
        ..SinkOptions::default()
    };
    let mut sink = McapSink::new(
        w,
        decoder,
        hydrobench_acquire::STAND_DBC,
        hydrobench_acquire::STAND_TOML,
        &Default::default(),
        opts,
    )?;
    sink.add_interface("can0")?;
    let mut written = 0u64;
    let mut error = None;
    for k in 0..100_000u64 {
        let raw = (k % 40_000) as u16;
        match sink.write_frame(&Frame::data(
            k * 1_000_000,
            0,
            0x101,
            &[raw as u8, (raw >> 8) as u8, k as u8, 0, 0, 0, 0, 0],
        )) {
            Ok(()) => written += 1,
            Err(e) => {
                error = Some(e.to_string());
                break;
            }
        }
    }
    let error = error.ok_or("the disk never filled")?;
    assert!(error.contains("No space left"), "{error}");
    drop(sink);
    let bytes = buf.lock().map_err(|_| "poisoned")?.get_ref().clone();
    let rec = read_recording(&bytes)?;
    assert!(rec.damage.is_some());
    // every closed chunk (10 ms of frames each) survived: all but at most the last ones
    assert!(rec.frames.len() > 100, "{} frames kept", rec.frames.len());
    assert!(rec.frames.len() as u64 <= written);
    assert_eq!(
        rec.frames[..],
        (0..rec.frames.len() as u64)
            .map(|k| {
                let raw = (k % 40_000) as u16;
                Frame::data(
                    k * 1_000_000,
                    0,
                    0x101,
                    &[raw as u8, (raw >> 8) as u8, k as u8, 0, 0, 0, 0, 0],
                )
            })
            .collect::<Vec<_>>()[..]
    );
    Ok(())
}
