//! Faults with real processes, no mocks: the recorder (`hydrobench-acquire import -`
//! fed by a slow pipe, as `candump -l | hydrobench-acquire import -` on the bench) is
//! killed, terminated, interrupted, runs out of disk, or loses its source.
//!
//! Run: `cargo test --release -p hydrobench-acquire --test faults` (the disk-full test
//! mounts a tmpfs, so it needs root; it fails, never skips, when it cannot).
//!
//! Every child has a timeout: a hang is a failure, not a stuck CI job.

mod common;

use hydrobench_model::noise::Rng;
use std::io::{Read, Write};
use std::path::{Path, PathBuf};
use std::process::{Child, ChildStdin, Command, ExitStatus, Stdio};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use hydrobench_acquire::candump::{Line, parse_line};
use hydrobench_acquire::frame::Frame;
use hydrobench_acquire::reader::{Recording, read_recording};

type TestResult = Result<(), Box<dyn std::error::Error>>;

/// Longest any child may run before the test calls it hung.
const TIMEOUT: Duration = Duration::from_secs(30);

/// The chunk flush interval the recorder is started with [ms].
const FLUSH_MS: u64 = 200;

/// How late a chunk may close after its flush interval on this shared CI machine:
/// the recorder closes a chunk when the first frame after the interval arrives (1 ms
/// later at the stand's 1 kHz), plus scheduling delays of a loaded 2-core runner.
const SLACK_MS: u64 = 250;

/// Kill, terminate and interrupt runs per test.
const RUNS: usize = 50;

/// `n` candump lines as the stand sends them: PressuresBoom at 1 kHz (frame time 1 ms
/// apart), a PressuresSupply every 10th line, distinct payloads so that every frame
/// can be told apart.
fn source_log(n: usize) -> Vec<String> {
    (0..n as u64)
        .map(|k| {
            let t_us = 1_700_000_000_000_000u64 + k * 1_000;
            let (sec, us) = (t_us / 1_000_000, t_us % 1_000_000);
            let a = (k * 7919 % 40_000) as u16;
            let b = (k % 65_536) as u16;
            if k % 10 == 9 {
                format!(
                    "({sec:010}.{us:06}) can0 102#{:02X}{:02X}{:02X}{:02X}07000000",
                    a >> 8,
                    a & 0xFF,
                    b >> 8,
                    b & 0xFF
                )
            } else {
                format!(
                    "({sec:010}.{us:06}) can0 101#{:02X}{:02X}{:02X}{:02X}0{:X}000000",
                    a & 0xFF,
                    a >> 8,
                    b & 0xFF,
                    b >> 8,
                    k % 16
                )
            }
        })
        .collect()
}

/// The frames of `lines` as the parser reads them (interface 0).
fn frames_of(lines: &[String]) -> Vec<Frame> {
    lines
        .iter()
        .map(|l| match parse_line(l.as_bytes()) {
            Ok(Line::Frame { frame, .. }) => frame,
            other => panic!("fixture line {l:?}: {other:?}"),
        })
        .collect()
}

/// Uniform in [lo, hi) milliseconds, from a seeded generator so that the "random" moments
/// are the same on every run.
fn ms(rng: &mut Rng, lo: u64, hi: u64) -> Duration {
    Duration::from_millis(lo + rng.next_u64() % (hi - lo))
}

/// `hydrobench-acquire import - --out <out>` with stdin piped and stderr captured.
fn spawn_import(out: &Path, extra: &[&str]) -> Result<Child, Box<dyn std::error::Error>> {
    Ok(common::bin()
        .args(["import", "-", "--out"])
        .arg(out)
        .args(["--flush-ms", &FLUSH_MS.to_string()])
        .args(extra)
        .stdin(Stdio::piped())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()?)
}

/// Feeds `lines` into `stdin` at the stand's rate (10 lines every 10 ms), then keeps
/// the pipe open for `hold` (a quiet bus) unless `hold` is zero. Stops at the first
/// write error (the reader is gone). Returns when each line was handed to the pipe.
fn slow_writer(
    mut stdin: ChildStdin,
    lines: Vec<String>,
    hold: Duration,
) -> JoinHandle<Vec<Instant>> {
    std::thread::spawn(move || {
        let mut written = Vec::with_capacity(lines.len());
        let start = Instant::now();
        for (i, batch) in lines.chunks(10).enumerate() {
            let due = start + Duration::from_millis(10 * i as u64);
            if let Some(d) = due.checked_duration_since(Instant::now()) {
                std::thread::sleep(d);
            }
            let text: String = batch.iter().map(|l| format!("{l}\n")).collect();
            if stdin.write_all(text.as_bytes()).is_err() {
                return written;
            }
            let now = Instant::now();
            written.extend(std::iter::repeat_n(now, batch.len()));
        }
        std::thread::sleep(hold);
        written
    })
}

