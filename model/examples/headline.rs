//! Prints the headline figures of the default parameters (calibration aid):
//! `cargo run -p hydrobench-model --release --example headline`.

use hydrobench_model::params::Params;
use hydrobench_model::scenario::{Scenario, SolverChoice, run};

fn main() -> Result<(), hydrobench_model::Error> {
    let mut params = Params::lv184a10()?;
    let mut lift = Scenario::paper_lift()?;
    let mut bench = Scenario::bench_series()?;
    // Overrides for calibration: KEY=VALUE (parameter keys) or lift.ramp_s=, bench.ramp_s=,
    // lift.pa=, bench.pa= (MPa).
    for arg in std::env::args().skip(1) {
        let Some((k, v)) = arg.split_once('=') else {
            continue;
        };
        let v: f64 = v.parse().unwrap_or(f64::NAN);
        match k {
            "lift.ramp_s" => lift.ramp_s = v,
            "bench.ramp_s" => bench.ramp_s = v,
            "lift.pa" => lift.p_accumulator_start_mpa = v,
            "bench.pa" => bench.p_accumulator_start_mpa = v,
            _ => params.set(k, v)?,
        }
    }
    let on = run(&params, &lift, true, SolverChoice::default())?;
    let off = run(&params, &lift, false, SolverChoice::default())?;
    println!(
        "paper-lift: peak off {:.3} MPa at {:.3} s, on {:.3} MPa at {:.3} s, ratio {:.4}; lift time off {:.2} s on {:.2} s; steps {} rejected {} wall {:.2} ms; balance {:e}",
        off.summary.peak_pressure_mpa,
        off.summary.peak_time_s,
        on.summary.peak_pressure_mpa,
        on.summary.peak_time_s,
        off.summary.peak_pressure_mpa / on.summary.peak_pressure_mpa,
        off.summary.mean_lift_time_s,
        on.summary.mean_lift_time_s,
        on.summary.stats.steps,
        on.summary.stats.rejected,
        on.summary.stats.wall_time_s * 1e3,
        on.summary.max_balance_residual
    );
    for acc in [false, true] {
        let r = run(&params, &bench, acc, SolverChoice::default())?;
        println!(
            "bench acc={acc}: share {:.4}, balance {:e}, steps {}, t_end {:.1}",
            r.summary.accumulator_energy_share,
            r.summary.max_balance_residual,
            r.summary.stats.steps,
            r.trace.t_s().last().copied().unwrap_or(0.0)
        );
        for c in &r.summary.cycles {
            println!(
                "  cycle {:2} load {:.0} peak {:.3} lift-peak {:.3} lift {:.2} s P_A {:.2} acc {:.2} kJ cyl {:.2} kJ recup {:.2} kJ",
                c.cycle,
                c.load_kg,
                c.peak_pressure_mpa,
                c.peak_lift_mpa,
                c.lift_time_s,
                c.p_accumulator_lift_start_mpa,
                c.lift.accumulator_kj,
                c.lift.cylinder_kj,
                c.cycle_energies.recuperated_kj
            );
        }
    }
    Ok(())
}
