//! `--trigger cycle`: the lift-hold-lower cycles of the stream as `hydrobench analyse`
//! segments them, found while the frames arrive.
//!
//! The rows are built as `analyse::load` builds a recording's trace: one row per
//! piston-pressure sample, the boom angle and the valve command held at their latest sample
//! at or before the row's time (NaN when that sample is flagged or older than
//! [`STALE_S`]), `t_s` from the run's `start_ns` or the first frame. The segmentation is
//! `hydrobench_cycles::segment` itself, run on the rows since the previous cycle's lift
//! ended. A cycle is the one of `hydrobench_cycles::cycles`: the lowering phases since the
//! previous lift, the lift, and its stop window; its span runs from its first lowering's
//! first row (the lift's, without a lowering) to the stop window's last row.
//!
//! A cycle is reported once the rows after its lift are long enough that more rows cannot
//! change its segments ([`CycleWatch::settle_s`]): the stop window, a phase shorter than
//! `min_phase_s` turned to hold, a hold gap that short closed, the boom rate's window.

use hydrobench_can::decode::{Sample, SampleStatus};
use hydrobench_can::stand::Role;
use hydrobench_cycles::{CycleOptions, Phase, segment};
use hydrobench_model::trace::{PHI_RAD, Trace, VALVE_PCT};

use crate::{Error, Result};

/// A held value older than this is not used (`analyse::load`'s default `stale_s`) \[s\].
pub const STALE_S: f64 = 0.5;

/// The segments are computed again after this much new frame time \[s\].
const CHECK_S: f64 = 0.25;

/// A cycle longer than this (from its first lowering) is cut at its start: the rows kept
/// are bounded \[s\].
pub const MAX_CYCLE_S: f64 = 300.0;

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
    /// The rows before [`MAX_CYCLE_S`] were dropped: the cycle started earlier.
    pub cut: bool,
}

/// Finds the cycles of a stream of decoded samples (see the module docs).
#[derive(Debug)]
pub struct CycleWatch {
    opts: CycleOptions,
    use_valve: bool,
    /// `t_s = 0` \[ns\]; the first frame's time when the run metadata has none.
    origin_ns: Option<u64>,
    /// Piston samples whose row waits for the frames of its time: (t_ns, value).
    pending: Vec<(u64, f64)>,
    /// Latest sample of phi and valve: (t_ns, value, NaN when flagged).
    phi: Option<(u64, f64)>,
    valve: Option<(u64, f64)>,
    /// The rows kept.
    t_ns: Vec<u64>,
    t_s: Vec<f64>,
    phi_col: Vec<f64>,
    valve_col: Vec<f64>,
    /// Rows before this one belong to the previous cycle (its lift's end).
    origin_row: usize,
    last_check_s: f64,
    /// From the last segmentation: no cycle not yet reported starts before this \[ns\].
    earliest_ns: Option<u64>,
    cycles: usize,
    cut: bool,
}

impl CycleWatch {
    /// A watch with the analysis' options; `use_valve` when the stand maps the valve
    /// command (the trace then has the column, and the segments follow it), `origin_ns`
    /// the run metadata's `start_ns`.
    pub fn new(opts: CycleOptions, use_valve: bool, origin_ns: Option<u64>) -> CycleWatch {
        CycleWatch {
            use_valve: use_valve && opts.use_valve,
            opts,
            origin_ns,
            pending: Vec::new(),
            phi: None,
            valve: None,
            t_ns: Vec::new(),
            t_s: Vec::new(),
            phi_col: Vec::new(),
            valve_col: Vec::new(),
            origin_row: 0,
            last_check_s: f64::NEG_INFINITY,
            earliest_ns: None,
            cycles: 0,
            cut: false,
        }
    }

    /// How long after a lift's end its cycle is known \[s\].
    pub fn settle_s(&self) -> f64 {
        self.opts.stop_window_s + 2.0 * self.opts.min_phase_s + self.opts.rate_window_s
    }