/// Waits for `child` at most [`TIMEOUT`]; kills it and fails when it hangs. Returns the
/// exit status and everything it wrote to stderr.
fn wait(mut child: Child, what: &str) -> (ExitStatus, String) {
    let mut stderr = child.stderr.take().expect("stderr is piped");
    let reader = std::thread::spawn(move || {
        let mut s = String::new();
        let _ = stderr.read_to_string(&mut s);
        s
    });
    let deadline = Instant::now() + TIMEOUT;
    let status = loop {
        match child.try_wait() {
            Ok(Some(status)) => break status,
            Ok(None) if Instant::now() < deadline => std::thread::sleep(Duration::from_millis(5)),
            Ok(None) => {
                let _ = child.kill();
                let _ = child.wait();
                panic!("{what}: hydrobench-acquire still running after {TIMEOUT:?} (hang); killed");
            }
            Err(e) => panic!("{what}: waiting for the child: {e}"),
        }
    };
    (status, reader.join().unwrap_or_default())
}

/// Sends `signal` (TERM, INT) with kill(1): the workspace denies unsafe code, so no libc.
fn signal(child: &Child, signal: &str) {
    let ok = Command::new("kill")
        .args(["-s", signal, &child.id().to_string()])
        .status()
        .is_ok_and(|s| s.success());
    assert!(ok, "kill -s {signal} {} failed", child.id());
}

/// Asserts that `got` is exactly the first `got.len()` frames of `source`.
fn assert_prefix(got: &[Frame], source: &[Frame], what: &str) {
    assert!(
        got.len() <= source.len(),
        "{what}: more frames than the source"
    );
    if let Some(i) = (0..got.len()).find(|&i| got[i] != source[i]) {
        panic!(
            "{what}: frame {i} differs from the source: {:?} vs {:?}",
            got[i], source[i]
        );
    }
}

/// `hydrobench-acquire recover` as a process: the output is a valid indexed file (the
/// official `mcap` crate finds its summary, chunk indexes and statistics) with every
/// frame of the damaged input.
fn assert_recovers(damaged: &Path, rec: &Recording, what: &str) -> TestResult {
    let fixed = damaged.with_extension("fixed.mcap");
    let child = common::bin()
        .arg("recover")
        .arg(damaged)
        .arg("--out")
        .arg(&fixed)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()?;
    let (status, err) = wait(child, what);
    assert!(status.success(), "{what}: recover failed: {err}");
    let bytes = std::fs::read(&fixed)?;
    let summary = mcap::Summary::read(&bytes)?.ok_or("recovered file has no summary")?;
    let stats = summary.stats.ok_or("recovered file has no statistics")?;
    assert_eq!(
        stats.message_count, rec.message_count,
        "{what}: recovered message count"
    );
    if rec.message_count > 0 {
        assert!(!summary.chunk_indexes.is_empty(), "{what}: no chunk index");
    }
    let back = read_recording(&bytes)?;
    assert_eq!(back.damage, None, "{what}: recovered file is damaged");
    assert_eq!(back.frames, rec.frames, "{what}: recovered frames");
    Ok(())
}

