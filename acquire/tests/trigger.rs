//! Triggered recording (`--trigger`) and SIGHUP, without a bus: `import` of constructed
//! candump logs, the spans checked frame by frame against the log with bounds computed by
//! hand in the comments; the bad inputs of docs/bad-input.md's trigger rows.

mod common;

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

use hydrobench_acquire::frame::Frame;
use hydrobench_acquire::reader::Recording;

type TestResult = Result<(), Box<dyn std::error::Error>>;

/// The log's first frame time: 1000 s after the epoch \[ns\].
const T0_NS: u64 = 1_000_000_000_000;

/// 100 PressuresBoom frames (0x101) every 10 ms from 1000 s, P_Piston 10 MPa except
/// 20 MPa at k = 30..=34 and 16 MPa at k = 70 (P_Rod 0.5 MPa throughout), and between them
/// an id the DBC does not know (0x7FF, at k * 10 ms + 5 ms): raw frames the trigger must
/// keep in its spans as well.
fn pulses_log() -> String {
    let mut s = String::new();
    for k in 0..100u64 {
        let p_kpa: u16 = match k {
            30..=34 => 20_000,
            70 => 16_000,
            _ => 10_000,
        };
        let [lo, hi] = p_kpa.to_le_bytes();
        let us = k * 10_000;
        s += &format!(
            "(1000.{us:06}) can0 101#{lo:02X}{hi:02X}F401000F0000\n(1000.{:06}) can0 7FF#{k:02X}\n",
            us + 5_000
        );
    }
    s
}

/// The frames of `log` (every line) as (t_ns, id, first byte).
fn log_frames(log: &str) -> Vec<(u64, u32, u8)> {
    log.lines()
        .map(|l| {
            let (t, rest) = l[1..].split_once(") can0 ").expect("a candump line");
            let (s, us) = t.split_once('.').expect("seconds.micros");
            let t_ns = s.parse::<u64>().expect("s") * 1_000_000_000
                + us.parse::<u64>().expect("us") * 1_000;
            let (id, data) = rest.split_once('#').expect("id#data");
            let id = u32::from_str_radix(id, 16).expect("hex id");
            let b0 = u8::from_str_radix(&data[..2], 16).expect("hex byte");
            (t_ns, id, b0)
        })
        .collect()
}

fn frames_of(rec: &Recording) -> Vec<(u64, u32, u8)> {
    rec.frames
        .iter()
        .map(|f: &Frame| (f.t_ns, f.id, f.data[0]))
        .collect()
}

/// The lines of `log` with `from_ms <= t - 1000 s <= to_ms`.
fn between(log: &str, from_ms: u64, to_ms: u64) -> Vec<(u64, u32, u8)> {
    let (a, b) = (T0_NS + from_ms * 1_000_000, T0_NS + to_ms * 1_000_000);
    log_frames(log)
        .into_iter()
        .filter(|f| (a..=b).contains(&f.0))
        .collect()
}

fn import(
    dir: &Path,
    log: &str,
    out: &str,
    args: &[&str],
) -> Result<std::process::Output, Box<dyn std::error::Error>> {
    let path = dir.join("in.log");
    std::fs::write(&path, log)?;
    Ok(common::bin()
        .arg("import")
        .arg(&path)
        .arg("--out")
        .arg(dir.join(out))
        .args(args)
        .output()?)
}

