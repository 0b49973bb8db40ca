//! hydrobench-cycles: the cycles of a pressure trace and the paper's statistics of a cycle
//! series, on plain slices (no polars), so that the recorder can analyse each cycle the
//! moment it ends with the same code as `hydrobench analyse`.
//!
//! Its place on the data path: a [`Trace`] (a decoded recording, a simulated run or the
//! recorder's live window) -> [`segment`] (lift / lower / hold) -> [`cycles`] (per-cycle
//! peaks, decrement, energies) -> [`stats`] (Excel's Descriptive Statistics = Table 1,
//! Regression + correlation = Table 2, the comparison of two series). hydrobench-analyse
//! re-exports both modules (`hydrobench_analyse::cycles`, `hydrobench_analyse::stats`) and
//! adds the tables, the batches and the model replay around them.
//!
//! # Cycles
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
//!
//! Segmentation ([`segment`]) and the energy constants ([`EnergyParams`]) are in their own
//! files; the run's segments are computed once and passed to [`cycles`], so the analysis,
//! the model replay and the report's figures see the same phases.

mod energy;
#[cfg(test)]
mod fixture;
mod segment;
pub mod stats;
pub mod stream;

use hydrobench_model::bench::SEAL_WEAR_LOG_DECREMENT;
use hydrobench_model::physics;
use hydrobench_model::trace::{P_ACCUMULATOR_MPA, P_PISTON_MPA, PHI_RAD, T_S, Trace, VALVE_PCT};
use serde::Serialize;

pub use energy::EnergyParams;
pub use segment::{Phase, Segment, boom_rate, segment};

/// What can go wrong in this crate; messages carry the evidence.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A column the computation needs is not in the trace.
    #[error("no column {name:?}; the trace has {available:?}")]
    MissingColumn {
        /// The column asked for.
        name: String,
        /// The columns the trace has.
        available: Vec<String>,
    },
    /// Series of unequal length where equal lengths are required.
    #[error("column {name:?} has {found} values, expected {expected}")]
    Length {
        /// The series.
        name: String,
        /// Expected number of values.
        expected: usize,
        /// Number of values found.
        found: usize,
    },
    /// A statistic that is undefined for so few values.
    #[error("{statistic} needs at least {needed} values, found {found}")]
    TooFew {
        /// The statistic.
        statistic: &'static str,
        /// Minimum number of values.
        needed: usize,
        /// Number of values given.
        found: usize,
    },
    /// A statistic or measure that is undefined for these values.
    #[error("{statistic} is undefined: {reason}")]
    Undefined {
        /// The statistic.
        statistic: &'static str,
        /// Why, with the offending value.
        reason: String,
    },
    /// A Student t distribution that statrs rejects.
    #[error("Student t distribution with {degrees_of_freedom} degrees of freedom")]
    StudentsT {
        /// Its degrees of freedom.
        degrees_of_freedom: f64,
        /// statrs' reason.
        #[source]
        source: statrs::distribution::StudentsTError,
    },
    /// An F distribution that statrs rejects.
    #[error("F distribution with degrees of freedom {df1}, {df2}")]
    FisherSnedecor {
        /// Numerator degrees of freedom.
        df1: f64,
        /// Denominator degrees of freedom.
        df2: f64,
        /// statrs' reason.
        #[source]
        source: statrs::distribution::FisherSnedecorError,
    },
}

/// This crate's result.
pub type Result<T> = std::result::Result<T, Error>;

