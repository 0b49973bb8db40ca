//! One recorded cycle as the fit and the replay take it: its samples, its initial state
//! estimated from the first samples, and its valve command reduced to corners.

// `!(x > y)` is meant: a NaN must fail these checks.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

use crate::error::{Error, Result};
use crate::params::Params;
use crate::scenario::{self, InitialState, Load};
use crate::trace::{P_ACCUMULATOR_MPA, P_PISTON_MPA, PHI_RAD, Trace, VALVE_PCT};

use super::MPA;

/// One recorded stretch to fit or replay: its samples and what starts it.
#[derive(Debug, Clone, PartialEq)]
pub struct FitCycle {
    /// Name used in messages ("run.mcap cycle 3").
    pub label: String,
    /// True when the accumulator was connected.
    pub accumulator: bool,
    /// Measured state at the first sample (load: from the holding pressure, refined by the
    /// fit).
    pub initial: InitialState,
    /// Recorded valve command (t \[s\], u in [-1, 1]).
    pub valve: Vec<(f64, f64)>,
    /// Sample times \[s\], increasing, the first at `initial.t_s`.
    pub t_s: Vec<f64>,
    /// Measured piston-side pressure at `t_s` \[MPa\] (NaN where not measured).
    pub p_piston_mpa: Vec<f64>,
    /// Measured accumulator pressure at `t_s` \[MPa\] (with the accumulator).
    pub p_accumulator_mpa: Option<Vec<f64>>,
}

/// Value at `t[range.start]` of the least-squares line through the finite values of `v`
/// over `range` (the mean when they all share one time): a slow drift (the line pressure
/// falls by leakage while the boom is held) does not bias the start value as a plain mean
/// would.
fn start_value(t: &[f64], v: &[f64], range: std::ops::Range<usize>) -> Option<f64> {
    start_line(t, v, range).map(|(v0, _)| v0)
}

/// (value at the start, slope) of the least-squares line of [`start_value`].
fn start_line(t: &[f64], v: &[f64], range: std::ops::Range<usize>) -> Option<(f64, f64)> {
    let t0 = t[range.start];
    let pts: Vec<(f64, f64)> = range
        .filter(|&i| v[i].is_finite())
        .map(|i| (t[i] - t0, v[i]))
        .collect();
    let n = pts.len() as f64;
    if pts.is_empty() {
        return None;
    }
    let (mt, mv) = (
        pts.iter().map(|p| p.0).sum::<f64>() / n,
        pts.iter().map(|p| p.1).sum::<f64>() / n,
    );
    let stt: f64 = pts.iter().map(|p| (p.0 - mt).powi(2)).sum();
    let stv: f64 = pts.iter().map(|p| (p.0 - mt) * (p.1 - mv)).sum();
    let slope = if stt > 0.0 { stv / stt } else { 0.0 };
    Some((mv - slope * mt, slope))
}

impl FitCycle {
    /// The rows of `trace` with `t_start_s <= t < t_end_s`. The initial state is the start
    /// value of a straight line fitted to the first 50 ms (pressures) and 100 ms (angle,
    /// sampled at 100 Hz), with the boom at rest (omega = 0); segment cycles so that they
    /// start while the valve is closed.
    ///
    /// Needs the columns t_s, phi_rad, p_piston_mpa, valve_pct, and p_accumulator_mpa with
    /// the accumulator.
    pub fn from_trace(
        trace: &Trace,
        t_start_s: f64,
        t_end_s: f64,
        accumulator: bool,
        label: &str,
    ) -> Result<FitCycle> {
        let need = |name: &str| {
            trace.column(name).ok_or_else(|| {
                Error::Fit(format!(
                    "{label}: the trace has no column {name:?} (columns: {})",
                    trace
                        .columns()
                        .map(|(n, _)| n)
                        .collect::<Vec<_>>()
                        .join(", ")
                ))
            })
        };
        let (phi, p, valve) = (need(PHI_RAD)?, need(P_PISTON_MPA)?, need(VALVE_PCT)?);
        let pa = if accumulator {
            Some(need(P_ACCUMULATOR_MPA)?)
        } else {
            None
        };
        let t = trace.t_s();
        let rows: Vec<usize> = (0..t.len())
            .filter(|&i| t[i] >= t_start_s && t[i] < t_end_s)
            .collect();
        let (Some(&i0), Some(&i1)) = (rows.first(), rows.last()) else {
            return Err(Error::Fit(format!(
                "{label}: no samples between {t_start_s} s and {t_end_s} s"
            )));
        };
        let i1 = i1 + 1;
        if let Some(i) = (i0 + 1..i1).find(|&i| !(t[i] > t[i - 1])) {
            return Err(Error::Fit(format!(
                "{label}: time is not increasing at row {i} ({} s after {} s)",
                t[i],
                t[i - 1]
            )));
        }
        let window = |dt: f64| i0..(i0..i1).find(|&i| t[i] >= t[i0] + dt).unwrap_or(i1);
        let state = |name: &str, v: &[f64], dt: f64| {
            start_value(t, v, window(dt)).ok_or_else(|| {
                Error::Fit(format!(
                    "{label}: no finite {name} in the first {dt} s after {} s",
                    t[i0]
                ))
            })
        };
        let phi0 = state(PHI_RAD, phi, 0.1)?;
        // Held by the recuperation cylinder's check valve with the accumulator; else the
        // slope of phi (a start value, refined by the fit).
        let omega0 = if accumulator {
            0.0
        } else {
            start_line(t, phi, window(0.1)).map_or(0.0, |(_, s)| s)
        };
        let p0 = state(P_PISTON_MPA, p, 0.05)?;
        let pa0 = match pa {
            Some(pa) => state(P_ACCUMULATOR_MPA, pa, 0.05)?,
            None => f64::NAN,
        };
        let valve_samples = valve_corners(&t[i0..i1], &valve[i0..i1]);
        if valve_samples.is_empty() {
            return Err(Error::Fit(format!("{label}: no valve_pct samples")));
        }
        Ok(FitCycle {
            label: label.to_owned(),
            accumulator,
            initial: InitialState {
                t_s: t[i0],
                phi_rad: phi0,
                omega_rad_s: omega0,
                p_pa: p0 * MPA,
                p_accumulator_pa: pa0 * MPA,
                load: Load::FromHoldingPressure,
            },
            valve: valve_samples,
            t_s: t[i0..i1].to_vec(),
            p_piston_mpa: p[i0..i1].to_vec(),
            p_accumulator_mpa: pa.map(|pa| pa[i0..i1].to_vec()),
        })
    }

