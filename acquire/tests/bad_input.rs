//! Bad input gives a clear error and keeps what was already written.
//!
//! One file of over 700 lines on purpose: it is the catalogue that docs/bad-input.md
//! names for its **A** rows (one test per row, run as `--test bad_input`).

mod common;

use std::io::{self, Cursor, Seek, SeekFrom, Write};
use std::sync::{Arc, Mutex};

use common::SinkFixture;
use hydrobench_acquire::decode::Decoder;
use hydrobench_acquire::frame::Frame;
use hydrobench_acquire::reader::{Recording, read_recording};
use hydrobench_acquire::stand::StandConfig;
use mcap::records::op;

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
        .arg("--force")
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
    let buf = Arc::new(Mutex::new(Cursor::new(Vec::new())));
    let w = Full {
        buf: Arc::clone(&buf),
        limit: 20_000,
    };
    let mut sink = SinkFixture::new()
        .with_flush_ns(10_000_000)
        .with_interface("can0")
        .build_on(w)?;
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

// ---------------------------------------------------------------------------------
// The bad-input catalogue (docs/bad-input.md): one test per row, each asserting the
// exit code and that the message names the file and the place (line, column, byte
// offset, key).

/// Runs `hydrobench-acquire args...` in `dir`; returns (exit code, stderr + stdout).
fn run_in(
    dir: &std::path::Path,
    args: &[&str],
) -> Result<(i32, String), Box<dyn std::error::Error>> {
    let o = common::bin().current_dir(dir).args(args).output()?;
    let text = format!("{}{}", stderr(&o), String::from_utf8_lossy(&o.stdout));
    assert!(!text.contains("panicked"), "{args:?} panicked: {text}");
    Ok((o.status.code().ok_or("killed by a signal")?, text))
}

/// Asserts exit `code` and that every `needle` is in the message.
fn expect(got: (i32, String), code: i32, needles: &[&str]) {
    let (c, text) = got;
    assert_eq!(c, code, "exit code; message: {text}");
    for n in needles {
        assert!(text.contains(n), "message lacks {n:?}: {text}");
    }
}

/// A temporary folder holding `small.log` (two good frames) and `run.mcap` imported
/// from it (intact, indexed).
fn workdir() -> Result<tempfile::TempDir, Box<dyn std::error::Error>> {
    let dir = tempfile::tempdir()?;
    std::fs::write(
        dir.path().join("small.log"),
        "(1700000000.000000) can0 101#3930F401070F0000\n(1700000000.001000) can0 102#4E207B0C0A000000\n",
    )?;
    let (code, text) = run_in(dir.path(), &["import", "small.log", "--out", "run.mcap"])?;
    assert_eq!(code, 0, "{text}");
    Ok(dir)
}

fn import_with_line(line: &str) -> Result<(i32, String), Box<dyn std::error::Error>> {
    let dir = workdir()?;
    std::fs::write(
        dir.path().join("bad.log"),
        format!("(1700000000.000000) can0 101#3930F401070F0000\n{line}\n"),
    )?;
    run_in(dir.path(), &["import", "bad.log", "--out", "out.mcap"])
}

macro_rules! bad_line {
    ($name:ident, $line:expr, $place:expr, $what:expr) => {
        #[test]
        fn $name() -> TestResult {
            let got = import_with_line($line)?;
            expect(
                got,
                2,
                &[
                    "importing bad.log",
                    "1 frames before the error are kept in out.mcap",
                    $place,
                    $what,
                ],
            );
            Ok(())
        }
    };
}

bad_line!(
    candump_line_without_parenthesis,
    "garbage",
    "candump line 2, column 1",
    "expected '(' or DROPCOUNT, found 'g'"
);
bad_line!(
    candump_timestamp_with_7_decimals,
    "(1700000000.0000001) can0 123#00",
    "candump line 2, column 13",
    "expected 6 or 9 decimals, found 7"
);
bad_line!(
    candump_id_with_non_hex_digit,
    "(1700000000.000000) can0 1G1#00",
    "candump line 2, column 27",
    "expected uppercase hex id digits then '#', found 'G'"
);
bad_line!(
    candump_id_with_4_digits,
    "(1700000000.000000) can0 1234#00",
    "candump line 2, column 26",
    "expected 3 or 8 hex id digits, found 4"
);
bad_line!(
    candump_11_bit_id_above_7ff,
    "(1700000000.000000) can0 800#00",
    "candump line 2, column 26",
    "11-bit id 0x800 exceeds 0x7FF"
);
bad_line!(
    candump_lowercase_hex_payload,
    "(1700000000.000000) can0 123#aa",
    "candump line 2, column 30",
    "expected end of line, found 'a'"
);
bad_line!(
    candump_odd_number_of_hex_digits,
    "(1700000000.000000) can0 123#0",
    "candump line 2, column 31",
    "expected second hex digit of byte 0, found end of line"
);
bad_line!(
    candump_classic_frame_over_8_bytes,
    "(1700000000.000000) can0 123#001122334455667788",
    "candump line 2, column 46",
    "more than 8 data bytes"
);
bad_line!(
    candump_fd_frame_over_64_bytes,
    &format!("(1700000000.000000) can0 123##0{}", "AA".repeat(65)),
    "candump line 2, column 160",
    "more than 64 data bytes"
);
bad_line!(
    candump_fd_flags_with_unknown_bits,
    "(1700000000.000000) can0 123##8AA",
    "candump line 2, column 31",
    "CAN FD flags 0x8 has unknown bits"
);
bad_line!(
    candump_remote_length_above_8,
    "(1700000000.000000) can0 123#R9",
    "candump line 2, column 31",
    "expected remote length 1..8, found '9'"
);

#[test]
fn import_of_a_folder_names_it() -> TestResult {
    let dir = workdir()?;
    std::fs::create_dir(dir.path().join("logs"))?;
    let got = run_in(dir.path(), &["import", "logs", "--out", "out.mcap"])?;
    expect(
        got,
        2,
        &["importing logs", "candump line 1", "Is a directory"],
    );
    Ok(())
}

#[test]
fn import_of_an_empty_log_writes_an_empty_recording() -> TestResult {
    let dir = workdir()?;
    std::fs::write(dir.path().join("empty.log"), "")?;
    let got = run_in(dir.path(), &["import", "empty.log", "--out", "out.mcap"])?;
    expect(got, 0, &["wrote out.mcap: 0 frames"]);
    let rec = Recording::open(dir.path().join("out.mcap"))?;
    assert_eq!((rec.damage, rec.frames.len()), (None, 0));
    Ok(())
}

