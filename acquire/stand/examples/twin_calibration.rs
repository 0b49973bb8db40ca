//! The figures the stand twin is calibrated on (docs/twin.md): the bench series without and
//! with the accumulator on the twin, per-cycle peak of the piston-side pressure as the
//! transducer sees it, their Excel statistics (Table 1's: mean, SD, skewness, kurtosis),
//! and the log decrement of the ringing after each lift's stop.
//!
//! `cargo run --release -p hydrobench-acquire --example twin_calibration -- [TWIN.toml] [CONDITION] [SEED]`

use hydrobench_model::bench::log_decrement;
use hydrobench_model::params::Params;
use hydrobench_model::scenario::Scenario;
use hydrobench_model::trace;
use hydrobench_stand::twin::{self, Condition, TwinParams};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let tw = match args.first() {
        Some(p) if p != "-" => TwinParams::load(std::path::Path::new(p))?,
        _ => TwinParams::lv184a10_stand()?,
    };
    let condition: Condition = args.get(1).map_or(Ok(Condition::Healthy), |c| c.parse())?;
    let seed: u64 = args.get(2).map_or(Ok(1), |s| s.parse())?;
    let mut params = Params::lv184a10()?;
    let mut scenario = if std::env::var("HB_PAPER_LIFT").is_ok() {
        Scenario::paper_lift()?
    } else {
        Scenario::bench_series()?
    };
    // Calibration trials: HB_SET="V0=0.02,P0=8.8e6" (design data), HB_SCENARIO="ramp_s=0.4".
    for kv in std::env::var("HB_SET")
        .unwrap_or_default()
        .split(',')
        .filter(|s| !s.is_empty())
    {
        let (k, v) = kv.split_once('=').ok_or("HB_SET: key=value")?;
        let v: f64 = v.parse()?;
        params.widen_bounds(k, v)?;
        params.set(k, v)?;
    }
    for kv in std::env::var("HB_SCENARIO")
        .unwrap_or_default()
        .split(',')
        .filter(|s| !s.is_empty())
    {
        let (k, v) = kv.split_once('=').ok_or("HB_SCENARIO: key=value")?;
        let v: f64 = v.parse()?;
        match k {
            "ramp_s" => scenario.ramp_s = v,
            "dwell_s" => scenario.dwell_s = v,
            "p_accumulator_start_mpa" => scenario.p_accumulator_start_mpa = v,
            "valve_lift_pct" => scenario.valve_lift_pct = v,
            "valve_lower_pct" => scenario.valve_lower_pct = v,
            "phi_top_rad" => scenario.phi_top_rad = v,
            "phi_bottom_rad" => scenario.phi_bottom_rad = v,
            "load_scale" => scenario.loads_kg.iter_mut().for_each(|m| *m *= v),
            _ => return Err(format!("HB_SCENARIO: unknown {k}").into()),
        }
    }
    for accumulator in [false, true] {
        let started = std::time::Instant::now();
        let run = twin::run(
            &params,
            &tw,
            &condition,
            &scenario,
            accumulator,
            seed + u64::from(accumulator),
        )?;
        let t = run.trace.t_s();
        let p = run.trace.column(trace::P_PISTON_MPA).ok_or("p")?;
        let cyc = run.trace.column(trace::CYCLE).ok_or("cycle")?;
        let u = run.trace.column(trace::VALVE_PCT).ok_or("valve")?;
        if let Ok(path) = std::env::var("HB_DUMP") {
            let mut out = String::from("t,p,pa,pp,u,phi\n");
            let (pa, pp, phi) = (
                run.trace.column(trace::P_ACCUMULATOR_MPA).ok_or("pa")?,
                run.trace.column(trace::P_PUMP_MPA).ok_or("pp")?,
                run.trace.column(trace::PHI_RAD).ok_or("phi")?,
            );
            for i in 0..t.len() {
                out += &format!(
                    "{},{},{},{},{},{}\n",
                    t[i], p[i], pa[i], pp[i], u[i], phi[i]
                );
            }
            std::fs::write(format!("{path}-{}.csv", u8::from(accumulator)), out)?;
        }
        let mut peaks = Vec::new();
        let mut decs = Vec::new();
        let pa = run.trace.column(trace::P_ACCUMULATOR_MPA).ok_or("pa")?;
        let mut pa_lift = Vec::new();
        let mut p_lift = Vec::new();
        for c in 1..=run.cycles.len() {
            let rows: Vec<usize> = (0..t.len()).filter(|&i| cyc[i] == c as f64).collect();
            let peak = rows.iter().map(|&i| p[i]).fold(f64::NEG_INFINITY, f64::max);
            peaks.push(peak);
            if let Some(&i) = rows.iter().find(|&&i| u[i] > 0.0) {
                pa_lift.push(pa[i]);
                p_lift.push(p[i]);
                let ip = rows
                    .iter()
                    .copied()
                    .max_by(|&a, &b| p[a].total_cmp(&p[b]))
                    .unwrap_or(i);
                let stop = rows
                    .iter()
                    .rev()
                    .find(|&&k| u[k] > 0.0)
                    .copied()
                    .unwrap_or(i);
                let start_peak = p[i..i + 1500]
                    .iter()
                    .copied()
                    .fold(f64::NEG_INFINITY, f64::max);
                let stop_peak = p[stop - 600..(stop + 2000).min(p.len())]
                    .iter()
                    .copied()
                    .fold(f64::NEG_INFINITY, f64::max);
                if c <= 4 {
                    println!(
                        "    cycle {c}: peak at lift+{:.2} s, stop at lift+{:.2} s; start peak {start_peak:.2}, stop peak {stop_peak:.2}",
                        t[ip] - t[i],
                        t[stop] - t[i]
                    );
                }
            }
            // The stop: the last row of the cycle with the valve open to lift, then 2 s.
            if let Some(&stop) = rows.iter().rev().find(|&&i| u[i] > 0.0) {
                let end = (stop + 2000).min(t.len());
                decs.push(log_decrement(&p[stop..end], 0.1).unwrap_or(f64::NAN));
            }
        }
        let (m, sd, sk, ku) = excel(&peaks);
        println!(
            "accumulator {}: {:.1} s, T_oil {:.1} -> {:.1} degC, steps {}",
            if accumulator { "on " } else { "off" },
            started.elapsed().as_secs_f64(),
            run.t_oil_c.0,
            run.t_oil_c.1,
            run.stats.steps
        );
        println!(
            "  peaks MPa: {}",
            peaks
                .iter()
                .map(|x| format!("{x:.2}"))
                .collect::<Vec<_>>()
                .join(" ")
        );
        println!("  mean {m:.3}  SD {sd:.3}  skew {sk:.2}  kurt {ku:.2}");
        println!(
            "  log decrement: {}",
            decs.iter()
                .map(|x| format!("{x:.2}"))
                .collect::<Vec<_>>()
                .join(" ")
        );
        println!(
            "  at lift start: P_A {}  p {}",
            pa_lift
                .iter()
                .map(|x| format!("{x:.2}"))
                .collect::<Vec<_>>()
                .join(" "),
            p_lift
                .iter()
                .map(|x| format!("{x:.2}"))
                .collect::<Vec<_>>()
                .join(" ")
        );
        println!(
            "  ramps s: {}",
            run.cycles
                .iter()
                .map(|c| format!("{:.2}", c.lift_ramp_s))
                .collect::<Vec<_>>()
                .join(" ")
        );
    }
    Ok(())
}

/// Excel's AVERAGE, STDEV, SKEW, KURT.
fn excel(x: &[f64]) -> (f64, f64, f64, f64) {
    let n = x.len() as f64;
    let m = x.iter().sum::<f64>() / n;
    let sd = (x.iter().map(|v| (v - m).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
    let z3: f64 = x.iter().map(|v| ((v - m) / sd).powi(3)).sum();
    let z4: f64 = x.iter().map(|v| ((v - m) / sd).powi(4)).sum();
    let sk = n / ((n - 1.0) * (n - 2.0)) * z3;
    let ku = n * (n + 1.0) / ((n - 1.0) * (n - 2.0) * (n - 3.0)) * z4
        - 3.0 * (n - 1.0).powi(2) / ((n - 2.0) * (n - 3.0));
    (m, sd, sk, ku)
}
