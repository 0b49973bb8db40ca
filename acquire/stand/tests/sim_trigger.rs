//! `hydrobench-sim --trigger`: the virtual stand's run through the recorder's trigger, the
//! same flags as `record` and `import` (docs/triggers.md).

use std::process::Command;

use hydrobench_store::reader::Recording;

fn sim() -> Command {
    Command::new(env!("CARGO_BIN_EXE_hydrobench-sim"))
}

#[test]
fn a_cycle_trigger_writes_a_file_per_simulated_cycle() -> Result<(), Box<dyn std::error::Error>> {
    let dir = tempfile::tempdir()?;
    let out = dir.path().join("sim.mcap");
    let o = sim()
        .args(["--cycles", "3", "--start", "1000", "--out"])
        .arg(&out)
        .args(["--trigger", "cycle", "--pre", "1s", "--post", "1s"])
        .output()?;
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    // three bench cycles asked for: three spans, one file each, nothing outside written
    assert!(!out.exists());
    for k in 1..=3 {
        let rec = Recording::open(dir.path().join(format!("sim-{k:03}.mcap")))?;
        assert_eq!(rec.damage, None);
        assert_eq!(rec.metadata["trigger"]["cycles"], k.to_string());
        assert_eq!(rec.metadata["run"]["trigger.outside"], "discarded");
        assert_eq!(rec.metadata["run"]["source"], "virtual-stand");
        assert!(!rec.frames.is_empty());
    }
    assert!(!dir.path().join("sim-004.mcap").exists());
    // a trigger without a recording to decide on is refused before the simulation
    let o = sim()
        .args(["--cycles", "1", "--candump"])
        .arg(dir.path().join("x.log"))
        .args(["--trigger", "cycle"])
        .output()?;
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("--trigger needs --out"), "{err}");
    assert!(!dir.path().join("x.log").exists());
    Ok(())
}
