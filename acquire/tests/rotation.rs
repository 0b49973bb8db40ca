//! Rotation: every file is a complete recording, together they hold every frame.

mod common;

use hydrobench_acquire::reader::Recording;

#[test]
fn rotation_by_duration_splits_into_complete_files() -> Result<(), Box<dyn std::error::Error>> {
    let dir = tempfile::tempdir()?;
    let log = dir.path().join("in.log");
    let text = common::every_kind_log();
    std::fs::write(&log, &text)?;
    let out = dir.path().join("run.mcap");
    // the log spans 39 ms of frame time; 10 ms per file -> 4 files (0-9, 10-19, 20-29, 30-39 ms)
    let o = common::bin()
        .arg("import")
        .arg(&log)
        .arg("--out")
        .arg(&out)
        .args(["--rotate-duration", "0.01"])
        .output()?;
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let mut total = 0;
    for n in 0..4 {
        let rec = Recording::open(dir.path().join(format!("run-{n:03}.mcap")))?;
        assert_eq!(rec.damage, None);
        assert!(rec.metadata.contains_key("run") && rec.metadata.contains_key("acquisition"));
        assert_eq!(rec.attachments.len(), 2);
        let first = rec.frames.first().ok_or("empty file")?.t_ns;
        let last = rec.frames.last().ok_or("empty file")?.t_ns;
        assert!(
            last - first < 10_000_000,
            "file {n} spans {} ns",
            last - first
        );
        assert_eq!(
            rec.metadata["acquisition"]["frames"],
            rec.frames.len().to_string()
        );
        total += rec.frames.len();
    }
    assert!(!dir.path().join("run-004.mcap").exists());
    // 40 x 2 pressure frames + 4 blocks x 11 other frames
    assert_eq!(total, 124);
    Ok(())
}