#[test]
fn sigkill_loses_at_most_the_flush_window() -> TestResult {
    let dir = tempfile::tempdir()?;
    let lines = source_log(2_000);
    let source = frames_of(&lines);
    let mut rng = Rng::new(0x9E37_79B9_7F4A_7C15);
    let (mut worst_ms, mut damaged, mut frames_total) = (0.0f64, 0, 0usize);
    for run in 0..RUNS {
        let what = format!("SIGKILL run {run}");
        let out = dir.path().join(format!("kill-{run}.mcap"));
        let mut child = spawn_import(&out, &[])?;
        let stdin = child.stdin.take().ok_or("stdin")?;
        let writer = slow_writer(stdin, lines.clone(), Duration::ZERO);
        std::thread::sleep(ms(&mut rng, 20, 1_600));
        let killed_at = Instant::now();
        child.kill()?;
        let (status, _) = wait(child, &what);
        assert!(!status.success(), "{what}: exited normally before the kill");
        let written = writer.join().map_err(|_| "writer thread panicked")?;
        let rec = match std::fs::read(&out) {
            Ok(bytes) => read_recording(&bytes)
                .map_err(|e| format!("{what}: the file is unreadable: {e}"))?,
            // killed before it created the file
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => Recording::default(),
            Err(e) => return Err(e.into()),
        };
        assert_prefix(&rec.frames, &source, &what);
        let kept = rec.frames.len();
        frames_total += kept;
        damaged += usize::from(rec.damage.is_some());
        // The loss window: how long before the kill the first missing frame was sent.
        if let Some(first_lost) = written.get(kept) {
            let window = killed_at.saturating_duration_since(*first_lost);
            worst_ms = worst_ms.max(window.as_secs_f64() * 1e3);
            assert!(
                window <= Duration::from_millis(FLUSH_MS + SLACK_MS),
                "{what}: frame {kept} was sent {window:?} before the kill and is lost \
                 (flush interval {FLUSH_MS} ms + {SLACK_MS} ms slack); {} frames sent",
                written.len()
            );
        }
        if out.exists() {
            assert_recovers(&out, &rec, &what)?;
        }
    }
    eprintln!(
        "SIGKILL: {RUNS} runs, {damaged} unfinished files, {frames_total} frames kept, \
         worst loss window {worst_ms:.1} ms (flush interval {FLUSH_MS} ms)"
    );
    Ok(())
}

/// One SIGTERM/SIGINT run: the file is complete (summary, `acquisition` counters), holds
/// every frame the recorder read, in order, and at least every frame sent 100 ms before
/// the signal (the recorder keeps up with 1 kHz easily).
fn stop_run(sig: &str, run: usize, delay: Duration, dir: &Path) -> TestResult {
    let what = format!("SIG{sig} run {run}");
    let lines = source_log(2_000);
    let source = frames_of(&lines);
    let out = dir.join(format!("{sig}-{run}.mcap"));
    let mut child = spawn_import(&out, &[])?;
    let stdin = child.stdin.take().ok_or("stdin")?;
    let writer = slow_writer(stdin, lines, Duration::ZERO);
    std::thread::sleep(delay);
    let signalled_at = Instant::now();
    signal(&child, sig);
    let (status, err) = wait(child, &what);
    let written = writer.join().map_err(|_| "writer thread panicked")?;
    assert!(status.success(), "{what}: exit {status}: {err}");
    assert!(
        err.contains("interrupted"),
        "{what}: no interruption notice: {err}"
    );
    let bytes = std::fs::read(&out)?;
    let rec = read_recording(&bytes)?;
    assert_eq!(rec.damage, None, "{what}: file not complete");
    assert!(mcap::Summary::read(&bytes)?.is_some(), "{what}: no summary");
    assert_prefix(&rec.frames, &source, &what);
    let counted: usize = rec
        .metadata
        .get("acquisition")
        .and_then(|m| m.get("frames"))
        .and_then(|v| v.parse().ok())
        .ok_or("no acquisition.frames")?;
    assert_eq!(rec.frames.len(), counted, "{what}: frames read vs written");
    let sent_before = written
        .iter()
        .filter(|t| signalled_at.saturating_duration_since(**t) >= Duration::from_millis(100))
        .count();
    assert!(
        rec.frames.len() >= sent_before,
        "{what}: {} frames in the file, {sent_before} were sent 100 ms before the signal",
        rec.frames.len()
    );
    Ok(())
}

#[test]
fn sigterm_and_sigint_lose_no_frame() -> TestResult {
    let dir = tempfile::tempdir()?;
    let mut rng = Rng::new(0xD1B5_4A32_D192_ED03);
    for sig in ["TERM", "INT"] {
        for run in 0..RUNS {
            stop_run(sig, run, ms(&mut rng, 150, 900), dir.path())?;
        }
        eprintln!("SIG{sig}: {RUNS} of {RUNS} runs complete, no frame lost");
    }
    Ok(())
}