    /// The load to start from: the holding-pressure mass, or the parameter file's
    /// G_logs / g when the pressure does not hold a load.
    pub(super) fn start_load(&self, params: &Params) -> f64 {
        match self.initial.load {
            Load::Mass(m) => m,
            Load::FromHoldingPressure => {
                scenario::load_mass_for_holding(params, self.initial.phi_rad, self.initial.p_pa)
                    .unwrap_or(params.g_logs / params.g)
            }
        }
    }
}

/// The valve command as (t, u in [-1, 1]) samples for [`scenario::simulate_inputs_at`]
/// from a column that may hold each value over several rows (the recording's loader holds
/// the 100 Hz valve frames on the 1 kHz pressure rows): the rows where the value changes,
/// and where a hold ends, one valve sample period (the median spacing of the changes
/// within ramps) before the change that ends it, which is where the sampled command was
/// last seen at the held value. Linear interpolation between them restores the ramps
/// instead of a staircase, without delaying their starts.
pub fn valve_corners(t: &[f64], valve_pct: &[f64]) -> Vec<(f64, f64)> {
    let rows: Vec<(f64, f64)> = t
        .iter()
        .zip(valve_pct)
        .filter(|(t, v)| t.is_finite() && v.is_finite())
        .map(|(&t, &v)| (t, (v / 100.0).clamp(-1.0, 1.0)))
        .collect();
    let changes: Vec<usize> = (1..rows.len())
        .filter(|&i| rows[i].1 != rows[i - 1].1)
        .collect();
    let mut gaps: Vec<f64> = changes
        .windows(2)
        .map(|w| rows[w[1]].0 - rows[w[0]].0)
        .filter(|g| *g < 0.1)
        .collect();
    gaps.sort_by(f64::total_cmp);
    // Row spacing when nothing is held (a simulated trace changes every row).
    let row_dt = if rows.len() > 1 {
        (rows[rows.len() - 1].0 - rows[0].0) / (rows.len() - 1) as f64
    } else {
        0.0
    };
    let period = gaps
        .get(gaps.len() / 2)
        .copied()
        .unwrap_or(row_dt)
        .max(row_dt);
    let mut out: Vec<(f64, f64)> = Vec::new();
    let Some(&first) = rows.first() else {
        return out;
    };
    out.push(first);
    for &i in &changes {
        let (tc, u) = rows[i];
        let (tl, ul) = out.last().copied().unwrap_or(first);
        let hold_end = tc - period;
        if hold_end > tl + 0.5 * period {
            out.push((hold_end, ul));
        }
        out.push((tc, u));
    }
    if let Some(&last) = rows.last()
        && out.last().is_some_and(|l| l.0 < last.0)
    {
        out.push(last);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn held_valve_samples_become_a_ramp() {
        // 1 kHz rows holding 100 Hz values: 0 until 0.1 s, then 10 % steps every 10 ms up
        // to 50 %, held to 0.2 s. Corners: start, end of the hold one period (10 ms)
        // before the first change (0.090), each change, and the last row.
        let t: Vec<f64> = (0..200).map(|i| i as f64 * 0.001).collect();
        let v: Vec<f64> = (0..200usize)
            .map(|i| {
                if i < 100 {
                    0.0
                } else {
                    ((i - 100) / 10 + 1).min(5) as f64 * 10.0
                }
            })
            .collect();
        let c = valve_corners(&t, &v);
        let times: Vec<String> = c.iter().map(|(t, _)| format!("{t:.3}")).collect();
        assert_eq!(
            times,
            [
                "0.000", "0.090", "0.100", "0.110", "0.120", "0.130", "0.140", "0.199"
            ],
            "{c:?}"
        );
        assert_eq!(c[7].1, 0.5);
    }
}
