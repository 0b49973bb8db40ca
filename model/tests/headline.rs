//! The done-when figures with the default parameters, the solvers against each other,
//! and the paper's closed form (13) against the iterated recurrence.

use hydrobench_model::Error;
use hydrobench_model::closed_form::{phi_closed_form, phi_recurrence};
use hydrobench_model::params::Params;
use hydrobench_model::scenario::{Scenario, SolverChoice, run};
use hydrobench_model::solver::{DivergenceLimits, Ode, SolveSpec, SolverStats, paper_scheme};
use hydrobench_model::system::{Dynamics, N, NE, Valve};
use hydrobench_model::trace::{self, P_PISTON_MPA, PHI_RAD};

fn params() -> Params {
    Params::lv184a10().expect("default parameters")
}

#[test]
fn paper_lift_peak_ratio_is_inside_1_5_to_1_6() -> Result<(), Error> {
    // Paper, abstract and conclusion 3: the accumulator cuts the peak 1.5-1.6x.
    let lift = Scenario::paper_lift()?;
    let on = run(&params(), &lift, true, SolverChoice::default())?;
    let off = run(&params(), &lift, false, SolverChoice::default())?;
    let ratio = off.summary.peak_pressure_mpa / on.summary.peak_pressure_mpa;
    println!(
        "paper-lift peaks: without {:.3} MPa, with {:.3} MPa, ratio {ratio:.4}",
        off.summary.peak_pressure_mpa, on.summary.peak_pressure_mpa
    );
    assert!((1.5..=1.6).contains(&ratio), "ratio {ratio}");
    // Both stay below the relief setting (paper: surges do not reach the safety valves).
    assert!(off.summary.peak_pressure_mpa < params().p_relief / 1e6);
    Ok(())
}

#[test]
fn bench_series_returns_25_to_35_percent_of_the_lift_energy() -> Result<(), Error> {
    // Definition: accumulator energy delivered into the line during the lifts / hydraulic
    // energy delivered to the boom cylinder during the lifts. Paper: "about 30 %".
    let bench = Scenario::bench_series()?;
    let on = run(&params(), &bench, true, SolverChoice::default())?;
    let share = on.summary.accumulator_energy_share;
    println!("bench-series accumulator energy share {share:.4}");
    assert!((0.25..=0.35).contains(&share), "share {share}");
    assert_eq!(on.summary.cycles.len(), 11);
    Ok(())
}

#[test]
fn energy_balance_closes_within_one_percent() -> Result<(), Error> {
    // pump + accumulator released = potential gained + throttle, leakage, relief, valve and
    // friction losses + change of kinetic and line energy, per cycle.
    for (scenario, acc) in [
        (Scenario::paper_lift()?, true),
        (Scenario::paper_lift()?, false),
        (Scenario::bench_series()?, true),
        (Scenario::bench_series()?, false),
    ] {
        let r = run(&params(), &scenario, acc, SolverChoice::default())?;
        let e = &r.summary.energies;
        println!(
            "{} acc={acc}: residual {:e}, {e:?}",
            scenario.name, r.summary.max_balance_residual
        );
        assert!(
            r.summary.max_balance_residual < 0.01,
            "{}",
            r.summary.max_balance_residual
        );
        assert!(e.pump_kj > 0.0);
    }
    // The paper scheme's rectangle rule closes it too, to O(h).
    let r = run(
        &params(),
        &Scenario::paper_lift()?,
        true,
        SolverChoice::Paper { h: 2e-4 },
    )?;
    assert!(
        r.summary.max_balance_residual < 0.01,
        "{}",
        r.summary.max_balance_residual
    );
    Ok(())
}

