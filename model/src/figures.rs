//! Data for the paper's figures: sin(beta) vs phi (Fig. 3), phi(t) (Fig. 4), p(t) with and
//! without the accumulator (Fig. 5).

use crate::params::Params;
use crate::physics::sin_beta;
use crate::trace::{P_PISTON_MPA, PHI_RAD, Trace};

/// Fig. 3: `n` points (phi \[rad\], sin(beta)) for phi from `phi_min` to `phi_max` (eq. 3).
pub fn figure3(params: &Params, phi_min: f64, phi_max: f64, n: usize) -> Vec<(f64, f64)> {
    let n = n.max(2);
    (0..n)
        .map(|i| {
            let phi = phi_min + (phi_max - phi_min) * i as f64 / (n - 1) as f64;
            (phi, sin_beta(params.l, params.b1, params.gamma, phi))
        })
        .collect()
}

/// Fig. 4: (t \[s\], phi \[rad\]) of a simulated run.
pub fn figure4(run: &Trace) -> Vec<(f64, f64)> {
    let phi = run.column(PHI_RAD).unwrap_or(&[]);
    run.t_s().iter().copied().zip(phi.iter().copied()).collect()
}

/// Fig. 5: a trace with `t_s`, `p_without_mpa`, `p_with_mpa` from two runs sampled on the
/// same grid (the shorter run sets the length).
pub fn figure5(without: &Trace, with: &Trace) -> Trace {
    let n = without.len().min(with.len());
    let col = |t: &Trace| {
        t.column(P_PISTON_MPA)
            .unwrap_or(&[])
            .iter()
            .copied()
            .take(n)
            .collect::<Vec<_>>()
    };
    let (a, b) = (col(without), col(with));
    let mut out = Trace::new(without.t_s()[..n].to_vec());
    if a.len() == n && b.len() == n {
        out.set_column("p_without_mpa", a);
        out.set_column("p_with_mpa", b);
    }
    out
}
