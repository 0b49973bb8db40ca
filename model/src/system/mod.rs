//! The right-hand side of the model: equations (1)-(3) in their physically consistent form,
//! with the relief valve, the check valves, the directional valve and the recuperation
//! cylinder (see the crate docs for every deviation from the paper).
//!
//! The cylinder's stroke ends in mechanical stops ([`EndStops`]): a stiff, damped contact
//! that holds the boom where the cylinder is fully retracted or extended, as a real
//! cylinder rests on its heads, so a scenario or a fit that drives the boom there goes on.
//!
//! State `y = [phi, omega, p, P_A]` (rad, rad/s, Pa, Pa); the energy integrals `z`
//! (J, see the `E_*` indices) are carried along as quadratures. The closed-form
//! linearisation of the same equations, which the Rosenbrock solver takes, is in
//! `jacobian` ([`Dynamics::jacobian`]).

use crate::params::Params;
use crate::physics::{
    accumulator_compliance, accumulator_energy, cylinder_length_and_sin_beta, gravity_moment, k_ak,
    line_energy, moment_arm, piston_area, potential_energy, pump_flow, signed_sqrt, stroke_angles,
};

mod jacobian;

/// Number of state variables.
pub const N: usize = 4;
/// Number of energy integrals.
pub const NE: usize = 9;

/// Index of the boom angle phi \[rad\] in the state.
pub const PHI: usize = 0;
/// Index of the boom speed phi' [rad/s].
pub const OMEGA: usize = 1;
/// Index of the piston-side line pressure p \[Pa\].
pub const P: usize = 2;
/// Index of the accumulator pressure P_A \[Pa\].
pub const PA: usize = 3;

/// Energy integral: pump energy into the line, integral of p Q_pump \[J\].
pub const E_PUMP: usize = 0;
/// Energy integral: accumulator energy delivered into the line, integral of p Q_acc \[J\].
pub const E_ACC: usize = 1;
/// Energy integral: hydraulic energy delivered to the boom cylinder, integral of p A r phi' \[J\].
pub const E_CYL: usize = 2;
/// Energy integral: throttle (damper) loss, integral of (P_A - p) Q_acc \[J\].
pub const E_THROTTLE: usize = 3;
/// Energy integral: leakage loss, integral of a_y p^2 \[J\].
pub const E_LEAK: usize = 4;
/// Energy integral: relief valve loss, integral of p Q_relief \[J\].
pub const E_RELIEF: usize = 5;
/// Energy integral: loss in the directional valve when lowering, integral of p Q_valve \[J\].
pub const E_VALVE: usize = 6;
/// Energy integral: energy pumped into the accumulator by the recuperation cylinder,
/// integral of P_A Q_recup \[J\].
pub const E_RECUP: usize = 7;
/// Energy integral: viscous friction loss, integral of c omega^2, with the end stops'
/// damping loss while the boom rests on one (see [`EndStops`]) \[J\].
pub const E_FRICTION: usize = 8;

/// Stiffness of an end stop as a multiple of the oil column's at that stop, (A r)^2 V/E:
/// ten times stiffer than the hydraulics, so that the boom stops within about a millimetre
/// of the cylinder's end even with the line at the relief pressure, while the contact's
/// frequency stays sqrt(10) ~ 3 times the hydraulic one (the paper's explicit scheme stays
/// stable at the steps that resolve the hydraulics).
pub const STOP_STIFFNESS_RATIO: f64 = 10.0;

/// Damping ratio of the end-stop contact (critical: the boom comes to rest without bouncing
/// off the cylinder's head, as a cylinder's end cushion makes it).
pub const STOP_DAMPING_RATIO: f64 = 1.0;

/// The cylinder's end stops as a contact on the boom: beyond the angle where the cylinder is
/// fully retracted (`phi_min`) or extended (`phi_max`), a Kelvin-Voigt torque
/// T = -k (phi - phi_stop) - c phi' holds it ([`STOP_STIFFNESS_RATIO`],
/// [`STOP_DAMPING_RATIO`]). Its work is exact in the energy balance: k delta^2 / 2 is stored
/// (in [`Dynamics::stored_energy`]'s potential term) and c phi'^2 lost (in [`E_FRICTION`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EndStops {
    /// Boom angle at the shortest cylinder length `s_min` \[rad\].
    pub phi_min: f64,
    /// Boom angle at the longest cylinder length `s_max` \[rad\].
    pub phi_max: f64,
    /// Contact stiffness at `phi_min` and at `phi_max` \[N m/rad\].
    pub stiffness: [f64; 2],
    /// Contact damping at `phi_min` and at `phi_max` \[N m s/rad\].
    pub damping: [f64; 2],
}