/// Runs `info`, `export` and `recover` on `name`, expecting `code` and `needles` each.
fn readers(dir: &std::path::Path, name: &str, code: i32, needles: &[&str]) -> TestResult {
    for args in [
        vec!["info", name],
        vec!["export", name, "--candump", "out.log"],
        vec!["recover", name, "--out", "fixed.mcap"],
    ] {
        let got = run_in(dir, &args)?;
        let (c, text) = &got;
        assert_eq!(*c, code, "{args:?}: {text}");
        for n in needles {
            assert!(text.contains(n), "{args:?}: message lacks {n:?}: {text}");
        }
    }
    Ok(())
}

#[test]
fn reading_a_missing_recording_names_it() -> TestResult {
    let dir = workdir()?;
    readers(
        dir.path(),
        "nothere.mcap",
        2,
        &["nothere.mcap", "No such file or directory"],
    )
}

#[test]
fn reading_a_folder_as_recording_names_it() -> TestResult {
    let dir = workdir()?;
    std::fs::create_dir(dir.path().join("rec.mcap"))?;
    readers(dir.path(), "rec.mcap", 2, &["rec.mcap", "Is a directory"])
}

#[test]
fn an_empty_file_reads_as_a_cut_recording() -> TestResult {
    let dir = workdir()?;
    std::fs::write(dir.path().join("empty.mcap"), "")?;
    readers(
        dir.path(),
        "empty.mcap",
        0,
        &["file ends at byte 0 inside the MCAP magic"],
    )
}

#[test]
fn a_png_given_as_mcap_is_rejected_with_its_name() -> TestResult {
    let dir = workdir()?;
    let png = b"\x89PNG\r\n\x1a\n\0\0\0\rIHDR\0\0\0\x01\0\0\0\x01\x08\x06\0\0\0";
    std::fs::write(dir.path().join("photo.png"), png)?;
    readers(
        dir.path(),
        "photo.png",
        2,
        &[
            "photo.png",
            "not an MCAP file: starts with [89, 50, 4E, 47, 0D, 0A, 1A, 0A], expected [89, 4D, 43, 41, 50, 30, 0D, 0A]",
        ],
    )
}

#[test]
fn a_candump_log_given_as_mcap_is_rejected_with_its_name() -> TestResult {
    let dir = workdir()?;
    readers(
        dir.path(),
        "small.log",
        2,
        &["small.log", "not an MCAP file"],
    )
}

#[test]
fn a_truncated_recording_yields_its_closed_chunks_and_says_where_it_ends() -> TestResult {
    let dir = workdir()?;
    let bytes = std::fs::read(dir.path().join("run.mcap"))?;
    // The summary starts after the data end record; cutting 100 bytes before the end
    // leaves every chunk and cuts the summary.
    let cut = bytes.len() - 100;
    std::fs::write(dir.path().join("cut.mcap"), &bytes[..cut])?;
    readers(dir.path(), "cut.mcap", 0, &["cut.mcap"])?;
    let (_, info) = run_in(dir.path(), &["info", "cut.mcap"])?;
    assert!(info.contains("DAMAGED"), "{info}");
    assert!(info.contains("2 frames"), "{info}");
    // cut inside the data section: the message says at which byte the file ends
    let rec = read_recording(&bytes[..bytes.len() / 2])?;
    let damage = rec.damage.ok_or("a cut file reads as intact")?.to_string();
    assert!(damage.contains("byte"), "{damage}");
    Ok(())
}

#[test]
fn a_bit_flip_in_a_chunk_is_reported_with_the_chunk_offset() -> TestResult {
    let dir = workdir()?;
    let mut bytes = std::fs::read(dir.path().join("run.mcap"))?;
    let summary = mcap::Summary::read(&bytes)?.ok_or("no summary")?;
    let ci = summary.chunk_indexes.first().ok_or("no chunk")?;
    // flip a bit in the middle of the first chunk's compressed records
    let at = (ci.chunk_start_offset + ci.chunk_length - 20) as usize;
    bytes[at] ^= 0x10;
    std::fs::write(dir.path().join("flip.mcap"), &bytes)?;
    let chunk_at = format!("chunk at byte {}", ci.chunk_start_offset);
    readers(
        dir.path(),
        "flip.mcap",
        2,
        &[
            "no message of flip.mcap could be read",
            &chunk_at,
            "corrupt",
        ],
    )
}

#[test]
fn a_foreign_mcap_without_can_channels_says_it_has_no_frames() -> TestResult {
    let dir = workdir()?;
    let mut w = mcap::WriteOptions::new().create(std::io::BufWriter::new(
        std::fs::File::create(dir.path().join("camera.mcap"))?,
    ))?;
    let ch = w.add_channel(0, "/camera/image", "cdr", &Default::default())?;
    w.write_to_known_channel(
        &mcap::records::MessageHeader {
            channel_id: ch,
            sequence: 1,
            log_time: 5,
            publish_time: 5,
        },
        b"not a frame",
    )?;
    w.finish()?;
    drop(w);
    let got = run_in(dir.path(), &["info", "camera.mcap"])?;
    expect(
        got,
        0,
        &["camera.mcap: 1 messages, 0 frames", "/camera/image"],
    );
    let got = run_in(
        dir.path(),
        &["export", "camera.mcap", "--candump", "out.log"],
    )?;
    expect(got, 0, &["0 frames"]);
    Ok(())
}