/// Thresholds of the cycle detection and the per-cycle measures; every one has a default.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CycleOptions {
    /// Follow `valve_pct` when the trace has it (default true); else the boom rate.
    pub use_valve: bool,
    /// Valve command that starts a lift (above +on) or a lowering (below -on) \[%\] (default 10).
    pub valve_on_pct: f64,
    /// Valve command under which (in magnitude) the phase ends \[%\] (default 5).
    pub valve_off_pct: f64,
    /// Boom rate that starts a lift (above +on) or a lowering (below -on) \[rad/s\]
    /// (default 0.02).
    pub rate_on_rad_s: f64,
    /// Boom rate under which (in magnitude) the phase ends \[rad/s\] (default 0.008).
    pub rate_off_rad_s: f64,
    /// Window of the centred difference that gives the boom rate \[s\] (default 0.1).
    pub rate_window_s: f64,
    /// Shortest lift or lower phase; shorter ones are hold \[s\] (default 0.5).
    pub min_phase_s: f64,
    /// Window after a lift's end in which the stop transient (peak, oscillation) is
    /// measured \[s\] (default 2).
    pub stop_window_s: f64,
    /// The steady lift pressure is the median of p over this middle fraction of the lift
    /// (default 0.25..0.75).
    pub steady_from: f64,
    /// End of the steady fraction (default 0.75).
    pub steady_to: f64,
    /// Smallest oscillation amplitude counted as a peak for the log decrement \[MPa\]
    /// (default 0.05, above sensor noise).
    pub min_amplitude_mpa: f64,
    /// Decrement at or below which a cycle is flagged as seal wear (default
    /// [`SEAL_WEAR_LOG_DECREMENT`], 0.533).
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
            seal_wear_decrement: SEAL_WEAR_LOG_DECREMENT,
        }
    }
}

/// The per-cycle quantities (one row of the cycle table).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Cycle {
    /// 1-based cycle number within the run.
    pub cycle: usize,
    /// Start of the lift \[s\].
    pub t_lift_start_s: f64,
    /// End of the lift \[s\].
    pub t_lift_end_s: f64,
    /// Lift duration \[s\].
    pub lift_duration_s: f64,
    /// Angle swept by the lift, max - min of phi over the lift \[rad\].
    pub angle_range_rad: f64,
    /// Peak piston-side pressure over the lift and its stop window \[MPa\] (Table 1's quantity).
    pub peak_piston_mpa: f64,
    /// When the peak occurred \[s\].
    pub t_peak_s: f64,
    /// Steady lift pressure: median of p over the middle of the lift \[MPa\].
    pub steady_lift_mpa: f64,
    /// Peak - steady lift pressure \[MPa\].
    pub overshoot_mpa: f64,
    /// Overshoot relative to the steady lift pressure \[%\].
    pub overshoot_pct: f64,
    /// 10 %-90 % rise time of p from its value at the lift start to the steady lift
    /// pressure \[s\] (`None` when p does not rise, or never reaches 90 %).
    pub rise_time_s: Option<f64>,
    /// Peak accumulator pressure over the lowering and the lift \[MPa\] (`None` without the
    /// column).
    pub peak_accumulator_mpa: Option<f64>,
    /// Logarithmic decrement of the pressure oscillation after the stop (see
    /// [`log_decrement`]; `None` with fewer than 2 swings above the minimum amplitude).
    pub log_decrement: Option<f64>,
    /// Period of that oscillation: the mean time between the maxima the log decrement
    /// used \[s\] (`None` with the log decrement).
    pub ringing_period_s: Option<f64>,
    /// True when the log decrement is at or below [`CycleOptions::seal_wear_decrement`]
    /// (the paper's 0.533 by default).
    pub seal_wear: bool,
    /// Pump energy while pumping in the lift, E = integral p q_n n_n u dt with u the valve
    /// opening (1 without a valve column) \[kJ\] (eq. 1's pump term times the line pressure).
    pub pump_energy_kj: f64,
    /// Hydraulic energy delivered to the boom cylinder in the lift,
    /// integral p A r(phi) phi' dt (eq. 1, 3) \[kJ\].
    pub cylinder_energy_kj: f64,
    /// Energy stored in the accumulator while lowering, U(P_A at the end of lowering) -
    /// U(P_A at its start), U the polytropic energy of [`EnergyParams::accumulator_energy_j`]
    /// \[kJ\] (`None` without the column or without a lowering).
    pub accumulator_stored_kj: Option<f64>,
    /// Energy the accumulator released while lifting, U(P_A at the lift start) - U(P_A at
    /// its end) \[kJ\] (`None` without the column).
    pub accumulator_returned_kj: Option<f64>,
    /// Energy the accumulator delivered into the line while lifting, the integral of
    /// p Q_acc dt ([`EnergyParams::accumulator_delivered_j`]) \[kJ\]: `returned` less the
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

