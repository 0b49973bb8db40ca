//! The live cycle watch: while a recording is written, each lift-hold-lower cycle is
//! analysed the moment it ends, with the code `hydrobench analyse` runs on the finished file
//! (`hydrobench-cycles`: its streaming watch [`CycleStream`], [`descriptive`]), and published on the
//! recording's `/cycles` channel (JSON with a jsonschema, [`CYCLES_SCHEMA`]: plottable in
//! Foxglove) and to the live page.
//!
//! **The same numbers as `analyse`.** The watch decodes the frames the sink writes with the
//! recording's own decoder and pushes the samples of the roles the cycles use into the
//! stream (`hydrobench_cycles::stream`: the rows `analyse::load` builds, the window
//! it analyses and the rule of when a cycle has ended, 3.1 s after its lift with the
//! defaults, are argued there); the tare's zeros are handed to it once its window closed
//! (no cycle is looked for before). `--trigger cycle` finds its spans with the same stream.
//!
//! **Alarms.** A cycle is flagged for seal wear by the analysis's own rule (its log
//! decrement at or below [`CycleOptions::seal_wear_decrement`], the paper's 0.533), and for
//! the relief valve when its peak reaches the parameter file's `p_relief` (the report's
//! rule).
//!
//! [`CycleWatch`] is the byte-level part (frames in, cycles out, no I/O); [`LiveCycles`]
//! writes what it finds into the recording and to the live [`Hub`], and [`Watched`] puts it
//! between the pipeline and the file sink.

use std::collections::BTreeMap;
use std::sync::Arc;

use hydrobench_cycles::stats::{Descriptive, descriptive};
use hydrobench_cycles::stream::{CycleStream, FinalCycle, IDLE_S, MAX_ROWS, MAX_WINDOW_S};
use hydrobench_cycles::{Cycle, CycleOptions, EnergyParams};
use hydrobench_model::bench::key;
use hydrobench_model::params::Params;
use indicatif::ProgressBar;
use serde::Serialize;

use crate::command::recorder::RecordingStatus;
use crate::decode::{Decoder, SampleStatus};
use crate::frame::Frame;
use crate::live::Hub;
use crate::sink::Sink;
use crate::stand::Role;
use crate::tare::Meter;

/// The topic of the live cycles in a recording.
pub const CYCLES_TOPIC: &str = "/cycles";
/// The schema name of its messages.
pub const CYCLES_SCHEMA_NAME: &str = "hydrobench.Cycle";