fn stderr(o: &std::process::Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

#[test]
fn a_rising_edge_writes_one_file_per_span_frame_by_frame() -> TestResult {
    let dir = tempfile::tempdir()?;
    let log = pulses_log();
    let o = import(
        dir.path(),
        &log,
        "run.mcap",
        &[
            "--trigger",
            "rising p_piston > 150bar",
            "--pre",
            "50ms",
            "--post",
            "0.1s",
        ],
    )?;
    assert!(o.status.success(), "{}", stderr(&o));
    // Rising edges at k = 30 (300 ms) and k = 70 (700 ms); 150 bar = 15 MPa. Spans
    // [300 - 50, 300 + 100] and [700 - 50, 700 + 100] ms, both ends included.
    let one = Recording::open(dir.path().join("run-001.mcap"))?;
    let two = Recording::open(dir.path().join("run-002.mcap"))?;
    assert!(!dir.path().join("run-003.mcap").exists());
    assert!(
        !dir.path().join("run.mcap").exists(),
        "outside discarded: no whole file"
    );
    assert_eq!(frames_of(&one), between(&log, 250, 400));
    assert_eq!(frames_of(&two), between(&log, 650, 800));
    // 16 PressuresBoom frames (k = 25..=40) and 15 unknown ones (k = 25..=39) in the first
    assert_eq!(one.frames.len(), 31);
    for (n, rec) in [(1, &one), (2, &two)] {
        assert_eq!(rec.damage, None);
        let run = &rec.metadata["run"];
        assert_eq!(run["trigger.condition"], "rising p_piston > 150bar");
        assert_eq!(run["trigger.outside"], "discarded");
        assert_eq!(run["trigger.pre_s"], "0.05");
        assert_eq!(run["trigger.span"], n.to_string());
        assert_eq!(rec.metadata["trigger"]["triggers"], "1");
    }
    assert_eq!(
        one.metadata["trigger"]["first_trigger_ns"],
        (T0_NS + 300_000_000).to_string()
    );
    // every frame is in a span or counted as discarded; when the second span closes (its
    // post window passed) the frames before it outside both are counted: k = 0..=24 of
    // each id (50), PressuresBoom k = 41..=64 (24) and 0x7FF k = 40..=64 (25)
    assert_eq!(two.metadata["trigger"]["discarded_frames_so_far"], "99");
    assert_eq!(one.metadata["trigger"]["discarded_frames_so_far"], "50");
    Ok(())
}

#[test]
fn a_level_condition_extends_its_span_while_it_holds() -> TestResult {
    let dir = tempfile::tempdir()?;
    let log = pulses_log();
    let o = import(
        dir.path(),
        &log,
        "lvl.mcap",
        &[
            "--trigger",
            "p_piston > 15MPa and p_rod < 1MPa",
            "--pre",
            "50ms",
            "--post",
            "100ms",
        ],
    )?;
    assert!(o.status.success(), "{}", stderr(&o));
    // Holds at k = 30..=34 (300..340 ms) and at k = 70: spans [250, 440] and [650, 800] ms
    let one = Recording::open(dir.path().join("lvl-001.mcap"))?;
    let two = Recording::open(dir.path().join("lvl-002.mcap"))?;
    assert_eq!(frames_of(&one), between(&log, 250, 440));
    assert_eq!(frames_of(&two), between(&log, 650, 800));
    assert_eq!(one.metadata["trigger"]["triggers"], "5");
    Ok(())
}

#[test]
fn keeping_the_outside_writes_the_whole_stream_beside_the_spans() -> TestResult {
    let dir = tempfile::tempdir()?;
    let log = pulses_log();
    let o = import(
        dir.path(),
        &log,
        "keep.mcap",
        &[
            "--trigger",
            "falling p_piston > 15MPa",
            "--pre",
            "0s",
            "--post",
            "20ms",
            "--outside",
            "keep",
        ],
    )?;
    assert!(o.status.success(), "{}", stderr(&o));
    // Falling edges at k = 35 (350 ms) and k = 71 (710 ms): spans [350, 370], [710, 730] ms
    let whole = Recording::open(dir.path().join("keep.mcap"))?;
    assert_eq!(frames_of(&whole), log_frames(&log));
    assert_eq!(whole.metadata["run"]["trigger.outside"], "kept");
    assert_eq!(whole.metadata["trigger_summary"]["spans"], "2");
    let one = Recording::open(dir.path().join("keep-001.mcap"))?;
    let two = Recording::open(dir.path().join("keep-002.mcap"))?;
    assert_eq!(frames_of(&one), between(&log, 350, 370));
    assert_eq!(frames_of(&two), between(&log, 710, 730));
    Ok(())
}

/// The `/events` messages of a recording whose `source` is `trigger`: (log time, text).
fn trigger_marks(path: &Path) -> Result<Vec<(u64, String)>, Box<dyn std::error::Error>> {
    let bytes = std::fs::read(path)?;
    let mut out = Vec::new();
    for m in mcap::MessageStream::new(&bytes)? {
        let m = m?;
        if m.channel.topic != "/events" {
            continue;
        }
        let v: serde_json::Value = serde_json::from_slice(&m.data)?;
        if v["source"] == "trigger" {
            assert_eq!(v["kind"], "mark");
            out.push((
                m.log_time,
                v["text"].as_str().unwrap_or_default().to_owned(),
            ));
        }
    }
    out.sort();
    Ok(out)
}

#[test]
fn trigger_mark_writes_markers_into_one_file() -> TestResult {
    let dir = tempfile::tempdir()?;
    let log = pulses_log();
    let args = [
        "--trigger",
        "rising p_piston > 15MPa",
        "--pre",
        "50ms",
        "--post",
        "100ms",
        "--trigger-mark",
    ];
    let o = import(dir.path(), &log, "marks.mcap", &args)?;
    assert!(o.status.success(), "{}", stderr(&o));
    let path = dir.path().join("marks.mcap");
    let rec = Recording::open(&path)?;
    // every frame kept (the default with --trigger-mark), the spans of the first test marked
    assert_eq!(frames_of(&rec), log_frames(&log));
    assert_eq!(rec.metadata["run"]["trigger.mode"], "marks");
    let ms = |m: u64| T0_NS + m * 1_000_000;
    assert_eq!(
        trigger_marks(&path)?,
        [
            (ms(250), "trigger span 1 start".to_owned()),
            (ms(400), "trigger span 1 end".to_owned()),
            (ms(650), "trigger span 2 start".to_owned()),
            (ms(800), "trigger span 2 end".to_owned()),
        ]
    );
    // discarding the outside: one file with the spans' frames only, marked the same
    let mut args = args.to_vec();
    args.extend(["--outside", "discard"]);
    let o = import(dir.path(), &log, "only.mcap", &args)?;
    assert!(o.status.success(), "{}", stderr(&o));
    let only = dir.path().join("only.mcap");
    let rec = Recording::open(&only)?;
    let mut want = between(&log, 250, 400);
    want.extend(between(&log, 650, 800));
    assert_eq!(frames_of(&rec), want);
    assert_eq!(rec.metadata["trigger_summary"]["discarded_frames"], "138");
    assert_eq!(trigger_marks(&only)?.len(), 4);
    Ok(())
}

/// Bad input: exit 2 with the message, no file written, no panic.
fn refused(args: &[&str], needles: &[&str]) -> TestResult {
    let dir = tempfile::tempdir()?;
    let o = import(dir.path(), &pulses_log(), "bad.mcap", args)?;
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{err}");
    for n in needles {
        assert!(err.contains(n), "{n:?} not in {err}");
    }
    let left: Vec<PathBuf> = std::fs::read_dir(dir.path())?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "mcap"))
        .collect();
    assert!(left.is_empty(), "{left:?}");
    Ok(())
}