pub use hydrobench_model::bench::{log_decrement, ringing};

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

/// The per-cycle quantities of a trace whose lift / lower / hold `segments` are given
/// ([`segment`] of the same trace with the same `opts`).
pub fn cycles(
    trace: &Trace,
    segments: &[Segment],
    opts: &CycleOptions,
    energy: &EnergyParams,
) -> Result<Vec<Cycle>> {
    each_cycle(trace, segments, opts, energy, usize::MAX)?
        .into_iter()
        .collect()
}

/// The first `lifts` cycles of [`cycles`], each with its own result (a lift without a valid
/// pressure fails alone); the outer error is the trace's (a missing column, time going back).
pub(crate) fn each_cycle(
    trace: &Trace,
    segments: &[Segment],
    opts: &CycleOptions,
    energy: &EnergyParams,
    lifts: usize,
) -> Result<Vec<Result<Cycle>>> {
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
    let rate = boom_rate(t, phi, opts.rate_window_s);
    // The cycle of the lift segments[si], its lowering from row prev_lift_end on.
    let measure = |si: usize, prev_lift_end: usize| -> Result<Cycle> {
        let (a, b) = (segments[si].start, segments[si].end);

        // Stop window: after the lift, up to stop_window_s, cut where the next lift/lower starts.
        let next_move = segments[si + 1..]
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
        let ring = ringing(&p[b..w_end], opts.min_amplitude_mpa);
        let log_dec = ring.map(|r| r.log_decrement);
        // Mean sample interval of the window (a ringing needs more than 2 samples).
        let ringing_period_s = ring
            .filter(|_| w_end > b + 1)
            .map(|r| r.period_samples * (t[w_end - 1] - t[b]) / (w_end - 1 - b) as f64);
        let opening = |i: usize| valve.map_or(1.0, |v| (v[i] / 100.0).clamp(0.0, 1.0));
        let pump_j = integrate(t, a, b, |i| p[i] * 1e6 * energy.pump_flow_m3_s * opening(i));
        let cyl_j = integrate(t, a, b, |i| {
            let arm = physics::moment_arm(energy.l_m, energy.b1_m, energy.gamma_rad, phi[i]);
            p[i] * 1e6 * physics::cylinder_flow(energy.piston_area_m2, arm, rate[i])
        });
        let lowering: Vec<&Segment> = segments[..si]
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
        Ok(Cycle {
            cycle: 0,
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
            ringing_period_s,
            seal_wear: log_dec.is_some_and(|d| d <= opts.seal_wear_decrement),
            pump_energy_kj: pump_j / 1e3,
            cylinder_energy_kj: cyl_j / 1e3,
            accumulator_stored_kj: stored,
            accumulator_returned_kj: returned,
            accumulator_delivered_kj: delivered,
            accumulator_share: delivered
                .filter(|_| cyl_j.abs() > 0.0)
                .map(|d| d * 1e3 / cyl_j),
        })
    };
    let mut out = Vec::new();
    let mut prev_lift_end = 0usize;
    for (si, s) in segments.iter().enumerate() {
        if s.phase != Phase::Lift {
            continue;
        }
        if out.len() == lifts {
            break;
        }
        let number = out.len() + 1;
        out.push(measure(si, prev_lift_end).map(|c| Cycle { cycle: number, ..c }));
        prev_lift_end = s.end;
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::fixture::{bench_trace, cycles_of};
    use super::*;

    const DT: f64 = 0.001;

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
        let c = cycles_of(&tr, &CycleOptions::default())?;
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
        let with = cycles_of(&bench_trace(3, 0.4, true), &CycleOptions::default())?;
        let without = cycles_of(&bench_trace(3, 0.4, false), &CycleOptions::default())?;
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
            let c = cycles_of(&bench_trace(1, delta, true), &CycleOptions::default())?;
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
                assert_eq!(
                    d <= SEAL_WEAR_LOG_DECREMENT,
                    delta < SEAL_WEAR_LOG_DECREMENT
                );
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
        assert!(cycles_of(&tr, &CycleOptions::default())?.is_empty());
        Ok(())
    }
}