/// fuzz/mcap_mutate found a file whose `/can/can1` channel record had its `iface_index`
/// value overwritten: the reader refused the whole recording, and `recover` copied the
/// channel as it was into a file that nothing could read either.
#[test]
fn raw_channel_with_a_damaged_interface_index_leaves_the_other_channels_readable() -> TestResult {
    use hydrobench_acquire::sink::{RAW_ENCODING, RAW_SCHEMA_NAME, encode_raw};
    let dir = workdir()?;
    let path = dir.path().join("chan.mcap");
    let mut w =
        mcap::WriteOptions::new().create(std::io::BufWriter::new(std::fs::File::create(&path)?))?;
    let schema = w.add_schema(RAW_SCHEMA_NAME, "", b"")?;
    let mut frames = Vec::new();
    for (iface, index) in [("can0", "0"), ("can1", "\0")] {
        let meta = [
            ("iface".to_owned(), iface.to_owned()),
            ("iface_index".to_owned(), index.to_owned()),
        ];
        let ch = w.add_channel(schema, &format!("/can/{iface}"), RAW_ENCODING, &meta.into())?;
        let frame = Frame::data(1_000 + u64::from(ch), 0, 0x101, &[1, 2]);
        let mut data = Vec::new();
        encode_raw(&frame, &mut data);
        let header = mcap::records::MessageHeader {
            channel_id: ch,
            sequence: 1,
            log_time: frame.t_ns,
            publish_time: frame.t_ns,
        };
        w.write_to_known_channel(&header, &data)?;
        frames.push(frame);
    }
    w.finish()?;
    drop(w);

    let rec = Recording::open(&path)?;
    assert_eq!(rec.frames, frames[..1], "the frame on can0 is read");
    let damage = rec
        .damage
        .ok_or("the damaged channel is not reported")?
        .to_string();
    assert!(
        damage.contains("raw channel /can/can1 has no valid iface_index metadata"),
        "{damage}"
    );
    let (code, info) = run_in(dir.path(), &["info", "chan.mcap"])?;
    assert_eq!(code, 0, "{info}");
    assert!(
        info.contains("DAMAGED") && info.contains("/can/can1"),
        "{info}"
    );
    // recover copies the channel as it was: its file reads the same
    let (code, text) = run_in(dir.path(), &["recover", "chan.mcap", "--out", "fixed.mcap"])?;
    assert_eq!(code, 0, "{text}");
    let fixed = Recording::open(dir.path().join("fixed.mcap"))?;
    assert_eq!(
        (fixed.frames, fixed.message_count),
        (frames[..1].to_vec(), 2)
    );
    Ok(())
}

fn import_with(
    file: &str,
    text: &[u8],
    flag: &str,
) -> Result<(i32, String), Box<dyn std::error::Error>> {
    let dir = workdir()?;
    std::fs::write(dir.path().join(file), text)?;
    run_in(
        dir.path(),
        &["import", "small.log", "--out", "out.mcap", flag, file],
    )
}

fn stand_dbc_with(from: &str, to: &str) -> Vec<u8> {
    hydrobench_acquire::STAND_DBC
        .replacen(from, to, 1)
        .into_bytes()
}

fn stand_toml_with(from: &str, to: &str) -> Vec<u8> {
    hydrobench_acquire::STAND_TOML
        .replacen(from, to, 1)
        .into_bytes()
}

#[test]
fn dbc_syntax_error_names_line_and_column() -> TestResult {
    let dbc = "VERSION \"\"\n\nBU_: A\nBO_ 257 PressuresBoom: 8 A\n SG_ P_Piston : 0|16@1+ (0.001,0) [0|64] \"MPa\" A\n SG_ Broken 0|16@1+\n";
    let got = import_with("syntax.dbc", dbc.as_bytes(), "--dbc")?;
    expect(
        got,
        2,
        &["DBC syntax.dbc", "6:13", "expected multiplexer_indicator"],
    );
    Ok(())
}

#[test]
fn dbc_message_longer_than_64_bytes_is_named() -> TestResult {
    let got = import_with(
        "len.dbc",
        &stand_dbc_with("PressuresBoom: 8", "PressuresBoom: 80"),
        "--dbc",
    )?;
    expect(
        got,
        2,
        &[
            "DBC len.dbc",
            "message PressuresBoom (0x101): length 80 > 64",
        ],
    );
    Ok(())
}

#[test]
fn dbc_multiplexor_not_marked_m_skips_the_signal_with_a_warning() -> TestResult {
    // cantools loads such a DBC and never decodes the signal: so do we, and say so
    let mut dbc = stand_dbc_with(
        "BO_ 258 PressuresSupply",
        "BO_ 1000 Paged: 8 DAQ\n SG_ MuxA M : 0|2@1+ (1,0) [0|3] \"\" DAQ\n SG_ MuxB m1M : 2|2@1+ (1,0) [0|3] \"\" DAQ\n SG_ Level : 4|4@1+ (1,0) [0|15] \"\" DAQ\n SG_ Orphan m1 : 8|8@1+ (1,0) [0|255] \"\" DAQ\n\nBO_ 258 PressuresSupply",
    );
    dbc.extend_from_slice(
        b"\nSG_MUL_VAL_ 1000 MuxB MuxA 1-1;\nSG_MUL_VAL_ 1000 Orphan Level 1-1;\n",
    );
    let got = import_with("paged.dbc", &dbc, "--dbc")?;
    expect(
        got,
        0,
        &[
            "warning: DBC paged.dbc: signal Paged.Orphan (id 0x3E8): its multiplexor Level (SG_MUL_VAL_) is not marked M; the signal is never decoded (as cantools)",
            "wrote out.mcap",
        ],
    );
    Ok(())
}

#[test]
fn dbc_signal_of_zero_bits_is_named() -> TestResult {
    let got = import_with(
        "size.dbc",
        &stand_dbc_with("P_Piston : 0|16@1+", "P_Piston : 0|0@1+"),
        "--dbc",
    )?;
    expect(
        got,
        2,
        &[
            "DBC size.dbc",
            "signal PressuresBoom.P_Piston (id 0x101): size 0 bits, expected 1..=64",
        ],
    );
    Ok(())
}

#[test]
fn dbc_id_defined_twice_is_named() -> TestResult {
    let got = import_with(
        "dup.dbc",
        &stand_dbc_with("BO_ 258 PressuresSupply", "BO_ 257 PressuresSupply"),
        "--dbc",
    )?;
    expect(
        got,
        2,
        &[
            "DBC dup.dbc",
            "message PressuresSupply: id 0x101 defined twice",
        ],
    );
    Ok(())
}

#[test]
fn dbc_without_a_role_signal_names_the_role() -> TestResult {
    let got = import_with(
        "nosig.dbc",
        &stand_dbc_with("P_Piston :", "P_Kolben :"),
        "--dbc",
    )?;
    expect(
        got,
        2,
        &[
            "DBC nosig.dbc",
            "[roles.p_piston] signal \"P_Piston\" is not in DBC message PressuresBoom",
        ],
    );
    Ok(())
}

