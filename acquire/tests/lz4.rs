//! MCAP files with lz4 chunks (the specification's other standard compression, which ROS 2
//! and other writers use), written by the official Python writer (`mcap` 1.6 with `lz4`,
//! tests/requirements.txt): an import of the tool rewritten chunk for chunk with lz4 must
//! read, count and recover exactly as its zstd twin.

mod common;

use std::fmt::Write as _;
use std::path::Path;

use hydrobench_acquire::reader::Recording;

/// The lz4 twin writer (the official Python writer), shared with the analysis test.
const REWRITE_LZ4: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/mcap_lz4_twin.py");

fn path(p: &Path) -> &str {
    p.to_str().expect("utf-8 path")
}

/// A zstd import of 1,000+ frames and its lz4 twin; returns (zstd, lz4, messages).
fn twins(dir: &Path) -> (std::path::PathBuf, std::path::PathBuf, u64) {
    let mut log = common::every_kind_log();
    for k in 0..1000u64 {
        // P_Piston / P_Rod of the stand, 1 ms apart
        let _ = writeln!(
            log,
            "({}.{:06}) can0 101#{:02X}{:02X}F401070F0000",
            1_700_000_100 + k / 1000,
            k % 1000,
            k % 256,
            k / 256
        );
    }
    let input = dir.join("in.log");
    std::fs::write(&input, log).expect("log");
    let zstd = dir.join("zstd.mcap");
    let o = common::bin()
        .args(["import", path(&input), "--out", path(&zstd)])
        .output()
        .expect("import");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let lz4 = dir.join("lz4.mcap");
    let o = std::process::Command::new(common::python())
        .args([REWRITE_LZ4, path(&zstd), path(&lz4)])
        .output()
        .expect("python");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let n: u64 = String::from_utf8_lossy(&o.stdout)
        .trim()
        .parse()
        .expect("count");
    (zstd, lz4, n)
}

#[test]
fn lz4_chunks_read_count_and_recover_as_their_zstd_twin() {
    let dir = tempfile::tempdir().expect("tempdir");
    let (zstd, lz4, n) = twins(dir.path());
    assert!(n > 1000, "{n} messages");
    let bytes = std::fs::read(&lz4).expect("lz4 file");
    assert!(
        bytes.windows(3).any(|w| w == b"lz4"),
        "the Python writer wrote lz4 chunks"
    );
    let a = Recording::open(&zstd).expect("zstd twin");
    let b = Recording::open(&lz4).expect("lz4 twin");
    assert!(b.damage.is_none(), "{:?}", b.damage);
    assert_eq!(b.message_count, n);
    assert_eq!(a.message_count, b.message_count);
    assert_eq!(a.frames, b.frames);
    assert_eq!(a.metadata, b.metadata);
    // info counts every message
    let o = common::bin()
        .args(["info", path(&lz4)])
        .output()
        .expect("info");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(text.contains(&format!("{n} messages")), "{text}");
    // recover keeps them all
    let out = dir.path().join("recovered.mcap");
    let o = common::bin()
        .args(["recover", path(&lz4), "--out", path(&out)])
        .output()
        .expect("recover");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let c = Recording::open(&out).expect("recovered");
    assert_eq!(c.message_count, n);
    assert_eq!(c.frames, a.frames);
}

/// Messages per chunk of an lz4 file, in file order, as the official Python reader and the
/// `lz4` package find them.
fn chunk_counts(lz4: &Path) -> Vec<u64> {
    let o = std::process::Command::new(common::python())
        .args([REWRITE_LZ4, "--chunk-counts", path(lz4)])
        .output()
        .expect("python");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    serde_json::from_slice(&o.stdout).expect("a JSON list of counts")
}

/// `bytes` with the compression field of the chunks whose file-order index `which` accepts
/// (and of their chunk index records) patched from "lz4" to "lz9" (same length); returns
/// how many chunks were patched. The records are framed by hand (opcode u8, length u64).
fn patch_lz9(bytes: &mut [u8], which: impl Fn(usize) -> bool) -> usize {
    const FIELD: &[u8] = b"\x03\0\0\0lz4";
    let (mut chunk, mut index, mut patched) = (0, 0, 0);
    let mut pos = 8;
    while pos + 9 <= bytes.len() {
        let opcode = bytes[pos];
        let len = u64::from_le_bytes(bytes[pos + 1..pos + 9].try_into().expect("8 bytes"));
        let body = pos + 9..pos + 9 + len as usize;
        // chunk: times, size, crc (28 bytes), then the compression
        if opcode == 0x06 {
            let at = body.start + 28;
            assert_eq!(&bytes[at..at + FIELD.len()], FIELD, "chunk {chunk}");
            if which(chunk) {
                bytes[at + FIELD.len() - 1] = b'9';
                patched += 1;
            }
            chunk += 1;
        }
        // chunk index: its compression after the offsets (no data of its own)
        if opcode == 0x08 {
            let at = bytes[body.clone()]
                .windows(FIELD.len())
                .position(|w| w == FIELD)
                .expect("a compression field");
            if which(index) {
                bytes[body.start + at + FIELD.len() - 1] = b'9';
            }
            index += 1;
        }
        pos = body.end;
    }
    patched
}

