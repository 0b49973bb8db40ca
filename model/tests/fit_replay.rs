//! Input-driven simulation (`scenario::simulate_inputs_at`) replays a bench cycle from its
//! own state and valve command: the reference is the scenario runner, which drives the same
//! equations through events and ramps instead of a recorded command.

use hydrobench_model::params::Params;
use hydrobench_model::scenario::{
    self, InitialState, Load, RunOptions, Scenario, SolverChoice, simulate_inputs_at,
    valve_breakpoints,
};
use hydrobench_model::system::Dynamics;
use hydrobench_model::trace::{OMEGA_RAD_S, P_ACCUMULATOR_MPA, P_PISTON_MPA, PHI_RAD, VALVE_PCT};

#[test]
fn replayed_cycle_matches_the_scenario_run() -> Result<(), hydrobench_model::Error> {
    let params = Params::lv184a10()?;
    let bench = Scenario::bench_series()?;
    let run = scenario::run(&params, &bench, true, SolverChoice::default())?;
    let t = run.trace.t_s();
    let col = |n| run.trace.column(n).expect("column");
    let (p, pa, phi, valve) = (
        col(P_PISTON_MPA),
        col(P_ACCUMULATOR_MPA),
        col(PHI_RAD),
        col(VALVE_PCT),
    );
    // Cycle 3: from 0.5 s into its first dwell (after the load exchange) to cycle 4.
    let (c3, c4) = (&run.summary.cycles[2], &run.summary.cycles[3]);
    let i0 = t
        .iter()
        .position(|&x| x >= c3.t_start_s + 0.5)
        .expect("start");
    let i1 = t.iter().position(|&x| x >= c4.t_start_s).expect("end");
    let initial = InitialState {
        t_s: t[i0],
        phi_rad: phi[i0],
        omega_rad_s: col(OMEGA_RAD_S)[i0],
        p_pa: p[i0] * 1e6,
        p_accumulator_pa: pa[i0] * 1e6,
        load: Load::Mass(c3.load_kg),
    };
    let v: Vec<(f64, f64)> = (i0..i1).map(|i| (t[i], valve[i] / 100.0)).collect();
    let replay = simulate_inputs_at(&params, &initial, &v, &t[i0..i1], &RunOptions::new(true))?;
    assert_eq!(replay.trace.t_s(), &t[i0..i1], "sampled at the given times");
    let rp = replay.trace.column(P_PISTON_MPA).expect("p");
    let rpa = replay.trace.column(P_ACCUMULATOR_MPA).expect("pa");
    let worst_p = (i0..i1)
        .map(|i| (rp[i - i0] - p[i]).abs())
        .fold(0.0, f64::max);
    let worst_pa = (i0..i1)
        .map(|i| (rpa[i - i0] - pa[i]).abs())
        .fold(0.0, f64::max);
    // Both solve the same ODE to rtol 1e-6: agreement far below the 0.001 MPa resolution.
    assert!(worst_p < 2e-3, "piston {worst_p} MPa");
    assert!(worst_pa < 2e-3, "accumulator {worst_pa} MPa");
    Ok(())
}

#[test]
fn valve_breakpoints_keep_only_the_corners() {
    // 0 for 1 s, ramp to 1 over 0.3 s, hold 1 s, sampled every 10 ms: corners at
    // t = 1.0, 1.3 (and the two ends), nothing else.
    let v: Vec<(f64, f64)> = (0..=230)
        .map(|k| {
            let t = k as f64 * 0.01;
            (t, ((t - 1.0) / 0.3).clamp(0.0, 1.0))
        })
        .collect();
    let c = valve_breakpoints(&v, 1e-4);
    let times: Vec<String> = c.iter().map(|(t, _)| format!("{t:.2}")).collect();
    assert_eq!(times, ["0.00", "1.00", "1.30", "2.30"], "{c:?}");
}

#[test]
fn holding_pressure_gives_back_the_load() -> Result<(), hydrobench_model::Error> {
    let params = Params::lv184a10()?;
    let mut d = Dynamics::new(&params, true);
    d.set_load_mass(585.0);
    let p = d.holding_pressure(0.6);
    let m = scenario::load_mass_for_holding(&params, 0.6, p)?;
    assert!((m - 585.0).abs() < 1e-9, "{m}");
    // 1 MPa cannot hold even the empty boom and stick.
    let err = scenario::load_mass_for_holding(&params, 0.6, 1e6).expect_err("too low");
    assert!(err.to_string().contains("holds no load"), "{err}");
    Ok(())
}
