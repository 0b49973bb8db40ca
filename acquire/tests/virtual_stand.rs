//! The virtual stand end to end: a simulated bench series -> frames -> MCAP (the recorder's
//! sink) -> read back and decoded = the trace, within noise and quantisation.

mod common;

use std::collections::BTreeMap;

use hydrobench_acquire::decode::SampleStatus;
use hydrobench_acquire::encode::Marker;
use hydrobench_acquire::reader::Recording;
use hydrobench_acquire::source::{CandumpSource, Source, SourceEvent};
use hydrobench_acquire::stand::Role;
use hydrobench_model::params::Params;
use hydrobench_model::scenario::{Run, Scenario, SolverChoice, run};
use hydrobench_model::trace;
use hydrobench_stand::virtual_stand::{self, DEFAULT_START_NS, InjectedFault, VirtualStandOptions};

type Res = Result<(), Box<dyn std::error::Error>>;

fn bench_series(cycles: usize) -> Result<(Scenario, Run), Box<dyn std::error::Error>> {
    let mut s = Scenario::bench_series()?;
    s.cycles = cycles;
    s.loads_kg.truncate(cycles);
    let r = run(&Params::lv184a10()?, &s, true, SolverChoice::default())?;
    Ok((s, r))
}

/// Linear interpolation of `v` over `t` at `x` (written apart from the stand's own).
fn interp(t: &[f64], v: &[f64], x: f64) -> f64 {
    let i = t.partition_point(|&ti| ti <= x);
    if i == 0 {
        return v[0];
    }
    if i >= t.len() {
        return v[t.len() - 1];
    }
    let w = (x - t[i - 1]) / (t[i] - t[i - 1]);
    v[i - 1] + w * (v[i] - v[i - 1])
}

/// (trace value, decoded value) of `role` for every frame that carries it.
fn pairs(
    rec: &Recording,
    run: &Run,
    role: Role,
) -> Result<Vec<(f64, f64)>, Box<dyn std::error::Error>> {
    let decoder = rec.decoder()?;
    let t = run.trace.t_s();
    let col = run.trace.column(role.column()).ok_or("column")?;
    let mut out = Vec::new();
    for f in &rec.frames {
        let mut v = None;
        decoder.decode(f, &mut |s| {
            if s.role == Some(role) {
                v = Some(s.value);
            }
        });
        if let Some(v) = v {
            let x = (f.t_ns - DEFAULT_START_NS) as f64 / 1e9;
            out.push((interp(t, col, x), v));
        }
    }
    Ok(out)
}

