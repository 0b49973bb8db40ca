//! The twin's right-hand side: the paper's boom, line and accumulator (eqs. 1-3, with the
//! project's sign and square-root corrections, from the model crate's physics) plus what a
//! real boom cylinder and circuit add: seal friction (Coulomb growing with pressure, a
//! Stribeck breakaway, viscous film), a second-order directional-valve spool with overlap,
//! a line compliance that depends on pressure (entrained air, hoses) and temperature, and
//! an oil temperature that the circuit's losses heat.
//!
//! State `y = [phi, omega, p, P_A, x_spool, v_spool, T]` (rad, rad/s, Pa, Pa, 1, 1/s, degC).

use hydrobench_model::params::Params;
use hydrobench_model::physics::{
    accumulator_compliance, cylinder_length_and_sin_beta, gravity_moment,
};
use hydrobench_model::solver::Ode;
use hydrobench_model::system::{Circuit, CircuitFlows, CircuitPoint, Valve};

use super::params::TwinParams;

/// Number of states.
pub const N: usize = 7;
/// Boom angle \[rad\].
pub const PHI: usize = 0;
/// Boom angular speed \[rad/s\].
pub const OMEGA: usize = 1;
/// Piston-side line pressure \[Pa\].
pub const P: usize = 2;
/// Accumulator pressure \[Pa\].
pub const PA: usize = 3;
/// Spool position, -1 (full lowering) .. +1 (full lift).
pub const X_SPOOL: usize = 4;
/// Spool speed \[1/s\].
pub const V_SPOOL: usize = 5;
/// Oil temperature \[degC\].
pub const T_OIL: usize = 6;

/// Atmospheric pressure \[Pa\]: the line's pressures are gauge, the air's law absolute.
const P_ATM: f64 = 101_325.0;

/// A load exchanged smoothly from `m0` to `m1` kg over \[t0, t1\] (the crane sets the bundle
/// down and picks the next one while the boom is held).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LoadRamp {
    /// Start \[s\].
    pub t0: f64,
    /// End \[s\].
    pub t1: f64,
    /// Mass before \[kg\].
    pub m0: f64,
    /// Mass after \[kg\].
    pub m1: f64,
}

impl LoadRamp {
    /// A constant mass.
    pub fn constant(m: f64) -> LoadRamp {
        LoadRamp {
            t0: 0.0,
            t1: 0.0,
            m0: m,
            m1: m,
        }
    }

    /// The mass at `t` \[kg\] (C1 smooth step).
    pub fn at(&self, t: f64) -> f64 {
        if self.t1 <= self.t0 {
            return self.m1;
        }
        let s = ((t - self.t0) / (self.t1 - self.t0)).clamp(0.0, 1.0);
        self.m0 + (self.m1 - self.m0) * s * s * (3.0 - 2.0 * s)
    }
}

/// What the plant computes at one instant besides the derivatives (for the trace).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Outputs {
    /// Effective valve opening after the overlap, -1..1.
    pub opening: f64,
    /// Pump flow into the line \[m^3/s\].
    pub q_pump: f64,
    /// Pump outlet pressure \[Pa\].
    pub p_pump: f64,
    /// Seal friction force on the rod \[N\] (opposes the rod speed).
    pub friction: f64,
    /// Rod speed \[m/s\].
    pub v_rod: f64,
    /// Line compliance V/E_eff \[m^3/Pa\].
    pub compliance: f64,
    /// Power that heats the oil \[W\].
    pub heat: f64,
}

/// The stand's plant: model parameters (design data) and twin parameters (the effects).
#[derive(Debug, Clone)]
pub struct Plant {
    /// Design data of the stand (the model's parameter file).
    pub params: Params,
    /// The twin's effects.
    pub twin: TwinParams,
    /// True when the accumulator branch and the recuperation cylinder are connected.
    pub accumulator: bool,
    /// The operator's valve command of the current segment (before the spool's dynamics).
    pub valve: Valve,
    /// The load in the grab.
    pub load: LoadRamp,
    circuit: Circuit,
}

impl Plant {
    /// The plant for `params` and `twin`, load `mass_kg`.
    pub fn new(params: &Params, twin: &TwinParams, accumulator: bool, mass_kg: f64) -> Plant {
        Plant {
            params: params.clone(),
            twin: twin.clone(),
            accumulator,
            valve: Valve::constant(0.0),
            load: LoadRamp::constant(mass_kg),
            circuit: Circuit::of(params),
        }
    }

    /// Boom cylinder piston area \[m^2\].
    pub fn area(&self) -> f64 {
        self.circuit.area
    }

    /// Gravity moment amplitude \[N m\] and inertia \[kg m^2\] with `mass_kg` at the reach L.
    pub fn gravity_and_inertia(&self, mass_kg: f64) -> (f64, f64) {
        let p = &self.params;
        let m_g = gravity_moment(
            mass_kg * p.g,
            p.l_load,
            p.g_stick,
            p.l_stick,
            p.g_boom,
            p.l_boom,
        );
        let j = mass_kg * p.l_load * p.l_load + p.j_stick + p.j_boom;
        (m_g, j)
    }

    /// Line pressure holding the boom at rest at `phi` with `mass_kg` \[Pa\].
    pub fn holding_pressure(&self, phi: f64, mass_kg: f64) -> f64 {
        let p = &self.params;
        let (m_g, _) = self.gravity_and_inertia(mass_kg);
        let (_, sin_beta) = cylinder_length_and_sin_beta(p.l, p.b1, p.gamma, phi);
        m_g * (phi - p.alpha).cos() / (self.circuit.area * p.l * sin_beta)
    }

