//! The one trace schema shared by recorded and simulated runs.
//!
//! A trace is a table of columns sampled on one time base. Recorded runs (decoded
//! from MCAP by the analyse crate) and simulated runs (this crate) use the same
//! column names and units, so every statistic, figure and model-vs-experiment
//! comparison works on both. Column names are the stand's *roles* (see
//! `data/stand.toml`) with a unit suffix; the suffix is the unit of the stored values
//! (engineering units at this edge: MPa, not Pa).

/// Time since the start of the run \[s\].
pub const T_S: &str = "t_s";
/// Boom angle phi \[rad\] (paper: φ).
pub const PHI_RAD: &str = "phi_rad";
/// Pressure in the boom cylinder's piston-side line p \[MPa\] (paper: p).
pub const P_PISTON_MPA: &str = "p_piston_mpa";
/// Pressure on the boom cylinder's rod side \[MPa\].
pub const P_ROD_MPA: &str = "p_rod_mpa";
/// Accumulator pressure P_A \[MPa\] (paper: P_A).
pub const P_ACCUMULATOR_MPA: &str = "p_accumulator_mpa";
/// Pump outlet pressure \[MPa\].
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

/// A table of equally long `f64` columns; the first column is always [`T_S`].
///
/// Used for simulated runs, and by the analyse crate as the plain-Rust form of a
/// recorded run, so both sides of a model-vs-experiment comparison have one type.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Trace {
    columns: Vec<(String, Vec<f64>)>,
}

impl Trace {
    /// A trace with only the time column.
    pub fn new(t_s: Vec<f64>) -> Self {
        Trace {
            columns: vec![(T_S.to_owned(), t_s)],
        }
    }

    /// Adds (or replaces) a column. Its length must equal the time column's.
    ///
    /// # Panics
    /// When the length differs: that is a bug in the code building the trace, not bad input.
    pub fn set_column(&mut self, name: &str, values: Vec<f64>) {
        assert_eq!(
            values.len(),
            self.len(),
            "column {name} has {} values, the time column {}",
            values.len(),
            self.len()
        );
        match self.columns.iter_mut().find(|(n, _)| n == name) {
            Some((_, v)) => *v = values,
            None => self.columns.push((name.to_owned(), values)),
        }
    }

    /// The column called `name`, if present.
    pub fn column(&self, name: &str) -> Option<&[f64]> {
        self.columns
            .iter()
            .find(|(n, _)| n == name)
            .map(|(_, v)| v.as_slice())
    }

    /// The time column \[s\].
    pub fn t_s(&self) -> &[f64] {
        self.columns
            .first()
            .map(|(_, v)| v.as_slice())
            .unwrap_or(&[])
    }

    /// All columns in order, time first.
    pub fn columns(&self) -> impl Iterator<Item = (&str, &[f64])> {
        self.columns.iter().map(|(n, v)| (n.as_str(), v.as_slice()))
    }

    /// Number of rows.
    pub fn len(&self) -> usize {
        self.columns.first().map_or(0, |(_, v)| v.len())
    }

    /// True when the trace has no rows.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// Boom speed phi' [rad/s] (model only).
pub const OMEGA_RAD_S: &str = "omega_rad_s";
/// Pump flow into the piston-side line [L/min] (model only).
pub const Q_PUMP_LPM: &str = "q_pump_lpm";
/// Flow from the accumulator through the damper into the line [L/min], negative while the
/// line charges it (model only).
pub const Q_ACC_LPM: &str = "q_acc_lpm";
/// Flow swept by the boom cylinder A r phi' [L/min] (model only).
pub const Q_CYL_LPM: &str = "q_cyl_lpm";
/// Flow from the recuperation cylinder into the accumulator [L/min] (model only).
pub const Q_RECUP_LPM: &str = "q_recup_lpm";
/// Flow through the relief valve [L/min] (model only).
pub const Q_RELIEF_LPM: &str = "q_relief_lpm";
/// sin(beta) of eq. (3) at the current angle (model only; the paper's Fig. 3).
pub const SIN_BETA: &str = "sin_beta";
/// Bench cycle number, 1-based (model only).
pub const CYCLE: &str = "cycle";
/// Cumulative pump energy into the line \[kJ\] (model only).
pub const E_PUMP_KJ: &str = "e_pump_kj";
/// Cumulative accumulator energy delivered into the line \[kJ\] (model only).
pub const E_ACC_KJ: &str = "e_acc_kj";
/// Cumulative hydraulic energy delivered to the boom cylinder \[kJ\] (model only).
pub const E_CYL_KJ: &str = "e_cyl_kj";
/// Cumulative throttle (damper) loss \[kJ\] (model only).
pub const E_THROTTLE_KJ: &str = "e_throttle_kj";
/// Cumulative energy pumped into the accumulator by the recuperation cylinder \[kJ\].
pub const E_RECUP_KJ: &str = "e_recup_kj";
/// Potential energy of boom and load relative to phi = alpha \[kJ\] (model only).
pub const E_POTENTIAL_KJ: &str = "e_potential_kj";
/// Energy stored in the accumulator relative to empty (P0) \[kJ\] (model only).
pub const E_ACC_STORED_KJ: &str = "e_acc_stored_kj";

/// The columns of a simulated trace, in order: time, the stand's roles, then model-only
/// columns.
pub const MODEL_COLUMNS: [&str; 23] = [
    T_S,
    PHI_RAD,
    P_PISTON_MPA,
    P_ROD_MPA,
    P_ACCUMULATOR_MPA,
    P_PUMP_MPA,
    VALVE_PCT,
    T_OIL_C,
    OMEGA_RAD_S,
    Q_PUMP_LPM,
    Q_ACC_LPM,
    Q_CYL_LPM,
    Q_RECUP_LPM,
    Q_RELIEF_LPM,
    SIN_BETA,
    CYCLE,
    E_PUMP_KJ,
    E_ACC_KJ,
    E_CYL_KJ,
    E_THROTTLE_KJ,
    E_RECUP_KJ,
    E_POTENTIAL_KJ,
    E_ACC_STORED_KJ,
];

/// The columns of a states-only simulated trace ([`crate::scenario::Output::States`]): time
/// and the four states of the model (phi, phi', p, P_A), in the units of [`MODEL_COLUMNS`].
pub const STATE_COLUMNS: [&str; 5] = [T_S, PHI_RAD, P_PISTON_MPA, P_ACCUMULATOR_MPA, OMEGA_RAD_S];
