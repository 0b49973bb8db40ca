//! Replay of a recorded stretch: the model driven by the recorded valve command from the
//! stretch's own initial state, sampled at the recording's times (for the fit and the
//! model-vs-experiment comparison). Same equations and solvers as a scenario's run.

use serde::Serialize;

use crate::error::{Error, Result};
use crate::params::Params;
use crate::system::{Dynamics, NE, Valve};

use super::energy::Energies;
use super::record::Recorder;
use super::runner::Runner;
use super::{MPA, Run, RunOptions, RunSummary, below_precharge};

/// The load in the grab of an input-driven run ([`simulate_inputs`]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub enum Load {
    /// A point mass at the reach L \[kg\] (G = m g, J = m L^2, as the bench scenario's loads).
    Mass(f64),
    /// The point mass whose holding pressure at the initial angle equals the initial line
    /// pressure ([`load_mass_for_holding`]): a recording does not say what the grab holds,
    /// but a boom at rest does.
    FromHoldingPressure,
}

/// Where an input-driven run starts: a recorded cycle's own state at its first sample.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct InitialState {
    /// Start time \[s\] (the recording's time base).
    pub t_s: f64,
    /// Boom angle phi \[rad\].
    pub phi_rad: f64,
    /// Boom speed phi' [rad/s] (0 for a boom at rest).
    pub omega_rad_s: f64,
    /// Piston-side line pressure p \[Pa\].
    pub p_pa: f64,
    /// Accumulator pressure P_A \[Pa\] (ignored without the accumulator).
    pub p_accumulator_pa: f64,
    /// The load in the grab.
    pub load: Load,
}

/// Output step of [`simulate_inputs`] \[s\].
pub const INPUT_OUTPUT_DT_S: f64 = 0.002;

/// The point mass at the reach L \[kg\] for which the boom is held at rest at `phi` \[rad\] by
/// the line pressure `p` \[Pa\]: eq. (1) with phi'' = phi' = 0, A r(phi) p = M_g cos(phi -
/// alpha), M_g = m g L + G_stick l_stick + G_boom l_boom, solved for m.
///
/// Errors when `p` does not even hold the empty boom and stick (m <= 0).
pub fn load_mass_for_holding(params: &Params, phi: f64, p: f64) -> Result<f64> {
    let area = crate::physics::piston_area(params.d_c);
    let arm = crate::physics::moment_arm(params.l, params.b1, params.gamma, phi);
    let m_g = area * arm * p / (phi - params.alpha).cos();
    let empty = params.g_stick * params.l_stick + params.g_boom * params.l_boom;
    let m = (m_g - empty) / (params.g * params.l_load);
    if !(m.is_finite() && m > 0.0) {
        return Err(Error::Scenario {
            field: "initial.p".into(),
            reason: format!(
                "line pressure {:.4} MPa at phi = {phi:.4} rad holds no load: the empty boom \
                 and stick need {:.4} MPa",
                p / MPA,
                empty * (phi - params.alpha).cos() / (area * arm) / MPA
            ),
        });
    }
    Ok(m)
}

/// Reduces a sampled valve command to the corners of a piecewise-linear curve that stays
/// within `tol` of every sample (a cone, or "sleeve", fit: one pass, O(n)). A recorded
/// command is mostly constant or ramping, so a few dozen corners replace thousands of
/// samples and the solver restarts only at real corners.
pub fn valve_breakpoints(valve: &[(f64, f64)], tol: f64) -> Vec<(f64, f64)> {
    let mut out = Vec::new();
    let Some(&first) = valve.first() else {
        return out;
    };
    out.push(first);
    let mut anchor = first;
    let (mut lo, mut hi) = (f64::NEG_INFINITY, f64::INFINITY);
    let mut prev = first;
    for &(t, u) in &valve[1..] {
        let dt = t - anchor.0;
        let slope = (u - anchor.1) / dt;
        if slope < lo || slope > hi {
            // The line from the anchor cannot reach this sample: corner at the previous one.
            out.push(prev);
            anchor = prev;
            let dt = t - anchor.0;
            lo = (u - tol - anchor.1) / dt;
            hi = (u + tol - anchor.1) / dt;
        } else {
            lo = lo.max((u - tol - anchor.1) / dt);
            hi = hi.min((u + tol - anchor.1) / dt);
        }
        prev = (t, u);
    }
    if out.last() != Some(&prev) {
        out.push(prev);
    }
    out
}

/// Simulates a recorded stretch (one bench cycle, say) from its own initial state with its
/// recorded valve command `valve` = (t \[s\], u in [-1, 1]) samples, interpolated linearly and
/// held before the first and after the last sample, to `t_end_s`; output every
/// [`INPUT_OUTPUT_DT_S`] from `initial.t_s`. Same equations and solvers as [`super::run_with`],
/// with `options` (accumulator, solver, recorded columns).
pub fn simulate_inputs(
    params: &Params,
    initial: &InitialState,
    valve: &[(f64, f64)],
    t_end_s: f64,
    options: &RunOptions,
) -> Result<Run> {
    if !(t_end_s.is_finite() && t_end_s > initial.t_s) {
        return Err(Error::Scenario {
            field: "t_end_s".into(),
            reason: format!("must be after the start {} s, found {t_end_s}", initial.t_s),
        });
    }
    let n = ((t_end_s - initial.t_s) / INPUT_OUTPUT_DT_S).floor() as usize;
    let mut times: Vec<f64> = (0..=n)
        .map(|k| initial.t_s + k as f64 * INPUT_OUTPUT_DT_S)
        .collect();
    if times.last().is_some_and(|&t| t < t_end_s - 1e-9) {
        times.push(t_end_s);
    }
    simulate_inputs_at(params, initial, valve, &times, options)
}

