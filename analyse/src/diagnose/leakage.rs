//! Leakage from the boom's creep while the valve is closed: with the spool centred no flow
//! enters or leaves the piston-side line but the leak, so eq. (1)'s flow balance,
//! (V/E) p' = -A r phi' - a_y p, over a stretch of a hold gives
//!
//!   a_y mean(p) = -A s' - (V/E) p',
//!
//! because ds/dphi = r (eq. 3): A s' is the swept volume flow, with s' and p' the
//! least-squares slopes of the cylinder length s(phi) and of p over the stretch (no
//! differentiation of a noisy angle). The accumulator's branch is shut with
//! the spool and the recuperation cylinder's check valve stays closed at creep speeds, so
//! the same balance holds with and without the accumulator.
//!
//! Only stretches where the boom is at rest count: the second half of each hold of at least
//! [`MIN_HOLD_S`] (the bench exchanges the load in the first), less its last 0.1 s, and only
//! when the angle's scatter about a straight line is within [`REST_NOISE_FACTOR`] times the
//! sensor noise (from the angle's own samples). Without the accumulator nothing holds the boom after a stop and it rings
//! through most holds, which then do not count.

use hydrobench_model::fit::noise_sigma;
use hydrobench_model::params::Params;
use hydrobench_model::physics::{cylinder_length, piston_area};

use crate::cycles::{Phase, Segment};

/// Shortest hold used \[s\].
pub const MIN_HOLD_S: f64 = 1.0;

/// A stretch counts as at rest when the RMS of the angle about its straight-line trend is at
/// most this many times the angle sensor's noise (a ringing boom scatters 2-10 times more).
pub const REST_NOISE_FACTOR: f64 = 1.5;

/// Fewest stretches at rest for an estimate.
pub const MIN_STRETCHES: usize = 3;

/// The leakage coefficient estimated from the holds of one run.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct CreepLeakage {
    /// Mean of the stretches' estimates a_y \[m^3/(s Pa)\] (`None` with fewer than
    /// [`MIN_STRETCHES`] stretches at rest).
    pub a_y: Option<f64>,
    /// Its standard error, SD / sqrt(n) \[m^3/(s Pa)\].
    pub se: Option<f64>,
    /// The stretches' estimates.
    pub stretches: Vec<f64>,
    /// Holds long enough but not at rest (left out).
    pub not_at_rest: usize,
}

/// The leakage of a run from its holds (see the module docs): `t` \[s\], `phi` \[rad\], `p`
/// piston-side pressure \[MPa\], its `segments`, the geometry and line compliance of
/// `params`.
pub fn from_holds(
    t: &[f64],
    phi: &[f64],
    p_mpa: &[f64],
    segments: &[Segment],
    params: &Params,
) -> CreepLeakage {
    let area = piston_area(params.d_c);
    let compliance = params.v_sum / params.e_red;
    let s = |phi: f64| cylinder_length(params.l, params.b1, params.gamma, phi);
    // The angle's noise from its own samples: the trace holds each angle sample until the
    // next (a slower sensor than the 1 kHz pressures), so repeated values are left out.
    let fresh: Vec<f64> = phi
        .iter()
        .zip(std::iter::once(&f64::NAN).chain(phi.iter()))
        .filter(|(x, prev)| x.is_finite() && x != prev)
        .map(|(x, _)| *x)
        .collect();
    let sigma_phi = noise_sigma(&fresh).unwrap_or(0.0);
    let mut stretches = Vec::new();
    let mut not_at_rest = 0;
    for seg in segments.iter().filter(|s| s.phase == Phase::Hold) {
        if seg.t_end_s - seg.t_start_s < MIN_HOLD_S {
            continue;
        }
        let (t0, t1) = (
            seg.t_start_s + 0.5 * (seg.t_end_s - seg.t_start_s),
            seg.t_end_s - 0.1,
        );
        let rows: Vec<usize> = (seg.start..seg.end.min(t.len()))
            .filter(|&i| t[i] >= t0 && t[i] <= t1)
            .filter(|&i| phi[i].is_finite() && p_mpa[i].is_finite())
            .collect();
        if rows.len() < 100 {
            continue;
        }
        if detrended_rms(t, phi, &rows) > REST_NOISE_FACTOR * sigma_phi.max(1e-6) {
            not_at_rest += 1;
            continue;
        }
        // The balance over the stretch divided by its duration: a_y mean(p) = -A s' - (V/E) p',
        // with s' and p' the least-squares slopes (the sensor noise averaged out).
        let length: Vec<f64> = rows.iter().map(|&i| s(phi[i])).collect();
        let local: Vec<usize> = (0..rows.len()).collect();
        let times: Vec<f64> = rows.iter().map(|&i| t[i]).collect();
        let ds_dt = slope(&times, &length, &local);
        let dp_dt = slope(t, p_mpa, &rows) * 1e6;
        let p_mean = rows.iter().map(|&i| p_mpa[i]).sum::<f64>() / rows.len() as f64 * 1e6;
        if p_mean > 0.0 {
            stretches.push((-area * ds_dt - compliance * dp_dt) / p_mean);
        }
    }
    let n = stretches.len();
    let (a_y, se) = if n >= MIN_STRETCHES {
        let m = stretches.iter().sum::<f64>() / n as f64;
        let var = stretches.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (n - 1) as f64;
        (Some(m), Some((var / n as f64).sqrt()))
    } else {
        (None, None)
    };
    CreepLeakage {
        a_y,
        se,
        stretches,
        not_at_rest,
    }
}

