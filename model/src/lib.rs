//! The paper's boom-lift model: parameters, equations (1)-(3), solvers, bench cycles, sweeps.
//!
//! Pure numerics: no dataframes, no plotting, so the acquisition binary can run it for
//! the virtual stand. Data path: [`params::Params`] (TOML, validated) + [`scenario::Scenario`]
//! -> [`system::Dynamics`] (equations) -> [`solver`] (adaptive Rosenbrock or the paper's
//! scheme) -> [`trace::Trace`] (the shared schema) + [`scenario::RunSummary`];
//! [`sweep`] runs many designs in parallel; [`scenario::simulate_inputs`] replays a recorded
//! stretch from its own initial state and valve command, and [`fit`] fits free parameters
//! to recorded cycles (Levenberg-Marquardt, standard errors, identifiability).
//!
//! ```
//! use hydrobench_model::{params::Params, scenario::{run, Scenario, SolverChoice}};
//!
//! let params = Params::lv184a10()?;
//! let lift = Scenario::paper_lift()?;
//! let with = run(&params, &lift, true, SolverChoice::default())?;
//! let without = run(&params, &lift, false, SolverChoice::default())?;
//! let ratio = without.summary.peak_pressure_mpa / with.summary.peak_pressure_mpa;
//! assert!(ratio > 1.5 && ratio < 1.6, "the paper's 1.5-1.6x, found {ratio}");
//! assert!(with.trace.column(hydrobench_model::trace::P_PISTON_MPA).is_some());
//! # Ok::<(), hydrobench_model::Error>(())
//! ```
//!
//! # The equations and where they deviate from the paper
//!
//! States phi \[rad\], phi' [rad/s], p \[Pa\] (piston-side line), P_A \[Pa\] (accumulator);
//! A = pi d_c^2/4, r(phi) = l sin(beta) (eq. 3), J = J_logs + J_stick + J_boom,
//! M_g = G_logs L + G_stick l_stick + G_boom l_boom, u(t) in [-1, 1] the valve command.
//!
//! - **Eq. (1), motion**: J phi'' = A r p - M_g cos(phi - alpha) + T_recup - c_visc phi'.
//!   *Added*: viscous friction c_visc and the recuperation cylinder's torque T_recup.
//! - **Eq. (1), flow balance** (deviation): (V_sum/E_red) p' = Q_pump + Q_acc -
//!   A r phi' - a_y p - Q_relief - Q_valve. The paper's printed form has the compressibility term
//!   with the wrong sign (pressure would fall while the pump delivers) and so does (7);
//!   we use the physical sign. Q_pump = q_n n_n max(u, 0) (the valve meters the pump flow
//!   into the line, the rest circulates to tank at p_standby); Q_relief is the relief
//!   valve 19 (C1 ramp above p_relief); Q_valve = k_valve max(-u, 0) ssqrt(p - p_return)
//!   drains the piston side when lowering.
//! - **Eq. (2), throttle** (deviation): Q_acc = k_ak max(u, 0) ssqrt(P_A - p) with
//!   ssqrt(x) = x / (x^2 + p_cr^2)^(1/4): signed (the damper 22 passes flow both ways; the
//!   paper's sqrt(P_A - p) is undefined while the line charges the accumulator) and
//!   regularised (finite slope at P_A = p, where the paper's law is infinitely stiff). The
//!   branch opens with the lift spool and is shut off in hold and lowering (check valves of
//!   Fig. 1), so the accumulator keeps its charge between lowering and lifting. Discharge
//!   stops smoothly as P_A falls to P0 (the accumulator is empty there; the gas law of
//!   eq. 1 holds only for P_A >= P0).
//! - **Eq. (1), accumulator**: C(P_A) P_A' = Q_recup - Q_acc with C the paper's
//!   compliance V0 [(1 - (P0/P_A)^(1/K))/E_liq + (P0/P_A)^(1/K)/(K P_A)], unchanged except
//!   for the added recuperation inflow; C uses (P0/P_A)^(1/K) = 1 below P0.
//! - **Lowering (not in the paper)**: the recuperation cylinder (bore d_p, same eyes as the
//!   boom cylinder) is compressed when phi' < 0 and delivers Q_recup = A_p r (-phi') through
//!   its check valve into the accumulator at pressure P_A, pushing back with
//!   T_recup = A_p r P_A; the check valve opening is regularised over omega_check
//!   (w^2/(w^2 + omega_check^2)) so that T_recup phi' = -P_A Q_recup holds exactly. When
//!   lifting it refills from tank through its suction check valve (no force). Without the
//!   accumulator the recuperation cylinder is vented (no force, no flow).
//! - **Eq. (3)**: beta follows phi through the triangle at every instant; the paper holds it
//!   constant "on a separate site" only to make its closed form (13) possible.
//! - **Rod side**: not a state; p_rod = p_return (the paper models the piston side only).
//!
//! The paper's scheme (eq. 6-16) is [`solver::paper_scheme`]: forward differences iterated
//! as recurrences with starting values from (7); [`closed_form`] has the unrolled binomial
//! form (13) and the test that it equals the recurrence.
//!
//! Energies (for the analyse crate too) are in [`physics`]; the run's energy integrals are
//! carried as quadratures by the solvers, so the balance pump + accumulator released =
//! potential gained + losses + change of stored energy closes to solver accuracy.
#![warn(missing_docs)]

pub mod bench;
pub mod closed_form;
mod error;
pub mod figures;
pub mod fit;
pub mod noise;
pub mod params;
pub mod physics;
pub mod scenario;
pub mod solver;
pub mod sweep;
pub mod system;
pub mod trace;

pub use error::{Error, Result};
