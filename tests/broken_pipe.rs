//! A reader that goes away early (`hydrobench table1 x.csv | head -1`) ends the command
//! quietly with exit 0, as ripgrep does: every command writes through one stdout writer that
//! returns io errors, and `main` recognises the closed pipe once. The old `println!` panicked
//! ("failed printing to stdout: Broken pipe") and exited 101.

use std::io::{BufRead, BufReader};
use std::process::{Child, Command, Stdio};

/// `hydrobench table1 tests/data/table1-peaks.csv` with stdout and stderr piped to us.
fn table1() -> Child {
    Command::new(env!("CARGO_BIN_EXE_hydrobench"))
        .args(["table1", "tests/data/table1-peaks.csv"])
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("the hydrobench binary starts")
}

/// Reads `lines` lines of the child's stdout, closes the pipe, and returns the exit code and
/// stderr.
fn close_after(mut child: Child, lines: usize) -> (Option<i32>, String) {
    let stdout = child.stdout.take().expect("stdout is piped");
    let mut reader = BufReader::new(stdout);
    for _ in 0..lines {
        let mut line = String::new();
        reader.read_line(&mut line).expect("a line of the table");
        assert!(line.starts_with("Name"), "first line {line:?}");
    }
    drop(reader);
    let out = child.wait_with_output().expect("the child ends");
    (
        out.status.code(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn table1_into_a_reader_that_closes_after_the_first_line_exits_0_quietly() {
    assert_quiet_exit_0(close_after(table1(), 1));
}

/// The reader is gone before the first line is written (`| head -0`, a pager quit at once):
/// every write fails, deterministically. The old code panicked here.
#[test]
fn table1_into_a_reader_that_is_already_gone_exits_0_quietly() {
    assert_quiet_exit_0(close_after(table1(), 0));
}

/// Exit 0, no panic, nothing on stderr: a closed pipe is not an error.
fn assert_quiet_exit_0((code, stderr): (Option<i32>, String)) {
    assert!(!stderr.contains("panicked"), "{stderr}");
    assert_eq!(code, Some(0), "{stderr}");
    assert!(stderr.is_empty(), "a closed pipe is not an error: {stderr}");
}