    /// The earliest time a cycle not yet reported can start \[ns\] (`None`: any time from
    /// the next frame on).
    pub fn earliest_start_ns(&self) -> Option<u64> {
        let kept = self
            .earliest_ns
            .or_else(|| self.t_ns.get(self.origin_row).copied());
        let pending = self.pending.first().map(|p| p.0);
        match (kept, pending) {
            (Some(a), Some(b)) => Some(a.min(b)),
            (a, b) => a.or(b),
        }
    }

    /// The samples of a frame at `t_ns`; the cycles this frame completes.
    pub fn push(&mut self, t_ns: u64, samples: &[Sample]) -> Result<Vec<CycleSpan>> {
        self.origin_ns.get_or_insert(t_ns);
        // every frame up to a pending row's time has arrived: its row is complete
        let due = self.pending.iter().take_while(|p| p.0 < t_ns).count();
        let rows: Vec<(u64, f64)> = self.pending.drain(..due).collect();
        for (t, _) in rows {
            self.add_row(t);
        }
        for s in samples {
            let value = if s.status == SampleStatus::Valid {
                s.value
            } else {
                f64::NAN
            };
            match s.role {
                Some(Role::PPiston) => self.pending.push((s.t_ns, value)),
                Some(Role::Phi) => self.phi = Some((s.t_ns, value)),
                Some(Role::Valve) => self.valve = Some((s.t_ns, value)),
                _ => {}
            }
        }
        let now = self.t_s.last().copied().unwrap_or(f64::NEG_INFINITY);
        if now - self.last_check_s < CHECK_S {
            return Ok(Vec::new());
        }
        self.last_check_s = now;
        self.bound();
        self.find(false)
    }

    /// The end of the stream: the rows pending and every cycle left (as the analysis of
    /// the whole recording finds them: the last stop window cut at its end).
    pub fn finish(&mut self) -> Result<Vec<CycleSpan>> {
        let rows: Vec<(u64, f64)> = self.pending.drain(..).collect();
        for (t, _) in rows {
            self.add_row(t);
        }
        self.find(true)
    }

    fn held(&self, sample: Option<(u64, f64)>, t: u64) -> f64 {
        match sample {
            Some((ts, v)) if ts <= t && (t - ts) as f64 / 1e9 <= STALE_S => v,
            _ => f64::NAN,
        }
    }

    fn add_row(&mut self, t: u64) {
        let origin = self.origin_ns.unwrap_or(t);
        self.t_ns.push(t);
        // the difference in integers, as analyse::load computes it
        self.t_s
            .push((i128::from(t) - i128::from(origin)) as f64 / 1e9);
        self.phi_col.push(self.held(self.phi, t));
        self.valve_col.push(self.held(self.valve, t));
    }

    /// Drops the rows of a cycle longer than [`MAX_CYCLE_S`].
    fn bound(&mut self) {
        let Some(&last) = self.t_s.last() else { return };
        let keep_from = self.t_s.partition_point(|&t| t < last - MAX_CYCLE_S);
        if keep_from > self.origin_row {
            self.drop_rows(keep_from);
            self.origin_row = 0;
            self.cut = true;
        }
    }

    fn drop_rows(&mut self, n: usize) {
        self.t_ns.drain(..n);
        self.t_s.drain(..n);
        self.phi_col.drain(..n);
        self.valve_col.drain(..n);
    }

