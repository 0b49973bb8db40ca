//! Geometry, flow and energy formulas of the paper, as plain functions of SI quantities.
//!
//! The analyse crate computes the energies of recorded runs with these same functions, so a
//! simulated and a recorded run are judged by one set of formulas.

use std::f64::consts::PI;

/// Piston area of a cylinder of bore `d` \[m\]: A = pi d^2 / 4 [m^2] (eq. 1).
pub fn piston_area(d: f64) -> f64 {
    PI * d * d / 4.0
}

/// Boom cylinder length (eye to eye) s(phi) in triangle O1 D C by the cosine rule (eq. 3):
/// s = sqrt(l^2 + b1^2 - 2 l b1 cos(gamma + phi)) \[m\].
pub fn cylinder_length(l: f64, b1: f64, gamma: f64, phi: f64) -> f64 {
    (l * l + b1 * b1 - 2.0 * l * b1 * (gamma + phi).cos()).sqrt()
}

/// sin(beta)(phi), beta the angle at C between boom and cylinder (eq. 3):
/// sin(beta) = b1 sin(gamma + phi) / s(phi). This is the curve of the paper's Fig. 3.
pub fn sin_beta(l: f64, b1: f64, gamma: f64, phi: f64) -> f64 {
    b1 * (gamma + phi).sin() / cylinder_length(l, b1, gamma, phi)
}

/// Cylinder length s(phi) \[m\] and sin(beta)(phi) together (eq. 3), one cosine rule and one
/// sine for both: the same values as [`cylinder_length`] and [`sin_beta`].
pub fn cylinder_length_and_sin_beta(l: f64, b1: f64, gamma: f64, phi: f64) -> (f64, f64) {
    let (sin, cos) = (gamma + phi).sin_cos();
    let s = (l * l + b1 * b1 - 2.0 * l * b1 * cos).sqrt();
    (s, b1 * sin / s)
}

/// The boom angles \[rad\] at which the cylinder reaches `s_min` and `s_max` (its end
/// stops): eq. (3) solved for phi, cos(gamma + phi) = (l^2 + b1^2 - s^2) / (2 l b1). The
/// length grows with phi (ds/dphi = r > 0 while gamma + phi lies in (0, pi)), so the stroke
/// holds exactly for phi between the two.
pub fn stroke_angles(l: f64, b1: f64, gamma: f64, s_min: f64, s_max: f64) -> (f64, f64) {
    let angle = |s: f64| {
        ((l * l + b1 * b1 - s * s) / (2.0 * l * b1))
            .clamp(-1.0, 1.0)
            .acos()
            - gamma
    };
    (angle(s_min), angle(s_max))
}

/// Moment arm of the cylinder force about O1: r(phi) = l sin(beta) \[m\] (eq. 1, 3).
/// It equals ds/dphi, so the cylinder's volume flow is A r(phi) phi'.
pub fn moment_arm(l: f64, b1: f64, gamma: f64, phi: f64) -> f64 {
    l * sin_beta(l, b1, gamma, phi)
}

/// Volume flow swept by a cylinder of area `area` [m^2] at arm `arm` \[m\] and boom speed
/// `omega` [rad/s]: Q = A r phi' [m^3/s] (the first term of eq. 1's flow balance).
pub fn cylinder_flow(area: f64, arm: f64, omega: f64) -> f64 {
    area * arm * omega
}

/// Pump delivery q_n n_n [m^3/s] from displacement [m^3/rev] and speed [rev/s] (eq. 1).
pub fn pump_flow(q_n: f64, n_n: f64) -> f64 {
    q_n * n_n
}

/// Throttle coefficient of the accumulator damper (eq. 2):
/// k_ak = mu pi d_ak^2 / 4 sqrt(2 / rho) [m^3/(s Pa^0.5)].
pub fn k_ak(mu: f64, d_ak: f64, rho: f64) -> f64 {
    mu * piston_area(d_ak) * (2.0 / rho).sqrt()
}

/// Signed, regularised square root: x / (x^2 + x_cr^2)^(1/4).
///
/// Equals sign(x) sqrt(|x|) for |x| >> x_cr and is linear (laminar) near zero, so the
/// throttle law has a finite slope where the paper's sqrt(P_A - p) has an infinite one.
pub fn signed_sqrt(x: f64, x_cr: f64) -> f64 {
    x / (x * x + x_cr * x_cr).sqrt().sqrt()
}

/// Gas volume of the accumulator at pressure `p_a` \[Pa\] for a polytropic gas with precharge
/// `p0` \[Pa\] at volume `v0` [m^3] and exponent `k` (eq. 1): V_gas = V0 (P0/P_A)^(1/K),
/// valid for P_A >= P0; below P0 the bladder is fully expanded and V_gas = V0.
pub fn gas_volume(p_a: f64, p0: f64, v0: f64, k: f64) -> f64 {
    if p_a <= p0 {
        v0
    } else {
        v0 * (p0 / p_a).powf(1.0 / k)
    }
}

/// Compliance of the accumulator, dV_oil/dP_A [m^3/Pa]: the denominator of eq. (1)'s third
/// line divided by E_liq, V0 [(1 - (P0/P_A)^(1/K)) / E_liq + (P0/P_A)^(1/K) / (K P_A)]
/// (compressed oil in the accumulator plus polytropic gas).
pub fn accumulator_compliance(p_a: f64, p0: f64, v0: f64, k: f64, e_liq: f64) -> f64 {
    let x = if p_a <= p0 {
        1.0
    } else {
        (p0 / p_a).powf(1.0 / k)
    };
    v0 * ((1.0 - x) / e_liq + x / (k * p_a))
}