#[test]
fn an_unknown_role_in_a_trigger_is_refused() -> TestResult {
    refused(
        &["--trigger", "p_boom > 15MPa"],
        &[
            "error: trigger: \"p_boom > 15MPa\": unknown role \"p_boom\"; the stand's roles are ",
            "p_piston",
        ],
    )
}

#[test]
fn a_unit_that_does_not_fit_the_role_is_refused() -> TestResult {
    refused(
        &["--trigger", "p_piston > 15deg"],
        &["unit \"deg\" does not fit p_piston, which is in MPa (use MPa, bar, kPa, Pa)"],
    )
}

#[test]
fn a_pre_window_longer_than_the_ring_buffer_is_refused() -> TestResult {
    refused(
        &["--trigger", "cycle", "--pre", "2m"],
        &["trigger: --pre 2m: the ring buffer keeps at most 60 s before a trigger"],
    )
}

#[test]
fn a_malformed_trigger_is_refused() -> TestResult {
    refused(
        &["--trigger", "p_piston >> 15MPa"],
        &[
            "after p_piston >: expected a number with a unit of p_piston (MPa, bar, kPa, Pa), e.g. 15MPa, found \">\"",
        ],
    )?;
    refused(
        &["--trigger", "p_piston > 15MPa nand phi > 1rad"],
        &["expected `and`, `or` or the end after 15MPa, found \"nand\""],
    )
}