#[test]
fn dbc_file_missing_is_named() -> TestResult {
    let dir = workdir()?;
    let got = run_in(
        dir.path(),
        &[
            "import",
            "small.log",
            "--out",
            "o.mcap",
            "--dbc",
            "none.dbc",
        ],
    )?;
    expect(got, 2, &["reading none.dbc", "No such file or directory"]);
    Ok(())
}

#[test]
fn dbc_standard_id_above_7ff_names_the_line() -> TestResult {
    // 0x18FEEE00 without bit 31 (Vector's extended flag): refused, not truncated to 0x600
    let got = import_with(
        "id.dbc",
        &stand_dbc_with(
            "BO_ 2566843904 ET1_OilCooler",
            "BO_ 419360256 ET1_OilCooler",
        ),
        "--dbc",
    )?;
    expect(
        got,
        2,
        &[
            "DBC id.dbc",
            "line 37: BO_ 419360256 ET1_OilCooler: standard id 0x18FEEE00 above 0x7FF",
            "bit 31 set (0x98FEEE00 = 2566843904)",
        ],
    );
    Ok(())
}

#[test]
fn dbc_in_cp1252_is_read_and_an_undefined_byte_named() -> TestResult {
    // Vector's encoding: "\xB0" is the degree sign; 0x81 is undefined in Windows-1252
    let mut cp = hydrobench_acquire::STAND_DBC.as_bytes().to_vec();
    let at = cp
        .windows(6)
        .position(|w| w == b"Boom-a")
        .ok_or("comment")?;
    cp.insert(at, 0xB0);
    let (code, err) = import_with("cp.dbc", &cp, "--dbc")?;
    assert_eq!(code, 0, "{err}");
    cp.insert(at, 0x81);
    let got = import_with("cp.dbc", &cp, "--dbc")?;
    expect(
        got,
        2,
        &["DBC cp.dbc", "byte 0x81 is neither UTF-8 nor Windows-1252"],
    );
    Ok(())
}

#[test]
fn dbc_that_is_not_text_is_named() -> TestResult {
    let got = import_with("png.dbc", b"\x89PNG\r\n\x1a\n\0\0", "--dbc")?;
    expect(
        got,
        2,
        &["DBC png.dbc", "line 3: byte 0x00 (NUL): not a text file"],
    );
    Ok(())
}

#[test]
fn stand_unknown_role_names_the_key() -> TestResult {
    let got = import_with(
        "role.toml",
        &stand_toml_with("[roles.p_pump]", "[roles.p_tank]"),
        "--stand",
    )?;
    expect(
        got,
        2,
        &[
            "stand file role.toml",
            "unknown role [roles.p_tank]; expected one of phi, p_piston",
        ],
    );
    Ok(())
}

#[test]
fn stand_unit_that_cannot_be_converted_names_the_key() -> TestResult {
    let got = import_with(
        "unit.toml",
        &stand_toml_with("unit = \"deg\"", "unit = \"grad\""),
        "--stand",
    )?;
    expect(
        got,
        2,
        &[
            "stand file unit.toml",
            "[roles.phi] unit \"grad\" cannot be converted to the column unit rad",
        ],
    );
    Ok(())
}

#[test]
fn stand_inverted_range_names_the_key() -> TestResult {
    let got = import_with(
        "range.toml",
        &stand_toml_with("valid = [0.0, 40.0]", "valid = [40.0, 0.0]"),
        "--stand",
    )?;
    expect(
        got,
        2,
        &[
            "stand file range.toml",
            "[roles.p_piston] valid = [40, 0]: expected finite min < max",
        ],
    );
    Ok(())
}

#[test]
fn stand_toml_syntax_error_names_line_and_column() -> TestResult {
    let text = "[stand]\nname = \"x\"\n[roles.phi]\nmessage = \"BoomAngle\"\nsignal = \"Phi\"\nunit = \"deg\"\nvalid = [0.0, 1.0\n";
    let got = import_with("syntax.toml", text.as_bytes(), "--stand")?;
    expect(
        got,
        2,
        &[
            "stand file syntax.toml",
            "TOML parse error at line 7, column 18",
            "unclosed array",
        ],
    );
    Ok(())
}

#[test]
fn stand_signal_missing_from_the_dbc_names_the_key() -> TestResult {
    let got = import_with(
        "sig.toml",
        &stand_toml_with("signal = \"P_Rod\"", "signal = \"P_Stange\""),
        "--stand",
    )?;
    expect(
        got,
        2,
        &["[roles.p_rod] signal \"P_Stange\" is not in DBC message PressuresBoom"],
    );
    Ok(())
}

#[test]
fn stand_without_its_stand_table_says_so() -> TestResult {
    let got = import_with("empty.toml", b"", "--stand")?;
    expect(got, 2, &["stand file empty.toml", "missing field `stand`"]);
    Ok(())
}

#[test]
fn output_in_a_missing_folder_is_named() -> TestResult {
    let dir = workdir()?;
    let got = run_in(
        dir.path(),
        &["import", "small.log", "--out", "nodir/run.mcap"],
    )?;
    assert_eq!(
        got.1.matches("nodir/run.mcap").count(),
        1,
        "named once: {}",
        got.1
    );
    expect(
        got,
        2,
        &["creating nodir/run.mcap", "No such file or directory"],
    );
    let got = run_in(
        dir.path(),
        &["export", "run.mcap", "--candump", "nodir/out.log"],
    )?;
    expect(
        got,
        2,
        &["creating nodir/out.log", "No such file or directory"],
    );
    let got = run_in(
        dir.path(),
        &["recover", "run.mcap", "--out", "nodir/fixed.mcap"],
    )?;
    expect(got, 2, &["nodir/fixed.mcap", "No such file or directory"]);
    Ok(())
}

#[test]
fn output_below_a_regular_file_is_named() -> TestResult {
    let dir = workdir()?;
    let got = run_in(
        dir.path(),
        &["import", "small.log", "--out", "small.log/run.mcap"],
    )?;
    assert_eq!(
        got.1.matches("run.mcap").count(),
        1,
        "named once: {}",
        got.1
    );
    expect(got, 2, &["creating small.log/run.mcap", "Not a directory"]);
    Ok(())
}

// An existing output is never overwritten without --force (docs/bad-input.md, "Existing
// outputs").