#[test]
fn bench_cycles_differ_only_through_their_loads() -> Result<(), Error> {
    // Each cycle's peak pressure without the accumulator.
    let cycle_peaks = |bench: &Scenario| -> Result<Vec<f64>, Error> {
        let r = run(&params(), bench, false, SolverChoice::default())?;
        Ok(r.summary
            .cycles
            .iter()
            .map(|c| c.peak_pressure_mpa)
            .collect())
    };
    let mut bench = Scenario::bench_series()?;
    let peaks = cycle_peaks(&bench)?;
    let spread = peaks.iter().cloned().fold(f64::MIN, f64::max)
        - peaks.iter().cloned().fold(f64::MAX, f64::min);
    assert!(spread > 0.1, "loads vary, so peaks vary: {peaks:?}");
    // Same load every cycle: without the accumulator every cycle is the same to 1e-3 MPa.
    bench.loads_kg = vec![580.0; bench.cycles];
    let p = cycle_peaks(&bench)?;
    for w in p.windows(2) {
        assert!((w[0] - w[1]).abs() < 1e-3, "{p:?}");
    }
    Ok(())
}

#[test]
fn trace_has_the_shared_columns_on_a_uniform_grid() -> Result<(), Error> {
    let lift = Scenario::paper_lift()?;
    let r = run(&params(), &lift, true, SolverChoice::default())?;
    let names: Vec<&str> = r.trace.columns().map(|(n, _)| n).collect();
    assert_eq!(names, trace::MODEL_COLUMNS.to_vec());
    for role in trace::ROLE_COLUMNS {
        assert!(names.contains(&role), "{role}");
    }
    let t = r.trace.t_s();
    assert!((t[1] - t[0] - lift.output_dt_s).abs() < 1e-12);
    assert!(
        (t[t.len() - 1] - lift.t_end_s).abs() < lift.output_dt_s + 1e-9,
        "{}",
        t[t.len() - 1]
    );
    let valve = r.trace.column(trace::VALVE_PCT).expect("valve column");
    assert!((valve.iter().cloned().fold(f64::MIN, f64::max) - 100.0).abs() < 1e-9);
    Ok(())
}

/// Angle at t = 3 s of a run (a figure of the lift for the convergence study).
fn phi_at_3s(r: &hydrobench_model::scenario::Run) -> f64 {
    let t = r.trace.t_s();
    let i = t
        .iter()
        .position(|&x| x >= 3.0 - 1e-9)
        .expect("t = 3 s sampled");
    r.trace.column(PHI_RAD).expect("phi")[i]
}

#[test]
fn paper_scheme_converges_to_the_reference_at_first_order() -> Result<(), Error> {
    let mut lift = Scenario::paper_lift()?;
    lift.output_dt_s = 0.001;
    let reference = run(
        &params(),
        &lift,
        true,
        SolverChoice::Adaptive { rtol: 1e-9 },
    )?;
    let phi_ref = phi_at_3s(&reference);
    let mut errors = Vec::new();
    for h in [4e-4, 2e-4, 1e-4] {
        let r = run(&params(), &lift, true, SolverChoice::Paper { h })?;
        errors.push((h, (phi_at_3s(&r) - phi_ref).abs()));
    }
    for w in errors.windows(2) {
        let order = (w[0].1 / w[1].1).ln() / (w[0].0 / w[1].0).ln();
        println!(
            "paper scheme: h {:e} -> {:e}, phi(3 s) error {:e} -> {:e}, observed order {order:.3}",
            w[0].0, w[1].0, w[0].1, w[1].1
        );
        assert!((0.8..=1.2).contains(&order), "order {order}");
    }
    Ok(())
}

