//! The conformance test every [`Source`] passes: ordered timestamps, every input
//! accounted for (frames, drops, skipped lines), interfaces announced before their
//! frames, end of stream reported and sticky. SocketCAN runs it in the VM harness
//! (tests/vcan); this kernel has no CAN.

mod common;

use std::sync::atomic::AtomicBool;

use common::SinkFixture;
use hydrobench_acquire::decode::Decoder;
use hydrobench_acquire::pipeline;
use hydrobench_acquire::reader::read_recording;
use hydrobench_acquire::source::canopen::{CanopenSource, survey};
use hydrobench_acquire::source::{CandumpSource, RecordingSource, Source, SourceEvent};
use hydrobench_acquire::stand::StandConfig;
use hydrobench_model::trace::{self, Trace};
use hydrobench_stand::virtual_stand::{
    CanopenOptions, CanopenStand, VirtualStand, VirtualStandOptions, dbc_roles,
};

/// What a source yielded, checked.
#[derive(Debug, Default)]
struct Seen {
    frames: usize,
    drops: usize,
    bad: usize,
}

fn conformance(src: &mut dyn Source) -> Result<Seen, Box<dyn std::error::Error>> {
    let mut seen = Seen::default();
    let mut announced: Vec<u16> = Vec::new();
    let mut last_t = 0u64;
    while let Some(e) = src.next_event()? {
        match e {
            SourceEvent::Interface { iface, name } => {
                assert!(!name.is_empty());
                assert_eq!(
                    usize::from(iface),
                    announced.len(),
                    "interfaces are numbered in order"
                );
                announced.push(iface);
            }
            SourceEvent::Frame(f) => {
                assert!(
                    announced.contains(&f.iface),
                    "frame on unannounced interface {}",
                    f.iface
                );
                assert!(
                    f.t_ns >= last_t,
                    "timestamps go back: {} after {last_t}",
                    f.t_ns
                );
                last_t = f.t_ns;
                seen.frames += 1;
            }
            SourceEvent::Drop { iface, dropped, .. } => {
                assert!(announced.contains(&iface));
                assert!(dropped > 0, "a drop report drops something");
                seen.drops += 1;
            }
            SourceEvent::BadLine { line, reason } => {
                assert!(line > 0 && !reason.is_empty());
                seen.bad += 1;
            }
            SourceEvent::Notice { .. } | SourceEvent::Idle => {}
        }
    }
    assert!(src.next_event()?.is_none(), "end of stream is sticky");
    Ok(seen)
}

#[test]
fn candump_source_conforms() -> Result<(), Box<dyn std::error::Error>> {
    let text = common::every_kind_log();
    let lines = text.lines().count();
    let seen = conformance(&mut CandumpSource::new(text.as_bytes(), false))?;
    assert_eq!(
        seen.frames + seen.drops,
        lines,
        "every line is a frame or a drop report"
    );
    assert_eq!(seen.drops, 4);
    Ok(())
}

#[test]
fn candump_source_from_a_file_with_skipped_lines_conforms() -> Result<(), Box<dyn std::error::Error>>
{
    let dir = tempfile::tempdir()?;
    let path = dir.path().join("in.log");
    let text = format!(
        "{}garbage line\n\n(1800000000.000000) can0 101#00\n",
        common::every_kind_log()
    );
    std::fs::write(&path, &text)?;
    let mut src = CandumpSource::open(path.to_str().ok_or("utf8")?, true)?;
    let seen = conformance(&mut src)?;
    // one empty line carries nothing; everything else is accounted for
    assert_eq!(
        seen.frames + seen.drops + seen.bad,
        text.lines().count() - 1
    );
    assert_eq!(seen.bad, 1);
    Ok(())
}

#[test]
fn candump_source_stops_at_a_bad_line_without_skip() {
    let mut src = CandumpSource::new(
        &b"(1.000000) can0 101#00\n(2.000000) can0 10#00\n"[..],
        false,
    );
    let mut frames = 0;
    let err = loop {
        match src.next_event() {
            Ok(Some(SourceEvent::Frame(_))) => frames += 1,
            Ok(Some(_)) => {}
            Ok(None) => panic!("the bad line was not reported"),
            Err(e) => break e,
        }
    };
    assert_eq!(frames, 1);
    assert!(
        err.to_string().starts_with("candump line 2, column 17"),
        "{err}"
    );
}

