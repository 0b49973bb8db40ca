//! The streaming cycle watch: the cycles of a recording found while its samples arrive,
//! with the code `hydrobench analyse` runs on the finished file ([`segment`],
//! [`cycles`](crate::cycles)), so each is the cycle the analysis of the whole file finds.
//! The recorder's live cycles (`hydrobench_acquire::cycles_live`) take its measures,
//! `--trigger cycle` (`hydrobench_store::trigger`) its span; each caller decodes the frames
//! with its own decoder and pushes the samples of the roles ([`ROLES`]).
//!
//! **The rows `analyse::load` builds.** One row per piston-side pressure sample, `t_s` from
//! the run metadata's `start_ns` (else the first frame), the other roles held from their
//! latest sample at or before the row (NaN when flagged or older than 0.5 s, [`STALE_NS`]),
//! a role's column in the trace once it had a sample, the zeros of a tare
//! ([`CycleStream::set_zero`]) subtracted. A row is complete once a frame of a later time
//! came ([`CycleStream::frame`]).
//!
//! **The window.** The watch analyses a window of those rows: from the end of the last found
//! cycle's lift (less [`CycleOptions::rate_window_s`], so the boom rate there is the full
//! trace's) to the newest complete row. Segmentation is a state machine whose state at the end
//! of a lift, and in a hold where the signal is inside the dead band, does not depend on what
//! came before, so the window's cycles are the full trace's. A window that starts with a hold
//! longer than [`IDLE_S`] is cut to its last [`IDLE_KEPT_S`] before the next motion, at a row
//! in the dead band (harmless by the same argument); one longer than [`MAX_WINDOW_S`] or
//! [`MAX_ROWS`] is cut so however it looks ([`CycleStream::take_overlong`] says so once, and
//! the next cycle's span says [`CycleSpan::cut`]: its lowering may have started earlier).
//!
//! **When a cycle has ended.** A cycle is final once the rows reach
//! `t_lift_end + stop_window_s + 2 min_phase_s + rate_window_s` (3.1 s with the defaults,
//! [`settle_s`]): then its stop window is complete, no later motion can still merge with its
//! lift (a hold shorter than `min_phase_s` between two lifts is closed) and no motion that
//! starts in its stop window can still be shorter than `min_phase_s`. At the end of the
//! recording every cycle left is final (the file ends there too). The window is analysed
//! when the next cycle can be final, and at most every [`MIN_INTERVAL_NS`].
//!
//! Each final cycle comes with its span (its first lowering's first row, or its lift's, to
//! the stop window's last row, in frame time) and its measures ([`Cycle`]). Between two
//! analyses, [`CycleStream::earliest_start_ns`] bounds where a cycle not yet final can start
//! (a trigger's ring buffer keeps the frames from there on).

use hydrobench_model::trace::{Role, Trace, VALVE_PCT};

use crate::{Cycle, CycleOptions, EnergyParams, Phase, Result, Segment, boom_rate, segment};

/// The roles the cycles use, in the window's slots: the row base first.
pub const ROLES: [Role; 4] = [Role::PPiston, Role::Phi, Role::Valve, Role::PAccumulator];
/// The slot of phi in [`ROLES`].
const PHI: usize = 1;
/// A held value older than this is not used \[ns\] (`analyse::load::LoadOptions`' default).
pub const STALE_NS: u64 = 500_000_000;