/// The least-squares line of `y` in `t` over `rows`: (mean t, mean y, slope).
fn line(t: &[f64], y: &[f64], rows: &[usize]) -> (f64, f64, f64) {
    let n = rows.len() as f64;
    let tm = rows.iter().map(|&i| t[i]).sum::<f64>() / n;
    let ym = rows.iter().map(|&i| y[i]).sum::<f64>() / n;
    let (mut sxy, mut sxx) = (0.0, 0.0);
    for &i in rows {
        sxy += (t[i] - tm) * (y[i] - ym);
        sxx += (t[i] - tm) * (t[i] - tm);
    }
    (tm, ym, if sxx > 0.0 { sxy / sxx } else { 0.0 })
}

/// The least-squares slope of `y` in `t` over `rows`.
fn slope(t: &[f64], y: &[f64], rows: &[usize]) -> f64 {
    line(t, y, rows).2
}

/// RMS of `y` about its least-squares line in `t` over `rows`.
fn detrended_rms(t: &[f64], y: &[f64], rows: &[usize]) -> f64 {
    let n = rows.len() as f64;
    let (tm, ym, b) = line(t, y, rows);
    let ss: f64 = rows
        .iter()
        .map(|&i| (y[i] - ym - b * (t[i] - tm)).powi(2))
        .sum();
    (ss / n).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A boom creeping at the rate the balance gives for a_y = 2e-12 at 10 MPa: five holds
    /// of 3 s (ds/dt = -a_y p / A, p constant), with angle noise; one hold ringing.
    #[test]
    fn creep_of_a_known_leak_gives_it_back_and_a_ringing_hold_is_left_out() {
        let params = Params::lv184a10().expect("parameters");
        let a_y = 2e-12;
        let p_pa = 10e6;
        let area = piston_area(params.d_c);
        let dt = 1e-3;
        let (mut t, mut phi, mut p) = (Vec::new(), Vec::new(), Vec::new());
        let mut segments = Vec::new();
        let mut state = 7u64;
        let mut noise = || {
            // xorshift, uniform in [-1, 1) scaled to 0.5 mrad (SD 0.29 mrad)
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            ((state >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0) * 5e-4
        };
        let mut angle = 0.6f64;
        for hold in 0..6 {
            let start = t.len();
            let t_start = start as f64 * dt;
            for k in 0..3000 {
                // ds = r dphi, so dphi/dt = -(a_y p / A) / r
                let r =
                    hydrobench_model::physics::moment_arm(params.l, params.b1, params.gamma, angle);
                angle -= a_y * p_pa / area / r * dt;
                let ring = if hold == 5 {
                    0.01 * (k as f64 * dt * 18.0).sin()
                } else {
                    0.0
                };
                t.push((start + k) as f64 * dt);
                phi.push(angle + ring + noise());
                p.push(p_pa / 1e6);
            }
            segments.push(Segment {
                phase: Phase::Hold,
                start,
                end: t.len(),
                t_start_s: t_start,
                t_end_s: (t.len() - 1) as f64 * dt,
            });
        }
        let c = from_holds(&t, &phi, &p, &segments, &params);
        assert_eq!(c.stretches.len(), 5, "{c:?}");
        assert_eq!(c.not_at_rest, 1, "{c:?}");
        let est = c.a_y.expect("estimate");
        assert!((est - a_y).abs() < 0.05 * a_y, "{est:e} vs {a_y:e}: {c:?}");
        assert!(c.se.is_some_and(|se| se < 0.05 * a_y), "{c:?}");
    }
}
