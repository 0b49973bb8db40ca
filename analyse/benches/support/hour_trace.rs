//! The bench cycles of the Analyse benchmark's recording, shared by the harness's input
//! (`examples/bench_recording.rs`) and the criterion bench (`benches/analyse.rs`), so both
//! measure the same recording. Included with `#[path]` (examples and benches are separate
//! crates).

use hydrobench_model::trace::{ROLE_COLUMNS, Trace};

/// Length of one bench cycle: lower 2 s, hold 1 s, lift 3 s, hold 3 s.
const CYCLE_S: f64 = 9.0;

/// A deterministic number in [0, 1) for cycle `k` and stream `salt` (SplitMix64's finaliser).
fn unit(k: u64, salt: u64) -> f64 {
    let mut z = k
        .wrapping_mul(0x9E37_79B9_7F4A_7C15)
        .wrapping_add(salt.wrapping_mul(0xD1B5_4A32_D192_ED03));
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    (z ^ (z >> 31)) as f64 / 2f64.powi(64)
}

/// `seconds` of bench cycles on 5 ms rows (the virtual stand interpolates to 1 kHz).
/// Every cycle has its own start spike (3-5 MPa, the stop transient Table 1 measures) and
/// its own damping of the pressure oscillation after the stop (log decrement 0.3-0.9, so
/// some cycles are flagged for seal wear).
pub fn trace(seconds: f64) -> Trace {
    let dt = 0.005;
    let rows = (seconds / dt) as usize;
    let t: Vec<f64> = (0..rows).map(|i| i as f64 * dt).collect();
    let mut cols: [Vec<f64>; 7] = Default::default();
    for &ti in &t {
        let k = (ti / CYCLE_S).floor();
        let c = ti - k * CYCLE_S;
        let spike_mpa = 3.0 + 2.0 * unit(k as u64, 1);
        let decrement = 0.3 + 0.6 * unit(k as u64, 2);
        let (phi, p, v, pa) = if c < 2.0 {
            (0.5 - 0.25 * c, 3.0, -100.0, 10.0 + c)
        } else if c < 3.0 {
            (0.0, 8.0, 0.0, 12.0)
        } else if c < 6.0 {
            let s = c - 3.0;
            let spike = if s < 0.2 {
                spike_mpa * (s / 0.2 * std::f64::consts::PI).sin()
            } else {
                0.0
            };
            (s / 6.0, 14.0 + spike, 100.0, 12.0 - 2.0 * s / 3.0)
        } else {
            // p = 8 + 1.5 exp(-delta s / T) cos(2 pi s / T), T = 0.25 s.
            let s = c - 6.0;
            let period = 0.25;
            let osc = 1.5
                * (-decrement * s / period).exp()
                * (2.0 * std::f64::consts::PI * s / period).cos();
            (0.5, 8.0 + osc, 0.0, 10.0)
        };
        // in ROLE_COLUMNS' order: phi, p_piston, p_rod, p_accumulator, p_pump, valve, t_oil
        for (col, x) in cols.iter_mut().zip([phi, p, 0.3, pa, p + 0.5, v, 40.0]) {
            col.push(x);
        }
    }
    let mut trace = Trace::new(t);
    for (name, col) in ROLE_COLUMNS.into_iter().zip(cols) {
        trace.set_column(name, col);
    }
    trace
}
