//! The live cycle watch: while a recording is written, each lift-hold-lower cycle is
//! analysed the moment it ends, with the code `hydrobench analyse` runs on the finished file
//! (`hydrobench-cycles`: [`segment`], [`cycles`], [`descriptive`]), and published on the
//! recording's `/cycles` channel (JSON with a jsonschema, [`CYCLES_SCHEMA`]: plottable in
//! Foxglove) and to the live page.
//!
//! **The same numbers as `analyse`.** The watch decodes the frames the sink writes with the
//! recording's own decoder and builds the rows `analyse::load` builds: one row per
//! piston-side pressure sample, `t_s` from the run metadata's `start_ns` (else the first
//! frame), the other roles held from their latest sample at or before the row (NaN when
//! flagged or older than 0.5 s), the tare's zeros subtracted once its window closed. It
//! analyses a window of those rows: from the end of the last published cycle's lift
//! (less [`CycleOptions::rate_window_s`], so the boom rate there is the full trace's) to the
//! newest row. Segmentation is a state machine whose state at the end of a lift, and in a
//! hold where the signal is inside the dead band, does not depend on what came before, so the
//! window's cycles are the full trace's.
//!
//! **When a cycle has ended.** A cycle is final once the rows reach
//! `t_lift_end + stop_window_s + 2 min_phase_s + rate_window_s` (3.1 s with the defaults):
//! then its stop window is complete, no later motion can still merge with its lift (a hold
//! shorter than `min_phase_s` between two lifts is closed) and no motion that starts in its
//! stop window can still be shorter than `min_phase_s`. At the end of the recording every
//! cycle left is final (the file ends there too).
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
use hydrobench_cycles::{
    Cycle, CycleOptions, EnergyParams, Phase, Segment, boom_rate, cycles, segment,
};
use hydrobench_model::bench::key;
use hydrobench_model::params::Params;
use hydrobench_model::trace::{Trace, VALVE_PCT};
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

/// The roles the cycles use, in the window's slots: the row base first.
const ROLES: [Role; 4] = [Role::PPiston, Role::Phi, Role::Valve, Role::PAccumulator];
/// A held value older than this is not used \[ns\] (`analyse::load::LoadOptions`' default).
const STALE_NS: u64 = 500_000_000;
/// A window that starts with a hold longer than this is cut \[s\].
const IDLE_S: f64 = 60.0;
/// Kept of such a hold before the next motion \[s\].
const IDLE_KEPT_S: f64 = 10.0;
/// A window longer than this is cut however it looks (a warning says so) \[s\].
const MAX_WINDOW_S: f64 = 600.0;
/// ... and one of more rows than this (17 min of the stand's 1 kHz; 16 bytes a sample).
const MAX_ROWS: usize = 1_000_000;
/// At least this long between two analyses \[ns\].
const MIN_INTERVAL_NS: u64 = 100_000_000;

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

/// The decoded samples of the roles the cycles use, from the last cut on.
#[derive(Debug, Default)]
struct Window {
    /// Per slot of [`ROLES`]: (t_ns, value) in time order (a stable insertion, as the
    /// loader's stable sort); NaN for a flagged sample.
    samples: [Vec<(u64, f64)>; 4],
    /// Whether the role had a sample since the recording started (its column is in the
    /// trace, as the loader includes every role with a sample).
    seen: [bool; 4],
}

impl Window {
    fn push(&mut self, slot: usize, t_ns: u64, value: f64) {
        let v = &mut self.samples[slot];
        let at = if v.last().is_none_or(|l| l.0 <= t_ns) {
            v.len()
        } else {
            v.partition_point(|x| x.0 <= t_ns)
        };
        v.insert(at, (t_ns, value));
        self.seen[slot] = true;
    }

