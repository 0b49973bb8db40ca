//! The stand twin: the plant the virtual stand runs, richer than the paper's model.
//!
//! The model crate is the paper's model (eqs. 1-3 with the project's corrections); `fit`,
//! `check` and the report fit *that* to recordings. If the virtual stand recorded the model's
//! own trace, model vs experiment would be circular (R^2 0.9999). The twin is a plant with the
//! effects a real boom cylinder and its circuit have and the paper's equations lack:
//!
//! | effect | where | parameters (`data/twin/lv184a10-stand.toml`) |
//! |---|---|---|
//! | seal friction: Coulomb growing with pressure, Stribeck breakaway smoothed through zero speed, viscous film | [`Plant::seal_friction`] | `F_c0`, `f_cp`, `stribeck_ratio`, `v_stribeck`, `v_smooth`, `b_visc` |
//! | directional-valve spool: second order with overlap (dead band) | [`Plant::opening`], state `x_spool` | `valve_wn`, `valve_zeta`, `valve_deadband` |
//! | the operator: ramp time and opening vary from cycle to cycle | `run::operator` | `ramp_sd`, `opening_sd` |
//! | line compliance depending on pressure (entrained air) and temperature (oil), hoses | [`Plant::line_compliance`] | `air_fraction`, `air_kappa`, `E_hose` |
//! | oil temperature over a series: heated by the losses, cooled by the tank; bulk modulus and viscosity (leakage, seal film) follow it | state `T`, [`Plant::e_liq`], [`Plant::viscosity_ratio`] | `t_ambient`, `t_ref`, `C_oil`, `h_cool`, `pump_efficiency`, `e_temp_coef`, `visc_temp_coef` |
//! | transducers: first-order lag before the virtual stand quantises | [`first_order_lag`] | `sensor_tau` |
//! | pump flow ripple (z n) on the line | `run::transducers` | `pump_pistons`, `ripple_fraction` |
//!
//! The geometry, masses, cylinder, pump, valves and accumulator are the stand's design data,
//! the model's parameter file (`data/params/lv184a10.toml`), through the model crate's physics
//! (eq. 3 geometry, the gas law of eq. 1, the signed throttle law of eq. 2). A [`Condition`]
//! (healthy, worn seals, gas leak, internal leak, clogged damper) with a severity changes
//! the twin before a run. `docs/twin.md` says how the defaults were calibrated against the
//! paper's bench (Table 1) and what the model misses of the twin.
//!
//! ```
//! use hydrobench_stand::twin::{self, Condition, TwinParams};
//! use hydrobench_model::{params::Params, scenario::Scenario};
//!
//! let mut scenario = Scenario::bench_series()?;
//! scenario.cycles = 1;
//! scenario.loads_kg.truncate(1);
//! let run = twin::run(&Params::lv184a10()?, &TwinParams::lv184a10_stand()?, &Condition::Healthy,
//!     &scenario, false, 1)?;
//! assert_eq!(run.cycles.len(), 1);
//! assert!(run.cycles[0].peak_mpa > 10.0);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

mod args;
mod condition;
mod params;
mod plant;
mod run;
#[cfg(test)]
mod tests;

pub use self::args::{PlantChoice, PlantRun, TwinArgs};
pub use self::condition::{Condition, Fault};
pub use self::params::{LV184A10_STAND_TOML, TWIN_SPECS, TwinEntry, TwinParams};
pub use self::plant::{LoadRamp, Outputs, Plant};
pub use self::run::{OUTPUT_DT_S, TwinCycle, TwinRun, first_order_lag, run, simulate};