#[test]
fn existing_out_is_refused_and_left_byte_identical() -> TestResult {
    let dir = workdir()?;
    let before = std::fs::read(dir.path().join("run.mcap"))?;
    std::fs::write(
        dir.path().join("one.log"),
        "(1700000000.000000) can0 101#3930F401070F0000\n",
    )?;
    let got = run_in(dir.path(), &["import", "one.log", "--out", "run.mcap"])?;
    expect(
        got,
        2,
        &[
            "run.mcap exists: refusing to overwrite it",
            "--force",
            "run-{date}-{n}.mcap",
        ],
    );
    assert_eq!(std::fs::read(dir.path().join("run.mcap"))?, before);
    // with --force the file is the new import: one frame, not two
    let got = run_in(
        dir.path(),
        &["import", "one.log", "--out", "run.mcap", "--force"],
    )?;
    expect(got, 0, &["run.mcap"]);
    assert_eq!(
        Recording::open(dir.path().join("run.mcap"))?.frames.len(),
        1
    );
    Ok(())
}

#[test]
fn sim_refuses_an_existing_out_or_candump_before_simulating() -> TestResult {
    let dir = workdir()?;
    let before = std::fs::read(dir.path().join("run.mcap"))?;
    let got = run_in(dir.path(), &["sim", "--out", "run.mcap", "--cycles", "1"])?;
    expect(got, 2, &["run.mcap exists: refusing to overwrite it"]);
    assert!(!got_simulated(dir.path())?);
    assert_eq!(std::fs::read(dir.path().join("run.mcap"))?, before);
    let got = run_in(
        dir.path(),
        &["sim", "--candump", "small.log", "--cycles", "1"],
    )?;
    expect(got, 2, &["small.log exists: refusing to overwrite it"]);
    assert!(
        std::fs::read_to_string(dir.path().join("small.log"))?
            .starts_with("(1700000000.000000) can0 101#")
    );
    Ok(())
}

/// No file other than the workdir's two was written.
fn got_simulated(dir: &std::path::Path) -> Result<bool, Box<dyn std::error::Error>> {
    Ok(std::fs::read_dir(dir)?.count() != 2)
}

#[test]
fn export_and_recover_refuse_their_input_and_an_existing_output() -> TestResult {
    let dir = workdir()?;
    let before = std::fs::read(dir.path().join("run.mcap"))?;
    for force in [false, true] {
        let mut args = vec!["export", "run.mcap", "--candump", "./run.mcap"];
        if force {
            args.push("--force");
        }
        let got = run_in(dir.path(), &args)?;
        expect(got, 2, &["--candump ./run.mcap is the input file"]);
        let mut args = vec!["recover", "run.mcap", "--out", "run.mcap"];
        if force {
            args.push("--force");
        }
        let got = run_in(dir.path(), &args)?;
        expect(got, 2, &["--out run.mcap is the input file"]);
    }
    assert_eq!(std::fs::read(dir.path().join("run.mcap"))?, before);
    let log = std::fs::read(dir.path().join("small.log"))?;
    let got = run_in(
        dir.path(),
        &["export", "run.mcap", "--candump", "small.log"],
    )?;
    expect(got, 2, &["small.log exists: refusing to overwrite it"]);
    assert_eq!(std::fs::read(dir.path().join("small.log"))?, log);
    let got = run_in(
        dir.path(),
        &["export", "run.mcap", "--candump", "small.log", "--force"],
    )?;
    expect(got, 0, &["wrote 2 frames to small.log"]);
    std::fs::write(dir.path().join("fixed.mcap"), b"kept")?;
    let got = run_in(dir.path(), &["recover", "run.mcap", "--out", "fixed.mcap"])?;
    expect(got, 2, &["fixed.mcap exists: refusing to overwrite it"]);
    assert_eq!(std::fs::read(dir.path().join("fixed.mcap"))?, b"kept");
    let got = run_in(
        dir.path(),
        &["recover", "run.mcap", "--out", "fixed.mcap", "--force"],
    )?;
    expect(got, 0, &["recovered"]);
    assert_eq!(
        Recording::open(dir.path().join("fixed.mcap"))?.frames.len(),
        2
    );
    Ok(())
}

#[test]
fn an_out_pattern_names_each_run_anew() -> TestResult {
    let dir = workdir()?;
    // the second run with --force: a free number overwrites nothing, so it still takes 002
    for force in [&[][..], &["--force"][..]] {
        let mut args = vec!["import", "small.log", "--out", "run-{date}-{n}.mcap"];
        args.extend_from_slice(force);
        let got = run_in(dir.path(), &args)?;
        assert_eq!(got.0, 0, "{}", got.1);
    }
    let mut names: Vec<String> = std::fs::read_dir(dir.path())?
        .map(|e| e.map(|e| e.file_name().to_string_lossy().into_owned()))
        .collect::<Result<_, _>>()?;
    names.retain(|n| n.starts_with("run-"));
    names.sort();
    assert_eq!(names.len(), 2, "{names:?}");
    for (name, n) in names.iter().zip(["001", "002"]) {
        // run-YYYY-MM-DD-NNN.mcap
        let date = &name[4..14];
        assert!(
            date.as_bytes()
                .iter()
                .enumerate()
                .all(|(i, b)| if i == 4 || i == 7 {
                    *b == b'-'
                } else {
                    b.is_ascii_digit()
                }),
            "{name}"
        );
        assert_eq!(&name[14..], format!("-{n}.mcap"), "{names:?}");
        assert_eq!(Recording::open(dir.path().join(name))?.frames.len(), 2);
    }
    Ok(())
}

#[test]
fn an_existing_rotation_file_is_refused() -> TestResult {
    let dir = workdir()?;
    std::fs::write(dir.path().join("rot-001.mcap"), b"earlier")?;
    let got = run_in(
        dir.path(),
        &[
            "import",
            "small.log",
            "--out",
            "rot.mcap",
            "--rotate-size",
            "1M",
        ],
    )?;
    expect(got, 2, &["rot-001.mcap exists: refusing to overwrite it"]);
    assert_eq!(std::fs::read(dir.path().join("rot-001.mcap"))?, b"earlier");
    assert!(!dir.path().join("rot-000.mcap").exists());
    let got = run_in(
        dir.path(),
        &[
            "import",
            "small.log",
            "--out",
            "rot.mcap",
            "--rotate-size",
            "1M",
            "--force",
        ],
    )?;
    expect(got, 0, &[]);
    assert_eq!(
        Recording::open(dir.path().join("rot-000.mcap"))?
            .frames
            .len(),
        2
    );
    Ok(())
}