/// The jsonschema of a `/cycles` message ([`LiveCycle`]): the per-cycle quantities of
/// `hydrobench analyse --json` (same names, same units), the alarms and limits, and the
/// running Table 1 of the peaks.
pub const CYCLES_SCHEMA: &str = r#"{
  "title": "hydrobench.Cycle",
  "description": "One lift-hold-lower cycle, analysed when it ended (the fields of hydrobench analyse --json), and Table 1 of the peaks so far",
  "type": "object",
  "properties": {
    "cycle": {"type": "integer", "description": "1-based cycle number within the recording"},
    "t_lift_start_s": {"type": "number", "description": "start of the lift [s]"},
    "t_lift_end_s": {"type": "number", "description": "end of the lift [s]"},
    "lift_duration_s": {"type": "number", "description": "lift duration [s]"},
    "angle_range_rad": {"type": "number", "description": "angle swept by the lift [rad]"},
    "peak_piston_mpa": {"type": "number", "description": "peak piston-side pressure [MPa] (Table 1's quantity)"},
    "t_peak_s": {"type": "number", "description": "time of the peak [s]"},
    "steady_lift_mpa": {"type": "number", "description": "steady lift pressure [MPa]"},
    "overshoot_mpa": {"type": "number", "description": "peak - steady lift pressure [MPa]"},
    "overshoot_pct": {"type": "number", "description": "overshoot relative to the steady pressure [%]"},
    "rise_time_s": {"type": ["number", "null"], "description": "10-90 % rise time [s]"},
    "peak_accumulator_mpa": {"type": ["number", "null"], "description": "peak accumulator pressure [MPa]"},
    "log_decrement": {"type": ["number", "null"], "description": "logarithmic decrement of the ringing after the stop"},
    "ringing_period_s": {"type": ["number", "null"], "description": "period of that ringing [s]"},
    "seal_wear": {"type": "boolean", "description": "log decrement at or below seal_wear_decrement"},
    "pump_energy_kj": {"type": "number", "description": "pump energy in the lift [kJ]"},
    "cylinder_energy_kj": {"type": "number", "description": "hydraulic energy into the boom cylinder in the lift [kJ]"},
    "accumulator_stored_kj": {"type": ["number", "null"], "description": "energy stored in the accumulator while lowering [kJ]"},
    "accumulator_returned_kj": {"type": ["number", "null"], "description": "energy the accumulator's gas released in the lift [kJ]"},
    "accumulator_delivered_kj": {"type": ["number", "null"], "description": "energy the accumulator delivered into the line in the lift [kJ]"},
    "accumulator_share": {"type": ["number", "null"], "description": "delivered / cylinder energy"},
    "relief_valve": {"type": "boolean", "description": "the peak reached the relief-valve setting relief_mpa"},
    "alarms": {"type": "array", "items": {"type": "string", "enum": ["seal_wear", "relief_valve"]}, "description": "the alarms of this cycle"},
    "seal_wear_cycles": {"type": "integer", "description": "cycles flagged for seal wear so far"},
    "relief_valve_cycles": {"type": "integer", "description": "cycles whose peak reached the relief setting so far"},
    "seal_wear_decrement": {"type": "number", "description": "the seal-wear limit of the log decrement"},
    "relief_mpa": {"type": "number", "description": "the relief-valve setting [MPa]"},
    "table1": {
      "type": ["object", "null"],
      "description": "Table 1 (Excel's Descriptive Statistics) of the peak piston-side pressures of the cycles so far [MPa]",
      "properties": {
        "mean": {"type": "number"},
        "standard_error": {"type": ["number", "null"]},
        "median": {"type": "number"},
        "mode": {"type": ["number", "null"]},
        "standard_deviation": {"type": ["number", "null"]},
        "sample_variance": {"type": ["number", "null"]},
        "kurtosis": {"type": ["number", "null"]},
        "skewness": {"type": ["number", "null"]},
        "range": {"type": "number"},
        "minimum": {"type": "number"},
        "maximum": {"type": "number"},
        "sum": {"type": "number"},
        "count": {"type": "integer"},
        "confidence_level_95": {"type": ["number", "null"]}
      }
    }
  }
}"#;

/// One cycle as published on `/cycles` (the schema [`CYCLES_SCHEMA`]).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LiveCycle {
    /// The cycle, as `hydrobench analyse` computes it.
    #[serde(flatten)]
    pub cycle: Cycle,
    /// Its peak reached the relief-valve setting.
    pub relief_valve: bool,
    /// Its alarms: `seal_wear`, `relief_valve`.
    pub alarms: Vec<&'static str>,
    /// Cycles flagged for seal wear so far (this one included).
    pub seal_wear_cycles: usize,
    /// Cycles at the relief setting so far (this one included).
    pub relief_valve_cycles: usize,
    /// The seal-wear limit in force.
    pub seal_wear_decrement: f64,
    /// The relief-valve setting \[MPa\].
    pub relief_mpa: f64,
    /// Table 1 of the peaks of every cycle so far (`None` if undefined).
    pub table1: Option<Descriptive>,
    /// The frame time at which it was found final (the message's log time) \[ns\].
    #[serde(skip)]
    pub t_ns: u64,
}

/// Frames in, finished cycles out: the watch without I/O (see the module docs).
#[derive(Debug)]
pub struct CycleWatch {
    decoder: Decoder,
    stream: CycleStream,
    relief_mpa: f64,
    /// The tare being measured (no cycle until it is decided), as the sink measures it.
    tare: Option<Meter>,
    peaks: Vec<f64>,
    seal_wear_cycles: usize,
    relief_valve_cycles: usize,
}