/// The value of `samples` held at each row of `base` (both sorted by time \[ns\]): the
/// latest sample at or before the row's time, NaN when there is none or it is older than
/// `stale_ns`. A flagged sample (NaN) is never bridged by an older value. This is how
/// `analyse::load` aligns a recording's roles on the piston-pressure rows, and how the
/// stream builds its rows: one function, so that the two are the same rows.
pub fn held(base: &[(u64, f64)], samples: &[(u64, f64)], stale_ns: u64) -> Vec<f64> {
    let mut j = 0usize;
    base.iter()
        .map(|&(t, _)| {
            while j + 1 < samples.len() && samples[j + 1].0 <= t {
                j += 1;
            }
            match samples.get(j) {
                Some(&(ts, v)) if ts <= t && t - ts <= stale_ns => v,
                _ => f64::NAN,
            }
        })
        .collect()
}
/// A window that starts with a hold longer than this is cut \[s\].
pub const IDLE_S: f64 = 60.0;
/// Kept of such a hold before the next motion \[s\].
pub const IDLE_KEPT_S: f64 = 10.0;
/// A window longer than this is cut however it looks \[s\].
pub const MAX_WINDOW_S: f64 = 600.0;
/// ... and one of more rows than this (17 min of the stand's 1 kHz; 16 bytes a sample).
pub const MAX_ROWS: usize = 1_000_000;
/// At least this long between two analyses \[ns\].
pub const MIN_INTERVAL_NS: u64 = 100_000_000;

/// Settled after the lift's end \[s\]: see the module docs.
pub fn settle_s(o: &CycleOptions) -> f64 {
    o.stop_window_s.max(o.min_phase_s) + 2.0 * o.min_phase_s + o.rate_window_s
}

/// A cycle's span in frame time \[ns\], both ends included.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct CycleSpan {
    /// 1-based number of the cycle in the stream.
    pub cycle: usize,
    /// Its first row's time (its first lowering's, or its lift's).
    pub start_ns: u64,
    /// The lift's first row.
    pub lift_start_ns: u64,
    /// The lift's last row.
    pub lift_end_ns: u64,
    /// The stop window's last row.
    pub end_ns: u64,
    /// The window was cut ([`MAX_WINDOW_S`]) since the previous cycle: it may have started
    /// earlier.
    pub cut: bool,
}

/// A cycle found final.
#[derive(Debug)]
pub struct FinalCycle {
    /// Its span.
    pub span: CycleSpan,
    /// Its measures, as `hydrobench analyse` computes them (numbered as [`CycleSpan::cycle`]);
    /// an error of its own (a lift without a valid pressure) leaves the others.
    pub cycle: Result<Cycle>,
    /// The frame time at which it was found final \[ns\].
    pub t_ns: u64,
}

/// The samples of [`ROLES`] from the last cut on.
#[derive(Debug, Default)]
struct Window {
    /// Per slot: (t_ns, value) in time order (a stable insertion, as the loader's stable
    /// sort); NaN for a flagged sample.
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
                let mut held = held(base, &self.samples[slot], STALE_NS);
                held.iter_mut().for_each(|v| *v -= zero);
                held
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

/// Samples in, final cycles out, without I/O (see the module docs).
#[derive(Debug)]
pub struct CycleStream {
    window: Window,
    opts: CycleOptions,
    energy: EnergyParams,
    /// The run metadata's `start_ns`, else the first frame's time.
    origin_ns: Option<u64>,
    first_ns: Option<u64>,
    latest_ns: Option<u64>,
    /// Per slot, the zero to subtract.
    zeros: [f64; 4],
    /// The next analysis is due at this frame time \[ns\].
    due_ns: u64,
    found: usize,
    /// From the last analysis: no cycle not yet found starts before this \[ns\].
    earliest_ns: Option<u64>,
    /// The window was cut by [`MAX_WINDOW_S`] since the last cycle.
    cut: bool,
    /// Not yet said: the window was cut by [`MAX_WINDOW_S`].
    overlong: bool,
}

impl CycleStream {
    /// A watch with the analysis' options `opts` and energy constants `energy`; `origin_ns`
    /// is the run metadata's `start_ns` (`t_s = 0`; the first frame's time without it).
    pub fn new(opts: CycleOptions, energy: EnergyParams, origin_ns: Option<u64>) -> CycleStream {
        CycleStream {
            window: Window::default(),
            opts,
            energy,
            origin_ns,
            first_ns: None,
            latest_ns: None,
            zeros: [0.0; 4],
            due_ns: 0,
            found: 0,
            earliest_ns: None,
            cut: false,
            overlong: false,
        }
    }