/// The end stops' torque at one state and its slopes.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct StopTorque {
    /// Torque on the boom \[N m\] (0 between the stops).
    pub torque: f64,
    /// d torque / d phi \[N m/rad\].
    pub d_phi: f64,
    /// d torque / d phi' \[N m s/rad\].
    pub d_omega: f64,
    /// Elastic energy stored in the contact \[J\].
    pub stored: f64,
    /// Power lost in the contact's damping \[W\].
    pub loss: f64,
}

impl EndStops {
    /// The torque at `phi` \[rad\], `omega` \[rad/s\].
    pub fn torque(&self, phi: f64, omega: f64) -> StopTorque {
        let (delta, i) = if phi > self.phi_max {
            (phi - self.phi_max, 1)
        } else if phi < self.phi_min {
            (phi - self.phi_min, 0)
        } else {
            return StopTorque::default();
        };
        let (k, c) = (self.stiffness[i], self.damping[i]);
        StopTorque {
            torque: -k * delta - c * omega,
            d_phi: -k,
            d_omega: -c,
            stored: 0.5 * k * delta * delta,
            loss: c * omega * omega,
        }
    }
}

/// Directional valve command u(t) in [-1, 1] (+1 full lift, -1 full lowering), linear from
/// `u0` at `t0` to `u1` at `t1` and constant outside.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Valve {
    /// Start of the ramp \[s\].
    pub t0: f64,
    /// End of the ramp \[s\].
    pub t1: f64,
    /// Command at and before `t0`.
    pub u0: f64,
    /// Command at and after `t1`.
    pub u1: f64,
}

impl Valve {
    /// A constant command.
    pub fn constant(u: f64) -> Valve {
        Valve {
            t0: 0.0,
            t1: 0.0,
            u0: u,
            u1: u,
        }
    }

    /// The command at time `t`.
    pub fn at(&self, t: f64) -> f64 {
        if self.t1 <= self.t0 {
            return self.u1;
        }
        let s = ((t - self.t0) / (self.t1 - self.t0)).clamp(0.0, 1.0);
        self.u0 + (self.u1 - self.u0) * s
    }

    /// du/dt at `t` from the right: the ramp's slope on [t0, t1), 0 elsewhere.
    pub fn rate(&self, t: f64) -> f64 {
        if self.t1 > self.t0 && t >= self.t0 && t < self.t1 {
            (self.u1 - self.u0) / (self.t1 - self.t0)
        } else {
            0.0
        }
    }
}

/// The circuit's constants that set its flows (Fig. 1 of the paper): the paper's model
/// ([`Dynamics`]) and the stand twin's plant share one flow balance through it.
#[derive(Debug, Clone, Copy)]
pub struct Circuit {
    /// The pump's nominal flow \[m^3/s\].
    pub q_nominal: f64,
    /// The damper's throttle coefficient (eq. 2).
    pub k_throttle: f64,
    /// The boom cylinder's piston area \[m^2\].
    pub area: f64,
    /// The recuperation cylinder's piston area \[m^2\].
    pub area_p: f64,
}

/// Where the circuit is at one instant.
#[derive(Debug, Clone, Copy)]
pub struct CircuitPoint {
    /// The directional valve's opening, -1 (lowering) .. 1 (lifting).
    pub opening: f64,
    /// Moment arm r(phi) \[m\] (eq. 3).
    pub arm: f64,
    /// The boom's angular velocity \[rad/s\].
    pub omega: f64,
    /// Piston-side line pressure \[Pa\].
    pub pl: f64,
    /// Accumulator pressure \[Pa\].
    pub pa: f64,
    /// Leakage conductance \[m^3/(s Pa)\] (`a_y`; the twin scales it with the viscosity).
    pub leak_conductance: f64,
}