#[test]
fn flush_interval_of_zero_is_refused() -> TestResult {
    let dir = workdir()?;
    let got = run_in(
        dir.path(),
        &["import", "small.log", "--out", "o.mcap", "--flush-ms", "0"],
    )?;
    expect(got, 2, &["--flush-ms must be at least 1"]);
    Ok(())
}

#[test]
fn meta_without_equals_sign_is_refused() -> TestResult {
    let dir = workdir()?;
    let got = run_in(
        dir.path(),
        &["import", "small.log", "--out", "o.mcap", "--meta", "load"],
    )?;
    expect(got, 2, &["--meta \"load\": expected KEY=VALUE"]);
    Ok(())
}

#[test]
fn rotate_size_that_is_no_number_is_refused() -> TestResult {
    let dir = workdir()?;
    let got = run_in(
        dir.path(),
        &[
            "import",
            "small.log",
            "--out",
            "o.mcap",
            "--rotate-size",
            "12Q",
        ],
    )?;
    expect(
        got,
        2,
        &["--rotate-size \"12Q\": expected bytes, e.g. 500M"],
    );
    Ok(())
}

// ---------------------------------------------------------------------------------
// Regression tests for what the fuzz targets (fuzz/) found.

/// Counts the largest single allocation of this test binary, so that a test can see
/// how much memory a parser asks for on hostile input.
#[allow(unsafe_code)] // a GlobalAlloc impl is unsafe by definition; it only forwards to System
mod largest_allocation {
    use std::alloc::{GlobalAlloc, Layout, System};
    use std::sync::atomic::{AtomicUsize, Ordering};

    pub static LARGEST: AtomicUsize = AtomicUsize::new(0);

    pub struct Counting;

    unsafe impl GlobalAlloc for Counting {
        unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
            LARGEST.fetch_max(layout.size(), Ordering::Relaxed);
            // SAFETY: forwarded unchanged to the system allocator.
            unsafe { System.alloc(layout) }
        }
        unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
            LARGEST.fetch_max(layout.size(), Ordering::Relaxed);
            // SAFETY: as above.
            unsafe { System.alloc_zeroed(layout) }
        }
        unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
            LARGEST.fetch_max(new_size, Ordering::Relaxed);
            // SAFETY: as above.
            unsafe { System.realloc(ptr, layout, new_size) }
        }
        unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
            // SAFETY: as above.
            unsafe { System.dealloc(ptr, layout) }
        }
    }
}

#[global_allocator]
static ALLOCATOR: largest_allocation::Counting = largest_allocation::Counting;

/// No test of this binary allocates 256 MiB at once; a hostile length field would.
fn assert_no_huge_allocation(what: &str) {
    let largest = largest_allocation::LARGEST.load(std::sync::atomic::Ordering::Relaxed);
    assert!(
        largest < 256 << 20,
        "{what}: one allocation of {largest} bytes"
    );
}

/// A record: opcode, u64 length, body.
fn record(opcode: u8, body: &[u8]) -> Vec<u8> {
    let mut r = vec![opcode];
    r.extend_from_slice(&(body.len() as u64).to_le_bytes());
    r.extend_from_slice(body);
    r
}

#[test]
fn metadata_string_length_of_4_gib_is_corrupt_not_an_allocation() -> TestResult {
    // fuzz/mcap_read: a metadata record whose name claims 0xFFFFFF11 bytes made the
    // mcap crate malloc 4 GiB before reading (an abort where memory is short).
    let mut body = 0xFFFF_FF11u32.to_le_bytes().to_vec();
    body.extend_from_slice(b"run\0\0\0\0\0\0\0\0");
    let mut bytes = mcap::MAGIC.to_vec();
    bytes.extend(record(op::METADATA, &body));
    let rec = read_recording(&bytes)?;
    let damage = rec
        .damage
        .ok_or("a corrupt record reads as intact")?
        .to_string();
    assert!(
        damage.contains(
            "metadata record at byte 8 is corrupt: a length inside it exceeds its 15 bytes"
        ),
        "{damage}"
    );
    assert_no_huge_allocation("metadata string length");
    Ok(())
}

#[test]
fn chunk_index_offsets_that_are_no_whole_entries_are_corrupt_not_an_allocation() -> TestResult {
    // fuzz/mcap_read (session 2): a chunk index whose message-index-offsets map claims 1
    // byte; the crate reads whole 10-byte entries while inside the length, so it took the
    // compression string's length from the wrong place and reserved 2.3 GiB.
    let mut body = vec![0u8; 32]; // start/end time, chunk offset, chunk length
    body.extend_from_slice(&1u32.to_le_bytes()); // offsets map: 1 byte
    body.push(0);
    body.extend_from_slice(&0u64.to_le_bytes()); // message index length
    body.extend_from_slice(&0u32.to_le_bytes()); // compression ""
    body.extend_from_slice(&[0xFF; 16]); // compressed and uncompressed size
    let mut bytes = mcap::MAGIC.to_vec();
    bytes.extend(record(op::CHUNK_INDEX, &body));
    let rec = read_recording(&bytes)?;
    let damage = rec
        .damage
        .ok_or("a corrupt record reads as intact")?
        .to_string();
    assert!(
        damage.contains("record at byte 8 is corrupt: a length inside it exceeds"),
        "{damage}"
    );
    assert_no_huge_allocation("chunk index offsets length");
    Ok(())
}

#[test]
fn attachment_without_room_for_its_crc_is_corrupt_not_a_panic() -> TestResult {
    // The mcap crate slices body[header..len - 4]: an attachment that ends right after
    // its data length has no CRC, and the slice panicked.
    let mut body = vec![0u8; 16]; // log and create time
    body.extend_from_slice(&0u32.to_le_bytes()); // name ""
    body.extend_from_slice(&0u32.to_le_bytes()); // media type ""
    body.extend_from_slice(&0u64.to_le_bytes()); // data length 0, then no CRC
    let mut bytes = mcap::MAGIC.to_vec();
    bytes.extend(record(op::ATTACHMENT, &body));
    let rec = read_recording(&bytes)?;
    let damage = rec
        .damage
        .ok_or("a corrupt record reads as intact")?
        .to_string();
    assert!(
        damage.contains("attachment record at byte 8 is corrupt"),
        "{damage}"
    );
    let (report, _) = hydrobench_acquire::recover::recover(&bytes, Cursor::new(Vec::new()))?;
    assert_eq!(report.attachments, 0);
    Ok(())
}