    /// The cycle options.
    pub fn options(&self) -> &CycleOptions {
        &self.opts
    }

    /// Cycles found so far.
    pub fn found(&self) -> usize {
        self.found
    }

    /// A decoded sample at `t_ns` (NaN when flagged); a role not in [`ROLES`] is ignored.
    pub fn push(&mut self, t_ns: u64, role: Role, value: f64) {
        if let Some(slot) = ROLES.iter().position(|r| *r == role) {
            self.window.push(slot, t_ns, value);
        }
    }

    /// Subtracts `zero` from every value of `role` (the tare's zero), those pushed already
    /// too.
    pub fn set_zero(&mut self, role: Role, zero: f64) {
        if let Some(slot) = ROLES.iter().position(|r| *r == role) {
            self.zeros[slot] = zero;
        }
    }

    /// Every sample of the frame at `t_ns` is pushed: the rows before it are complete.
    pub fn frame(&mut self, t_ns: u64) {
        self.first_ns = Some(self.first_ns.map_or(t_ns, |f| f.min(t_ns)));
        self.latest_ns = Some(self.latest_ns.map_or(t_ns, |l| l.max(t_ns)));
    }

    /// The cycles final now, in order (the window is analysed when one can be).
    pub fn poll(&mut self) -> Result<Vec<FinalCycle>> {
        if self.latest_ns.is_none_or(|l| l < self.due_ns) {
            return Ok(Vec::new());
        }
        self.analyse(false)
    }

    /// The end of the stream: every cycle not yet found (as the analysis of the whole
    /// recording finds them: the last stop window cut at its end).
    pub fn finish(&mut self) -> Result<Vec<FinalCycle>> {
        self.analyse(true)
    }

    /// The earliest time a cycle not yet found can start \[ns\] (`None`: no row yet, any
    /// time from the next frame on).
    pub fn earliest_start_ns(&self) -> Option<u64> {
        self.earliest_ns
            .or_else(|| self.window.samples[0].first().map(|x| x.0))
    }

    /// Whether the window was cut by [`MAX_WINDOW_S`] or [`MAX_ROWS`] since the last call.
    pub fn take_overlong(&mut self) -> bool {
        std::mem::take(&mut self.overlong)
    }

