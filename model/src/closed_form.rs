//! The paper's closed form (13) of the angle recurrence, for checking the scheme.
//!
//! The recurrence phi_{i+2} = 2 phi_{i+1} - phi_i + Phi_i (eq. 6 with Phi_i = Phi^(1)_i of
//! eq. 10) unrolls to (13):
//! phi_i = phi_0 + i (phi_1 - phi_0) + sum_{k=1}^{i} sum_{j=0}^{k-1}
//! C(i,k) C(k-1,j) (-1)^(k-1-j) (i-1-j) Phi_j, with C(n,m) = n!/(m!(n-m)!) (eq. 16).
//! It costs O(i^2) per point and its alternating binomial sums lose precision as i grows,
//! which is why the solver iterates the recurrence instead (same values, O(1) per point).

/// Binomial coefficient C(n, m) (eq. 16) as f64.
pub fn binomial(n: usize, m: usize) -> f64 {
    if m > n {
        return 0.0;
    }
    let m = m.min(n - m);
    let mut c = 1.0;
    for k in 0..m {
        c = c * (n - k) as f64 / (k + 1) as f64;
    }
    c
}

/// phi_i by the paper's formula (13) from phi_0, phi_1 and Phi_0..Phi_{i-1}.
pub fn phi_closed_form(phi0: f64, phi1: f64, big_phi: &[f64], i: usize) -> f64 {
    let mut sum = 0.0;
    for k in 1..=i {
        for j in 0..k {
            let sign = if (k - 1 - j) % 2 == 0 { 1.0 } else { -1.0 };
            let phi_j = big_phi.get(j).copied().unwrap_or(0.0);
            sum += binomial(i, k) * binomial(k - 1, j) * sign * (i as f64 - 1.0 - j as f64) * phi_j;
        }
    }
    phi0 + i as f64 * (phi1 - phi0) + sum
}

/// phi_0..phi_n by iterating the recurrence phi_{i+2} = 2 phi_{i+1} - phi_i + Phi_i.
pub fn phi_recurrence(phi0: f64, phi1: f64, big_phi: &[f64], n: usize) -> Vec<f64> {
    let mut phi = vec![phi0, phi1];
    for i in 0..n.saturating_sub(1) {
        let next = 2.0 * phi[i + 1] - phi[i] + big_phi.get(i).copied().unwrap_or(0.0);
        phi.push(next);
    }
    phi.truncate(n + 1);
    phi
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn binomials_by_hand() {
        assert_eq!(binomial(5, 2), 10.0);
        assert_eq!(binomial(10, 0), 1.0);
        assert_eq!(binomial(3, 4), 0.0);
    }

    #[test]
    fn closed_form_matches_hand_unrolled_recurrence() {
        // phi_2 = 2 phi_1 - phi_0 + Phi_0; phi_3 = 2 phi_2 - phi_1 + Phi_1
        // = 3 phi_1 - 2 phi_0 + 2 Phi_0 + Phi_1. With phi_0 = 1, phi_1 = 1.5, Phi = [0.1, 0.2]:
        // phi_2 = 2.1, phi_3 = 3.5 - 2 + 0.2 + 0.2 = 2.9.
        let big = [0.1, 0.2];
        assert!((phi_closed_form(1.0, 1.5, &big, 2) - 2.1).abs() < 1e-12);
        assert!((phi_closed_form(1.0, 1.5, &big, 3) - 2.9).abs() < 1e-12);
        let it = phi_recurrence(1.0, 1.5, &big, 3);
        assert!((it[3] - 2.9).abs() < 1e-12, "{it:?}");
    }
}