impl CycleWatch {
    /// A watch on the frames `decoder` decodes, with the run metadata `run` (its
    /// `start_ns`), the defaults of `hydrobench analyse` (cycle options, the built-in
    /// parameters for the energies and the relief setting) and the recording's tare
    /// `tare` (a meter of the same spec as the sink's); `None` when the stand maps no
    /// `p_piston` or no `phi` (no cycles to find).
    pub fn new(
        decoder: Decoder,
        run: &BTreeMap<String, String>,
        tare: Option<Meter>,
    ) -> crate::Result<Option<CycleWatch>> {
        let maps = |role: Role| {
            decoder
                .messages()
                .iter()
                .any(|m| m.signals.iter().any(|s| s.role == Some(role)))
        };
        if !(maps(Role::PPiston) && maps(Role::Phi)) {
            return Ok(None);
        }
        let params = Params::lv184a10()
            .map_err(|e| crate::Error::Recording(format!("built-in parameters: {e}")))?;
        let origin_ns = run
            .get(key::TRACE_ORIGIN_NS)
            .and_then(|s| s.parse::<u64>().ok());
        Ok(Some(CycleWatch {
            decoder,
            stream: CycleStream::new(
                CycleOptions::default(),
                EnergyParams::from_params(&params),
                origin_ns,
            ),
            relief_mpa: params.p_relief / 1e6,
            tare,
            peaks: Vec::new(),
            seal_wear_cycles: 0,
            relief_valve_cycles: 0,
        }))
    }

    /// The relief-valve setting the alarm uses \[MPa\].
    pub fn relief_mpa(&self) -> f64 {
        self.relief_mpa
    }

    /// The seal-wear limit of the log decrement in force.
    pub fn seal_wear_decrement(&self) -> f64 {
        self.stream.options().seal_wear_decrement
    }

    /// Cycles published so far.
    pub fn published(&self) -> usize {
        self.peaks.len()
    }

    /// Whether the window was cut by the stream's cap since the last call.
    pub fn take_overlong(&mut self) -> bool {
        self.stream.take_overlong()
    }

    /// Takes a frame as the sink wrote it; the cycles it made final, in order.
    pub fn frame(&mut self, frame: &Frame) -> hydrobench_cycles::Result<Vec<LiveCycle>> {
        let t = frame.t_ns;
        // the sink decides the tare before it writes the frame that closes the window
        if let Some(meter) = &self.tare
            && meter.closes_at(t)
        {
            if let Ok(tare) = meter.decide(true) {
                for z in &tare.zeros {
                    self.stream.set_zero(z.role, z.offset);
                }
            }
            self.tare = None;
        }
        let (stream, tare) = (&mut self.stream, &mut self.tare);
        let mut samples = Vec::new();
        let want = tare.is_some();
        self.decoder.decode(frame, &mut |s| {
            if want {
                samples.push(s);
            }
            let Some(role) = s.role else { return };
            let value = match s.status {
                SampleStatus::Valid => s.value,
                _ => f64::NAN,
            };
            stream.push(s.t_ns, role, value);
        });
        if let Some(meter) = tare.as_mut() {
            meter.push(t, &samples);
        }
        self.stream.frame(t);
        if self.tare.is_some() {
            return Ok(Vec::new());
        }
        let found = self.stream.poll()?;
        self.publish(found)
    }

    /// The recording ended: every cycle not yet published.
    pub fn finish(&mut self) -> hydrobench_cycles::Result<Vec<LiveCycle>> {
        if self.tare.is_some() {
            // the recording ended inside the tare window: the sink refuses it
            return Ok(Vec::new());
        }
        let found = self.stream.finish()?;
        self.publish(found)
    }

