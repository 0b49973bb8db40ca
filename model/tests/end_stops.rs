//! The cylinder's end stops: a valve held open past the top of the stroke leaves the boom
//! resting on the stop with the line at the relief pressure, in both solvers, and the
//! contact's work stays in the energy balance.

use hydrobench_model::Error;
use hydrobench_model::params::Params;
use hydrobench_model::physics::{moment_arm, piston_area, stroke_angles};
use hydrobench_model::scenario::{
    InitialState, Load, RunOptions, Scenario, SolverChoice, run, simulate_inputs,
};
use hydrobench_model::system::{Dynamics, STOP_STIFFNESS_RATIO};
use hydrobench_model::trace::{P_PISTON_MPA, PHI_RAD};

fn params() -> Params {
    Params::lv184a10().expect("default parameters")
}

/// A lift from phi = 0.9 rad with the valve fully open for 4 s, then closed for 2 s: the
/// boom reaches the end of the stroke (phi_max ~ 1.04 rad) after about a second.
fn lift_into_the_stop(solver: SolverChoice, accumulator: bool) -> Result<(f64, f64), Error> {
    let p = params();
    let initial = InitialState {
        t_s: 0.0,
        phi_rad: 0.9,
        omega_rad_s: 0.0,
        p_pa: 6.0e6,
        p_accumulator_pa: 9.0e6,
        load: Load::Mass(500.0),
    };
    let valve = [(0.0, 0.0), (0.2, 1.0), (4.2, 1.0), (4.4, 0.0)];
    let r = simulate_inputs(
        &p,
        &initial,
        &valve,
        6.0,
        &RunOptions::new(accumulator).solver(solver),
    )?;
    let t = r.trace.t_s();
    let phi = r.trace.column(PHI_RAD).expect("phi");
    let pl = r.trace.column(P_PISTON_MPA).expect("p");
    // At 4.1 s: on the stop for ~3 s, valve still open.
    let i = t.iter().position(|&x| x >= 4.1).expect("t = 4.1 s");
    Ok((phi[i], pl[i]))
}

#[test]
fn a_valve_held_open_leaves_the_boom_on_its_stop_at_the_relief_pressure() -> Result<(), Error> {
    let p = params();
    let (_, phi_max) = stroke_angles(p.l, p.b1, p.gamma, p.s_min, p.s_max);
    let mut d = Dynamics::new(&p, false);
    d.set_load_mass(500.0);
    // Statics on the stop (eq. 1 line 1 with phi'' = phi' = 0 and the contact k delta):
    // k delta = A r p - M_g cos(phi - alpha), with k = 10 (A r)^2 E / V at phi_max.
    let ar = piston_area(p.d_c) * moment_arm(p.l, p.b1, p.gamma, phi_max);
    let k = STOP_STIFFNESS_RATIO * ar * ar * p.e_red / p.v_sum;
    assert!((k - d.end_stops().stiffness[1]).abs() < 1e-9 * k);
    for solver in [SolverChoice::default(), SolverChoice::Paper { h: 1e-4 }] {
        let (phi, p_mpa) = lift_into_the_stop(solver, false)?;
        // The pump's flow goes over the relief valve: the line sits at p_relief plus the
        // relief valve's pressure drop for the pump flow (k_relief, relief_band).
        assert!(
            p_mpa > p.p_relief / 1e6 && p_mpa < p.p_relief / 1e6 + 1.0,
            "{solver:?}: {p_mpa} MPa on the stop"
        );
        let delta = (ar * p_mpa * 1e6 - d.gravity_moment() * (phi_max - p.alpha).cos()) / k;
        println!(
            "{solver:?}: phi {phi:.6} rad, stop {phi_max:.6}, statics {:.6}, p {p_mpa:.3} MPa",
            phi_max + delta
        );
        // Rod travel past the stop: about a millimetre, as the statics say.
        let rod_m = (phi - phi_max) * moment_arm(p.l, p.b1, p.gamma, phi_max);
        assert!(
            rod_m > 0.0 && rod_m < 2e-3,
            "{solver:?}: {rod_m} m past the stop"
        );
        assert!(
            (phi - (phi_max + delta)).abs() < 0.02 * delta,
            "{solver:?}: phi {phi} vs statics {}",
            phi_max + delta
        );
    }
    // With the accumulator too (its branch feeds the line while the spool is open).
    let (phi, _) = lift_into_the_stop(SolverChoice::default(), true)?;
    assert!(phi > phi_max && phi < phi_max + 0.01, "{phi}");
    Ok(())
}

#[test]
fn a_lift_beyond_the_stroke_rests_on_the_stop_and_keeps_the_energy_balance() -> Result<(), Error> {
    let p = params();
    let (_, phi_max) = stroke_angles(p.l, p.b1, p.gamma, p.s_min, p.s_max);
    // A target above the end stop is never reached: the boom rests on the stop and the
    // move ends with the scenario's error, at the stop, not past the stroke.
    let mut lift = Scenario::paper_lift()?;
    lift.phi_top_rad = 1.2;
    let err = run(&p, &lift, false, SolverChoice::default()).expect_err("target beyond the stop");
    let Error::TargetNotReached { phi_rad, .. } = err else {
        panic!("expected the target not reached, got {err}");
    };
    assert!(phi_rad > phi_max && phi_rad < phi_max + 0.01, "{phi_rad}");
    // A target just below the stop with a fast valve: the boom overshoots into the stop and
    // the balance of the energy integrals (stored + lost = delivered) still closes.
    lift = Scenario::paper_lift()?;
    lift.phi_top_rad = phi_max - 0.002;
    let r = run(&p, &lift, false, SolverChoice::default())?;
    let phi = r.trace.column(PHI_RAD).expect("phi");
    let top = phi.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    println!(
        "top {top:.6} rad, stop {phi_max:.6}, balance {:.2e}",
        r.summary.max_balance_residual
    );
    assert!(
        top > phi_max,
        "the lift should reach the stop: {top} vs {phi_max}"
    );
    assert!(r.summary.max_balance_residual < 1e-4);
    Ok(())
}