#[test]
fn virtual_stand_conforms() -> Result<(), Box<dyn std::error::Error>> {
    // 2.5 s of a trace sampled every 2 ms (1251 rows, t = 0 .. 2.5 s).
    let t: Vec<f64> = (0..1251).map(|i| i as f64 / 500.0).collect();
    let mut tr = Trace::new(t.clone());
    for c in trace::ROLE_COLUMNS {
        tr.set_column(c, t.iter().map(|x| 5.0 + x).collect());
    }
    let stand = StandConfig::from_toml_str(hydrobench_acquire::STAND_TOML)?;
    let decoder = Decoder::new(hydrobench_acquire::STAND_DBC, &stand)?;
    let mut src = VirtualStand::new(&tr, &decoder, &VirtualStandOptions::default())?;
    let total = src.total_frames();
    let seen = conformance(&mut src)?;
    // Message i is sent at i * 0.1 ms + k * period while <= 2.5 s:
    // 1 ms: 2501 (0 .. 2.5 s) + 2500 (phase 0.1 ms: 2.4991 s is the last), 10 ms (phases 0.2,
    // 0.3 ms): 250 + 250, 1000 ms (phases 0.4, 0.5 ms): 3 + 3.
    assert_eq!(seen.frames as u64, total);
    assert_eq!(total, 2501 + 2500 + 250 + 250 + 3 + 3);
    assert_eq!((seen.drops, seen.bad), (0, 0));
    Ok(())
}

#[test]
fn virtual_canopen_stand_conforms_alone_and_under_the_recorders_master()
-> Result<(), Box<dyn std::error::Error>> {
    // the trace of virtual_stand_conforms, the transmitters of data/stand-canopen.toml
    let t: Vec<f64> = (0..1251).map(|i| i as f64 / 500.0).collect();
    let mut tr = Trace::new(t.clone());
    for c in trace::ROLE_COLUMNS {
        tr.set_column(c, t.iter().map(|x| 5.0 + x).collect());
    }
    let stand = StandConfig::from_toml_str(include_str!("../../data/stand-canopen.toml"))?;
    let decoder = Decoder::new(hydrobench_acquire::STAND_DBC, &dbc_roles(&stand))?;
    let options = VirtualStandOptions::default();
    let canopen = CanopenOptions::from_stand(&stand)?;
    let mut bus = CanopenStand::new(&tr, &decoder, &options, &canopen)?;
    let seen = conformance(&mut bus)?;
    // nobody starts the nodes: boot-up + heartbeats every 100 ms from t0 - 0.5 s while
    // <= 2.5 s (node 5: 1 + 30, node 6, 100 us later: 1 + 29); BoomAngle and ValveCommand
    // (10 ms, phases 0.2, 0.3 ms): 250 + 250; ET1_OilCooler (1 s, phase 0.4 ms): 3
    assert_eq!(seen.frames, 31 + 30 + 250 + 250 + 3);
    assert_eq!((seen.drops, seen.bad), (0, 0));

    let mut bus = CanopenStand::new(&tr, &decoder, &options, &canopen)?;
    let stop = AtomicBool::new(false);
    let (network, before) = survey(&mut bus, &stand, Default::default(), &stop)?;
    let config = stand.canopen.clone().ok_or("[canopen]")?;
    let mut source = CanopenSource::new(bus, &config, &network, before);
    let seen = conformance(&mut source)?;
    // the transmitters' TPDOs from t = 0 (node 5: 2501 ticks, node 6: 2500) come on top
    assert!(seen.frames > 564 + 5001, "{}", seen.frames);
    Ok(())
}

#[test]
fn recording_source_conforms() -> Result<(), Box<dyn std::error::Error>> {
    let mut sink = SinkFixture::new().build()?;
    let text = common::every_kind_log();
    let mut log = CandumpSource::new(text.as_bytes(), false);
    pipeline::pump(&mut log, &mut sink, &AtomicBool::new(false), &mut |_| {})?;
    let rec = read_recording(&sink.finish()?.into_inner())?;
    let seen = conformance(&mut RecordingSource::new(&rec))?;
    assert_eq!(
        (seen.frames, seen.drops, seen.bad),
        (rec.frames.len(), rec.events.len(), 0)
    );
    // every line of the log: 124 frames and 4 DROPCOUNT lines
    assert_eq!((seen.frames, seen.drops), (124, 4));
    Ok(())
}