#[test]
fn bench_series_through_the_virtual_stand_gives_the_trace_back() -> Res {
    let (scenario, run) = bench_series(2)?;
    let dir = tempfile::tempdir()?;
    let out = dir.path().join("vs.mcap");
    let options = VirtualStandOptions::default();
    let mut meta = virtual_stand::run_metadata(&scenario, true, &options);
    meta.insert("operator".into(), "Petrov".into());
    let mut calls = 0;
    let mut progress = |_: u64, _: u64| calls += 1;
    let counters =
        virtual_stand::record_run(&run.trace, &options, meta, &out, Some(&mut progress))?;
    assert!(calls >= 1, "progress reported at least at the end");
    let rec = Recording::open(&out)?;
    assert!(rec.damage.is_none());

    // Frame counts: the trace ends at t_end; message i is sent at i * 0.1 ms + k * period.
    let t_end_us = (run.trace.t_s().last().ok_or("rows")? * 1e6).round() as u64;
    let count = |i: u64, period_us: u64| (t_end_us - i * 100) / period_us + 1;
    let per_id = |id: u32, ext: bool| {
        rec.frames
            .iter()
            .filter(|f| f.id == id && f.extended == ext)
            .count() as u64
    };
    assert_eq!(
        per_id(0x101, false),
        count(0, 1000),
        "1000 frames/s of PressuresBoom"
    );
    assert_eq!(per_id(0x102, false), count(1, 1000));
    assert_eq!(
        per_id(0x120, false),
        count(2, 10_000),
        "100 frames/s of BoomAngle"
    );
    assert_eq!(per_id(0x130, false), count(3, 10_000));
    assert_eq!(per_id(0x18FE_EE00, true), count(4, 1_000_000));
    assert_eq!(per_id(0x140, false), count(5, 1_000_000));
    assert_eq!(counters.frames(), rec.frames.len() as u64);
    // nothing flagged: no marker, nothing out of range
    assert_eq!(counters.values[1..], [0, 0, 0, 0]);

    let m = &rec.metadata["run"];
    for (k, v) in [
        ("source", "virtual-stand"),
        ("accumulator", "on"),
        ("seed", "1"),
        ("operator", "Petrov"),
        ("load_kg", "572.5"), // (560 + 585) / 2
        ("loads_kg", "560,585"),
        ("cycles", "2"),
        ("stand", "crane-boom stand 1"),
    ] {
        assert_eq!(m.get(k).map(String::as_str), Some(v), "run metadata {k}");
    }

    // Pressures: decoded - trace = noise (sigma 0.02 MPa) + quantisation (uniform over
    // 0.001 MPa: sigma 0.001/sqrt(12) = 0.00029), so the residual's sigma is
    // sqrt(0.02^2 + 0.00029^2) = 0.020002. With n ~ 17000 samples the sample sigma is
    // within 5 * sigma / sqrt(2n) = 0.05 % x 1.7 of it, the mean within 5 sigma / sqrt(n).
    for role in [Role::PPiston, Role::PAccumulator, Role::PPump] {
        let p = pairs(&rec, &run, role)?;
        let n = p.len() as f64;
        let r: Vec<f64> = p.iter().map(|(a, b)| b - a).collect();
        let mean = r.iter().sum::<f64>() / n;
        let sd = (r.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
        assert!(
            mean.abs() < 5.0 * 0.02 / n.sqrt(),
            "{role:?}: mean residual {mean}"
        );
        assert!(
            (sd - 0.020_002).abs() < 5.0 * 0.02 / (2.0 * n).sqrt(),
            "{role:?}: residual sigma {sd}"
        );
        assert!(
            r.iter().all(|x| x.abs() < 6.0 * 0.02),
            "{role:?}: a 6-sigma residual"
        );
    }
    // The angle: 0.05 deg noise, 0.01 deg steps.
    let p = pairs(&rec, &run, Role::Phi)?;
    let worst = p.iter().map(|(a, b)| (b - a).abs()).fold(0.0, f64::max);
    assert!(
        worst < 6.0 * 0.05f64.to_radians(),
        "phi worst residual {worst} rad"
    );
    Ok(())
}

#[test]
fn without_noise_the_recording_is_the_trace_quantised() -> Res {
    let (scenario, run) = bench_series(1)?;
    let dir = tempfile::tempdir()?;
    let out = dir.path().join("q.mcap");
    let options = VirtualStandOptions {
        noise: BTreeMap::new(),
        ..VirtualStandOptions::default()
    };
    virtual_stand::record_run(
        &run.trace,
        &options,
        virtual_stand::run_metadata(&scenario, true, &options),
        &out,
        None,
    )?;
    let rec = Recording::open(&out)?;
    // rounding to the factor: |decoded - value| <= factor / 2 (0.0005 MPa; 0.005 deg; 0.005 %)
    for (role, half) in [
        (Role::PPiston, 0.0005),
        (Role::PRod, 0.0005),
        (Role::PAccumulator, 0.0005),
        (Role::PPump, 0.0005),
        (Role::Phi, 0.005f64.to_radians()),
        (Role::Valve, 0.005),
        (Role::TOil, 0.015625),
    ] {
        let p = pairs(&rec, &run, role)?;
        assert!(!p.is_empty(), "{role:?} recorded");
        for (a, b) in p {
            assert!(
                (a - b).abs() <= half * (1.0 + 1e-6),
                "{role:?}: trace {a}, decoded {b}"
            );
        }
    }
    // the trace really moves: the lift reaches the top angle 0.6 rad from the bottom 0.05
    let phi = pairs(&rec, &run, Role::Phi)?;
    let lo = phi.iter().map(|p| p.1).fold(f64::INFINITY, f64::min);
    assert!(lo < 0.06, "lowest angle {lo}");
    let _ = trace::T_S;
    Ok(())
}

fn frames_of_log(
    path: &std::path::Path,
) -> Result<Vec<hydrobench_acquire::frame::Frame>, Box<dyn std::error::Error>> {
    let mut src = CandumpSource::open(path.to_str().ok_or("utf8")?, false)?;
    let mut frames = Vec::new();
    while let Some(e) = src.next_event()? {
        if let SourceEvent::Frame(f) = e {
            frames.push(f);
        }
    }
    Ok(frames)
}

#[test]
fn sim_candump_parses_and_imports_to_the_same_frames_as_sim_out() -> Res {
    let dir = tempfile::tempdir()?;
    let log = dir.path().join("sim.log");
    let direct = dir.path().join("sim.mcap");
    let imported = dir.path().join("imported.mcap");
    let common_args = [
        "sim",
        "--cycles",
        "1",
        "--seed",
        "7",
        "--start",
        "1800000000.5",
    ];
    for extra in [
        vec!["--candump", log.to_str().ok_or("utf8")?],
        vec![
            "--out",
            direct.to_str().ok_or("utf8")?,
            "--accumulator",
            "on",
            "--operator",
            "Ivanova",
            "--meta",
            "bench=2",
        ],
    ] {
        let o = common::bin().args(common_args).args(&extra).output()?;
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    }
    let o = common::bin()
        .args(["import", log.to_str().ok_or("utf8")?, "--out"])
        .arg(&imported)
        .output()?;
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));

    let from_log = frames_of_log(&log)?;
    let a = Recording::open(&direct)?;
    let b = Recording::open(&imported)?;
    assert!(from_log.len() > 10_000, "{} frames", from_log.len());
    assert_eq!(from_log[0].t_ns, 1_800_000_000_500_000_000, "--start");
    assert_eq!(a.frames, from_log, "sim --out = sim --candump");
    assert_eq!(
        b.frames, from_log,
        "import of sim --candump = sim --candump"
    );
    assert_eq!(a.interfaces, ["can0"]);
    let m = &a.metadata["run"];
    for (k, v) in [
        ("source", "virtual-stand"),
        ("accumulator", "on"),
        ("seed", "7"),
        ("operator", "Ivanova"),
        ("bench", "2"),
        ("load_kg", "560"),
    ] {
        assert_eq!(m.get(k).map(String::as_str), Some(v), "run metadata {k}");
    }
    Ok(())
}