#[test]
fn both_solvers_agree_on_the_headline_figures() -> Result<(), Error> {
    let lift = Scenario::paper_lift()?;
    let h = 5e-5;
    let mut ratio = [0.0; 2];
    for (k, solver) in [SolverChoice::default(), SolverChoice::Paper { h }]
        .into_iter()
        .enumerate()
    {
        let on = run(&params(), &lift, true, solver)?;
        let off = run(&params(), &lift, false, solver)?;
        ratio[k] = off.summary.peak_pressure_mpa / on.summary.peak_pressure_mpa;
    }
    println!(
        "peak ratio adaptive {:.4}, paper scheme h = {h:e} {:.4}",
        ratio[0], ratio[1]
    );
    assert!((ratio[0] - ratio[1]).abs() < 0.01, "{ratio:?}");
    let bench = Scenario::bench_series()?;
    let a = run(&params(), &bench, true, SolverChoice::default())?;
    let b = run(&params(), &bench, true, SolverChoice::Paper { h: 1e-4 })?;
    let (sa, sb) = (
        a.summary.accumulator_energy_share,
        b.summary.accumulator_energy_share,
    );
    println!("energy share adaptive {sa:.4}, paper scheme {sb:.4}");
    assert!((sa - sb).abs() < 0.01);
    Ok(())
}

#[test]
fn paper_scheme_reports_a_too_large_step() -> Result<(), Error> {
    let lift = Scenario::paper_lift()?;
    // h = 20 ms: the throttle mode (about -180 1/s) gives |1 + h lambda| > 1 with the
    // accumulator; the lightly damped hydraulic mode (about 12 rad/s, 3 % damping) grows by
    // |1 + h lambda|^2 = 1 - 2 h zeta w + h^2 w^2 = 1.04 per step without it.
    for acc in [true, false] {
        let err = run(&params(), &lift, acc, SolverChoice::Paper { h: 0.02 })
            .expect_err("h = 20 ms diverges");
        assert!(matches!(err, Error::Diverged { .. }), "{err}");
        println!("{err}");
    }
    // 1 ms is stable.
    run(&params(), &lift, true, SolverChoice::Paper { h: 1e-3 })?;
    Ok(())
}

struct Model(Dynamics);
impl Ode<N, NE> for Model {
    fn rhs(&self, t: f64, y: &[f64; N], dy: &mut [f64; N], dz: &mut [f64; NE]) {
        self.0.rhs(t, y, dy, dz);
    }
}

#[test]
fn closed_form_13_equals_the_iterated_recurrence() -> Result<(), Error> {
    // Run the model's scheme for n = 25 steps of a lift, collect Phi^(1)_j = h^2 phi''_j
    // (eq. 10) and phi_j, and evaluate (13) from phi_0, phi_1 and the Phi's.
    let mut d = Dynamics::new(&params(), true);
    d.valve = Valve::constant(1.0);
    let phi0 = 0.0;
    let y0 = [phi0, 0.0, d.holding_pressure(phi0), 10.5e6];
    let h = 1e-3;
    let n = 25;
    let mut phis = Vec::new();
    let mut big = Vec::new();
    let limits = DivergenceLimits {
        max_abs: [4.0, 20.0, 1e9, 1e9],
    };
    let mut st = SolverStats::default();
    let sys = Model(d);
    let spec = SolveSpec {
        sys: &sys,
        t0: 0.0,
        y0,
        z0: [0.0; NE],
        event: None,
        stats: &mut st,
        sink: &mut |s| {
            phis.push(s.y0[0]);
            big.push(h * h * s.f0[1]);
        },
    };
    paper_scheme(spec, h, n, &limits)?;
    let phi1 = y0[0] + h * y0[1];
    let iterated = phi_recurrence(phi0, phi1, &big, n - 1);
    for i in 2..n {
        let closed = phi_closed_form(phi0, phi1, &big, i);
        assert!(
            (closed - phis[i]).abs() < 1e-12,
            "i {i}: {closed} vs scheme {}",
            phis[i]
        );
        assert!((closed - iterated[i]).abs() < 1e-12);
    }
    // The boom accelerates: the comparison is not between constants.
    assert!(phis[n - 1] > phi0 && big[n - 1] > 0.0);
    Ok(())
}

