//! What each effect of the twin does, pinned against hand calculations.

use hydrobench_model::bench::log_decrement;
use hydrobench_model::params::Params;
use hydrobench_model::scenario::Scenario;
use hydrobench_model::trace;

use super::plant::{N, P, PHI, T_OIL, V_SPOOL, X_SPOOL};
use super::*;

fn design() -> Params {
    Params::lv184a10().expect("shipped parameters")
}

fn twin() -> TwinParams {
    TwinParams::lv184a10_stand().expect("shipped twin")
}

/// Two cycles of the bench series without the accumulator (the no-accumulator stops ring).
fn short_series() -> Scenario {
    let mut s = Scenario::bench_series().expect("shipped scenario");
    s.cycles = 2;
    s.loads_kg.truncate(2);
    s
}

/// The log decrement (the analysis' estimator, `model::bench::log_decrement`, hysteresis
/// 0.2 MPa) of the 2 s after the lift's valve closed in cycle `c`, and the mean period of the
/// ringing there \[s\] (time between successive maxima, with the same hysteresis).
fn ringing(run: &TwinRun, c: usize) -> (f64, f64) {
    let t = run.trace.t_s();
    let p = run.trace.column(trace::P_PISTON_MPA).expect("p");
    let u = run.trace.column(trace::VALVE_PCT).expect("valve");
    let cyc = run.trace.column(trace::CYCLE).expect("cycle");
    let stop = (0..t.len())
        .rev()
        .find(|&i| cyc[i] == c as f64 && u[i] > 0.0)
        .expect("a lift");
    let w = &p[stop..(stop + 2000).min(p.len())];
    let dec = log_decrement(w, 0.1).unwrap_or(f64::NAN);
    let h = 0.2;
    let (mut hi, mut lo, mut rising) = (f64::NEG_INFINITY, f64::INFINITY, None::<bool>);
    let (mut maxima, mut at) = (Vec::new(), 0usize);
    for (k, &x) in w.iter().enumerate() {
        if x > hi {
            (hi, at) = (x, k);
        }
        lo = lo.min(x);
        match rising {
            None if x > lo + h => (rising, hi, at) = (Some(true), x, k),
            None if x < hi - h => (rising, lo) = (Some(false), x),
            Some(true) if x < hi - h => {
                maxima.push(at);
                (rising, lo) = (Some(false), x);
            }
            Some(false) if x > lo + h => (rising, hi, at) = (Some(true), x, k),
            _ => {}
        }
    }
    let period = if maxima.len() >= 2 {
        (maxima[maxima.len() - 1] - maxima[0]) as f64 * OUTPUT_DT_S / (maxima.len() - 1) as f64
    } else {
        f64::NAN
    };
    (dec, period)
}

#[test]
fn coulomb_friction_raises_the_log_decrement() {
    let s = short_series();
    let mut low = twin();
    low.set_unchecked("F_c0", 500.0).expect("key");
    low.set_unchecked("f_cp", 0.0).expect("key");
    let mut high = low.clone();
    high.set_unchecked("F_c0", 4000.0).expect("key");
    let d = |tw: &TwinParams| ringing(&simulate(&design(), tw, &s, false, 1).expect("runs"), 1).0;
    let (d_low, d_high) = (d(&low), d(&high));
    assert!(d_low.is_finite() && d_high.is_finite(), "{d_low} {d_high}");
    assert!(
        d_high > d_low + 0.1,
        "F_c0 500 N: {d_low}, 4000 N: {d_high}"
    );
}

#[test]
fn a_healthy_stand_rings_above_the_repair_limit_and_worn_seals_below_it_with_a_longer_period() {
    let s = short_series();
    let healthy = simulate(&design(), &twin(), &s, false, 1).expect("runs");
    let (p, t) = Condition::Faulty {
        fault: Fault::WornSeals,
        severity: 0.8,
    }
    .apply(&design(), &twin())
    .expect("applies");
    let worn = simulate(&p, &t, &s, false, 1).expect("runs");
    let (d_h, period_h) = ringing(&healthy, 1);
    let (d_w, period_w) = ringing(&worn, 1);
    // The paper's repair limit (model::bench::SEAL_WEAR_LOG_DECREMENT): 0.533.
    assert!(d_h > 0.6, "healthy decrement {d_h}");
    assert!(d_w < 0.533, "worn decrement {d_w}");
    assert!(
        period_w > period_h,
        "periods: healthy {period_h} s, worn {period_w} s"
    );
}