/// The circuit's flows at one instant \[m^3/s\] (and the pump's outlet pressure \[Pa\]).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct CircuitFlows {
    /// Pump flow into the line.
    pub q_pump: f64,
    /// From the accumulator through the damper into the line (negative: charging).
    pub q_acc: f64,
    /// Swept by the boom cylinder, A r phi'.
    pub q_cyl: f64,
    /// From the recuperation cylinder into the accumulator.
    pub q_recup: f64,
    /// Opening of the recuperation delivery check valve, 0..1.
    pub recup_open: f64,
    /// Through the relief valve.
    pub q_relief: f64,
    /// From the line to tank through the directional valve (lowering).
    pub q_valve: f64,
    /// Leakage.
    pub q_leak: f64,
    /// Pump outlet pressure \[Pa\].
    pub p_pump: f64,
}

impl Circuit {
    /// The circuit of the design data in `params`.
    pub fn of(params: &Params) -> Circuit {
        Circuit {
            q_nominal: pump_flow(params.q_n, params.n_n),
            k_throttle: k_ak(params.mu, params.d_ak, params.rho),
            area: piston_area(params.d_c),
            area_p: piston_area(params.d_p),
        }
    }

    /// The flows at `at` with the parameters `p`, the accumulator branch and the
    /// recuperation cylinder connected or not (the balance of eq. 1, line 2, with the sign
    /// error of the paper corrected: docs/model.md).
    #[inline(always)]
    pub fn flows(&self, p: &Params, accumulator: bool, at: CircuitPoint) -> CircuitFlows {
        let CircuitPoint {
            opening,
            arm,
            omega,
            pl,
            pa,
            leak_conductance,
        } = at;
        let lift = opening.max(0.0);
        let lower = (-opening).max(0.0);
        let q_pump = self.q_nominal * lift;
        // Accumulator branch: open with the lift spool; signed, regularised throttle law
        // (eq. 2 with sign), discharge only while gas law region P_A > P0 holds.
        let q_acc = if accumulator && lift > 0.0 {
            let q = self.k_throttle * lift * signed_sqrt(pa - pl, p.p_cr);
            if q > 0.0 {
                q * empty_factor(pa, p.p0, p.p_cr)
            } else {
                q
            }
        } else {
            0.0
        };
        let q_cyl = self.area * arm * omega;
        // Recuperation cylinder: compressed when lowering (omega < 0), delivers through its
        // check valve into the accumulator; the opening is regularised over omega_check.
        let recup_open = if accumulator && omega < 0.0 {
            let w = -omega;
            w * w / (w * w + p.omega_check * p.omega_check)
        } else {
            0.0
        };
        let q_recup = recup_open * self.area_p * arm * (-omega).max(0.0);
        let q_relief = p.k_relief * soft_ramp(pl - p.p_relief, p.relief_band);
        let q_valve = if lower > 0.0 {
            p.k_valve * lower * signed_sqrt(pl - p.p_return, p.p_cr)
        } else {
            0.0
        };
        let q_leak = leak_conductance * pl;
        let p_pump = p.p_standby + (pl.max(p.p_standby) - p.p_standby) * lift;
        CircuitFlows {
            q_pump,
            q_acc,
            q_cyl,
            q_recup,
            recup_open,
            q_relief,
            q_valve,
            q_leak,
            p_pump,
        }
    }
}

/// Every flow and pressure of the circuit at one instant (SI).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Flows {
    /// Valve command [-1, 1].
    pub u: f64,
    /// The circuit's flows and the pump's outlet pressure ([`Circuit::flows`]).
    pub circuit: CircuitFlows,
    /// Rod-side pressure of the boom cylinder \[Pa\].
    pub p_rod: f64,
    /// Moment arm r(phi) \[m\].
    pub arm: f64,
    /// sin(beta)(phi) (eq. 3).
    pub sin_beta: f64,
    /// Boom cylinder length \[m\].
    pub s: f64,
}

