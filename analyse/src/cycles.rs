//! Cycles of a trace: lift / lower / hold phases and the per-cycle quantities of the paper.
//!
//! Works on any [`Trace`] with the shared columns (a simulated run or a decoded recording):
//! `t_s`, `phi_rad`, `p_piston_mpa`, and when present `p_accumulator_mpa` and `valve_pct`.
//!
//! **Phases.** With a valve command (`valve_pct`, +100 lift, -100 lower) and
//! [`CycleOptions::use_valve`], the phase follows the command; otherwise it follows the boom
//! rate phi' (a centred difference over [`CycleOptions::rate_window_s`]). Both use hysteresis:
//! a phase starts when the signal passes the `on` threshold and ends when it falls back under
//! the `off` threshold. Lift or lower phases shorter than [`CycleOptions::min_phase_s`] are
//! treated as hold, then hold gaps shorter than that between two equal phases are closed.
//!
//! **Cycle.** Cycle k is the k-th lift phase together with the lowering phases since the
//! previous lift (a bench cycle is "lower with load, then lift"), and the stop window after
//! the lift (up to [`CycleOptions::stop_window_s`], cut at the next phase).

use hydrobench_model::params::Params;
use hydrobench_model::physics;
use hydrobench_model::trace::{P_ACCUMULATOR_MPA, P_PISTON_MPA, PHI_RAD, T_S, Trace, VALVE_PCT};
use serde::Serialize;

use crate::{Error, Result};

/// The paper's seal-wear limit: a logarithmic decrement of the pressure oscillation at or
/// below this value means worn seals (introduction, ref. [1]).
pub const SEAL_WEAR_DECREMENT: f64 = 0.533;

/// Thresholds of the cycle detection and the per-cycle measures; every one has a default.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CycleOptions {
    /// Follow `valve_pct` when the trace has it (default true); else the boom rate.
    pub use_valve: bool,
    /// Valve command that starts a lift (above +on) or a lowering (below -on) [%] (default 10).
    pub valve_on_pct: f64,
    /// Valve command under which (in magnitude) the phase ends [%] (default 5).
    pub valve_off_pct: f64,
    /// Boom rate that starts a lift (above +on) or a lowering (below -on) [rad/s]
    /// (default 0.02).
    pub rate_on_rad_s: f64,
    /// Boom rate under which (in magnitude) the phase ends [rad/s] (default 0.008).
    pub rate_off_rad_s: f64,
    /// Window of the centred difference that gives the boom rate [s] (default 0.1).
    pub rate_window_s: f64,
    /// Shortest lift or lower phase; shorter ones are hold [s] (default 0.5).
    pub min_phase_s: f64,
    /// Window after a lift's end in which the stop transient (peak, oscillation) is
    /// measured [s] (default 2).
    pub stop_window_s: f64,
    /// The steady lift pressure is the median of p over this middle fraction of the lift
    /// (default 0.25..0.75).
    pub steady_from: f64,
    /// End of the steady fraction (default 0.75).
    pub steady_to: f64,
    /// Smallest oscillation amplitude counted as a peak for the log decrement [MPa]
    /// (default 0.05, above sensor noise).
    pub min_amplitude_mpa: f64,
    /// Decrement at or below which a cycle is flagged as seal wear (default 0.533).
    pub seal_wear_decrement: f64,
}

impl Default for CycleOptions {
    fn default() -> Self {
        CycleOptions {
            use_valve: true,
            valve_on_pct: 10.0,
            valve_off_pct: 5.0,
            rate_on_rad_s: 0.02,
            rate_off_rad_s: 0.008,
            rate_window_s: 0.1,
            min_phase_s: 0.5,
            stop_window_s: 2.0,
            steady_from: 0.25,
            steady_to: 0.75,
            min_amplitude_mpa: 0.05,
            seal_wear_decrement: SEAL_WEAR_DECREMENT,
        }
    }
}

/// A phase of the boom's motion.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Phase {
    /// Boom rising (valve to lift).
    Lift,
    /// Boom lowering (valve to lower).
    Lower,
    /// Boom at rest.
    Hold,
}

/// A stretch of rows [start, end) in one phase.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Segment {
    /// The phase.
    pub phase: Phase,
    /// First row.
    pub start: usize,
    /// One past the last row.
    pub end: usize,
    /// Time of the first row [s].
    pub t_start_s: f64,
    /// Time of the last row [s].
    pub t_end_s: f64,
}