#[test]
fn sighup_closes_the_file_and_starts_the_next_one() -> TestResult {
    let dir = tempfile::tempdir()?;
    let fifo = dir.path().join("in.fifo");
    let made = Command::new("mkfifo").arg(&fifo).status()?;
    assert!(made.success());
    let out = dir.path().join("hup.mcap");
    let child = common::bin()
        .arg("import")
        .arg(&fifo)
        .arg("--out")
        .arg(&out)
        .stderr(Stdio::piped())
        .spawn()?;
    // 40,000 frames (2.2 MB) in two halves: the first is more than the pipe and the
    // reader's buffers hold, so once it is written the recorder has recorded frames of
    // it; SIGHUP then splits the stream wherever the recorder is
    let line = |k: u64| {
        format!(
            "({}.{:06}) can0 101#{:02X}{:02X}F401000F0000\n",
            1000 + k / 1000,
            (k % 1000) * 1000,
            k & 0xFF,
            (k >> 8) & 0xFF
        )
    };
    let mut w = std::fs::OpenOptions::new().write(true).open(&fifo)?;
    let first: String = (0..20_000).map(line).collect();
    w.write_all(first.as_bytes())?;
    let hup = Command::new("kill")
        .args(["-HUP", &child.id().to_string()])
        .status()?;
    assert!(hup.success());
    let second: String = (20_000..40_000).map(line).collect();
    w.write_all(second.as_bytes())?;
    drop(w);
    let o = child.wait_with_output()?;
    let err = stderr(&o);
    assert!(o.status.success(), "{err}");
    assert!(err.contains("SIGHUP: started the next file"), "{err}");
    // the first file under its name, the next as a rotation names it; both complete
    let a = Recording::open(&out)?;
    let b = Recording::open(dir.path().join("hup-001.mcap"))?;
    for r in [&a, &b] {
        assert_eq!(r.damage, None);
        assert!(r.metadata.contains_key("acquisition"));
        assert_eq!(
            r.metadata["acquisition"]["frames"],
            r.frames.len().to_string()
        );
    }
    assert!(
        !a.frames.is_empty(),
        "the first file holds the frames before SIGHUP"
    );
    // every frame once, in order, across the two files
    let key = |f: &Frame| u64::from(f.data[0]) | u64::from(f.data[1]) << 8;
    let all: Vec<u64> = a.frames.iter().chain(&b.frames).map(key).collect();
    let want: Vec<u64> = (0..40_000).map(|k| k & 0xFFFF).collect();
    assert_eq!(all, want);
    Ok(())
}

/// The flags of `data/systemd/hydrobench-acquire.service`'s ExecStart, its `--out` moved
/// into `dir`.
fn unit_args(dir: &Path) -> Result<Vec<String>, Box<dyn std::error::Error>> {
    let unit = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../data/systemd/hydrobench-acquire.service"),
    )?;
    let exec = unit
        .replace("\\\n", " ")
        .lines()
        .find_map(|l| l.strip_prefix("ExecStart=").map(str::to_owned))
        .ok_or("no ExecStart= in the unit")?;
    let mut words = exec.split_whitespace().map(str::to_owned);
    assert_eq!(
        words.next().as_deref(),
        Some("/usr/local/bin/hydrobench-acquire")
    );
    Ok(words
        .map(|w| match w.strip_prefix("/var/lib/hydrobench/runs/") {
            Some(name) => dir.join(name).display().to_string(),
            None => w,
        })
        .collect())
}

#[test]
fn the_systemd_units_command_line_is_the_recorders() -> TestResult {
    let dir = tempfile::tempdir()?;
    let args = unit_args(dir.path())?;
    assert_eq!(args[..3], ["record", "--iface", "can0"]);
    assert!(args.contains(&"--rotate-duration".to_owned()), "{args:?}");
    // every flag parses: the recorder gets as far as the bus (this kernel has no CAN, or
    // no can0) and says so with exit 2, having written nothing
    let o = common::bin().args(&args).output()?;
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        !err.contains("unexpected argument") && !err.contains("Usage:"),
        "{err}"
    );
    assert!(err.contains("can0"), "{err}");
    assert_eq!(std::fs::read_dir(dir.path())?.count(), 0);
    Ok(())
}

#[test]
fn a_tare_with_a_trigger_is_refused() -> TestResult {
    refused(
        &["--trigger", "p_piston > 15MPa", "--tare", "p_piston"],
        &[
            "error: --tare with --trigger: the zeros are measured over the first frames of a recording",
        ],
    )
}
