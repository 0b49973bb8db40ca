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

#[test]
fn unknown_compression_is_unsupported_and_info_and_recover_fail() {
    let dir = tempfile::tempdir().expect("tempdir");
    let (_, lz4, _) = twins(dir.path());
    // every chunk's compression field "lz4" -> "lz9" (same length): no chunk can be read
    let mut bytes = std::fs::read(&lz4).expect("lz4 file");
    let mut patched = 0;
    for k in 0..bytes.len().saturating_sub(7) {
        if &bytes[k..k + 7] == b"\x03\0\0\0lz4" {
            bytes[k + 6] = b'9';
            patched += 1;
        }
    }
    assert!(patched > 1, "{patched} chunks");
    let odd = dir.path().join("lz9.mcap");
    std::fs::write(&odd, &bytes).expect("write");
    let o = common::bin()
        .args(["info", path(&odd)])
        .output()
        .expect("info");
    assert!(
        !o.status.success(),
        "info must fail when nothing is readable"
    );
    let all = format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(all.contains("\"lz9\" is not supported"), "{all}");
    let out = dir.path().join("rec.mcap");
    let o = common::bin()
        .args(["recover", path(&odd), "--out", path(&out)])
        .output()
        .expect("recover");
    assert!(
        !o.status.success(),
        "recover must fail when nothing is readable"
    );
}