/// The model with one configuration (accumulator on or off) and one load.
#[derive(Debug, Clone)]
pub struct Dynamics {
    /// The parameters.
    pub params: Params,
    /// True when the accumulator branch and the recuperation cylinder are connected.
    pub accumulator: bool,
    /// Weight of the load in the grab [N] (G_logs of this run).
    pub g_logs: f64,
    /// Moment of inertia of the load about O1 [kg m^2] (J_logs of this run).
    pub j_logs: f64,
    /// The valve command of the current segment.
    pub valve: Valve,
    circuit: Circuit,
    j_total: f64,
    /// 1 / `j_total` and 1 / `line_compliance`: the right-hand side multiplies by them (a
    /// division's latency is several multiplications', and every step waits on it).
    inv_j_total: f64,
    inv_line_compliance: f64,
    m_g: f64,
    line_compliance: f64,
    stops: EndStops,
}

impl Dynamics {
    /// The model for `params` with the file's load (G_logs, J_logs).
    pub fn new(params: &Params, accumulator: bool) -> Dynamics {
        let mut d = Dynamics {
            params: params.clone(),
            accumulator,
            g_logs: params.g_logs,
            j_logs: params.j_logs,
            valve: Valve::constant(0.0),
            circuit: Circuit::of(params),
            j_total: 0.0,
            inv_j_total: 0.0,
            inv_line_compliance: params.e_red / params.v_sum,
            m_g: 0.0,
            line_compliance: params.v_sum / params.e_red,
            stops: EndStops {
                phi_min: 0.0,
                phi_max: 0.0,
                stiffness: [0.0; 2],
                damping: [0.0; 2],
            },
        };
        d.set_load(params.g_logs, params.j_logs);
        d
    }

    /// Changes the load (weight [N], inertia about O1 [kg m^2]).
    pub fn set_load(&mut self, g_logs: f64, j_logs: f64) {
        let p = &self.params;
        self.g_logs = g_logs;
        self.j_logs = j_logs;
        self.j_total = j_logs + p.j_stick + p.j_boom;
        self.inv_j_total = 1.0 / self.j_total;
        self.m_g = gravity_moment(g_logs, p.l_load, p.g_stick, p.l_stick, p.g_boom, p.l_boom);
        let (phi_min, phi_max) = stroke_angles(p.l, p.b1, p.gamma, p.s_min, p.s_max);
        let stiffness = [phi_min, phi_max].map(|phi| {
            let ar = self.circuit.area * moment_arm(p.l, p.b1, p.gamma, phi);
            STOP_STIFFNESS_RATIO * ar * ar / self.line_compliance
        });
        let damping = stiffness.map(|k| 2.0 * STOP_DAMPING_RATIO * (k * self.j_total).sqrt());
        self.stops = EndStops {
            phi_min,
            phi_max,
            stiffness,
            damping,
        };
    }

    /// The cylinder's end stops for the current load.
    pub fn end_stops(&self) -> &EndStops {
        &self.stops
    }

    /// A load of `mass_kg` carried at the reach L as a point mass: G = m g, J = m L^2.
    pub fn set_load_mass(&mut self, mass_kg: f64) {
        let (g, l) = (self.params.g, self.params.l_load);
        self.set_load(mass_kg * g, mass_kg * l * l);
    }

    /// Gravity moment amplitude M_g [N m] of the current load.
    pub fn gravity_moment(&self) -> f64 {
        self.m_g
    }

    /// Total moment of inertia J [kg m^2].
    pub fn inertia(&self) -> f64 {
        self.j_total
    }

    /// Boom cylinder piston area A [m^2].
    pub fn area(&self) -> f64 {
        self.circuit.area
    }

    /// Line pressure that holds the boom at rest at `phi` against gravity alone \[Pa\]
    /// (eq. 1 with phi'' = 0, phi' = 0).
    pub fn holding_pressure(&self, phi: f64) -> f64 {
        let p = &self.params;
        self.m_g * (phi - p.alpha).cos() / (self.circuit.area * moment_arm(p.l, p.b1, p.gamma, phi))
    }

    /// All flows at time `t` and state `y`.
    // Inlined into `rhs` (its fields that `rhs` does not use are then not computed).
    #[inline(always)]
    pub fn flows(&self, t: f64, y: &[f64; N]) -> Flows {
        let p = &self.params;
        let (phi, omega, pl, pa) = (y[PHI], y[OMEGA], y[P], y[PA]);
        let u = self.valve.at(t);
        // eq. (3): s and sin(beta) from one cosine rule; r = l sin(beta).
        let (s, sin_beta) = cylinder_length_and_sin_beta(p.l, p.b1, p.gamma, phi);
        let arm = p.l * sin_beta;
        let circuit = self.circuit.flows(
            p,
            self.accumulator,
            CircuitPoint {
                opening: u,
                arm,
                omega,
                pl,
                pa,
                leak_conductance: p.a_y,
            },
        );
        Flows {
            u,
            circuit,
            p_rod: p.p_return,
            arm,
            sin_beta,
            s,
        }
    }