    /// The trace of the rows before `horizon_ns` (all with `None`), `t_s` from `t0_ns`,
    /// `zeros` subtracted: the loader's rows.
    fn trace(&self, t0_ns: u64, horizon_ns: Option<u64>, zeros: &[f64; 4]) -> Trace {
        let base = &self.samples[0];
        let n = horizon_ns.map_or(base.len(), |h| base.partition_point(|x| x.0 < h));
        let base = &base[..n];
        let t_s = base
            .iter()
            .map(|(t, _)| (i128::from(*t) - i128::from(t0_ns)) as f64 / 1e9)
            .collect();
        let mut trace = Trace::new(t_s);
        for (slot, role) in ROLES.iter().enumerate() {
            if !self.seen[slot] {
                continue;
            }
            let zero = zeros[slot];
            let values = if slot == 0 {
                base.iter().map(|&(_, v)| v - zero).collect()
            } else {
                let s = &self.samples[slot];
                let mut j = 0usize;
                base.iter()
                    .map(|&(t, _)| {
                        while j + 1 < s.len() && s[j + 1].0 <= t {
                            j += 1;
                        }
                        match s.get(j) {
                            Some(&(ts, v)) if ts <= t && t - ts <= STALE_NS => v - zero,
                            _ => f64::NAN,
                        }
                    })
                    .collect()
            };
            trace.set_column(role.column(), values);
        }
        trace
    }

    /// Drops the rows before `row`, and of the other roles every sample but the latest at
    /// or before that row's time (the one a later row may still hold).
    fn cut(&mut self, row: usize) {
        let base = &mut self.samples[0];
        let row = row.min(base.len());
        let Some(&(t, _)) = base.get(row) else {
            base.clear();
            return;
        };
        base.drain(..row);
        for s in &mut self.samples[1..] {
            let keep = s.partition_point(|x| x.0 <= t).saturating_sub(1);
            s.drain(..keep);
        }
    }
}

/// Frames in, finished cycles out: the watch without I/O (see the module docs).
#[derive(Debug)]
pub struct CycleWatch {
    decoder: Decoder,
    window: Window,
    opts: CycleOptions,
    energy: EnergyParams,
    relief_mpa: f64,
    /// The run metadata's `start_ns`, else the first frame's time.
    origin_ns: Option<u64>,
    first_ns: Option<u64>,
    latest_ns: Option<u64>,
    /// The tare being measured (no analysis until it is decided), as the sink measures it.
    tare: Option<Meter>,
    /// Per slot, the zero to subtract.
    zeros: [f64; 4],
    /// The next analysis is due at this frame time \[ns\].
    due_ns: u64,
    published: usize,
    peaks: Vec<f64>,
    seal_wear_cycles: usize,
    relief_valve_cycles: usize,
    /// Said once: the window grew past [`MAX_WINDOW_S`].
    pub(crate) overlong: bool,
}

