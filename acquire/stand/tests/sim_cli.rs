//! `hydrobench-sim` as a program: what `hydrobench-acquire sim` runs. (Being an
//! integration test of this package also makes `cargo test --workspace` build the binary
//! the recorder's own tests reach through `hydrobench-acquire sim`.)

use std::process::Command;

fn sim() -> Command {
    Command::new(env!("CARGO_BIN_EXE_hydrobench-sim"))
}

#[test]
fn a_candump_log_starts_at_the_given_time_with_the_stands_first_frame() {
    let dir = tempfile::tempdir().expect("temp dir");
    let log = dir.path().join("sim.log");
    let o = sim()
        .args(["--cycles", "1", "--start", "1700000000.5", "--candump"])
        .arg(&log)
        .output()
        .expect("hydrobench-sim runs");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = std::fs::read_to_string(&log).expect("the log");
    let first = text.lines().next().expect("a first line");
    // candump -l: "(seconds.micros) iface id#data"; the first frame is sent at --start
    // (message 0 of stand.dbc at phase 0), on the default interface name can0.
    assert!(first.starts_with("(1700000000.500000) can0 "), "{first}");
    // one bench cycle of the stand's DBC rates: every line a frame, tens of thousands
    let frames = text.lines().count();
    assert!(frames > 10_000, "{frames} frames");
    assert!(text.lines().all(|l| l.starts_with('(') && l.contains('#')));
    // the same command again is refused: the log exists and is left as it was
    let o = sim()
        .args(["--cycles", "1", "--candump"])
        .arg(&log)
        .output()
        .expect("hydrobench-sim runs");
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("exists: refusing to overwrite it"));
    assert_eq!(std::fs::read_to_string(&log).expect("the log"), text);
}