/// Where a finished file's summary section starts and its footer record is.
fn summary_section(bytes: &[u8]) -> Result<(usize, usize), Box<dyn std::error::Error>> {
    let footer = bytes.len() - mcap::MAGIC.len() - 29;
    let start = u64::from_le_bytes(bytes[footer + 9..footer + 17].try_into()?);
    Ok((usize::try_from(start)?, footer))
}

#[test]
fn summary_with_a_huge_string_length_is_not_trusted() -> TestResult {
    // The summary section is parsed by the mcap crate: a schema name there claiming
    // 4 GiB is checked first and the summary ignored, the data section still read.
    let dir = workdir()?;
    let mut bytes = std::fs::read(dir.path().join("run.mcap"))?;
    let (start, _) = summary_section(&bytes)?;
    assert_eq!(
        bytes[start],
        op::SCHEMA,
        "the summary starts with the schemas"
    );
    // schema body: id u16, then the name's u32 length
    bytes[start + 9 + 2..start + 9 + 6].copy_from_slice(&0xFFFF_FFF0u32.to_le_bytes());
    let rec = read_recording(&bytes)?;
    assert_eq!(rec.frames.len(), 2);
    assert_no_huge_allocation("summary schema name length");
    Ok(())
}

#[test]
fn summary_start_pointing_at_a_chunk_is_not_trusted() -> TestResult {
    // fuzz/mcap_read (session 3): the footer's summary start pointed at chunk records
    // after the data end. Every record from there to the footer passed the summary's
    // length checks, but the mcap crate's summary reader unpacks a chunk it meets and
    // parses the records inside, unchecked: a channel topic claiming 4 GiB was reserved.
    // A chunk has no place in a summary section: such a summary is not read.
    let mut channel = 1u16.to_le_bytes().to_vec(); // id
    channel.extend_from_slice(&0u16.to_le_bytes()); // schema id
    channel.extend_from_slice(&0xFFFF_FFF0u32.to_le_bytes()); // topic "length"
    channel.extend_from_slice(b"/can/can0");
    let records = record(op::CHANNEL, &channel);
    let mut chunk = vec![0u8; 16]; // message start and end time
    chunk.extend_from_slice(&(records.len() as u64).to_le_bytes()); // uncompressed size
    chunk.extend_from_slice(&0u32.to_le_bytes()); // no CRC
    chunk.extend_from_slice(&0u32.to_le_bytes()); // compression "" (none)
    chunk.extend_from_slice(&(records.len() as u64).to_le_bytes());
    chunk.extend_from_slice(&records);
    let mut bytes = mcap::MAGIC.to_vec();
    let mut header = 0u32.to_le_bytes().to_vec(); // profile ""
    header.extend_from_slice(&0u32.to_le_bytes()); // library ""
    bytes.extend(record(op::HEADER, &header));
    bytes.extend(record(op::DATA_END, &0u32.to_le_bytes()));
    let chunk_at = bytes.len() as u64;
    bytes.extend(record(op::CHUNK, &chunk));
    let mut footer = chunk_at.to_le_bytes().to_vec(); // summary start: the chunk
    footer.extend_from_slice(&0u64.to_le_bytes()); // no summary offsets
    footer.extend_from_slice(&0u32.to_le_bytes()); // no CRC
    bytes.extend(record(op::FOOTER, &footer));
    bytes.extend_from_slice(mcap::MAGIC);
    let rec = read_recording(&bytes)?;
    assert_eq!(rec.frames.len(), 0);
    assert_no_huge_allocation("channel topic length in a chunk the summary start points at");
    Ok(())
}

#[test]
fn the_recorders_summary_is_read_and_its_message_count_checked() -> TestResult {
    // The summary checks above must accept every summary the recorder writes: a wrong
    // count in its statistics record is reported, so the summary was read.
    let dir = workdir()?;
    let mut bytes = std::fs::read(dir.path().join("run.mcap"))?;
    let (mut pos, footer) = summary_section(&bytes)?;
    while bytes[pos] != op::STATISTICS {
        pos += 9 + u64::from_le_bytes(bytes[pos + 1..pos + 9].try_into()?) as usize;
        assert!(pos < footer, "no statistics record");
    }
    bytes[pos + 9..pos + 17].copy_from_slice(&1000u64.to_le_bytes()); // message count
    let rec = read_recording(&bytes)?;
    let damage = rec.damage.ok_or("the wrong count is not seen")?.to_string();
    assert!(
        damage.starts_with("the summary counts 1000 messages"),
        "{damage}"
    );
    Ok(())
}

#[test]
fn error_frame_id_with_flag_bits_above_29_is_rejected_not_rewritten() {
    // fuzz/candump_line: "A1ABCDE0#" has CAN_ERR_FLAG (0x20000000) and bit 31 set; it
    // was read as error class 0x01ABCDE0 and written back as "21ABCDE0#".
    let e = hydrobench_acquire::candump::parse_line(b"(65053.249713) can A1ABCDE0#")
        .expect_err("flag bits above the error flag");
    assert_eq!(e.column, 20, "{e}");
    assert!(e.reason.contains("0xA1ABCDE0"), "{e}");
}

bad_line!(
    candump_error_frame_with_eff_flag,
    "(1700000000.000000) can0 A0000040#0000000000000000",
    "candump line 2, column 26",
    "error frame id 0xA0000040 has flag bits above 0x3FFFFFFF"
);

#[test]
fn error_frame_with_a_raw_dlc_is_rejected_not_rewritten() {
    // fuzz/candump_line: "24971123#1122334455667788_9" (CAN_ERR_FLAG set) was accepted
    // with raw DLC 9, which only classic data frames carry, and written back without it.
    let e =
        hydrobench_acquire::candump::parse_line(b"(52.249713) can0. 24971123#1122334455667788_9")
            .expect_err("raw DLC on an error frame");
    assert_eq!(e.column, 44, "{e}");
    assert!(e.reason.contains("expected end of line, found '_'"), "{e}");
}