/// The accumulator and pump constants the energy figures need (SI units).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct EnergyParams {
    /// Pump delivery q_n n_n [m^3/s] (eq. 1).
    pub pump_flow_m3_s: f64,
    /// Accumulator precharge P0 [Pa].
    pub p0_pa: f64,
    /// Accumulator gas volume at precharge V0 [m^3].
    pub v0_m3: f64,
    /// Polytropic exponent K.
    pub k: f64,
    /// Oil bulk modulus E_liq [Pa].
    pub e_liq_pa: f64,
    /// Boom cylinder piston area A [m^2].
    pub piston_area_m2: f64,
    /// Geometry of eq. (3): l [m], b1 [m], gamma [rad].
    pub l_m: f64,
    /// |O1D| [m].
    pub b1_m: f64,
    /// gamma [rad].
    pub gamma_rad: f64,
}

impl EnergyParams {
    /// The constants from a model parameter file.
    pub fn from_params(p: &Params) -> EnergyParams {
        EnergyParams {
            pump_flow_m3_s: physics::pump_flow(p.q_n, p.n_n),
            p0_pa: p.p0,
            v0_m3: p.v0,
            k: p.k,
            e_liq_pa: p.e_liq,
            piston_area_m2: physics::piston_area(p.d_c),
            l_m: p.l,
            b1_m: p.b1,
            gamma_rad: p.gamma,
        }
    }

    /// Energy stored in the accumulator at P_A relative to P0 [J]: the polytropic gas
    /// (P_A V_gas - P0 V0)/(K - 1), V_gas = V0 (P0/P_A)^(1/K) (eq. 1), plus the compressed
    /// oil ([`physics::accumulator_energy`]).
    pub fn accumulator_energy_j(&self, p_a_pa: f64) -> f64 {
        physics::accumulator_energy(p_a_pa, self.p0_pa, self.v0_m3, self.k, self.e_liq_pa)
    }

    /// Accumulator compliance C(P_A) = dV_oil/dP_A [m^3/Pa] (eq. 1, third line).
    pub fn accumulator_compliance_m3_pa(&self, p_a_pa: f64) -> f64 {
        physics::accumulator_compliance(p_a_pa, self.p0_pa, self.v0_m3, self.k, self.e_liq_pa)
    }

    /// Energy the accumulator delivered into the line over rows [a, b) [J]: the integral of
    /// p Q_acc dt with Q_acc = -C(P_A) dP_A/dt (eq. 1, third line, with the recuperation
    /// cylinder shut, as while lifting), summed over the sampled steps of P_A at their
    /// midpoints. It is what the model integrates as its accumulator energy (p Q_acc): the
    /// gas energy released less the throttle loss (P_A - p) Q_acc. Pressures in MPa.
    pub fn accumulator_delivered_j(
        &self,
        p_mpa: &[f64],
        pa_mpa: &[f64],
        a: usize,
        b: usize,
    ) -> f64 {
        (a + 1..b)
            .map(|i| {
                let (p0, p1, q0, q1) = (p_mpa[i - 1], p_mpa[i], pa_mpa[i - 1], pa_mpa[i]);
                if [p0, p1, q0, q1].iter().any(|v| v.is_nan()) {
                    return 0.0;
                }
                let c = self.accumulator_compliance_m3_pa(0.5 * (q0 + q1) * 1e6);
                0.5 * (p0 + p1) * 1e6 * c * (q0 - q1) * 1e6
            })
            .sum()
    }
}

