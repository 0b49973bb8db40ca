//! `--trigger cycle` against the analysis: the virtual stand's two-cycle run is recorded
//! whole and, from the same frames, through the recorder's trigger sink (a span per cycle,
//! `--pre 1s --post 2s`); each span file must hold exactly the whole recording's frames from
//! its cycle's start - 1 s to its end + 2 s, where the cycle's start (its first lowering's
//! first row, or its lift's) and end (the stop window's last row) are read off
//! `hydrobench_analyse`'s segments and cycles of the whole recording.

use std::sync::atomic::AtomicBool;

use hydrobench_analyse::analysis::{Options, analyse_loaded_run};
use hydrobench_analyse::cycles::Phase;
use hydrobench_analyse::load::{LoadOptions, load_recording};
use hydrobench_can::decode::Decoder;
use hydrobench_can::stand::StandConfig;
use hydrobench_model::bench::key;
use hydrobench_stand::virtual_stand::{self, VirtualStand, VirtualStandOptions};
use hydrobench_store::pipeline::pump;
use hydrobench_store::reader::Recording;
use hydrobench_store::sink::{Rotation, SinkOptions};
use hydrobench_store::trigger::{Mode, Outside, SpanFiles, TriggerSink, TriggerSpec};

mod common;

#[test]
fn each_cycle_span_is_the_analysis_cycle_with_its_windows() -> Result<(), Box<dyn std::error::Error>>
{
    let dir = tempfile::tempdir()?;
    let (bench, trace) = common::two_cycles();
    let options = VirtualStandOptions::default();
    let meta = virtual_stand::run_metadata(&bench, true, &options);
    let whole = dir.path().join("whole.mcap");
    virtual_stand::record_run(&trace, &options, meta.clone(), &whole, None)?;

    let stand = StandConfig::from_toml_str(&options.stand_toml)?;
    let decoder = Decoder::new(&options.dbc, &stand)?;
    let spec = TriggerSpec::parse("cycle", "1s", "2s", &stand)?;
    let files = SpanFiles {
        decoder: decoder.clone(),
        dbc: options.dbc.clone(),
        stand_text: options.stand_toml.clone(),
        run: meta,
        opts: SinkOptions::default(),
    };
    let out = dir.path().join("cyc.mcap");
    let mut sink = TriggerSink::create(
        &out,
        spec,
        Mode::Files,
        Outside::Discard,
        files,
        Rotation::default(),
    )?;
    let mut source = VirtualStand::new(&trace, &decoder, &options)?;
    pump(&mut source, &mut sink, &AtomicBool::new(false), &mut |_| {})?;
    let (written, _) = sink.finish()?;

    let run = load_recording(&whole, &LoadOptions::default())?;
    let result = analyse_loaded_run(&run, &Options::new(Vec::new())?)?;
    assert_eq!(result.cycles.len(), 2, "the bench run has two cycles");
    assert_eq!(written.len(), 2, "{written:?}");
    let t0: u64 = run.metadata[key::TRACE_ORIGIN_NS].parse()?;
    let t = run.trace.t_s();
    let ns = |row: usize| t0 + (t[row] * 1e9).round() as u64;
    let segs = &result.segments;
    let all = Recording::open(&whole)?;
    let mut prev_lift_end = 0;
    let mut k = 0;
    for (si, s) in segs.iter().enumerate() {
        if s.phase != Phase::Lift {
            continue;
        }
        // the cycle of hydrobench_cycles::cycles: its lowering since the previous lift, the
        // lift, the stop window (2 s, cut at the next move)
        let first = segs[..si]
            .iter()
            .find(|x| x.phase == Phase::Lower && x.start >= prev_lift_end)
            .map_or(s.start, |l| l.start);
        let next_move = segs[si + 1..]
            .iter()
            .find(|x| x.phase != Phase::Hold)
            .map_or(t.len(), |x| x.start);
        let mut w_end = s.end;
        while w_end < next_move && t[w_end] - t[s.end - 1] <= 2.0 {
            w_end += 1;
        }
        assert_eq!(t[s.start], result.cycles[k].t_lift_start_s);
        let (from, to) = (ns(first) - 1_000_000_000, ns(w_end - 1) + 2_000_000_000);
        let span = Recording::open(&written[k])?;
        let want: Vec<(u64, u32)> = all
            .frames
            .iter()
            .filter(|f| (from..=to).contains(&f.t_ns))
            .map(|f| (f.t_ns, f.id))
            .collect();
        let got: Vec<(u64, u32)> = span.frames.iter().map(|f| (f.t_ns, f.id)).collect();
        assert_eq!(got.len(), want.len(), "cycle {}", k + 1);
        assert_eq!(got, want, "cycle {}", k + 1);
        assert_eq!(span.metadata["trigger"]["cycles"], (k + 1).to_string());
        prev_lift_end = s.end;
        k += 1;
    }
    Ok(())
}
