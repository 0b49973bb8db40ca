//! One contender of the benchmark's model workload (bench/workloads/model_solve.py): solves
//! a case `--repeats` times in-process and writes the time of one solve (CPU time, the mean
//! over the repeats; the wall-clock median beside it) and the answers (peak pressure, final
//! state, the trace's phi and p) as JSON.
//!
//! ```text
//! cargo run -p hydrobench-model --release --example bench_model -- \
//!     --case paper-lift --solver rosenbrock --rtol 1e-6 --output states --repeats 50 \
//!     --out lift.json
//! ```
//!
//! Cases: `paper-lift` (the paper's calculated case, data/scenarios/paper-lift.toml, with the
//! accumulator) and `bench-cycle` (the first cycle of data/scenarios/bench-series.toml:
//! lower with the 560 kg load, lift, with the accumulator). Solvers: `rosenbrock --rtol R`
//! (adaptive) or `paper --step H` (the paper's scheme at step H [s]). The timed work is
//! [`run_with`]: integration plus the trace on the scenario's 2 ms output grid,
//! either every column as `hydrobench simulate` writes it (`--output full`, the default:
//! states, flows, valve command, cumulative and stored energies at every sample), the four
//! states only (`--output states`, the energy integrals still carried for the summary) or
//! the four states and nothing else (`--output states-without-energies`: what scipy's
//! `solve_ivp(t_eval=...)` computes, so the comparison with bench/peers/model_scipy.py is
//! the same work).

use std::error::Error;
use std::fmt::Write as _;
use std::process::ExitCode;
use std::time::Instant;

use hydrobench_model::params::Params;
use hydrobench_model::scenario::{Output, Run, RunOptions, Scenario, SolverChoice, run_with};
use hydrobench_model::trace::{OMEGA_RAD_S, P_ACCUMULATOR_MPA, P_PISTON_MPA, PHI_RAD};

const USAGE: &str = "usage: bench_model --case paper-lift|bench-cycle \
                     --solver rosenbrock|paper [--rtol R] [--step H] [--output full|states|states-without-energies] \
                     [--repeats N] --out FILE";

struct Args {
    case: String,
    solver: SolverChoice,
    output: Output,
    repeats: usize,
    out: std::path::PathBuf,
}

fn parse_args() -> Result<Args, String> {
    let mut case = None;
    let mut solver = None;
    let mut rtol = 1e-6;
    let mut step = None;
    let mut repeats = 1usize;
    let mut output = Output::Full;
    let mut out = None;
    let mut it = std::env::args().skip(1);
    while let Some(flag) = it.next() {
        let mut value = || it.next().ok_or(format!("{flag} needs a value\n{USAGE}"));
        let number = |v: String| -> Result<f64, String> {
            v.parse::<f64>()
                .map_err(|e| format!("{flag}: '{v}' is not a number ({e})"))
        };
        match flag.as_str() {
            "--case" => case = Some(value()?),
            "--solver" => solver = Some(value()?),
            "--rtol" => rtol = number(value()?)?,
            "--step" => step = Some(number(value()?)?),
            "--repeats" => {
                let v = value()?;
                repeats = v
                    .parse()
                    .map_err(|e| format!("--repeats: '{v}' is not a count ({e})"))?;
            }
            "--output" => {
                output = match value()?.as_str() {
                    "full" => Output::Full,
                    "states" => Output::States,
                    "states-without-energies" => Output::StatesWithoutEnergies,
                    other => {
                        return Err(format!(
                            "--output: '{other}' is not full, states or states-without-energies"
                        ));
                    }
                }
            }
            "--out" => out = Some(std::path::PathBuf::from(value()?)),
            other => return Err(format!("unknown argument '{other}'\n{USAGE}")),
        }
    }
    let solver = match solver.as_deref() {
        Some("rosenbrock") => SolverChoice::Adaptive { rtol },
        Some("paper") => SolverChoice::Paper {
            h: step.ok_or("--solver paper needs --step")?,
        },
        Some(other) => return Err(format!("unknown solver '{other}'\n{USAGE}")),
        None => return Err(format!("--solver is required\n{USAGE}")),
    };
    Ok(Args {
        case: case.ok_or(format!("--case is required\n{USAGE}"))?,
        solver,
        output,
        repeats: repeats.max(1),
        out: out.ok_or(format!("--out is required\n{USAGE}"))?,
    })
}

/// The scenario of a case name.
fn scenario(case: &str) -> Result<Scenario, Box<dyn Error>> {
    match case {
        "paper-lift" => Ok(Scenario::paper_lift()?),
        "bench-cycle" => {
            let mut s = Scenario::bench_series()?;
            s.cycles = 1;
            s.loads_kg.truncate(1);
            Ok(s)
        }
        other => Err(format!("unknown case '{other}' (paper-lift, bench-cycle)").into()),
    }
}

fn json_numbers(values: &[f64]) -> String {
    let mut s = String::with_capacity(values.len() * 20);
    s.push('[');
    for (i, v) in values.iter().enumerate() {
        if i > 0 {
            s.push(',');
        }
        if v.is_finite() {
            let _ = write!(s, "{v:e}");
        } else {
            s.push_str("null");
        }
    }
    s.push(']');
    s
}