    /// The stream's final cycles with their alarms and the running Table 1.
    fn publish(&mut self, found: Vec<FinalCycle>) -> hydrobench_cycles::Result<Vec<LiveCycle>> {
        // a cycle the analysis cannot measure stops the watch: none of the batch is published
        let measured = found
            .into_iter()
            .map(|f| f.cycle.map(|c| (c, f.t_ns)))
            .collect::<hydrobench_cycles::Result<Vec<_>>>()?;
        let mut out = Vec::new();
        for (c, t_ns) in measured {
            self.peaks.push(c.peak_piston_mpa);
            let relief_valve = c.peak_piston_mpa >= self.relief_mpa;
            let mut alarms = Vec::new();
            if c.seal_wear {
                self.seal_wear_cycles += 1;
                alarms.push("seal_wear");
            }
            if relief_valve {
                self.relief_valve_cycles += 1;
                alarms.push("relief_valve");
            }
            out.push(LiveCycle {
                cycle: c,
                relief_valve,
                alarms,
                seal_wear_cycles: self.seal_wear_cycles,
                relief_valve_cycles: self.relief_valve_cycles,
                seal_wear_decrement: self.seal_wear_decrement(),
                relief_mpa: self.relief_mpa,
                table1: descriptive(&self.peaks).ok(),
                t_ns,
            });
        }
        Ok(out)
    }
}

/// The watch attached to a recording: it writes each cycle on `/cycles`, hands it to the
/// live page, says it on stderr, and keeps the recording going when the analysis fails.
pub struct LiveCycles {
    watch: CycleWatch,
    /// `/cycles` in the recording (`None`: each trigger span is a file of its own).
    channel: Option<u16>,
    hub: Option<Arc<Hub>>,
    /// The analysis failed (said once): the recording goes on without it.
    stopped: bool,
}

impl LiveCycles {
    /// Adds `/cycles` to `sink` (before its first interface) and watches its frames
    /// (see [`CycleWatch::new`]); `hub` is the live page's, with `--live`. `None`, said on
    /// stderr, when the stand maps no `p_piston` or `phi`.
    pub fn attach<S: RecordingStatus>(
        sink: &mut S,
        decoder: &Decoder,
        run: &BTreeMap<String, String>,
        tare: Option<Meter>,
        hub: Option<Arc<Hub>>,
    ) -> crate::Result<Option<LiveCycles>> {
        let Some(watch) = CycleWatch::new(decoder.clone(), run, tare)? else {
            status!("live cycles: off (the stand maps no p_piston or no phi role)");
            return Ok(None);
        };
        let channel = match sink.own_channels() {
            Some(file) => {
                Some(file.add_json_channel(CYCLES_TOPIC, CYCLES_SCHEMA_NAME, CYCLES_SCHEMA)?)
            }
            None => {
                status!(
                    "live cycles: on stderr and the live page only (each trigger span is a file of its own: no /cycles channel)"
                );
                None
            }
        };
        if let Some(h) = &hub {
            h.set_cycle_limits(watch.seal_wear_decrement(), watch.relief_mpa());
        }
        Ok(Some(LiveCycles {
            watch,
            channel,
            hub,
            stopped: false,
        }))
    }

    fn publish<S: RecordingStatus>(
        &mut self,
        sink: &mut S,
        found: hydrobench_cycles::Result<Vec<LiveCycle>>,
        bar: &ProgressBar,
    ) -> crate::Result<()> {
        let found = match found {
            Ok(f) => f,
            Err(e) => {
                self.stopped = true;
                bar.suspend(|| {
                    status!(
                        "warning: live cycles stopped ({} published): {e}; the recording goes on (`hydrobench analyse` of the file analyses it whole)",
                        self.watch.published()
                    )
                });
                return Ok(());
            }
        };
        if self.watch.take_overlong() {
            bar.suspend(|| status!("warning: live cycles: no cycle ended for {MAX_WINDOW_S} s (or {MAX_ROWS} rows): the live analysis keeps the last {IDLE_S} s (the next cycle's accumulator figures may differ from `hydrobench analyse`'s)"));
        }
        for c in found {
            let text = serde_json::to_string(&c)
                .map_err(|e| crate::Error::Recording(format!("a /cycles message: {e}")))?;
            if let (Some(channel), Some(file)) = (self.channel, sink.own_channels()) {
                file.write_json(channel, c.t_ns, text.as_bytes())?;
            }
            if let Some(h) = &self.hub {
                h.publish_cycle(&text);
            }
            bar.suspend(|| status!("{}", describe(&c)));
        }
        Ok(())
    }