#[test]
fn the_transducer_lag_delays_a_step_by_its_time_constant() {
    // A unit step at t = 0 through tau y' + y = x: y(tau) = 1 - 1/e = 0.6321.
    let tau = 1e-3;
    let t: Vec<f64> = (0..=50).map(|i| i as f64 * 1e-4).collect();
    let x: Vec<f64> = t.iter().map(|&t| if t > 0.0 { 1.0 } else { 0.0 }).collect();
    // The input ramps over the first 0.1 ms (linear between samples); later samples are exact.
    let y = first_order_lag(&t, &x, tau);
    // y at 1.1 ms: 1 - tau/dt (1 - e^(-dt/tau)) e^(-(t - dt)/tau) for the ramp over dt = 0.1 ms.
    let dt = 1e-4_f64;
    let exact = |t: f64| 1.0 - tau / dt * (1.0 - (-dt / tau).exp()) * (-(t - dt) / tau).exp();
    assert!(
        (y[11] - exact(1.1e-3)).abs() < 1e-12,
        "{} vs {}",
        y[11],
        exact(1.1e-3)
    );
    assert!((exact(1.1e-3) - 0.6321).abs() < 0.02);
    // A ramp comes out delayed by tau once settled: y = x(t - tau).
    let x: Vec<f64> = t.iter().map(|&t| 1000.0 * t).collect();
    let y = first_order_lag(&t, &x, tau);
    assert!((y[50] - 1000.0 * (t[50] - tau)).abs() < 1000.0 * tau * (-4.0_f64).exp() * 1.01);
}

#[test]
fn the_spool_follows_its_command_as_a_second_order_system_and_the_overlap_opens_nothing() {
    let tw = twin();
    let plant = Plant::new(&design(), &tw, false, 580.0);
    // Overlap: a spool inside the dead band opens nothing, full stroke opens fully.
    assert_eq!(plant.opening(tw.valve_deadband * 0.9), 0.0);
    assert_eq!(plant.opening(-tw.valve_deadband * 0.9), 0.0);
    assert_eq!(plant.opening(1.0), 1.0);
    assert!((plant.opening(-(1.0 + tw.valve_deadband) / 2.0) + 0.5).abs() < 1e-12);
    // Step response of x'' = wn^2 (u - x) - 2 zeta wn x' from rest: overshoot
    // exp(-pi zeta / sqrt(1 - zeta^2)) = 4.6 % at zeta 0.7, first peak at pi / (wn sqrt(1 - zeta^2)).
    let mut p = plant.clone();
    p.valve = hydrobench_model::system::Valve::constant(1.0);
    let (mut y, mut dy) = ([0.0; N], [0.0; N]);
    y[PHI] = 0.6;
    y[P] = p.holding_pressure(0.6, 580.0);
    y[T_OIL] = 40.0;
    let (mut t, h) = (0.0, 1e-6);
    let mut peak: f64 = 0.0;
    let mut t_peak = 0.0;
    while t < 0.1 {
        // semi-implicit Euler on the spool alone (the spool's states do not see the boom)
        p.eval(t, &y, &mut dy);
        y[V_SPOOL] += h * dy[V_SPOOL];
        y[X_SPOOL] += h * y[V_SPOOL];
        t += h;
        if y[X_SPOOL] > peak {
            (peak, t_peak) = (y[X_SPOOL], t);
        }
    }
    let z = tw.valve_zeta;
    let overshoot = (-std::f64::consts::PI * z / (1.0 - z * z).sqrt()).exp();
    let tp = std::f64::consts::PI / (tw.valve_wn * (1.0 - z * z).sqrt());
    assert!(
        (peak - 1.0 - overshoot).abs() < 2e-3,
        "peak {peak}, expected {}",
        1.0 + overshoot
    );
    assert!(
        (t_peak - tp).abs() < 1e-3,
        "peak at {t_peak} s, expected {tp} s"
    );
}

#[test]
fn the_line_is_softer_at_low_pressure_and_when_hot() {
    let tw = twin();
    let plant = Plant::new(&design(), &tw, false, 580.0);
    let (c1, c10) = (
        plant.line_compliance(1e6, 40.0),
        plant.line_compliance(1e7, 40.0),
    );
    // At 10 MPa the air term is small: V (1/E_liq + 1/E_hose) within 5 %.
    let v = design().v_sum;
    let stiff = v * (1.0 / design().e_liq + 1.0 / tw.e_hose);
    assert!(
        (c10 / stiff - 1.0) < 0.05 && c10 > stiff,
        "{c10} vs {stiff}"
    );
    // At 1 MPa the air (0.5 % at 1 atm) adds x V p_atm^(1/k) / (k p^(1 + 1/k)).
    let p_abs: f64 = 1e6 + 101_325.0;
    let air =
        tw.air_fraction * v * (101_325.0 / p_abs).powf(1.0 / tw.air_kappa) / (tw.air_kappa * p_abs);
    assert!(
        (c1 - stiff - air).abs() < 1e-6 * c1,
        "{c1} vs {}",
        stiff + air
    );
    assert!(c1 > 1.5 * c10);
    // Hot oil: E_liq falls by e_temp_coef per K, so the line is softer.
    assert!(plant.line_compliance(1e7, 60.0) > c10);
    assert!((plant.e_liq(50.0) / plant.e_liq(40.0) - (1.0 - 10.0 * tw.e_temp_coef)).abs() < 1e-12);
    // Viscosity: ISO VG 46 falls by e^(-0.032 x 20) = 0.527 from 40 to 60 degC.
    assert!((plant.viscosity_ratio(60.0) - (-20.0 * tw.visc_temp_coef).exp()).abs() < 1e-12);
}