/// The CPU time this thread has run [s]: the first field of /proc/thread-self/schedstat
/// (Linux, nanoseconds; the kernel updates it at scheduler ticks and switches, so it resolves
/// a loop of many solves, not one 0.3 ms solve). None where it cannot be read.
fn thread_cpu_s() -> Option<f64> {
    let text = std::fs::read_to_string("/proc/thread-self/schedstat").ok()?;
    let ns: u64 = text.split_whitespace().next()?.parse().ok()?;
    Some(ns as f64 * 1e-9)
}

fn column<'a>(r: &'a Run, name: &str) -> Result<&'a [f64], Box<dyn Error>> {
    r.trace
        .column(name)
        .ok_or_else(|| format!("trace has no column {name}").into())
}

fn main() -> ExitCode {
    match bench() {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("bench_model: {e}");
            ExitCode::FAILURE
        }
    }
}

fn bench() -> Result<(), Box<dyn Error>> {
    let args = parse_args()?;
    let params = Params::lv184a10()?;
    let scenario = scenario(&args.case)?;
    let mut times = Vec::with_capacity(args.repeats);
    let mut last = None;
    let cpu_start = thread_cpu_s();
    for _ in 0..args.repeats {
        let started = Instant::now();
        let r = run_with(
            &params,
            &scenario,
            &RunOptions::new(true)
                .solver(args.solver)
                .output(args.output),
        )?;
        times.push(started.elapsed().as_secs_f64());
        last = Some(r);
    }
    let cpu = cpu_start
        .zip(thread_cpu_s())
        .map(|(a, b)| (b - a) / args.repeats as f64);
    let r = last.ok_or("no run")?;
    times.sort_by(f64::total_cmp);
    let median_wall = times[times.len() / 2];
    // The reported time: CPU time per solve (the mean over the repeats), as the scipy peer
    // reports its CPU time; on this shared machine a wall clock also counts the other
    // programs' turns. The wall-clock median beside it.
    let (median, timing) = match cpu {
        Some(c) => (
            c,
            "thread CPU time, mean over the repeats (/proc/thread-self/schedstat)",
        ),
        None => (median_wall, "wall time, median over the repeats"),
    };
    let t = r.trace.t_s();
    let phi = column(&r, PHI_RAD)?;
    let p = column(&r, P_PISTON_MPA)?;
    let pa = column(&r, P_ACCUMULATOR_MPA)?;
    let omega = column(&r, OMEGA_RAD_S)?;
    let n = t.len();
    if n == 0 {
        return Err("empty trace".into());
    }
    let (i_peak, peak) = p
        .iter()
        .copied()
        .enumerate()
        .fold((0, f64::NEG_INFINITY), |a, b| if b.1 > a.1 { b } else { a });
    let (solver, setting) = match args.solver {
        SolverChoice::Adaptive { rtol } => ("rosenbrock", format!("\"rtol\": {rtol:e}")),
        SolverChoice::Paper { h } => ("paper", format!("\"step_s\": {h:e}")),
    };
    let s = &r.summary.stats;
    let output = match args.output {
        Output::Full => "full",
        Output::States => "states",
        Output::StatesWithoutEnergies => "states-without-energies",
    };
    let json = format!(
        "{{\"case\": \"{case}\", \"solver\": \"{solver}\", {setting}, \"output\": \"{output}\", \
         \"columns\": {columns}, \"seconds\": {median:e}, \"timing\": \"{timing}\", \
         \"seconds_wall\": {median_wall:e}, \
         \"repeats\": {repeats}, \"seconds_min\": {min:e}, \
         \"peak_pressure_mpa\": {peak:e}, \"peak_time_s\": {tpeak:e}, \
         \"peak_pressure_steps_mpa\": {peak_steps:e}, \
         \"final\": {{\"t_s\": {tf:e}, \"phi_rad\": {phif:e}, \"omega_rad_s\": {omf:e}, \
         \"p_mpa\": {pf:e}, \"pa_mpa\": {paf:e}}}, \
         \"steps\": {steps}, \"rejected\": {rejected}, \"rhs_evals\": {evals}, \
         \"jacobians\": {jac}, \"jacobian\": \"closed form\", \
         \"grid\": {{\"t_s\": {gt}, \"phi_rad\": {gphi}, \"p_mpa\": {gp}, \"pa_mpa\": {gpa}}}}}\n",
        case = args.case,
        repeats = args.repeats,
        columns = r.trace.columns().count(),
        min = times[0],
        tpeak = t[i_peak],
        peak_steps = r.summary.peak_pressure_mpa,
        tf = t[n - 1],
        phif = phi[n - 1],
        omf = omega[n - 1],
        pf = p[n - 1],
        paf = pa[n - 1],
        steps = s.steps,
        rejected = s.rejected,
        evals = s.rhs_evals,
        jac = s.jacobians,
        gt = json_numbers(t),
        gphi = json_numbers(phi),
        gp = json_numbers(p),
        gpa = json_numbers(pa),
    );
    std::fs::write(&args.out, json).map_err(|e| format!("writing {}: {e}", args.out.display()))?;
    eprintln!(
        "{} {solver} ({output} trace): {:.3} ms CPU ({:.3} ms wall median) per solve over {} \
         solves, peak {peak:.6} MPa, {} steps",
        args.case,
        median * 1e3,
        median_wall * 1e3,
        args.repeats,
        s.steps
    );
    Ok(())
}