#[test]
fn an_injected_fault_sends_the_j1939_marker_and_clears_the_ok_bit() -> Res {
    let (scenario, run) = bench_series(1)?;
    let dir = tempfile::tempdir()?;
    let out = dir.path().join("fault.mcap");
    let options = VirtualStandOptions {
        faults: vec![InjectedFault {
            role: Role::PPiston,
            from_s: 0.5,
            to_s: 2.6,
            marker: Marker::Error,
        }],
        ..VirtualStandOptions::default()
    };
    let meta = virtual_stand::run_metadata(&scenario, true, &options);
    assert_eq!(meta["faults"], "p_piston:0.5..2.6:error");
    let counters = virtual_stand::record_run(&run.trace, &options, meta, &out, None)?;
    // PressuresBoom at k ms, k = 500 ..= 2599: 2100 frames with P_Piston = error, nothing else
    assert_eq!(counters.values[1], 2100, "values.error");
    assert_eq!(counters.values[2] + counters.values[3], 0);
    let rec = Recording::open(&out)?;
    let decoder = rec.decoder()?;
    let mut status_at = BTreeMap::new();
    let mut fault_flag_at = BTreeMap::new();
    for f in &rec.frames {
        let t_us = (f.t_ns - DEFAULT_START_NS) / 1000;
        decoder.decode(f, &mut |s| match decoder.signal_name(&s) {
            "P_Piston" => {
                let faulty = (500_000..2_600_000).contains(&t_us);
                assert_eq!(
                    s.status == SampleStatus::Error,
                    faulty,
                    "P_Piston at {t_us} us: {:?}",
                    s.status
                );
            }
            "SensorStatus" => {
                status_at.insert(t_us, s.value);
            }
            "Fault_Piston" => {
                fault_flag_at.insert(t_us, s.value);
            }
            _ => {}
        });
    }
    // OK bits 0..3 = 0b1111; piston's bit 0 cleared while faulty: 0b1110 = 14
    assert_eq!(status_at[&499_000], 15.0);
    assert_eq!(status_at[&500_000], 14.0);
    assert_eq!(status_at[&2_599_000], 14.0);
    assert_eq!(status_at[&2_600_000], 15.0);
    // StandStatus (phase 0.5 ms) page 0 at 0, 2, 4 s: the flag is set only at 2.0005 s
    assert_eq!(fault_flag_at[&500], 0.0);
    assert_eq!(fault_flag_at[&2_000_500], 1.0);
    assert_eq!(fault_flag_at[&4_000_500], 0.0);
    Ok(())
}

#[test]
fn sim_rejects_a_missing_interface_and_bad_faults() -> Res {
    let o = common::bin()
        .args(["sim", "--iface", "nosuchcan7"])
        .output()?;
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2));
    assert!(err.contains("unknown interface nosuchcan7"), "{err}");
    let dir = tempfile::tempdir()?;
    let o = common::bin()
        .args(["sim", "--fault", "p_tank:1..2"])
        .arg("--out")
        .arg(dir.path().join("x.mcap"))
        .output()?;
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2));
    assert!(err.contains("unknown role \"p_tank\""), "{err}");
    let o = common::bin()
        .args(["sim", "--fault", "valve:1..2:error"])
        .arg("--out")
        .arg(dir.path().join("y.mcap"))
        .output()?;
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("no signal of that role can send a J1939 marker"),
        "{err}"
    );
    Ok(())
}

