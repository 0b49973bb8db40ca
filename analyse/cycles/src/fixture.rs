//! The synthetic bench run the cycle tests share.

use hydrobench_model::trace::{P_ACCUMULATOR_MPA, P_PISTON_MPA, PHI_RAD, Trace, VALVE_PCT};

use crate::{Cycle, CycleOptions, EnergyParams, Result, cycles, segment};

const DT: f64 = 0.001;

/// A synthetic bench run: `n` cycles of (lower 2 s, hold 1 s, lift 3 s, hold 3 s) at 1 kHz.
/// Lift: p = 10 MPa plus a 2 MPa start spike over 0.2 s; after the stop,
/// p = 8 + 1.5 exp(-delta t/T) cos(2 pi t/T), T = 0.25 s; hold at 8 MPa before.
/// phi falls 0.5 rad while lowering and rises 0.5 rad while lifting; valve -100/+100.
pub(crate) fn bench_trace(n: usize, delta: f64, with_valve: bool) -> Trace {
    let period = 9.0;
    let rows = (n as f64 * period / DT) as usize + 1000;
    let t: Vec<f64> = (0..rows).map(|i| i as f64 * DT).collect();
    let (mut phi, mut p, mut pa, mut valve) = (vec![], vec![], vec![], vec![]);
    for &ti in &t {
        let k = (ti / period).floor();
        let c = ti - k * period;
        let (f, pp, v, a) = if k as usize >= n {
            (0.5, 8.0, 0.0, 10.0)
        } else if c < 2.0 {
            (0.5 - 0.25 * c, 3.0, -100.0, 10.0 + c)
        } else if c < 3.0 {
            (0.0, 8.0, 0.0, 12.0)
        } else if c < 6.0 {
            let s = c - 3.0;
            let spike = if s < 0.2 {
                2.0 * (s / 0.2 * std::f64::consts::PI).sin()
            } else {
                0.0
            };
            (s / 6.0, 10.0 + spike, 100.0, 12.0 - 2.0 * s / 3.0)
        } else {
            let s = c - 6.0;
            let osc =
                1.5 * (-delta * s / 0.25).exp() * (2.0 * std::f64::consts::PI * s / 0.25).cos();
            (0.5, 8.0 + osc, 0.0, 10.0)
        };
        phi.push(f);
        p.push(pp);
        valve.push(v);
        pa.push(a);
    }
    let mut tr = Trace::new(t);
    tr.set_column(PHI_RAD, phi);
    tr.set_column(P_PISTON_MPA, p);
    tr.set_column(P_ACCUMULATOR_MPA, pa);
    if with_valve {
        tr.set_column(VALVE_PCT, valve);
    }
    tr
}

pub(crate) fn energy() -> EnergyParams {
    EnergyParams {
        pump_flow_m3_s: 8e-4,
        p0_pa: 8e6,
        v0_m3: 0.01,
        k: 1.41,
        e_liq_pa: 1.6e9,
        piston_area_m2: 0.0113,
        l_m: 1.0,
        b1_m: 0.7,
        gamma_rad: 1.3963,
    }
}
/// The cycles of `trace` with its own segments.
pub(crate) fn cycles_of(trace: &Trace, opts: &CycleOptions) -> Result<Vec<Cycle>> {
    cycles(trace, &segment(trace, opts)?, opts, &energy())
}