/// `hydrobench-acquire ARGS`: (exit success, stdout, stderr).
fn run(args: &[&str]) -> (bool, String, String) {
    let o = common::bin().args(args).output().expect("run");
    assert_ne!(o.status.code(), Some(101), "a panic");
    (
        o.status.success(),
        String::from_utf8_lossy(&o.stdout).into_owned(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

#[test]
fn unknown_compression_is_unsupported_counted_and_info_and_recover_fail() {
    let dir = tempfile::tempdir().expect("tempdir");
    let (_, lz4, n) = twins(dir.path());
    let counts = chunk_counts(&lz4);
    assert_eq!(counts.iter().sum::<u64>(), n, "{counts:?}");
    let mut bytes = std::fs::read(&lz4).expect("lz4 file");
    let patched = patch_lz9(&mut bytes, |_| true);
    assert_eq!(patched, counts.len(), "one compression field per chunk");
    assert!(patched > 1, "{patched} chunks");
    let odd = dir.path().join("lz9.mcap");
    std::fs::write(&odd, &bytes).expect("write");
    // Not damage: the file is intact; every chunk and message counted as not read.
    let rec = Recording::open(&odd).expect("an intact file");
    assert_eq!(rec.damage, None);
    assert_eq!(rec.message_count, 0);
    let u = rec.unsupported.clone().expect("unsupported chunks");
    assert_eq!(
        (u.compressions, u.chunks, u.messages),
        (vec!["lz9".to_owned()], patched as u64, n)
    );
    let (ok, out, err) = run(&["info", path(&odd)]);
    assert!(!ok, "info must fail when nothing is readable");
    assert!(out.contains("intact (indexed)"), "{out}");
    assert!(!out.contains("DAMAGED"), "{out}");
    let line = format!(
        "NOT READ: {patched} chunks ({n} messages) not read: compression \"lz9\" is not supported by this reader (none, zstd and lz4 are); not damage"
    );
    assert!(out.contains(&line), "{out}");
    assert!(err.contains("no message of"), "{err}");
    let (ok, out, _) = run(&["info", "--json", path(&odd)]);
    assert!(!ok);
    let j: serde_json::Value = serde_json::from_str(&out).expect("json");
    assert_eq!(j["damage"], serde_json::Value::Null);
    assert_eq!(j["unsupported"]["chunks"], patched);
    assert_eq!(j["unsupported"]["messages"], n);
    assert_eq!(j["unsupported"]["compressions"][0], "lz9");
    let out = dir.path().join("rec.mcap");
    let (ok, _, err) = run(&["recover", path(&odd), "--out", path(&out)]);
    assert!(!ok, "recover must fail when nothing is readable");
    assert!(
        err.contains(&format!("{patched} chunks ({n} messages) not read")),
        "{err}"
    );
    let log = dir.path().join("x.log");
    let (ok, _, err) = run(&["export", path(&odd), "--candump", path(&log)]);
    assert!(!ok, "export must fail when nothing is readable");
    assert!(err.contains("no message of"), "{err}");
}

#[test]
fn chunks_of_an_unknown_compression_are_skipped_and_the_others_read() {
    let dir = tempfile::tempdir().expect("tempdir");
    let (_, lz4, n) = twins(dir.path());
    let counts = chunk_counts(&lz4);
    assert!(counts.len() > 3, "{counts:?}");
    // every second chunk from the second on (the first holds the channels)
    let skip = |k: usize| k % 2 == 1;
    let lost: u64 = (0..counts.len())
        .filter(|&k| skip(k))
        .map(|k| counts[k])
        .sum();
    let mut bytes = std::fs::read(&lz4).expect("lz4 file");
    let patched = patch_lz9(&mut bytes, skip);
    let odd = dir.path().join("half.mcap");
    std::fs::write(&odd, &bytes).expect("write");
    let full = Recording::open(&lz4).expect("lz4");
    let rec = Recording::open(&odd).expect("an intact file");
    assert_eq!(
        rec.damage, None,
        "the summary's count is met by read + skipped"
    );
    assert_eq!(rec.message_count, n - lost);
    let u = rec.unsupported.clone().expect("unsupported chunks");
    assert_eq!((u.chunks, u.messages), (patched as u64, lost));
    // the frames read are the full file's, less those of the skipped chunks
    assert!(rec.frames.len() < full.frames.len());
    assert!(rec.frames.iter().all(|f| full.frames.contains(f)));
    let (ok, out, _) = run(&["info", path(&odd)]);
    assert!(ok, "some messages read: info succeeds");
    assert!(out.contains(&format!("{} messages", n - lost)), "{out}");
    assert!(
        out.contains(&format!("NOT READ: {patched} chunks ({lost} messages)")),
        "{out}"
    );
    let out = dir.path().join("rec.mcap");
    let (ok, _, err) = run(&["recover", path(&odd), "--out", path(&out)]);
    assert!(ok, "{err}");
    let c = Recording::open(&out).expect("recovered");
    assert_eq!(
        (c.message_count, c.unsupported, c.damage),
        (n - lost, None, None)
    );
    let note = &c.metadata["recovery"]["unsupported_chunks"];
    assert!(
        note.starts_with(&format!("{patched} chunks ({lost} messages) not read")),
        "{note}"
    );
}