/// As [`simulate_inputs`], with the trace sampled exactly at `times` (increasing, the first
/// at or after `initial.t_s`; the run ends at the last), from the solver's dense output:
/// the model evaluated at a recording's own sample times, nothing resampled.
pub fn simulate_inputs_at(
    params: &Params,
    initial: &InitialState,
    valve: &[(f64, f64)],
    times: &[f64],
    options: &RunOptions,
) -> Result<Run> {
    let RunOptions {
        accumulator,
        solver,
        output,
    } = *options;
    let scenario_err = |field: &str, reason: String| Error::Scenario {
        field: field.to_owned(),
        reason,
    };
    solver.check()?;
    let t0 = initial.t_s;
    let state = [
        ("initial.t_s", t0),
        ("initial.phi_rad", initial.phi_rad),
        ("initial.omega_rad_s", initial.omega_rad_s),
        ("initial.p_pa", initial.p_pa),
    ];
    if let Some((f, v)) = state.iter().find(|(_, v)| !v.is_finite()) {
        return Err(scenario_err(f, format!("not a finite number: {v}")));
    }
    if accumulator && (initial.p_accumulator_pa.is_nan() || initial.p_accumulator_pa < params.p0) {
        return Err(below_precharge(
            "initial.p_accumulator_pa",
            initial.p_accumulator_pa / MPA,
            params,
        ));
    }
    let Some(&t_end) = times.last() else {
        return Err(scenario_err("times", "no output times".into()));
    };
    if let Some(i) = (0..times.len()).find(|&i| {
        !times[i].is_finite() || times[i] < t0 - 1e-12 || (i > 0 && times[i] <= times[i - 1])
    }) {
        return Err(scenario_err(
            "times",
            format!(
                "must be finite, increasing and not before the start {t0} s: row {i} is {}",
                times[i]
            ),
        ));
    }
    if valve.is_empty() {
        return Err(scenario_err("valve", "no valve samples".into()));
    }
    if let Some(i) = (0..valve.len()).find(|&i| {
        let (t, u) = valve[i];
        !t.is_finite() || !u.is_finite() || u.abs() > 1.0 + 1e-9 || (i > 0 && t <= valve[i - 1].0)
    }) {
        return Err(scenario_err(
            "valve",
            format!(
                "samples need increasing finite times and |u| <= 1: sample {i} is (t = {}, u = {})",
                valve[i].0, valve[i].1
            ),
        ));
    }
    let mut dynamics = Dynamics::new(params, accumulator);
    let mass = match initial.load {
        Load::Mass(m) if m.is_finite() && m > 0.0 => m,
        Load::Mass(m) => {
            return Err(scenario_err(
                "initial.load",
                format!("mass must be positive, found {m}"),
            ));
        }
        Load::FromHoldingPressure => load_mass_for_holding(params, initial.phi_rad, initial.p_pa)?,
    };
    dynamics.set_load_mass(mass);
    let y0 = [
        initial.phi_rad,
        initial.omega_rad_s,
        initial.p_pa,
        if accumulator {
            initial.p_accumulator_pa
        } else {
            params.p0
        },
    ];
    // No moves: the valve follows the recorded command.
    let mut runner = Runner::new(
        dynamics,
        solver,
        (t0, y0),
        (0.0, 0.0),
        Recorder::new(params, 0.0, Some(times.to_vec()), output, f64::NAN),
    );
    // 0.01 % of the command: the DBC resolution of the recorded valve signal.
    let corners = valve_breakpoints(valve, 1e-4);
    let mut pieces: Vec<(f64, Valve)> = Vec::with_capacity(corners.len() + 1);
    pieces.push((corners[0].0, Valve::constant(corners[0].1)));
    for w in corners.windows(2) {
        let ((ta, ua), (tb, ub)) = (w[0], w[1]);
        pieces.push((
            tb,
            Valve {
                t0: ta,
                t1: tb,
                u0: ua,
                u1: ub,
            },
        ));
    }
    let last_u = corners[corners.len() - 1].1;
    pieces.push((f64::INFINITY, Valve::constant(last_u)));
    for (until, valve) in pieces {
        if runner.t >= t_end {
            break;
        }
        let stop = until.min(t_end);
        if stop - runner.t > 1e-12 {
            runner.segment(valve, stop - runner.t, None)?;
        }
    }
    let energies = Energies::between(&runner.dynamics, &y0, &[0.0; NE], &runner.y, &runner.z);
    let (peak, peak_time) = runner.rec.peak;
    let summary = RunSummary {
        accumulator,
        peak_pressure_mpa: peak / MPA,
        peak_time_s: peak_time,
        accumulator_energy_share: energies.accumulator_share(),
        energies,
        lift_energies: Energies::default(),
        max_balance_residual: energies.balance_residual().abs(),
        mean_lift_time_s: f64::NAN,
        cycles: Vec::new(),
        stats: runner.stats,
    };
    Ok(Run {
        trace: runner.rec.into_trace(),
        summary,
    })
}