/// Energy stored in the accumulator at `p_a` relative to the empty state at `p0` \[J\]:
/// U = integral of P C(P) dP from P0 to P_A with C the compliance of eq. (1). Closed form:
/// gas (P_A V_gas - P0 V0) / (K - 1) plus oil V0/E_liq [(P_A^2 - P0^2)/2 -
/// P0^(1/K) (P_A^(2-1/K) - P0^(2-1/K)) / (2 - 1/K)]. Zero for P_A <= P0.
///
/// With x = (P0/P_A)^(1/K): V_gas = V0 x, P0^(1/K) P_A^(2-1/K) = P_A^2 x and
/// P0^(1/K) P0^(2-1/K) = P0^2, so one power serves every term (the trace evaluates this at
/// every output sample).
pub fn accumulator_energy(p_a: f64, p0: f64, v0: f64, k: f64, e_liq: f64) -> f64 {
    if p_a <= p0 {
        return 0.0;
    }
    let x = (p0 / p_a).powf(1.0 / k);
    let gas = (p_a * v0 * x - p0 * v0) / (k - 1.0);
    let e = 2.0 - 1.0 / k;
    let oil = v0 / e_liq * ((p_a * p_a - p0 * p0) / 2.0 - (p_a * p_a * x - p0 * p0) / e);
    gas + oil
}

/// Gravity moment amplitude M_g = G_logs L + G_stick l_stick + G_boom l_boom [N m] (eq. 1);
/// the moment at angle phi is M_g cos(phi - alpha).
pub fn gravity_moment(
    g_logs: f64,
    l_load: f64,
    g_stick: f64,
    l_stick: f64,
    g_boom: f64,
    l_boom: f64,
) -> f64 {
    g_logs * l_load + g_stick * l_stick + g_boom * l_boom
}

/// Potential energy of the boom and load relative to phi = alpha \[J\]: M_g sin(phi - alpha),
/// whose derivative is the gravity moment M_g cos(phi - alpha) of eq. (1).
pub fn potential_energy(m_g: f64, phi: f64, alpha: f64) -> f64 {
    m_g * (phi - alpha).sin()
}

/// Hydraulic energy stored by compressing the line \[J\]: V_sum p^2 / (2 E_red).
pub fn line_energy(p: f64, v_sum: f64, e_red: f64) -> f64 {
    v_sum * p * p / (2.0 * e_red)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn triangle_right_angle_at_o1() {
        // gamma + phi = 90 deg, l = 0.3, b1 = 0.4: s = 0.5 (3-4-5 triangle),
        // sin(beta) = b1/s = 0.8, r = l sin(beta) = 0.24.
        let phi = 0.1;
        let gamma = PI / 2.0 - phi;
        assert!((cylinder_length(0.3, 0.4, gamma, phi) - 0.5).abs() < 1e-12);
        assert!((sin_beta(0.3, 0.4, gamma, phi) - 0.8).abs() < 1e-12);
        assert!((moment_arm(0.3, 0.4, gamma, phi) - 0.24).abs() < 1e-12);
    }

    #[test]
    fn moment_arm_is_the_derivative_of_the_cylinder_length() {
        // r = ds/dphi (virtual work); central difference with h = 1e-6.
        for phi in [-0.2, 0.0, 0.3, 0.7] {
            let h = 1e-6;
            let ds = (cylinder_length(1.0, 0.7, 1.4, phi + h)
                - cylinder_length(1.0, 0.7, 1.4, phi - h))
                / (2.0 * h);
            assert!(
                (ds - moment_arm(1.0, 0.7, 1.4, phi)).abs() < 1e-8,
                "phi {phi}"
            );
        }
    }

    #[test]
    fn throttle_coefficient_by_hand() {
        // mu = 0.7, d = 4 mm, rho = 870: 0.7 * pi * 0.004^2 / 4 * sqrt(2/870)
        // = 0.7 * 1.256637e-5 * 0.0479463 = 4.21756e-7.
        assert!((k_ak(0.7, 0.004, 870.0) - 4.21756e-7).abs() < 1e-11);
        assert!((signed_sqrt(4.0e6, 1.0) - 2000.0).abs() < 1e-6);
        assert!((signed_sqrt(-4.0e6, 1.0) + 2000.0).abs() < 1e-6);
        assert!(
            (signed_sqrt(1.0, 1.0e4) - 0.01).abs() < 1e-9,
            "laminar slope 1/sqrt(p_cr)"
        );
    }

    #[test]
    fn gas_energy_by_hand_and_compliance_consistency() {
        // V0 = 10 L, P0 = 8 MPa, K = 1.41, P_A = 16 MPa: V_gas = 10 L * 0.5^(1/1.41)
        // = 6.116508 L; gas energy (16e6*6.116508e-3 - 8e6*10e-3)/0.41 = 43.5710 kJ
        // (python3: 0.5**(1/1.41)*10, (16e6*x*10e-3-8e6*10e-3)/0.41).
        let (p0, v0, k) = (8.0e6, 0.010, 1.41);
        assert!((gas_volume(16.0e6, p0, v0, k) - 6.116508e-3).abs() < 1e-9);
        let u_gas_only = accumulator_energy(16.0e6, p0, v0, k, f64::INFINITY);
        assert!((u_gas_only - 43_571.04).abs() < 0.1, "{u_gas_only}");
        // dU/dP = P C(P) with oil compliance too (central difference).
        let e = 1.6e9;
        let h = 1.0;
        let d_u = (accumulator_energy(12e6 + h, p0, v0, k, e)
            - accumulator_energy(12e6 - h, p0, v0, k, e))
            / (2.0 * h);
        let pc = 12e6 * accumulator_compliance(12e6, p0, v0, k, e);
        assert!((d_u / pc - 1.0).abs() < 1e-6, "{d_u} vs {pc}");
    }
}