#[test]
fn fig5_data_has_both_pressures() -> Result<(), Error> {
    let lift = Scenario::paper_lift()?;
    let on = run(&params(), &lift, true, SolverChoice::default())?;
    let off = run(&params(), &lift, false, SolverChoice::default())?;
    let f5 = hydrobench_model::figures::figure5(&off.trace, &on.trace);
    assert_eq!(f5.len(), on.trace.len());
    let with = f5.column("p_with_mpa").expect("with");
    assert_eq!(with, on.trace.column(P_PISTON_MPA).expect("p"));
    let f3 = hydrobench_model::figures::figure3(&params(), 0.0, 0.6, 61);
    // sin(beta) at phi = 0 with l = 1, b1 = 0.7, gamma = 80 deg:
    // 0.7 sin 80 / sqrt(1.49 - 1.4 cos 80) = 0.689370 / 1.116666 = 0.617347.
    assert!((f3[0].1 - 0.617347).abs() < 1e-5, "{}", f3[0].1);
    assert!(f3[60].1 < f3[0].1, "sin(beta) falls over the lift (Fig. 3)");
    Ok(())
}

#[test]
fn accumulator_stops_discharging_at_its_precharge() -> Result<(), Error> {
    // A light load (100 kg) holds at a few MPa, below the accumulator: it discharges into the
    // line until it is empty at P0 = 8 MPa and no further (gas law valid for P_A >= P0).
    let mut lift = Scenario::paper_lift()?;
    lift.loads_kg = vec![100.0];
    lift.p_accumulator_start_mpa = 8.5;
    let r = run(&params(), &lift, true, SolverChoice::default())?;
    let pa = r.trace.column(trace::P_ACCUMULATOR_MPA).expect("P_A");
    let min = pa.iter().cloned().fold(f64::MAX, f64::min);
    let p0_mpa = params().p0 / 1e6;
    assert!(
        min >= p0_mpa - 1e-3,
        "P_A fell to {min} MPa below P0 = {p0_mpa}"
    );
    assert!(
        min < p0_mpa + 0.15,
        "the accumulator emptied: min P_A {min}"
    );
    assert!(r.summary.lift_energies.accumulator_kj > 0.0);
    Ok(())
}

#[test]
fn relief_valve_limits_the_peak() -> Result<(), Error> {
    // Without the accumulator the paper-lift peak is 18 MPa; a 14 MPa relief setting caps it
    // (full pump flow passes at 14 MPa + 0.8 MPa with k_relief = 1e-9 m^3/(s Pa)).
    let mut p = params();
    p.set("p_relief", 1.4e7)?;
    let r = run(&p, &Scenario::paper_lift()?, false, SolverChoice::default())?;
    assert!(
        r.summary.peak_pressure_mpa < 14.9,
        "{}",
        r.summary.peak_pressure_mpa
    );
    assert!(r.summary.energies.relief_kj > 0.0);
    assert!(r.summary.max_balance_residual < 1e-4);
    Ok(())
}

#[test]
fn scenario_errors_name_the_field() -> Result<(), Error> {
    let mut text =
        hydrobench_model::scenario::BENCH_SERIES_TOML.replace("cycles = 11", "cycles = 12");
    let err = Scenario::from_toml_str(&text).expect_err("12 cycles, 11 loads");
    assert!(err.to_string().contains("\"loads_kg\""), "{err}");
    text = hydrobench_model::scenario::PAPER_LIFT_TOML.replace("ramp_s = 0.28", "ramp_s = -1.0");
    let err = Scenario::from_toml_str(&text).expect_err("negative ramp");
    assert!(err.to_string().contains("\"ramp_s\""), "{err}");
    // (A lift beyond the cylinder's stroke: tests/end_stops.rs.)
    // An accumulator started below its precharge is not physical.
    let mut lift = Scenario::paper_lift()?;
    lift.p_accumulator_start_mpa = 5.0;
    let err = run(&params(), &lift, true, SolverChoice::default()).expect_err("below P0");
    assert!(err.to_string().contains("p_accumulator_start_mpa"), "{err}");
    Ok(())
}
