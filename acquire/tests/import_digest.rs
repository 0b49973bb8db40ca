//! `import` writes the same file, byte for byte, as the code it was tuned from: the
//! SHA-256 of the MCAP written from a fixed candump log is compared with a digest taken
//! from the import of commit 5bb083a (before issue 27's speed work), so that a faster
//! parser, decoder, JSON writer or chunk writer cannot change a byte of a recording.
//!
//! The log is built here (no model, no random generator outside this file): the stand's
//! traffic at its DBC rates (PressuresBoom and PressuresSupply at 1 kHz, BoomAngle and
//! ValveCommand at 100 Hz, ET1 and the multiplexed StandStatus at 1 Hz) with xorshift
//! noise, out-of-range values, J1939 "not available" markers and an unknown multiplexor
//! page, after `common::every_kind_log` (every line kind: remote, FD, error frames, two
//! interfaces, DROPCOUNT, unknown ids). The stand files are copies of `data/stand.dbc` and
//! `data/stand.toml` at that commit (`tests/data/import-digest.*`), so a later change of
//! the stand's own files does not move the digest.
//!
//! What would make the file differ between two runs of the same code is pinned: the run's
//! start time (`--meta started_unix_ns=0`), the source's name (standard input),
//! and the chunks' wall-clock flush (`--flush-ms 5000` over 14 s of frame time: chunks are
//! closed by frame time unless the import stalls for 5 s). The writer queue's high-water
//! mark in the `acquisition` record depends on thread timing; with the 8 jobs of this
//! import it is one digit, and the test sets its digit to 0 before hashing (it checks the
//! data section's CRC in DataEnd first, and zeroes that CRC, the only other byte it moves).

mod common;

use std::io::Write as _;
use std::path::Path;

use sha2::{Digest, Sha256};

type TestResult = Result<(), Box<dyn std::error::Error>>;

const DATA: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data");

/// xorshift64 (Marsaglia 2003), seeded.
struct XorShift(u64);

impl XorShift {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        self.0
    }
}

fn line(s: &mut String, t_us: u64, id: &str, data: &[u8]) {
    use std::fmt::Write as _;
    let _ = write!(
        s,
        "({:010}.{:06}) can0 {id}#",
        t_us / 1_000_000,
        t_us % 1_000_000
    );
    for b in data {
        let _ = write!(s, "{b:02X}");
    }
    s.push('\n');
}

/// 14 s of the stand's traffic after every line kind (about 30,900 frames).
fn stand_log() -> String {
    let mut s = common::every_kind_log();
    let mut rng = XorShift(0x9E37_79B9_7F4A_7C15);
    let t0 = 1_700_000_001_000_000u64; // µs, after every_kind_log's 40 ms
    for ms in 0..14_000u64 {
        let t = t0 + ms * 1_000;
        let r = rng.next();
        // a pressure that rises and falls between 10 and 30 MPa, with 0..15 kPa noise;
        // one sample in 512 is out of range (0xFFFF = 65.535 MPa > 64.255)
        let level = 10_000 + (ms % 4_000).min(4_000 - ms % 4_000) * 10;
        let piston = if r & 0x1FF == 0 {
            0xFFFF
        } else {
            level + (r >> 9) % 16
        };
        let rod = level / 3 + (r >> 13) % 16;
        let status = ((r >> 20) % 256) as u8; // above 250: out of range
        let counter = (ms % 16) as u8;
        line(
            &mut s,
            t,
            "101",
            &[
                piston as u8,
                (piston >> 8) as u8,
                rod as u8,
                (rod >> 8) as u8,
                counter,
                status,
                0,
                0,
            ],
        );
        // Motorola signals: P_Accumulator 7|16, P_Pump 23|16, Counter 35|4
        let acc = 12_000 + (r >> 28) % 500;
        let pump = level + 500 + (r >> 36) % 32;
        line(
            &mut s,
            t + 37 + (r >> 44) % 50,
            "102",
            &[
                (acc >> 8) as u8,
                acc as u8,
                (pump >> 8) as u8,
                pump as u8,
                counter,
                0,
                0,
                0,
            ],
        );
        if ms % 10 == 3 {
            // Phi 7|16 Motorola (0.01 deg - 180), PhiRate 16|16 Intel signed
            let phi = 18_000 + (ms / 10 % 3_000) as u16;
            let rate = ((r >> 50) as i16 % 400) as u16;
            line(
                &mut s,
                t + 400,
                "120",
                &[(phi >> 8) as u8, phi as u8, rate as u8, (rate >> 8) as u8],
            );
            let valve = (((ms / 10) % 200) as i16 - 100) * 100;
            line(
                &mut s,
                t + 450,
                "130",
                &[
                    valve as u8,
                    (valve as u16 >> 8) as u8,
                    (ms / 1000 % 4) as u8,
                ],
            );
        }
        if ms % 1_000 == 500 {
            // T_Oil 16|16 (1/32 degC - 273); every third second J1939's "not available"
            let oil: u16 = if ms / 1_000 % 3 == 2 {
                0xFFFF
            } else {
                (273 + 40) * 32 + (ms / 1_000) as u16
            };
            line(
                &mut s,
                t + 600,
                "18FEEE00",
                &[0, 0, oil as u8, (oil >> 8) as u8, 0, 0, 0, 0],
            );
            // StandStatus pages 0, 1 and (every fifth second) 2, which the DBC does not have
            let page = if ms / 1_000 % 5 == 4 {
                2
            } else {
                (ms / 1_000 % 2) as u8
            };
            line(
                &mut s,
                t + 700,
                "140",
                &[page, 0x15, 65, 0x20, 0x03, 0, 0, 0],
            );
        }
    }
    s
}