    /// The cycles complete in the rows kept (all of them at the `end`).
    fn find(&mut self, end: bool) -> Result<Vec<CycleSpan>> {
        let mut out = Vec::new();
        let n = self.t_s.len();
        if n == 0 {
            return Ok(out);
        }
        let mut trace = Trace::new(self.t_s.clone());
        trace.set_column(PHI_RAD, self.phi_col.clone());
        if self.use_valve {
            trace.set_column(VALVE_PCT, self.valve_col.clone());
        }
        let segs =
            segment(&trace, &self.opts).map_err(|e| Error::Trigger(format!("cycle: {e}")))?;
        let t = &self.t_s;
        let last = t[n - 1];
        let mut prev_lift_end = self.origin_row;
        let mut trim_to = None;
        for (si, s) in segs.iter().enumerate() {
            if s.phase != Phase::Lift || s.start < self.origin_row {
                continue;
            }
            let (a, b) = (s.start, s.end);
            if !end && (b >= n || last - t[b - 1] < self.settle_s()) {
                break;
            }
            let next_move = segs[si + 1..]
                .iter()
                .find(|x| x.phase != Phase::Hold)
                .map_or(n, |x| x.start);
            let mut w_end = b;
            while w_end < next_move && t[w_end] - t[b - 1] <= self.opts.stop_window_s {
                w_end += 1;
            }
            let first = segs[..si]
                .iter()
                .find(|x| x.phase == Phase::Lower && x.start >= prev_lift_end)
                .map_or(a, |l| l.start);
            self.cycles += 1;
            out.push(CycleSpan {
                cycle: self.cycles,
                start_ns: self.t_ns[first],
                lift_start_ns: self.t_ns[a],
                lift_end_ns: self.t_ns[b - 1],
                end_ns: self.t_ns[w_end.max(b) - 1],
                cut: std::mem::take(&mut self.cut) && first == 0,
            });
            prev_lift_end = b;
            trim_to = Some(b);
        }
        // The next cycle starts at its first lowering, else at its lift; a phase that has
        // not lasted min_phase_s yet may still become one (its start within that time).
        let young = last - self.opts.min_phase_s - self.opts.rate_window_s;
        let from = trim_to.unwrap_or(prev_lift_end);
        let next = segs
            .iter()
            .find(|x| x.phase != Phase::Hold && x.start >= from)
            .map(|x| x.start)
            .unwrap_or_else(|| t.partition_point(|&x| x < young).min(n - 1));
        self.earliest_ns = Some(self.t_ns[next.max(from.min(n - 1))]);
        if let Some(b) = trim_to {
            // keep the boom rate's window before the lift's end: the rows after it then
            // segment as in the whole trace
            let t_b = t[b.min(n - 1)];
            let keep = t
                .partition_point(|&x| x < t_b - self.opts.rate_window_s)
                .min(b);
            self.drop_rows(keep);
            self.origin_row = b - keep;
        }
        Ok(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use hydrobench_cycles::Segment;

    /// Boom angle of a bench cycle of 12 s without a valve column (the segments follow the
    /// boom rate): hold, lower 1..4 s, hold, lift 6..9.2 s with a 0.2 s stop at 7.5 s (a
    /// gap the analysis closes), hold with a 0.3 s jerk up at 10.5 s and back at 11 s (a
    /// lift and a lowering too short to count), at 0.1 rad/s.
    fn phi(t: f64) -> f64 {
        let c = t % 12.0;
        let ramp = |a: f64, b: f64| (c.clamp(a, b) - a) * 0.1;
        -ramp(1.0, 4.0) + ramp(6.0, 7.5) + ramp(7.7, 9.2) + ramp(10.5, 10.8) - ramp(11.0, 11.3)
    }

    fn sample(t_ns: u64, role: Role, value: f64) -> Sample {
        Sample {
            t_ns,
            message: 0,
            signal: 0,
            role: Some(role),
            value,
            raw: 0,
            status: SampleStatus::Valid,
        }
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
    fn cycles_found_while_streaming_are_the_whole_traces() -> Result<()> {
        let opts = CycleOptions::default();
        let n = 4 * 12_000; // four cycles at 1 kHz
        let t0 = 5_000_000_000u64;
        let t_ns: Vec<u64> = (0..n).map(|k| t0 + k as u64 * 1_000_000).collect();
        let t_s: Vec<f64> = (0..n).map(|k| k as f64 / 1e3).collect();
        let phis: Vec<f64> = t_s.iter().map(|&t| phi(t)).collect();
        let mut watch = CycleWatch::new(opts.clone(), false, None);
        let mut got = Vec::new();
        for k in 0..n {
            let s = [
                sample(t_ns[k], Role::PPiston, 10.0),
                sample(t_ns[k], Role::Phi, phis[k]),
            ];
            got.extend(watch.push(t_ns[k], &s)?);
        }
        got.extend(watch.finish()?);
        let mut trace = Trace::new(t_s.clone());
        trace.set_column(PHI_RAD, phis);
        let segs = segment(&trace, &opts).map_err(|e| Error::Trigger(e.to_string()))?;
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