/// On the bench the bus can be quiet (the stand idles between lifts) while the operator
/// stops the recorder: SIGTERM must end the run even when no line arrives.
#[test]
fn sigterm_stops_an_import_whose_stdin_is_idle() -> TestResult {
    let dir = tempfile::tempdir()?;
    let lines = source_log(300);
    let source = frames_of(&lines);
    let out = dir.path().join("idle.mcap");
    let mut child = spawn_import(&out, &[])?;
    let stdin = child.stdin.take().ok_or("stdin")?;
    // 300 lines in 0.3 s, then a quiet bus for longer than the timeout
    let writer = slow_writer(stdin, lines, TIMEOUT + Duration::from_secs(5));
    std::thread::sleep(Duration::from_millis(800));
    signal(&child, "TERM");
    let (status, err) = wait(child, "SIGTERM on idle stdin");
    assert!(status.success(), "exit {status}: {err}");
    let rec = read_recording(&std::fs::read(&out)?)?;
    assert_eq!(rec.damage, None);
    assert_eq!(rec.frames, source);
    drop(writer);
    Ok(())
}

/// After a burst the bus goes quiet (the stand idles between lifts): the frames of the
/// burst are older than the flush interval a second later and must be on disk then.
#[test]
fn sigkill_after_a_quiet_pipe_keeps_frames_older_than_the_flush_interval() -> TestResult {
    let dir = tempfile::tempdir()?;
    let lines = source_log(300);
    let source = frames_of(&lines);
    let out = dir.path().join("quiet.mcap");
    let mut child = spawn_import(&out, &[])?;
    let stdin = child.stdin.take().ok_or("stdin")?;
    // 300 lines in 0.3 s, then nothing for longer than the test waits
    let writer = slow_writer(stdin, lines, Duration::from_secs(5));
    std::thread::sleep(Duration::from_millis(300 + 4 * FLUSH_MS + SLACK_MS));
    child.kill()?;
    let (status, _) = wait(child, "SIGKILL on a quiet pipe");
    assert!(!status.success());
    let rec = read_recording(&std::fs::read(&out)?)?;
    assert_prefix(&rec.frames, &source, "quiet pipe");
    assert_eq!(
        rec.frames.len(),
        source.len(),
        "frames sent {} ms and more before the kill are lost",
        4 * FLUSH_MS + SLACK_MS
    );
    drop(writer);
    Ok(())
}

/// Mounts a 2 MiB tmpfs at `dir` (root only). Fails with a clear message otherwise.
struct Tmpfs(PathBuf);

impl Tmpfs {
    fn mount(dir: &Path) -> Tmpfs {
        let out = Command::new("mount")
            .args(["-t", "tmpfs", "-o", "size=2m", "tmpfs"])
            .arg(dir)
            .output();
        match out {
            Ok(o) if o.status.success() => Tmpfs(dir.to_owned()),
            Ok(o) => panic!(
                "the disk-full test needs a 2 MiB tmpfs: `mount -t tmpfs -o size=2m tmpfs {}` \
                 failed ({}): {} -- run the fault tests as root (CI does)",
                dir.display(),
                o.status,
                String::from_utf8_lossy(&o.stderr).trim()
            ),
            Err(e) => panic!("the disk-full test needs mount(8) to create a tmpfs: {e}"),
        }
    }
}

impl Drop for Tmpfs {
    fn drop(&mut self) {
        let _ = Command::new("umount").arg(&self.0).status();
    }
}

#[test]
fn disk_full_stops_with_an_error_and_keeps_closed_chunks() -> TestResult {
    let dir = tempfile::tempdir()?;
    // 120 000 frames with pseudo-random payloads: several MB of MCAP even with zstd
    let mut state = 0x1234_5678_9ABC_DEF1u64;
    let lines: Vec<String> = (0..120_000u64)
        .map(|k| {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            let t_us = 1_700_000_000_000_000u64 + k * 1_000;
            format!(
                "({:010}.{:06}) can0 101#{:016X}",
                t_us / 1_000_000,
                t_us % 1_000_000,
                state
            )
        })
        .collect();
    let source = frames_of(&lines);
    let log = dir.path().join("big.log");
    std::fs::write(
        &log,
        lines.iter().map(|l| format!("{l}\n")).collect::<String>(),
    )?;
    let mnt = dir.path().join("small");
    std::fs::create_dir(&mnt)?;
    let _tmpfs = Tmpfs::mount(&mnt);
    let out = mnt.join("run.mcap");
    let child = common::bin()
        .arg("import")
        .arg(&log)
        .arg("--out")
        .arg(&out)
        .args(["--flush-ms", "50"])
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()?;
    let (status, err) = wait(child, "disk full");
    assert_eq!(
        status.code(),
        Some(2),
        "exit status on a full disk: {status}: {err}"
    );
    assert!(
        err.contains("No space left on device"),
        "the error does not say the disk is full: {err}"
    );
    assert!(
        err.contains(&out.display().to_string()),
        "the error does not name the file: {err}"
    );
    let bytes = std::fs::read(&out)?;
    let rec = read_recording(&bytes)?;
    assert!(
        rec.damage.is_some(),
        "a file cut by a full disk reads as intact"
    );
    assert!(
        !rec.frames.is_empty(),
        "nothing kept of {} bytes",
        bytes.len()
    );
    assert_prefix(&rec.frames, &source, "disk full");
    eprintln!(
        "disk full: {} of {} frames kept in {} bytes; error: {}",
        rec.frames.len(),
        source.len(),
        bytes.len(),
        err.trim()
    );
    // recover writes elsewhere: the tmpfs is full
    let copy = dir.path().join("full.mcap");
    std::fs::copy(&out, &copy)?;
    assert_recovers(&copy, &rec, "disk full")
}