/// Imports `log` from standard input with `args`; returns the file.
fn import(log: &str, args: &[&str], dir: &Path) -> Result<Vec<u8>, Box<dyn std::error::Error>> {
    let out = dir.join("out.mcap");
    let mut child = common::bin()
        .args(["import", "-", "--force", "--flush-ms", "5000"])
        .args(["--meta", "started_unix_ns=0"])
        .args(args)
        .arg("--out")
        .arg(&out)
        .stdin(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()?;
    child
        .stdin
        .take()
        .ok_or("stdin")?
        .write_all(log.as_bytes())?;
    let done = child.wait_with_output()?;
    assert!(
        done.status.success(),
        "{}",
        String::from_utf8_lossy(&done.stderr)
    );
    Ok(std::fs::read(out)?)
}

/// The SHA-256 of `file` with the writer queue's high-water digit and the DataEnd CRC
/// (which covers that digit) set to zero, after checking that CRC.
fn digest(mut file: Vec<u8>) -> Result<String, Box<dyn std::error::Error>> {
    const KEY: &[u8] = b"writer_queue_high_water";
    let at = file
        .windows(KEY.len())
        .rposition(|w| w == KEY)
        .ok_or("no writer_queue_high_water in the file")?;
    let len_at = at + KEY.len();
    let len = u32::from_le_bytes(file[len_at..len_at + 4].try_into()?);
    assert_eq!(len, 1, "high-water mark of more than one digit");
    let digit = &mut file[len_at + 4];
    assert!(digit.is_ascii_digit(), "high-water mark {digit}");
    // footer: opcode, length, summary_start, summary_offset_start, crc, then the magic
    let footer = file.len() - 8 - (1 + 8 + 8 + 8 + 4);
    let summary_start = usize::try_from(u64::from_le_bytes(
        file[footer + 9..footer + 17].try_into()?,
    ))?;
    // DataEnd is the last record before the summary: opcode, length 4, its CRC
    let data_end = summary_start - (1 + 8 + 4);
    assert_eq!(file[data_end], 0x0F, "no DataEnd record before the summary");
    let crc = u32::from_le_bytes(file[summary_start - 4..summary_start].try_into()?);
    assert_eq!(crc, crc32(&file[..data_end]), "DataEnd CRC");
    file[len_at + 4] = b'0';
    file[summary_start - 4..summary_start].fill(0);
    Ok(format!("{:x}", Sha256::digest(&file)))
}

/// CRC-32 (IEEE 802.3, reflected, as MCAP uses), bit by bit: the reference the DataEnd
/// record is checked against.
fn crc32(bytes: &[u8]) -> u32 {
    let mut crc = !0u32;
    for &b in bytes {
        crc ^= u32::from(b);
        for _ in 0..8 {
            crc = if crc & 1 != 0 {
                (crc >> 1) ^ 0xEDB8_8320
            } else {
                crc >> 1
            };
        }
    }
    !crc
}

#[test]
fn crc32_matches_the_check_value() {
    // the CRC catalogue's check value of CRC-32/ISO-HDLC
    assert_eq!(crc32(b"123456789"), 0xCBF4_3926);
}

#[test]
fn import_of_the_stand_log_is_byte_for_byte_the_tuned_from_file() -> TestResult {
    let dir = tempfile::tempdir()?;
    let dbc = format!("{DATA}/import-digest.dbc");
    let stand = format!("{DATA}/import-digest.toml");
    let log = stand_log();
    let file = import(&log, &["--dbc", &dbc, "--stand", &stand], dir.path())?;
    // the log reaches every kind of decoded value, and every line is in the file
    let rec = hydrobench_acquire::reader::read_recording(&file)?;
    let acq = &rec.metadata["acquisition"];
    for status in ["valid", "out_of_range", "not_available", "unknown_mux"] {
        let n: u64 = acq[&format!("values.{status}")].parse()?;
        assert!(n > 0, "no {status} value in the log: {acq:?}");
    }
    let frames = log.lines().filter(|l| l.starts_with('(')).count();
    assert_eq!(rec.frames.len(), frames);
    assert_eq!(
        digest(file)?,
        "8e3b9258008cdd3210f0550aeca998cdcc2f4a5f920aca970308336128983c25",
        "the import's bytes changed"
    );
    Ok(())
}

#[test]
fn import_with_a_dbc_that_knows_few_frames_is_byte_for_byte_the_tuned_from_file() -> TestResult {
    // mostly raw frames only: of the stand's ids this DBC decodes ET1 (by PGN, with its
    // source address), every other frame goes into the file undecoded
    let dir = tempfile::tempdir()?;
    let stand = dir.path().join("stand.toml");
    std::fs::write(&stand, "[stand]\nname = \"raw\"\n")?;
    let dbc = format!("{DATA}/j1939.dbc");
    let file = import(
        &stand_log(),
        &["--dbc", &dbc, "--stand", &stand.to_string_lossy()],
        dir.path(),
    )?;
    assert_eq!(
        digest(file)?,
        "bcbb8f50568da8d2a9cdfa8060c6238e485f9507a15d5375538515beb42ff7f8",
        "the import's bytes changed"
    );
    Ok(())
}