    /// Takes a frame the sink wrote; writes the cycles it made final.
    pub fn frame<S: RecordingStatus>(
        &mut self,
        sink: &mut S,
        frame: &Frame,
        bar: &ProgressBar,
    ) -> crate::Result<()> {
        if self.stopped {
            return Ok(());
        }
        let found = self.watch.frame(frame);
        self.publish(sink, found, bar)
    }

    /// The recording ended (before its file is finished): writes the cycles left.
    pub fn finish<S: RecordingStatus>(
        &mut self,
        sink: &mut S,
        bar: &ProgressBar,
    ) -> crate::Result<()> {
        if self.stopped {
            return Ok(());
        }
        let found = self.watch.finish();
        self.publish(sink, found, bar)
    }
}

/// The stderr line of a cycle.
fn describe(c: &LiveCycle) -> String {
    let x = &c.cycle;
    let mut s = format!(
        "cycle {}: peak {:.3} MPa, overshoot {:.3} MPa, log decrement {}, pump {:.2} kJ",
        x.cycle,
        x.peak_piston_mpa,
        x.overshoot_mpa,
        x.log_decrement.map_or("-".into(), |d| format!("{d:.3}")),
        x.pump_energy_kj
    );
    if x.seal_wear {
        s.push_str(&format!(
            "; ALARM seal wear (log decrement <= {})",
            c.seal_wear_decrement
        ));
    }
    if c.relief_valve {
        s.push_str(&format!(
            "; ALARM relief valve (peak >= {} MPa)",
            c.relief_mpa
        ));
    }
    s
}

/// The file sink with the cycle watch between it and the pipeline.
pub struct Watched<'a, S> {
    sink: &'a mut S,
    cycles: Option<&'a mut LiveCycles>,
    bar: &'a ProgressBar,
}

impl<'a, S: RecordingStatus> Watched<'a, S> {
    /// `sink` watched by `cycles` (said on `bar`'s stderr).
    pub fn new(
        sink: &'a mut S,
        cycles: Option<&'a mut LiveCycles>,
        bar: &'a ProgressBar,
    ) -> Watched<'a, S> {
        Watched { sink, cycles, bar }
    }

    /// The file sink.
    pub fn inner(&self) -> &S {
        self.sink
    }

    /// The recording ended: the cycles left are written (see [`LiveCycles::finish`]).
    pub fn finish(&mut self) -> crate::Result<()> {
        match self.cycles.as_deref_mut() {
            Some(c) => c.finish(self.sink, self.bar),
            None => Ok(()),
        }
    }
}

impl<S: RecordingStatus> Sink for Watched<'_, S> {
    fn interface(&mut self, iface: u16, name: &str) -> crate::Result<()> {
        self.sink.interface(iface, name)
    }
    fn frame(&mut self, frame: &Frame) -> crate::Result<()> {
        self.sink.frame(frame)?;
        match self.cycles.as_deref_mut() {
            Some(c) => c.frame(self.sink, frame, self.bar),
            None => Ok(()),
        }
    }
    fn drop_report(
        &mut self,
        t_ns: u64,
        iface: u16,
        dropped: u32,
        total: u32,
    ) -> crate::Result<()> {
        self.sink.drop_report(t_ns, iface, dropped, total)
    }
    fn notice(&mut self, t_ns: u64, iface: u16, message: &str) -> crate::Result<()> {
        self.sink.notice(t_ns, iface, message)
    }
    fn bad_line(&mut self) -> crate::Result<()> {
        self.sink.bad_line()
    }
    fn idle(&mut self) -> crate::Result<()> {
        self.sink.idle()
    }
}