#[test]
fn the_oil_warms_over_a_series() {
    let run = simulate(&design(), &twin(), &short_series(), false, 1).expect("runs");
    let (start, end) = run.t_oil_c;
    assert_eq!(start, 40.0);
    assert!(end > start + 0.2 && end < start + 5.0, "{start} -> {end}");
    let t_oil = run.trace.column(trace::T_OIL_C).expect("t_oil");
    let last = t_oil.last().copied().unwrap_or(f64::NAN);
    assert!((last - end).abs() < 0.01, "{last} vs {end}");
}

#[test]
fn the_pump_ripple_is_at_z_n_with_its_fraction_of_the_pump_pressure() {
    let tw = twin();
    let run = simulate(&design(), &tw, &short_series(), false, 1).expect("runs");
    let t = run.trace.t_s();
    let pp = run.trace.column(trace::P_PUMP_MPA).expect("p_pump");
    let u = run.trace.column(trace::VALVE_PCT).expect("valve");
    // One second of the first lift at full opening, less its least-squares line.
    let i0 = (0..t.len()).find(|&i| u[i] >= 95.0).expect("lift") + 300;
    let (w, tw_t) = (&pp[i0..i0 + 1000], &t[i0..i0 + 1000]);
    let n = w.len() as f64;
    let (tm, xm) = (tw_t.iter().sum::<f64>() / n, w.iter().sum::<f64>() / n);
    let slope = tw_t
        .iter()
        .zip(w)
        .map(|(t, x)| (t - tm) * (x - xm))
        .sum::<f64>()
        / tw_t.iter().map(|t| (t - tm).powi(2)).sum::<f64>();
    let rest: Vec<f64> = tw_t
        .iter()
        .zip(w)
        .map(|(t, x)| x - xm - slope * (t - tm))
        .collect();
    let amp = |f: f64| {
        let (mut re, mut im) = (0.0, 0.0);
        for (t, x) in tw_t.iter().zip(&rest) {
            let a = std::f64::consts::TAU * f * t;
            re += x * a.cos();
            im += x * a.sin();
        }
        2.0 * (re * re + im * im).sqrt() / n
    };
    let f = tw.pump_pistons * design().n_n;
    // ripple_fraction of the mean pump pressure, through the transducer's lag: at 225 Hz a
    // 1 ms first-order lag passes 1 / sqrt(1 + (w tau)^2) = 0.58 of it.
    let lag = 1.0 / (1.0 + (std::f64::consts::TAU * f * tw.sensor_tau).powi(2)).sqrt();
    // The lag integrates the ripple sampled on the 1 ms grid and joined linearly: that
    // passes sinc^2(f dt) = 0.844 at 225 Hz.
    let x = std::f64::consts::PI * f * OUTPUT_DT_S;
    let hold = (x.sin() / x).powi(2);
    let expected = tw.ripple_fraction * xm * lag * hold;
    let found = amp(f);
    assert!(
        (found / expected - 1.0).abs() < 0.1,
        "{found} MPa vs {expected}"
    );
    assert!(found > 10.0 * amp(f * 0.8) && found > 10.0 * amp(f * 1.2));
}

#[test]
fn the_operator_varies_the_ramp_from_cycle_to_cycle_and_a_seed_repeats_it() {
    let s = Scenario::bench_series().expect("shipped scenario");
    let a = simulate(&design(), &twin(), &s, false, 7).expect("runs");
    let b = simulate(&design(), &twin(), &s, false, 7).expect("runs");
    assert_eq!(
        a.trace.column(trace::P_PISTON_MPA),
        b.trace.column(trace::P_PISTON_MPA)
    );
    let ramps: Vec<f64> = a.cycles.iter().map(|c| c.lift_ramp_s).collect();
    let m = ramps.iter().sum::<f64>() / ramps.len() as f64;
    let sd = (ramps.iter().map(|r| (r - m).powi(2)).sum::<f64>() / (ramps.len() - 1) as f64).sqrt();
    // ramp_sd 0.25 of the scenario's 0.3 s: sd ~0.075 s (11 draws: loosely).
    assert!(
        (m - s.ramp_s).abs() < 0.06 && sd > 0.03 && sd < 0.13,
        "mean {m}, sd {sd}"
    );
    let c = simulate(&design(), &twin(), &s, false, 8).expect("runs");
    assert_ne!(a.cycles[0].lift_ramp_s, c.cycles[0].lift_ramp_s);
}

#[test]
fn the_paper_lift_keeps_the_accumulators_peak_cut() {
    // The paper's calculated case on the twin: the accumulator cuts the peak.
    let s = Scenario::paper_lift().expect("shipped scenario");
    let off = simulate(&design(), &twin(), &s, false, 1).expect("runs");
    let on = simulate(&design(), &twin(), &s, true, 1).expect("runs");
    let ratio = off.cycles[0].peak_mpa / on.cycles[0].peak_mpa;
    assert!(ratio > 1.2, "ratio {ratio}");
}
