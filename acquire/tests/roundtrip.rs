//! candump -> MCAP -> candump gives back the same frames and timestamps.

mod common;

use common::SinkFixture;
use hydrobench_acquire::candump::{Line, parse_line};
use hydrobench_acquire::reader::read_recording;
use hydrobench_acquire::source::{CandumpSource, Source, SourceEvent};

type TestResult = Result<(), Box<dyn std::error::Error>>;

#[test]
fn import_then_export_gives_back_every_line() -> TestResult {
    let dir = tempfile::tempdir()?;
    let log = dir.path().join("in.log");
    let text = common::every_kind_log();
    std::fs::write(&log, &text)?;
    let mcap = dir.path().join("run.mcap");
    let st = common::bin()
        .arg("import")
        .arg(&log)
        .arg("--out")
        .arg(&mcap)
        .output()?;
    assert!(
        st.status.success(),
        "import: {}",
        String::from_utf8_lossy(&st.stderr)
    );
    let back = dir.path().join("out.log");
    let st = common::bin()
        .arg("export")
        .arg(&mcap)
        .arg("--candump")
        .arg(&back)
        .output()?;
    assert!(
        st.status.success(),
        "export: {}",
        String::from_utf8_lossy(&st.stderr)
    );
    let got = std::fs::read_to_string(&back)?;
    // The log is written in candump's own layout, so the export is byte-identical.
    assert_eq!(got.lines().count(), text.lines().count());
    for (i, (g, w)) in got.lines().zip(text.lines()).enumerate() {
        assert_eq!(g, w, "line {}", i + 1);
    }
    // And frame by frame through the parser: same ids, payloads, kinds, timestamps.
    let frames = |t: &str| -> Vec<_> {
        t.lines()
            .filter_map(|l| match parse_line(l.as_bytes()) {
                Ok(Line::Frame { iface, frame, .. }) => Some((iface.to_owned(), frame)),
                _ => None,
            })
            .collect()
    };
    assert_eq!(frames(&got), frames(&text));
    assert_eq!(frames(&text).len(), 40 * 2 + 4 * 11);
    Ok(())
}

#[test]
fn library_round_trip_through_a_cursor_keeps_frames_and_drops() -> TestResult {
    let text = common::every_kind_log();
    let mut sink = SinkFixture::new().build()?;
    let mut src = CandumpSource::new(text.as_bytes(), false);
    let mut sent = Vec::new();
    while let Some(e) = src.next_event()? {
        match e {
            SourceEvent::Interface { name, .. } => {
                sink.add_interface(&name)?;
            }
            SourceEvent::Frame(f) => {
                sink.write_frame(&f)?;
                sent.push(f);
            }
            SourceEvent::Drop {
                t_ns,
                iface,
                dropped,
                total,
            } => sink.write_drop(t_ns, iface, dropped, total)?,
            other => panic!("unexpected {other:?}"),
        }
    }
    let bytes = sink.finish()?.into_inner();
    let rec = read_recording(&bytes)?;
    assert_eq!(rec.damage, None);
    assert_eq!(rec.interfaces, vec!["can0".to_owned(), "vcan1".to_owned()]);
    assert_eq!(rec.frames, sent);
    assert_eq!(rec.events.len(), 4);
    let acq = &rec.metadata["acquisition"];
    // 4 blocks x 2 error frames, one of them bus-off; 4 DROPCOUNT lines x 3 frames
    assert_eq!(acq["error_frames"], "8");
    assert_eq!(acq["bus_off"], "4");
    assert_eq!(acq["kernel_drops"], "12");
    // unknown ids: 7FF, 126, 333, 334, 1ABCDE00 (remote frames are not decoded)
    assert_eq!(acq["unknown_ids"], "126,333,334,7FF,1ABCDE00");
    let decoder = rec.decoder()?;
    assert_eq!(decoder.messages().len(), 6);
    Ok(())
}

#[test]
fn import_reads_standard_input() -> TestResult {
    use std::io::Write;
    let dir = tempfile::tempdir()?;
    let mcap = dir.path().join("stdin.mcap");
    let mut child = common::bin()
        .args(["import", "-", "--out"])
        .arg(&mcap)
        .stdin(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()?;
    child
        .stdin
        .take()
        .ok_or("stdin")?
        .write_all(common::every_kind_log().as_bytes())?;
    let out = child.wait_with_output()?;
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let rec = hydrobench_acquire::reader::Recording::open(&mcap)?;
    assert_eq!(rec.frames.len(), 124);
    assert_eq!(rec.metadata["run"]["source"], "candump:-");
    // error frames are counted apart from data frames with the same number
    assert_eq!(rec.metadata["acquisition"]["frames.can0.ERR00000040"], "4");
    Ok(())
}