/// The per-cycle quantities (one row of the cycle table).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Cycle {
    /// 1-based cycle number within the run.
    pub cycle: usize,
    /// Start of the lift [s].
    pub t_lift_start_s: f64,
    /// End of the lift [s].
    pub t_lift_end_s: f64,
    /// Lift duration [s].
    pub lift_duration_s: f64,
    /// Angle swept by the lift, max - min of phi over the lift [rad].
    pub angle_range_rad: f64,
    /// Peak piston-side pressure over the lift and its stop window [MPa] (Table 1's quantity).
    pub peak_piston_mpa: f64,
    /// When the peak occurred [s].
    pub t_peak_s: f64,
    /// Steady lift pressure: median of p over the middle of the lift [MPa].
    pub steady_lift_mpa: f64,
    /// Peak - steady lift pressure [MPa].
    pub overshoot_mpa: f64,
    /// Overshoot relative to the steady lift pressure [%].
    pub overshoot_pct: f64,
    /// 10 %-90 % rise time of p from its value at the lift start to the steady lift
    /// pressure [s] (`None` when p does not rise, or never reaches 90 %).
    pub rise_time_s: Option<f64>,
    /// Peak accumulator pressure over the lowering and the lift [MPa] (`None` without the
    /// column).
    pub peak_accumulator_mpa: Option<f64>,
    /// Logarithmic decrement of the pressure oscillation after the stop (see
    /// [`log_decrement`]; `None` with fewer than 2 swings above the minimum amplitude).
    pub log_decrement: Option<f64>,
    /// True when the log decrement is at or below the seal-wear limit (0.533).
    pub seal_wear: bool,
    /// Pump energy while pumping in the lift, E = integral p q_n n_n u dt with u the valve
    /// opening (1 without a valve column) [kJ] (eq. 1's pump term times the line pressure).
    pub pump_energy_kj: f64,
    /// Hydraulic energy delivered to the boom cylinder in the lift,
    /// integral p A r(phi) phi' dt (eq. 1, 3) [kJ].
    pub cylinder_energy_kj: f64,
    /// Energy stored in the accumulator while lowering, U(P_A at the end of lowering) -
    /// U(P_A at its start), U the polytropic energy of [`EnergyParams::accumulator_energy_j`]
    /// [kJ] (`None` without the column or without a lowering).
    pub accumulator_stored_kj: Option<f64>,
    /// Energy the accumulator released while lifting, U(P_A at the lift start) - U(P_A at
    /// its end) [kJ] (`None` without the column).
    pub accumulator_returned_kj: Option<f64>,
    /// Energy the accumulator delivered into the line while lifting, the integral of
    /// p Q_acc dt ([`EnergyParams::accumulator_delivered_j`]) [kJ]: `returned` less the
    /// throttle's loss (`None` without the column).
    pub accumulator_delivered_kj: Option<f64>,
    /// Share of the lift's cylinder energy that came from the accumulator,
    /// delivered / cylinder energy: the model's definition (`None` without the column or
    /// a zero cylinder energy).
    pub accumulator_share: Option<f64>,
}

fn column<'a>(trace: &'a Trace, name: &str) -> Result<&'a [f64]> {
    trace.column(name).ok_or_else(|| Error::MissingColumn {
        name: name.to_owned(),
        available: trace.columns().map(|(n, _)| n.to_owned()).collect(),
    })
}

/// Boom rate phi' [rad/s] by a centred difference over `window_s` (one-sided at the ends).
pub fn boom_rate(t: &[f64], phi: &[f64], window_s: f64) -> Vec<f64> {
    let n = t.len();
    let half = window_s / 2.0;
    let (mut lo, mut hi) = (0usize, 0usize);
    (0..n)
        .map(|i| {
            while lo < i && t[lo] < t[i] - half {
                lo += 1;
            }
            if hi < i {
                hi = i;
            }
            while hi + 1 < n && t[hi + 1] <= t[i] + half {
                hi += 1;
            }
            let (a, b) = if hi > lo {
                (lo, hi)
            } else {
                (i.saturating_sub(1), (i + 1).min(n - 1))
            };
            let dt = t[b] - t[a];
            if dt > 0.0 {
                (phi[b] - phi[a]) / dt
            } else {
                0.0
            }
        })
        .collect()
}

/// Phase of every row from a signal with hysteresis (NaN keeps the current phase).
fn hysteresis(signal: &[f64], on: f64, off: f64) -> Vec<Phase> {
    let mut phase = Phase::Hold;
    signal
        .iter()
        .map(|&s| {
            if s.is_nan() {
                return phase;
            }
            phase = match phase {
                Phase::Hold if s > on => Phase::Lift,
                Phase::Hold if s < -on => Phase::Lower,
                Phase::Lift if s < off => {
                    if s < -on {
                        Phase::Lower
                    } else {
                        Phase::Hold
                    }
                }
                Phase::Lower if s > -off => {
                    if s > on {
                        Phase::Lift
                    } else {
                        Phase::Hold
                    }
                }
                p => p,
            };
            phase
        })
        .collect()
}

fn runs(t: &[f64], phases: &[Phase]) -> Vec<Segment> {
    let mut out: Vec<Segment> = Vec::new();
    for (i, &p) in phases.iter().enumerate() {
        match out.last_mut() {
            Some(s) if s.phase == p => {
                s.end = i + 1;
                s.t_end_s = t[i];
            }
            _ => out.push(Segment {
                phase: p,
                start: i,
                end: i + 1,
                t_start_s: t[i],
                t_end_s: t[i],
            }),
        }
    }
    out
}

fn merge(segments: Vec<Segment>) -> Vec<Segment> {
    let mut out: Vec<Segment> = Vec::new();
    for s in segments {
        match out.last_mut() {
            Some(last) if last.phase == s.phase => {
                last.end = s.end;
                last.t_end_s = s.t_end_s;
            }
            _ => out.push(s),
        }
    }
    out
}

