//! A reader that goes away (`hydrobench-acquire info x.mcap | head -c1`) ends every command
//! quietly with exit 0: no panic, no error message.

mod common;

use std::io::Read;
use std::path::Path;
use std::process::{Command, Output, Stdio};

use common::SinkFixture;
use hydrobench_acquire::frame::Frame;

type TestResult = Result<(), Box<dyn std::error::Error>>;

/// `cmd` with its stdout a pipe whose reader takes `read` bytes (none: it is closed before
/// the command starts) and goes away, as `head -c1` does.
fn into_closed_pipe(mut cmd: Command, read: usize) -> Result<Output, Box<dyn std::error::Error>> {
    let (mut reader, writer) = std::io::pipe()?;
    cmd.stdout(writer).stderr(Stdio::piped());
    if read == 0 {
        drop(reader);
        return Ok(cmd.output()?);
    }
    let child = cmd.spawn()?;
    // The command holds the write end until it is dropped: then only the child has it.
    drop(cmd);
    let mut head = vec![0; read];
    reader.read_exact(&mut head)?;
    drop(reader);
    Ok(child.wait_with_output()?)
}

/// Asserts exit 0 and nothing on stderr but what `allowed` accepts.
fn assert_quiet(o: &Output, what: &str, allowed: &dyn Fn(&str) -> bool) {
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(0), "{what}: {err}");
    for line in err.lines() {
        assert!(allowed(line), "{what}: {line:?} on stderr: {err}");
    }
}

/// 20 000 frames: a candump log of about 900 kB, more than a pipe holds.
fn recording(path: &Path) -> TestResult {
    let mut sink = SinkFixture::new().with_interface("can0").build()?;
    for k in 0..20_000u64 {
        let raw = (k % 40_000) as u16;
        sink.write_frame(&Frame::data(
            1_700_000_000_000_000_000 + k * 1_000_000,
            0,
            0x101,
            &[raw as u8, (raw >> 8) as u8, 0, 0, 0, 0, 0, 0],
        ))?;
    }
    std::fs::write(path, sink.finish()?.into_inner())?;
    Ok(())
}

#[test]
fn info_into_a_closed_pipe_exits_quietly() -> TestResult {
    let dir = tempfile::tempdir()?;
    let mcap = dir.path().join("run.mcap");
    recording(&mcap)?;
    for json in [false, true] {
        let mut cmd = common::bin();
        cmd.arg("info").arg(&mcap);
        if json {
            cmd.arg("--json");
        }
        let o = into_closed_pipe(cmd, 0)?;
        assert_quiet(&o, &format!("info, json {json}"), &|_| false);
    }
    Ok(())
}

#[test]
fn export_into_a_closed_pipe_exits_quietly() -> TestResult {
    let dir = tempfile::tempdir()?;
    let mcap = dir.path().join("run.mcap");
    recording(&mcap)?;
    let mut cmd = common::bin();
    cmd.arg("export")
        .arg(&mcap)
        .args(["--candump", "/dev/stdout"]);
    let o = into_closed_pipe(cmd, 1)?;
    assert_quiet(&o, "export", &|_| false);
    Ok(())
}

#[test]
fn sim_into_a_closed_pipe_exits_quietly() -> TestResult {
    let mut cmd = common::bin();
    cmd.args(["sim", "--cycles", "1", "--candump", "/dev/stdout"]);
    let o = into_closed_pipe(cmd, 1)?;
    assert_quiet(&o, "sim", &|_| false);
    Ok(())
}