#[test]
fn stdin_closed_mid_line_ends_with_the_line_number() -> TestResult {
    let dir = tempfile::tempdir()?;
    let lines = source_log(500);
    let source = frames_of(&lines);
    let out = dir.path().join("cut.mcap");
    let mut child = spawn_import(&out, &[])?;
    let mut stdin = child.stdin.take().ok_or("stdin")?;
    let text: String = lines.iter().map(|l| format!("{l}\n")).collect();
    // the writer dies in the middle of line 501, after "(1700000000.000000) can0 10"
    let cut = format!("{text}{}", &lines[0][..27]);
    stdin.write_all(cut.as_bytes())?;
    drop(stdin);
    let (status, err) = wait(child, "stdin closed mid-line");
    assert_eq!(status.code(), Some(2), "{status}: {err}");
    assert!(err.contains("candump line 501"), "{err}");
    assert!(
        err.contains("500 frames before the error are kept"),
        "{err}"
    );
    let rec = read_recording(&std::fs::read(&out)?)?;
    assert_eq!(rec.damage, None);
    assert_eq!(rec.frames, source);
    Ok(())
}

#[test]
fn stdin_closed_between_lines_finishes_the_file() -> TestResult {
    let dir = tempfile::tempdir()?;
    let lines = source_log(700);
    let source = frames_of(&lines);
    let out = dir.path().join("closed.mcap");
    let mut child = spawn_import(&out, &[])?;
    let stdin = child.stdin.take().ok_or("stdin")?;
    let writer = slow_writer(stdin, lines, Duration::ZERO);
    writer.join().map_err(|_| "writer thread panicked")?; // drops stdin: EOF
    let (status, err) = wait(child, "stdin closed");
    assert!(status.success(), "{status}: {err}");
    assert!(err.contains("wrote"), "{err}");
    let rec = read_recording(&std::fs::read(&out)?)?;
    assert_eq!(rec.damage, None);
    assert_eq!(rec.frames, source);
    Ok(())
}

#[test]
fn log_file_truncated_while_importing_ends_cleanly() -> TestResult {
    let dir = tempfile::tempdir()?;
    let lines = source_log(400_000);
    let source = frames_of(&lines);
    let log = dir.path().join("growing.log");
    let text: String = lines.iter().map(|l| format!("{l}\n")).collect();
    std::fs::write(&log, &text)?;
    let out = dir.path().join("truncated.mcap");
    let child = common::bin()
        .arg("import")
        .arg(&log)
        .arg("--out")
        .arg(&out)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()?;
    // cut the log in the middle of a line while the import reads it
    std::thread::sleep(Duration::from_millis(150));
    let cut = text.len() as u64 / 3 + 5;
    std::fs::OpenOptions::new()
        .write(true)
        .open(&log)?
        .set_len(cut)?;
    let (status, err) = wait(child, "log truncated");
    assert!(
        status.code().is_some(),
        "killed by a signal: {status}: {err}"
    );
    assert_ne!(status.code(), Some(101), "panicked: {err}");
    assert!(!err.trim().is_empty(), "ended without a message");
    let rec = read_recording(&std::fs::read(&out)?)?;
    assert_eq!(rec.damage, None, "{err}");
    assert_prefix(&rec.frames, &source, "log truncated");
    eprintln!(
        "log truncated at byte {cut}: exit {status}, {} of {} frames imported; {}",
        rec.frames.len(),
        source.len(),
        err.trim()
    );
    Ok(())
}