    /// Oil bulk modulus at `t_c` degC \[Pa\].
    pub fn e_liq(&self, t_c: f64) -> f64 {
        self.params.e_liq * (1.0 - self.twin.e_temp_coef * (t_c - self.twin.t_ref)).max(0.2)
    }

    /// Oil viscosity over its value at t_ref.
    pub fn viscosity_ratio(&self, t_c: f64) -> f64 {
        (-self.twin.visc_temp_coef * (t_c - self.twin.t_ref)).exp()
    }

    /// Line compliance V_sum / E_eff(p, T) \[m^3/Pa\]: oil, hoses and entrained air, whose
    /// volume x V (p_atm / p_abs)^(1/kappa) gives dV/dp = x V p_atm^(1/kappa) / (kappa
    /// p_abs^(1 + 1/kappa)).
    pub fn line_compliance(&self, p: f64, t_c: f64) -> f64 {
        let tw = &self.twin;
        let p_abs = (p + P_ATM).max(0.2 * P_ATM);
        let air =
            tw.air_fraction * (P_ATM / p_abs).powf(1.0 / tw.air_kappa) / (tw.air_kappa * p_abs);
        self.params.v_sum * (1.0 / self.e_liq(t_c) + 1.0 / tw.e_hose + air)
    }

    /// Seal friction force \[N\] at rod speed `v` \[m/s\] and piston pressure `p` \[Pa\]: Coulomb
    /// F_c = F_c0 + f_cp p with a Stribeck breakaway (static F_s = ratio F_c, decaying over
    /// v_stribeck), through zero as tanh(v / v_smooth), plus the viscous film b(T) v.
    pub fn seal_friction(&self, v: f64, p: f64, t_c: f64) -> f64 {
        let tw = &self.twin;
        let f_c = tw.f_c0 + tw.f_cp * p.max(0.0);
        let f_s = tw.stribeck_ratio * f_c;
        let stribeck = f_c + (f_s - f_c) * (-(v / tw.v_stribeck).powi(2)).exp();
        stribeck * (v / tw.v_smooth).tanh() + tw.b_visc * self.viscosity_ratio(t_c) * v
    }

    /// The spool position after the overlap: no opening inside the dead band, then linear
    /// to full opening at full stroke.
    pub fn opening(&self, x: f64) -> f64 {
        let d = self.twin.valve_deadband;
        x.signum() * ((x.abs() - d).max(0.0) / (1.0 - d)).min(1.0)
    }

    /// The right-hand side and the outputs at (t, y).
    pub fn eval(&self, t: f64, y: &[f64; N], dy: &mut [f64; N]) -> Outputs {
        let p = &self.params;
        let tw = &self.twin;
        let (phi, omega, pl, pa, xs, vs, temp) = (
            y[PHI], y[OMEGA], y[P], y[PA], y[X_SPOOL], y[V_SPOOL], y[T_OIL],
        );
        let (m_g, j) = self.gravity_and_inertia(self.load.at(t));
        let (_, sin_beta) = cylinder_length_and_sin_beta(p.l, p.b1, p.gamma, phi);
        let arm = p.l * sin_beta;
        let opening = self.opening(xs);
        // The paper's circuit (eq. 1-2, model::system::Circuit); laminar leakage scales with
        // 1/viscosity.
        let CircuitFlows {
            q_pump,
            q_acc,
            q_cyl,
            q_recup,
            recup_open,
            q_relief,
            q_valve,
            q_leak,
            p_pump,
        } = self.circuit.flows(
            p,
            self.accumulator,
            CircuitPoint {
                opening,
                arm,
                omega,
                pl,
                pa,
                leak_conductance: p.a_y / self.viscosity_ratio(temp),
            },
        );
        let v_rod = arm * omega;
        let friction = self.seal_friction(v_rod, pl, temp);
        let t_recup = pa * self.circuit.area_p * arm * recup_open;
        let torque =
            self.circuit.area * arm * pl - m_g * (phi - p.alpha).cos() + t_recup - arm * friction;
        let compliance = self.line_compliance(pl, temp);
        dy[PHI] = omega;
        dy[OMEGA] = torque / j;
        dy[P] = (q_pump + q_acc - q_cyl - q_leak - q_relief - q_valve) / compliance;
        dy[PA] = (q_recup - q_acc) / accumulator_compliance(pa, p.p0, p.v0, p.k, self.e_liq(temp));
        // Spool: x'' = wn^2 (u - x) - 2 zeta wn x'.
        let u = self.valve.at(t);
        dy[X_SPOOL] = vs;
        dy[V_SPOOL] = tw.valve_wn * tw.valve_wn * (u - xs) - 2.0 * tw.valve_zeta * tw.valve_wn * vs;
        // Oil temperature: every loss ends as heat in the oil; the tank cools to ambient.
        let shaft = p_pump * self.circuit.q_nominal.max(q_pump) / tw.pump_efficiency;
        let pump_loss = shaft - p_pump * q_pump;
        let heat = (pa - pl) * q_acc
            + pl * (q_valve + q_relief + q_leak)
            + friction * v_rod
            + pump_loss.max(0.0);
        dy[T_OIL] = (heat - tw.h_cool * (temp - tw.t_ambient)) / tw.c_oil;
        Outputs {
            opening,
            q_pump,
            p_pump,
            friction,
            v_rod,
            compliance,
            heat,
        }
    }
}

impl Ode<N, 0> for Plant {
    fn rhs(&self, t: f64, y: &[f64; N], dy: &mut [f64; N], _dz: &mut [f64; 0]) {
        self.eval(t, y, dy);
    }
}