/// Lift / lower / hold segments of a trace (see the module docs for the rule).
pub fn segment(trace: &Trace, opts: &CycleOptions) -> Result<Vec<Segment>> {
    let t = trace.t_s();
    if t.is_empty() {
        return Ok(Vec::new());
    }
    let phases = match trace.column(VALVE_PCT).filter(|_| opts.use_valve) {
        Some(valve) => hysteresis(valve, opts.valve_on_pct, opts.valve_off_pct),
        None => {
            let rate = boom_rate(t, column(trace, PHI_RAD)?, opts.rate_window_s);
            hysteresis(&rate, opts.rate_on_rad_s, opts.rate_off_rad_s)
        }
    };
    let duration = |s: &Segment| s.t_end_s - s.t_start_s;
    let mut segs = runs(t, &phases);
    for s in &mut segs {
        if s.phase != Phase::Hold && duration(s) < opts.min_phase_s {
            s.phase = Phase::Hold;
        }
    }
    let mut segs = merge(segs);
    for i in 1..segs.len().saturating_sub(1) {
        if segs[i].phase == Phase::Hold
            && segs[i - 1].phase == segs[i + 1].phase
            && duration(&segs[i]) < opts.min_phase_s
        {
            segs[i].phase = segs[i - 1].phase;
        }
    }
    Ok(merge(segs))
}

fn median(mut v: Vec<f64>) -> Option<f64> {
    v.retain(|x| !x.is_nan());
    if v.is_empty() {
        return None;
    }
    v.sort_by(f64::total_cmp);
    let n = v.len();
    Some(if n % 2 == 1 {
        v[n / 2]
    } else {
        (v[n / 2 - 1] + v[n / 2]) / 2.0
    })
}

/// Index and value of the maximum, NaN skipped.
fn argmax(v: &[f64]) -> Option<(usize, f64)> {
    v.iter()
        .enumerate()
        .filter(|(_, x)| !x.is_nan())
        .fold(None, |best, (i, &x)| match best {
            Some((_, b)) if b >= x => best,
            _ => Some((i, x)),
        })
}

/// Logarithmic decrement of the oscillation of `p` after a stop:
/// delta = ln(H_1 / H_m) / (m - 1) over the successive peak-to-peak swings H_k (a maximum
/// minus the next minimum), starting at the largest swing. Peak-to-peak swings make it
/// independent of the settled level; for a damped oscillation they shrink by exp(delta) per
/// period, as the amplitudes do.
///
/// The turning points have a hysteresis of 2 x `min_amplitude`: a maximum counts once `p`
/// has fallen that far below it, a minimum once `p` has risen that far above it. Sensor
/// noise (0.02 MPa on the bench, the default threshold 0.1 MPa) then makes no turning
/// points: taking every local extremum of 1 kHz samples, as this did, let noise end the
/// swing run early or make swings of a stop that does not ring at all. NaN samples are
/// skipped; the level before the first turn (the lift's end) is no maximum.
pub fn log_decrement(p: &[f64], min_amplitude: f64) -> Option<f64> {
    let h = 2.0 * min_amplitude;
    let mut swings = Vec::new();
    let (mut hi, mut lo) = (f64::NEG_INFINITY, f64::INFINITY);
    let mut last_max: Option<f64> = None;
    // None before the first turn, then whether p is rising (tracking `hi`) or falling (`lo`)
    let mut rising: Option<bool> = None;
    for &x in p.iter().filter(|x| !x.is_nan()) {
        hi = hi.max(x);
        lo = lo.min(x);
        match rising {
            None if x > lo + h => (rising, hi) = (Some(true), x),
            None if x < hi - h => (rising, lo) = (Some(false), x),
            Some(true) if x < hi - h => {
                last_max = Some(hi);
                (rising, lo) = (Some(false), x);
            }
            Some(false) if x > lo + h => {
                if let Some(m) = last_max.take() {
                    swings.push(m - lo);
                }
                (rising, hi) = (Some(true), x);
            }
            _ => {}
        }
    }
    let (first, _) = argmax(&swings)?;
    let kept = &swings[first..];
    if kept.len() < 2 {
        return None;
    }
    let m = kept.len();
    Some((kept[0] / kept[m - 1]).ln() / (m - 1) as f64)
}

/// Trapezoidal integral of f(i) over rows [a, b) on the time base `t`.
fn integrate(t: &[f64], a: usize, b: usize, f: impl Fn(usize) -> f64) -> f64 {
    (a + 1..b)
        .map(|i| {
            let (f0, f1) = (f(i - 1), f(i));
            if f0.is_nan() || f1.is_nan() {
                0.0
            } else {
                0.5 * (f0 + f1) * (t[i] - t[i - 1])
            }
        })
        .sum()
}