#[test]
fn a_role_missing_from_the_trace_is_sent_as_not_available() -> Res {
    use hydrobench_acquire::decode::Decoder;
    use hydrobench_acquire::stand::StandConfig;
    use hydrobench_model::trace::Trace;
    // 0.1 s of a trace with every role but p_rod
    let t: Vec<f64> = (0..=50).map(|i| f64::from(i) / 500.0).collect();
    let mut tr = Trace::new(t.clone());
    for c in trace::ROLE_COLUMNS
        .iter()
        .filter(|c| **c != trace::P_ROD_MPA)
    {
        tr.set_column(c, vec![1.0; t.len()]);
    }
    let stand = StandConfig::from_toml_str(hydrobench_acquire::STAND_TOML)?;
    let decoder = Decoder::new(hydrobench_acquire::STAND_DBC, &stand)?;
    let mut src = hydrobench_stand::virtual_stand::VirtualStand::new(
        &tr,
        &decoder,
        &VirtualStandOptions::default(),
    )?;
    let mut rod = Vec::new();
    while let Some(e) = src.next_event()? {
        if let SourceEvent::Frame(f) = e {
            decoder.decode(&f, &mut |s| {
                if s.role == Some(Role::PRod) {
                    rod.push((s.raw, s.status));
                }
            });
        }
    }
    // PressuresBoom at 0, 1, ..., 100 ms: 101 frames, P_Rod = 0xFFFF not available
    assert_eq!(rod.len(), 101);
    assert!(
        rod.iter()
            .all(|r| *r == (0xFFFF, SampleStatus::NotAvailable))
    );
    // the valve command is signed: it cannot say "not available", so a trace without it
    // is refused, naming the column
    let mut tr = Trace::new(t.clone());
    tr.set_column(trace::P_PISTON_MPA, vec![1.0; t.len()]);
    let err = hydrobench_stand::virtual_stand::VirtualStand::new(
        &tr,
        &decoder,
        &VirtualStandOptions::default(),
    )
    .err()
    .ok_or("accepted a trace without valve_pct")?;
    assert!(err.to_string().contains("no column valve_pct"), "{err}");
    Ok(())
}

#[test]
fn sim_runs_the_twin_by_default_and_writes_its_condition_into_the_run_metadata() -> Res {
    let dir = tempfile::tempdir()?;
    let out = dir.path().join("worn.mcap");
    let o = common::bin()
        .args([
            "sim",
            "--cycles",
            "1",
            "--accumulator",
            "off",
            "--condition",
            "worn-seals=0.6",
            "--out",
        ])
        .arg(&out)
        .output()?;
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let rec = Recording::open(&out)?;
    let m = &rec.metadata["run"];
    assert_eq!(m.get("plant").map(String::as_str), Some("twin"));
    assert_eq!(
        m.get("condition").map(String::as_str),
        Some("worn-seals=0.6")
    );
    assert!(
        m.get("twin")
            .is_some_and(|t| t.contains("lv184a10-stand.toml")),
        "{m:?}"
    );
    // The oil warms over the cycle (the twin's thermal state), written as the end temperature.
    let end: f64 = m.get("t_oil_end_c").ok_or("t_oil_end_c")?.parse()?;
    assert!(end > 40.0 && end < 45.0, "{end}");
    Ok(())
}

#[test]
fn an_unknown_condition_lists_the_known_ones_and_a_bad_twin_file_names_its_key() -> Res {
    let o = common::bin()
        .args([
            "sim",
            "--cycles",
            "1",
            "--condition",
            "rusty-pump",
            "--candump",
            "/dev/null",
        ])
        .output()?;
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("unknown condition `rusty-pump`"), "{err}");
    assert!(
        err.contains("healthy, worn-seals, gas-leak, internal-leak, clogged-damper"),
        "{err}"
    );

    let dir = tempfile::tempdir()?;
    let file = dir.path().join("twin.toml");
    let text = hydrobench_stand::twin::LV184A10_STAND_TOML
        .replace("F_c0 = { value = 3000.0,", "F_c0 = { value = 9000.0,");
    std::fs::write(&file, text)?;
    let o = common::bin()
        .args(["sim", "--cycles", "1", "--candump", "/dev/null", "--twin"])
        .arg(&file)
        .output()?;
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("twin.toml") && err.contains("`F_c0` = 9000 N is outside its range"),
        "{err}"
    );

    let o = common::bin()
        .args([
            "sim",
            "--cycles",
            "1",
            "--candump",
            "/dev/null",
            "--plant",
            "model",
            "--condition",
            "gas-leak",
        ])
        .output()?;
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("--condition and --twin need the twin"),
        "{err}"
    );
    Ok(())
}