    /// The right-hand side dy/dt and the energy integrands (powers) dz/dt.
    // Inlined like `rhs_and_jacobian`: the states-only adapter drops the energy integrands.
    #[inline(always)]
    pub fn rhs(&self, t: f64, y: &[f64; N], dy: &mut [f64; N], dz: &mut [f64; NE]) {
        let p = &self.params;
        let f = self.flows(t, y);
        let c = &f.circuit;
        let (phi, omega, pl, pa) = (y[PHI], y[OMEGA], y[P], y[PA]);
        // Recuperation torque: the chamber pressure P_A s on area A_p at arm r, so that its
        // power T omega equals -P_A Q_recup exactly.
        let t_recup = pa * self.circuit.area_p * f.arm * c.recup_open;
        let stop = self.stops.torque(phi, omega);
        // eq. (1), line 1, with viscous friction and the end stops.
        let torque = self.circuit.area * f.arm * pl - self.m_g * (phi - p.alpha).cos() + t_recup
            - p.c_visc * omega
            + stop.torque;
        dy[PHI] = omega;
        dy[OMEGA] = torque * self.inv_j_total;
        // eq. (1), line 2, physical sign: (V/E) p' = Q_pump + Q_acc - A r phi' - a_y p - ...
        dy[P] = (c.q_pump + c.q_acc - c.q_cyl - c.q_leak - c.q_relief - c.q_valve)
            * self.inv_line_compliance;
        // eq. (1), line 3: C(P_A) P_A' = Q_recup - Q_acc; both flows are zero without the
        // accumulator, and so is P_A' (without the power in C).
        dy[PA] = if self.accumulator {
            (c.q_recup - c.q_acc) / accumulator_compliance(pa, p.p0, p.v0, p.k, p.e_liq)
        } else {
            0.0
        };
        dz[E_PUMP] = pl * c.q_pump;
        dz[E_ACC] = pl * c.q_acc;
        dz[E_CYL] = pl * c.q_cyl;
        dz[E_THROTTLE] = (pa - pl) * c.q_acc;
        dz[E_LEAK] = pl * c.q_leak;
        dz[E_RELIEF] = pl * c.q_relief;
        dz[E_VALVE] = pl * c.q_valve;
        dz[E_RECUP] = pa * c.q_recup;
        dz[E_FRICTION] = p.c_visc * omega * omega + stop.loss;
    }

    /// Energy stored in the state \[J\]: (potential, kinetic, line, accumulator); the
    /// potential includes an end stop's elastic energy while the boom presses on it.
    pub fn stored_energy(&self, y: &[f64; N]) -> [f64; 4] {
        let p = &self.params;
        [
            potential_energy(self.m_g, y[PHI], p.alpha) + self.stops.torque(y[PHI], 0.0).stored,
            0.5 * self.j_total * y[OMEGA] * y[OMEGA],
            line_energy(y[P], p.v_sum, p.e_red),
            accumulator_energy(y[PA], p.p0, p.v0, p.k, p.e_liq),
        ]
    }
}

/// Smooth 0 -> 1 factor that stops the discharge as P_A falls to P0: the accumulator is
/// empty at P0 (eq. 1's gas law holds only for P_A >= P0).
pub fn empty_factor(pa: f64, p0: f64, band: f64) -> f64 {
    let x = ((pa - p0) / band).clamp(0.0, 1.0);
    x * x * (3.0 - 2.0 * x)
}

/// C1 ramp: 0 below 0, x^2/(2 band) up to band, x - band/2 above (relief valve opening).
pub fn soft_ramp(x: f64, band: f64) -> f64 {
    if x <= 0.0 {
        0.0
    } else if x < band {
        x * x / (2.0 * band)
    } else {
        x - band / 2.0
    }
}