/// Settled after the lift's end \[s\]: see the module docs.
fn settle_s(o: &CycleOptions) -> f64 {
    o.stop_window_s.max(o.min_phase_s) + 2.0 * o.min_phase_s + o.rate_window_s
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
        let relief_mpa = params.p_relief / 1e6;
        Ok(Some(CycleWatch {
            decoder,
            window: Window::default(),
            opts: CycleOptions::default(),
            energy: EnergyParams::from_params(&params),
            relief_mpa,
            origin_ns: run
                .get(key::TRACE_ORIGIN_NS)
                .and_then(|s| s.parse::<u64>().ok()),
            first_ns: None,
            latest_ns: None,
            tare,
            zeros: [0.0; 4],
            due_ns: 0,
            published: 0,
            peaks: Vec::new(),
            seal_wear_cycles: 0,
            relief_valve_cycles: 0,
            overlong: false,
        }))
    }

    /// The relief-valve setting the alarm uses \[MPa\].
    pub fn relief_mpa(&self) -> f64 {
        self.relief_mpa
    }

    /// Cycles published so far.
    pub fn published(&self) -> usize {
        self.published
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
                    if let Some(slot) = ROLES.iter().position(|r| *r == z.role) {
                        self.zeros[slot] = z.offset;
                    }
                }
            }
            self.tare = None;
        }
        let (window, tare) = (&mut self.window, &mut self.tare);
        let mut samples = Vec::new();
        let want = tare.is_some();
        self.decoder.decode(frame, &mut |s| {
            if want {
                samples.push(s);
            }
            let Some(slot) = s.role.and_then(|r| ROLES.iter().position(|x| *x == r)) else {
                return;
            };
            let value = match s.status {
                SampleStatus::Valid => s.value,
                _ => f64::NAN,
            };
            window.push(slot, s.t_ns, value);
        });
        if let Some(meter) = tare.as_mut() {
            meter.push(t, &samples);
        }
        self.advance(t)
    }

    /// The frame at `t_ns` is in the window: the cycles it made final.
    fn advance(&mut self, t_ns: u64) -> hydrobench_cycles::Result<Vec<LiveCycle>> {
        self.first_ns = Some(self.first_ns.map_or(t_ns, |f| f.min(t_ns)));
        self.latest_ns = Some(self.latest_ns.map_or(t_ns, |l| l.max(t_ns)));
        if self.tare.is_some() || t_ns < self.due_ns {
            return Ok(Vec::new());
        }
        self.analyse(false)
    }

    /// The recording ended: every cycle not yet published.
    pub fn finish(&mut self) -> hydrobench_cycles::Result<Vec<LiveCycle>> {
        if self.tare.is_some() {
            // the recording ended inside the tare window: the sink refuses it
            return Ok(Vec::new());
        }
        self.analyse(true)
    }

    fn analyse(&mut self, finished: bool) -> hydrobench_cycles::Result<Vec<LiveCycle>> {
        let (Some(t0), Some(latest)) = (self.origin_ns.or(self.first_ns), self.latest_ns) else {
            return Ok(Vec::new());
        };
        let horizon = (!finished).then_some(latest);
        let trace = self.window.trace(t0, horizon, &self.zeros);
        self.due_ns = latest + MIN_INTERVAL_NS;
        if trace.is_empty() {
            return Ok(Vec::new());
        }
        let segs = segment(&trace, &self.opts)?;
        let found = cycles(&trace, &segs, &self.opts, &self.energy)?;
        let t = trace.t_s();
        let t_h = t[t.len() - 1];
        let settle = settle_s(&self.opts);
        let lifts: Vec<&Segment> = segs.iter().filter(|s| s.phase == Phase::Lift).collect();
        let mut out = Vec::new();
        let mut cut = None;
        let mut next = None;
        for (mut c, lift) in found.into_iter().zip(lifts) {
            if !finished && t_h < lift.t_end_s + settle {
                next = Some(lift.t_end_s + settle);
                break;
            }
            self.published += 1;
            c.cycle = self.published;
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
                seal_wear_decrement: self.opts.seal_wear_decrement,
                relief_mpa: self.relief_mpa,
                table1: descriptive(&self.peaks).ok(),
                t_ns: latest,
            });
            // from the lift's last rows on: the boom rate after it is the full trace's
            let from = t[lift.end - 1] - self.opts.rate_window_s;
            cut = Some(t.partition_point(|&x| x < from));
        }
        if finished {
            return Ok(out);
        }
        let next_s = next.unwrap_or(t_h + settle);
        let due = i128::from(t0) + (next_s * 1e9) as i128;
        self.due_ns = u64::try_from(due)
            .unwrap_or(0)
            .max(latest + MIN_INTERVAL_NS);
        match cut {
            Some(row) => self.window.cut(row),
            None => self.trim_idle(&trace, &segs),
        }
        Ok(out)
    }

    /// A window that starts with a long hold is cut inside it, where the phase signal is in
    /// the dead band (the hold's state there does not depend on what came before); one
    /// longer than [`MAX_WINDOW_S`] or [`MAX_ROWS`] is cut so however it looks.
    fn trim_idle(&mut self, trace: &Trace, segs: &[Segment]) {
        let t = trace.t_s();
        let (t_first, t_h) = (t[0], t[t.len() - 1]);
        let motion = segs
            .iter()
            .find(|s| s.phase != Phase::Hold)
            .map_or(t_h, |s| s.t_start_s);
        let target = if motion - t_first > IDLE_S {
            motion - IDLE_KEPT_S
        } else if t_h - t_first > MAX_WINDOW_S || t.len() > MAX_ROWS {
            self.overlong = true;
            (t_h - IDLE_S).max(t[t.len().saturating_sub(MAX_ROWS / 10)])
        } else {
            return;
        };
        let (signal, off) = match trace.column(VALVE_PCT).filter(|_| self.opts.use_valve) {
            Some(v) => (v.to_vec(), self.opts.valve_off_pct),
            None => match trace.column(Role::Phi.column()) {
                Some(phi) => (
                    boom_rate(t, phi, self.opts.rate_window_s),
                    self.opts.rate_off_rad_s,
                ),
                None => return,
            },
        };
        let mut r = t.partition_point(|&x| x < target).min(t.len() - 1);
        // NaN is no dead band
        let dead_band = |x: f64| x.abs() < off;
        while r > 0 && !dead_band(signal[r]) {
            r -= 1;
        }
        let from = t[r] - self.opts.rate_window_s;
        let row = t.partition_point(|&x| x < from);
        if row > 0 {
            self.window.cut(row);
        }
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
            h.set_cycle_limits(watch.opts.seal_wear_decrement, watch.relief_mpa());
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
        if self.watch.overlong {
            self.watch.overlong = false;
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

#[cfg(test)]
mod tests {
    use super::*;
    use hydrobench_model::noise::Rng;

    /// One event of a synthetic run: a sample of the role in `slot` at `t_ns`.
    type Event = (u64, usize, f64);

    const MS: u64 = 1_000_000;
    const T0: u64 = 1_700_000_000_000_000_000;

    /// A bench run with the stand's rates (p_piston and p_accumulator 1 kHz, phi 100 Hz,
    /// the valve 50 Hz when `valve`), noise on the pressures and the angle, and the stretches
    /// `(phase, seconds)` in order: `-1` lower, `0` hold, `1` lift. Lift: 12 MPa with a
    /// start spike and, in the hold after it, a ringing that decays with `delta`; the angle
    /// moves 0.1 rad/s; phi is silent for 0.8 s inside the second lift (stale values).
    fn run(stretches: &[(i8, f64)], valve: bool, seed: u64) -> Vec<Event> {
        let mut rng = Rng::new(seed);
        let mut events = Vec::new();
        let (mut t, mut phi, mut since_lift, mut lifts) = (0.0f64, 0.3f64, f64::INFINITY, 0);
        for &(phase, secs) in stretches {
            if phase == 1 {
                lifts += 1;
            }
            let n = (secs * 1000.0) as u64;
            for k in 0..n {
                let s = k as f64 / 1000.0;
                let t_ns = T0 + (t * 1e9) as u64 + k * MS;
                phi += f64::from(phase) * 0.1e-3;
                let p = match phase {
                    1 => 12.0 + 3.0 * (-s / 0.05).exp() * (s / 0.05).min(1.0),
                    -1 => 4.0,
                    _ => {
                        let r = since_lift + s;
                        8.0 + 2.0
                            * (-0.4 * r / 0.25).exp()
                            * (std::f64::consts::TAU * r / 0.25).cos()
                    }
                };
                events.push((t_ns, 0, p + 0.02 * rng.normal()));
                events.push((t_ns, 3, 10.0 - 0.5 * f64::from(phase) + 0.01 * rng.normal()));
                let silent = lifts == 2 && phase == 1 && (0.5..1.3).contains(&s);
                if k % 10 == 3 && !silent {
                    events.push((t_ns + 200_000, 1, phi + 0.001 * rng.normal()));
                }
                if valve && k % 20 == 7 {
                    events.push((t_ns + 300_000, 2, 100.0 * f64::from(phase)));
                }
            }
            t += secs;
            since_lift = if phase == 1 { 0.0 } else { since_lift + secs };
        }
        events.sort_by_key(|e| e.0);
        events
    }

    /// The watch of the built-in stand, `start_ns` = [`T0`].
    fn watch() -> CycleWatch {
        let stand = crate::stand::StandConfig::from_toml_str(crate::STAND_TOML).expect("stand");
        let decoder = Decoder::new(crate::STAND_DBC, &stand).expect("decoder");
        let run = BTreeMap::from([(key::TRACE_ORIGIN_NS.to_owned(), T0.to_string())]);
        CycleWatch::new(decoder, &run, None)
            .expect("parameters")
            .expect("the stand maps p_piston and phi")
    }

    /// The events through the watch: the cycles it published and the largest window it
    /// held [rows]; and the cycles of the whole run's trace, analysed at once.
    fn live_and_whole(events: &[Event]) -> (Vec<Cycle>, usize, Vec<Cycle>) {
        let mut w = watch();
        let mut whole = Window::default();
        let mut live = Vec::new();
        let mut largest = 0;
        for (i, &(t, slot, v)) in events.iter().enumerate() {
            w.window.push(slot, t, v);
            whole.push(slot, t, v);
            if events.get(i + 1).is_none_or(|e| e.0 != t) {
                live.extend(w.advance(t).expect("analysed").into_iter().map(|c| c.cycle));
                largest = largest.max(w.window.samples[0].len());
            }
        }
        live.extend(w.finish().expect("analysed").into_iter().map(|c| c.cycle));
        let trace = whole.trace(T0, None, &[0.0; 4]);
        let o = CycleOptions::default();
        let segs = segment(&trace, &o).expect("segments");
        let all = cycles(&trace, &segs, &o, &w.energy).expect("cycles");
        (live, largest, all)
    }

    /// Lower, hold, lift, hold cycles: short blips that are hold, a 75 s rest after a lift
    /// (the window is cut inside it), a second lift whose angle goes silent, a lowering
    /// right after a lift.
    fn bench() -> Vec<(i8, f64)> {
        vec![
            (0, 3.0),
            (-1, 2.0),
            (0, 1.0),
            (1, 3.0),
            (0, 4.0),
            (-1, 2.0),
            (0, 0.8),
            (1, 0.2), // a blip: hold
            (0, 0.6),
            (1, 3.5),
            (0, 75.0),
            (-1, 2.5),
            (0, 1.0),
            (1, 3.0),
            (-1, 2.0), // right after the lift
            (0, 0.3),
            (1, 0.3), // a blip: hold
            (0, 5.0),
            (1, 2.8),
            (0, 2.5),
        ]
    }

    #[test]
    fn the_live_cycles_are_the_whole_traces_following_the_valve() {
        let (live, largest, all) = live_and_whole(&run(&bench(), true, 1));
        assert_eq!(all.len(), 4, "{all:?}");
        assert_eq!(live, all);
        // the 75 s rest was cut: the window never held more than a minute and a cycle
        assert!(largest < 66_000, "{largest} rows");
    }

    #[test]
    fn the_live_cycles_are_the_whole_traces_following_the_boom_rate() {
        for seed in 1..=3 {
            let (live, largest, all) = live_and_whole(&run(&bench(), false, seed));
            assert_eq!(all.len(), 4, "seed {seed}: {all:?}");
            assert_eq!(live, all, "seed {seed}");
            assert!(largest < 66_000, "{largest} rows");
        }
    }

    #[test]
    fn a_cycle_is_written_when_its_stop_is_settled_not_before() {
        let mut w = watch();
        let events = run(&[(0, 2.0), (1, 3.0), (0, 10.0)], true, 4);
        let mut when = Vec::new();
        for &(t, slot, v) in &events {
            w.window.push(slot, t, v);
            for c in w.advance(t).expect("analysed") {
                when.push((c.t_ns, c.cycle.t_lift_end_s));
            }
        }
        let [(t_ns, end)] = when[..] else {
            panic!("one cycle: {when:?}")
        };
        let at = (t_ns - T0) as f64 / 1e9;
        // stop window 2 s + 2 x 0.5 s + 0.1 s after the lift, within the 0.1 s between looks
        assert!(
            (end + 3.1..end + 3.21).contains(&at),
            "{at} s, lift end {end} s"
        );
    }

    #[test]
    fn a_window_without_an_end_is_cut_and_said() {
        // a lowering, then 11 minutes without a lift: the accumulator figures of the next
        // cycle need the lowering, so only the cap cuts it
        let mut w = watch();
        let mut overlong = false;
        let mut largest = 0;
        for &(t, slot, v) in &run(&[(0, 2.0), (-1, 2.0), (0, 660.0)], true, 5) {
            w.window.push(slot, t, v);
            assert!(w.advance(t).expect("analysed").is_empty());
            overlong |= std::mem::take(&mut w.overlong);
            largest = largest.max(w.window.samples[0].len());
        }
        assert!(overlong);
        assert!(largest <= 605_000, "{largest} rows");
    }

    #[test]
    fn a_sample_out_of_order_goes_where_the_loader_would_sort_it() {
        let mut w = Window::default();
        for (t, v) in [(10, 1.0), (30, 3.0), (20, 2.0), (20, 2.5), (40, 4.0)] {
            w.push(0, t, v);
        }
        let got: Vec<(u64, f64)> = w.samples[0].clone();
        assert_eq!(got, [(10, 1.0), (20, 2.0), (20, 2.5), (30, 3.0), (40, 4.0)]);
        // the rows before a horizon are those strictly before it
        assert_eq!(w.trace(0, Some(30), &[0.0; 4]).len(), 3);
    }
}
