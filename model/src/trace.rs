//! The one trace schema shared by recorded and simulated runs.
//!
//! A trace is a table of columns sampled on one time base. Recorded runs (decoded
//! from MCAP by the analyse crate) and simulated runs (this crate) use the same
//! column names and units, so every statistic, figure and model-vs-experiment
//! comparison works on both. Column names are the stand's *roles* (see
//! `data/stand.toml`) with a unit suffix; the suffix is the unit of the stored values
//! (engineering units at this edge: MPa, not Pa).

/// Time since the start of the run [s].
pub const T_S: &str = "t_s";
/// Boom angle phi [rad] (paper: φ).
pub const PHI_RAD: &str = "phi_rad";
/// Pressure in the boom cylinder's piston-side line p [MPa] (paper: p).
pub const P_PISTON_MPA: &str = "p_piston_mpa";
/// Pressure on the boom cylinder's rod side [MPa].
pub const P_ROD_MPA: &str = "p_rod_mpa";
/// Accumulator pressure P_A [MPa] (paper: P_A).
pub const P_ACCUMULATOR_MPA: &str = "p_accumulator_mpa";
/// Pump outlet pressure [MPa].
pub const P_PUMP_MPA: &str = "p_pump_mpa";
/// Directional valve command [%], +100 = full lift, -100 = full lower, 0 = closed.
pub const VALVE_PCT: &str = "valve_pct";
/// Oil temperature [°C].
pub const T_OIL_C: &str = "t_oil_c";

/// The columns every recorded trace can have (one per stand role), in display order.
pub const ROLE_COLUMNS: [&str; 7] = [
    PHI_RAD,
    P_PISTON_MPA,
    P_ROD_MPA,
    P_ACCUMULATOR_MPA,
    P_PUMP_MPA,
    VALVE_PCT,
    T_OIL_C,
];