/// Segments and per-cycle quantities of a trace.
pub fn cycles(trace: &Trace, opts: &CycleOptions, energy: &EnergyParams) -> Result<Vec<Cycle>> {
    let t = trace.t_s();
    let phi = column(trace, PHI_RAD)?;
    let p = column(trace, P_PISTON_MPA)?;
    let pa = trace.column(P_ACCUMULATOR_MPA);
    let valve = trace.column(VALVE_PCT);
    // Time must not decrease (NaN counts as a decrease).
    let bad = |w: &[f64]| w[1].partial_cmp(&w[0]).is_none_or(|o| o.is_lt());
    if let Some(i) = t.windows(2).position(bad) {
        return Err(Error::Undefined {
            statistic: "cycles",
            reason: format!(
                "{T_S} decreases at row {}: {} then {}",
                i + 1,
                t[i],
                t[i + 1]
            ),
        });
    }
    let segs = segment(trace, opts)?;
    let rate = boom_rate(t, phi, opts.rate_window_s);
    let mut out = Vec::new();
    let mut prev_lift_end = 0usize;
    for (si, s) in segs.iter().enumerate() {
        if s.phase != Phase::Lift {
            continue;
        }
        let (a, b) = (s.start, s.end);
        // Stop window: after the lift, up to stop_window_s, cut where the next lift/lower starts.
        let next_move = segs[si + 1..]
            .iter()
            .find(|n| n.phase != Phase::Hold)
            .map_or(t.len(), |n| n.start);
        let mut w_end = b;
        while w_end < next_move && t[w_end] - t[b - 1] <= opts.stop_window_s {
            w_end += 1;
        }
        let (ipk, peak) = argmax(&p[a..w_end]).ok_or_else(|| Error::Undefined {
            statistic: "cycle peak",
            reason: format!(
                "no valid {P_PISTON_MPA} between {} s and {} s",
                t[a],
                t[b - 1]
            ),
        })?;
        let len = b - a;
        let from = a + ((len as f64 * opts.steady_from) as usize).min(len - 1);
        let to = (a + (len as f64 * opts.steady_to) as usize).clamp(from + 1, b);
        let steady = median(p[from..to].to_vec()).unwrap_or(f64::NAN);
        let p_start = p[a];
        let rise_time_s = (steady - p_start > opts.min_amplitude_mpa)
            .then(|| {
                let lvl = |f: f64| p_start + f * (steady - p_start);
                let i10 = (a..b).find(|&i| p[i] >= lvl(0.1))?;
                let i90 = (i10..b).find(|&i| p[i] >= lvl(0.9))?;
                Some(t[i90] - t[i10])
            })
            .flatten();
        let (phi_min, phi_max) = phi[a..b]
            .iter()
            .filter(|v| !v.is_nan())
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &v| {
                (lo.min(v), hi.max(v))
            });
        let log_dec = log_decrement(&p[b..w_end], opts.min_amplitude_mpa);
        let opening = |i: usize| valve.map_or(1.0, |v| (v[i] / 100.0).clamp(0.0, 1.0));
        let pump_j = integrate(t, a, b, |i| p[i] * 1e6 * energy.pump_flow_m3_s * opening(i));
        let cyl_j = integrate(t, a, b, |i| {
            let arm = physics::moment_arm(energy.l_m, energy.b1_m, energy.gamma_rad, phi[i]);
            p[i] * 1e6 * physics::cylinder_flow(energy.piston_area_m2, arm, rate[i])
        });
        let lowering: Vec<&Segment> = segs[..si]
            .iter()
            .filter(|x| x.phase == Phase::Lower && x.start >= prev_lift_end)
            .collect();
        let u = |v: f64| energy.accumulator_energy_j(v * 1e6);
        let (peak_acc, stored, returned, delivered) = match pa {
            Some(pa) => {
                let c0 = lowering.first().map_or(a, |l| l.start);
                let peak_acc = argmax(&pa[c0..b]).map(|(_, v)| v);
                let stored = match (lowering.first(), lowering.last()) {
                    (Some(f), Some(l)) => Some((u(pa[l.end - 1]) - u(pa[f.start])) / 1e3),
                    _ => None,
                };
                let returned = (u(pa[a]) - u(pa[b - 1])) / 1e3;
                let delivered = energy.accumulator_delivered_j(p, pa, a, b) / 1e3;
                (peak_acc, stored, Some(returned), Some(delivered))
            }
            None => (None, None, None, None),
        };
        prev_lift_end = b;
        out.push(Cycle {
            cycle: out.len() + 1,
            t_lift_start_s: t[a],
            t_lift_end_s: t[b - 1],
            lift_duration_s: t[b - 1] - t[a],
            angle_range_rad: phi_max - phi_min,
            peak_piston_mpa: peak,
            t_peak_s: t[a + ipk],
            steady_lift_mpa: steady,
            overshoot_mpa: peak - steady,
            overshoot_pct: (peak - steady) / steady * 100.0,
            rise_time_s,
            peak_accumulator_mpa: peak_acc,
            log_decrement: log_dec,
            seal_wear: log_dec.is_some_and(|d| d <= opts.seal_wear_decrement),
            pump_energy_kj: pump_j / 1e3,
            cylinder_energy_kj: cyl_j / 1e3,
            accumulator_stored_kj: stored,
            accumulator_returned_kj: returned,
            accumulator_delivered_kj: delivered,
            accumulator_share: delivered
                .filter(|_| cyl_j.abs() > 0.0)
                .map(|d| d * 1e3 / cyl_j),
        });
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    const DT: f64 = 0.001;

    /// A synthetic bench run: `n` cycles of (lower 2 s, hold 1 s, lift 3 s, hold 3 s) at 1 kHz.
    /// Lift: p = 10 MPa plus a 2 MPa start spike over 0.2 s; after the stop,
    /// p = 8 + 1.5 exp(-delta t/T) cos(2 pi t/T), T = 0.25 s; hold at 8 MPa before.
    /// phi falls 0.5 rad while lowering and rises 0.5 rad while lifting; valve -100/+100.
    fn bench_trace(n: usize, delta: f64, with_valve: bool) -> Trace {
        let period = 9.0;
        let rows = (n as f64 * period / DT) as usize + 1000;
        let t: Vec<f64> = (0..rows).map(|i| i as f64 * DT).collect();
        let (mut phi, mut p, mut pa, mut valve) = (vec![], vec![], vec![], vec![]);
        for &ti in &t {
            let k = (ti / period).floor();
            let c = ti - k * period;
            let (f, pp, v, a) = if k as usize >= n {
                (0.5, 8.0, 0.0, 10.0)
            } else if c < 2.0 {
                (0.5 - 0.25 * c, 3.0, -100.0, 10.0 + c)
            } else if c < 3.0 {
                (0.0, 8.0, 0.0, 12.0)
            } else if c < 6.0 {
                let s = c - 3.0;
                let spike = if s < 0.2 {
                    2.0 * (s / 0.2 * std::f64::consts::PI).sin()
                } else {
                    0.0
                };
                (s / 6.0, 10.0 + spike, 100.0, 12.0 - 2.0 * s / 3.0)
            } else {
                let s = c - 6.0;
                let osc =
                    1.5 * (-delta * s / 0.25).exp() * (2.0 * std::f64::consts::PI * s / 0.25).cos();
                (0.5, 8.0 + osc, 0.0, 10.0)
            };
            phi.push(f);
            p.push(pp);
            valve.push(v);
            pa.push(a);
        }
        let mut tr = Trace::new(t);
        tr.set_column(PHI_RAD, phi);
        tr.set_column(P_PISTON_MPA, p);
        tr.set_column(P_ACCUMULATOR_MPA, pa);
        if with_valve {
            tr.set_column(VALVE_PCT, valve);
        }
        tr
    }

    fn energy() -> EnergyParams {
        EnergyParams {
            pump_flow_m3_s: 8e-4,
            p0_pa: 8e6,
            v0_m3: 0.01,
            k: 1.41,
            e_liq_pa: 1.6e9,
            piston_area_m2: 0.0113,
            l_m: 1.0,
            b1_m: 0.7,
            gamma_rad: 1.3963,
        }
    }

    #[test]
    fn valve_command_gives_one_cycle_per_lift() -> Result<()> {
        let tr = bench_trace(3, 0.4, true);
        let segs = segment(&tr, &CycleOptions::default())?;
        let phases: Vec<Phase> = segs.iter().map(|s| s.phase).collect();
        use Phase::*;
        assert_eq!(
            phases,
            [
                Lower, Hold, Lift, Hold, Lower, Hold, Lift, Hold, Lower, Hold, Lift, Hold
            ]
        );
        let c = cycles(&tr, &CycleOptions::default(), &energy())?;
        assert_eq!(c.len(), 3);
        for (k, cy) in c.iter().enumerate() {
            // Lift starts at 3 s into each 9 s cycle and lasts 3 s (rows are 1 ms apart).
            assert!(
                (cy.t_lift_start_s - (9.0 * k as f64 + 3.0)).abs() < 2e-3,
                "{cy:?}"
            );
            assert!((cy.lift_duration_s - 3.0).abs() < 3e-3, "{cy:?}");
            // Peak 10 + 2 = 12 MPa at 0.1 s into the lift (the half-sine spike).
            assert!((cy.peak_piston_mpa - 12.0).abs() < 1e-6, "{cy:?}");
            assert!((cy.t_peak_s - cy.t_lift_start_s - 0.1).abs() < 2e-3);
            assert!((cy.steady_lift_mpa - 10.0).abs() < 1e-9);
            assert!((cy.overshoot_mpa - 2.0).abs() < 1e-6);
            assert!((cy.angle_range_rad - 0.5).abs() < 1e-3);
            assert!((cy.peak_accumulator_mpa.expect("column") - 12.0).abs() < 1e-6);
        }
        Ok(())
    }

    #[test]
    fn boom_rate_finds_the_same_cycles_without_a_valve_column() -> Result<()> {
        let with = cycles(
            &bench_trace(3, 0.4, true),
            &CycleOptions::default(),
            &energy(),
        )?;
        let without = cycles(
            &bench_trace(3, 0.4, false),
            &CycleOptions::default(),
            &energy(),
        )?;
        assert_eq!(without.len(), 3);
        for (a, b) in with.iter().zip(&without) {
            assert!(
                (a.t_lift_start_s - b.t_lift_start_s).abs() < 0.06,
                "{a:?}\n{b:?}"
            );
            assert!((a.peak_piston_mpa - b.peak_piston_mpa).abs() < 1e-9);
        }
        Ok(())
    }

    /// Successive maxima of exp(-delta t/T) cos(2 pi t/T) are exactly exp(delta) apart.
    #[test]
    fn log_decrement_of_a_damped_oscillation_and_the_seal_wear_flag() -> Result<()> {
        for (delta, worn) in [(0.4, true), (0.8, false)] {
            let c = cycles(
                &bench_trace(1, delta, true),
                &CycleOptions::default(),
                &energy(),
            )?;
            let d = c[0].log_decrement.expect("oscillation after the stop");
            assert!((d - delta).abs() < 0.02, "delta {delta}: found {d}");
            assert_eq!(c[0].seal_wear, worn);
        }
        Ok(())
    }

    /// Uniform noise of standard deviation `sigma` from a 64-bit LCG (Knuth's MMIX constants).
    fn noise(n: usize, seed: u64, sigma: f64) -> Vec<f64> {
        let a = sigma * 3f64.sqrt();
        let mut x = seed;
        (0..n)
            .map(|_| {
                x = x
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                ((x >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0) * a
            })
            .collect()
    }

    /// The bench's sensor noise (0.02 MPa) on 2 s of a stop sampled at 1 kHz. Taking every
    /// local extremum, as the estimator did, read a decrement of 0.4 as 0.23, 0.50 or
    /// nothing and 0.8 as 0.04 to 1.02 depending on the noise (numpy, seeds 1-5), and
    /// found a "decrement" of 0.47 in a stop that does not ring. With hysteresis it is
    /// stable; the noise raises each peak and lowers each trough a little, so it reads
    /// low: 0.35 for 0.4, 0.65-0.66 for 0.8 (same seeds), on the right side of 0.533 both.
    #[test]
    fn log_decrement_is_not_made_by_sensor_noise() {
        let s: Vec<f64> = (0..2000).map(|i| i as f64 * 1e-3).collect();
        for seed in 1..=5 {
            let n = noise(s.len(), seed, 0.02);
            for (delta, lo, hi) in [(0.4, 0.33, 0.40), (0.8, 0.62, 0.80)] {
                let p: Vec<f64> = s
                    .iter()
                    .zip(&n)
                    .map(|(&t, e)| {
                        8.0 + 1.5
                            * (-delta * t / 0.25).exp()
                            * (2.0 * std::f64::consts::PI * t / 0.25).cos()
                            + e
                    })
                    .collect();
                let d = log_decrement(&p, 0.05).expect("a ringing stop");
                assert!((lo..=hi).contains(&d), "delta {delta}, seed {seed}: {d}");
                assert_eq!(d <= SEAL_WEAR_DECREMENT, delta < SEAL_WEAR_DECREMENT);
            }
            // a stop that settles without ringing has no decrement
            let p: Vec<f64> = s
                .iter()
                .zip(&n)
                .map(|(&t, e)| 8.0 + 1.5 * (-t / 0.1).exp() + e)
                .collect();
            assert_eq!(log_decrement(&p, 0.05), None, "seed {seed}");
        }
    }

    /// Hand arithmetic: lift at 10 MPa for 3 s (plus the spike, whose integral is
    /// 2 MPa * 0.2 s * 2/pi) at q_n n_n = 8e-4 m^3/s:
    /// (10e6 * 3 + 2e6 * 0.2 * 2/pi) * 8e-4 = 24.2037 kJ.
    /// Accumulator returned: U(12 MPa) - U(10 MPa); stored: U(12 MPa) - U(10 MPa) too.
    #[test]
    fn pump_and_accumulator_energy_by_hand() -> Result<()> {
        let c = cycles(
            &bench_trace(1, 0.4, true),
            &CycleOptions::default(),
            &energy(),
        )?;
        let expected = (10e6 * 3.0 + 2e6 * 0.2 * 2.0 / std::f64::consts::PI) * 8e-4 / 1e3;
        assert!(
            (c[0].pump_energy_kj - expected).abs() < 0.05,
            "{} vs {expected}",
            c[0].pump_energy_kj
        );
        let e = energy();
        let du = (e.accumulator_energy_j(12e6) - e.accumulator_energy_j(10e6)) / 1e3;
        // Gas part by hand: (P V - P0 V0)/(K-1), V = V0 (P0/P)^(1/K):
        // 12 MPa: V = 0.01 * (8/12)^(1/1.41) = 0.0075032 m^3, U = (90038 - 80000)/0.41 = 24.48 kJ.
        let gas = |p: f64| (p * 0.01 * (8e6 / p).powf(1.0 / 1.41) - 8e6 * 0.01) / 0.41;
        assert!((du - (gas(12e6) - gas(10e6)) / 1e3).abs() < 0.2, "{du}");
        let returned = c[0].accumulator_returned_kj.expect("column");
        assert!((returned - du).abs() < 0.01 * du, "{returned} vs {du}");
        let stored = c[0].accumulator_stored_kj.expect("a lowering");
        assert!((stored - du).abs() < 0.01 * du, "{stored} vs {du}");
        Ok(())
    }

    /// The energy the accumulator delivered, from the sampled pressures alone, against the
    /// model's own integral of p Q_acc along its solution (the trace's `e_acc_kj`) over the
    /// same lift rows: two independent computations of one quantity. On the bench series
    /// (2 ms samples, rtol 1e-8) they agreed to 5 digits (11.8477 vs 11.8477 kJ, cycle 2,
    /// when checked with numpy on `hydrobench simulate`'s CSV).
    #[test]
    fn delivered_accumulator_energy_is_the_models_integral() -> Result<()> {
        use hydrobench_model::scenario::{self, Scenario, SolverChoice};
        use hydrobench_model::trace::{E_ACC_KJ, E_CYL_KJ};
        let params = Params::lv184a10()?;
        let mut bench = Scenario::bench_series()?;
        bench.cycles = 3;
        bench.loads_kg.truncate(3);
        let run = scenario::run(&params, &bench, true, SolverChoice::Adaptive { rtol: 1e-8 })?;
        let trace = &run.trace;
        let cs = cycles(
            trace,
            &CycleOptions::default(),
            &EnergyParams::from_params(&params),
        )?;
        assert_eq!(cs.len(), 3);
        let col = |name| trace.column(name).expect("a model trace column");
        let (t, e_acc, e_cyl) = (col(T_S), col(E_ACC_KJ), col(E_CYL_KJ));
        let row = |time: f64| t.iter().position(|&x| x == time).expect("a sample time");
        for c in &cs {
            let (a, b) = (row(c.t_lift_start_s), row(c.t_lift_end_s));
            let model = e_acc[b] - e_acc[a];
            let delivered = c.accumulator_delivered_kj.expect("P_A column");
            assert!(
                (delivered - model).abs() < 1e-3 * model,
                "cycle {}: {delivered} kJ vs the model's {model} kJ",
                c.cycle
            );
            // less than the gas gave: the throttle took its share
            let returned = c.accumulator_returned_kj.expect("P_A column");
            assert!(delivered < returned, "{delivered} vs {returned}");
            // the share is the model's definition; the cylinder work differs only by the
            // boom rate, a centred difference here
            let share = c.accumulator_share.expect("share");
            let model_share = model / (e_cyl[b] - e_cyl[a]);
            assert!(
                (share - model_share).abs() < 0.01,
                "{share} vs {model_share}"
            );
        }
        Ok(())
    }

    #[test]
    fn short_blips_are_hold() -> Result<()> {
        let t: Vec<f64> = (0..3000).map(|i| i as f64 * DT).collect();
        let valve: Vec<f64> = t
            .iter()
            .map(|&x| if (1.0..1.2).contains(&x) { 100.0 } else { 0.0 })
            .collect();
        let mut tr = Trace::new(t.clone());
        tr.set_column(PHI_RAD, vec![0.0; t.len()]);
        tr.set_column(P_PISTON_MPA, vec![1.0; t.len()]);
        tr.set_column(VALVE_PCT, valve);
        let segs = segment(&tr, &CycleOptions::default())?;
        assert_eq!(segs.len(), 1);
        assert_eq!(segs[0].phase, Phase::Hold);
        assert!(cycles(&tr, &CycleOptions::default(), &energy())?.is_empty());
        Ok(())
    }
}