    fn analyse(&mut self, finished: bool) -> Result<Vec<FinalCycle>> {
        let (Some(t0), Some(latest)) = (self.origin_ns.or(self.first_ns), self.latest_ns) else {
            return Ok(Vec::new());
        };
        let horizon = (!finished).then_some(latest);
        let trace = self.window.trace(t0, horizon, &self.zeros);
        self.due_ns = latest + MIN_INTERVAL_NS;
        if trace.is_empty() {
            return Ok(Vec::new());
        }
        // without phi there is no cycle (`analyse` refuses such a recording)
        let segs = if self.window.seen[PHI] {
            segment(&trace, &self.opts)?
        } else {
            Vec::new()
        };
        let t = trace.t_s();
        let n = t.len();
        let t_h = t[n - 1];
        let settle = settle_s(&self.opts);
        let lifts: Vec<usize> = (0..segs.len())
            .filter(|&i| segs[i].phase == Phase::Lift)
            .collect();
        let done = lifts
            .iter()
            .take_while(|&&si| finished || t_h >= segs[si].t_end_s + settle)
            .count();
        let measures = if done > 0 {
            crate::each_cycle(&trace, &segs, &self.opts, &self.energy, done)?
        } else {
            Vec::new()
        };
        let row_ns = |row: usize| self.window.samples[0][row].0;
        let mut out = Vec::new();
        let mut prev_lift_end = 0;
        for (&si, measured) in lifts[..done].iter().zip(measures) {
            let s = &segs[si];
            let span = span_rows(t, &segs, si, prev_lift_end, &self.opts);
            self.found += 1;
            let cycle = self.found;
            out.push(FinalCycle {
                span: CycleSpan {
                    cycle,
                    start_ns: row_ns(span.0),
                    lift_start_ns: row_ns(s.start),
                    lift_end_ns: row_ns(s.end - 1),
                    end_ns: row_ns(span.1),
                    cut: std::mem::take(&mut self.cut),
                },
                cycle: measured.map(|c| Cycle { cycle, ..c }),
                t_ns: latest,
            });
            prev_lift_end = s.end;
        }
        if finished {
            return Ok(out);
        }
        let next_s = lifts
            .get(done)
            .map_or(t_h + settle, |&si| segs[si].t_end_s + settle);
        let due = i128::from(t0) + (next_s * 1e9) as i128;
        self.due_ns = u64::try_from(due)
            .unwrap_or(0)
            .max(latest + MIN_INTERVAL_NS);
        // The next cycle starts at its first lowering, else at its lift; a phase that has
        // not lasted min_phase_s yet may still become one (its start within that time).
        let young = t_h - self.opts.min_phase_s - self.opts.rate_window_s;
        let from = prev_lift_end.min(n - 1);
        let next = segs
            .iter()
            .find(|x| x.phase != Phase::Hold && x.start >= from)
            .map(|x| x.start)
            .unwrap_or_else(|| t.partition_point(|&x| x < young).min(n - 1));
        self.earliest_ns = Some(row_ns(next.max(from)));
        match done.checked_sub(1).map(|k| &segs[lifts[k]]) {
            Some(lift) => {
                // from the lift's last rows on: the boom rate after it is the full trace's
                let from = t[lift.end - 1] - self.opts.rate_window_s;
                self.window.cut(t.partition_point(|&x| x < from));
            }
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
        let (target, capped) = if motion - t_first > IDLE_S {
            (motion - IDLE_KEPT_S, false)
        } else if t_h - t_first > MAX_WINDOW_S || t.len() > MAX_ROWS {
            let last = t[t.len().saturating_sub(MAX_ROWS / 10)];
            ((t_h - IDLE_S).max(last), true)
        } else {
            return;
        };
        let mut r = t.partition_point(|&x| x < target).min(t.len() - 1);
        let signal = match trace.column(VALVE_PCT).filter(|_| self.opts.use_valve) {
            Some(v) => Some((v.to_vec(), self.opts.valve_off_pct)),
            None => trace.column(Role::Phi.column()).map(|phi| {
                (
                    boom_rate(t, phi, self.opts.rate_window_s),
                    self.opts.rate_off_rad_s,
                )
            }),
        };
        if let Some((signal, off)) = signal {
            // NaN is no dead band
            let dead_band = |x: f64| x.abs() < off;
            let at = r;
            while r > 0 && !dead_band(signal[r]) {
                r -= 1;
            }
            if r == 0 && capped {
                // no dead band at all: cut where the cap says
                r = at;
            }
        }
        // without a phase signal there are no phases: nothing depends on the rows before
        let row = t.partition_point(|&x| x < t[r] - self.opts.rate_window_s);
        if row > 0 {
            self.overlong |= capped;
            self.cut |= capped;
            self.window.cut(row);
        }
    }
}

/// The rows of the cycle of the lift `segs[si]` (the lowering since the previous lift's end
/// `prev_lift_end`, the lift, the stop window up to `stop_window_s`, cut at the next move):
/// its first and its last row, as [`crate::cycles`] delimits it.
fn span_rows(
    t: &[f64],
    segs: &[Segment],
    si: usize,
    prev_lift_end: usize,
    opts: &CycleOptions,
) -> (usize, usize) {
    let s = &segs[si];
    let next_move = segs[si + 1..]
        .iter()
        .find(|x| x.phase != Phase::Hold)
        .map_or(t.len(), |x| x.start);
    let mut w_end = s.end;
    while w_end < next_move && t[w_end] - t[s.end - 1] <= opts.stop_window_s {
        w_end += 1;
    }
    let first = segs[..si]
        .iter()
        .find(|x| x.phase == Phase::Lower && x.start >= prev_lift_end)
        .map_or(s.start, |l| l.start);
    (first, w_end.max(s.end) - 1)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fixture::energy;
    use crate::{cycles, segment};
    use hydrobench_model::noise::Rng;
    use hydrobench_model::trace::PHI_RAD;

    /// One event of a synthetic run: a sample of the role in slot `.1` of [`ROLES`] at `t_ns`.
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

    /// The stream of the analysis' defaults, `start_ns` = [`T0`].
    fn stream() -> CycleStream {
        CycleStream::new(CycleOptions::default(), energy(), Some(T0))
    }

    /// A sample and, when the next event is of a later time, the end of its frame: the
    /// cycles that made final.
    fn feed(s: &mut CycleStream, events: &[Event], i: usize) -> Vec<FinalCycle> {
        let (t, slot, v) = events[i];
        s.push(t, ROLES[slot], v);
        if events.get(i + 1).is_none_or(|e| e.0 != t) {
            s.frame(t);
            return s.poll().expect("analysed");
        }
        Vec::new()
    }

    fn measures(found: Vec<FinalCycle>) -> Vec<Cycle> {
        found
            .into_iter()
            .map(|f| f.cycle.expect("measured"))
            .collect()
    }

    /// The events through the stream: the cycles it found and the largest window it held
    /// [rows]; and the cycles of the whole run's trace, analysed at once.
    fn live_and_whole(events: &[Event]) -> (Vec<Cycle>, usize, Vec<Cycle>) {
        let mut s = stream();
        let mut whole = Window::default();
        let mut live = Vec::new();
        let mut largest = 0;
        for (i, &(t, slot, v)) in events.iter().enumerate() {
            whole.push(slot, t, v);
            live.extend(measures(feed(&mut s, events, i)));
            largest = largest.max(s.window.samples[0].len());
        }
        live.extend(measures(s.finish().expect("analysed")));
        let trace = whole.trace(T0, None, &[0.0; 4]);
        let o = CycleOptions::default();
        let segs = segment(&trace, &o).expect("segments");
        let all = cycles(&trace, &segs, &o, &energy()).expect("cycles");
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
    fn the_streamed_cycles_are_the_whole_traces_following_the_valve() {
        let (live, largest, all) = live_and_whole(&run(&bench(), true, 1));
        assert_eq!(all.len(), 4, "{all:?}");
        assert_eq!(live, all);
        // the 75 s rest was cut: the window never held more than a minute and a cycle
        assert!(largest < 66_000, "{largest} rows");
    }

    #[test]
    fn the_streamed_cycles_are_the_whole_traces_following_the_boom_rate() {
        for seed in 1..=3 {
            let (live, largest, all) = live_and_whole(&run(&bench(), false, seed));
            assert_eq!(all.len(), 4, "seed {seed}: {all:?}");
            assert_eq!(live, all, "seed {seed}");
            assert!(largest < 66_000, "{largest} rows");
        }
    }

    #[test]
    fn a_cycle_is_final_when_its_stop_is_settled_not_before() {
        let mut s = stream();
        let events = run(&[(0, 2.0), (1, 3.0), (0, 10.0)], true, 4);
        let mut when = Vec::new();
        for i in 0..events.len() {
            for c in feed(&mut s, &events, i) {
                when.push((c.t_ns, c.cycle.expect("measured").t_lift_end_s));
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
        let mut s = stream();
        let mut overlong = false;
        let mut largest = 0;
        let events = run(&[(0, 2.0), (-1, 2.0), (0, 660.0)], true, 5);
        for i in 0..events.len() {
            assert!(feed(&mut s, &events, i).is_empty());
            overlong |= s.take_overlong();
            largest = largest.max(s.window.samples[0].len());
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

    /// Boom angle of a bench cycle of 12 s without a valve column (the segments follow the
    /// boom rate): hold, lower 1..4 s, hold, lift 6..9.2 s with a 0.2 s stop at 7.5 s (a
    /// gap the analysis closes), hold with a 0.3 s jerk up at 10.5 s and back at 11 s (a
    /// lift and a lowering too short to count), at 0.1 rad/s.
    fn phi(t: f64) -> f64 {
        let c = t % 12.0;
        let ramp = |a: f64, b: f64| (c.clamp(a, b) - a) * 0.1;
        -ramp(1.0, 4.0) + ramp(6.0, 7.5) + ramp(7.7, 9.2) + ramp(10.5, 10.8) - ramp(11.0, 11.3)
    }

    /// The spans of the analysis' rule on the whole trace (hydrobench_cycles::cycles'
    /// cycle: the lowering since the previous lift, the lift, its stop window).
    fn whole(t: &[f64], segs: &[Segment], opts: &CycleOptions) -> Vec<(usize, usize, usize)> {
        let mut out = Vec::new();
        let mut prev = 0;
        for (si, s) in segs.iter().enumerate() {
            if s.phase != Phase::Lift {
                continue;
            }
            let first = segs[..si]
                .iter()
                .find(|x| x.phase == Phase::Lower && x.start >= prev)
                .map_or(s.start, |l| l.start);
            let next = segs[si + 1..]
                .iter()
                .find(|x| x.phase != Phase::Hold)
                .map_or(t.len(), |x| x.start);
            let mut w = s.end;
            while w < next && t[w] - t[s.end - 1] <= opts.stop_window_s {
                w += 1;
            }
            out.push((first, s.start, w - 1));
            prev = s.end;
        }
        out
    }

    #[test]
    fn spans_found_while_streaming_are_the_whole_traces() -> Result<()> {
        let opts = CycleOptions::default();
        let n = 4 * 12_000; // four cycles at 1 kHz
        let t0 = 5_000_000_000u64;
        let t_ns: Vec<u64> = (0..n).map(|k| t0 + k as u64 * 1_000_000).collect();
        let t_s: Vec<f64> = (0..n).map(|k| k as f64 / 1e3).collect();
        let phis: Vec<f64> = t_s.iter().map(|&t| phi(t)).collect();
        let mut stream = CycleStream::new(opts.clone(), energy(), None);
        let mut got = Vec::new();
        for k in 0..n {
            stream.push(t_ns[k], Role::PPiston, 10.0);
            stream.push(t_ns[k], Role::Phi, phis[k]);
            stream.frame(t_ns[k]);
            got.extend(stream.poll()?.into_iter().map(|f| f.span));
        }
        got.extend(stream.finish()?.into_iter().map(|f| f.span));
        let mut trace = Trace::new(t_s.clone());
        trace.set_column(PHI_RAD, phis);
        let segs = segment(&trace, &opts)?;
        let want = whole(&t_s, &segs, &opts);
        assert_eq!(want.len(), 4, "{segs:?}");
        // by hand: the lift starts where the rate passes 0.02 rad/s inside the centred
        // window (6.0 s + about 0.05 s) and its stop at 7.5 s is closed into it
        assert!((t_s[want[0].1] - 6.0).abs() < 0.1, "{}", t_s[want[0].1]);
        assert_eq!(got.len(), want.len());
        for (g, (first, lift, end)) in got.iter().zip(&want) {
            assert_eq!(
                (g.start_ns, g.lift_start_ns, g.end_ns),
                (t_ns[*first], t_ns[*lift], t_ns[*end]),
                "cycle {}",
                g.cycle
            );
            assert!(!g.cut);
        }
        Ok(())
    }
}