bad_line!(
    candump_error_frame_with_raw_dlc,
    "(1700000000.000000) can0 20000040#0000000000000000_9",
    "candump line 2, column 51",
    "expected end of line, found '_'"
);

#[test]
fn huge_dbc_factor_is_flagged_not_written_as_infinity() -> TestResult {
    // fuzz/dbc_text: factor 1e300 on a 56-bit signal; raw 2^56 - 1 = 7.2e16, times
    // 1e300 overflows f64 (max 1.8e308) to inf, which was marked valid (and the sink
    // writes valid values as JSON numbers, which inf is not).
    let dbc = "VERSION \"\"\n\nBU_: A\nBO_ 257 M: 8 A\n SG_ S : 0|56@1+ (1e300,0) [0|0] \"\" A\n";
    let stand = StandConfig::from_toml_str("[stand]\nname = \"x\"\n")?;
    let decoder = Decoder::new(dbc, &stand)?;
    let mut got = Vec::new();
    decoder.decode(&Frame::data(1, 0, 0x101, &[0xFF; 8]), &mut |s| got.push(s));
    assert_eq!(got.len(), 1);
    assert!(got[0].value.is_infinite(), "{:?}", got[0]);
    assert_eq!(
        got[0].status,
        hydrobench_acquire::decode::SampleStatus::Error
    );
    Ok(())
}

// --- CANopen stands (stand.toml [canopen], EDS files) ------------------------------------

/// `import small.log` in a folder holding `stand.toml` = `stand` and the files `extra`.
fn import_canopen(
    stand: &str,
    extra: &[(&str, &str)],
) -> Result<(i32, String), Box<dyn std::error::Error>> {
    let dir = workdir()?;
    std::fs::write(dir.path().join("co.toml"), stand)?;
    for (name, text) in extra {
        std::fs::write(dir.path().join(name), text)?;
    }
    run_in(
        dir.path(),
        &[
            "import",
            "small.log",
            "--stand",
            "co.toml",
            "--out",
            "co.mcap",
        ],
    )
}

const CO_HEAD: &str = "[stand]\nname = \"co\"\n[canopen]\n[[canopen.nodes]]\nid = 5\n";
const CO_ROLE: &str = "[roles.p_piston]\nnode = 5\nobject = 0x9130\nsubindex = 1\nunit = \"kPa\"\nvalid = [0.0, 40.0]\n";

#[test]
fn canopen_role_of_an_unlisted_node_names_the_key() -> TestResult {
    let got = import_canopen(
        &format!("{CO_HEAD}{}", CO_ROLE.replace("node = 5", "node = 7")),
        &[],
    )?;
    expect(
        got,
        2,
        &[
            "stand file co.toml",
            "[roles.p_piston] node = 7 is not listed under [[canopen.nodes]]",
        ],
    );
    Ok(())
}

#[test]
fn canopen_node_id_out_of_range_is_refused() -> TestResult {
    let got = import_canopen(&CO_HEAD.replace("id = 5", "id = 128"), &[])?;
    expect(
        got,
        2,
        &["[[canopen.nodes]] id = 128: a CANopen node id is 1 ..= 127"],
    );
    Ok(())
}

#[test]
fn canopen_role_with_a_message_too_is_refused() -> TestResult {
    let role = CO_ROLE.replace("node = 5\n", "node = 5\nmessage = \"PressuresBoom\"\n");
    let got = import_canopen(&format!("{CO_HEAD}{role}"), &[])?;
    expect(
        got,
        2,
        &[
            "[roles.p_piston]: expected either message and signal (a DBC signal) or node, object and subindex",
        ],
    );
    Ok(())
}

#[test]
fn canopen_import_without_an_eds_says_where_the_mapping_comes_from() -> TestResult {
    let got = import_canopen(&format!("{CO_HEAD}{CO_ROLE}"), &[])?;
    expect(
        got,
        2,
        &[
            "[roles.p_piston] node 5 object 0x9130:01: no TPDO of the node maps it",
            "eds = \"...\" under its [[canopen.nodes]]",
        ],
    );
    Ok(())
}

#[test]
fn canopen_missing_or_broken_eds_names_the_file() -> TestResult {
    let head = CO_HEAD.replace("id = 5\n", "id = 5\neds = \"pt.eds\"\n");
    let got = import_canopen(&format!("{head}{CO_ROLE}"), &[])?;
    expect(
        got,
        2,
        &["reading EDS pt.eds of node 5", "No such file or directory"],
    );
    let got = import_canopen(
        &format!("{head}{CO_ROLE}"),
        &[(
            "pt.eds",
            "[1000]\nParameterName=Device type\nAccessType=ro\n",
        )],
    )?;
    expect(got, 2, &["EDS pt.eds of node 5: [1000]: no DataType"]);
    Ok(())
}

#[test]
fn canopen_unit_other_than_the_transmitter_reports_names_both() -> TestResult {
    let eds = std::fs::read_to_string(format!(
        "{}/tests/data/eds/pt-two-channel.eds",
        env!("CARGO_MANIFEST_DIR")
    ))?;
    let head = CO_HEAD.replace("id = 5\n", "id = 5\neds = \"pt.eds\"\n");
    let role = CO_ROLE.replace("unit = \"kPa\"", "unit = \"MPa\"");
    let got = import_canopen(&format!("{head}{role}"), &[("pt.eds", &eds)])?;
    expect(
        got,
        2,
        &[
            "[roles.p_piston] unit: stand.toml says \"MPa\", node 5 reports \"kPa\" for 0x9130:01 (its object 0x6131:01)",
        ],
    );
    // with the unit it reports, the same files import
    let got = import_canopen(&format!("{head}{CO_ROLE}"), &[("pt.eds", &eds)])?;
    expect(got, 0, &["wrote co.mcap"]);
    Ok(())
}

#[test]
fn canopen_configure_without_a_canopen_stand_is_refused() -> TestResult {
    let dir = tempfile::tempdir()?;
    let got = run_in(
        dir.path(),
        &[
            "record",
            "--iface",
            "vcan0",
            "--canopen-configure",
            "--out",
            "x.mcap",
        ],
    )?;
    expect(
        got,
        2,
        &["--canopen-configure: the stand file has no [canopen] section"],
    );
    Ok(())
}
